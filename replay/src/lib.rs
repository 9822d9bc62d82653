//! graspcue replay: verify, compare, info and Rerun export.
//!
//! [`verify`] recomputes a grasp or trial log's contents from the scenario and seed it carries
//! (URDF, robot frames, and the grasp plan run again: camera cloud, LoCoMo's pool and scores,
//! post-grasp costs, ground-truth collisions, classes, `R'`) and reports per check the count, max error and first mismatch;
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

use std::path::PathBuf;

/// Errors of replay. Library errors are kept as sources (`#[from]`, or boxed with a `From`
/// below where they are large), so the chain names the cause; the text is what the CLI prints
/// (each cause once, see `graspcue::api::chain_text`).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The log could not be read, or a message of it not decoded (the error names the file or
    /// the topic).
    #[error(transparent)]
    Log(Box<graspcue_log::LogError>),
    #[error("{path}: missing {what}")]
    Missing { path: PathBuf, what: String },
    /// A file that holds nothing MCAP.
    #[error("{path}: not an MCAP log (no readable header, message or metadata)")]
    NotMcap { path: PathBuf },
    /// The scenario in the log's metadata does not load.
    #[error("scenario in the log: {0}")]
    LoggedScenario(#[from] graspcue_scenario::ScenarioError),
    /// The logged scenario cannot be planned (its cameras, LoCoMo, a grasp's evaluation).
    #[error("scenario in the log: {0}")]
    Plan(#[from] graspcue_scenario::plan::PlanError),
    /// A grasp cannot be evaluated in the logged scenario.
    #[error("scenario in the log: {0}")]
    Scene(#[from] graspcue_model::scene::SceneError),
    /// The logged scenario and run metadata do not fit together (a policy it has no parameters
    /// for, an unknown policy id).
    #[error("scenario in the log: {0}")]
    Scenario(String),
    /// The Rerun SDK failed to open a sink, or to send.
    #[error("rerun: {0}")]
    Rerun(#[source] Box<rerun::RecordingStreamError>),
    /// The Rerun SDK could not save into this file.
    #[error("rerun: {path}: {source}")]
    RerunSave {
        path: PathBuf,
        #[source]
        source: Box<rerun::RecordingStreamError>,
    },
    /// A Rerun chunk could not be built.
    #[error("rerun: {0}")]
    RerunChunk(#[source] Box<rerun::log::ChunkError>),
    /// Rerun component data could not be serialized.
    #[error("rerun: {0}")]
    RerunSerialization(#[source] Box<rerun::SerializationError>),
    /// The Rerun sink could not deliver everything.
    #[error("rerun: {0}")]
    RerunFlush(#[from] rerun::sink::SinkFlushError),
    /// A compare tolerance that is negative or not finite.
    #[error("tolerance {0} is not a finite number >= 0")]
    BadTolerance(f64),
    /// A compare topic filter naming no topic of either log, or an empty name.
    #[error("topic filter: {0}")]
    BadTopicFilter(String),
}

/// `From` for the library errors [`ReplayError`] keeps boxed (they are large, and a
/// `Result<_, ReplayError>` is returned on every message).
macro_rules! from_boxed {
    ($($source:ty => $variant:ident),* $(,)?) => {$(
        impl From<$source> for ReplayError {
            fn from(e: $source) -> ReplayError {
                ReplayError::$variant(Box::new(e))
            }
        }
    )*};
}

from_boxed! {
    graspcue_log::LogError => Log,
    rerun::RecordingStreamError => Rerun,
    rerun::log::ChunkError => RerunChunk,
    rerun::SerializationError => RerunSerialization,
}
