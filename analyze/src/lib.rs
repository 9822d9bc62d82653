//! graspcue analyze: polars tables, plotters figures and reports.
//!
//! This crate will build per-tick and per-trial tables from logs, per (task, policy) statistics
//! (time to completion, success and collision rates, chosen-grasp classes, cue statistics), the
//! figures of seed 000 Fig. 4b/5/7 in PNG and SVG, and a Markdown/HTML report that places each
//! claim of the seeds beside the simulated result.
