//! graspcue record: the world in motion.
//!
//! Today: [`grasps`], the grasp-planning pipeline of a scenario (cameras → LoCoMo teleop pool →
//! post-grasp cost, class and ground truth of every candidate).
//!
//! To come: the operator model (seeded, stochastic: intuitive first target, minimum-jerk
//! reaching with Fitts'-law timing, hand impedance, reaction delay, motor noise,
//! re-targeting), the master devices (second Panda, 6-DoF impedance device), the trial loop at
//! 1 kHz sim time, and the study runner (tasks × policies × repetitions), writing MCAP through
//! `graspcue-log`.
//!
//! Invariant: sim time is the only clock; one seeded RNG is passed explicitly.

pub mod grasps;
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
