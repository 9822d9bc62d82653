//! `graspcue demo`: the main job, as far as the toolkit goes today. It dispatches the crates in
//! order and decides nothing itself: for every shipped scenario it plans grasps
//! (`graspcue-record`), writes the grasp log (`graspcue-log`), verifies it by recomputation
//! (`graspcue-replay`) and tabulates the pools (`graspcue-analyze`) into `report.md`.

use crate::ChecksFailed;
use anyhow::{Context, Result};
use graspcue_log::grasp_log::write_grasp_log;
use graspcue_log::scenario::Scenario;
use graspcue_record::grasps::plan_grasps;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub fn run(out: &Path, scenarios_dir: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenarios_dir)
        .with_context(|| format!("reading {}", scenarios_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut report = String::new();
    let _ = writeln!(report, "# graspcue demo report\n");
    let _ = writeln!(
        report,
        "For each scenario: the cameras' cloud, the LoCoMo teleop pool (seed 001), each candidate's \
         post-grasp collision cost H and class (seed 000 §II.C) and its ground-truth collision, \
         written to an MCAP log and verified by recomputation.\n"
    );
    let mut logs = Vec::new();
    let mut verify_text = String::new();
    let mut failed = Vec::new();
    for file in &files {
        let scenario = Scenario::load(file)?;
        let mut rng = ChaCha8Rng::seed_from_u64(scenario.seed);
        let plan = plan_grasps(&scenario, &mut rng)?;
        let log = out.join(format!("{}-grasps.mcap", scenario.file.name));
        let input = plan.log_input(&scenario, file, scenario.seed, 0.0)?;
        write_grasp_log(&log, &input)?;
        let verified = graspcue_replay::verify::verify_grasp_log(&log)?;
        if !verified.passed() {
            failed.push(log.display().to_string());
        }
        verify_text.push_str(&verified.to_text());
        println!(
            "{}: {} candidates, log {}, verify {}",
            scenario.file.name,
            plan.candidates.len(),
            log.display(),
            if verified.passed() { "ok" } else { "FAILED" }
        );
        logs.push(log);
    }
    let summaries = logs
        .iter()
        .map(|l| graspcue_analyze::grasp_pool::summarize(l))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let _ = writeln!(
        report,
        "## Teleop pools\n\n{}",
        graspcue_analyze::grasp_pool::markdown(&summaries)
    );
    let _ = writeln!(report, "## Verification\n\n```\n{verify_text}```\n");
    let _ = writeln!(
        report,
        "## Not yet in the demo\n\nTrials (operator model, cue policies P1–P9), the study tables and \
         figures, and the Rerun `.rrd` export arrive with later issues. The MCAP logs above open \
         directly in Rerun (`rerun FILE.mcap`) and Foxglove.\n"
    );
    let report_path = out.join("report.md");
    std::fs::write(&report_path, report)
        .with_context(|| format!("writing {}", report_path.display()))?;
    println!("wrote {}", report_path.display());
    if !failed.is_empty() {
        return Err(ChecksFailed(format!("verification failed for {}", failed.join(", "))).into());
    }
    Ok(())
}
