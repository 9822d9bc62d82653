//! graspcue replay: verify, compare, info and Rerun export.
//!
//! [`verify`] recomputes a grasp or trial log's contents from the scenario and seed it carries
//! (URDF, robot frames, camera cloud, candidate poses, post-grasp costs, ground-truth
//! collisions, classes, `R'`) and reports per check the count, max error and first mismatch;
//! [`cues`] recomputes a trial log's every cue from its logged states.
//!
//! [`rerun_export`]: a grasp or trial log as a Rerun recording (scene, cloud, candidates, both
//! arms from FK of the joint states, the cue, the plot series, events and a blueprint).
//!
//! [`compare`]: two logs message by message (per topic in log-time order, fields within a
//! tolerance through the field visitor), plus topics, counts, log times, metadata, attachments
//! and damage. [`info`]: what a log holds (topics with counts and rates, metadata, attachments,
//! chunks, damage), for any ROS 2 MCAP file.
//!
//! Invariant: replay never depends on `graspcue-record`; it recomputes from the log alone.

pub mod compare;
pub mod cues;
pub mod foreign;
pub mod info;
pub mod rerun_export;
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
    /// The Rerun SDK failed (opening a sink, serializing, sending).
    #[error("rerun: {0}")]
    Rerun(String),
    /// A compare tolerance that is negative or not finite.
    #[error("tolerance {0} is not a finite number >= 0")]
    BadTolerance(f64),
    /// A compare topic filter naming no topic of either log, or an empty name.
    #[error("topic filter: {0}")]
    BadTopicFilter(String),
}
