//! Joint-space planning on the collision core: RRT-Connect (Kuffner & LaValle
//! 2000) with certified edges, then certified shortcutting.
//!
//! Every state added to a tree passes [`Env::check`]; edges are probed
//! (states every 0.05 rad) while the trees grow and certified
//! ([`certify_segment`], same margins) lazily, once they lie on a connecting
//! path — an edge that fails is cut off with its subtree and the search goes
//! on. The raw path is therefore certified; the simplification only ever
//! replaces a stretch of the path by a segment that certifies too. The returned path is therefore certified end to end, with
//! the start and goal exactly as given.
//!
//! Reproducible: a seeded PCG drives sampling and shortcutting, and with
//! `timeout` not reached the same seed gives the same path.

use std::time::Instant;

use crate::arm::certify::{certify_segment, CertifyOptions};
use crate::arm::check::{Env, Margins, Scratch, Verdict};
use crate::error::{invalid, Result};

/// Spacing (rad, largest joint step) of the states probed before an edge
/// is certified.
const PROBE: f64 = 0.05;

/// Certificate evaluations allowed for a tree edge and for a shortcut (a
/// direct start–goal segment gets the full budget of the options).
const EDGE_EVALUATIONS: usize = 256;
const SHORTCUT_EVALUATIONS: usize = 96;

/// Options of [`rrt_connect`].
#[derive(Clone, Copy, Debug)]
pub struct PlanOptions {
    /// Longest tree edge (rad, Euclidean in joint space).
    pub range: f64,
    /// Wall-clock budget for the search (s).
    pub timeout: f64,
    /// Cap on tree extensions.
    pub max_iterations: usize,
    /// Seed of the sampler and of the shortcutting.
    pub seed: u64,
    /// Random shortcut attempts after the greedy pass (0: none).
    pub shortcuts: usize,
    /// Greedy and random shortcutting on/off.
    pub simplify: bool,
    /// Options of every edge certificate.
    pub certify: CertifyOptions,
}

impl Default for PlanOptions {
    fn default() -> Self {
        Self {
            range: 0.6,
            timeout: 1.0,
            max_iterations: 200_000,
            seed: 1,
            shortcuts: 24,
            simplify: true,
            certify: CertifyOptions::default(),
        }
    }
}

/// How a search ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlanStatus {
    /// A certified path was found.
    Solved,
    /// The start is not safe.
    InvalidStart(Verdict),
    /// The goal is not safe.
    InvalidGoal(Verdict),
    /// The time budget ran out.
    Timeout,
    /// `max_iterations` extensions did not connect the trees.
    MaxIterations,
}

/// A plan and its statistics.
#[derive(Clone, Debug)]
pub struct JointPlan {
    /// How the search ended.
    pub status: PlanStatus,
    /// Waypoints from start to goal (empty unless solved).
    pub path: Vec<Vec<f64>>,
    /// Waypoints before simplification.
    pub raw_waypoints: usize,
    /// Tree extensions attempted.
    pub iterations: usize,
    /// Nodes in both trees.
    pub nodes: usize,
    /// Edge certificates computed (search and simplification).
    pub certificates: usize,
    /// State checks (tree states and edge probes).
    pub checks: usize,
    /// Configurations evaluated by the certificates.
    pub evaluations: usize,
    /// Seconds in the search and in the simplification.
    pub search_s: f64,
    /// See `search_s`.
    pub simplify_s: f64,
}

/// PCG-XSH-RR 64/32: a small, seedable, portable generator.
struct Pcg(u64);

impl Pcg {
    fn new(seed: u64) -> Self {
        let mut p = Pcg(seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407));
        p.next_u32();
        p
    }
    fn next_u32(&mut self) -> u32 {
        let old = self.0;
        self.0 = old
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        let hi = (self.next_u32() as u64) << 21;
        let lo = (self.next_u32() >> 11) as u64;
        ((hi | lo) as f64) / (1u64 << 53) as f64
    }
}

/// A tree of configurations stored flat (`nq` per node) for fast scans.
struct Tree {
    nq: usize,
    q: Vec<f64>,
    parent: Vec<usize>,
    /// The edge from the parent is certified (the root's is trivially).
    certified: Vec<bool>,
    /// Cut off: its edge (or an ancestor's) failed its certificate.
    dead: Vec<bool>,
}

impl Tree {
    fn new(root: &[f64]) -> Self {
        Self {
            nq: root.len(),
            q: root.to_vec(),
            parent: vec![usize::MAX],
            certified: vec![true],
            dead: vec![false],
        }
    }
    fn len(&self) -> usize {
        self.parent.len()
    }
    fn node(&self, i: usize) -> &[f64] {
        &self.q[i * self.nq..(i + 1) * self.nq]
    }
    fn nearest(&self, x: &[f64]) -> usize {
        let mut best = (f64::INFINITY, 0);
        for (i, c) in self.q.chunks_exact(self.nq).enumerate() {
            if self.dead[i] {
                continue;
            }
            let d: f64 = c.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum();
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    }
    fn add(&mut self, q: &[f64], parent: usize) -> usize {
        self.q.extend_from_slice(q);
        self.parent.push(parent);
        self.certified.push(false);
        self.dead.push(false);
        self.len() - 1
    }
    /// Node indices from the root to node `i`.
    fn chain(&self, mut i: usize) -> Vec<usize> {
        let mut out = Vec::new();
        while i != usize::MAX {
            out.push(i);
            i = self.parent[i];
        }
        out.reverse();
        out
    }
    /// Cuts off node `i` and its descendants (children come after parents).
    fn kill(&mut self, i: usize) {
        self.dead[i] = true;
        for k in i + 1..self.len() {
            if self.dead[self.parent[k]] {
                self.dead[k] = true;
            }
        }
    }
}

enum Extend {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

struct Search<'a> {
    env: &'a Env,
    m: Margins,
    opts: PlanOptions,
    s: Scratch,
    certificates: usize,
    /// State checks (tree states and probes) and certificate evaluations.
    checks: usize,
    evaluations: usize,
}

impl Search<'_> {
    /// A certified edge (probe first, then the certificate).
    fn edge_ok(&mut self, a: &[f64], b: &[f64]) -> bool {
        self.edge_within(a, b, self.opts.certify.max_evaluations)
    }

    /// [`Self::edge_ok`] with a cap on the certificate's evaluations: an edge
    /// that passes within a hair of an obstacle costs hundreds; treating it
    /// as blocked keeps the search (and the path) away from such grazes.
    fn edge_within(&mut self, a: &[f64], b: &[f64], max_evaluations: usize) -> bool {
        if !self.probe(a, b) {
            return false;
        }
        self.certificates += 1;
        let opts = CertifyOptions {
            max_evaluations,
            ..self.opts.certify
        };
        self.certified(a, b, &opts)
    }

    fn certified(&mut self, a: &[f64], b: &[f64], opts: &CertifyOptions) -> bool {
        match certify_segment(self.env, a, b, &self.m, opts, &mut self.s) {
            Ok(c) => {
                self.evaluations += c.evaluations;
                c.safe()
            }
            Err(_) => false,
        }
    }

    /// States every `PROBE` rad along `a → b` pass the check (bit-reversed
    /// order: a blocked edge is usually rejected within a few checks).
    fn probe(&mut self, a: &[f64], b: &[f64]) -> bool {
        let span = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let n = (span / PROBE).ceil() as usize;
        if n < 2 {
            return true;
        }
        let mut q = vec![0.0; a.len()];
        let bits = usize::BITS - n.leading_zeros();
        for k in 0..(1usize << bits) {
            let j = k.reverse_bits() >> (usize::BITS - bits);
            if j == 0 || j >= n {
                continue;
            }
            let t = j as f64 / n as f64;
            for i in 0..q.len() {
                q[i] = a[i] + t * (b[i] - a[i]);
            }
            self.checks += 1;
            if self.env.check(&q, &self.m, &mut self.s) != Verdict::Safe {
                return false;
            }
        }
        true
    }

    /// Certifies the uncertified edges on the root → `i` chain of `tree`;
    /// the first that fails is cut off with its subtree (false).
    fn certify_chain(&mut self, tree: &mut Tree, i: usize) -> bool {
        for k in tree.chain(i) {
            if tree.certified[k] {
                continue;
            }
            let (a, b) = (tree.node(tree.parent[k]).to_vec(), tree.node(k).to_vec());
            self.certificates += 1;
            let opts = CertifyOptions {
                max_evaluations: EDGE_EVALUATIONS,
                ..self.opts.certify
            };
            let ok = self.certified(&a, &b, &opts);
            if !ok {
                tree.kill(k);
                return false;
            }
            tree.certified[k] = true;
        }
        true
    }

    /// Extends `tree` from its nearest node towards `target` by at most `range`.
    fn extend(&mut self, tree: &mut Tree, target: &[f64]) -> Extend {
        let n = tree.nearest(target);
        let from = tree.node(n).to_vec();
        let d: f64 = from
            .iter()
            .zip(target)
            .map(|(a, b)| (b - a) * (b - a))
            .sum::<f64>()
            .sqrt();
        let reach = d <= self.opts.range;
        let new: Vec<f64> = if reach {
            target.to_vec()
        } else {
            let k = self.opts.range / d;
            from.iter()
                .zip(target)
                .map(|(a, b)| a + k * (b - a))
                .collect()
        };
        // lazy: a probe now, the certificate once the edge is on a solution
        self.checks += 1;
        if self.env.check(&new, &self.m, &mut self.s) != Verdict::Safe || !self.probe(&from, &new) {
            return Extend::Trapped;
        }
        let i = tree.add(&new, n);
        if reach {
            Extend::Reached(i)
        } else {
            Extend::Advanced(i)
        }
    }

    /// Extends `tree` towards `target` until it gets there or is stopped.
    fn connect(&mut self, tree: &mut Tree, target: &[f64]) -> Extend {
        loop {
            match self.extend(tree, target) {
                Extend::Advanced(_) => continue,
                other => return other,
            }
        }
    }
}

/// Plans a certified joint path `qa → qb` (see the module docs).
pub fn rrt_connect(
    env: &Env,
    qa: &[f64],
    qb: &[f64],
    m: &Margins,
    opts: &PlanOptions,
) -> Result<JointPlan> {
    let r = &env.robot;
    let nq = r.nq();
    if qa.len() != nq || qb.len() != nq {
        return Err(invalid(format!(
            "q_start and q_goal must have {nq} entries, got {} and {}",
            qa.len(),
            qb.len()
        )));
    }
    if qa.iter().chain(qb).any(|x| !x.is_finite()) {
        return Err(invalid("q_start and q_goal must be finite"));
    }
    if !(opts.range.is_finite() && opts.range > 0.0) {
        return Err(invalid(format!(
            "range must be finite and > 0, got {}",
            opts.range
        )));
    }
    if opts.timeout.is_nan() || opts.timeout < 0.0 {
        return Err(invalid(format!(
            "timeout must be >= 0, got {}",
            opts.timeout
        )));
    }
    let t0 = Instant::now();
    let mut search = Search {
        checks: 0,
        evaluations: 0,
        env,
        m: *m,
        opts: *opts,
        s: Scratch::default(),
        certificates: 0,
    };
    let mut out = JointPlan {
        status: PlanStatus::Solved,
        path: Vec::new(),
        raw_waypoints: 0,
        iterations: 0,
        nodes: 2,
        certificates: 0,
        checks: 0,
        evaluations: 0,
        search_s: 0.0,
        simplify_s: 0.0,
    };
    let v = env.check(qa, m, &mut search.s);
    if v != Verdict::Safe {
        out.status = PlanStatus::InvalidStart(v);
        return Ok(out);
    }
    let v = env.check(qb, m, &mut search.s);
    if v != Verdict::Safe {
        out.status = PlanStatus::InvalidGoal(v);
        return Ok(out);
    }
    // sampling box: the limits, or ±π around the start for unbounded joints
    let lo: Vec<f64> = (0..nq)
        .map(|i| {
            if r.lower[i].is_finite() {
                r.lower[i]
            } else {
                qa[i] - std::f64::consts::PI
            }
        })
        .collect();
    let hi: Vec<f64> = (0..nq)
        .map(|i| {
            if r.upper[i].is_finite() {
                r.upper[i]
            } else {
                qa[i] + std::f64::consts::PI
            }
        })
        .collect();
    let mut rng = Pcg::new(opts.seed);
    let raw: Vec<Vec<f64>> = if search.edge_ok(qa, qb) {
        vec![qa.to_vec(), qb.to_vec()]
    } else {
        let mut ta = Tree::new(qa);
        let mut tb = Tree::new(qb);
        let mut a_is_start = true;
        let mut found = None;
        let mut q = vec![0.0; nq];
        while out.iterations < opts.max_iterations {
            if out.iterations % 16 == 0 && t0.elapsed().as_secs_f64() > opts.timeout {
                out.status = PlanStatus::Timeout;
                break;
            }
            out.iterations += 1;
            for i in 0..nq {
                q[i] = lo[i] + rng.uniform() * (hi[i] - lo[i]);
            }
            if let Extend::Advanced(i) | Extend::Reached(i) = search.extend(&mut ta, &q) {
                let target = ta.node(i).to_vec();
                if let Extend::Reached(j) = search.connect(&mut tb, &target) {
                    // certify the solution's edges; a failure prunes and goes on
                    if search.certify_chain(&mut ta, i) && search.certify_chain(&mut tb, j) {
                        found = Some((i, j));
                        break;
                    }
                }
            }
            std::mem::swap(&mut ta, &mut tb);
            a_is_start = !a_is_start;
        }
        out.nodes = ta.len() + tb.len();
        match found {
            None => {
                if out.status == PlanStatus::Solved {
                    out.status = PlanStatus::MaxIterations;
                }
                out.certificates = search.certificates;
                out.search_s = t0.elapsed().as_secs_f64();
                return Ok(out);
            }
            Some((i, j)) => {
                let (start_tree, si, goal_tree, gi) = if a_is_start {
                    (&ta, i, &tb, j)
                } else {
                    (&tb, j, &ta, i)
                };
                let mut path: Vec<Vec<f64>> = start_tree
                    .chain(si)
                    .into_iter()
                    .map(|k| start_tree.node(k).to_vec())
                    .collect();
                let back = goal_tree.chain(gi);
                // the two branches meet at the same configuration
                path.extend(
                    back.into_iter()
                        .rev()
                        .skip(1)
                        .map(|k| goal_tree.node(k).to_vec()),
                );
                path
            }
        }
    };
    out.search_s = t0.elapsed().as_secs_f64();
    out.raw_waypoints = raw.len();
    let t1 = Instant::now();
    let path = if opts.simplify {
        simplify(&mut search, raw, &mut rng)
    } else {
        raw
    };
    out.simplify_s = t1.elapsed().as_secs_f64();
    out.path = path;
    out.certificates = search.certificates;
    out.checks = search.checks;
    out.evaluations = search.evaluations;
    Ok(out)
}

/// Certified shortcutting: a greedy pass (from each waypoint, jump to the
/// farthest one the direct segment reaches), then random shortcuts between
/// points on the path; every new segment is certified.
fn simplify(search: &mut Search<'_>, mut path: Vec<Vec<f64>>, rng: &mut Pcg) -> Vec<Vec<f64>> {
    // greedy vertex reduction: from each kept waypoint jump to a far one the
    // direct segment reaches, trying the last waypoint first, then halving
    // the remaining span (a few certificates per jump, not one per waypoint)
    let mut out = vec![path[0].clone()];
    let mut i = 0;
    while i + 1 < path.len() {
        let (mut ok, mut j) = (i + 1, path.len() - 1);
        while j > ok {
            if search.edge_within(&path[i], &path[j], SHORTCUT_EVALUATIONS) {
                ok = j;
                break;
            }
            j = ok + (j - ok) / 2;
        }
        out.push(path[ok].clone());
        i = ok;
    }
    path = out;
    // random shortcuts between interior points of two different segments
    for _ in 0..search.opts.shortcuts {
        let n = path.len();
        if n < 3 {
            break;
        }
        let a = (rng.uniform() * (n - 1) as f64) as usize;
        let b = (rng.uniform() * (n - 1) as f64) as usize;
        let (a, b) = (a.min(b), a.max(b));
        if b <= a {
            continue;
        }
        let (ta, tb) = (rng.uniform(), rng.uniform());
        let lerp = |x: &[f64], y: &[f64], t: f64| -> Vec<f64> {
            x.iter().zip(y).map(|(u, v)| u + t * (v - u)).collect()
        };
        let pa = lerp(&path[a], &path[a + 1], ta);
        let pb = lerp(&path[b], &path[b + 1], tb);
        // the shortcut must be shorter than what it replaces
        let dist = |x: &[f64], y: &[f64]| -> f64 {
            x.iter()
                .zip(y)
                .map(|(u, v)| (u - v) * (u - v))
                .sum::<f64>()
                .sqrt()
        };
        let mut old = dist(&pa, &path[a + 1]) + dist(&path[b], &pb);
        for k in a + 1..b {
            old += dist(&path[k], &path[k + 1]);
        }
        if dist(&pa, &pb) >= old - 1e-9 {
            continue;
        }
        // pa and pb lie on certified segments; the new middle segment must certify
        if !search.edge_within(&pa, &pb, SHORTCUT_EVALUATIONS) {
            continue;
        }
        let mut next = path[..=a].to_vec();
        next.push(pa);
        next.push(pb);
        next.extend_from_slice(&path[b + 1..]);
        path = next;
    }
    path
}
