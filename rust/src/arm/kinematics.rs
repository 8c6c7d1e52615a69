//! Forward kinematics of a joint tree in Pinocchio's convention.
//!
//! Joint `j` (1-based; 0 is the fixed universe) has a parent joint, a
//! constant placement in the parent's frame and a one-DoF motion:
//! `oMi[j] = oMi[parent] · placement[j] · M_j(q[idx_q[j]])`, where `M_j` is a
//! rotation by `q` about a unit axis (revolute) or a translation by `q` along
//! it (prismatic). Frames and collision bodies are fixed placements in a
//! joint's frame. This is exactly what `pinocchio.forwardKinematics` and
//! `updateFramePlacements` compute for revolute (RX/RY/RZ/unaligned) and
//! prismatic joints; the Python side reads the model from Pinocchio.

use parry3d_f64::math::{Pose, Rotation, Vector};

use crate::error::{invalid, Result};

/// The motion of a one-DoF joint about/along a unit axis in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Rotation by `q` rad about the axis.
    Revolute(Vector),
    /// Translation by `q` m along the axis.
    Prismatic(Vector),
}

/// One joint of the tree.
#[derive(Clone, Debug)]
pub struct Joint {
    /// Parent joint (0: the universe).
    pub parent: usize,
    /// Placement of the joint frame in the parent joint's frame (at q = 0).
    pub placement: Pose,
    /// Motion and axis.
    pub kind: JointKind,
    /// Index of the joint's coordinate in `q`.
    pub q_index: usize,
}

/// An immutable joint tree; index 0 of every per-joint array is the universe.
#[derive(Clone, Debug)]
pub struct Kinematics {
    joints: Vec<Joint>,
    nq: usize,
    /// `supports[j]`: the joints from the root to `j` (inclusive), root first.
    supports: Vec<Vec<usize>>,
}

impl Kinematics {
    /// Builds the tree. `joints[0]` stands for the universe and is ignored;
    /// parents must come before their children (Pinocchio's order).
    pub fn new(joints: Vec<Joint>) -> Result<Self> {
        if joints.is_empty() {
            return Err(invalid(
                "joints: the tree needs at least the universe joint 0",
            ));
        }
        let n = joints.len();
        let mut nq = 0;
        let mut supports = vec![Vec::new(); n];
        for j in 1..n {
            let jt = &joints[j];
            if jt.parent >= j {
                return Err(invalid(format!(
                    "joints[{j}].parent = {} must be a lower index (parents first)",
                    jt.parent
                )));
            }
            let axis = match jt.kind {
                JointKind::Revolute(a) | JointKind::Prismatic(a) => a,
            };
            if !axis.is_finite() || (axis.length() - 1.0).abs() > 1e-9 {
                return Err(invalid(format!(
                    "joints[{j}]: axis must be a unit vector, got {axis}"
                )));
            }
            if !jt.placement.is_finite() {
                return Err(invalid(format!("joints[{j}]: placement must be finite")));
            }
            nq = nq.max(jt.q_index + 1);
            let mut s = supports[jt.parent].clone();
            s.push(j);
            supports[j] = s;
        }
        if nq != n - 1 {
            return Err(invalid(format!(
                "joints: {} one-DoF joints use q indices up to {}; each index must be used once",
                n - 1,
                nq
            )));
        }
        let mut seen = vec![false; nq];
        for jt in &joints[1..] {
            if std::mem::replace(&mut seen[jt.q_index], true) {
                return Err(invalid(format!(
                    "joints: q index {} is used twice",
                    jt.q_index
                )));
            }
        }
        Ok(Self {
            joints,
            nq,
            supports,
        })
    }

    /// Number of configuration coordinates (= joints - 1).
    pub fn nq(&self) -> usize {
        self.nq
    }

    /// Number of joints including the universe.
    pub fn njoints(&self) -> usize {
        self.joints.len()
    }

    /// The joints (index 0: universe).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Joints from the root to `j`, root first (empty for the universe).
    pub fn supports(&self, j: usize) -> &[usize] {
        &self.supports[j]
    }

    /// World placements of every joint frame at `q` (`out[0]` = identity).
    pub fn forward(&self, q: &[f64], out: &mut Vec<Pose>) {
        debug_assert_eq!(q.len(), self.nq);
        out.clear();
        out.push(Pose::IDENTITY);
        for jt in &self.joints[1..] {
            let x = q[jt.q_index];
            let motion = match jt.kind {
                JointKind::Revolute(a) => Pose::from_rotation(Rotation::from_axis_angle(a, x)),
                JointKind::Prismatic(a) => Pose::from_translation(a * x),
            };
            let p = out[jt.parent] * jt.placement * motion;
            out.push(p);
        }
    }

    /// World axis of joint `j` (unit) and a point on it, from its placement.
    #[inline]
    pub fn world_axis(&self, j: usize, placement: &Pose) -> (Vector, Vector) {
        let a = match self.joints[j].kind {
            JointKind::Revolute(a) | JointKind::Prismatic(a) => a,
        };
        (placement.rotation * a, placement.translation)
    }

    /// Velocity of the world point `p` per unit of `q[idx_q[j]]` (the
    /// column of the point Jacobian): `u × (p - o)` (revolute) or `u` (prismatic).
    #[inline]
    pub fn point_velocity(&self, j: usize, placement: &Pose, p: Vector) -> Vector {
        let (u, o) = self.world_axis(j, placement);
        match self.joints[j].kind {
            JointKind::Revolute(_) => u.cross(p - o),
            JointKind::Prismatic(_) => u,
        }
    }

    /// True when joint `j` is revolute.
    pub fn is_revolute(&self, j: usize) -> bool {
        matches!(self.joints[j].kind, JointKind::Revolute(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> Kinematics {
        let z = Vector::Z;
        Kinematics::new(vec![
            Joint {
                parent: 0,
                placement: Pose::IDENTITY,
                kind: JointKind::Revolute(z),
                q_index: 0,
            },
            Joint {
                parent: 0,
                placement: Pose::translation(0.0, 0.0, 0.5),
                kind: JointKind::Revolute(z),
                q_index: 0,
            },
            Joint {
                parent: 1,
                placement: Pose::translation(1.0, 0.0, 0.0),
                kind: JointKind::Revolute(z),
                q_index: 1,
            },
            Joint {
                parent: 2,
                placement: Pose::translation(1.0, 0.0, 0.0),
                kind: JointKind::Prismatic(Vector::X),
                q_index: 2,
            },
        ])
        .unwrap()
    }

    #[test]
    fn planar_chain_matches_closed_form() {
        let k = chain();
        let q = [0.3, -0.7, 0.25];
        let mut out = Vec::new();
        k.forward(&q, &mut out);
        let (a, b) = (q[0], q[0] + q[1]);
        let tip = out[3].translation;
        let want = Vector::new(
            a.cos() + (1.0 + q[2]) * b.cos(),
            a.sin() + (1.0 + q[2]) * b.sin(),
            0.5,
        );
        assert!((tip - want).length() < 1e-14, "{tip} vs {want}");
    }

    #[test]
    fn point_velocity_matches_finite_differences() {
        let k = chain();
        let q = [0.3, -0.7, 0.25];
        let mut out = Vec::new();
        k.forward(&q, &mut out);
        let local = Vector::new(0.2, 0.1, 0.0);
        let p = out[3].transform_point(local);
        for (j, i) in [(1, 0), (2, 1), (3, 2)] {
            let h = 1e-6;
            let mut qp = q;
            qp[i] += h;
            let mut op = Vec::new();
            k.forward(&qp, &mut op);
            let fd = (op[3].transform_point(local) - p) / h;
            let v = k.point_velocity(j, &out[j], p);
            assert!((fd - v).length() < 1e-5, "joint {j}: {fd} vs {v}");
        }
    }

    #[test]
    fn bad_trees_are_rejected() {
        let z = Vector::Z;
        let j = |parent, q_index| Joint {
            parent,
            placement: Pose::IDENTITY,
            kind: JointKind::Revolute(z),
            q_index,
        };
        assert!(Kinematics::new(vec![j(0, 0), j(1, 0)]).is_err()); // parent after child
        assert!(Kinematics::new(vec![j(0, 0), j(0, 0), j(1, 0)]).is_err()); // q index twice
        let mut bad = j(0, 0);
        bad.kind = JointKind::Revolute(Vector::new(0.0, 0.0, 2.0));
        assert!(Kinematics::new(vec![j(0, 0), bad]).is_err());
    }
}
