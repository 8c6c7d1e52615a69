//! World-coordinate certificates: the float waypoints a user receives are
//! Δ-safe exactly, not merely in cell units.
//!
//! Planners certify paths in cell units on the half-cell lattice; returned
//! waypoints are the floats nearest to `origin + u·resolution`. A path that
//! hugs Δ (or, at Δ = 0, touches an obstacle) can come back an ulp on the
//! wrong side. This module decides exactly whether a float segment is
//! Δ-safe, and [`certify_path`] moves waypoints by single ulps onto the safe
//! side where rounding put them on the wrong one.
//!
//! A segment goes through up to three tests, cheapest first:
//! 1. the exact clearance code (`clearance.rs`) in cell units with a
//!    rounding bound of `ERR·(|u|max + δ + 1)` cells added or subtracted:
//!    this decides every segment whose clearance is not within ~1e-13
//!    relative of Δ (at Δ = 0: every segment that does not touch O, and every
//!    one that runs deep through an occupied cell);
//! 2. at Δ = 0, when both end points lie exactly on the half-cell lattice,
//!    the cell-unit line of sight, which is exact there (`los.rs`);
//! 3. rational predicates (`exact.rs`): Δ > 0, the exact segment–box
//!    distance to every occupied run within Δ plus the bound; Δ = 0, the
//!    point-by-point rule on the parameter ranges where the segment comes
//!    within the bound of an obstacle (elsewhere test 1 already decided).
//!
//! When rounding left a segment unsafe, [`certify_path`] tries the floats
//! within one ulp per axis of its free waypoints (pointing away from the
//! obstacles first), then a free copy of a pinned end and halved segments,
//! within a budget of segment checks.
//!
//! The minimum clearance reported with a certified path is a lower bound of
//! the exact one: the float value less the rounding bound, or Δ where the
//! exact test proved D ≥ Δ.

use std::cell::OnceCell;

use crate::clearance::{
    point_clearance, segment_clearance, segment_clearance_capped, segment_runs_within,
};
use crate::exact::{self, Frame, Q};
use crate::grid::Grid;
use crate::los::los_zero;

/// Rounding bound of the floating-point test, relative to the magnitude of
/// the cell-unit coordinates: 2⁻⁴⁶ ≈ 1.4e-14 (about 128 ulps; the
/// conversion and the distance evaluation lose a few).
pub const ERR: f64 = 1.0 / (1u64 << 46) as f64;

/// A segment verdict: whether it is Δ-safe, and a lower bound of its exact
/// minimum clearance (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// The segment is Δ-safe (exactly).
    pub safe: bool,
    /// A lower bound of the exact minimum of D over the segment, metres.
    pub lower: f64,
}

/// One end of a segment: its world float, the axes snapped onto the
/// half-cell lattice (Δ = 0 line of sight), and its exact value on demand.
pub struct End<const D: usize> {
    world: [f64; D],
    /// Cell units (approximate unless on the lattice).
    cells: [f64; D],
    /// Per axis, `Some(k2)` when the point is the lattice value `k2 / 2`.
    snapped: [Option<i64>; D],
    exact: OnceCell<[Q; D]>,
}

impl<const D: usize> End<D> {
    fn exact(&self, frame: &Frame<D>) -> &[Q; D] {
        self.exact.get_or_init(|| {
            std::array::from_fn(|a| match self.snapped[a] {
                Some(k2) => (frame.plane(a, k2) + frame.plane(a, 0)) / Q::from_integer(2.into()),
                None => exact::q(self.world[a]),
            })
        })
    }
}

/// Checks segments of one grid at one margin Δ (metres).
pub struct Certifier<'g, const D: usize> {
    g: &'g Grid<D>,
    delta: f64,
    delta_cells: f64,
    exact: OnceCell<(Frame<D>, Q)>,
}

impl<'g, const D: usize> Certifier<'g, D> {
    /// A certifier for margin `delta` metres (finite, ≥ 0).
    pub fn new(g: &'g Grid<D>, delta: f64) -> Self {
        Self {
            g,
            delta,
            delta_cells: delta / g.resolution(),
            exact: OnceCell::new(),
        }
    }

    fn frame(&self) -> &(Frame<D>, Q) {
        self.exact.get_or_init(|| {
            let d = exact::q(self.delta);
            (Frame::new(self.g), &d * &d)
        })
    }

    /// The end for float world point `x`.
    pub fn end(&self, x: &[f64; D]) -> End<D> {
        End {
            world: *x,
            cells: self.g.to_cell_units(x),
            snapped: [None; D],
            exact: OnceCell::new(),
        }
    }

    /// The end for `x` with coordinates within the snapping tolerance of
    /// the half-cell lattice moved onto it.
    pub fn snapped_end(&self, x: &[f64; D]) -> End<D> {
        let raw = self.g.to_cell_units(x);
        let cells = self.g.to_cell_units_snapped(x);
        End {
            world: *x,
            cells,
            snapped: std::array::from_fn(|a| {
                let k2 = cells[a] * 2.0;
                (cells[a] != raw[a] || k2 == k2.round()).then_some(k2 as i64)
            }),
            exact: OnceCell::new(),
        }
    }

    /// Verdict for the segment between two float world points, with the
    /// lower bound of its clearance.
    pub fn segment(&self, p: &[f64; D], q: &[f64; D]) -> Verdict {
        self.check(&self.end(p), &self.end(q), true)
    }

    /// Verdict for the segment `a → b`; without `want_lower` the float test
    /// stops as soon as it can decide (then `lower` is only a bound of
    /// `min(D, Δ + ε)`).
    pub fn check(&self, a: &End<D>, b: &End<D>, want_lower: bool) -> Verdict {
        let g = self.g;
        let s = g.resolution();
        let (up, uq) = (&a.cells, &b.cells);
        let degenerate = a.world == b.world && a.snapped == b.snapped;
        let mut m: f64 = 1.0 + self.delta_cells;
        for x in up.iter().chain(uq.iter()) {
            m = m.max(x.abs() + 1.0 + self.delta_cells);
        }
        let err = ERR * m;
        let dc = if degenerate {
            point_clearance(g, up, f64::INFINITY).0
        } else if want_lower {
            segment_clearance(g, up, uq)
        } else {
            let (cap, stop) = (self.delta_cells + 4.0 * err, self.delta_cells - 2.0 * err);
            segment_clearance_capped(g, up, uq, cap, Some(stop.max(0.0)))
        };
        let lower = ((dc - err) * s * (1.0 - 4.0 * f64::EPSILON)).max(0.0);
        let verdict = |safe: bool, lower: f64| Verdict { safe, lower };
        if self.delta > 0.0 {
            if lower >= self.delta {
                return verdict(true, lower);
            }
            if (dc + err) * s * (1.0 + 4.0 * f64::EPSILON) < self.delta {
                return verdict(false, lower);
            }
            let safe = self.exact_positive(a, b, self.delta_cells + 2.0 * err);
            return verdict(safe, if safe { lower.max(self.delta) } else { lower });
        }
        if dc - err > 0.0 {
            return verdict(true, lower);
        }
        if self.enters_deeply(a, b, 4.0 * err) {
            return verdict(false, 0.0);
        }
        if let (Some(la), Some(lb)) = (self.lattice(a), self.lattice(b)) {
            return verdict(los_zero(g, &la, &lb), 0.0);
        }
        let (frame, _) = self.frame();
        if degenerate {
            return verdict(exact::point_valid_zero(g, frame, a.exact(frame)), 0.0);
        }
        let ranges = self.contact_ranges(a, b, 8.0 * err);
        let (pa, pb) = (a.exact(frame), b.exact(frame));
        verdict(exact::segment_valid_zero(g, frame, pa, pb, &ranges), 0.0)
    }

    /// The parameter ranges (exact, from floats) where the segment comes within
    /// `margin` cells of an occupied run or of the grid's outside; elsewhere
    /// its clearance exceeds the rounding bound, so every point is valid.
    fn contact_ranges(&self, a: &End<D>, b: &End<D>, margin: f64) -> Vec<(Q, Q)> {
        let g = self.g;
        let shape = g.shape();
        let (p, q) = (&a.cells, &b.cells);
        let len = (0..D).map(|ax| (q[ax] - p[ax]).powi(2)).sum::<f64>().sqrt();
        let pad = if len > 0.0 { 2.0 * margin / len } else { 1.0 };
        let mut boxes = segment_runs_within(g, p, q, margin);
        for ax in 0..D {
            let (mut lo, mut hi) = ([f64::NEG_INFINITY; D], [f64::INFINITY; D]);
            hi[ax] = 0.0;
            boxes.push((lo, hi));
            lo[ax] = shape[ax] as f64;
            hi[ax] = f64::INFINITY;
            boxes.push((lo, hi));
        }
        let mut spans: Vec<(f64, f64)> = Vec::new();
        for (lo, hi) in &boxes {
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for ax in 0..D {
                let (l, h) = (lo[ax] - margin, hi[ax] + margin);
                let d = q[ax] - p[ax];
                if d == 0.0 {
                    if p[ax] < l || p[ax] > h {
                        t1 = -1.0;
                    }
                    continue;
                }
                let (ta, tb) = ((l - p[ax]) / d, (h - p[ax]) / d);
                let (ta, tb) = if ta <= tb { (ta, tb) } else { (tb, ta) };
                t0 = t0.max(ta);
                t1 = t1.min(tb);
            }
            if t0 <= t1 {
                spans.push(((t0 - pad).max(0.0), (t1 + pad).min(1.0)));
            }
        }
        spans.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut merged: Vec<(f64, f64)> = Vec::new();
        for sp in spans {
            match merged.last_mut() {
                Some(m) if sp.0 <= m.1 => m.1 = m.1.max(sp.1),
                _ => merged.push(sp),
            }
        }
        merged
            .into_iter()
            .map(|(t0, t1)| (exact::q(t0), exact::q(t1)))
            .collect()
    }

    /// A quick refusal for Δ = 0: the segment runs through the interior of an
    /// occupied run, more than `margin` cells deep along a piece longer than
    /// `margin` (floating point, far beyond its rounding), or leaves the grid.
    fn enters_deeply(&self, a: &End<D>, b: &End<D>, margin: f64) -> bool {
        let g = self.g;
        let shape = g.shape();
        let (p, q) = (&a.cells, &b.cells);
        for x in [p, q] {
            if (0..D).any(|ax| x[ax] < -margin || x[ax] > shape[ax] as f64 + margin) {
                return true;
            }
        }
        let len = (0..D).map(|ax| (q[ax] - p[ax]).powi(2)).sum::<f64>().sqrt();
        segment_runs_within(g, p, q, 0.0).iter().any(|(lo, hi)| {
            let (mut t0, mut t1) = (0.0f64, 1.0f64);
            for ax in 0..D {
                let (l, h) = (lo[ax] + margin, hi[ax] - margin);
                let d = q[ax] - p[ax];
                if d == 0.0 {
                    if p[ax] <= l || p[ax] >= h {
                        return false;
                    }
                    continue;
                }
                let (ta, tb) = ((l - p[ax]) / d, (h - p[ax]) / d);
                let (ta, tb) = if ta <= tb { (ta, tb) } else { (tb, ta) };
                t0 = t0.max(ta);
                t1 = t1.min(tb);
            }
            (t1 - t0) * len > margin
        })
    }

    /// Test 3 for Δ > 0: exact distance ≥ Δ to the grid's outside and to every
    /// run within `r` cells (the only ones that can be closer than Δ).
    fn exact_positive(&self, a: &End<D>, b: &End<D>, r: f64) -> bool {
        let g = self.g;
        let (frame, delta_sq) = self.frame();
        let delta = exact::q(self.delta);
        let shape = g.shape();
        let (pa, pb) = (a.exact(frame), b.exact(frame));
        for e in [pa, pb] {
            for ax in 0..D {
                let lo = frame.plane(ax, 0);
                let hi = frame.plane(ax, shape[ax] as i64);
                if &e[ax] - &lo < delta || &hi - &e[ax] < delta {
                    return false;
                }
            }
        }
        segment_runs_within(g, &a.cells, &b.cells, r)
            .iter()
            .all(|(lo, hi)| {
                let (lo, hi) = world_box(frame, lo, hi);
                exact::segment_box_clear(pa, pb, &lo, &hi, delta_sq)
            })
    }
}

/// `x − o == r·s` exactly, decided with error-free transformations: both
/// sides as a float plus its exact rounding error (two-sum, two-product by
/// FMA) are equal iff the reals are, since rounding is a function of the
/// real. `None` where underflow or overflow could break the transformations.
fn difference_is_product(x: f64, o: f64, r: f64, s: f64) -> Option<bool> {
    let sum = x - o;
    let hi = r * s;
    let ok = |v: f64| v == 0.0 || (1e-290..1e290).contains(&v.abs());
    if ![x, o, sum, hi, r, s].into_iter().all(ok) {
        return None;
    }
    let bb = sum - x;
    let err_sum = (x - (sum - bb)) + (-o - bb);
    let err_prod = r.mul_add(s, -hi);
    Some(sum == hi && err_sum == err_prod)
}

impl<const D: usize> Certifier<'_, D> {
    /// The exact cell-unit coordinates of an end, if they are all multiples
    /// of ½ (snapped coordinates are, by definition).
    fn lattice(&self, e: &End<D>) -> Option<[f64; D]> {
        let (o, s) = (self.g.origin(), self.g.resolution());
        let mut u = [0.0; D];
        for a in 0..D {
            let r = match e.snapped[a] {
                Some(k2) => k2 as f64 / 2.0,
                None => {
                    let r = (e.cells[a] * 2.0).round() / 2.0;
                    let exact =
                        difference_is_product(e.world[a], o[a], r, s).unwrap_or_else(|| {
                            // x == origin + (k2 / 2)·s  ⇔  2·x == plane(0) + plane(k2)
                            let (frame, _) = self.frame();
                            let k2 = (r * 2.0) as i64;
                            Q::from_integer(2.into()) * exact::q(e.world[a])
                                == frame.plane(a, 0) + frame.plane(a, k2)
                        });
                    if !exact {
                        return None;
                    }
                    r
                }
            };
            u[a] = r;
        }
        Some(u)
    }
}

/// A run box (integer cell bounds) in exact world coordinates.
fn world_box<const D: usize>(frame: &Frame<D>, lo: &[f64; D], hi: &[f64; D]) -> ([Q; D], [Q; D]) {
    (
        std::array::from_fn(|a| frame.plane(a, lo[a] as i64)),
        std::array::from_fn(|a| frame.plane(a, hi[a] as i64)),
    )
}

/// The float next to `x` in direction `dir` (−1, 0, +1).
fn step(x: f64, dir: i8) -> f64 {
    match dir {
        1 => x.next_up(),
        -1 => x.next_down(),
        _ => x,
    }
}

/// Most segment checks one [`certify_path`] call may spend moving waypoints
/// (over all its rounds): successful moves take a handful; a passage no float
/// can follow should be refused quickly, so that the caller replans.
const NUDGE_BUDGET: usize = 1024;

/// Certifies the float world polyline `path` at margin `delta` metres,
/// moving unpinned waypoints by single ulps where rounding left a segment
/// unsafe. `pins` says whether the first and the last point must stay. When
/// that is not enough, a free copy of each pinned end is added next to it (a
/// start exactly on a corner first steps one ulp off it) and failing segments
/// are halved, up to [`SUBDIVISIONS`] times. Returns a
/// lower bound of the exact minimum clearance (metres), or `None` when no
/// such moves make every segment safe (e.g. a passage exactly 2Δ wide whose
/// centre line no float can represent); `path` is then left as it was.
pub fn certify_path<const D: usize>(
    g: &Grid<D>,
    path: &mut Vec<[f64; D]>,
    delta: f64,
    pins: [bool; 2],
) -> Option<f64> {
    let cert = Certifier::new(g, delta);
    if path.is_empty() {
        return None;
    }
    if path.len() == 1 {
        let v = cert.segment(&path[0], &path[0]);
        return v.safe.then_some(v.lower);
    }
    let mut budget = NUDGE_BUDGET;
    let mut wide = path.clone();
    let mut failing = match attempt(&cert, &mut wide, pins, &mut budget) {
        Ok(lb) => {
            *path = wide;
            return Some(lb);
        }
        Err(f) => f,
    };
    if pins != [false, false] {
        if pins[1] {
            wide.insert(wide.len() - 1, *wide.last().unwrap());
        }
        if pins[0] {
            wide.insert(1, wide[0]);
        }
    }
    // Then halve the failing segments a few times: a segment that touches
    // obstacles on both sides, or hugs Δ from a pinned end, may need a
    // waypoint of its own to pass on the safe side of each contact.
    for round in 0..=SUBDIVISIONS {
        if round > 0 {
            for &s in failing.iter().rev() {
                let (a, b) = (wide[s], wide[s + 1]);
                if a != b {
                    wide.insert(s + 1, std::array::from_fn(|ax| 0.5 * a[ax] + 0.5 * b[ax]));
                }
            }
        }
        if budget == 0 {
            break;
        }
        match attempt(&cert, &mut wide, pins, &mut budget) {
            Ok(lb) => {
                wide.dedup();
                *path = wide;
                return Some(lb);
            }
            Err(f) => failing = f,
        }
    }
    None
}

/// Rounds of halving failing segments before [`certify_path`] gives up.
const SUBDIVISIONS: usize = 3;

/// One certification pass over `path` with single-ulp moves of the free
/// waypoints next to failing segments. On failure `path` is restored and the
/// segments that failed before any move are returned.
fn attempt<const D: usize>(
    cert: &Certifier<'_, D>,
    path: &mut [[f64; D]],
    pins: [bool; 2],
    budget: &mut usize,
) -> Result<f64, Vec<usize>> {
    let k = path.len();
    let pinned = |i: usize| (i == 0 && pins[0]) || (i == k - 1 && pins[1]);
    let mut verdicts: Vec<Verdict> = path
        .windows(2)
        .map(|w| cert.segment(&w[0], &w[1]))
        .collect();
    let lowest = |v: &[Verdict]| v.iter().map(|v| v.lower).fold(f64::INFINITY, f64::min);
    if verdicts.iter().all(|v| v.safe) {
        return Ok(lowest(&verdicts));
    }
    let failing: Vec<usize> = (0..k - 1).filter(|&s| !verdicts[s].safe).collect();
    let original = path.to_vec();
    let free: Vec<bool> = (0..k)
        .map(|i| {
            !pinned(i) && ((i > 0 && !verdicts[i - 1].safe) || (i + 1 < k && !verdicts[i].safe))
        })
        .collect();
    let mut i = 0;
    while i < k {
        if !free[i] {
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < k && free[j + 1] {
            j += 1;
        }
        let mut search = Nudge {
            cert,
            path,
            original: &original,
            verdicts: &mut verdicts,
            budget,
        };
        if !search.assign(i, j) {
            path.copy_from_slice(&original);
            return Err(failing);
        }
        i = j + 1;
    }
    if verdicts.iter().all(|v| v.safe) {
        Ok(lowest(&verdicts))
    } else {
        path.copy_from_slice(&original);
        Err(failing)
    }
}

/// Depth-first search over single-ulp moves of consecutive free waypoints.
struct Nudge<'a, 'g, const D: usize> {
    cert: &'a Certifier<'g, D>,
    path: &'a mut [[f64; D]],
    original: &'a [[f64; D]],
    verdicts: &'a mut [Verdict],
    budget: &'a mut usize,
}

impl<const D: usize> Nudge<'_, '_, D> {
    fn seg(&mut self, s: usize) -> bool {
        if *self.budget == 0 {
            return false;
        }
        *self.budget -= 1;
        let v = self.cert.segment(&self.path[s], &self.path[s + 1]);
        self.verdicts[s] = v;
        v.safe
    }

    /// Assigns waypoints `i..=j` so that segments `i-1 .. j` are all safe.
    fn assign(&mut self, i: usize, j: usize) -> bool {
        let k = self.path.len();
        for cand in self.candidates(i) {
            self.path[i] = cand;
            if i > 0 && !self.seg(i - 1) {
                continue;
            }
            if i == j {
                if i + 1 < k && !self.seg(i) {
                    continue;
                }
                return true;
            }
            if self.assign(i + 1, j) {
                return true;
            }
            if *self.budget == 0 {
                break;
            }
        }
        self.path[i] = self.original[i];
        false
    }

    /// The 3^D floats within one ulp per axis of the original waypoint,
    /// those pointing away from the obstacles (out of the turn, up the
    /// clearance gradient) first and the original last.
    fn candidates(&self, i: usize) -> Vec<[f64; D]> {
        let g = self.cert.g;
        let w = self.original[i];
        let u = g.to_cell_units(&w);
        let mut away = [0.0; D];
        let mut add_unit = |v: [f64; D], sign: f64| {
            let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n > 0.0 {
                for a in 0..D {
                    away[a] += sign * v[a] / n;
                }
            }
        };
        for nb in [
            i.checked_sub(1),
            Some(i + 1).filter(|&n| n < self.path.len()),
        ]
        .into_iter()
        .flatten()
        {
            let un = g.to_cell_units(&self.path[nb]);
            add_unit(std::array::from_fn(|a| un[a] - u[a]), -1.0);
        }
        if let (d, Some(near)) = point_clearance(g, &u, f64::INFINITY) {
            if d > 0.0 {
                add_unit(std::array::from_fn(|a| u[a] - near[a]), 1.0);
            }
        }
        let mut out: Vec<(f64, [f64; D])> = Vec::new();
        let n = 3usize.pow(D as u32);
        for code in 0..n {
            let mut c = code;
            let mut dir = [0i8; D];
            for d in dir.iter_mut() {
                *d = (c % 3) as i8 - 1;
                c /= 3;
            }
            let moved = dir.iter().any(|&d| d != 0);
            let score = if moved {
                -(0..D).map(|a| dir[a] as f64 * away[a]).sum::<f64>()
            } else {
                f64::INFINITY
            };
            out.push((score, std::array::from_fn(|a| step(w[a], dir[a]))));
        }
        out.sort_by(|x, y| x.0.total_cmp(&y.0));
        out.into_iter().map(|(_, p)| p).collect()
    }
}

/// A margin (metres) that covers every rounding between a cell-unit path and
/// its float waypoints: a path a planner certifies at `delta` plus this
/// margin passes the floating-point test at `delta` after rounding. The
/// planning entry points replan with it when [`certify_path`] fails.
pub fn rounding_margin<const D: usize>(g: &Grid<D>, delta: f64) -> f64 {
    let s = g.resolution();
    let shape = g.shape();
    let mut spacing: f64 = 0.0;
    let mut m: f64 = 0.0;
    for a in 0..D {
        let o = g.origin()[a];
        let big = o.abs().max((o + shape[a] as f64 * s).abs());
        spacing = spacing.max(big.next_up() - big);
        m = m.max(shape[a] as f64);
    }
    8.0 * spacing + 16.0 * ERR * (m + delta / s + 1.0) * s
}

/// Exact Δ-safe line of sight between float world points `p` and `q`.
///
/// Δ > 0: true iff the exact distance from the segment to O is ≥ Δ. Δ = 0:
/// coordinates within [`Grid::snap_tolerance`] of the half-cell lattice
/// are first snapped onto it (as the planners do with start and goal), then
/// the exact Δ = 0 rule decides.
pub fn line_of_sight_world<const D: usize>(
    g: &Grid<D>,
    p: &[f64; D],
    q: &[f64; D],
    delta: f64,
) -> bool {
    let cert = Certifier::new(g, delta);
    let (a, b) = if delta > 0.0 {
        (cert.end(p), cert.end(q))
    } else {
        (cert.snapped_end(p), cert.snapped_end(q))
    };
    cert.check(&a, &b, false).safe
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::grid_from_rows;

    fn grid_at(rows: &[&str], res: f64, origin: [f64; 2]) -> Grid<2> {
        let g = grid_from_rows(rows);
        Grid::new(g.occupancy().to_vec(), g.shape(), res, origin).unwrap()
    }

    #[test]
    fn hugging_path_is_nudged_onto_the_safe_side() {
        // A wall over y ∈ [2, 3] cells; paths along y = 1.5 (Δ = ½ cell) at s = 0.05 m.
        let g = grid_at(&["....", "....", "@@@@", "....", "...."], 0.05, [0.0, 0.0]);
        let delta = 0.025;
        for i in 0..4 {
            for j in 0..4 {
                let a = g.to_world(&[i as f64 + 0.5, 1.5]);
                let b = g.to_world(&[j as f64 + 0.5, 1.5]);
                let mut path = vec![a, b];
                let lb = certify_path(&g, &mut path, delta, [false, false]).expect("certified");
                assert!(lb >= delta);
                let c = Certifier::new(&g, delta);
                assert!(c.segment(&path[0], &path[1]).safe);
            }
        }
        // 1.5 × 0.05 rounds to a float below the exact value, away from the wall:
        // safe as returned. Above the wall (y = 3.5) the rounding goes the other way.
        let (a, b) = (g.to_world(&[0.5, 3.5]), g.to_world(&[3.5, 3.5]));
        let c = Certifier::new(&g, delta);
        let before = c.segment(&a, &b).safe;
        let mut path = vec![a, b];
        assert!(certify_path(&g, &mut path, delta, [false, false]).is_some());
        assert!(c.segment(&path[0], &path[1]).safe);
        assert_eq!(before, path == vec![a, b]);
    }

    #[test]
    fn two_delta_corridor_with_unrepresentable_centre_is_refused() {
        // corridor y ∈ [2, 3] cells between two walls, Δ = ½ cell: only the
        // exact centre line y = 2.5·s is safe, and it is not a float.
        let g = grid_at(&["....", "@@@@", "....", "@@@@", "...."], 0.05, [0.0, 0.0]);
        let a = g.to_world(&[0.5, 2.5]);
        let b = g.to_world(&[3.5, 2.5]);
        let centre = exact::q(0.05) * Q::from_integer(5.into()) / Q::from_integer(2.into());
        assert_ne!(exact::q(a[1]), centre);
        let mut path = vec![a, b];
        assert!(certify_path(&g, &mut path, 0.025, [false, false]).is_none());
        assert_eq!(path, vec![a, b]);
        // at s = 1 the centre line is a float: certified as is
        let g1 = grid_at(&["....", "@@@@", "....", "@@@@", "...."], 1.0, [0.0, 0.0]);
        let mut path = vec![[0.5, 2.5], [3.5, 2.5]];
        assert_eq!(certify_path(&g1, &mut path, 0.5, [false, false]), Some(0.5));
        assert_eq!(path, vec![[0.5, 2.5], [3.5, 2.5]]);
    }

    #[test]
    fn zero_delta_corner_touch() {
        // s = 1: lattice points are exact and the cell-unit rules decide.
        let g = grid_at(&["....", ".@..", "....", "...."], 1.0, [0.0, 0.0]);
        assert!(line_of_sight_world(&g, &[1.5, 2.5], &[2.5, 1.5], 0.0));
        assert!(!line_of_sight_world(&g, &[0.5, 2.5], &[2.5, 0.5], 0.0));
        // s = 0.1: 0.15 and 0.25 are within the snapping tolerance of 1.5 s and
        // 2.5 s, so this is the lattice diagonal through the corner (2 s, 2 s)
        let g = grid_at(&["....", ".@..", "....", "...."], 0.1, [0.0, 0.0]);
        assert!(line_of_sight_world(&g, &[0.15, 0.25], &[0.25, 0.15], 0.0));
        // a millionth of a cell off the lattice is not snapped: it cuts the corner
        assert!(!line_of_sight_world(
            &g,
            &[0.15 - 1e-7, 0.25],
            &[0.25, 0.15 - 1e-7],
            0.0
        ));
        assert!(!line_of_sight_world(&g, &[0.05, 0.25], &[0.25, 0.05], 0.0));
        // along the top face y = 0.2 of the blocked cell (1,1): snapped, valid
        assert!(line_of_sight_world(&g, &[0.0, 0.2], &[0.4, 0.2], 0.0));
        assert!(!line_of_sight_world(&g, &[0.0, 0.15], &[0.4, 0.15], 0.0));
    }

    #[test]
    fn lattice_exactness_by_error_free_transforms() {
        use crate::testutil::lcg;
        let mut st = 5u64;
        let mut exact_seen = 0;
        for _ in 0..3000 {
            let o = ((lcg(&mut st) - 0.5) * 2e3 * 64.0).round() / 64.0 * (1.0 + lcg(&mut st));
            let s = [1.0, 0.5, 0.05, 0.1, 1.0 / 3.0, 2.5][(lcg(&mut st) * 6.0) as usize];
            let r = (lcg(&mut st) * 400.0).floor() / 2.0;
            let x = r.mul_add(s, o);
            for xx in [x, x.next_up(), x.next_down()] {
                let want = exact::q(xx) - exact::q(o) == exact::q(r) * exact::q(s);
                exact_seen += want as usize;
                assert_eq!(
                    difference_is_product(xx, o, r, s),
                    Some(want),
                    "{xx} {o} {r} {s}"
                );
            }
        }
        assert!(exact_seen > 100);
        assert_eq!(difference_is_product(1e-300, 0.0, 1.0, 1e-300), None);
    }

    #[test]
    fn exact_margin_line_of_sight() {
        let g = grid_at(&["....", ".@..", "....", "...."], 1.0, [0.0, 0.0]);
        assert!(line_of_sight_world(&g, &[0.5, 2.5], &[3.5, 2.5], 0.5));
        assert!(!line_of_sight_world(
            &g,
            &[0.5, 2.5],
            &[3.5, 2.5],
            0.5f64.next_up()
        ));
        assert!(!line_of_sight_world(
            &g,
            &[0.5, 2.5f64.next_down()],
            &[3.5, 2.5],
            0.5
        ));
    }
}
