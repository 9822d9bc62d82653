//! `graspcue compare A B`: argument handling and output only; the work is
//! `graspcue_replay::compare`.

use super::emit;
use crate::{ChecksFailed, UsageError};
use anyhow::Result;
use graspcue_replay::compare::{compare_files, differences_text, CompareOptions};
use graspcue_replay::ReplayError;
use std::collections::BTreeSet;
use std::path::PathBuf;

/// `graspcue compare A B`.
#[derive(clap::Args)]
pub(crate) struct CompareArgs {
    /// The first log.
    a: PathBuf,
    /// The second log.
    b: PathBuf,
    /// Absolute tolerance of float fields (0: exact).
    #[arg(long, default_value_t = 0.0)]
    tolerance: f64,
    /// Compare only these topics, comma-separated (metadata and attachments are then skipped).
    #[arg(long, value_delimiter = ',')]
    topics: Option<Vec<String>>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Compare errors that are the user's input (exit 2); the others stay as they are.
fn replay_err(e: ReplayError) -> anyhow::Error {
    match e {
        ReplayError::BadTolerance(_) | ReplayError::BadTopicFilter(_) => {
            UsageError(e.to_string()).into()
        }
        e => e.into(),
    }
}

pub(crate) fn run(args: CompareArgs) -> Result<()> {
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        return Err(UsageError(format!(
            "--tolerance: {} is not a finite number >= 0",
            args.tolerance
        ))
        .into());
    }
    let topics = match args.topics {
        Some(t) => {
            let set: BTreeSet<String> = t.into_iter().map(|s| s.trim().to_owned()).collect();
            if set.is_empty() || set.iter().any(String::is_empty) {
                return Err(UsageError("--topics: empty topic name".into()).into());
            }
            Some(set)
        }
        None => None,
    };
    let options = CompareOptions {
        tolerance: args.tolerance,
        topics,
        ..CompareOptions::default()
    };
    let report = compare_files(&args.a, &args.b, &options).map_err(replay_err)?;
    if args.json {
        emit(&format!(
            "{}\n",
            serde_json::to_string_pretty(&report.to_json())?
        ))?;
    } else {
        emit(&report.to_text())?;
    }
    if report.equal() {
        Ok(())
    } else {
        Err(ChecksFailed(format!(
            "{} and {} differ: {}",
            args.a.display(),
            args.b.display(),
            differences_text(report.difference_count)
        ))
        .into())
    }
}
