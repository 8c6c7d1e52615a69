//! Exact clearance: the distance D from points and segments to the obstacle
//! set O (closed occupied boxes plus everything outside the grid).
//!
//! All functions work in cell units. They enumerate the occupied *runs*
//! (maximal boxes along the last axis, see [`Grid`]) whose distance can
//! still beat the best value found so far, nearest pillars first, so the
//! cost grows with the answer (O(D^(d-1)) pillars) rather than with the grid.
//! A `cap` bounds the work further: results are `min(D, cap)`, which is all
//! a Δ test needs.
//!
//! The segment–box distance is computed exactly: the squared distance from
//! `p + t·d` to a box is a convex piecewise-quadratic function of `t` with at
//! most `2·D` breakpoints, minimised piece by piece in closed form.

use crate::grid::Grid;

/// Distance from `u` to the outside of the grid box `[0, n]`, and the nearest
/// point on the boundary. Zero for points on or outside the boundary.
#[inline]
fn outside_distance<const D: usize>(g: &Grid<D>, u: &[f64; D]) -> (f64, [f64; D]) {
    let shape = g.shape();
    let mut best = f64::INFINITY;
    let mut near = *u;
    for a in 0..D {
        let n = shape[a] as f64;
        if !(u[a] > 0.0 && u[a] < n) {
            let mut p = *u;
            for (b, pb) in p.iter_mut().enumerate() {
                *pb = pb.clamp(0.0, shape[b] as f64);
            }
            return (0.0, p);
        }
        if u[a] < best {
            best = u[a];
            near = *u;
            near[a] = 0.0;
        }
        if n - u[a] < best {
            best = n - u[a];
            near = *u;
            near[a] = n;
        }
    }
    (best, near)
}

/// Gap from coordinate `x` to the interval `[lo, hi]`.
#[inline]
fn gap(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo - x
    } else if x > hi {
        x - hi
    } else {
        0.0
    }
}

/// Smallest cap the searches use: squares of smaller values would underflow
/// (a cap of 1e-300 cells squared is 0, and every run would be pruned).
const MIN_CAP: f64 = 1e-150;

/// Exact `min(D(u), max(cap, 1e-150))` for a point in cell units, with the
/// nearest point of O when it is closer than that cap (otherwise `None`).
pub fn point_clearance<const D: usize>(
    g: &Grid<D>,
    u: &[f64; D],
    cap: f64,
) -> (f64, Option<[f64; D]>) {
    let cap = cap.max(MIN_CAP);
    let (d_out, near_out) = outside_distance(g, u);
    let mut best_sq = cap * cap;
    let mut near = None;
    if d_out < cap {
        best_sq = d_out * d_out;
        near = Some(near_out);
    }
    if best_sq == 0.0 {
        return (0.0, near);
    }
    let mut lo = [0.0; D];
    let mut hi = [0.0; D];
    point_visit(g, u, 0, 0, 0.0, &mut lo, &mut hi, &mut best_sq, &mut near);
    (best_sq.sqrt(), near)
}

/// Recursive pillar enumeration for [`point_clearance`]: axis `a` walks
/// outward from the cell under the point in both directions, stopping each
/// side as soon as the partial squared gap reaches the best found.
#[allow(clippy::too_many_arguments)]
fn point_visit<const D: usize>(
    g: &Grid<D>,
    u: &[f64; D],
    a: usize,
    pillar: usize,
    partial: f64,
    lo: &mut [f64; D],
    hi: &mut [f64; D],
    best_sq: &mut f64,
    near: &mut Option<[f64; D]>,
) {
    let shape = g.shape();
    if a == D - 1 {
        let runs = g.pillar_runs(pillar);
        if runs.is_empty() {
            return;
        }
        let z = u[a];
        let k = runs.partition_point(|r| (r[1] as f64) < z);
        let mut consider = |r: &[u32; 2]| {
            let (za, zb) = (r[0] as f64, r[1] as f64);
            let gz = gap(z, za, zb);
            let tot = partial + gz * gz;
            if tot < *best_sq {
                *best_sq = tot;
                let mut p = [0.0; D];
                for b in 0..D - 1 {
                    p[b] = u[b].clamp(lo[b], hi[b]);
                }
                p[D - 1] = z.clamp(za, zb);
                *near = Some(p);
            }
        };
        if k < runs.len() {
            consider(&runs[k]);
        }
        if k > 0 {
            consider(&runs[k - 1]);
        }
        return;
    }
    let n = shape[a] as i64;
    let c = (u[a].floor() as i64).clamp(0, n - 1);
    let stride = g.strides()[a] / shape[D - 1];
    let mut visit = |i: i64, best_sq: &mut f64, near: &mut Option<[f64; D]>| -> bool {
        let (ca, cb) = (i as f64, i as f64 + 1.0);
        let ga = gap(u[a], ca, cb);
        let part = partial + ga * ga;
        if part >= *best_sq {
            return false;
        }
        lo[a] = ca;
        hi[a] = cb;
        point_visit(
            g,
            u,
            a + 1,
            pillar + i as usize * stride,
            part,
            lo,
            hi,
            best_sq,
            near,
        );
        true
    };
    visit(c, best_sq, near);
    let mut i = c + 1;
    while i < n && visit(i, best_sq, near) {
        i += 1;
    }
    let mut i = c - 1;
    while i >= 0 && visit(i, best_sq, near) {
        i -= 1;
    }
}

/// Squared distance from the segment `p + t·d`, `t ∈ [t0, t1]`, to the box
/// `[lo, hi]`, exact; returns `(dist², t*)`.
pub fn segment_box_sq<const D: usize>(
    p: &[f64; D],
    d: &[f64; D],
    lo: &[f64; D],
    hi: &[f64; D],
    t0: f64,
    t1: f64,
) -> (f64, f64) {
    let eval = |t: f64| -> f64 {
        let mut s = 0.0;
        for a in 0..D {
            let g = gap(p[a] + t * d[a], lo[a], hi[a]);
            s += g * g;
        }
        s
    };
    // Breakpoints where an axis enters or leaves its slab.
    let mut bp = [0.0f64; 8];
    let mut nb = 0;
    bp[nb] = t0;
    nb += 1;
    for a in 0..D {
        if d[a] != 0.0 {
            for bound in [lo[a], hi[a]] {
                let t = (bound - p[a]) / d[a];
                if t > t0 && t < t1 {
                    bp[nb] = t;
                    nb += 1;
                }
            }
        }
    }
    bp[nb] = t1;
    nb += 1;
    let bp = &mut bp[..nb];
    bp.sort_unstable_by(|x, y| x.total_cmp(y));
    let mut best = (eval(t0), t0);
    let e1 = eval(t1);
    if e1 < best.0 {
        best = (e1, t1);
    }
    for w in bp.windows(2) {
        let (s0, s1) = (w[0], w[1]);
        if s1 <= s0 {
            continue;
        }
        let m = 0.5 * (s0 + s1);
        // On this piece the active axes and their bounds are fixed: minimise
        // sum (p_a + t d_a - b_a)^2 in closed form.
        let (mut num, mut den) = (0.0, 0.0);
        for a in 0..D {
            let x = p[a] + m * d[a];
            let b = if x < lo[a] {
                lo[a]
            } else if x > hi[a] {
                hi[a]
            } else {
                continue;
            };
            num += d[a] * (b - p[a]);
            den += d[a] * d[a];
        }
        if den > 0.0 {
            let t = (num / den).clamp(s0, s1);
            let e = eval(t);
            if e < best.0 {
                best = (e, t);
            }
        }
        if best.0 == 0.0 {
            break;
        }
    }
    best
}

/// State of one segment query.
struct SegQuery<'a, const D: usize> {
    g: &'a Grid<D>,
    p: [f64; D],
    d: [f64; D],
    best_sq: f64,
    /// Stop as soon as `best_sq < stop_sq` (a Δ test only needs a witness).
    stop_sq: f64,
    lo: [f64; D],
    hi: [f64; D],
    /// Collect mode: every run box within `sqrt(best_sq)` (kept fixed) is
    /// pushed here instead of lowering `best_sq`.
    sink: Option<Vec<RunBox<D>>>,
}

/// An occupied run as a closed box `[lo, hi]` in cell units (integer bounds).
pub type RunBox<const D: usize> = ([f64; D], [f64; D]);

impl<'a, const D: usize> SegQuery<'a, D> {
    fn new(
        g: &'a Grid<D>,
        p: &[f64; D],
        q: &[f64; D],
        best_sq: f64,
        stop_sq: f64,
        sink: Option<Vec<RunBox<D>>>,
    ) -> Self {
        Self {
            g,
            p: *p,
            d: std::array::from_fn(|a| q[a] - p[a]),
            best_sq,
            stop_sq,
            lo: [0.0; D],
            hi: [0.0; D],
            sink,
        }
    }

    fn done(&self) -> bool {
        self.best_sq < self.stop_sq
    }

    /// Visit axis `a` for the parameter range `[t0, t1]` of the segment that
    /// can still come within `sqrt(best_sq)` of cells already fixed on the
    /// previous axes.
    fn visit(&mut self, a: usize, pillar: usize, t0: f64, t1: f64) {
        let r = self.best_sq.sqrt();
        let (x0, x1) = (self.p[a] + t0 * self.d[a], self.p[a] + t1 * self.d[a]);
        let (xlo, xhi) = if x0 <= x1 { (x0, x1) } else { (x1, x0) };
        let shape = self.g.shape();
        if a == D - 1 {
            let runs = self.g.pillar_runs(pillar);
            if runs.is_empty() {
                return;
            }
            let (zlo, zhi) = (xlo - r, xhi + r);
            let mut k = runs.partition_point(|run| (run[1] as f64) < zlo);
            while k < runs.len() && (runs[k][0] as f64) <= zhi {
                self.lo[a] = runs[k][0] as f64;
                self.hi[a] = runs[k][1] as f64;
                let (e, _) = segment_box_sq(&self.p, &self.d, &self.lo, &self.hi, 0.0, 1.0);
                if let Some(sink) = self.sink.as_mut() {
                    if e <= self.best_sq {
                        sink.push((self.lo, self.hi));
                    }
                } else if e < self.best_sq {
                    self.best_sq = e;
                    if self.done() {
                        return;
                    }
                }
                k += 1;
            }
            return;
        }
        let n = shape[a] as i64;
        let i_lo = ((xlo - r).floor() as i64).max(0);
        let i_hi = ((xhi + r).floor() as i64).min(n - 1);
        let stride = self.g.strides()[a] / shape[D - 1];
        let mut i = i_lo;
        while i <= i_hi {
            let r = self.best_sq.sqrt();
            let (ca, cb) = (i as f64 - r, i as f64 + 1.0 + r);
            // Parameter range where the segment is within r of slab i on axis a.
            let (s0, s1) = if self.d[a] == 0.0 {
                if self.p[a] >= ca && self.p[a] <= cb {
                    (t0, t1)
                } else {
                    (1.0, 0.0)
                }
            } else {
                let ta = (ca - self.p[a]) / self.d[a];
                let tb = (cb - self.p[a]) / self.d[a];
                let (ta, tb) = if ta <= tb { (ta, tb) } else { (tb, ta) };
                (ta.max(t0), tb.min(t1))
            };
            if s0 <= s1 {
                self.lo[a] = i as f64;
                self.hi[a] = i as f64 + 1.0;
                self.visit(a + 1, pillar + i as usize * stride, s0, s1);
                if self.done() {
                    return;
                }
            }
            i += 1;
        }
    }
}

/// Exact `min(min_t D(p + t(q - p)), max(cap, 1e-150))` over the segment
/// `p → q`, cell units. With `stop_below = Some(s)` the search returns early (with some
/// value `< s`) as soon as it proves the minimum is below `s`.
pub fn segment_clearance_capped<const D: usize>(
    g: &Grid<D>,
    p: &[f64; D],
    q: &[f64; D],
    cap: f64,
    stop_below: Option<f64>,
) -> f64 {
    let (op, _) = outside_distance(g, p);
    let (oq, _) = outside_distance(g, q);
    // D to the outside is concave along a segment inside the box: its minimum
    // is at an endpoint.
    let mut best = cap.max(MIN_CAP).min(op).min(oq);
    let stop = stop_below.unwrap_or(0.0);
    if best <= 0.0 || best < stop {
        return best.max(0.0);
    }
    let mut sq = SegQuery::new(g, p, q, best * best, stop * stop, None);
    sq.visit(0, 0, 0.0, 1.0);
    best = sq.best_sq.sqrt();
    best
}

/// Every occupied run box whose (floating-point) distance to the segment
/// `p → q` is at most `r`, cell units. The grid's outside is not included.
pub fn segment_runs_within<const D: usize>(
    g: &Grid<D>,
    p: &[f64; D],
    q: &[f64; D],
    r: f64,
) -> Vec<RunBox<D>> {
    let mut sq = SegQuery::new(g, p, q, r * r, 0.0, Some(Vec::new()));
    sq.visit(0, 0, 0.0, 1.0);
    sq.sink.unwrap_or_default()
}

/// Exact minimum of D along the segment `p → q` (cell units).
///
/// A first pass samples exact point clearances along the segment to obtain a
/// tight upper bound, which keeps the enumerated capsule thin.
pub fn segment_clearance<const D: usize>(g: &Grid<D>, p: &[f64; D], q: &[f64; D]) -> f64 {
    let mut len = 0.0;
    for a in 0..D {
        len += (q[a] - p[a]) * (q[a] - p[a]);
    }
    let len = len.sqrt();
    let mut ub = point_clearance(g, p, f64::INFINITY)
        .0
        .min(point_clearance(g, q, f64::INFINITY).0);
    let n = (len.ceil() as usize).clamp(1, 256);
    for k in 1..n {
        let t = k as f64 / n as f64;
        let mut x = [0.0; D];
        for a in 0..D {
            x[a] = p[a] + t * (q[a] - p[a]);
        }
        ub = point_clearance(g, &x, ub).0;
    }
    // The capsule search only improves on ub; nudge it up so that a box at
    // exactly ub is enumerated (the search keeps strict improvements).
    segment_clearance_capped(g, p, q, ub * (1.0 + 1e-12) + 1e-300, None).min(ub)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testutil::lcg;

    fn brute_point<const D: usize>(g: &Grid<D>, u: &[f64; D]) -> f64 {
        let mut best = outside_distance(g, u).0;
        for k in 0..g.len() {
            if g.occupancy()[k] {
                let c = g.cell_of_index(k);
                let mut s = 0.0;
                for a in 0..D {
                    let x = gap(u[a], c[a] as f64, c[a] as f64 + 1.0);
                    s += x * x;
                }
                best = best.min(s.sqrt());
            }
        }
        best
    }

    fn brute_segment<const D: usize>(g: &Grid<D>, p: &[f64; D], q: &[f64; D]) -> f64 {
        // dense sampling gives an upper bound within len/n of the truth
        let n = 4000;
        let mut best = f64::INFINITY;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let mut x = [0.0; D];
            for a in 0..D {
                x[a] = p[a] + t * (q[a] - p[a]);
            }
            best = best.min(brute_point(g, &x));
        }
        best
    }

    fn random_grid<const D: usize>(shape: [usize; D], density: f64, seed: u64) -> Grid<D> {
        let mut s = seed;
        let n: usize = shape.iter().product();
        let occ = (0..n).map(|_| lcg(&mut s) < density).collect();
        Grid::new(occ, shape, 1.0, [0.0; D]).unwrap()
    }

    #[test]
    fn point_matches_brute_force_2d_3d() {
        let mut s = 7u64;
        let g2 = random_grid([13, 9], 0.15, 1);
        let g3 = random_grid([7, 6, 8], 0.08, 2);
        for _ in 0..400 {
            let u = [lcg(&mut s) * 13.0, lcg(&mut s) * 9.0];
            let (d, near) = point_clearance(&g2, &u, f64::INFINITY);
            assert!((d - brute_point(&g2, &u)).abs() < 1e-12);
            let near = near.unwrap();
            let dn = ((near[0] - u[0]).powi(2) + (near[1] - u[1]).powi(2)).sqrt();
            assert!((dn - d).abs() < 1e-12);
            let v = [lcg(&mut s) * 7.0, lcg(&mut s) * 6.0, lcg(&mut s) * 8.0];
            let (d3, _) = point_clearance(&g3, &v, f64::INFINITY);
            assert!((d3 - brute_point(&g3, &v)).abs() < 1e-12);
            let (dc, _) = point_clearance(&g3, &v, 0.7);
            assert!((dc - d3.min(0.7)).abs() < 1e-12);
        }
    }

    #[test]
    fn segment_box_distance_closed_form() {
        // segment from (-2, 0.5) to (2, 3): passes above the unit box? check vs sampling
        let lo = [0.0, 0.0];
        let hi = [1.0, 1.0];
        let mut s = 3u64;
        for _ in 0..500 {
            let p = [lcg(&mut s) * 6.0 - 3.0, lcg(&mut s) * 6.0 - 3.0];
            let q = [lcg(&mut s) * 6.0 - 3.0, lcg(&mut s) * 6.0 - 3.0];
            let d = [q[0] - p[0], q[1] - p[1]];
            let (e, _) = segment_box_sq(&p, &d, &lo, &hi, 0.0, 1.0);
            let mut best = f64::INFINITY;
            for k in 0..=20000 {
                let t = k as f64 / 20000.0;
                let x = [p[0] + t * d[0], p[1] + t * d[1]];
                let g0 = gap(x[0], 0.0, 1.0);
                let g1 = gap(x[1], 0.0, 1.0);
                best = best.min(g0 * g0 + g1 * g1);
            }
            assert!(e <= best + 1e-12, "{e} > {best}");
            assert!(best.sqrt() - e.sqrt() < 1e-3);
        }
    }

    #[test]
    fn segment_matches_sampling() {
        let mut s = 11u64;
        let g2 = random_grid([15, 12], 0.12, 5);
        let g3 = random_grid([6, 7, 6], 0.06, 6);
        for _ in 0..60 {
            let p = [lcg(&mut s) * 15.0, lcg(&mut s) * 12.0];
            let q = [lcg(&mut s) * 15.0, lcg(&mut s) * 12.0];
            let d = segment_clearance(&g2, &p, &q);
            let b = brute_segment(&g2, &p, &q);
            assert!(d <= b + 1e-12 && b - d < 0.01, "{d} vs {b}");
            let p3 = [lcg(&mut s) * 6.0, lcg(&mut s) * 7.0, lcg(&mut s) * 6.0];
            let q3 = [lcg(&mut s) * 6.0, lcg(&mut s) * 7.0, lcg(&mut s) * 6.0];
            let d3 = segment_clearance(&g3, &p3, &q3);
            let b3 = brute_segment(&g3, &p3, &q3);
            assert!(d3 <= b3 + 1e-12 && b3 - d3 < 0.01, "{d3} vs {b3}");
        }
    }
}
