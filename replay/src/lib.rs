//! graspcue replay: verify, compare, info and Rerun export.
//!
//! This crate will read logs through `graspcue-log`, recompute link frames, collision costs,
//! gradients, LoCoMo scores, re-ranking, classes and cues with `graspcue-model`, and report per
//! check the count, max error and first mismatch; diff two logs message by message within a
//! tolerance; and export a session to a Rerun `.rrd` with a blueprint.
//!
//! Invariant: replay never depends on `graspcue-record`; it recomputes from the log alone.
