//! `graspcue verify`: logs recomputed from their own metadata; exit 3 if a check fails.

use crate::progress;
use anyhow::Result;
use graspcue::api;
use std::path::PathBuf;

pub(crate) fn run(files: Vec<PathBuf>, json: bool) -> Result<()> {
    // A directory stands for its logs (and its sub-directories', as for analyze).
    let files = if files.iter().any(|f| f.is_dir()) {
        graspcue_analyze::report::collect_logs(&files)?
    } else {
        files
    };
    let mut failed = Vec::new();
    let mut reports = Vec::new();
    let bar = progress::bar(files.len() as u64, "logs verified");
    for f in &files {
        bar.set_message(f.display().to_string());
        let report = api::verify(f)?;
        if json {
            reports.push(report.to_json());
        } else {
            bar.suspend(|| print!("{}", report.to_text()));
        }
        if !report.passed() {
            failed.push(f.display().to_string());
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::Value::Array(reports))?
        );
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(api::verification_failed(&failed).into())
    }
}
