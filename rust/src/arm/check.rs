//! Configuration checks of a robot against a world: the verdict (safe,
//! collision, self-collision), lower bounds on each link's clearance, and the
//! exact clearance with its gradient.
//!
//! Rule: a configuration is accepted iff it is inside the limits, every link
//! keeps a *lower bound* of at least Δ (`Margins::world`) from every world
//! source it is not allowed to touch, and every self pair keeps a lower
//! bound of at least `Margins::self_`. Every bound (ball, spheres, exact
//! geometry) has [`GAP_SLACK`] (1e-9 m) subtracted, and the exact geometry's
//! distance is taken whenever the cheaper ball and sphere bounds fall short,
//! so a configuration whose exact clearance is at least Δ + 1e-9 m is
//! accepted and one below Δ never is; overlapping shapes get the negative
//! penetration depth.

use std::sync::Arc;

use parry3d_f64::math::{Pose, Vector};

use crate::arm::model::RobotModel;
use crate::arm::model::{LinkShape, Piece};
use crate::arm::world::{
    contains, gap_between, BodyAt, Gap, Nearest, PosedShape, World, FAR, GRID,
};
use crate::error::{invalid, Result};
use parry3d_f64::bounding_volume::Aabb;

pub use crate::arm::world::GAP_SLACK;

/// The margins a configuration must keep (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// Δ: every link against every world source.
    pub world: f64,
    /// Between the links of every self pair.
    pub self_: f64,
}

impl Margins {
    /// Validates both margins (finite, >= 0).
    pub fn new(world: f64, self_: f64) -> Result<Self> {
        for (n, v) in [("clearance", world), ("self_clearance", self_)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(format!("{n} must be finite and >= 0, got {v}")));
            }
        }
        Ok(Self { world, self_ })
    }
}

/// Outcome of [`Env::check`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Inside the limits and clear by the margins.
    Safe,
    /// Outside the position limits (coordinate index).
    Limits(usize),
    /// Link `link` is closer than Δ to world source `source` (an obstacle
    /// index or [`GRID`]); `distance` is the lower bound found (m).
    Collision {
        /// Link index.
        link: usize,
        /// Obstacle index or [`GRID`].
        source: usize,
        /// Lower bound on the distance (m).
        distance: f64,
    },
    /// Links `a` and `b` are closer than the self margin.
    SelfCollision {
        /// First link.
        a: usize,
        /// Second link.
        b: usize,
        /// Lower bound on the distance (m).
        distance: f64,
    },
}

/// Reusable per-thread buffers (Pinocchio's Data): joint placements.
#[derive(Default, Clone)]
pub struct Scratch {
    /// World placement of every joint after the last [`Env::forward`].
    pub poses: Vec<Pose>,
}

/// A robot in a world, with the allowed contacts resolved (the pair a check
/// runs on). Immutable, shareable across threads.
#[derive(Clone)]
pub struct Env {
    /// The robot.
    pub robot: Arc<RobotModel>,
    /// The world.
    pub world: Arc<World>,
    /// `allowed[l * (n_obstacles + 1) + i]`: link `l` may touch obstacle `i`
    /// (`i = n_obstacles`: the grid).
    allowed: Vec<bool>,
}

/// A lower bound on a distance, and where it was decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// Lower bound (m), capped at the query's cap.
    pub value: f64,
    /// The world source that gave the minimum (`usize::MAX`: none within the cap).
    pub source: usize,
    /// True when the exact geometry decided it.
    pub exact: bool,
    /// A point fixed to the link (NaN when none) and the unit direction in
    /// which moving it increases the distance (NaN when unknown): the
    /// distance's gradient is `normalᵀ J(body_point)`.
    pub body_point: Vector,
    /// See `body_point`.
    pub normal: Vector,
    /// The nearest obstacle point (NaN when none).
    pub obstacle_point: Vector,
}

impl Bound {
    fn far(cap: f64) -> Self {
        Bound {
            value: cap,
            source: usize::MAX,
            exact: false,
            body_point: Vector::NAN,
            normal: Vector::NAN,
            obstacle_point: Vector::NAN,
        }
    }

    /// The bound of a ball (centre `c`, radius `r`) from its centre's nearest point.
    fn sphere(source: usize, c: Vector, r: f64, n: &Nearest) -> Self {
        let away = (c - n.point).normalize_or_zero();
        Bound {
            value: n.distance - r - GAP_SLACK,
            source,
            exact: false,
            body_point: c,
            // inside a solid the way out is towards the nearest boundary point
            normal: if n.distance < 0.0 { -away } else { away },
            obstacle_point: n.point,
        }
    }
}

/// The convex parts of a link shape at `pose`: `(index, world centre,
/// radius)` of its pieces, or the shape itself (index `usize::MAX`) when it
/// has none.
fn convex_parts(sh: &LinkShape, pose: &Pose) -> Vec<(usize, Vector, f64)> {
    if sh.pieces.is_empty() {
        let bs = sh.shape.shape.compute_bounding_sphere(pose);
        return vec![(usize::MAX, bs.center, bs.radius)];
    }
    sh.pieces
        .iter()
        .enumerate()
        .map(|(k, p)| (k, pose.transform_point(p.centre), p.radius))
        .collect()
}

/// Part `k` of [`convex_parts`].
fn part(sh: &LinkShape, k: usize) -> &PosedShape {
    if k == usize::MAX {
        &sh.shape
    } else {
        &sh.pieces[k].shape
    }
}

/// Lower bound on the gap between a mesh's convex pieces (the mesh at
/// `pose`) and a target, capped at `cap`: `quick(centre, cap)` bounds the
/// target's distance from a point cheaply, `gap(piece, cap)` measures one piece.
fn pieces_gap(
    sh: &LinkShape,
    pose: &Pose,
    cap: f64,
    quick: impl Fn(Vector, f64) -> f64,
    gap: impl Fn(&Piece, f64) -> Gap,
) -> Gap {
    let mut best = Gap {
        distance: cap,
        ..FAR
    };
    // groups of neighbouring pieces first: one bound skips a whole group
    for (gc, gr, range) in &sh.groups {
        let c = pose.transform_point(*gc);
        if quick(c, best.distance + gr) - gr >= best.distance {
            continue;
        }
        for p in &sh.pieces[range.clone()] {
            let c = pose.transform_point(p.centre);
            if quick(c, best.distance + p.radius) - p.radius >= best.distance {
                continue;
            }
            let g = gap(p, best.distance);
            if g.distance < best.distance {
                best = g;
                if best.distance < 0.0 {
                    return best;
                }
            }
        }
    }
    best
}

impl Env {
    /// Pairs `robot` with `world`; `allowed` lists (link, source) contacts
    /// that are never reported (a base on its mounting plate); a source is an
    /// obstacle index or [`GRID`].
    pub fn new(
        robot: Arc<RobotModel>,
        world: Arc<World>,
        allowed: &[(usize, usize)],
    ) -> Result<Self> {
        let n = world.obstacles().len();
        let mut mask = vec![false; robot.links.len() * (n + 1)];
        for &(l, i) in allowed {
            let slot = if i == GRID && world.grid().is_some() {
                n
            } else {
                i
            };
            if l >= robot.links.len() || slot >= n + usize::from(world.grid().is_some()) {
                return Err(invalid(format!(
                    "allowed contact ({l}, {i}) is out of range"
                )));
            }
            mask[l * (n + 1) + slot] = true;
        }
        Ok(Self {
            robot,
            world,
            allowed: mask,
        })
    }

    #[inline]
    fn skip(&self, l: usize, source: usize) -> bool {
        let n = self.world.obstacles().len();
        self.allowed[l * (n + 1) + if source == GRID { n } else { source }]
    }

    /// Joint placements at `q` into `s.poses`.
    #[inline]
    pub fn forward(&self, q: &[f64], s: &mut Scratch) {
        self.robot.kin.forward(q, &mut s.poses);
    }

    /// Lower bound on the distance from link `l` (at the placements in `s`)
    /// to the world, capped at `cap`. The exact geometry is measured against
    /// every source whose ball and sphere bounds are below `exact_below`
    /// (use `exact_below <= 0` for bounds only): first through the convex
    /// pieces that cover a mesh, then, where the pieces' bound is below
    /// `decide`, on the mesh itself.
    pub fn link_world(
        &self,
        l: usize,
        s: &Scratch,
        cap: f64,
        exact_below: f64,
        decide: f64,
    ) -> Bound {
        let link = &self.robot.links[l];
        let jp = s.poses[link.joint];
        let (bc, br) = (jp.transform_point(link.ball.0), link.ball.1);
        let mut best = Bound::far(cap);
        for i in self.world.sources() {
            if self.skip(l, i) {
                continue;
            }
            // 1. the link's ball (compare before subtracting the radius: the
            // rounding of (cap + r) - r must not turn "far" into "near")
            let cap_b = best.value + br + GAP_SLACK;
            let cheap = self.world.source_lower(i, bc, cap_b);
            if cheap >= cap_b {
                continue;
            }
            // the ball's bound: exact for obstacles (cheap already), the EDT's for the grid
            let mut lb = Bound {
                value: cheap - br - GAP_SLACK,
                source: i,
                ..Bound::far(0.0)
            };
            // 2. the link's spheres (they cover the geometry); an early exit
            // below `exact_below` leaves only the exact test to decide
            let mut complete = true;
            if !link.spheres.is_empty() {
                let mut m = Bound::far(best.value);
                for (c, r) in &link.spheres {
                    let c = jp.transform_point(*c);
                    let cap_s = best.value + r + GAP_SLACK;
                    // a cheap bound first (the grid's EDT); the exact point
                    // distance only where that bound could lower the minimum
                    let cheap = self.world.source_lower(i, c, cap_s);
                    if cheap >= cap_s || cheap - r - GAP_SLACK >= m.value {
                        continue; // cannot lower the minimum
                    }
                    if cheap - r - GAP_SLACK >= exact_below {
                        // lowers it but stays clear: the bound will do
                        m = Bound {
                            value: cheap - r - GAP_SLACK,
                            source: i,
                            ..Bound::far(0.0)
                        };
                        continue;
                    }
                    let n = self.world.source_nearest(i, c, cap_s);
                    if n.distance < cap_s && n.distance - r < m.value {
                        m = Bound::sphere(i, c, *r, &n);
                    }
                    if m.value < exact_below && !link.shapes.is_empty() {
                        complete = false;
                        break;
                    }
                }
                if m.value > lb.value {
                    lb = m;
                }
            }
            if complete && lb.value >= best.value {
                continue;
            }
            if complete && (lb.value >= exact_below || link.shapes.is_empty()) {
                best = lb;
                continue;
            }
            // 3. the exact geometry, measured up to `exact_below` at most:
            // beyond it the value only lengthens certified steps, and the
            // cost of a mesh or grid query grows with its cap
            let mut ex = Bound::far(best.value.min(exact_below.max(0.0) + 1e-6));
            for (k, sh) in link.shapes.iter().enumerate() {
                let pose = jp * sh.local;
                let whole = || {
                    let body = BodyAt {
                        shape: &sh.shape,
                        pose,
                        aabb: link.shape_aabb(k, &jp),
                    };
                    self.world.shape_gap(i, &body, ex.value)
                };
                // the grid: cells inside a link are found by the exact test only
                let g = if i == GRID || sh.pieces.is_empty() {
                    whole()
                } else {
                    let g = pieces_gap(
                        sh,
                        &pose,
                        ex.value,
                        |c, cap| self.world.source_lower(i, c, cap),
                        |p, cap| {
                            let c = pose.transform_point(p.centre);
                            let bb = Aabb::from_half_extents(c, Vector::splat(p.radius));
                            self.world.shape_gap(
                                i,
                                &BodyAt {
                                    shape: &p.shape,
                                    pose,
                                    aabb: bb,
                                },
                                cap,
                            )
                        },
                    );
                    let inside = || {
                        self.world
                            .reference(i)
                            .is_some_and(|r| sh.shape.shape.contains_point(&pose, r))
                    };
                    if g.distance < decide {
                        whole()
                    } else if sh.shape.solid && inside() {
                        Gap {
                            distance: -GAP_SLACK,
                            ..FAR
                        }
                    } else {
                        g
                    }
                };
                if g.distance < ex.value {
                    ex = Bound {
                        value: g.distance,
                        source: i,
                        exact: true,
                        body_point: g.body_point,
                        normal: g.normal,
                        obstacle_point: g.obstacle_point,
                    };
                }
                if ex.value < 0.0 {
                    break; // overlapping: no other shape can make it safe
                }
            }
            if !ex.normal.is_finite() && complete {
                // overlap without a known depth: keep the exact value with the
                // deepest sphere's witnesses, which still point out of the obstacle
                ex.body_point = lb.body_point;
                ex.normal = lb.normal;
                ex.obstacle_point = lb.obstacle_point;
            }
            let v = if complete && lb.value > ex.value {
                lb
            } else {
                ex
            };
            if v.value < best.value {
                best = v;
            }
        }
        best
    }

    /// Lower bound on the distance between the links of self pair `k`,
    /// capped; exact geometry below `exact_below`.
    pub fn pair_bound(&self, k: usize, s: &Scratch, cap: f64, exact_below: f64) -> f64 {
        let (a, b) = self.robot.self_pairs[k];
        let (la, lb_) = (&self.robot.links[a], &self.robot.links[b]);
        let (pa, pb) = (s.poses[la.joint], s.poses[lb_.joint]);
        let d = (pa.transform_point(la.ball.0) - pb.transform_point(lb_.ball.0)).length()
            - la.ball.1
            - lb_.ball.1
            - GAP_SLACK;
        if d >= cap {
            return cap;
        }
        let mut lb = d;
        if !la.spheres.is_empty() && !lb_.spheres.is_empty() {
            let mut m = f64::INFINITY;
            'outer: for (ca, ra) in &la.spheres {
                let ca = pa.transform_point(*ca);
                for (cb, rb) in &lb_.spheres {
                    m = m.min((ca - pb.transform_point(*cb)).length() - ra - rb - GAP_SLACK);
                    if m < exact_below {
                        break 'outer;
                    }
                }
            }
            lb = lb.max(m);
        }
        if lb >= cap {
            return cap;
        }
        if lb >= exact_below || la.shapes.is_empty() || lb_.shapes.is_empty() {
            return lb;
        }
        let mut ex = cap;
        for sa in &la.shapes {
            let poa = pa * sa.local;
            for sb in &lb_.shapes {
                let pob = pb * sb.local;
                // the convex pieces first (each shape is its own piece when convex)
                let mut g = ex;
                for (ka, ca, ra) in convex_parts(sa, &poa) {
                    for (kb, cb, rb) in convex_parts(sb, &pob) {
                        if (ca - cb).length() - ra - rb >= g {
                            continue;
                        }
                        let d = gap_between(part(sa, ka), &poa, part(sb, kb), &pob, g).distance;
                        g = g.min(d);
                    }
                }
                let covered = !sa.pieces.is_empty() || !sb.pieces.is_empty();
                if covered && g < exact_below {
                    g = gap_between(&sa.shape, &poa, &sb.shape, &pob, ex).distance;
                } else if covered && contains(&sa.shape, &poa, &sb.shape, &pob) {
                    g = -GAP_SLACK; // one link inside the other's solid mesh
                }
                ex = ex.min(g);
                if ex < 0.0 {
                    return ex;
                }
            }
        }
        ex.max(lb.min(ex))
    }

    /// The verdict at `q` (see the module docs).
    pub fn check(&self, q: &[f64], m: &Margins, s: &mut Scratch) -> Verdict {
        if let Some(i) =
            (0..q.len()).find(|&i| !(q[i] >= self.robot.lower[i] && q[i] <= self.robot.upper[i]))
        {
            return Verdict::Limits(i);
        }
        self.forward(q, s);
        for l in 0..self.robot.links.len() {
            let b = self.link_world(l, s, m.world, m.world, m.world);
            if b.value < m.world {
                return Verdict::Collision {
                    link: l,
                    source: b.source,
                    distance: b.value,
                };
            }
        }
        for k in 0..self.robot.self_pairs.len() {
            let d = self.pair_bound(k, s, m.self_, m.self_);
            if d < m.self_ {
                let (a, b) = self.robot.self_pairs[k];
                return Verdict::SelfCollision { a, b, distance: d };
            }
        }
        Verdict::Safe
    }

    /// Exact clearance of each link to the world, capped at `cap` (m), with
    /// witness points (see [`Bound`]); links touching an obstacle report
    /// their exact value (<= 0) with the deepest sphere's witnesses.
    pub fn link_clearances(&self, q: &[f64], cap: f64, s: &mut Scratch) -> Vec<Bound> {
        self.forward(q, s);
        (0..self.robot.links.len())
            .map(|l| self.link_world(l, s, cap, cap, cap))
            .collect()
    }

    /// Exact minimum over the links of the clearance to the world, capped at
    /// `cap` (m), and the link that attains it (`usize::MAX` if none within the cap).
    pub fn min_clearance(&self, q: &[f64], cap: f64, s: &mut Scratch) -> (Bound, usize) {
        self.forward(q, s);
        let mut best = (Bound::far(cap), usize::MAX);
        for l in 0..self.robot.links.len() {
            let v = best.0.value;
            let b = self.link_world(l, s, v, v, v);
            if b.value < v {
                best = (b, l);
            }
        }
        best
    }

    /// Gradient (nq) of a [`Bound`]'s distance at the placements in `s`:
    /// `normalᵀ J(body_point)` for the point fixed to link `l` (zero when the
    /// bound has no witness).
    pub fn gradient(&self, l: usize, b: &Bound, s: &Scratch, out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        if !(b.normal.is_finite() && b.body_point.is_finite()) || b.normal == Vector::ZERO {
            return;
        }
        let kin = &self.robot.kin;
        for &j in kin.supports(self.robot.links[l].joint) {
            let i = kin.joints()[j].q_index;
            out[i] = b
                .normal
                .dot(kin.point_velocity(j, &s.poses[j], b.body_point));
        }
    }
}
