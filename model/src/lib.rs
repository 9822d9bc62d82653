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
//! - [`locomo`]: LoCoMo grasp generation on point clouds (seed 001 §II.B–C), gripper models.

pub mod camera;
pub mod locomo;
pub mod panda;
pub mod se3;
