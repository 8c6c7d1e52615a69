//! Post-processing of the few waypoints the search returns: string pulling,
//! and (2D) tautening within the path's homotopy class.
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
//!
//! At Δ > 0 the obstacles are inflated by Δ (rounded corners) and a
//! polyline cannot bend exactly on them; the candidates are the convex
//! corners moved away from their blocked cell by Δ on both axes (distance
//! Δ√2, which keeps the margin for turns up to 90° bending there). The
//! chain is then only an approximation of the taut path; the line of sight
//! decides whether it is kept.

use super::lattice::Lattice;
use super::search::Cost;
use crate::grid::Grid;
use crate::los::line_of_sight;
use crate::search::{dist, Stats};

/// Waypoints with their cached edge penalties (`pen[i]` for `path[i] → path[i+1]`).
struct Poly<const D: usize> {
    path: Vec<[f64; D]>,
    pen: Vec<f64>,
}

impl<const D: usize> Poly<D> {
    fn pen(&mut self, cost: &Cost<'_, D>, i: usize) -> f64 {
        if self.pen[i].is_nan() {
            self.pen[i] = cost.seg_pen(&self.path[i], &self.path[i + 1]);
        }
        self.pen[i]
    }

    /// Costs of `path[i-1 ..= i+1]` before and after replacing `path[i]` by
    /// `mid`, without the new edges' clearance penalties (so `new` is a
    /// lower bound), and the new polyline `path[i-1], mid.., path[i+1]`.
    fn costs(
        &mut self,
        cost: &Cost<'_, D>,
        i: usize,
        mid: &[[f64; D]],
    ) -> (f64, f64, Vec<[f64; D]>) {
        let w = cost.w;
        let turn = |a: &[f64; D], b: &[f64; D], c: &[f64; D]| {
            if w.gamma > 0.0 {
                w.gamma * Cost::<D>::kappa(a, b, c)
            } else {
                0.0
            }
        };
        // old: edges i-1 -> i -> i+1, turns at i-1, i, i+1
        let (oldp0, oldp1) = if w.beta > 0.0 {
            (self.pen(cost, i - 1), self.pen(cost, i))
        } else {
            (0.0, 0.0)
        };
        let p = &self.path;
        let mut old =
            w.alpha * (dist(&p[i - 1], &p[i]) + dist(&p[i], &p[i + 1])) + w.beta * (oldp0 + oldp1);
        if i >= 2 {
            old += turn(&p[i - 2], &p[i - 1], &p[i]);
        }
        old += turn(&p[i - 1], &p[i], &p[i + 1]);
        if i + 2 < p.len() {
            old += turn(&p[i], &p[i + 1], &p[i + 2]);
        }
        let mut seq: Vec<[f64; D]> = Vec::with_capacity(mid.len() + 2);
        seq.push(p[i - 1]);
        seq.extend_from_slice(mid);
        seq.push(p[i + 1]);
        let mut new = 0.0;
        for k in 0..seq.len() - 1 {
            new += w.alpha * dist(&seq[k], &seq[k + 1]);
        }
        for k in 1..seq.len() - 1 {
            new += turn(&seq[k - 1], &seq[k], &seq[k + 1]);
        }
        if i >= 2 {
            new += turn(&p[i - 2], &p[i - 1], &seq[1]);
        }
        if i + 2 < p.len() {
            new += turn(&seq[seq.len() - 2], &p[i + 1], &p[i + 2]);
        }
        (old, new, seq)
    }

    /// Replaces `path[i]` by `mid` when the cost does not increase
    /// (`strict`: decreases) and every new segment is in certified sight;
    /// checks in order of cost: bound without penalties, line of sight,
    /// penalties.
    #[allow(clippy::too_many_arguments)]
    fn try_replace(
        &mut self,
        g: &Grid<D>,
        cost: &Cost<'_, D>,
        delta: f64,
        i: usize,
        mid: &[[f64; D]],
        strict: bool,
        stats: &mut Stats,
    ) -> bool {
        let (old, mut new, seq) = self.costs(cost, i, mid);
        let tol = 1e-12 * (1.0 + old);
        let ok = |new: f64| {
            if strict {
                new < old - tol
            } else {
                new <= old + tol
            }
        };
        if !ok(new) {
            return false;
        }
        for k in 0..seq.len() - 1 {
            stats.los_checks += 1;
            if !line_of_sight(g, &seq[k], &seq[k + 1], delta) {
                return false;
            }
        }
        if cost.w.beta > 0.0 {
            for k in 0..seq.len() - 1 {
                new += cost.w.beta * cost.seg_pen(&seq[k], &seq[k + 1]);
            }
            if !ok(new) {
                return false;
            }
        }
        self.replace(i, mid);
        true
    }

    fn replace(&mut self, i: usize, mid: &[[f64; D]]) {
        self.path.splice(i..i + 1, mid.iter().cloned());
        // edges i-1 .. i-1+mid.len() are new
        self.pen
            .splice(i - 1..i + 1, std::iter::repeat_n(f64::NAN, mid.len() + 1));
    }
}

#[inline]
fn cross(o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether `p` lies in the closed triangle `t`.
#[inline]
fn in_triangle(t: &[[f64; 2]; 3], p: &[f64; 2]) -> bool {
    let c0 = cross(&t[0], &t[1], p);
    let c1 = cross(&t[1], &t[2], p);
    let c2 = cross(&t[2], &t[0], p);
    let e = 1e-9;
    (c0 >= -e && c1 >= -e && c2 >= -e) || (c0 <= e && c1 <= e && c2 <= e)
}

/// Candidate bend points in the closed triangle `t = abc` (2D), excluding
/// `a` and `c`: the convex obstacle corners (Δ = 0), or each convex corner
/// moved away from its blocked cell by Δ along both axes (Δ > 0; the point
/// at distance Δ√2, from which a turn of up to 90° keeps the margin).
fn corners_in_triangle<const D: usize>(
    g: &Grid<D>,
    lat: &Lattice<D>,
    t: [[f64; 2]; 3],
    delta: f64,
    out: &mut Vec<[f64; 2]>,
) {
    out.clear();
    const EPS: f64 = 1e-9;
    let grow = if delta > 0.0 { delta + 1.0 } else { 0.0 };
    let (w, h) = (lat.grid_shape[0] as f64, lat.grid_shape[D - 1] as f64);
    let xmin = t.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - grow;
    let xmax = t.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + grow;
    let ymin_all = t.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min) - grow;
    let ymax_all = t.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max) + grow;
    let x0 = (xmin - EPS).ceil().max(0.0) as usize;
    let x1 = (xmax + EPS).floor().min(w) as usize;
    for x in x0..=x1 {
        let xf = x as f64;
        let (lo, hi) = if delta > 0.0 {
            (ymin_all, ymax_all)
        } else {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..3 {
                let (p, q) = (t[k], t[(k + 1) % 3]);
                let (ex0, ex1) = if p[0] <= q[0] {
                    (p[0], q[0])
                } else {
                    (q[0], p[0])
                };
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
            (lo, hi)
        };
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
                let yf = (y + k) as f64;
                let p = if delta > 0.0 {
                    // the one blocked cell around the corner
                    let (xi, yi) = (x as i64, (y + k) as i64);
                    let mut s = [0.0f64; 2];
                    for (cx, sx) in [(xi - 1, -1.0), (xi, 1.0)] {
                        for (cy, sy) in [(yi - 1, -1.0), (yi, 1.0)] {
                            let mut c = [0i64; D];
                            c[0] = cx;
                            c[D - 1] = cy;
                            if g.blocked(c) {
                                s = [sx, sy];
                            }
                        }
                    }
                    let o = [xf - delta * s[0], yf - delta * s[1]];
                    if !in_triangle(&t, &o) {
                        continue;
                    }
                    o
                } else {
                    [xf, yf]
                };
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
    path: Vec<[f64; D]>,
    tauten: bool,
    stats: &mut Stats,
) -> Vec<[f64; D]> {
    let tauten = tauten && D == 2;
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let to2 = |p: &[f64; D]| [p[0], p[D - 1]];
    let from2 = |p: &[f64; 2]| {
        let mut u = [0.0; D];
        u[0] = p[0];
        u[D - 1] = p[1];
        u
    };
    let n = path.len();
    let mut poly = Poly {
        path,
        pen: vec![f64::NAN; n.saturating_sub(1)],
    };
    for _pass in 0..16 {
        let mut changed = false;
        let mut i = 1;
        while i + 1 < poly.path.len() {
            if poly.try_replace(g, cost, delta, i, &[], false, stats) {
                changed = true;
                continue;
            }
            if tauten {
                let (a, b, c) = (
                    to2(&poly.path[i - 1]),
                    to2(&poly.path[i]),
                    to2(&poly.path[i + 1]),
                );
                corners_in_triangle(g, lat, [a, b, c], delta, &mut pts);
                if let Some(chain) = hull_chain(a, b, c, &pts) {
                    if !(chain.len() == 1 && chain[0] == b) {
                        let mid: Vec<[f64; D]> = chain.iter().map(from2).collect();
                        if poly.try_replace(g, cost, delta, i, &mid, true, stats) {
                            changed = true;
                            continue;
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
    poly.path
}
