//! Hybrid A* (Dolgov, Thrun, Montemerlo & Diebel 2008/2010) for a disc robot
//! with car-like kinematics on a 2D grid, with certified clearance.
//!
//! **State and closed set.** Nodes keep their continuous pose `(x, y, θ)`
//! (cell units, radians); the closed set is discretised into
//! `cell × heading bin` slots. A successor whose slot is closed is dropped;
//! one whose slot holds an open node is kept only when it is cheaper (it then
//! replaces that node). Nodes live in an append-only pool, so parent chains
//! stay geometrically continuous even when a slot changes hands.
//!
//! **Motion primitives.** Arcs of signed curvature `{−1/R, 0, +1/R}` and arc
//! length `step`, driven forward (the Dubins car) and, with `reverse`, also
//! backward (the Reeds–Shepp car) at `reverse_cost ×` the length. Changing the
//! steering costs `steer_change_cost`, changing the direction `switch_cost`
//! (cells). The path cost is the arc length plus those penalties.
//!
//! **Heuristic** (admissible): `max(h_kin, h_2d)`.
//! * `h_kin`: the obstacle-free shortest Dubins length when the car drives
//!   forward only and the goal heading is given; else the Euclidean distance
//!   (reverse motions can beat a Dubins path; a free goal heading too).
//! * `h_2d = max(0, K(cell) − 1)` where `K` is the king-move (8-connected,
//!   unit-cost) BFS distance, computed once per query, from the cells
//!   containing the goal over the *relaxed* cells: the free cells whose centre
//!   has `D ≥ Δ − √2/2` (every point of a cell is within √2/2 of its centre, so
//!   this keeps every cell whose closed box holds a Δ-safe point, or at Δ = 0 a
//!   valid point touching it). Proof of admissibility: sample a Δ-safe path of length `L` at
//!   `m = ⌊L⌋ + 1` points spaced `< 1` apart; the relaxed cells containing
//!   consecutive samples differ by at most one per axis, so `K ≤ m ≤ L + 1`.
//!   `K = ∞` proves that no Δ-safe path exists from there, so such successors
//!   are pruned without losing completeness of the relaxed search.
//!
//! **Analytic expansion.** At the start node, at every 32nd expansion, and
//! when the 2D heuristic shows no detour (`h_2d ≤ |goal − x| + 1.5`) at every
//! `clamp(|goal − x| / 8, 1, 16)`-th expansion (more often near the goal, as
//! Dolgov), the obstacle-free connection to the goal is tried and accepted if
//! Δ-safe: with a goal heading, the feasible words of the shortest-Dubins
//! family (LSL, RSR, LSR, RSL, RLR, LRL, [`dubins`]) in order of length, up to
//! twice the shortest; with a free goal heading (`None`), the two arc–straight paths
//! (turn left or right until the heading points at the goal, then drive
//! straight: the shortest forward path to a point whenever the goal lies
//! outside both turning circles). The goal is reached **only** through an
//! accepted analytic expansion, so the path ends exactly at the goal point
//! (and at the goal heading, when given); with a free heading its final
//! heading is that of the last straight. Analytic expansions drive forward.
//!
//! **Certification, never sampling.** Every arc of radius `R` is covered by
//! `n` equal chords (`n` chosen so that the sagitta `s = R(1 − cos(φ/2))` of
//! a chord spanning the arc angle `φ` is at most `max_sagitta`); every arc
//! point lies within `s` of its chord, so the exact chord clearance
//! `segment_clearance(chord) ≥ Δ + s` (from `clearance.rs`, with a `1e-6`
//! relative and `1e-9` absolute inflation of `s` for rounding) certifies the
//! arc at Δ. Straight pieces need `≥ Δ`. At **Δ = 0** straight chords follow
//! the classic grid rules of `los.rs` (may touch, never cross, no corner
//! cutting), and curved chords need clearance `> s` strictly, so the arc
//! stays strictly outside O. A fast path avoids most chord tests: when the
//! exact clearance of an expanded node's position is at least `Δ + step`
//! (strictly, at Δ = 0), every primitive out of it lies in that free ball
//! (1-Lipschitz bound). The returned dense poses are exactly the certified
//! chord end points, so the returned polyline is Δ-safe itself.

use std::collections::hash_map::Entry;
use std::collections::HashMap;
use std::f64::consts::{FRAC_1_SQRT_2, PI, TAU};
use std::hash::{BuildHasherDefault, Hasher};

use super::heap::{key, node_of, OpenList};
use super::{check_endpoint, validate as search_validate, Budget, Limits, Query, Stats};
use crate::clearance::point_clearance;
use crate::error::{invalid, Error, Result};
use crate::grid::Grid;
use crate::los::line_of_sight;

/// A pose: position (cell units) and heading (radians, counter-clockwise from +x).
pub type Pose = [f64; 3];

/// Shortest Dubins paths (Dubins 1957; the closed forms of Shkel & Lumelsky
/// 2001): the six words `LSL, RSR, LSR, RSL, RLR, LRL` between two poses for a
/// forward-only car of minimum turning radius `r`.
pub mod dubins {
    use super::{advance, wrap, Pose};
    use std::f64::consts::TAU;

    /// One segment type: left arc, straight, right arc.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Seg {
        /// Counter-clockwise arc of radius r.
        L,
        /// Straight line.
        S,
        /// Clockwise arc of radius r.
        R,
    }

    impl Seg {
        /// Curvature sign: +1 (left), 0 (straight), −1 (right).
        pub fn sign(self) -> f64 {
            match self {
                Seg::L => 1.0,
                Seg::S => 0.0,
                Seg::R => -1.0,
            }
        }
    }

    use Seg::{L, R, S};

    /// The six Dubins words.
    pub const WORDS: [[Seg; 3]; 6] = [
        [L, S, L],
        [R, S, R],
        [L, S, R],
        [R, S, L],
        [R, L, R],
        [L, R, L],
    ];

    /// A Dubins path: its word and segment lengths in units of `r` (arc
    /// angles in radians, straight length / r).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct DubinsPath {
        /// Segment types.
        pub word: [Seg; 3],
        /// Normalised segment lengths.
        pub params: [f64; 3],
        /// Turning radius (cell units).
        pub radius: f64,
    }

    impl DubinsPath {
        /// Total length (cell units).
        pub fn length(&self) -> f64 {
            (self.params[0] + self.params[1] + self.params[2]) * self.radius
        }
        /// `(signed curvature, length)` of the three segments (cell units).
        pub fn segments(&self) -> [(f64, f64); 3] {
            std::array::from_fn(|i| {
                (
                    self.word[i].sign() / self.radius,
                    self.params[i] * self.radius,
                )
            })
        }
        /// The pose reached from `start`.
        pub fn endpoint(&self, start: &Pose) -> Pose {
            let mut p = *start;
            for (k, len) in self.segments() {
                p = advance(&p, k, len);
            }
            p
        }
    }

    /// `x` mod 2π in `[0, 2π)`, with values within 1e-10 of 2π snapped to 0
    /// (so that an arc that should vanish is not a full loop).
    pub fn mod2pi(x: f64) -> f64 {
        let r = x.rem_euclid(TAU);
        if r >= TAU - 1e-10 {
            0.0
        } else {
            r
        }
    }

    /// Normalised parameters of word `w` (index into [`WORDS`]) for the
    /// normalised distance `d` and the headings `a`, `b` relative to the
    /// start→goal direction; `None` when the word is infeasible.
    fn word_params(w: usize, d: f64, a: f64, b: f64) -> Option<[f64; 3]> {
        let (sa, ca, sb, cb) = (a.sin(), a.cos(), b.sin(), b.cos());
        let cab = (a - b).cos();
        let sqrt0 = |x: f64| -> Option<f64> {
            if x < -1e-10 {
                None
            } else {
                Some(x.max(0.0).sqrt())
            }
        };
        match w {
            0 => {
                // LSL
                let p = sqrt0(2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb))?;
                let th = (cb - ca).atan2(d + sa - sb);
                Some([mod2pi(th - a), p, mod2pi(b - th)])
            }
            1 => {
                // RSR
                let p = sqrt0(2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa))?;
                let th = (ca - cb).atan2(d - sa + sb);
                Some([mod2pi(a - th), p, mod2pi(th - b)])
            }
            2 => {
                // LSR
                let p = sqrt0(-2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb))?;
                let th = (-ca - cb).atan2(d + sa + sb) - (-2.0f64).atan2(p);
                Some([mod2pi(th - a), p, mod2pi(th - b)])
            }
            3 => {
                // RSL
                let p = sqrt0(-2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb))?;
                let th = (ca + cb).atan2(d - sa - sb) - 2.0f64.atan2(p);
                Some([mod2pi(a - th), p, mod2pi(b - th)])
            }
            4 => {
                // RLR
                let c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0;
                if c.abs() > 1.0 + 1e-10 {
                    return None;
                }
                let p = mod2pi(TAU - c.clamp(-1.0, 1.0).acos());
                let th = (ca - cb).atan2(d - sa + sb);
                let t = mod2pi(a - th + p / 2.0);
                Some([t, p, mod2pi(a - b - t + p)])
            }
            _ => {
                // LRL
                let c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0;
                if c.abs() > 1.0 + 1e-10 {
                    return None;
                }
                let p = mod2pi(TAU - c.clamp(-1.0, 1.0).acos());
                let th = (ca - cb).atan2(d + sa - sb);
                let t = mod2pi(-a - th + p / 2.0);
                Some([t, p, mod2pi(b - a - t + p)])
            }
        }
    }

    /// Normalised problem `(d, α, β)` of the path `s → t` with radius `r`.
    fn normalise(s: &Pose, t: &Pose, r: f64) -> (f64, f64, f64) {
        let (dx, dy) = (t[0] - s[0], t[1] - s[1]);
        let dist = (dx * dx + dy * dy).sqrt();
        let phi = if dist > 0.0 { dy.atan2(dx) } else { 0.0 };
        (dist / r, mod2pi(s[2] - phi), mod2pi(t[2] - phi))
    }

    /// Every feasible word from `s` to `t` with radius `r`, shortest first;
    /// each verified by integrating it (end point within [`END_TOLERANCE`]
    /// cells and radians of `t`). Returns the paths and their count.
    pub fn all(s: &Pose, t: &Pose, r: f64) -> ([DubinsPath; 6], usize) {
        let (d, a, b) = normalise(s, t, r);
        let mut out = [DubinsPath {
            word: WORDS[0],
            params: [0.0; 3],
            radius: r,
        }; 6];
        let mut n = 0;
        for (w, word) in WORDS.iter().enumerate() {
            if let Some(params) = word_params(w, d, a, b) {
                let path = DubinsPath {
                    word: *word,
                    params,
                    radius: r,
                };
                let e = path.endpoint(s);
                let err = ((e[0] - t[0]).hypot(e[1] - t[1])).max(wrap(e[2] - t[2]).abs());
                if err <= super::END_TOLERANCE {
                    out[n] = path;
                    n += 1;
                }
            }
        }
        out[..n].sort_by(|x, y| x.length().total_cmp(&y.length()));
        (out, n)
    }

    /// Length of the shortest Dubins path from `s` to `t` (cell units), the
    /// minimum over the feasible words (not integrated: a heuristic).
    pub fn shortest_length(s: &Pose, t: &Pose, r: f64) -> f64 {
        let (d, a, b) = normalise(s, t, r);
        let mut best = f64::INFINITY;
        for w in 0..6 {
            if let Some(p) = word_params(w, d, a, b) {
                best = best.min(p[0] + p[1] + p[2]);
            }
        }
        best * r
    }
}

/// `x` wrapped to `(−π, π]`.
#[inline]
pub fn wrap(x: f64) -> f64 {
    let r = (x + PI).rem_euclid(TAU) - PI;
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// The pose after driving the signed arc length `s` (negative = reverse) with
/// signed curvature `k` (1/cells, positive = left) from `p`. The heading is
/// not wrapped.
#[inline]
pub fn advance(p: &Pose, k: f64, s: f64) -> Pose {
    let th = p[2];
    if k == 0.0 {
        [p[0] + s * th.cos(), p[1] + s * th.sin(), th]
    } else {
        let t1 = th + k * s;
        [
            p[0] + (t1.sin() - th.sin()) / k,
            p[1] - (t1.cos() - th.cos()) / k,
            t1,
        ]
    }
}

/// Number of chords covering an arc of curvature `|k|` and length `len` so that
/// each chord's sagitta is at most `smax`, and that sagitta (cell units).
pub fn chords(k: f64, len: f64, smax: f64) -> (usize, f64) {
    let k = k.abs();
    if k == 0.0 || len == 0.0 {
        return (1, 0.0);
    }
    let phi = k * len;
    // chord angle φc with (1 − cos(φc/2)) / k ≤ smax, at most π/4
    let c = 1.0 - smax * k;
    let phi_max = if c <= (PI / 8.0).cos() {
        PI / 4.0
    } else {
        2.0 * c.acos()
    };
    let n = ((phi / phi_max).ceil() as usize).clamp(1, 1 << 16);
    let half = phi / (2.0 * n as f64);
    // 1 − cos(x) = 2 sin²(x/2), accurate for small x
    let s = 2.0 * (half / 2.0).sin().powi(2) / k;
    (n, s)
}

/// Whether the chord `a → b` of an arc with sagitta `s` certifies the arc at
/// margin `delta` (module docs): exact clearance `≥ Δ + s` (inflated), or for
/// straight pieces (`s = 0`) the line of sight at Δ (the classic rules at Δ = 0).
#[inline]
pub fn chord_certified(g: &Grid<2>, a: &[f64; 2], b: &[f64; 2], delta: f64, s: f64) -> bool {
    if s == 0.0 {
        line_of_sight(g, a, b, delta)
    } else {
        line_of_sight(g, a, b, delta + s * (1.0 + 1e-6) + 1e-9)
    }
}

/// Options of the search (lengths in cell units).
#[derive(Debug, Clone, Copy)]
pub struct HybridConfig {
    /// Minimum turning radius R (cells).
    pub turning_radius: f64,
    /// Arc length of a motion primitive (cells).
    pub step: f64,
    /// Heading bins of the closed set.
    pub heading_bins: usize,
    /// Allow reverse motions (Reeds–Shepp car).
    pub reverse: bool,
    /// Cost multiplier of reverse motion (≥ 1).
    pub reverse_cost: f64,
    /// Cost of switching between forward and reverse (cells).
    pub switch_cost: f64,
    /// Cost of changing the steering (curvature) between primitives (cells).
    pub steer_change_cost: f64,
    /// Largest chord sagitta used to certify arcs (cells).
    pub max_sagitta: f64,
    /// Largest number of nodes kept in the pool (memory guard, 48 bytes each;
    /// reaching it is a [`Error::LimitReached`]).
    pub max_nodes: usize,
}

impl Default for HybridConfig {
    fn default() -> Self {
        Self {
            turning_radius: 2.0,
            step: std::f64::consts::SQRT_2,
            heading_bins: 72,
            reverse: false,
            reverse_cost: 2.0,
            switch_cost: 2.0,
            steer_change_cost: 0.05,
            max_sagitta: 0.02,
            max_nodes: 1 << 23,
        }
    }
}

/// One query (cell units).
#[derive(Debug, Clone, Copy)]
pub struct HybridQuery {
    /// Start pose.
    pub start: Pose,
    /// Goal position.
    pub goal: [f64; 2],
    /// Goal heading (radians), or `None` for any heading.
    pub goal_heading: Option<f64>,
    /// Margin Δ (cells).
    pub delta: f64,
    /// Search limits.
    pub limits: Limits,
}

/// A found path.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridPlan {
    /// Dense poses (cell units, headings wrapped to (−π, π]): the certified
    /// chord end points, `poses[0]` = start, last = goal.
    pub poses: Vec<Pose>,
    /// Driving direction of each chord (+1 forward, −1 reverse), `poses.len() − 1`.
    pub directions: Vec<i8>,
    /// Arc length of the driven curve (cells).
    pub length: f64,
    /// Path cost (cells): arc length with the reverse multiplier and penalties.
    pub cost: f64,
    /// Search statistics.
    pub stats: Stats,
}

/// A multiplicative hasher for the slot keys (SipHash is needlessly slow here).
#[derive(Default)]
struct SlotHasher(u64);

impl Hasher for SlotHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (x ^ (x >> 31)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

type SlotMap = HashMap<u64, Slot, BuildHasherDefault<SlotHasher>>;

#[derive(Debug, Clone, Copy)]
struct Slot {
    best: u32,
    closed: bool,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    pose: Pose,
    g: f64,
    parent: u32,
    /// Steering of the primitive that reached this node (−1, 0, +1; 2 at the start).
    steer: i8,
    /// Direction of that primitive (±1; 0 at the start).
    dir: i8,
    slot: u64,
}

/// The 2D king-move BFS lower bound `h_2d` (module docs).
struct Holonomic {
    dist: Vec<u32>,
    shape: [usize; 2],
}

impl Holonomic {
    fn new(g: &Grid<2>, delta: f64, goal: &[f64; 2]) -> Self {
        let shape = g.shape();
        let n = g.len();
        // 0 unknown, 1 relaxed, 2 not relaxed
        let mut state = vec![0u8; n];
        let relaxed = |state: &mut Vec<u8>, k: usize| -> bool {
            if state[k] == 0 {
                // An occupied cell holds no point with D > 0. A free cell may hold a
                // Δ-safe point only if D(centre) ≥ Δ − √2/2 (taken slightly below,
                // so rounding never drops a cell): free for Δ ≤ √2/2.
                let need = delta - FRAC_1_SQRT_2 - 1e-9;
                let ok = !g.occupancy()[k]
                    && (need <= 0.0 || {
                        let c = Grid::<2>::centre(g.cell_of_index(k));
                        point_clearance(g, &c, need).0 >= need
                    });
                state[k] = if ok { 1 } else { 2 };
            }
            state[k] == 1
        };
        let mut dist = vec![u32::MAX; n];
        let mut queue = std::collections::VecDeque::new();
        for c in containing_cells(shape, goal).into_iter().flatten() {
            let k = g.index(c);
            if relaxed(&mut state, k) && dist[k] != 0 {
                dist[k] = 0;
                queue.push_back(k);
            }
        }
        while let Some(k) = queue.pop_front() {
            let c = g.cell_of_index(k);
            let dk = dist[k] + 1;
            for dx in -1i64..=1 {
                for dy in -1i64..=1 {
                    let (x, y) = (c[0] as i64 + dx, c[1] as i64 + dy);
                    if (dx == 0 && dy == 0)
                        || x < 0
                        || y < 0
                        || x as usize >= shape[0]
                        || y as usize >= shape[1]
                    {
                        continue;
                    }
                    let kn = g.index([x as usize, y as usize]);
                    if dist[kn] == u32::MAX && relaxed(&mut state, kn) {
                        dist[kn] = dk;
                        queue.push_back(kn);
                    }
                }
            }
        }
        Self { dist, shape }
    }

    /// Lower bound on the length of any Δ-safe path from `u` to the goal
    /// (infinity when none exists).
    fn h(&self, u: &[f64; 2]) -> f64 {
        let mut best = u32::MAX;
        for c in containing_cells(self.shape, u).into_iter().flatten() {
            best = best.min(self.dist[c[0] * self.shape[1] + c[1]]);
        }
        if best == u32::MAX {
            f64::INFINITY
        } else {
            (best as f64 - 1.0).max(0.0)
        }
    }
}

/// The (up to 4) in-grid cells whose closed box contains `u`.
fn containing_cells(shape: [usize; 2], u: &[f64; 2]) -> [Option<[usize; 2]>; 4] {
    let mut ax: [[Option<usize>; 2]; 2] = [[None; 2]; 2];
    for a in 0..2 {
        let f = u[a].floor();
        let n = shape[a] as f64;
        if f >= 0.0 && f < n {
            ax[a][0] = Some(f as usize);
        }
        if f == u[a] && f >= 1.0 && f - 1.0 < n {
            ax[a][1] = Some(f as usize - 1);
        }
    }
    let mut out = [None; 4];
    for (i, x) in ax[0].iter().enumerate() {
        for (j, y) in ax[1].iter().enumerate() {
            if let (Some(x), Some(y)) = (x, y) {
                out[2 * i + j] = Some([*x, *y]);
            }
        }
    }
    out
}

/// Heading bin of `th` among `bins`.
#[inline]
fn heading_bin(th: f64, bins: usize) -> u64 {
    let b = (th.rem_euclid(TAU) / TAU * bins as f64).floor() as u64;
    b.min(bins as u64 - 1)
}

/// A piece of a path: `(signed curvature (1/cells), arc length ≥ 0 (cells),
/// direction ±1)`.
type Segment = (f64, f64, i8);

/// Walks the chords of `segs` (`(signed curvature, arc length ≥ 0, direction)`)
/// from `p`: straight segments are split into pieces of at most `piece`,
/// arcs by [`chords`]. Calls `f(a, b, sagitta, direction)` per chord and
/// stops early (returning false) when it returns false.
fn walk(
    p: &Pose,
    segs: &[Segment],
    smax: f64,
    piece: f64,
    mut f: impl FnMut(&Pose, &Pose, f64, i8) -> bool,
) -> bool {
    let mut cur = *p;
    for &(k, len, dir) in segs {
        if len <= 0.0 {
            continue;
        }
        let (n, s) = if k == 0.0 {
            (((len / piece).ceil() as usize).clamp(1, 1 << 20), 0.0)
        } else {
            chords(k, len, smax)
        };
        let sign = dir as f64;
        let mut a = cur;
        for i in 1..=n {
            // the last chord ends exactly where the primitive's node is
            let t = if i == n {
                len
            } else {
                len * i as f64 / n as f64
            };
            let b = advance(&cur, k, sign * t);
            if !f(&a, &b, s, dir) {
                return false;
            }
            a = b;
        }
        cur = a;
    }
    true
}

/// Validates a query and its options (messages in world units).
fn validate(g: &Grid<2>, q: &HybridQuery, cfg: &HybridConfig) -> Result<()> {
    let res = g.resolution();
    // Δ, the start/goal positions and the timeout: the checks every planner shares
    search_validate(
        g,
        &Query {
            start: [q.start[0], q.start[1]],
            goal: q.goal,
            delta: q.delta,
            limits: q.limits,
        },
    )?;
    if !q.start[2].is_finite() {
        return Err(invalid(format!(
            "start_heading must be finite, got {}",
            q.start[2]
        )));
    }
    if let Some(h) = q.goal_heading {
        if !h.is_finite() {
            return Err(invalid(format!("goal_heading must be finite, got {h}")));
        }
    }
    if !(cfg.turning_radius.is_finite() && cfg.turning_radius > 0.0) {
        return Err(invalid(format!(
            "turning_radius must be finite and > 0 metres, got {}",
            cfg.turning_radius * res
        )));
    }
    let shape = g.shape();
    let diag = (shape[0] as f64).hypot(shape[1] as f64);
    if cfg.turning_radius > MAX_RADIUS_DIAGONALS * diag {
        return Err(invalid(format!(
            "turning_radius {} m exceeds {MAX_RADIUS_DIAGONALS} grid diagonals ({} m): \
             such a car cannot turn within the map",
            cfg.turning_radius * res,
            MAX_RADIUS_DIAGONALS * diag * res
        )));
    }
    if !(cfg.step.is_finite() && cfg.step > 0.0) {
        return Err(invalid(format!(
            "step must be finite and > 0 metres, got {}",
            cfg.step * res
        )));
    }
    if cfg.heading_bins == 0 || cfg.heading_bins > 1 << 16 {
        return Err(invalid(format!(
            "heading_bins must be in 1..=65536, got {}",
            cfg.heading_bins
        )));
    }
    if !(cfg.reverse_cost.is_finite() && cfg.reverse_cost >= 1.0) {
        return Err(invalid(format!(
            "reverse_cost must be finite and >= 1, got {}",
            cfg.reverse_cost
        )));
    }
    for (name, v) in [
        ("switch_cost", cfg.switch_cost),
        ("steer_change_cost", cfg.steer_change_cost),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(invalid(format!("{name} must be finite and >= 0, got {v}")));
        }
    }
    if !(cfg.max_sagitta.is_finite() && cfg.max_sagitta > 0.0) {
        return Err(invalid(format!(
            "max_sagitta must be finite and > 0, got {}",
            cfg.max_sagitta
        )));
    }
    Ok(())
}

/// The obstacle-free connections from `p` to the goal, shortest first, as
/// segment lists; at most 6.
fn analytic_candidates(
    p: &Pose,
    goal: &[f64; 2],
    goal_heading: Option<f64>,
    r: f64,
) -> Vec<(f64, Vec<Segment>)> {
    let mut out = Vec::new();
    match goal_heading {
        Some(h) => {
            let (paths, n) = dubins::all(p, &[goal[0], goal[1], h], r);
            for path in &paths[..n] {
                let segs = path.segments().map(|(k, l)| (k, l, 1i8)).to_vec();
                out.push((path.length(), segs));
            }
        }
        None => {
            // Arc (left, then right) until the heading points at the goal, then straight.
            for side in [1.0f64, -1.0] {
                let (s, c) = p[2].sin_cos();
                let centre = [p[0] - side * r * s, p[1] + side * r * c];
                let v = [goal[0] - centre[0], goal[1] - centre[1]];
                let rho = v[0].hypot(v[1]);
                if rho < r {
                    continue;
                }
                let gamma = v[1].atan2(v[0]);
                let a0 = p[2] - side * PI / 2.0; // radius angle of the car on the circle
                let at = gamma - side * (r / rho).min(1.0).acos();
                let arc = dubins::mod2pi(side * (at - a0)) * r;
                let straight = (rho * rho - r * r).max(0.0).sqrt();
                let segs = vec![(side / r, arc, 1i8), (0.0, straight, 1i8)];
                // verify by integration: the straight must end at the goal
                let mut e = advance(p, side / r, arc);
                e = advance(&e, 0.0, straight);
                if (e[0] - goal[0]).hypot(e[1] - goal[1]) <= END_TOLERANCE {
                    out.push((arc + straight, segs));
                }
            }
            out.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }
    out
}

/// How far (cells, radians) an analytic expansion integrated from its closed
/// form may end from the goal pose; the last chord is then moved onto the goal
/// exactly and certified as moved.
pub const END_TOLERANCE: f64 = 1e-6;

/// Largest turning radius accepted, in grid diagonals: a car that cannot turn
/// within a thousand maps is not a planning problem, and the arcs' closed
/// forms stay accurate to far below [`END_TOLERANCE`] up to it.
pub const MAX_RADIUS_DIAGONALS: f64 = 1000.0;

/// Distance to the goal (cells) per expansion between analytic-expansion tries
/// (at most every 16th expansion away from the goal, every one near it).
const ANALYTIC_SCALE: f64 = 8.0;

/// Hybrid A* from `q.start` to `q.goal` (module docs).
pub fn hybrid_astar(g: &Grid<2>, q: &HybridQuery, cfg: &HybridConfig) -> Result<HybridPlan> {
    validate(g, q, cfg)?;
    let budget = Budget::new(q.limits);
    let delta = q.delta;
    let start_xy = [q.start[0], q.start[1]];
    check_endpoint(g, "start", &start_xy, delta)?;
    check_endpoint(g, "goal", &q.goal, delta)?;
    let mut stats = Stats::default();
    let r = cfg.turning_radius;
    let kappa = 1.0 / r;
    let step = cfg.step;
    let smax = cfg.max_sagitta;
    let bins = cfg.heading_bins;
    let start = [q.start[0], q.start[1], wrap(q.start[2])];
    let no_path = |stats: &Stats| {
        Error::NoPath(format!(
            "goal {:?} is not reachable from start {:?} with clearance {} m and turning radius {} m \
             ({} nodes expanded)",
            g.to_world(&q.goal),
            g.to_world(&start_xy),
            delta * g.resolution(),
            r * g.resolution(),
            stats.expanded
        ))
    };

    // trivial query: already at the goal
    if start_xy == q.goal
        && q.goal_heading
            .is_none_or(|h| wrap(h - start[2]).abs() < 1e-12)
    {
        stats.runtime_s = budget.elapsed();
        return Ok(HybridPlan {
            poses: vec![start],
            directions: vec![],
            length: 0.0,
            cost: 0.0,
            stats,
        });
    }

    let holo = Holonomic::new(g, delta, &q.goal);
    let goal_pose = q.goal_heading.map(|h| [q.goal[0], q.goal[1], h]);
    let use_dubins_h = !cfg.reverse && goal_pose.is_some();
    let heuristic = |p: &Pose| -> (f64, f64, f64) {
        let h2 = holo.h(&[p[0], p[1]]);
        let eu = (p[0] - q.goal[0]).hypot(p[1] - q.goal[1]);
        let hk = match goal_pose {
            Some(gp) if use_dubins_h => dubins::shortest_length(p, &gp, r),
            _ => eu,
        };
        (hk.max(h2), h2 - eu, eu)
    };
    let slot_of = |p: &Pose| -> u64 {
        let c = g.cell_containing(&[p[0], p[1]]);
        g.index(c) as u64 * bins as u64 + heading_bin(p[2], bins)
    };

    let (h0, _, _) = heuristic(&start);
    if !h0.is_finite() {
        stats.runtime_s = budget.elapsed();
        return Err(no_path(&stats));
    }
    let mut nodes: Vec<Node> = vec![Node {
        pose: start,
        g: 0.0,
        parent: 0,
        steer: 2,
        dir: 0,
        slot: slot_of(&start),
    }];
    let mut slots = SlotMap::default();
    slots.insert(
        nodes[0].slot,
        Slot {
            best: 0,
            closed: false,
        },
    );
    let mut open = OpenList::default();
    open.push(key(h0, h0, 0));
    stats.generated = 1;
    let dirs: &[i8] = if cfg.reverse { &[1, -1] } else { &[1] };
    let fast_need = delta + step * (1.0 + 1e-9) + 1e-9;

    while let Some(top) = open.pop() {
        let id = node_of(top);
        let nd = nodes[id as usize];
        {
            let slot = slots.get_mut(&nd.slot).expect("slot of a pushed node");
            if slot.closed || slot.best != id {
                continue; // stale entry
            }
            budget.check(stats.expanded)?;
            slot.closed = true;
        }
        stats.expanded += 1;

        // analytic expansion: tried more often closer to the goal
        let (_, detour, eu) = heuristic(&nd.pose);
        let every = ((eu / ANALYTIC_SCALE) as u64).clamp(1, 16);
        if stats.expanded == 1
            || (detour <= 1.5 && stats.expanded % every == 0)
            || stats.expanded % 32 == 0
        {
            let cands = analytic_candidates(&nd.pose, &q.goal, q.goal_heading, r);
            let shortest = cands.first().map_or(0.0, |c| c.0);
            for (len, segs) in cands {
                if len > 2.0 * shortest + 1e-9 {
                    break; // long detours are left to the search
                }
                // The chords, the last one ending exactly at the goal: moved by
                // at most END_TOLERANCE, it is certified with that added to
                // its sagitta (the arc it replaces stays within both).
                let mut pieces: Vec<(Pose, Pose, f64)> = Vec::new();
                walk(&nd.pose, &segs, smax, step, |a, b, s, _| {
                    pieces.push((*a, *b, s));
                    true
                });
                if let Some(last) = pieces.last_mut() {
                    let moved = (last.1[0] - q.goal[0]).hypot(last.1[1] - q.goal[1]);
                    last.1[0] = q.goal[0];
                    last.1[1] = q.goal[1];
                    if last.2 > 0.0 {
                        last.2 += moved; // a straight piece is its own chord
                    }
                }
                let ok = pieces.iter().all(|(a, b, s)| {
                    stats.los_checks += 1;
                    chord_certified(g, &xy(a), &xy(b), delta, *s)
                });
                if ok {
                    stats.runtime_s = budget.elapsed();
                    return Ok(assemble(&nodes, id, &segs, cfg, nd.g + len, stats, &q.goal));
                }
            }
        }

        // successors
        let need = fast_need * 1.01;
        let fast = point_clearance(g, &xy(&nd.pose), need).0 >= fast_need;
        for &dir in dirs {
            for steer in [-1i8, 0, 1] {
                let k = steer as f64 * kappa;
                let end = advance(&nd.pose, k, dir as f64 * step);
                let end_xy = [end[0], end[1]];
                if !g.contains(&end_xy) {
                    continue;
                }
                let mut cost = step * if dir < 0 { cfg.reverse_cost } else { 1.0 };
                if nd.steer != 2 && nd.steer != steer {
                    cost += cfg.steer_change_cost;
                }
                if nd.dir != 0 && nd.dir != dir {
                    cost += cfg.switch_cost;
                }
                let gn = nd.g + cost;
                let sl = slot_of(&end);
                if let Some(s) = slots.get(&sl) {
                    if s.closed || nodes[s.best as usize].g <= gn {
                        continue;
                    }
                }
                if !fast {
                    let ok = walk(&nd.pose, &[(k, step, dir)], smax, step, |a, b, s, _| {
                        stats.los_checks += 1;
                        chord_certified(g, &[a[0], a[1]], &[b[0], b[1]], delta, s)
                    });
                    if !ok {
                        continue;
                    }
                }
                let (h, _, _) = heuristic(&end);
                if !h.is_finite() {
                    continue; // provably cut off from the goal
                }
                if nodes.len() >= cfg.max_nodes.min(u32::MAX as usize - 1) {
                    return Err(Error::LimitReached(format!(
                        "node pool limit of {} nodes reached",
                        cfg.max_nodes
                    )));
                }
                let nid = nodes.len() as u32;
                nodes.push(Node {
                    pose: end,
                    g: gn,
                    parent: id,
                    steer,
                    dir,
                    slot: sl,
                });
                match slots.entry(sl) {
                    Entry::Occupied(mut e) => e.get_mut().best = nid,
                    Entry::Vacant(e) => {
                        e.insert(Slot {
                            best: nid,
                            closed: false,
                        });
                    }
                }
                open.push(key(gn + h, h, nid));
                stats.generated += 1;
            }
        }
    }
    stats.runtime_s = budget.elapsed();
    Err(no_path(&stats))
}

#[inline]
fn xy(p: &Pose) -> [f64; 2] {
    [p[0], p[1]]
}

/// Dense poses of the parent chain ending at `last`, followed by the analytic
/// expansion `segs`.
fn assemble(
    nodes: &[Node],
    last: u32,
    segs: &[Segment],
    cfg: &HybridConfig,
    cost: f64,
    stats: Stats,
    goal: &[f64; 2],
) -> HybridPlan {
    let mut chain = vec![last];
    while chain.last() != Some(&0) {
        chain.push(nodes[*chain.last().unwrap() as usize].parent);
    }
    chain.reverse();
    let kappa = 1.0 / cfg.turning_radius;
    let mut poses = vec![nodes[0].pose];
    let mut directions = Vec::new();
    let mut length = 0.0;
    let mut push = |_: &Pose, b: &Pose, _: f64, d: i8| {
        poses.push(*b);
        directions.push(d);
        true
    };
    for w in chain.windows(2) {
        let (p, c) = (&nodes[w[0] as usize], &nodes[w[1] as usize]);
        let seg = [(c.steer as f64 * kappa, cfg.step, c.dir)];
        walk(&p.pose, &seg, cfg.max_sagitta, cfg.step, &mut push);
        length += cfg.step;
    }
    let tail = nodes[last as usize].pose;
    walk(&tail, segs, cfg.max_sagitta, cfg.step, &mut push);
    length += segs.iter().map(|s| s.1).sum::<f64>();
    // The last pose is the goal exactly (its chord was certified as moved).
    if let Some(p) = poses.last_mut() {
        p[0] = goal[0];
        p[1] = goal[1];
    }
    for p in poses.iter_mut() {
        p[2] = wrap(p[2]);
    }
    HybridPlan {
        poses,
        directions,
        length,
        cost,
        stats,
    }
}

#[cfg(test)]
mod tests {
    use super::dubins::{all, mod2pi, shortest_length, Seg};
    use super::*;

    use crate::testutil::{grid_from_rows as grid, lcg};

    /// Independent reference: shortest CSC / CCC length found by scanning the
    /// first arc's angle and solving the tangency condition by bisection
    /// (geometry of circles and tangent lines, no closed forms).
    fn scan_reference(s: &Pose, t: &Pose, r: f64) -> f64 {
        let centre = |p: &Pose, side: f64| -> [f64; 2] {
            [p[0] - side * r * p[2].sin(), p[1] + side * r * p[2].cos()]
        };
        let mut best = f64::INFINITY;
        let n = 20000;
        for s1 in [1.0f64, -1.0] {
            for s3 in [1.0f64, -1.0] {
                let cg = centre(t, s3);
                // CSC: after an arc of angle u (side s1), the straight along the
                // heading must be tangent to the goal circle on the correct side:
                // the signed offset of cg from the line equals s3 * r.
                let f = |u: f64| -> (f64, Pose) {
                    let p = advance(s, s1 / r, u * r);
                    let (sn, cs) = p[2].sin_cos();
                    let off = -(cg[0] - p[0]) * sn + (cg[1] - p[1]) * cs;
                    (off - s3 * r, p)
                };
                let csc_len = |u: f64, p: &Pose| -> Option<f64> {
                    let (sn, cs) = p[2].sin_cos();
                    let along = (cg[0] - p[0]) * cs + (cg[1] - p[1]) * sn;
                    if along < -1e-9 {
                        return None;
                    }
                    // last arc from heading p[2] to t[2] in direction s3
                    let last = mod2pi(s3 * (t[2] - p[2]));
                    Some(u * r + along.max(0.0) + last * r)
                };
                let mut prev = f(0.0);
                for i in 1..=n {
                    let u = TAU * i as f64 / n as f64;
                    let cur = f(u);
                    if prev.0 == 0.0 || prev.0.signum() != cur.0.signum() {
                        let (mut lo, mut hi) = (TAU * (i - 1) as f64 / n as f64, u);
                        for _ in 0..80 {
                            let m = 0.5 * (lo + hi);
                            if f(m).0.signum() == f(lo).0.signum() {
                                lo = m;
                            } else {
                                hi = m;
                            }
                        }
                        let (_, p) = f(lo);
                        if let Some(l) = csc_len(lo, &p) {
                            best = best.min(l);
                        }
                    }
                    prev = cur;
                }
                // CCC (s1, −s1, s1 = s3): middle circle tangent to the first at
                // the point reached, at distance 2r from the goal circle.
                if s1 == s3 {
                    let gfun = |u: f64| -> (f64, Pose) {
                        let p = advance(s, s1 / r, u * r);
                        let cm = centre(&p, -s1);
                        ((cm[0] - cg[0]).hypot(cm[1] - cg[1]) - 2.0 * r, p)
                    };
                    let mut prev = gfun(0.0);
                    for i in 1..=n {
                        let u = TAU * i as f64 / n as f64;
                        let cur = gfun(u);
                        if prev.0 == 0.0 || prev.0.signum() != cur.0.signum() {
                            let (mut lo, mut hi) = (TAU * (i - 1) as f64 / n as f64, u);
                            for _ in 0..80 {
                                let m = 0.5 * (lo + hi);
                                if gfun(m).0.signum() == gfun(lo).0.signum() {
                                    lo = m;
                                } else {
                                    hi = m;
                                }
                            }
                            let (_, p) = gfun(lo);
                            let cm = centre(&p, -s1);
                            // contact point of the middle and goal circles
                            let mid = [(cm[0] + cg[0]) / 2.0, (cm[1] + cg[1]) / 2.0];
                            // heading at the contact, driving around cm in direction -s1
                            let ang = (mid[1] - cm[1]).atan2(mid[0] - cm[0]);
                            let h_mid = ang - s1 * PI / 2.0;
                            let m_arc = mod2pi(-s1 * (h_mid - p[2]));
                            let l_arc = mod2pi(s1 * (t[2] - h_mid));
                            best = best.min((lo + m_arc + l_arc) * r);
                        }
                        prev = cur;
                    }
                }
            }
        }
        best
    }

    #[test]
    fn words_reach_the_goal_and_match_the_scan_reference() {
        let mut st = 5u64;
        for _ in 0..150 {
            let s = [
                lcg(&mut st) * 10.0,
                lcg(&mut st) * 10.0,
                lcg(&mut st) * 7.0 - 3.5,
            ];
            let t = [
                lcg(&mut st) * 10.0,
                lcg(&mut st) * 10.0,
                lcg(&mut st) * 7.0 - 3.5,
            ];
            let r = 0.5 + lcg(&mut st) * 3.0;
            let (paths, n) = all(&s, &t, r);
            assert!(n >= 1);
            for p in &paths[..n] {
                let e = p.endpoint(&s);
                assert!((e[0] - t[0]).hypot(e[1] - t[1]) < 1e-6);
                assert!(wrap(e[2] - t[2]).abs() < 1e-6);
            }
            let best = paths[0].length();
            assert!((best - shortest_length(&s, &t, r)).abs() < 1e-9);
            let reference = scan_reference(&s, &t, r);
            assert!(
                (best - reference).abs() < 1e-6 * (1.0 + reference),
                "{s:?} -> {t:?}, r = {r}: {best} vs reference {reference}"
            );
            assert!(best >= (t[0] - s[0]).hypot(t[1] - s[1]) - 1e-12);
        }
    }

    #[test]
    fn dubins_closed_form_cases() {
        let r = 2.0;
        // straight ahead
        let (p, _) = all(&[1.0, 1.0, 0.0], &[6.0, 1.0, 0.0], r);
        assert!((p[0].length() - 5.0).abs() < 1e-12);
        // quarter circle left
        let (p, _) = all(&[0.0, 0.0, 0.0], &[r, r, PI / 2.0], r);
        assert!((p[0].length() - PI * r / 2.0).abs() < 1e-9);
        assert_eq!(p[0].word[0], Seg::L);
        // U-turn right: half circle
        let (p, _) = all(&[0.0, 0.0, 0.0], &[0.0, -2.0 * r, PI], r);
        assert!((p[0].length() - PI * r).abs() < 1e-9);
        // same pose: zero length
        assert!(shortest_length(&[3.0, 4.0, 1.0], &[3.0, 4.0, 1.0], r) < 1e-9);
    }

    #[test]
    fn chord_sagitta_bounds_the_arc() {
        // every densely sampled arc point is within the sagitta of its chord
        for (k, len) in [(0.5, 1.414), (1.0, 3.0), (0.1, 10.0), (2.0, 0.3)] {
            let (n, s) = chords(k, len, 0.02);
            assert!(s <= 0.02 + 1e-15);
            let p0 = [0.3, 0.2, 0.7];
            for i in 0..n {
                let a = advance(&p0, k, len * i as f64 / n as f64);
                let b = advance(&p0, k, len * (i + 1) as f64 / n as f64);
                let mut worst: f64 = 0.0;
                for j in 0..=200 {
                    let t = len * (i as f64 + j as f64 / 200.0) / n as f64;
                    let x = advance(&p0, k, t);
                    // distance from x to the chord a-b
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let u = (((x[0] - a[0]) * dx + (x[1] - a[1]) * dy) / (dx * dx + dy * dy))
                        .clamp(0.0, 1.0);
                    let d = (x[0] - a[0] - u * dx).hypot(x[1] - a[1] - u * dy);
                    worst = worst.max(d);
                }
                assert!(worst <= s * (1.0 + 1e-9) + 1e-15, "{worst} > {s}");
                assert!(worst >= s * 0.99, "sagitta {s} not tight ({worst})");
            }
        }
    }

    #[test]
    fn arc_certification_rejects_an_arc_whose_chord_is_clear() {
        // Cell (4, 3) is the box [4, 5] x [3, 4]. The right-turning arc of radius 3
        // around (4.5, 0) from 120° to 60° touches its bottom edge at (4.5, 3), while
        // its chord (y = 3 sin 60° ≈ 2.598) keeps ≈ 0.402 = the sagitta away from it.
        let mut occ = vec![false; 10 * 8];
        occ[4 * 8 + 3] = true;
        let g = Grid::new(occ, [10, 8], 1.0, [0.0, 0.0]).unwrap();
        let r = 3.0;
        let a0 = 2.0 * PI / 3.0;
        let p0 = [4.5 + r * a0.cos(), r * a0.sin(), a0 - PI / 2.0];
        let (k, len) = (-1.0 / r, r * PI / 3.0);
        let b = advance(&p0, k, len);
        assert!((b[0] - 6.0).abs() < 1e-12 && (b[1] - p0[1]).abs() < 1e-12);
        // one chord over the whole arc (angle π/3): sagitta r (1 − cos π/6)
        let s = r * (1.0 - (PI / 6.0).cos());
        let (pa, pb) = ([p0[0], p0[1]], [b[0], b[1]]);
        let chord_clear = crate::clearance::segment_clearance(&g, &pa, &pb);
        assert!(chord_clear > 0.4);
        // a chord-only test would accept the arc at these margins; the sagitta
        // certificate does not (the arc touches the box)
        for delta in [0.0, 0.1, 0.3] {
            assert!(line_of_sight(&g, &pa, &pb, delta));
            assert!(!chord_certified(&g, &pa, &pb, delta, s));
        }
        // with finer chords the certificate is conservative and consistent
        let (n, s) = chords(k, len, 0.01);
        let mut a = p0;
        let mut arc_min = f64::INFINITY;
        for i in 1..=n {
            let bb = advance(&p0, k, len * i as f64 / n as f64);
            let c = crate::clearance::segment_clearance(&g, &[a[0], a[1]], &[bb[0], bb[1]]);
            arc_min = arc_min.min(c - s);
            a = bb;
        }
        assert!(arc_min <= 1e-12, "the arc touches the box: bound {arc_min}");
    }

    #[test]
    fn plans_are_certified_and_respect_the_radius() {
        let mut st = 9u64;
        let (w, h) = (40usize, 30usize);
        let mut occ = vec![false; w * h];
        for _ in 0..12 {
            let (cx, cy) = (
                (lcg(&mut st) * w as f64) as usize,
                (lcg(&mut st) * h as f64) as usize,
            );
            for x in cx.saturating_sub(1)..(cx + 2).min(w) {
                for y in cy.saturating_sub(1)..(cy + 2).min(h) {
                    occ[x * h + y] = true;
                }
            }
        }
        let g = Grid::new(occ, [w, h], 1.0, [0.0, 0.0]).unwrap();
        let cfg = HybridConfig::default();
        let mut found = 0;
        for _ in 0..20 {
            let q = HybridQuery {
                start: [
                    lcg(&mut st) * 36.0 + 2.0,
                    lcg(&mut st) * 26.0 + 2.0,
                    lcg(&mut st) * 6.0,
                ],
                goal: [lcg(&mut st) * 36.0 + 2.0, lcg(&mut st) * 26.0 + 2.0],
                goal_heading: if found % 2 == 0 { Some(1.0) } else { None },
                delta: 0.5,
                limits: Limits {
                    max_expansions: Some(20000),
                    timeout: None,
                },
            };
            let Ok(p) = hybrid_astar(&g, &q, &cfg) else {
                continue;
            };
            found += 1;
            assert_eq!(p.poses[0], [q.start[0], q.start[1], wrap(q.start[2])]);
            let e = p.poses.last().unwrap();
            assert!((e[0] - q.goal[0]).hypot(e[1] - q.goal[1]) < 1e-6);
            if let Some(hg) = q.goal_heading {
                assert!(wrap(e[2] - hg).abs() < 1e-6);
            }
            for w in p.poses.windows(2) {
                let (a, b) = (&w[0], &w[1]);
                let c = crate::clearance::segment_clearance(&g, &[a[0], a[1]], &[b[0], b[1]]);
                assert!(c >= 0.5, "chord clearance {c}");
                let chord = (b[0] - a[0]).hypot(b[1] - a[1]);
                let dth = wrap(b[2] - a[2]).abs();
                assert!(dth <= 2.0 * (chord / (2.0 * cfg.turning_radius)).min(1.0).asin() + 1e-9);
            }
        }
        assert!(found >= 5, "only {found} plans");
    }

    #[test]
    fn errors() {
        let g = grid(&["....", ".@@.", "....", "...."]);
        let cfg = HybridConfig::default();
        let mut q = HybridQuery {
            start: [1.5, 1.5, 0.0],
            goal: [3.5, 3.5],
            goal_heading: None,
            delta: 0.0,
            limits: Limits::default(),
        };
        assert!(matches!(
            hybrid_astar(&g, &q, &cfg),
            Err(Error::InvalidInput(_))
        ));
        q.start = [0.5, 0.5, f64::NAN];
        assert!(matches!(
            hybrid_astar(&g, &q, &cfg),
            Err(Error::InvalidInput(_))
        ));
        q.start = [0.5, 0.5, 0.0];
        let bad = HybridConfig {
            turning_radius: 0.0,
            ..cfg
        };
        assert!(matches!(
            hybrid_astar(&g, &q, &bad),
            Err(Error::InvalidInput(_))
        ));
        q.limits.max_expansions = Some(0);
        assert!(matches!(
            hybrid_astar(&g, &q, &cfg),
            Err(Error::LimitReached(_))
        ));
        // walled-off goal
        let g = grid(&["..@..", "..@..", "..@..", "..@.."]);
        let q = HybridQuery {
            start: [0.5, 0.5, 0.0],
            goal: [4.5, 0.5],
            goal_heading: None,
            delta: 0.0,
            limits: Limits::default(),
        };
        assert!(matches!(hybrid_astar(&g, &q, &cfg), Err(Error::NoPath(_))));
    }
}
