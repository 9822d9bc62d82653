//! graspcue record: the world in motion.
//!
//! Today: [`grasps`], the grasp-planning pipeline of a scenario (cameras → LoCoMo teleop pool →
//! post-grasp cost, class and ground truth of every candidate).
//!
//! [`trial`]: one trial of the teleop loop at the scenario's `dt` (the laws are in
//! `graspcue_model::teleop`), logged through `graspcue-log`. [`study`]: scenarios × policies
//! × repetitions in parallel (rayon), shardable, byte-identical whatever the thread count.
//!
//! Invariant: sim time is the only clock; one seeded RNG is passed explicitly.

pub mod grasps;
pub mod study;
pub mod trial;

/// Errors of the recorder.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("camera: {0}")]
    Camera(String),
    #[error("LoCoMo: {0}")]
    Locomo(String),
    #[error("scene: {0}")]
    Scene(String),
    #[error("log: {0}")]
    Log(String),
    #[error(transparent)]
    Dynamics(#[from] graspcue_model::teleop::device::DynamicsError),
}
