//! Exact shortest Δ-safe paths in 2D, for every Δ ≥ 0: the *tangent
//! visibility graph* of the Δ-circles around the convex obstacle corners —
//! the ground truth HEVC's lengths are judged against at Δ > 0 (at Δ = 0 it
//! agrees with [`visgraph`](super::visgraph)).
//!
//! # Geometry
//!
//! The Δ-safe set F_Δ = {x : D(x) ≥ Δ} is the complement of O ⊕ (open disc
//! of radius Δ). O is a union of closed unit squares, so ∂F_Δ is made of
//! straight offsets of obstacle edges and circular arcs of radius Δ around
//! the *convex corners* of O (lattice vertices with exactly one blocked cell
//! among the four around them; see `visgraph`). The arc of a corner c whose
//! blocked cell lies in quadrant s = (sx, sy) is the quarter circle
//! c + Δ·u with u in the opposite closed quadrant (u_x·sx ≤ 0, u_y·sy ≤ 0),
//! its *sector*: there the nearest point of c's cell is c itself. Other
//! obstacles may bury parts of it.
//!
//! A shortest path in F_Δ is taut: straight segments tangent to these arcs,
//! and arcs travelled around a corner with the corner on the inside of the
//! turn. A path wrapping c in *sense* σ (+1 counter-clockwise, −1 clockwise)
//! moves along `σ·perp(u)` at the arc point `c + Δu`, so it enters at u_in
//! and leaves at u_out with both in the sector and u_out reached from u_in by
//! turning in sense σ (an angle in [0, π/2]). Between two corners the
//! segment is one of the four bitangents of two equal circles (outer for
//! equal senses, inner through the midpoint for opposite senses). At Δ = 0
//! the circles are points and u is the direction `−σ·perp(d)` of the path's
//! travel direction d: the same rules are then exactly `visgraph`'s
//! tangency condition plus the taut turn.
//!
//! # The reference graph
//!
//! [`TangentGraph::build`] enumerates every bitangent of every corner pair
//! whose end points lie in their sectors and whose segment is Δ-safe
//! (exact segment clearance), and chains the tangent points of each
//! (corner, sense) in turning order with arcs whose safety is decided
//! exactly ([`arc_clear`]). A query adds the tangents from the start and to
//! the goal and runs Dijkstra. Deliberately simple and brute-force (O(n²)
//! pair tests in parallel): it is the oracle, not the planner.
//!
//! Floating point: a tangent segment touches its circles, so its computed
//! clearance may fall short of Δ by rounding; segments and arcs are accepted
//! when they clear Δ − [`TOL`]·max(1, Δ). The returned *length* is exact up
//! to that tolerance; the polyline that [`Route::polyline`] draws around the
//! arcs is certified separately by whoever returns it to a user.

use rayon::prelude::*;

use super::heap::{key, node_of, OpenList};
use super::{dist, validate, Budget, Query, Stats};
use crate::clearance::{point_clearance, segment_clearance_capped};
use crate::error::{invalid, Error, Result};
use crate::grid::Grid;
use crate::los::{los_zero, point_valid_zero};

/// Relative tolerance of the Δ tests of segments and arcs (see module docs).
pub const TOL: f64 = 1e-9;

/// The convex corners of a 2D grid's obstacle union, with a bucket index.
#[derive(Debug, Clone)]
pub struct Corners {
    /// Corner positions (integer cell units).
    pub pos: Vec<[f64; 2]>,
    /// Signs of the blocked cell's quadrant at each corner.
    pub quad: Vec<[i8; 2]>,
    /// Bucket side, cells.
    pub bucket: usize,
    /// Buckets along x and y.
    pub nb: [usize; 2],
    /// Corner ids by bucket (`bucket_start[b]..bucket_start[b + 1]`), bucket `bx * nb[1] + by`.
    pub bucket_start: Vec<u32>,
    /// Corner ids sorted by bucket.
    pub bucket_ids: Vec<u32>,
}

impl Corners {
    /// Finds the convex corners of `g`: lattice vertices with exactly one
    /// blocked cell among the four around them (outside counts as blocked).
    pub fn of(g: &Grid<2>) -> Corners {
        let [w, h] = g.shape();
        let mut pos = Vec::new();
        let mut quad = Vec::new();
        // Walk the occupied runs: a convex corner is a corner of an occupied
        // cell, so only those vertices need the four-cell test.
        for x in 0..w {
            for r in g.pillar_runs(x) {
                for y in [r[0] as i64, r[1] as i64] {
                    for vx in [x as i64, x as i64 + 1] {
                        let mut nb = 0;
                        let mut s = [0i8; 2];
                        for (cx, sx) in [(vx - 1, -1i8), (vx, 1)] {
                            for (cy, sy) in [(y - 1, -1i8), (y, 1)] {
                                if g.blocked([cx, cy]) {
                                    nb += 1;
                                    s = [sx, sy];
                                }
                            }
                        }
                        if nb == 1 {
                            pos.push([vx as f64, y as f64]);
                            quad.push(s);
                        }
                    }
                }
            }
        }
        // A vertex is found from each run end that touches it: keep one.
        let mut order: Vec<usize> = (0..pos.len()).collect();
        order.sort_by(|&a, &b| pos[a].partial_cmp(&pos[b]).unwrap());
        order.dedup_by(|a, b| pos[*a] == pos[*b]);
        let pos: Vec<_> = order.iter().map(|&i| pos[i]).collect();
        let quad: Vec<_> = order.iter().map(|&i| quad[i]).collect();
        let bucket = 16;
        let nb = [w / bucket + 1, h / bucket + 1];
        let bid = |p: &[f64; 2]| (p[0] as usize / bucket) * nb[1] + p[1] as usize / bucket;
        let mut count = vec![0u32; nb[0] * nb[1] + 1];
        for p in &pos {
            count[bid(p) + 1] += 1;
        }
        for b in 0..nb[0] * nb[1] {
            count[b + 1] += count[b];
        }
        let mut fill = count.clone();
        let mut bucket_ids = vec![0u32; pos.len()];
        for (i, p) in pos.iter().enumerate() {
            let b = bid(p);
            bucket_ids[fill[b] as usize] = i as u32;
            fill[b] += 1;
        }
        Corners {
            pos,
            quad,
            bucket,
            nb,
            bucket_start: count,
            bucket_ids,
        }
    }

    /// Number of corners.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there is no corner.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Calls `f` for every corner in the closed box `[lo, hi]` (cell units).
    #[inline]
    pub fn for_each_in(&self, lo: [f64; 2], hi: [f64; 2], mut f: impl FnMut(u32)) {
        let b = self.bucket as f64;
        let bx0 = (lo[0] / b).floor().max(0.0) as usize;
        let by0 = (lo[1] / b).floor().max(0.0) as usize;
        let bx1 = ((hi[0] / b).floor().max(0.0) as usize).min(self.nb[0] - 1);
        let by1 = ((hi[1] / b).floor().max(0.0) as usize).min(self.nb[1] - 1);
        for bx in bx0..=bx1 {
            let s = self.bucket_start[bx * self.nb[1] + by0] as usize;
            let e = self.bucket_start[bx * self.nb[1] + by1 + 1] as usize;
            for &i in &self.bucket_ids[s..e] {
                let p = self.pos[i as usize];
                if p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1] {
                    f(i);
                }
            }
        }
    }
}

#[inline]
fn perp(u: [f64; 2]) -> [f64; 2] {
    [-u[1], u[0]]
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Point `c + r·u`.
#[inline]
pub fn on_circle(c: [f64; 2], r: f64, u: [f64; 2]) -> [f64; 2] {
    [c[0] + r * u[0], c[1] + r * u[1]]
}

/// Tangent direction u (unit, from `c`) of a path from point `p` that meets
/// the circle (c, r) tangentially and wraps it in sense `s`; `None` when
/// `p` is inside the circle or at its centre.
#[inline]
pub fn tangent_from_point(p: [f64; 2], c: [f64; 2], r: f64, s: i8) -> Option<[f64; 2]> {
    let w = [p[0] - c[0], p[1] - c[1]];
    let l = (w[0] * w[0] + w[1] * w[1]).sqrt();
    if l == 0.0 || l < r * (1.0 - TOL) {
        return None;
    }
    let wh = [w[0] / l, w[1] / l];
    let ca = (r / l).min(1.0);
    let sa = (1.0 - ca * ca).max(0.0).sqrt();
    let pw = perp(wh);
    let s = s as f64;
    Some(snap([
        wh[0] * ca + s * pw[0] * sa,
        wh[1] * ca + s * pw[1] * sa,
    ]))
}

/// Rounds a unit vector within 1e-12 of an axis onto it: tangents between
/// lattice corners are often exactly axis-aligned (and then pass pinches
/// whose clearance is exactly Δ), which trigonometry misses by an ulp.
#[inline]
fn snap(u: [f64; 2]) -> [f64; 2] {
    if u[0].abs() < 1e-12 {
        [0.0, u[1].signum()]
    } else if u[1].abs() < 1e-12 {
        [u[0].signum(), 0.0]
    } else {
        u
    }
}

/// Tangent direction u of a path that leaves the circle (c, r), wrapped in
/// sense `s`, tangentially toward point `p`.
#[inline]
pub fn tangent_to_point(c: [f64; 2], r: f64, s: i8, p: [f64; 2]) -> Option<[f64; 2]> {
    tangent_from_point(p, c, r, -s)
}

/// The bitangent leaving circle (a, r) in sense `sa` and arriving at circle
/// (b, r) in sense `sb`: the tangent directions `(u_a, u_b)`.
#[inline]
pub fn bitangent(a: [f64; 2], sa: i8, b: [f64; 2], sb: i8, r: f64) -> Option<([f64; 2], [f64; 2])> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if l == 0.0 {
        return None;
    }
    if sa == sb {
        let dh = [d[0] / l, d[1] / l];
        let p = perp(dh);
        let s = -(sa as f64);
        let u = [s * p[0], s * p[1]];
        Some((u, u))
    } else {
        let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        Some((
            tangent_to_point(a, r, sa, m)?,
            tangent_from_point(m, b, r, sb)?,
        ))
    }
}

/// Whether direction `u` lies in the sector of a corner whose blocked cell
/// is in quadrant `q` (with a rounding tolerance).
#[inline]
pub fn in_sector(u: [f64; 2], q: [i8; 2]) -> bool {
    u[0] * q[0] as f64 <= 1e-12 && u[1] * q[1] as f64 <= 1e-12
}

/// Angle (radians, in [0, π/2]) turned in sense `s` from `u_in` to `u_out`
/// inside one sector, or `None` when `u_out` lies behind `u_in`.
#[inline]
pub fn turn(u_in: [f64; 2], u_out: [f64; 2], s: i8) -> Option<f64> {
    let c = cross(u_in, u_out) * s as f64;
    if c < -1e-12 {
        return None;
    }
    Some(c.max(0.0).atan2(dot(u_in, u_out)))
}

/// Whether the segment `p → q` is Δ-safe up to the tolerance (Δ > 0), or
/// valid under the Δ = 0 rules.
#[inline]
pub fn segment_clear(g: &Grid<2>, p: &[f64; 2], q: &[f64; 2], r: f64) -> bool {
    if r > 0.0 {
        let lo = r - TOL * r.max(1.0);
        segment_clearance_capped(g, p, q, r, Some(lo)) >= lo
    } else {
        los_zero(g, p, q)
    }
}

/// Whether the arc of radius `r` around corner `c` (blocked quadrant `q`)
/// from `u_a` to `u_b` (one sector, either order) keeps D ≥ r − tolerance.
///
/// Exact decision: a point b of another obstacle box B is within r of the
/// arc iff either b is within r of an arc end point, or b lies in the cone
/// spanned by the arc (apex c) with 0 < |b − c| < 2r (its nearest arc point
/// is then on the ray through b). So the arc is clear iff both end points
/// have D ≥ r and every other blocked box within 2r of c stays at least 2r
/// from c inside the cone.
pub fn arc_clear(
    g: &Grid<2>,
    c: [f64; 2],
    q: [i8; 2],
    r: f64,
    u_a: [f64; 2],
    u_b: [f64; 2],
) -> bool {
    if r == 0.0 {
        return true;
    }
    let tol = TOL * r.max(1.0);
    for u in [u_a, u_b] {
        let p = on_circle(c, r, u);
        if point_clearance(g, &p, r).0 < r - tol {
            return false;
        }
    }
    let cr = cross(u_a, u_b);
    if cr.abs() < 1e-15 && dot(u_a, u_b) > 0.0 {
        return true; // a single point
    }
    // Orient the cone from u0 to u1 counter-clockwise.
    let (u0, u1) = if cr >= 0.0 { (u_a, u_b) } else { (u_b, u_a) };
    let own = [
        c[0] as i64 + if q[0] > 0 { 0 } else { -1 },
        c[1] as i64 + if q[1] > 0 { 0 } else { -1 },
    ];
    let reach = 2.0 * r - tol;
    let x0 = (c[0] - 2.0 * r).floor() as i64 - 1;
    let x1 = (c[0] + 2.0 * r).ceil() as i64;
    let y0 = (c[1] - 2.0 * r).floor() as i64 - 1;
    let y1 = (c[1] + 2.0 * r).ceil() as i64;
    for cx in x0..=x1 {
        for cy in y0..=y1 {
            if [cx, cy] == own || !g.blocked([cx, cy]) {
                continue;
            }
            let lo = [cx as f64 - c[0], cy as f64 - c[1]];
            let hi = [lo[0] + 1.0, lo[1] + 1.0];
            // Quick reject: the box is farther than 2r from c.
            let dx = (lo[0].max(0.0) + (-hi[0]).max(0.0)).max(0.0);
            let dy = (lo[1].max(0.0) + (-hi[1]).max(0.0)).max(0.0);
            if dx * dx + dy * dy >= reach * reach {
                continue;
            }
            if cone_box_dist(u0, u1, lo, hi) < reach {
                return false;
            }
        }
    }
    true
}

/// Distance from the origin to (box ∩ cone), the cone spanned
/// counter-clockwise from `u0` to `u1` (at most π/2 wide); infinity when
/// they do not meet.
fn cone_box_dist(u0: [f64; 2], u1: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let mut poly: Vec<[f64; 2]> = vec![lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
    // keep cross(u0, p) >= 0 and cross(p, u1) >= 0
    for (n, sgn) in [(u0, 1.0), (u1, -1.0)] {
        let side = |p: &[f64; 2]| sgn * cross(n, *p);
        let mut out = Vec::with_capacity(poly.len() + 2);
        for i in 0..poly.len() {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            let (sa, sb) = (side(&a), side(&b));
            if sa >= 0.0 {
                out.push(a);
            }
            if (sa >= 0.0) != (sb >= 0.0) {
                let t = sa / (sa - sb);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        poly = out;
        if poly.is_empty() {
            return f64::INFINITY;
        }
    }
    let mut best = f64::INFINITY;
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let ab = [b[0] - a[0], b[1] - a[1]];
        let l2 = dot(ab, ab);
        let t = if l2 > 0.0 {
            (-dot(a, ab) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let p = [a[0] + t * ab[0], a[1] + t * ab[1]];
        best = best.min(dot(p, p).sqrt());
    }
    best
}

/// A valid bitangent: (corner, sense, direction) at both ends, and its length.
type Seg = (u32, i8, [f64; 2], u32, i8, [f64; 2], f64);

/// One turn of a route: around corner `c` in sense `s`, entering at the arc
/// point of direction `u_in` and leaving at `u_out`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrap {
    /// Corner (cell units).
    pub c: [f64; 2],
    /// Sense: +1 counter-clockwise, −1 clockwise.
    pub s: i8,
    /// Entry direction (unit).
    pub u_in: [f64; 2],
    /// Exit direction (unit).
    pub u_out: [f64; 2],
}

/// An exact shortest path: segments tangent to Δ-circles joined by arcs.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// Start point (cell units).
    pub start: [f64; 2],
    /// Goal point (cell units).
    pub goal: [f64; 2],
    /// Radius Δ (cells).
    pub r: f64,
    /// The turns, in order.
    pub wraps: Vec<Wrap>,
    /// Exact length (segments + arcs), cells.
    pub length: f64,
    /// Search statistics.
    pub stats: Stats,
}

impl Route {
    /// Recomputes the length from the wraps.
    pub fn measured_length(&self) -> f64 {
        let mut len = 0.0;
        let mut prev = self.start;
        for w in &self.wraps {
            let a = on_circle(w.c, self.r, w.u_in);
            len += dist(&prev, &a);
            len += self.r * turn(w.u_in, w.u_out, w.s).unwrap_or(0.0);
            prev = on_circle(w.c, self.r, w.u_out);
        }
        len + dist(&prev, &self.goal)
    }

    /// A polyline that follows the route around circles grown by `grow`
    /// cells (so that rounding cannot put a segment inside its circle),
    /// each arc replaced by the circumscribed polygon of `k` tangent pieces
    /// (`k` the smallest power of two whose excess over the arc is ≤
    /// `budget` cells), and for each vertex the index of the wrap it
    /// belongs to (`None` for the start and the goal). Axis-aligned tangents
    /// keep the exact radius Δ: they are exact in floating point, and they
    /// are the ones that can run exactly Δ from another obstacle (a pinch or
    /// a corridor exactly 2Δ wide between lattice corners and edges), where
    /// any growth would block the path. A polygon's first and last vertex
    /// lie exactly on its entry and exit tangent lines (a one-piece polygon:
    /// their intersection). At Δ = 0 the vertices are the corners.
    pub fn polyline(&self, budget: f64, grow: f64) -> (Vec<[f64; 2]>, Vec<Option<usize>>) {
        let r = self.r;
        let n = self.wraps.len();
        let axis = |u: [f64; 2]| u[0] == 0.0 || u[1] == 0.0;
        // Entry/exit directions and the radius of their tangent lines.
        let mut uin: Vec<([f64; 2], f64)> = self.wraps.iter().map(|w| (w.u_in, r)).collect();
        let mut uout: Vec<([f64; 2], f64)> = self.wraps.iter().map(|w| (w.u_out, r)).collect();
        if r > 0.0 && grow > 0.0 && n > 0 {
            let ri = r + grow;
            for i in 0..=n {
                if i == 0 {
                    let w = &self.wraps[0];
                    if !axis(w.u_in) && dist(&self.start, &w.c) > ri {
                        if let Some(u) = tangent_from_point(self.start, w.c, ri, w.s) {
                            uin[0] = (u, ri);
                        }
                    }
                } else if i == n {
                    let w = &self.wraps[n - 1];
                    if !axis(w.u_out) && dist(&self.goal, &w.c) > ri {
                        if let Some(u) = tangent_to_point(w.c, ri, w.s, self.goal) {
                            uout[n - 1] = (u, ri);
                        }
                    }
                } else {
                    let (a, b) = (&self.wraps[i - 1], &self.wraps[i]);
                    if !axis(a.u_out) && (a.s == b.s || dist(&a.c, &b.c) > 2.0 * ri) {
                        if let Some((ua, ub)) = bitangent(a.c, a.s, b.c, b.s, ri) {
                            uout[i - 1] = (ua, ri);
                            uin[i] = (ub, ri);
                        }
                    }
                }
            }
        }
        let rg = r + grow;
        let mut out = vec![self.start];
        let mut owner = vec![None];
        for (wi, w) in self.wraps.iter().enumerate() {
            let ((ui, ri), (uo, ro)) = (uin[wi], uout[wi]);
            let phi = turn(ui, uo, w.s).unwrap_or(0.0);
            if r == 0.0 || phi <= 1e-12 {
                let p = if r == 0.0 {
                    w.c
                } else {
                    on_circle(w.c, ri.max(ro), ui)
                };
                if out.last() != Some(&p) {
                    out.push(p);
                    owner.push(Some(wi));
                }
                continue;
            }
            let mut k = 1usize;
            while k < 4096 {
                let h = phi / (2.0 * k as f64);
                if rg * (2.0 * k as f64 * h.tan() - phi) <= budget {
                    break;
                }
                k *= 2;
            }
            let h = phi / (2.0 * k as f64);
            let rv = rg / h.cos();
            let a0 = ui[1].atan2(ui[0]);
            let s = w.s as f64;
            let first = out.len();
            for i in 0..k {
                let a = a0 + s * (2 * i + 1) as f64 * h;
                out.push([w.c[0] + rv * a.cos(), w.c[1] + rv * a.sin()]);
                owner.push(Some(wi));
            }
            if k == 1 {
                // the intersection of the entry and exit tangent lines
                // (x − c)·u_i = r_i, (x − c)·u_o = r_o
                let det = cross(ui, uo);
                let x = (ri * uo[1] - ro * ui[1]) / det;
                let y = (ui[0] * ro - uo[0] * ri) / det;
                out[first] = [w.c[0] + x, w.c[1] + y];
            } else {
                for (idx, u, rr) in [(first, ui, ri), (out.len() - 1, uo, ro)] {
                    let t = on_circle(w.c, rr, u);
                    let tau = [-s * u[1], s * u[0]];
                    let v = out[idx];
                    let l = (v[0] - t[0]) * tau[0] + (v[1] - t[1]) * tau[1];
                    out[idx] = [t[0] + l * tau[0], t[1] + l * tau[1]];
                }
            }
        }
        out.push(self.goal);
        owner.push(None);
        (out, owner)
    }
}

/// A node of the reference graph: a tangent point on (corner, sense).
#[derive(Debug, Clone, Copy)]
struct TPoint {
    corner: u32,
    s: i8,
    u: [f64; 2],
}

/// The tangent visibility graph of one grid and Δ (the reference).
#[derive(Debug, Clone)]
pub struct TangentGraph {
    shape: [usize; 2],
    n_occupied: usize,
    r: f64,
    corners: Corners,
    pts: Vec<TPoint>,
    /// Directed edges per tangent point: (target, cost); arcs and segments.
    adj_start: Vec<u32>,
    adj: Vec<(u32, f64)>,
    /// Per (corner, sense): the tangent points sorted in turning order.
    chain_start: Vec<u32>,
    chain: Vec<u32>,
    build_s: f64,
}

/// Turning-order key of `u` within a sector (0 at the start of the sweep).
fn sweep_key(u: [f64; 2], q: [i8; 2], s: i8) -> f64 {
    // The sector spans the quadrant −q; sweeping in sense s starts at the
    // boundary direction from which a turn in sense s enters it.
    let a = [-(q[0] as f64), 0.0];
    let b = [0.0, -(q[1] as f64)];
    let first = if cross(a, b) * s as f64 > 0.0 { a } else { b };
    (cross(first, u) * s as f64).max(0.0).atan2(dot(first, u))
}

impl TangentGraph {
    /// Builds the graph for radius `delta` (cells, ≥ 0): O(n²) bitangent
    /// tests over the convex corners, in parallel.
    pub fn build(g: &Grid<2>, delta: f64) -> Result<TangentGraph> {
        if !(delta.is_finite() && delta >= 0.0) {
            return Err(invalid(format!(
                "clearance must be finite and >= 0, got {}",
                delta * g.resolution()
            )));
        }
        let t0 = std::time::Instant::now();
        let corners = Corners::of(g);
        let n = corners.len();
        let r = delta;
        // Every valid bitangent (i, si) → (j, sj), both directions.
        let segs: Vec<Vec<Seg>> = (0..n)
            .into_par_iter()
            .with_max_len(8)
            .map(|i| {
                let mut out = Vec::new();
                let (a, qa) = (corners.pos[i], corners.quad[i]);
                for j in i + 1..n {
                    let (b, qb) = (corners.pos[j], corners.quad[j]);
                    for sa in [1i8, -1] {
                        for sb in [1i8, -1] {
                            let Some((ua, ub)) = bitangent(a, sa, b, sb, r) else {
                                continue;
                            };
                            if !in_sector(ua, qa) || !in_sector(ub, qb) {
                                continue;
                            }
                            let pa = on_circle(a, r, ua);
                            let pb = on_circle(b, r, ub);
                            if !segment_clear(g, &pa, &pb, r) {
                                continue;
                            }
                            let l = dist(&pa, &pb);
                            out.push((i as u32, sa, ua, j as u32, sb, ub, l));
                        }
                    }
                }
                out
            })
            .collect();
        // Tangent points: each valid bitangent gives a departure point on
        // (i, sa) and an arrival point on (j, sb); its reverse departs
        // (j, −sb) and arrives at (i, −sa).
        let mut pts = Vec::new();
        let mut edges: Vec<(u32, u32, f64)> = Vec::new();
        for l in &segs {
            for &(i, sa, ua, j, sb, ub, len) in l {
                let k = pts.len() as u32;
                pts.push(TPoint {
                    corner: i,
                    s: sa,
                    u: ua,
                });
                pts.push(TPoint {
                    corner: j,
                    s: sb,
                    u: ub,
                });
                pts.push(TPoint {
                    corner: j,
                    s: -sb,
                    u: ub,
                });
                pts.push(TPoint {
                    corner: i,
                    s: -sa,
                    u: ua,
                });
                edges.push((k, k + 1, len));
                edges.push((k + 2, k + 3, len));
            }
        }
        let (chain_start, chain) = Self::chains(&corners, &pts);
        // Arcs between consecutive points of each chain.
        let arcs: Vec<Vec<(u32, u32, f64)>> = (0..2 * n)
            .into_par_iter()
            .map(|cs| {
                let (c, q) = (corners.pos[cs / 2], corners.quad[cs / 2]);
                let ids = &chain[chain_start[cs] as usize..chain_start[cs + 1] as usize];
                let mut out = Vec::new();
                for w in ids.windows(2) {
                    let (a, b) = (pts[w[0] as usize], pts[w[1] as usize]);
                    let phi = turn(a.u, b.u, a.s).unwrap_or(0.0);
                    if arc_clear(g, c, q, r, a.u, b.u) {
                        out.push((w[0], w[1], r * phi));
                    }
                }
                out
            })
            .collect();
        edges.extend(arcs.into_iter().flatten());
        let np = pts.len();
        let mut deg = vec![0u32; np + 1];
        for &(a, _, _) in &edges {
            deg[a as usize + 1] += 1;
        }
        for i in 0..np {
            deg[i + 1] += deg[i];
        }
        let mut fill = deg.clone();
        let mut adj = vec![(0u32, 0.0); edges.len()];
        for &(a, b, c) in &edges {
            adj[fill[a as usize] as usize] = (b, c);
            fill[a as usize] += 1;
        }
        Ok(TangentGraph {
            shape: g.shape(),
            n_occupied: g.n_occupied(),
            r,
            corners,
            pts,
            adj_start: deg,
            adj,
            chain_start,
            chain,
            build_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// Per (corner, sense) index `2·corner + (s < 0)`: the point ids in turning order.
    fn chains(corners: &Corners, pts: &[TPoint]) -> (Vec<u32>, Vec<u32>) {
        let n = corners.len();
        let slot = |p: &TPoint| 2 * p.corner as usize + usize::from(p.s < 0);
        let mut start = vec![0u32; 2 * n + 1];
        for p in pts {
            start[slot(p) + 1] += 1;
        }
        for i in 0..2 * n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut chain = vec![0u32; pts.len()];
        for (k, p) in pts.iter().enumerate() {
            chain[fill[slot(p)] as usize] = k as u32;
            fill[slot(p)] += 1;
        }
        for cs in 0..2 * n {
            let q = corners.quad[cs / 2];
            let s = if cs % 2 == 0 { 1 } else { -1 };
            chain[start[cs] as usize..start[cs + 1] as usize].sort_by(|&a, &b| {
                sweep_key(pts[a as usize].u, q, s)
                    .partial_cmp(&sweep_key(pts[b as usize].u, q, s))
                    .unwrap()
            });
        }
        (start, chain)
    }

    /// Number of convex corners.
    pub fn n_corners(&self) -> usize {
        self.corners.len()
    }
    /// Number of tangent points (graph nodes).
    pub fn n_points(&self) -> usize {
        self.pts.len()
    }
    /// Seconds `build` took.
    pub fn build_seconds(&self) -> f64 {
        self.build_s
    }
}

/// The exact shortest Δ-safe path (Δ = the graph's radius) from `q.start`
/// to `q.goal`: Dijkstra over the tangent points plus the start's and the
/// goal's tangents.
pub fn tangent_route(g: &Grid<2>, tg: &TangentGraph, q: &Query<2>) -> Result<Route> {
    validate(g, q)?;
    if tg.shape != g.shape() || tg.n_occupied != g.n_occupied() {
        return Err(invalid("the tangent graph was built for a different grid"));
    }
    if q.delta != tg.r {
        return Err(invalid(format!(
            "the tangent graph was built for clearance {} m, the query asks for {} m",
            tg.r * g.resolution(),
            q.delta * g.resolution()
        )));
    }
    let r = tg.r;
    for (name, p) in [("start", &q.start), ("goal", &q.goal)] {
        let ok = if r > 0.0 {
            point_clearance(g, p, r).0 >= r
        } else {
            point_valid_zero(g, p)
        };
        if !ok {
            return Err(invalid(format!(
                "{name} {:?} is blocked at clearance {} m",
                g.to_world(p),
                r * g.resolution()
            )));
        }
    }
    let budget = Budget::new(q.limits);
    let mut stats = Stats::default();
    let direct = |wraps: Vec<Wrap>, length: f64, stats: Stats| Route {
        start: q.start,
        goal: q.goal,
        r,
        wraps,
        length,
        stats,
    };
    if q.start == q.goal || segment_clear(g, &q.start, &q.goal, r) {
        return Ok(direct(vec![], dist(&q.start, &q.goal), stats));
    }
    let cs = &tg.corners;
    let n = cs.len();
    // Start tangents: arrivals on (j, s); goal tangents: departures from (i, s).
    // They become extra points, appended after the graph's.
    let ends: Vec<(bool, u32, i8, [f64; 2], f64)> = (0..n)
        .into_par_iter()
        .with_min_len(64)
        .flat_map_iter(|j| {
            let mut out = Vec::new();
            let (c, qd) = (cs.pos[j], cs.quad[j]);
            for s in [1i8, -1] {
                if let Some(u) = tangent_from_point(q.start, c, r, s) {
                    let p = on_circle(c, r, u);
                    if in_sector(u, qd) && segment_clear(g, &q.start, &p, r) {
                        out.push((true, j as u32, s, u, dist(&q.start, &p)));
                    }
                }
                if let Some(u) = tangent_to_point(c, r, s, q.goal) {
                    let p = on_circle(c, r, u);
                    if in_sector(u, qd) && segment_clear(g, &p, &q.goal, r) {
                        out.push((false, j as u32, s, u, dist(&p, &q.goal)));
                    }
                }
            }
            out
        })
        .collect();
    stats.los_checks += 4 * n as u64;
    let np = tg.pts.len();
    let src = np as u32;
    let dst = np as u32 + 1;
    // Extra points and their arcs into / out of the chains.
    let mut extra: Vec<TPoint> = Vec::new();
    let mut extra_adj: Vec<Vec<(u32, f64)>> = Vec::new(); // from extra point
    let mut into_extra: Vec<(u32, u32, f64)> = Vec::new(); // graph point → extra point
    let mut src_adj: Vec<(u32, f64)> = Vec::new();
    for &(is_start, j, s, u, len) in &ends {
        let id = np as u32 + 2 + extra.len() as u32;
        let pt = TPoint { corner: j, s, u };
        extra.push(pt);
        let (c, qd) = (cs.pos[j as usize], cs.quad[j as usize]);
        let mut out = Vec::new();
        if is_start {
            src_adj.push((id, len));
        } else {
            out.push((dst, len));
        }
        // arcs to / from the neighbouring chain points
        let cslot = 2 * j as usize + usize::from(s < 0);
        let ids = &tg.chain[tg.chain_start[cslot] as usize..tg.chain_start[cslot + 1] as usize];
        let key_u = sweep_key(u, qd, s);
        let pos = ids.partition_point(|&k| sweep_key(tg.pts[k as usize].u, qd, s) < key_u);
        if is_start {
            // from the start's arrival onward, to the next chain point
            if let Some(&k) = ids.get(pos) {
                let b = tg.pts[k as usize];
                if let Some(phi) = turn(u, b.u, s) {
                    if arc_clear(g, c, qd, r, u, b.u) {
                        out.push((k, r * phi));
                    }
                }
            }
        } else if pos > 0 {
            // from the previous chain point into the goal's departure
            let k = ids[pos - 1];
            let a = tg.pts[k as usize];
            if let Some(phi) = turn(a.u, u, s) {
                if arc_clear(g, c, qd, r, a.u, u) {
                    into_extra.push((k, id, r * phi));
                }
            }
        }
        extra_adj.push(out);
    }
    // Start arrivals that precede goal departures on the same (corner, sense)
    // with no chain point between them.
    for (ai, a) in ends.iter().enumerate().filter(|e| e.1 .0) {
        for (bi, b) in ends.iter().enumerate().filter(|e| !e.1 .0) {
            if a.1 == b.1 && a.2 == b.2 {
                let (c, qd) = (cs.pos[a.1 as usize], cs.quad[a.1 as usize]);
                if let Some(phi) = turn(a.3, b.3, a.2) {
                    if arc_clear(g, c, qd, r, a.3, b.3) {
                        extra_adj[ai].push((np as u32 + 2 + bi as u32, r * phi));
                    }
                }
            }
        }
    }
    let total = np + 2 + extra.len();
    let mut into_map: std::collections::HashMap<u32, Vec<(u32, f64)>> = Default::default();
    for &(k, id, c) in &into_extra {
        into_map.entry(k).or_default().push((id, c));
    }
    let mut gv = vec![f64::INFINITY; total];
    let mut par = vec![u32::MAX; total];
    let mut open = OpenList::default();
    gv[src as usize] = 0.0;
    open.push(key(0.0, 0.0, src));
    let pt_of = |k: u32| -> TPoint {
        if (k as usize) < np {
            tg.pts[k as usize]
        } else {
            extra[k as usize - np - 2]
        }
    };
    while let Some(top) = open.pop() {
        let k = node_of(top);
        let gk = gv[k as usize];
        if super::heap::f_of(top) > gk {
            continue;
        }
        if k == dst {
            // Walk back, collecting (corner, sense) wraps from entry/exit points.
            let mut seq = Vec::new();
            let mut c = par[dst as usize];
            while c != src {
                seq.push(pt_of(c));
                c = par[c as usize];
            }
            seq.reverse();
            let mut wraps: Vec<Wrap> = Vec::new();
            let mut i = 0;
            while i < seq.len() {
                let a = seq[i];
                let mut j = i;
                while j + 1 < seq.len() && seq[j + 1].corner == a.corner && seq[j + 1].s == a.s {
                    j += 1;
                }
                wraps.push(Wrap {
                    c: cs.pos[a.corner as usize],
                    s: a.s,
                    u_in: a.u,
                    u_out: seq[j].u,
                });
                i = j + 1;
            }
            stats.runtime_s = budget.elapsed();
            return Ok(direct(wraps, gk, stats));
        }
        budget.check(stats.expanded)?;
        stats.expanded += 1;
        let mut relax = |j: u32, c: f64, open: &mut OpenList| {
            let gn = gk + c;
            if gn < gv[j as usize] {
                gv[j as usize] = gn;
                par[j as usize] = k;
                open.push(key(gn, 0.0, j));
            }
        };
        if k == src {
            for &(j, c) in &src_adj {
                relax(j, c, &mut open);
            }
        } else if (k as usize) < np {
            let (a, b) = (tg.adj_start[k as usize], tg.adj_start[k as usize + 1]);
            for &(j, c) in &tg.adj[a as usize..b as usize] {
                relax(j, c, &mut open);
            }
            if let Some(v) = into_map.get(&k) {
                for &(j, c) in v {
                    relax(j, c, &mut open);
                }
            }
        } else if k != dst {
            for &(j, c) in &extra_adj[k as usize - np - 2] {
                relax(j, c, &mut open);
            }
        }
    }
    Err(Error::NoPath(format!(
        "goal {:?} is not reachable from start {:?} with clearance {} m",
        g.to_world(&q.goal),
        g.to_world(&q.start),
        r * g.resolution()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clearance::segment_clearance;
    use crate::search::visgraph::{visgraph, VisGraph};
    use crate::search::Workspace;
    use crate::testutil::{grid_from_rows, lcg};

    fn random_grid(seed: u64, w: usize, h: usize, fill: f64) -> Grid<2> {
        let mut st = seed;
        let occ: Vec<bool> = (0..w * h).map(|_| lcg(&mut st) < fill).collect();
        Grid::new(occ, [w, h], 1.0, [0.0, 0.0]).unwrap()
    }

    #[test]
    fn tangents_touch_their_circles_in_their_sense() {
        let mut st = 7u64;
        for _ in 0..2000 {
            let c = [lcg(&mut st) * 10.0, lcg(&mut st) * 10.0];
            let p = [lcg(&mut st) * 10.0, lcg(&mut st) * 10.0];
            let r = lcg(&mut st) * 2.0;
            for s in [1i8, -1] {
                let Some(u) = tangent_from_point(p, c, r, s) else {
                    assert!(dist(&p, &c) < r * (1.0 + 1e-9));
                    continue;
                };
                let t = on_circle(c, r, u);
                let d = [t[0] - p[0], t[1] - p[1]];
                // radius ⟂ segment; travel direction = s·perp(u)
                assert!(dot(u, d).abs() < 1e-9 * (1.0 + dot(d, d).sqrt()));
                assert!(dot(d, perp(u)) * s as f64 >= -1e-12);
                let v = tangent_to_point(c, r, s, p).unwrap();
                let t2 = on_circle(c, r, v);
                let d2 = [p[0] - t2[0], p[1] - t2[1]];
                assert!(dot(v, d2).abs() < 1e-9 * (1.0 + dot(d2, d2).sqrt()));
                assert!(dot(d2, perp(v)) * s as f64 >= -1e-12);
            }
            let b = [lcg(&mut st) * 10.0, lcg(&mut st) * 10.0];
            for (sa, sb) in [(1i8, 1i8), (1, -1), (-1, 1), (-1, -1)] {
                if let Some((ua, ub)) = bitangent(c, sa, b, sb, r) {
                    let (ta, tb) = (on_circle(c, r, ua), on_circle(b, r, ub));
                    let d = [tb[0] - ta[0], tb[1] - ta[1]];
                    let l = dot(d, d).sqrt();
                    assert!(
                        dot(ua, d).abs() < 1e-9 * (1.0 + l) && dot(ub, d).abs() < 1e-9 * (1.0 + l)
                    );
                    assert!(
                        dot(d, perp(ua)) * sa as f64 >= -1e-9
                            && dot(d, perp(ub)) * sb as f64 >= -1e-9
                    );
                }
            }
        }
    }

    #[test]
    fn arc_clear_agrees_with_dense_samples() {
        let mut st = 11u64;
        let (mut yes, mut no) = (0, 0);
        for seed in 0..30u64 {
            let g = random_grid(seed, 24, 24, 0.15);
            let cs = Corners::of(&g);
            for i in 0..cs.len() {
                let (c, q) = (cs.pos[i], cs.quad[i]);
                let r = 0.3 + 2.0 * lcg(&mut st);
                let a0 = (lcg(&mut st) * 0.5) * std::f64::consts::FRAC_PI_2;
                let a1 = a0 + lcg(&mut st) * (std::f64::consts::FRAC_PI_2 - a0);
                // directions in the sector −q, by angle from its first axis
                let dir = |a: f64| [-(q[0] as f64) * a.cos(), -(q[1] as f64) * a.sin()];
                let (ua, ub) = (dir(a0), dir(a1));
                let clear = arc_clear(&g, c, q, r, ua, ub);
                let mut min_d = f64::INFINITY;
                for k in 0..=400 {
                    let a = a0 + (a1 - a0) * k as f64 / 400.0;
                    min_d = min_d.min(point_clearance(&g, &on_circle(c, r, dir(a)), r + 1.0).0);
                }
                if clear {
                    yes += 1;
                    assert!(min_d >= r - 1e-9, "arc said clear but D = {min_d} < {r}");
                } else {
                    no += 1;
                    // the violation may sit between samples: allow the
                    // sampling gap (the arc moves ≤ r·Δθ between samples)
                    assert!(
                        min_d < r + r * (a1 - a0) / 400.0 + 1e-9,
                        "arc said blocked but D = {min_d} ≥ {r}"
                    );
                }
            }
        }
        assert!(yes > 100 && no > 100, "{yes} clear, {no} blocked");
    }

    #[test]
    fn reference_at_zero_equals_visgraph() {
        let mut ws = Workspace::new();
        let mut st = 3u64;
        let mut n = 0;
        for seed in 0..20u64 {
            let g = random_grid(100 + seed, 40, 30, 0.2);
            let vg = VisGraph::build(&g);
            let tg = TangentGraph::build(&g, 0.0).unwrap();
            for _ in 0..20 {
                let p = [
                    (lcg(&mut st) * 40.0).floor() + 0.5,
                    (lcg(&mut st) * 30.0).floor() + 0.5,
                ];
                let q2 = [
                    (lcg(&mut st) * 40.0).floor() + 0.5,
                    (lcg(&mut st) * 30.0).floor() + 0.5,
                ];
                let q = Query {
                    start: p,
                    goal: q2,
                    delta: 0.0,
                    limits: Default::default(),
                };
                match (visgraph(&g, &vg, &q, &mut ws), tangent_route(&g, &tg, &q)) {
                    (Ok(a), Ok(b)) => {
                        n += 1;
                        assert!(
                            (a.length() - b.length).abs() <= 1e-9 * a.length(),
                            "{} vs {}",
                            a.length(),
                            b.length
                        );
                        assert!((b.measured_length() - b.length).abs() <= 1e-9 * b.length);
                    }
                    (Err(_), Err(_)) => {}
                    (a, b) => panic!(
                        "visgraph {:?} vs tangent graph {:?}",
                        a.map(|_| ()),
                        b.map(|_| ())
                    ),
                }
            }
        }
        assert!(n > 150, "{n}");
    }

    #[test]
    fn reference_is_never_longer_than_a_certified_path_and_its_route_is_safe() {
        // Any Δ-safe path (here: A*'s, certified) bounds the optimum from
        // above; the route itself keeps Δ up to the tolerance on its segments.
        let mut ws = Workspace::new();
        let mut st = 5u64;
        let mut n = 0;
        for seed in 0..12u64 {
            let g = random_grid(200 + seed, 40, 30, 0.12);
            for &delta in &[0.5, 1.0, 1.5] {
                let tg = TangentGraph::build(&g, delta).unwrap();
                for _ in 0..15 {
                    let p = [
                        (lcg(&mut st) * 40.0).floor() + 0.5,
                        (lcg(&mut st) * 30.0).floor() + 0.5,
                    ];
                    let q2 = [
                        (lcg(&mut st) * 40.0).floor() + 0.5,
                        (lcg(&mut st) * 30.0).floor() + 0.5,
                    ];
                    let q = Query {
                        start: p,
                        goal: q2,
                        delta,
                        limits: Default::default(),
                    };
                    let Ok(a) = crate::search::astar::astar(&g, &q, &mut ws) else {
                        continue;
                    };
                    let b = tangent_route(&g, &tg, &q).expect("A* found a path");
                    n += 1;
                    assert!(
                        b.length <= a.length() + 1e-9,
                        "{} > A* {}",
                        b.length,
                        a.length()
                    );
                    let mut prev = b.start;
                    for w in &b.wraps {
                        let t = on_circle(w.c, delta, w.u_in);
                        assert!(segment_clearance(&g, &prev, &t) >= delta - 1e-7);
                        prev = on_circle(w.c, delta, w.u_out);
                    }
                    assert!(segment_clearance(&g, &prev, &b.goal) >= delta - 1e-7);
                }
            }
        }
        assert!(n > 100, "{n}");
    }

    #[test]
    fn a_pinch_exactly_two_delta_wide_is_passed() {
        // A wall with a one-cell slit... at Δ = 0.5 the slit (width 1 = 2Δ)
        // is passable exactly along its centre line.
        let g = grid_from_rows(&[
            "..........",
            "..........",
            "@@@@.@@@@@",
            "..........",
            "..........",
        ]);
        let tg = TangentGraph::build(&g, 0.5).unwrap();
        let q = Query {
            start: [1.5, 0.5],
            goal: [8.5, 4.5],
            delta: 0.5,
            limits: Default::default(),
        };
        let r = tangent_route(&g, &tg, &q).unwrap();
        assert!(r.length.is_finite() && r.length > dist(&q.start, &q.goal));
    }
}
