//! Exact any-angle shortest paths for Δ = 0 in 2D: a visibility graph over
//! the convex corners of the obstacle union — the ground truth HEVC's
//! lengths are judged against.
//!
//! Under the Δ = 0 rules a path may touch the closed occupied cells but not
//! enter their interior nor slip through a pinch, so the free region is the
//! closure of a polygonal domain and a shortest path is a polyline that bends
//! only at reflex vertices of the free region, i.e. at *convex corners of
//! the obstacle union*: lattice vertices with exactly one blocked cell among
//! the four around them (cells outside the grid count as blocked; the grid
//! boundary is straight, so it adds no corner, and a vertex with two
//! diagonal blocked cells is a pinch no path may pass). Between consecutive
//! bends the path is a segment in certified sight (`los::line_of_sight`,
//! Δ = 0) that is *tangent* to the obstacle at each bend: at a corner whose
//! blocked cell lies in the quadrant of signs (sx, sy), a direction w leaves
//! the corner tangentially iff `(w_x sx)(w_y sy) ≤ 0` — otherwise the line
//! through the corner cuts the blocked cell (on this side, so the segment is
//! blocked, or on the other side, so the path could be shortened around
//! the corner). `VisGraph::build` keeps only such bitangent visible pairs;
//! a query adds the start and the goal (tangency only required at the
//! corner end) and runs A* with the Euclidean heuristic.

use rayon::prelude::*;

use super::heap::{key, node_of, OpenList};
use super::{dist, validate, Budget, Plan, Query, Stats, Workspace};
use crate::error::{invalid, Error, Result};
use crate::grid::Grid;
use crate::los::{line_of_sight, point_valid_zero};

/// The corner visibility graph of one grid (Δ = 0).
#[derive(Debug, Clone)]
pub struct VisGraph {
    shape: [usize; 2],
    n_occupied: usize,
    corners: Vec<[f64; 2]>,
    /// Signs of the blocked cell's quadrant at each corner.
    quad: Vec<[i8; 2]>,
    adj_start: Vec<u32>,
    adj: Vec<(u32, f64)>,
    build_s: f64,
}

/// Whether direction `w` leaves a corner with blocked quadrant `s` tangentially.
#[inline]
fn tangent(s: [i8; 2], w: [f64; 2]) -> bool {
    (w[0] * s[0] as f64) * (w[1] * s[1] as f64) <= 0.0
}

impl VisGraph {
    /// Finds the convex corners of `g` and their bitangent visible pairs
    /// (O(n²) line-of-sight tests after the tangency filter, in parallel).
    pub fn build(g: &Grid<2>) -> VisGraph {
        let t0 = std::time::Instant::now();
        let [w, h] = g.shape();
        let mut corners = Vec::new();
        let mut quad = Vec::new();
        for x in 0..=w as i64 {
            for y in 0..=h as i64 {
                let mut nb = 0;
                let mut s = [0i8; 2];
                for (cx, sx) in [(x - 1, -1i8), (x, 1)] {
                    for (cy, sy) in [(y - 1, -1i8), (y, 1)] {
                        if g.blocked([cx, cy]) {
                            nb += 1;
                            s = [sx, sy];
                        }
                    }
                }
                if nb == 1 {
                    corners.push([x as f64, y as f64]);
                    quad.push(s);
                }
            }
        }
        let n = corners.len();
        let lists: Vec<Vec<(u32, f64)>> = (0..n)
            .into_par_iter()
            .with_max_len(16)
            .map(|i| {
                let u = corners[i];
                let mut out = Vec::new();
                for j in i + 1..n {
                    let v = corners[j];
                    let wv = [v[0] - u[0], v[1] - u[1]];
                    if !tangent(quad[i], wv) || !tangent(quad[j], [-wv[0], -wv[1]]) {
                        continue;
                    }
                    if line_of_sight(g, &u, &v, 0.0) {
                        out.push((j as u32, dist(&u, &v)));
                    }
                }
                out
            })
            .collect();
        let mut deg = vec![0u32; n];
        for (i, l) in lists.iter().enumerate() {
            deg[i] += l.len() as u32;
            for &(j, _) in l {
                deg[j as usize] += 1;
            }
        }
        let mut adj_start = vec![0u32; n + 1];
        for i in 0..n {
            adj_start[i + 1] = adj_start[i] + deg[i];
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![(0u32, 0.0); adj_start[n] as usize];
        for (i, l) in lists.iter().enumerate() {
            for &(j, d) in l {
                adj[fill[i] as usize] = (j, d);
                fill[i] += 1;
                adj[fill[j as usize] as usize] = (i as u32, d);
                fill[j as usize] += 1;
            }
        }
        VisGraph {
            shape: [w, h],
            n_occupied: g.n_occupied(),
            corners,
            quad,
            adj_start,
            adj,
            build_s: t0.elapsed().as_secs_f64(),
        }
    }

    /// Number of convex corners.
    pub fn n_corners(&self) -> usize {
        self.corners.len()
    }
    /// Number of (undirected) bitangent visible corner pairs.
    pub fn n_edges(&self) -> usize {
        self.adj.len() / 2
    }
    /// Seconds `build` took.
    pub fn build_seconds(&self) -> f64 {
        self.build_s
    }
}

/// Exact any-angle shortest path (Δ = 0 only) from `q.start` to `q.goal`.
pub fn visgraph(g: &Grid<2>, vg: &VisGraph, q: &Query<2>, _ws: &mut Workspace) -> Result<Plan<2>> {
    validate(g, q)?;
    if q.delta != 0.0 {
        return Err(invalid(format!(
            "the visibility graph is exact for clearance 0 only, got {} m",
            q.delta * g.resolution()
        )));
    }
    if vg.shape != g.shape() || vg.n_occupied != g.n_occupied() {
        return Err(invalid(
            "the visibility graph was built for a different grid",
        ));
    }
    for (name, p) in [("start", &q.start), ("goal", &q.goal)] {
        if !point_valid_zero(g, p) {
            return Err(invalid(format!(
                "{name} {:?} is blocked (inside or pinched between occupied cells)",
                g.to_world(p)
            )));
        }
    }
    let budget = Budget::new(q.limits);
    let mut stats = Stats::default();
    stats.los_checks += 1;
    if q.start == q.goal || line_of_sight(g, &q.start, &q.goal, 0.0) {
        stats.runtime_s = budget.elapsed();
        return Ok(Plan {
            path: vec![q.start, q.goal],
            stats,
        });
    }
    let n = vg.corners.len();
    let (s, t) = (n as u32, n as u32 + 1);
    // corners in sight of the start / goal, with the segment tangent at the corner
    let sight = |p: &[f64; 2]| -> Vec<(u32, f64)> {
        (0..n)
            .into_par_iter()
            .with_min_len(256)
            .filter_map(|i| {
                let c = vg.corners[i];
                let w = [p[0] - c[0], p[1] - c[1]];
                (tangent(vg.quad[i], w) && line_of_sight(g, &c, p, 0.0))
                    .then(|| (i as u32, dist(&c, p)))
            })
            .collect()
    };
    let from_s = sight(&q.start);
    let to_t = sight(&q.goal);
    stats.los_checks += 2 * n as u64;
    let mut goal_edge = vec![f64::INFINITY; n];
    for &(i, d) in &to_t {
        goal_edge[i as usize] = d;
    }
    let pos = |k: u32| -> [f64; 2] {
        if k == s {
            q.start
        } else if k == t {
            q.goal
        } else {
            vg.corners[k as usize]
        }
    };
    let mut gv = vec![f64::INFINITY; n + 2];
    let mut par = vec![u32::MAX; n + 2];
    let mut closed = vec![false; n + 2];
    let mut open = OpenList::default();
    gv[s as usize] = 0.0;
    open.push(key(dist(&q.start, &q.goal), dist(&q.start, &q.goal), s));
    while let Some(top) = open.pop() {
        let k = node_of(top);
        if closed[k as usize] {
            continue;
        }
        if k == t {
            let mut path = vec![q.goal];
            let mut c = par[t as usize];
            while c != s {
                path.push(pos(c));
                c = par[c as usize];
            }
            path.push(q.start);
            path.reverse();
            stats.runtime_s = budget.elapsed();
            return Ok(Plan { path, stats });
        }
        budget.check(stats.expanded)?;
        closed[k as usize] = true;
        stats.expanded += 1;
        let gk = gv[k as usize];
        let mut relax = |j: u32, d: f64, open: &mut OpenList, stats: &mut Stats| {
            let gn = gk + d;
            if gn < gv[j as usize] && !closed[j as usize] {
                gv[j as usize] = gn;
                par[j as usize] = k;
                let h = dist(&pos(j), &q.goal);
                open.push(key(gn + h, h, j));
                stats.generated += 1;
            }
        };
        if k == s {
            for &(j, d) in &from_s {
                relax(j, d, &mut open, &mut stats);
            }
            continue;
        }
        let (a, b) = (vg.adj_start[k as usize], vg.adj_start[k as usize + 1]);
        for &(j, d) in &vg.adj[a as usize..b as usize] {
            relax(j, d, &mut open, &mut stats);
        }
        if goal_edge[k as usize].is_finite() {
            relax(t, goal_edge[k as usize], &mut open, &mut stats);
        }
    }
    stats.runtime_s = budget.elapsed();
    Err(Error::NoPath(format!(
        "goal {:?} is not reachable from start {:?} with clearance 0 ({} nodes expanded)",
        g.to_world(&q.goal),
        g.to_world(&q.start),
        stats.expanded
    )))
}
