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

use graspcue_model::teleop::cue::PolicyId;
use std::path::PathBuf;

/// Errors of the recorder. Library errors are kept as sources (`#[from]`, the log's boxed with
/// a `From` below: it is large), so the chain names the cause; the text is what the CLI prints
/// (each cause once, see `graspcue::api::chain_text`).
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A grasp could not be evaluated in the scene (the grasp as made, the intuitive grasp).
    #[error("scene: {0}")]
    Evaluate(#[from] graspcue_model::scene::SceneError),
    /// The scenario has no `[task]`: a trial needs its post-grasp motion.
    #[error("scene: {0}: a trial needs a [task] (the post-grasp motion)")]
    NoTask(PathBuf),
    /// The plan's pool has no candidate on the object the task carries.
    #[error("scene: {path}: the pool has no candidate on {object:?}")]
    NoCandidate { path: PathBuf, object: String },
    /// The scenario has no parameters for this policy (the scenario file when known).
    #[error(
        "scene: {}policy {policy} is not available",
        scenario.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default()
    )]
    PolicyUnavailable {
        scenario: Option<PathBuf>,
        policy: PolicyId,
    },
    /// A log could not be written (the error names the file).
    #[error("log: {0}")]
    Write(#[source] Box<graspcue_log::LogError>),
    /// An output directory could not be created.
    #[error("log: {path}: {source}")]
    CreateDir {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The output's directory does not exist.
    #[error("log: {out}: the directory {dir} does not exist")]
    NoDirectory { out: PathBuf, dir: PathBuf },
    /// Two scenarios of a study have the same `name`, so their logs would have the same file
    /// names in the same directory and one would overwrite the other.
    #[error(
        "scene: {second}: name = {name:?} is also the name of {first}; their logs in {out} would \
         overwrite each other (give each scenario its own name)"
    )]
    DuplicateScenarioName {
        name: String,
        first: PathBuf,
        second: PathBuf,
        out: PathBuf,
    },
    /// A finished log could not be moved to its name.
    #[error("log: renaming {from} to {to}: {source}")]
    Rename {
        from: PathBuf,
        to: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The study's thread pool could not be built.
    #[error("log: thread pool: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    /// The source log of `graspcue cues` (named in the message) has no usable motion.
    #[error("{0}")]
    Source(String),
    /// The grasp plan could not be made (its cameras, LoCoMo, a candidate's evaluation).
    #[error(transparent)]
    Plan(#[from] graspcue_scenario::plan::PlanError),
    #[error(transparent)]
    Dynamics(#[from] graspcue_model::teleop::device::DynamicsError),
}

impl From<graspcue_log::LogError> for RecordError {
    fn from(e: graspcue_log::LogError) -> RecordError {
        RecordError::Write(Box::new(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// The messages are the texts the recorder printed before its errors were typed (the
    /// `format!`s they replace).
    #[test]
    fn the_typed_errors_say_what_the_text_ones_said() {
        let path = Path::new("dir/s.toml");
        let io = || std::io::Error::from(std::io::ErrorKind::NotFound);
        let cases: Vec<(RecordError, String)> = vec![
            (
                RecordError::NoTask(path.into()),
                format!(
                    "scene: {}: a trial needs a [task] (the post-grasp motion)",
                    path.display()
                ),
            ),
            (
                RecordError::NoCandidate {
                    path: path.into(),
                    object: "h".into(),
                },
                format!(
                    "scene: {}: the pool has no candidate on {:?}",
                    path.display(),
                    "h"
                ),
            ),
            (
                RecordError::PolicyUnavailable {
                    scenario: Some(path.into()),
                    policy: PolicyId::P3,
                },
                format!(
                    "scene: {}: policy {} is not available",
                    path.display(),
                    PolicyId::P3
                ),
            ),
            (
                RecordError::PolicyUnavailable {
                    scenario: None,
                    policy: PolicyId::P3,
                },
                format!("scene: policy {} is not available", PolicyId::P3),
            ),
            (
                RecordError::CreateDir {
                    path: path.into(),
                    source: io(),
                },
                format!("log: {}: {}", path.display(), io()),
            ),
            (
                RecordError::NoDirectory {
                    out: path.join("x.mcap"),
                    dir: path.into(),
                },
                format!(
                    "log: {}: the directory {} does not exist",
                    path.join("x.mcap").display(),
                    path.display()
                ),
            ),
            (
                RecordError::Rename {
                    from: path.into(),
                    to: path.join("x"),
                    source: io(),
                },
                format!(
                    "log: renaming {} to {}: {}",
                    path.display(),
                    path.join("x").display(),
                    io()
                ),
            ),
        ];
        for (e, want) in cases {
            assert_eq!(e.to_string(), want);
        }
        let log = || graspcue_log::LogError::Io {
            path: path.into(),
            action: "create",
            source: io(),
        };
        let e = RecordError::from(log());
        assert_eq!(e.to_string(), format!("log: {}", log()));
        // The cause is kept.
        let source = std::error::Error::source(&e).unwrap();
        assert_eq!(source.to_string(), log().to_string());
    }
}
