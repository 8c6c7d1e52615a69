//! Grid searches. Every planner takes a [`Query`] and a reusable
//! [`Workspace`] and returns a [`Plan`] (a polyline in cell units plus
//! statistics) or an [`Error`](crate::Error).
//!
//! * [`astar`]: 8-connected (26 in 3D) A* over cell centres, MovingAI rules.
//! * [`theta`]: Theta* and Lazy Theta* over the same graph, any-angle parents.
//! * [`hevc`]: the paper's planner; exact any-angle optimum for length-only weights.
//! * [`visgraph`], [`tangent`]: exact references (Δ = 0; every Δ ≥ 0), 2D.

pub mod astar;
pub mod graph;
pub mod heap;
pub mod hevc;
pub mod hybrid_astar;
pub mod tangent;
pub mod theta;
pub mod visgraph;

use std::time::Instant;

use crate::clearance::point_clearance;
use crate::error::{invalid, Error, Result};
use crate::grid::Grid;
use crate::los::point_valid_zero;

/// Search limits. `None` means unlimited.
#[derive(Debug, Clone, Copy, Default)]
pub struct Limits {
    /// Maximum number of node expansions.
    pub max_expansions: Option<u64>,
    /// Wall-clock budget, seconds.
    pub timeout: Option<f64>,
}

/// One planning query, in cell units.
#[derive(Debug, Clone, Copy)]
pub struct Query<const D: usize> {
    /// Start point (cell units).
    pub start: [f64; D],
    /// Goal point (cell units).
    pub goal: [f64; D],
    /// Safety margin Δ in cell units (0 = classic grid rules).
    pub delta: f64,
    /// Search limits.
    pub limits: Limits,
}

/// Search statistics.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    /// Nodes popped from the open list and expanded.
    pub expanded: u64,
    /// Nodes pushed onto the open list.
    pub generated: u64,
    /// Line-of-sight tests performed.
    pub los_checks: u64,
    /// Wall-clock time of the search, seconds.
    pub runtime_s: f64,
}

/// A found path: waypoints in cell units from start to goal, and statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan<const D: usize> {
    /// Waypoints (cell units), `path[0] == start`, last == goal.
    pub path: Vec<[f64; D]>,
    /// Search statistics.
    pub stats: Stats,
}

impl<const D: usize> Plan<D> {
    /// Euclidean length of the polyline, cell units.
    pub fn length(&self) -> f64 {
        self.path.windows(2).map(|w| dist(&w[0], &w[1])).sum()
    }
}

/// Euclidean distance.
#[inline]
pub fn dist<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        s += (a[k] - b[k]) * (a[k] - b[k]);
    }
    s.sqrt()
}

/// Validates a query against the grid: finite coordinates inside the grid,
/// a finite non-negative Δ. (Whether start/goal are *safe* is checked by the
/// planner, which knows its own node model.)
pub fn validate<const D: usize>(g: &Grid<D>, q: &Query<D>) -> Result<()> {
    if !(q.delta.is_finite() && q.delta >= 0.0) {
        return Err(invalid(format!(
            "clearance must be finite and >= 0, got {}",
            q.delta * g.resolution()
        )));
    }
    for (name, p) in [("start", &q.start), ("goal", &q.goal)] {
        if p.iter().any(|x| !x.is_finite()) {
            return Err(invalid(format!(
                "{name} must be finite, got {:?}",
                g.to_world(p)
            )));
        }
        if !g.contains(p) {
            return Err(invalid(format!(
                "{name} {:?} is outside the grid bounds",
                g.to_world(p)
            )));
        }
    }
    if let Some(t) = q.limits.timeout {
        if !(t.is_finite() && t > 0.0) {
            return Err(invalid(format!(
                "timeout must be finite and > 0 seconds, got {t}"
            )));
        }
    }
    Ok(())
}

/// Errors unless the start/goal point `u` (cell units) is Δ-safe: D ≥ Δ for
/// Δ > 0, or not inside O and not a pinch for Δ = 0. `name` goes in the message.
pub fn check_endpoint<const D: usize>(
    g: &Grid<D>,
    name: &str,
    u: &[f64; D],
    delta: f64,
) -> Result<()> {
    let world = g.to_world(u);
    if delta > 0.0 {
        let d = point_clearance(g, u, delta).0;
        if d < delta {
            return Err(invalid(format!(
                "{name} {world:?} is blocked: its clearance {} m is below the margin {} m",
                metres(d * g.resolution()),
                metres(delta * g.resolution())
            )));
        }
    } else if !point_valid_zero(g, u) {
        return Err(invalid(format!(
            "{name} {world:?} is blocked (inside or pinched between occupied cells)"
        )));
    }
    Ok(())
}

/// A length for a message: every digit that tells it from its neighbours,
/// in scientific notation when very small or large.
fn metres(x: f64) -> String {
    if x == 0.0 || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Per-node search record, kept together so one relaxation touches one
/// cache line.
#[derive(Debug, Clone, Copy, Default)]
struct NodeRec {
    g: f64,
    parent: u32,
    /// `gen << 1` when reached in the current query, `| 1` once expanded.
    tag: u32,
}

/// Reusable per-query scratch memory: records indexed by node id that are
/// valid only when their tag carries the current generation, so a new query
/// costs O(1) instead of clearing the arrays.
#[derive(Debug, Default)]
pub struct Workspace {
    gen: u32,
    nodes: Vec<NodeRec>,
    cache_tag: Vec<u32>,
    cache: Vec<f32>,
    /// The open list.
    pub heap: heap::OpenList,
    /// The monotone open list of A*.
    pub radix: heap::RadixHeap,
}

impl Workspace {
    /// A fresh, empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// Starts a new query over `n` nodes.
    pub fn reset(&mut self, n: usize) {
        if self.nodes.len() < n {
            self.nodes.resize(n, NodeRec::default());
            self.cache_tag.resize(n, 0);
            self.cache.resize(n, 0.0);
        }
        self.gen += 1;
        if self.gen >= u32::MAX >> 1 {
            self.nodes.iter_mut().for_each(|r| r.tag = 0);
            self.cache_tag.iter_mut().for_each(|t| *t = 0);
            self.gen = 1;
        }
        self.heap.clear();
        self.radix.clear();
    }

    /// Whether node `k` has been reached in this query.
    #[inline]
    pub fn seen(&self, k: usize) -> bool {
        self.nodes[k].tag >> 1 == self.gen
    }
    /// Cost-to-come of `k`, infinity if unseen.
    #[inline]
    pub fn g_of(&self, k: usize) -> f64 {
        let r = &self.nodes[k];
        if r.tag >> 1 == self.gen {
            r.g
        } else {
            f64::INFINITY
        }
    }
    /// Cost-to-come of a reached node.
    #[inline]
    pub fn g(&self, k: usize) -> f64 {
        self.nodes[k].g
    }
    /// Parent of a reached node.
    #[inline]
    pub fn parent(&self, k: usize) -> usize {
        self.nodes[k].parent as usize
    }
    /// Records `g` and `parent` for node `k` (keeps its expanded flag).
    #[inline]
    pub fn set(&mut self, k: usize, g: f64, parent: usize) {
        let r = &mut self.nodes[k];
        if r.tag >> 1 != self.gen {
            r.tag = self.gen << 1;
        }
        r.g = g;
        r.parent = parent as u32;
    }
    /// Whether `k` has been expanded.
    #[inline]
    pub fn is_closed(&self, k: usize) -> bool {
        self.nodes[k].tag == (self.gen << 1 | 1)
    }
    /// Marks `k` expanded.
    #[inline]
    pub fn close(&mut self, k: usize) {
        self.nodes[k].tag = self.gen << 1 | 1;
    }
    /// Cached value of `k` for this query, if any.
    #[inline]
    pub fn cached(&self, k: usize) -> Option<f32> {
        if self.cache_tag[k] == self.gen {
            Some(self.cache[k])
        } else {
            None
        }
    }
    /// Caches a value for `k`.
    #[inline]
    pub fn store(&mut self, k: usize, v: f32) {
        self.cache_tag[k] = self.gen;
        self.cache[k] = v;
    }
}

/// Tracks expansion and time limits during a search.
pub struct Budget {
    limits: Limits,
    started: Instant,
}

impl Budget {
    /// Starts the clock.
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            started: Instant::now(),
        }
    }
    /// Seconds since start.
    pub fn elapsed(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
    /// Errors when a limit is exceeded after `expanded` expansions.
    #[inline]
    pub fn check(&self, expanded: u64) -> Result<()> {
        if let Some(m) = self.limits.max_expansions {
            if expanded >= m {
                return Err(Error::LimitReached(format!("max_expansions = {m} reached")));
            }
        }
        if expanded % 256 == 0 {
            if let Some(t) = self.limits.timeout {
                if self.elapsed() > t {
                    return Err(Error::LimitReached(format!("timeout of {t} s reached")));
                }
            }
        }
        Ok(())
    }
}
