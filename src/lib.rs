//! The `graspcue` library: the computing part of the CLI's commands, shared by the `graspcue`
//! binary (`src/main.rs`, which parses arguments, dispatches and chooses the exit code, and
//! `src/cmd/`, one module per command that calls the library and prints) and
//! the Python package (`python/`), so both give the same results and the same error messages.
//!
//! - [`api`]: `robot`, `cost`, `record`, `verify`, `info` as the CLI runs them, and the
//!   Python package's tables of a trial, a study and a pool (polars frames).

pub mod api;
