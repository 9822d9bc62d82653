//! `graspcue record`: one trial, its report, and the live Rerun stream when asked for.

use crate::{interrupt_flag, viz};
use anyhow::Result;
use std::path::{Path, PathBuf};

pub(crate) fn run(
    scenario_path: &Path,
    policy: &str,
    seed: Option<u64>,
    out: Option<PathBuf>,
    json: bool,
    viz: &viz::RecordViz,
) -> Result<()> {
    let (recorded, live) = viz::record(
        scenario_path,
        policy,
        seed,
        out.as_deref(),
        interrupt_flag(),
        viz,
    )?;
    if json {
        println!("{}", recorded.report.to_json());
        eprint!("{}", live.unwrap_or_default());
    } else {
        print!("{}", recorded.report.to_text());
        print!("{}", live.unwrap_or_default());
    }
    match recorded.interrupted {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}
