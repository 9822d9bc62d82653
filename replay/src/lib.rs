//! graspcue replay: verify, compare, info and Rerun export.
//!
//! Today: [`verify`], which recomputes a grasp log's contents from the scenario and seed it
//! carries (URDF, robot frames, camera cloud, candidate poses, post-grasp costs, ground-truth
//! collisions, classes) and reports per check the count, max error and first mismatch.
//!
//! To come: verification of trial logs (link frames, cues), `compare` (message-by-message
//! diff of two logs within a tolerance, the golden-log test) and the Rerun export.
//!
//! Invariant: replay never depends on `graspcue-record`; it recomputes from the log alone.

pub mod verify;

/// Errors of replay.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{0}")]
    Log(String),
    #[error("{path}: missing {what}")]
    Missing {
        path: std::path::PathBuf,
        what: String,
    },
    #[error("scenario in the log: {0}")]
    Scenario(String),
}
