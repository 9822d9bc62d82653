//! graspcue log: every file format, the contract between the tools.
//!
//! - [`urdf`]: the URDF of the Panda + Franka Hand, generated from `graspcue_model::panda::Model`.
//! - [`robot_state`]: the `graspcue robot` report (stable JSON and text).
pub mod robot_state;
pub mod urdf;
