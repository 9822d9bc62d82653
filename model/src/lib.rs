//! graspcue model: pure math and domain.
//!
//! No I/O, no serde, no file formats: everything here is a value or a free function on values.
//! The layout follows Pinocchio's split: an immutable [`panda::Model`] describes the robot, a
//! reusable [`panda::Data`] is the scratch space, and algorithms are free functions such as
//! [`panda::fk`]`(&model, &mut data, &q)`. There are no hidden caches: whatever an algorithm
//! computed lives in `Data` and is overwritten by the next call.
//!
//! Poses crossing a module boundary are `nalgebra::Isometry3<f64>`, named `a_from_b` (the pose
//! of frame `b` in frame `a`, mapping points of `b` into `a`). Units are SI (m, rad, kg, s, N·m).
//!
//! Modules:
//! - [`se3`]: the fast rotation-matrix transform used inside the kinematics, and pose helpers.
//! - [`panda`]: Franka Emika Panda + Franka Hand: kinematics, Jacobians, body points, IK,
//!   rigid-body dynamics (RNEA, CRBA, Coriolis, gravity), friction, link volumes.
//! - [`scene`]: table, convex obstacles `A x <= b`, objects, the post-grasp trajectory.
//! - [`post_grasp`]: the post-grasp joint path `q(t) = IK(^r x_c(t) · ^c x_g)`.
//! - [`cost`]: the collision cost of seed 000 eqs. (1)–(2) and its gradient (eqs. (3)–(4)).
//! - [`contact`]: ground-truth contact of the executed motion (parry3d).
//! - [`evaluate`]: one grasp against a task: path, cost, gradient, ground truth.
//! - [`linalg`]: the 6×6 Cholesky solve of the IK and of eq. (4), unrolled.
//! - [`locomo`]: LoCoMo grasp generation on point clouds (seed 001 §II.B–C), gripper models.
//! - [`camera`]: the simulated RGB-D camera.
//! - [`teleop`]: the laws of the teleoperation loop: masters, slave, couplings, cue policies,
//!   the simulated operator.

pub mod camera;
pub mod contact;
pub mod cost;
pub mod evaluate;
pub mod linalg;
pub mod locomo;
pub mod panda;
pub mod post_grasp;
pub mod scene;
pub mod se3;
pub mod teleop;
pub mod trig;
