//! The arm's collision core: a world with exact distances, forward
//! kinematics of a Pinocchio-style joint tree, the robot's collision model
//! (fitted spheres as the fast conservative test, the exact link geometry
//! near contact), configuration checks and certified joint-space segments.
//!
//! Units: metres and radians. Geometry comes from parry (`parry3d-f64`);
//! poses are parry's [`Pose`](parry3d_f64::math::Pose) (rotation quaternion +
//! translation), which parry's queries take directly.

pub mod certify;
pub mod check;
pub mod kinematics;
pub mod model;
pub mod rrt;
pub mod smooth;
pub mod world;

pub use certify::{certify_segment, Certificate, CertifyOptions, Failure};
pub use check::{Env, Margins, Scratch, Verdict};
pub use kinematics::{Joint, JointKind, Kinematics};
pub use model::{Link, LinkShape, RobotModel};
pub use rrt::{rrt_connect, JointPlan, PlanOptions, PlanStatus};
pub use world::{Geometry, Nearest, Obstacle, World};
