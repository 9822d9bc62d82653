//! `graspcue info LOG`: what a log holds (`graspcue::api::info`).

use super::emit;
use anyhow::Result;
use std::path::PathBuf;

/// `graspcue info LOG`.
#[derive(clap::Args)]
pub(crate) struct InfoArgs {
    /// The log (any MCAP file).
    file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: InfoArgs) -> Result<()> {
    let info = graspcue::api::info(&args.file)?;
    if args.json {
        emit(&format!(
            "{}\n",
            serde_json::to_string_pretty(&info.to_json())?
        ))?;
    } else {
        emit(&info.to_text())?;
    }
    Ok(())
}
