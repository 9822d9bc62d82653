//! graspcue analyze: tables, figures and reports from logs.
//!
//! Today: [`grasp_pool`], the per-scenario table of a grasp log's teleop pool (classes,
//! ground-truth collision rate per class, mean cost), and [`trials`], trial logs per trial and
//! per (scenario, policy) from their metadata and events, as Markdown.
//!
//! To come: polars tables per tick and per trial, per (task, policy) statistics (time to
//! completion, success and collision rates, chosen-grasp classes, cue statistics), the
//! figures of seed 000 Fig. 4b/5/7 (plotters, PNG and SVG), and a Markdown/HTML report that
//! places each claim of the seeds beside the simulated result.

pub mod grasp_pool;
pub mod trials;

/// Errors of the analysis.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    #[error("{0}")]
    Log(String),
    #[error("{0}")]
    Missing(String),
}
