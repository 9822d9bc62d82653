//! graspcue scenario: what a session is, read from its TOML, and the grasp plan made from it.
//!
//! - the crate root ([`Scenario`], from `scenario.rs`): the world, the cameras, LoCoMo's
//!   parameters, the task, the cost, the robot's start and the seed, validated with errors
//!   that name the file, the line and the field, and turned into `graspcue_model` values once;
//! - [`trial_config`]: the trial sections (`[trial]`, `[master]`, `[operator]`, `[policy.*]`,
//!   `[log]`) into [`trial_config::TrialSetup`], every field defaulting to the model's value;
//! - [`overrides`]: scenario overrides by TOML path (the points of a sweep);
//! - [`rng`]: the run's one seed, by named stream;
//! - [`plan`]: the grasp plan (cameras → LoCoMo pool → evaluations → classes → re-ranking),
//!   the one function the recorder runs before a trial and `verify` runs again to check a log.
//!
//! Depends on `graspcue-model` only (and serde/toml): no file format, no I/O but reading the
//! scenario file.

mod scenario;

pub mod overrides;
pub mod plan;
pub mod rng;
pub mod trial_config;

pub use scenario::*;
