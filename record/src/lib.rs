//! graspcue record: the world in motion.
//!
//! - [`grasps`]: the grasp plan's report and grasp log (the plan itself, cameras → LoCoMo pool
//!   → evaluations → classes → re-ranking, is `graspcue_scenario::plan`, which verify runs too).
//! - [`trial`]: one trial of the teleop loop at the scenario's `dt` (the laws are in
//!   `graspcue_model::teleop`), logged through `graspcue-log`.
//! - [`study`]: scenarios × policies × repetitions in parallel (rayon), shardable,
//!   byte-identical whatever the thread count.
//! - [`sweep`]: a study at points of a parameter space (`study --sweep`): one at a time, a
//!   grid or a Latin hypercube of scenario overrides by TOML path.
//! - [`offline`]: a policy's cues along a motion recorded elsewhere (`graspcue cues`).
//!
//! Invariant: sim time is the only clock; one seeded RNG is passed explicitly.

pub mod grasps;
pub mod offline;
pub mod study;
pub mod sweep;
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
    /// The source log of `graspcue cues` (named in the message) has no usable motion.
    #[error("{0}")]
    Source(String),
    #[error(transparent)]
    Plan(#[from] graspcue_scenario::plan::PlanError),
    #[error(transparent)]
    Dynamics(#[from] graspcue_model::teleop::device::DynamicsError),
}
