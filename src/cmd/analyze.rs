//! `graspcue analyze`: the tables, figures and report of a study.

use crate::progress;
use anyhow::Result;
use std::path::{Path, PathBuf};

pub(crate) fn run(inputs: &[PathBuf], out: &Path, ticks_csv: bool) -> Result<()> {
    let files = graspcue_analyze::report::collect_logs(inputs)?;
    let bar = progress::bar(files.len() as u64, "logs read");
    let a = graspcue_analyze::report::analyze_files(
        &files,
        out,
        &graspcue_analyze::report::Options { ticks_csv },
        &|| bar.inc(1),
    );
    bar.finish_and_clear();
    let a = a?;
    print!("{}", analysis_text(&a));
    Ok(())
}

/// What `analyze` wrote, one line each (the demo prints the same).
pub(crate) fn analysis_text(a: &graspcue_analyze::report::Analysis) -> String {
    let mut s = format!(
        "analyzed {} trial logs and {} grasp logs into {}\n",
        a.trial_logs,
        a.grasp_logs,
        a.out.display()
    );
    for (f, why) in &a.skipped {
        s.push_str(&format!("skipped {}: {why}\n", f.display()));
    }
    for c in &a.claims {
        s.push_str(&format!(
            "claim ({}): {} -> {}\n",
            c.source,
            c.claim,
            c.verdict_text()
        ));
    }
    if let Some(sw) = &a.sweep {
        s.push_str(&format!(
            "sweep: {} points ({}) over {}\n",
            sw.points.len(),
            sw.design,
            sw.axes.join(", ")
        ));
        for r in sw.robustness.iter().filter(|r| r.scope == "all points") {
            s.push_str(&format!(
                "robustness ({}): {} -> {}\n",
                r.source, r.claim, r.summary
            ));
        }
    }
    s.push_str(&format!(
        "tables: {}\nfigures: {}\nreport: {} and {}\n",
        a.tables.len(),
        (a.figures.len() + a.sweep.as_ref().map_or(0, |s| s.figures.len())) * 2,
        a.report_md.display(),
        a.report_html.display()
    ));
    s
}
