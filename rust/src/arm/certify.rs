//! Certified joint-space segments: every configuration of
//! `q(t) = q_a + t (q_b - q_a)`, `t ∈ [0, 1]`, keeps the margins.
//!
//! Motion bound. Coordinate `i` moves a point p of link `l` at
//! `|∂p/∂q_i| = a_li <= ρ_li` per unit (the distance from p to the joint's
//! axis for a revolute joint, 1 for a prismatic one), where `ρ_li` bounds the
//! distance from the joint's origin to any point of the link over all
//! configurations ([`RobotModel`]). Over `|t - s| <= τ` every point of the
//! link moves at most
//!
//! - `L τ` with `L = Σ_i ρ_li |Δq_i|` (global), and
//! - `A τ + B τ²/2` with `A = Σ_i a_li(s) |Δq_i|` measured at the sample
//!   (`a_li(s)` <= the distance from the axis to the farthest corner of a
//!   box holding the link) and `B = Σ_{i revolute} |Δq_i| Σ_{k deeper} ρ_lk |Δq_k|`
//!   (the distance to joint i's axis changes only through deeper joints).
//!
//! A sample at which link `l` keeps a lower bound `Δ + m` (m >= 0) therefore
//! certifies the link on `|t - s| <= τ_l`, the largest τ whose displacement
//! bound is <= m; two samples certify the interval between them when, for
//! every link and self pair, their radii add up to its length. Otherwise the
//! interval is split. Self pairs use the global bound of the coordinates
//! that move exactly one of the two links (common joints move both rigidly).
//! Lower bounds come from [`Env::link_world`] / [`Env::pair_bound`], exact
//! on the geometry within `band` of the margin, so the certificate is as
//! sharp as the geometry allows: it fails only when a sample violates the
//! margin, or when an interval shorter than `min_step` cannot be certified.

use crate::arm::check::{Env, Margins, Scratch};
use crate::arm::model::RobotModel;
use crate::error::{invalid, Result};

/// Options of [`certify_segment`].
#[derive(Clone, Copy, Debug)]
pub struct CertifyOptions {
    /// Smallest interval (in `max_i |Δq_i|`, rad or m) that may be split
    /// before the segment is declared uncertifiable.
    pub min_step: f64,
    /// Cap on configurations evaluated.
    pub max_evaluations: usize,
    /// Exact geometry is measured when the cheap bounds are within `band`
    /// (m) of the margin.
    pub band: f64,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        Self {
            min_step: 1e-4,
            max_evaluations: 20_000,
            band: 0.02,
        }
    }
}

/// Why a segment is not certified.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Failure {
    /// An end lies outside the position limits.
    Limits,
    /// A sample's link is closer than Δ to a world source (exact).
    Collision {
        /// Link index.
        link: usize,
        /// Obstacle index or `GRID`.
        source: usize,
    },
    /// A sample's self pair is closer than the self margin (exact).
    SelfCollision {
        /// First link.
        a: usize,
        /// Second link.
        b: usize,
    },
    /// An interval shorter than `min_step` could not be certified.
    MinStep,
    /// `max_evaluations` configurations were not enough.
    MaxEvaluations,
}

/// Outcome of [`certify_segment`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Certificate {
    /// None when the whole segment is certified.
    pub failure: Option<Failure>,
    /// Configurations evaluated.
    pub evaluations: usize,
    /// Parameter of the violating sample or of the uncertified interval.
    pub t: f64,
}

impl Certificate {
    /// True when the whole segment is certified.
    pub fn safe(&self) -> bool {
        self.failure.is_none()
    }
}

/// Per-segment constants of the motion bounds.
struct Rates {
    /// |Δq_i|.
    dq: Vec<f64>,
    /// Global bound L per link.
    global: Vec<f64>,
    /// Second-order term B per link.
    curv: Vec<f64>,
    /// Global bound per self pair.
    pair: Vec<f64>,
}

fn rates(r: &RobotModel, qa: &[f64], qb: &[f64]) -> Rates {
    let nq = r.nq();
    let dq: Vec<f64> = (0..nq).map(|i| (qb[i] - qa[i]).abs()).collect();
    let mut global = Vec::with_capacity(r.links.len());
    let mut curv = Vec::with_capacity(r.links.len());
    for (l, link) in r.links.iter().enumerate() {
        let chain = r.kin.supports(link.joint);
        let mut g = 0.0;
        let mut b = 0.0;
        let mut rev_before = 0.0; // Σ |Δq_j| over revolute joints above
        for &j in chain {
            let i = r.kin.joints()[j].q_index;
            let w = r.rho(l, i) * dq[i];
            g += w;
            b += w * rev_before;
            if r.kin.is_revolute(j) {
                rev_before += dq[i];
            }
        }
        global.push(g);
        curv.push(b);
    }
    let pair = r
        .self_pairs
        .iter()
        .map(|&(a, b)| {
            (0..nq)
                .filter(|&i| r.moves(a, i) != r.moves(b, i))
                .map(|i| (r.rho(a, i) + r.rho(b, i)) * dq[i])
                .sum()
        })
        .collect();
    Rates {
        dq,
        global,
        curv,
        pair,
    }
}

/// Largest τ with `min(L τ, A τ + B τ²/2) <= m`.
#[inline]
fn radius(m: f64, a: f64, b: f64, l: f64) -> f64 {
    if m <= 0.0 {
        return 0.0;
    }
    let t_global = if l > 0.0 { m / l } else { f64::INFINITY };
    let t_local = if b > 0.0 {
        (-a + (a * a + 2.0 * b * m).sqrt()) / b
    } else if a > 0.0 {
        m / a
    } else {
        f64::INFINITY
    };
    t_global.max(t_local)
}

/// One segment under certification: what every sample needs.
struct Segment<'a> {
    env: &'a Env,
    qa: &'a [f64],
    qb: &'a [f64],
    m: &'a Margins,
    rt: Rates,
    band: f64,
}

/// Certified radii at parameter `t` into `out` (links, then self pairs);
/// `Err` is the failure at that sample. Items with `covered[k]` are already
/// certified on the whole interval being split (its two end samples' radii
/// cover it), hence on every sub-interval: they are not measured and get an
/// infinite radius, which only ever pairs with samples inside that interval.
fn evaluate(
    seg: &Segment<'_>,
    t: f64,
    reach: f64,
    covered: &[bool],
    s: &mut Scratch,
    q: &mut [f64],
    out: &mut [f64],
) -> std::result::Result<(), Failure> {
    let Segment {
        env,
        qa,
        qb,
        m,
        rt,
        band,
    } = seg;
    let band = *band;
    for i in 0..q.len() {
        q[i] = qa[i] + t * (qb[i] - qa[i]);
    }
    env.forward(q, s);
    let r = &env.robot;
    let kin = &r.kin;
    for (l, link) in r.links.iter().enumerate() {
        if covered[l] {
            out[l] = f64::INFINITY;
            continue;
        }
        // local rate A at this sample: the distance from each axis to the
        // farthest corner of the link's box (distance to a line is convex,
        // so the box's farthest point is a corner)
        let jp = s.poses[link.joint];
        let corners = link.corners.map(|c| jp.transform_point(c));
        let mut a = 0.0;
        for &j in kin.supports(link.joint) {
            let i = kin.joints()[j].q_index;
            if rt.dq[i] == 0.0 {
                continue;
            }
            let ai = if kin.is_revolute(j) {
                let (u, o) = kin.world_axis(j, &s.poses[j]);
                let off = corners
                    .iter()
                    .map(|c| {
                        let v = *c - o;
                        (v - u * u.dot(v)).length_squared()
                    })
                    .fold(0.0, f64::max)
                    .sqrt()
                    * (1.0 + 1e-12);
                off.min(r.rho(l, i))
            } else {
                1.0
            };
            a += ai * rt.dq[i];
        }
        // a margin beyond what certifies `reach` (the longest interval this
        // sample can still bound: intervals only shrink) is of no use, and
        // distance queries cost more the larger their cap
        let need = (rt.global[l] * reach).min(a * reach + 0.5 * rt.curv[l] * reach * reach);
        if need == 0.0 {
            // the link does not move on this segment: the end checks decide it
            let b = env.link_world(l, s, m.world, m.world, m.world);
            if b.value < m.world {
                return Err(Failure::Collision {
                    link: l,
                    source: b.source,
                });
            }
            out[l] = f64::INFINITY;
            continue;
        }
        // the exact geometry only where the spheres cannot certify the reach
        let b = env.link_world(l, s, m.world + need, m.world + need.min(band), m.world);
        if b.value < m.world {
            return Err(Failure::Collision {
                link: l,
                source: b.source,
            });
        }
        out[l] = radius(b.value - m.world, a, rt.curv[l], rt.global[l]);
    }
    let nl = r.links.len();
    for k in 0..r.self_pairs.len() {
        if covered[nl + k] {
            out[nl + k] = f64::INFINITY;
            continue;
        }
        let d = env.pair_bound(k, s, m.self_ + rt.pair[k] * reach, m.self_);
        if d < m.self_ {
            let (a, b) = r.self_pairs[k];
            return Err(Failure::SelfCollision { a, b });
        }
        out[nl + k] = if rt.pair[k] == 0.0 {
            f64::INFINITY
        } else {
            radius(d - m.self_, 0.0, 0.0, rt.pair[k])
        };
    }
    Ok(())
}

/// Certifies the straight segment `qa → qb` (see the module docs).
pub fn certify_segment(
    env: &Env,
    qa: &[f64],
    qb: &[f64],
    m: &Margins,
    opts: &CertifyOptions,
    s: &mut Scratch,
) -> Result<Certificate> {
    let r = &env.robot;
    let nq = r.nq();
    if qa.len() != nq || qb.len() != nq {
        return Err(invalid(format!(
            "q_a and q_b must have {nq} entries, got {} and {}",
            qa.len(),
            qb.len()
        )));
    }
    if qa.iter().chain(qb).any(|x| !x.is_finite()) {
        return Err(invalid("q_a and q_b must be finite"));
    }
    if !(opts.min_step.is_finite() && opts.min_step > 0.0 && opts.band >= 0.0) {
        return Err(invalid(format!(
            "min_step must be > 0 and band >= 0, got {} and {}",
            opts.min_step, opts.band
        )));
    }
    // the box of limits is convex: both ends inside => the whole segment
    if !r.within_limits(qa) || !r.within_limits(qb) {
        return Ok(Certificate {
            failure: Some(Failure::Limits),
            evaluations: 0,
            t: 0.0,
        });
    }
    let rt = rates(r, qa, qb);
    if rt.global.iter().chain(&rt.pair).any(|x| !x.is_finite()) {
        return Err(invalid(
            "certified segments need bounded prismatic joints (a limit is infinite)",
        ));
    }
    let span = rt.dq.iter().cloned().fold(0.0, f64::max);
    let seg = Segment {
        env,
        qa,
        qb,
        m,
        rt,
        band: opts.band,
    };
    let n_items = r.links.len() + r.self_pairs.len();
    let mut q = vec![0.0; nq];
    let mut arena: Vec<f64> = Vec::with_capacity(n_items * 16);
    let mut ts: Vec<f64> = Vec::with_capacity(16);
    let mut evals = 0usize;
    let mut covered = vec![false; n_items];
    let mut eval_at = |t: f64,
                       reach: f64,
                       covered: &[bool],
                       arena: &mut Vec<f64>,
                       ts: &mut Vec<f64>|
     -> std::result::Result<usize, Failure> {
        let k = ts.len();
        ts.push(t);
        arena.resize((k + 1) * n_items, 0.0);
        evaluate(
            &seg,
            t,
            reach,
            covered,
            s,
            &mut q,
            &mut arena[k * n_items..],
        )
        .map(|_| k)
    };
    let fail = |f: Failure, evaluations: usize, t: f64| {
        Ok(Certificate {
            failure: Some(f),
            evaluations,
            t,
        })
    };
    let k0 = match eval_at(0.0, 1.0, &covered, &mut arena, &mut ts) {
        Ok(k) => k,
        Err(f) => return fail(f, 1, 0.0),
    };
    evals += 1;
    if span == 0.0 {
        return Ok(Certificate {
            failure: None,
            evaluations: evals,
            t: 0.0,
        });
    }
    let k1 = match eval_at(1.0, 1.0, &covered, &mut arena, &mut ts) {
        Ok(k) => k,
        Err(f) => return fail(f, 2, 1.0),
    };
    evals += 1;
    let t_min = opts.min_step / span;
    // depth-first over intervals, left to right
    let mut stack: Vec<(usize, usize)> = vec![(k0, k1)];
    while let Some((i0, i1)) = stack.pop() {
        let (t0, t1) = (ts[i0], ts[i1]);
        let gap = t1 - t0;
        let r0 = &arena[i0 * n_items..(i0 + 1) * n_items];
        let r1 = &arena[i1 * n_items..(i1 + 1) * n_items];
        let mut ok = true;
        for (c, (a, b)) in covered.iter_mut().zip(r0.iter().zip(r1)) {
            *c = a + b >= gap;
            ok &= *c;
        }
        if ok {
            continue;
        }
        if gap <= t_min {
            return fail(Failure::MinStep, evals, t0);
        }
        if evals >= opts.max_evaluations {
            return fail(Failure::MaxEvaluations, evals, t0);
        }
        // split where the left radius ends when that is informative, else the middle
        let left = r0
            .iter()
            .zip(r1)
            .filter(|(a, b)| *a + *b < gap)
            .map(|(a, _)| *a)
            .fold(f64::INFINITY, f64::min);
        let tm = if left > 0.05 * gap && left < 0.95 * gap {
            t0 + left
        } else {
            0.5 * (t0 + t1)
        };
        let km = match eval_at(tm, (tm - t0).max(t1 - tm), &covered, &mut arena, &mut ts) {
            Ok(k) => k,
            Err(f) => return fail(f, evals + 1, tm),
        };
        evals += 1;
        stack.push((km, i1));
        stack.push((i0, km));
    }
    Ok(Certificate {
        failure: None,
        evaluations: evals,
        t: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use parry3d_f64::math::{Pose, Vector};

    use super::*;
    use crate::arm::kinematics::{Joint, JointKind, Kinematics};
    use crate::arm::model::{Link, RobotModel};
    use crate::arm::world::{Geometry, Obstacle, World};

    /// A planar two-link arm (revolute about z) with box links of 0.5 m and
    /// 0.4 m, a wall at x = 0.7 between y = 0.3 and 0.5.
    fn arm_and_wall() -> Env {
        let z = Vector::Z;
        let kin = Kinematics::new(vec![
            Joint {
                parent: 0,
                placement: Pose::IDENTITY,
                kind: JointKind::Revolute(z),
                q_index: 0,
            },
            Joint {
                parent: 0,
                placement: Pose::IDENTITY,
                kind: JointKind::Revolute(z),
                q_index: 0,
            },
            Joint {
                parent: 1,
                placement: Pose::translation(0.5, 0.0, 0.0),
                kind: JointKind::Revolute(z),
                q_index: 1,
            },
        ])
        .unwrap();
        let bar = |len: f64| Geometry::Cuboid {
            half_extents: Vector::new(len / 2.0, 0.02, 0.02),
        };
        let links = vec![
            Link::new(
                "l1",
                1,
                &[(bar(0.5), Pose::translation(0.25, 0.0, 0.0))],
                vec![],
            )
            .unwrap(),
            Link::new(
                "l2",
                2,
                &[(bar(0.4), Pose::translation(0.2, 0.0, 0.0))],
                vec![],
            )
            .unwrap(),
        ];
        let robot = RobotModel::new(kin, links, vec![], vec![-3.0, -3.0], vec![3.0, 3.0]).unwrap();
        let wall = Obstacle::new(
            "wall",
            &Geometry::Cuboid {
                half_extents: Vector::new(0.05, 0.1, 0.5),
            },
            Pose::translation(0.75, 0.4, 0.0),
        )
        .unwrap();
        Env::new(Arc::new(robot), Arc::new(World::new(vec![wall])), &[]).unwrap()
    }

    /// Smallest clearance over `n` samples of the segment.
    fn sampled(env: &Env, qa: &[f64], qb: &[f64], n: usize) -> f64 {
        let mut s = Scratch::default();
        (0..=n)
            .map(|k| {
                let t = k as f64 / n as f64;
                let q: Vec<f64> = qa.iter().zip(qb).map(|(a, b)| a + t * (b - a)).collect();
                env.min_clearance(&q, 10.0, &mut s).0.value
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn certificates_agree_with_dense_sampling() {
        let env = arm_and_wall();
        let mut s = Scratch::default();
        let mut lcg = 12345u64;
        let mut rnd = || {
            lcg = lcg
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (lcg >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut certified, mut refused) = (0, 0);
        for _ in 0..150 {
            let qa = [rnd() * 3.0 - 1.5, rnd() * 3.0 - 1.5];
            let qb = [qa[0] + rnd() - 0.5, qa[1] + rnd() - 0.5];
            let delta = 0.02;
            let m = Margins::new(delta, 0.0).unwrap();
            let c =
                certify_segment(&env, &qa, &qb, &m, &CertifyOptions::default(), &mut s).unwrap();
            let worst = sampled(&env, &qa, &qb, 1500);
            if c.safe() {
                certified += 1;
                assert!(
                    worst >= delta - 1e-9,
                    "certified but sampled {worst} < {delta}"
                );
            } else {
                refused += 1;
                if c.failure == Some(Failure::Limits) {
                    continue;
                }
                // refusals are tight: the motion does come within a few mm of Δ
                assert!(worst < delta + 0.005, "refused although {worst} m clear");
            }
        }
        assert!(
            certified > 50 && refused > 20,
            "{certified} certified, {refused} refused"
        );
    }

    #[test]
    fn a_motion_through_the_wall_is_rejected_at_the_right_place() {
        let env = arm_and_wall();
        let mut s = Scratch::default();
        let m = Margins::new(0.0, 0.0).unwrap();
        // the tip sweeps from below the wall (y < 0.3) to above it (y > 0.5)
        let c = certify_segment(
            &env,
            &[0.2, 0.0],
            &[0.9, 0.0],
            &m,
            &CertifyOptions::default(),
            &mut s,
        )
        .unwrap();
        assert!(
            matches!(c.failure, Some(Failure::Collision { link: 1, source: 0 })),
            "{c:?}"
        );
        assert!(c.t > 0.0 && c.t < 1.0);
        // the same motion folded away from the wall is certified
        let c = certify_segment(
            &env,
            &[-0.8, 0.0],
            &[-0.2, 0.0],
            &m,
            &CertifyOptions::default(),
            &mut s,
        )
        .unwrap();
        assert!(c.safe(), "{c:?}");
    }

    #[test]
    fn limits_and_bad_input() {
        let env = arm_and_wall();
        let mut s = Scratch::default();
        let m = Margins::new(0.0, 0.0).unwrap();
        let o = CertifyOptions::default();
        let c = certify_segment(&env, &[0.0, 0.0], &[3.5, 0.0], &m, &o, &mut s).unwrap();
        assert_eq!(c.failure, Some(Failure::Limits));
        assert!(certify_segment(&env, &[0.0], &[0.0, 0.0], &m, &o, &mut s).is_err());
        assert!(certify_segment(&env, &[f64::NAN, 0.0], &[0.0, 0.0], &m, &o, &mut s).is_err());
        assert!(Margins::new(-1.0, 0.0).is_err());
    }
}
