//! HEVC: the paper's hybrid-expansion planner (§4, §5, §14.2) with a
//! certified clearance Δ, in 2D and 3D.
//!
//! # Nodes: the half-cell lattice
//!
//! The hybrid node set N = N_V ∪ N_E ∪ N_C (cell corners, edge midpoints,
//! cell centres — and, in 3D, face centres) is exactly the half-cell lattice
//! (ℤ/2)^d ∩ [0, n], a regular grid of spacing ½ cell. A lattice point is a
//! node iff D ≥ Δ (Δ > 0) or `los::point_valid_zero` holds (Δ = 0). The
//! [`Lattice`] precomputes, per grid and Δ, the exact D at every lattice
//! point (one integer EDT on the lattice: the nearest point of a closed
//! integer box to a half-integer point is a half-integer point) and the
//! validity bits. The graph edges are never materialised.
//!
//! # Edges: certified moves, and why JPS applies exactly
//!
//! A lattice *move* goes to one of the 3^d − 1 neighbours (spacing ½). A
//! move is taken by the fast search when every node of its bounding box is
//! valid (no corner cutting). That certifies it, for both rules:
//!
//! * Δ > 0: for an integer box C and a half-lattice box B (a ½-square or
//!   ½-cube, or a segment of it), dist(B, C) is attained at a corner of B —
//!   per axis, B's interval either overlaps C's (then it has an endpoint in
//!   it) or the gap is smallest at one of its endpoints. So min D over the
//!   move's box is the min over its corners, all ≥ Δ.
//! * Δ = 0: the open move lies in the cells around one bounding-box node
//!   (the one with half-integer coordinates on every moving axis); that
//!   node's validity (free cells non-empty and face-connected) is exactly
//!   what the pinch-aware rule needs.
//!
//! Straight moves between valid nodes are thus always safe, and diagonal
//! moves need their side nodes: the lattice is a regular 8/26-connected
//! no-corner-cutting grid, on which Jump Point Search (Harabor & Grastien
//! 2011/2014) is exact. Its successor rule here is derived, for any d, from
//! the diagonal-first canonical ordering (see `hevc/rules.rs`: in 2D it is the
//! classic rule; in 3D it is computed per 3×3×3 validity pattern and
//! memoised). At Δ = 0 this graph contains the MovingAI cell-centre graph
//! (a centre-to-centre move is two half-moves through a valid edge midpoint
//! or corner) and has the same connectivity as the full line-of-sight
//! lattice graph. At Δ > 0 a diagonal can be safe although a side node is
//! not; the complete fallback below covers that.
//!
//! # Search: Theta* over jump points
//!
//! Best-first search whose open list holds jump points only. Each record
//! keeps, separately, the JPS arrival directions (for pruning; a node keeps
//! *every* direction it was reached by and a new direction re-expands just
//! that direction, so no canonical path is lost to tie-breaking) and an
//! any-angle parent (for cost). Generating jump point j from k offers
//! `parent(k) → j` (Theta* path 2) and `k → j` (the jump segment, certified
//! by the lattice). Like Lazy Theta* (Nash, Koenig & Tovey 2010) the
//! shortcut is *assumed* and its certified line of sight is checked only
//! when j is popped; if it fails, j falls back to its best certified
//! predecessor. The clearance penalty of j's link is likewise added only
//! when j is popped. Whenever settling raises j's cost it is re-queued, so
//! a node is only ever expanded with its exact key. Why: about a third of
//! the generated jump points are never expanded, and their line-of-sight
//! tests and penalty samples were most of the cost. Expanded records keep
//! their cost (no reopening, as in Theta*): with lazily settled costs an
//! optimistic bound could otherwise reopen a node indefinitely.
//!
//! Priority `f = g + h + λ·φΔ(n)` with `h = α·|n − goal|` (admissible,
//! consistent). With β = γ = λ = 0 every popped node has g ≤ its lattice
//! distance: take an optimal jump-point path; its first unexpanded state is
//! open with f ≤ its lattice distance + h (it was offered by the previous,
//! expanded, state; keys are exact at the pop), and a node popped before it
//! has f no larger, which bounds its g because h is 1-Lipschitz. So the
//! returned path is never longer than the lattice optimum, which at Δ = 0 is
//! at most the MovingAI octile optimum.
//!
//! The jumps: in 2D, straight scans read 64 nodes at a time from row and
//! column validity bitsets (the stop set of a row is "invalid, or a side
//! node valid whose predecessor along the row is not"); diagonal jumps step
//! and scan both straight sub-directions (block-based JPS, Harabor &
//! Grastien 2014). In 3D, forced-ness of the six straight directions is
//! precomputed into per-direction stop bit lines, so straight jumps are bit
//! scans too; 2- and 3-axis diagonal jumps step node by node (nodes whose 26
//! neighbours are all valid are skipped without a rule lookup) and recurse
//! into their sub-directions.
//!
//! # Cost (paper §5)
//!
//! Edge cost `α·|pq| + β·|pq|·φΔ(p, q) + γ·κ`:
//!
//! * φΔ(p, q) is the mean shortfall of D below a soft band,
//!   `mean_s max(0, Δ + band − D(s))`, sampled every ≤ 1 cell with D from
//!   the nearest lattice node (exact there, kept to 1/256 cell); stretches
//!   whose 1-Lipschitz lower bound clears the band are skipped. The
//!   paper's literal φΔ, `mean max(0, Δ − D)`, is identically 0 on
//!   admissible (Δ-safe) edges, so a band above Δ is what makes it act. It
//!   is weighted by the edge length (i.e. it is the integral of the
//!   shortfall) so that the cost of a straight run does not depend on where
//!   it is cut into edges; an unweighted mean would make the penalty of a
//!   long edge as small as that of a short one.
//! * κ = 1 − cos(turn angle) between the incoming and the outgoing edge.
//! * The node term of the priority is φΔ(n) = max(0, Δ + band − D(n)).
//!
//! With β, γ, λ > 0 the JPS symmetry argument no longer holds for the cost:
//! the multi-objective cost is applied at the level of jump-point edges
//! (any-angle parent choice, open-list order, post-processing), not per
//! lattice move, and the search is no longer cost-optimal. In particular κ
//! is charged on the search's raw waypoints, which post-processing then
//! moves, so γ steers the choice of route (measurably lowering the total
//! turning on average) without guaranteeing it query by query.
//!
//! # Termination and post-processing
//!
//! The start and the goal are arbitrary points: the start seeds the lattice
//! points of its cell (corners, edge/face midpoints, centre) that are nodes
//! and that it sees, or just itself when it is a node; the goal's visible
//! cell nodes are *targets* on which every jump stops. A straight
//! start–goal segment is tried first. Δ-offset termination: an expanded
//! target, or any expanded node within [`TERM_RADIUS`] cells of the goal,
//! connects to the goal when it (or its parent) is in certified sight of
//! it; the search ends when the goal is popped.
//!
//! The few waypoints are then refined: a waypoint is dropped when its
//! neighbours see each other and the cost does not rise (string pulling),
//! and in 2D a bend b between a and c is made taut: the obstacles inside
//! the triangle abc lie on the ac side of its free legs, so the shortest
//! path homotopic to a-b-c is the b-side convex-hull chain over the convex
//! obstacle corners in the triangle (exact at Δ = 0; at Δ > 0 the corners
//! are first moved away from their blocked cell by Δ on both axes). A
//! replacement is kept only if every new segment passes the certified line
//! of sight and the cost falls (`hevc/taut.rs`). Every final segment is
//! re-checked with `los::line_of_sight`.
//!
//! # Completeness fallback
//!
//! When the jump search exhausts without reaching the goal (possible only
//! at Δ > 0, see above) or a final segment fails its check, a complete
//! Theta* over the full lattice neighbourhood runs, each move certified by
//! its box or by the line of sight. It contains every A* (cell-centre)
//! path, so HEVC finds a path whenever the Δ-constrained A* does.
//!
//! # Memory
//!
//! The [`Lattice`] keeps per padded lattice node (≈ 2^d nodes per cell) 2
//! bytes of D and 1 validity bit; 2D adds row/column bitsets and the
//! corner bitset, 3D an interior bit and six stop bits per node (≈ 3.5
//! bytes per node in all: ≈ 225 MB for a 200³-cell grid). Search records live in
//! a thread-local scratch (dense slot map up to 2^23 nodes, a hash map
//! beyond), so the [`Workspace`] argument is unused.
//!
//! # Defaults
//!
//! See [`Weights::default`].

mod exact;
mod jump;
mod lattice;
mod rules;
mod search;
mod taut;
#[cfg(test)]
mod tests;

use std::any::Any;
use std::cell::RefCell;
use std::sync::OnceLock;

pub use lattice::Lattice;

use self::jump::{Full, Jps2, JpsN, Targets};
use self::rules::Rules;
use self::search::{Cost, Counters, Ctx, Scratch};
use super::{check_endpoint, dist, tangent, validate, Budget, Plan, Query, Stats, Workspace};
use crate::error::{invalid, Error, Result};
use crate::grid::Grid;
use crate::los::line_of_sight;

/// Δ-offset termination radius (cells): expanded nodes this close to the goal
/// try a direct, certified connection to it.
pub const TERM_RADIUS: f64 = 12.0;

/// Weights of the multi-objective cost (module docs). Cell units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Length weight (> 0).
    pub alpha: f64,
    /// Clearance-penalty weight (≥ 0).
    pub beta: f64,
    /// Turn-penalty weight (≥ 0).
    pub gamma: f64,
    /// Node clearance penalty in the priority (≥ 0).
    pub lam: f64,
    /// Soft band above Δ, cells (≥ 0).
    pub band: f64,
}

impl Default for Weights {
    /// `alpha = 1, beta = 0.1, gamma = 0.25, lam = 0, band = 1` (cell units),
    /// chosen on the 512 street maps (30 maps × 8 stratified queries, Δ = 0
    /// and Δ = 1, one weight varied at a time, interleaved with A*):
    ///
    /// * γ = 0.25 lowers the total turning by 1.5 % (Δ = 0) and 3 % (Δ = 1)
    ///   at no measurable cost in length or runtime (γ = 0.1–0.5 behave
    ///   alike; larger γ starts trading length for turns).
    /// * β = 0.1 lowers the share of the path inside the soft band (D < Δ + 1)
    ///   by 4 % for +0.05 % length; any β > 0 costs ~35–45 % runtime (the
    ///   penalty is sampled along every settled link), larger β buys more
    ///   clearance (β = 0.5: −18 % in-band length, +0.4 % length).
    /// * λ has no measurable effect there (jump points sit at obstacle
    ///   corners, so φΔ(n) is nearly the same at every open node): 0.
    /// * band = 1 cell.
    fn default() -> Self {
        Self {
            alpha: 1.0,
            beta: 0.1,
            gamma: 0.25,
            lam: 0.0,
            band: 1.0,
        }
    }
}

impl Weights {
    /// Pure any-angle shortest-path weights (β = γ = λ = 0).
    pub fn length_only() -> Self {
        Self {
            alpha: 1.0,
            beta: 0.0,
            gamma: 0.0,
            lam: 0.0,
            band: 0.0,
        }
    }

    fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("beta", self.beta),
            ("gamma", self.gamma),
            ("lam", self.lam),
            ("band", self.band),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(format!(
                    "weight {n} must be finite and >= 0, got {v}"
                )));
            }
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return Err(invalid(format!(
                "weight alpha must be finite and > 0, got {}",
                self.alpha
            )));
        }
        Ok(())
    }
}

/// What one HEVC query did, beyond [`Stats`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Report {
    /// The complete fallback search ran.
    pub fallback: bool,
    /// Expansions of a node for a newly seen arrival direction.
    pub dir_reexpansions: u64,
    /// Waypoints before string pulling.
    pub raw_waypoints: usize,
    /// Final segments that failed the certified check (then the fallback ran).
    pub certify_failures: u64,
    /// Length-only 2D queries: the returned path is the exact shortest
    /// Δ-safe path (Δ = 0), or its certified polygonisation within
    /// [`EXACT_TOL`] of it (Δ > 0).
    pub exact: bool,
    /// The exact optimum's length (cells) when `exact`, else NaN.
    pub exact_length: f64,
    /// States expanded by the exact search.
    pub exact_expanded: u64,
    /// Line-of-sight tests of the exact search.
    pub exact_los: u64,
}

/// Relative excess over the exact optimum allowed to the polyline drawn
/// around the Δ-circles' arcs (length-only queries at Δ > 0).
pub const EXACT_TOL: f64 = 2e-6;

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
    static EXACT: RefCell<exact::ExactScratch> = RefCell::new(exact::ExactScratch::default());
}

impl Weights {
    /// Whether the cost is pure length (β = γ = λ = 0).
    pub fn is_length_only(&self) -> bool {
        self.beta == 0.0 && self.gamma == 0.0 && self.lam == 0.0
    }
}

fn polyline_length<const D: usize>(p: &[[f64; D]]) -> f64 {
    p.windows(2).map(|w| dist(&w[0], &w[1])).sum()
}

/// The route's polyline ([`tangent::Route::polyline`], circles grown by
/// 1e-9 cells except along axis-aligned tangents), certified segment by
/// segment; `None` if a segment fails.
fn certified_polyline(
    g: &Grid<2>,
    route: &tangent::Route,
    stats: &mut Stats,
) -> Option<Vec<[f64; 2]>> {
    let r = route.r;
    let budget = EXACT_TOL * route.length / route.wraps.len().max(1) as f64;
    let grow = if r > 0.0 { 1e-9 * r.max(1.0) } else { 0.0 };
    let (p, _) = route.polyline(budget, grow);
    let bad = (0..p.len() - 1).find(|&i| {
        stats.los_checks += 1;
        !line_of_sight(g, &p[i], &p[i + 1], r)
    });
    bad.is_none().then_some(p)
}

fn rules<const D: usize>() -> &'static Rules<D> {
    static R2: OnceLock<Rules<2>> = OnceLock::new();
    static R3: OnceLock<Rules<3>> = OnceLock::new();
    let any: &'static dyn Any = match D {
        2 => R2.get_or_init(Rules::new),
        3 => R3.get_or_init(Rules::new),
        _ => unreachable!("grids are 2D or 3D"),
    };
    any.downcast_ref::<Rules<D>>()
        .expect("rules of dimension D")
}

/// Lattice nodes an endpoint connects to: itself when it is a lattice node,
/// else the valid lattice points of its cell in certified sight of it.
fn endpoint_nodes<const D: usize>(
    g: &Grid<D>,
    lat: &Lattice<D>,
    u: &[f64; D],
    delta: f64,
    stats: &mut Stats,
) -> Vec<u32> {
    if let Some(id) = lat.id_of_point(u) {
        if lat.is_valid(id) {
            return vec![id];
        }
    }
    let cell = g.cell_containing(u);
    let mut out = Vec::new();
    for k in 0..3usize.pow(D as u32) {
        let mut p = [0.0; D];
        let mut kk = k;
        for a in 0..D {
            p[a] = cell[a] as f64 + 0.5 * (kk % 3) as f64;
            kk /= 3;
        }
        let id = lat.id_of_point(&p).expect("cell lattice point");
        if lat.is_valid(id) {
            stats.los_checks += 1;
            if line_of_sight(g, u, &p, delta) {
                out.push(id);
            }
        }
    }
    out
}

/// Number of final segments failing the certified check.
fn certify<const D: usize>(g: &Grid<D>, path: &[[f64; D]], delta: f64, stats: &mut Stats) -> u64 {
    path.windows(2)
        .filter(|w| {
            stats.los_checks += 1;
            !line_of_sight(g, &w[0], &w[1], delta)
        })
        .count() as u64
}

/// HEVC from `q.start` to `q.goal` (cell units) on `g`, with the lattice
/// `lat` built for `q.delta`. See the module docs.
pub fn hevc<const D: usize>(
    g: &Grid<D>,
    lat: &Lattice<D>,
    q: &Query<D>,
    w: &Weights,
    ws: &mut Workspace,
) -> Result<Plan<D>> {
    hevc_report(g, lat, q, w, ws).map(|(p, _)| p)
}

/// [`hevc`] with its [`Report`].
pub fn hevc_report<const D: usize>(
    g: &Grid<D>,
    lat: &Lattice<D>,
    q: &Query<D>,
    w: &Weights,
    _ws: &mut Workspace,
) -> Result<(Plan<D>, Report)> {
    validate(g, q)?;
    w.validate()?;
    if let Some(e) = &lat.error {
        return Err(invalid(e.clone()));
    }
    if lat.grid_shape != g.shape() || lat.grid_occupied != g.n_occupied() {
        return Err(invalid("the HEVC lattice was built for a different grid"));
    }
    if lat.delta.to_bits() != q.delta.to_bits() && lat.delta != q.delta {
        return Err(invalid(format!(
            "the HEVC lattice was built for clearance {} m, the query asks for {} m",
            lat.delta * g.resolution(),
            q.delta * g.resolution()
        )));
    }
    let budget = Budget::new(q.limits);
    let delta = q.delta;
    check_endpoint(g, "start", &q.start, delta)?;
    check_endpoint(g, "goal", &q.goal, delta)?;
    let mut stats = Stats::default();
    let mut report = Report::default();
    let finish = |path: Vec<[f64; D]>, mut stats: Stats, report: Report| {
        stats.runtime_s = budget.elapsed();
        Ok((Plan { path, stats }, report))
    };
    stats.los_checks += 1;
    if q.start == q.goal || line_of_sight(g, &q.start, &q.goal, delta) {
        // A straight segment is the shortest path of all.
        report.exact = w.is_length_only();
        report.exact_length = if report.exact {
            dist(&q.start, &q.goal)
        } else {
            f64::NAN
        };
        return finish(vec![q.start, q.goal], stats, report);
    }
    let seeds = endpoint_nodes(g, lat, &q.start, delta, &mut stats);
    let targets = Targets {
        ids: endpoint_nodes(g, lat, &q.goal, delta, &mut stats),
    };
    let cost = Cost {
        lat,
        w: *w,
        top: delta + w.band,
    };
    let ctx = Ctx {
        g,
        lat,
        cost,
        delta,
        start: q.start,
        goal: q.goal,
        seeds,
        targets,
        term_radius: TERM_RADIUS,
    };
    let r = rules::<D>();
    let mut cnt = Counters::default();
    let found = SCRATCH.with(|cell| -> Result<Option<Vec<[f64; D]>>> {
        let mut guard = cell.borrow_mut();
        let sc = &mut *guard;
        let mut memo = std::mem::take(&mut sc.memo);
        let res = if D == 2 {
            let mut e = Jps2::new(lat, r, &mut memo, &ctx.targets);
            ctx.run(&mut e, sc, &budget, &mut stats, &mut cnt)
        } else {
            let mut e = JpsN::new(lat, r, &mut memo, &ctx.targets);
            ctx.run(&mut e, sc, &budget, &mut stats, &mut cnt)
        };
        sc.memo = memo;
        res
    })?;
    report.dir_reexpansions = cnt.dir_reexpansions;
    let mut path = None;
    if let Some(p) = found {
        report.raw_waypoints = p.len();
        let p = taut::refine(g, lat, &ctx.cost, delta, p, true, &mut stats);
        let bad = certify(g, &p, delta, &mut stats);
        report.certify_failures = bad;
        if bad == 0 {
            path = Some(p);
        }
    }
    // The jump search is complete at Δ = 0 (module docs): the fallback runs
    // there only when a final segment failed its check.
    if path.is_none() && (delta > 0.0 || report.certify_failures > 0) {
        // Complete fallback (strict when the fast path failed its check).
        report.fallback = true;
        let strict = report.certify_failures > 0;
        let p = SCRATCH.with(|cell| -> Result<Option<Vec<[f64; D]>>> {
            let mut guard = cell.borrow_mut();
            let sc = &mut *guard;
            let mut e = Full::new(g, lat, r, delta, strict);
            let res = ctx.run(&mut e, sc, &budget, &mut stats, &mut cnt);
            stats.los_checks += e.los_checks;
            res
        })?;
        if let Some(p) = p {
            report.raw_waypoints = p.len();
            let p = taut::refine(g, lat, &ctx.cost, delta, p, true, &mut stats);
            let bad = certify(g, &p, delta, &mut stats);
            if bad == 0 {
                path = Some(p);
            } else {
                report.certify_failures += bad;
            }
        }
    }
    report.exact_length = f64::NAN;
    if let (Some(p), Some(cs), true) = (&path, &lat.convex, D == 2 && w.is_length_only()) {
        let g2 = (g as &dyn Any).downcast_ref::<Grid<2>>().expect("2D grid");
        let to2 = |u: &[f64; D]| [u[0], u[D - 1]];
        let upper = polyline_length(p);
        let mut es = exact::ExactStats::default();
        let found = EXACT.with(|c| {
            exact::exact_route(
                g2,
                cs,
                delta,
                to2(&q.start),
                to2(&q.goal),
                upper,
                &budget,
                &mut c.borrow_mut(),
                &mut es,
            )
        })?;
        report.exact_expanded = es.expanded;
        report.exact_los = es.los;
        stats.los_checks += es.los;
        match found {
            Some(route) if route.length < upper * (1.0 - 1e-12) => {
                if let Some(poly) = certified_polyline(g2, &route, &mut stats) {
                    if polyline_length(&poly) < upper {
                        report.exact = true;
                        report.exact_length = route.length;
                        path = Some(
                            poly.iter()
                                .map(|u| {
                                    let mut v = [0.0; D];
                                    v[0] = u[0];
                                    v[D - 1] = u[1];
                                    v
                                })
                                .collect(),
                        );
                    }
                }
            }
            _ => {
                // No route shorter than the jump-point path: it is optimal.
                report.exact = true;
                report.exact_length = upper;
            }
        }
    }
    match path {
        Some(p) => finish(p, stats, report),
        None if report.certify_failures > 0 => Err(Error::NoPath(format!(
            "no certified path from {:?} to {:?} found (internal: {} segments failed the final check)",
            g.to_world(&q.start),
            g.to_world(&q.goal),
            report.certify_failures
        ))),
        None => Err(Error::NoPath(format!(
            "goal {:?} is not reachable from start {:?} with clearance {} m ({} nodes expanded)",
            g.to_world(&q.goal),
            g.to_world(&q.start),
            delta * g.resolution(),
            stats.expanded
        ))),
    }
}

/// Sum of absolute turn angles (radians) along a polyline.
pub fn turn_total<const D: usize>(path: &[[f64; D]]) -> f64 {
    path.windows(3)
        .map(|w| {
            let k = Cost::<D>::kappa(&w[0], &w[1], &w[2]);
            if dist(&w[0], &w[1]) == 0.0 || dist(&w[1], &w[2]) == 0.0 {
                0.0
            } else {
                (1.0 - k).clamp(-1.0, 1.0).acos()
            }
        })
        .sum()
}
