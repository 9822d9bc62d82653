//! The subcommands' bodies, one module per command: each turns its parsed arguments into
//! library calls (`graspcue::api` and the crates) and prints the result; `main` parses,
//! dispatches and chooses the exit code.

pub(crate) mod analyze;
pub(crate) mod compare;
pub(crate) mod cost;
pub(crate) mod cues;
pub(crate) mod demo;
pub(crate) mod dump;
pub(crate) mod golden;
pub(crate) mod grasps;
pub(crate) mod info;
pub(crate) mod record;
pub(crate) mod recover;
pub(crate) mod rerun;
pub(crate) mod robot;
pub(crate) mod study;
pub(crate) mod urdf;
pub(crate) mod verify;

use anyhow::{Context, Result};
use std::io::Write as _;

/// Writes `text` to standard output; a reader that went away (`| head`) is not an error.
pub(crate) fn emit(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(e).context("writing to standard output")
        }
        _ => Ok(()),
    }
}
