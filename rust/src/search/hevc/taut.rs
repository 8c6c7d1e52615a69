//! Post-processing of the few waypoints the search returns: string pulling,
//! and (2D, Δ = 0) tautening within the path's homotopy class.
//!
//! Tautening a bend `b` between `a` and `c` (when `a` does not see `c`):
//! the obstacles inside the triangle `abc` all lie on its `ac` side of the
//! free legs `ab`, `bc`, so the shortest path from `a` to `c` homotopic to
//! `a b c` is the `b`-side boundary of the convex hull of `{a, c}` and those
//! obstacles. Its vertices are convex corners of the obstacle union (an
//! obstacle's extreme points are convex corners; where an obstacle crosses
//! `ac` the hull lies on the other side). So the chain is the gift-wrapping
//! walk from `a` to `c` over the convex corners in the closed triangle,
//! read from the lattice's corner bitset. Every new segment is checked with
//! the certified line of sight before the replacement is accepted, and only
//! when the multi-objective cost does not increase.

use super::lattice::Lattice;
use super::search::Cost;
use crate::grid::Grid;
use crate::los::line_of_sight;
use crate::search::{dist, Stats};

/// Local cost of the polyline `pts` (edges, plus turns at interior points;
/// `pts[0]` / `pts[last]` are context points whose outer edges are not
/// counted when `ctx_l` / `ctx_r`).
fn local_cost<const D: usize>(cost: &Cost<'_, D>, pts: &[[f64; D]], ctx_l: bool, ctx_r: bool) -> f64 {
    let n = pts.len();
    let mut c = 0.0;
    let e0 = if ctx_l { 1 } else { 0 };
    let e1 = if ctx_r { n - 2 } else { n - 1 };
    for i in e0..e1 {
        c += cost.w.alpha * dist(&pts[i], &pts[i + 1]);
        if cost.w.beta > 0.0 {
            c += cost.w.beta * cost.seg_pen(&pts[i], &pts[i + 1]);
        }
    }
    if cost.w.gamma > 0.0 {
        for i in 1..n - 1 {
            c += cost.w.gamma * Cost::<D>::kappa(&pts[i - 1], &pts[i], &pts[i + 1]);
        }
    }
    c
}

/// Cost of `path[i-1 ..= i+1]` with its context, before and after replacing
/// `path[i]` by `mid`.
fn delta_cost<const D: usize>(cost: &Cost<'_, D>, path: &[[f64; D]], i: usize, mid: &[[f64; D]]) -> (f64, f64) {
    let lo = i.saturating_sub(2);
    let hi = (i + 2).min(path.len() - 1);
    let ctx_l = i >= 2;
    let ctx_r = i + 2 < path.len();
    let old: Vec<[f64; D]> = path[lo..=hi].to_vec();
    let mut new: Vec<[f64; D]> = path[lo..i].to_vec();
    new.extend_from_slice(mid);
    new.extend_from_slice(&path[i + 1..=hi]);
    (
        local_cost(cost, &old, ctx_l, ctx_r),
        local_cost(cost, &new, ctx_l, ctx_r),
    )
}

#[inline]
fn cross(o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex corners in the closed triangle `abc` (2D), excluding `a` and `c`.
fn corners_in_triangle<const D: usize>(lat: &Lattice<D>, t: [[f64; 2]; 3], out: &mut Vec<[f64; 2]>) {
    out.clear();
    const EPS: f64 = 1e-9;
    let (w, h) = (lat.grid_shape[0] as f64, lat.grid_shape[D - 1] as f64);
    let xmin = t.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let xmax = t.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let x0 = (xmin - EPS).ceil().max(0.0) as usize;
    let x1 = (xmax + EPS).floor().min(w) as usize;
    for x in x0..=x1 {
        let xf = x as f64;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..3 {
            let (p, q) = (t[k], t[(k + 1) % 3]);
            let (ex0, ex1) = if p[0] <= q[0] { (p[0], q[0]) } else { (q[0], p[0]) };
            if xf < ex0 - EPS || xf > ex1 + EPS {
                continue;
            }
            if (q[0] - p[0]).abs() < EPS {
                lo = lo.min(p[1].min(q[1]));
                hi = hi.max(p[1].max(q[1]));
            } else {
                let s = ((xf - p[0]) / (q[0] - p[0])).clamp(0.0, 1.0);
                let y = p[1] + s * (q[1] - p[1]);
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        if lo > hi {
            continue;
        }
        let y0 = (lo - EPS).ceil().max(0.0) as usize;
        let y1 = (hi + EPS).floor().min(h) as usize;
        if y0 > y1 {
            continue;
        }
        let mut y = y0;
        while y <= y1 {
            let mut bits = lat.corner_window(x, y);
            let span = y1 - y + 1;
            if span < 64 {
                bits &= (1u64 << span) - 1;
            }
            while bits != 0 {
                let k = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let p = [xf, (y + k) as f64];
                if p != t[0] && p != t[2] {
                    out.push(p);
                }
            }
            y += 64;
        }
    }
}

/// The `b`-side convex-hull chain from `a` to `c` over `pts` (interior
/// vertices only), by gift wrapping; `None` if degenerate.
fn hull_chain(a: [f64; 2], b: [f64; 2], c: [f64; 2], pts: &[[f64; 2]]) -> Option<Vec<[f64; 2]>> {
    let side = cross(&a, &c, &b);
    if side.abs() < 1e-12 {
        return None;
    }
    let sg = side.signum();
    let mut chain = Vec::new();
    let mut q = a;
    for _ in 0..pts.len() + 2 {
        let mut r = c;
        for p in pts.iter() {
            if *p == q {
                continue;
            }
            let cr = sg * cross(&q, &r, p);
            let better = if cr > 1e-9 {
                true
            } else if cr.abs() <= 1e-9 {
                // collinear: same direction and farther
                let dot = (p[0] - q[0]) * (r[0] - q[0]) + (p[1] - q[1]) * (r[1] - q[1]);
                dot > 0.0 && dist(&q, p) > dist(&q, &r) + 1e-12
            } else {
                false
            };
            if better {
                r = *p;
            }
        }
        if r == c {
            return Some(chain);
        }
        chain.push(r);
        q = r;
    }
    None
}

/// String pulling, plus (2D, Δ = 0, `tauten`) hull tautening of every bend.
pub(super) fn refine<const D: usize>(
    g: &Grid<D>,
    lat: &Lattice<D>,
    cost: &Cost<'_, D>,
    delta: f64,
    mut path: Vec<[f64; D]>,
    tauten: bool,
    stats: &mut Stats,
) -> Vec<[f64; D]> {
    let tauten = tauten && D == 2 && delta == 0.0;
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let to2 = |p: &[f64; D]| [p[0], p[D - 1]];
    let from2 = |p: &[f64; 2]| {
        let mut u = [0.0; D];
        u[0] = p[0];
        u[D - 1] = p[1];
        u
    };
    for _pass in 0..16 {
        let mut changed = false;
        let mut i = 1;
        while i + 1 < path.len() {
            let (old, new) = delta_cost(cost, &path, i, &[]);
            if new <= old + 1e-12 * (1.0 + old) && {
                stats.los_checks += 1;
                line_of_sight(g, &path[i - 1], &path[i + 1], delta)
            } {
                path.remove(i);
                changed = true;
                continue;
            }
            if tauten {
                let (a, b, c) = (to2(&path[i - 1]), to2(&path[i]), to2(&path[i + 1]));
                corners_in_triangle(lat, [a, b, c], &mut pts);
                if let Some(chain) = hull_chain(a, b, c, &pts) {
                    if !(chain.len() == 1 && chain[0] == b) {
                        let mid: Vec<[f64; D]> = chain.iter().map(from2).collect();
                        let (old, new) = delta_cost(cost, &path, i, &mid);
                        if new < old - 1e-12 * (1.0 + old) {
                            let mut ok = true;
                            let mut prev = path[i - 1];
                            for p in mid.iter().chain(std::iter::once(&path[i + 1])) {
                                stats.los_checks += 1;
                                if !line_of_sight(g, &prev, p, delta) {
                                    ok = false;
                                    break;
                                }
                                prev = *p;
                            }
                            if ok {
                                path.splice(i..i + 1, mid.iter().cloned());
                                changed = true;
                                continue;
                            }
                        }
                    }
                }
            }
            i += 1;
        }
        if !changed {
            break;
        }
    }
    path
}
