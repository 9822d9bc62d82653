//! graspcue analyze: tables, figures and the study report, from logs read through
//! `graspcue-log` (never through `graspcue-record`).
//!
//! - [`trial_data`]: one log read into per-tick rows, events, the pool and the scene's top view.
//! - [`tables`]: polars frames per tick, per trial and per (task, policy), CSV and Parquet.
//! - [`figures`]: the figures of seed 000 (Figs. 4b, 5, 7) and the pool's costs, with
//!   plotters, PNG and SVG, text in the embedded DejaVu Sans.
//! - [`claims`]: each claim of the seeds (`SPEC.md`) against the simulated result.
//! - [`sweep`]: a sensitivity sweep: every claim at every point, and a robustness table of how
//!   much of the swept range each claim survives.
//! - [`report`]: `graspcue analyze`: all of the above into a directory with `report.md` and a
//!   self-contained `report.html`.

pub mod claims;
pub mod figures;
pub mod report;
pub mod sweep;
pub mod tables;
pub mod trial_data;

use std::path::{Path, PathBuf};

/// Errors of the analysis.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    /// A log could not be read.
    #[error("{path}: {source}")]
    Log {
        path: PathBuf,
        #[source]
        source: Box<graspcue_log::LogError>,
    },
    /// The scenario in a log's metadata does not load.
    #[error("{path}: the logged scenario: {source}")]
    LoggedScenario {
        path: PathBuf,
        #[source]
        source: graspcue_scenario::ScenarioError,
    },
    /// Something the analysis needs is missing.
    #[error("{0}")]
    Missing(String),
    /// A table could not be built.
    #[error("table: {0}")]
    Table(#[source] Box<polars::prelude::PolarsError>),
    /// A table could not be written into this file.
    #[error("table: {path}: {source}")]
    TableFile {
        path: PathBuf,
        #[source]
        source: Box<polars::prelude::PolarsError>,
    },
    /// A figure could not be drawn.
    #[error("figure {path}: {problem}")]
    Figure { path: PathBuf, problem: String },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Polars' errors are large: kept boxed, so a `Result<_, AnalyzeError>` stays small.
impl From<polars::prelude::PolarsError> for AnalyzeError {
    fn from(e: polars::prelude::PolarsError) -> AnalyzeError {
        AnalyzeError::Table(Box::new(e))
    }
}

impl AnalyzeError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> AnalyzeError {
        AnalyzeError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
