//! `graspcue demo`: the main job, as far as the toolkit goes today. It dispatches the crates in
//! order and decides nothing itself: for every shipped scenario it plans grasps
//! (`graspcue-record`), writes the grasp log (`graspcue-log`), verifies it by recomputation
//! (`graspcue-replay`) and tabulates the pools (`graspcue-analyze`); for the scenarios that
//! name the operator's intuitive grasp (seed 000's Tasks I and II) it records trials with P1
//! and P7 over a few seeds, verifies them and tabulates their outcomes; all into `report.md`.

use crate::ChecksFailed;
use anyhow::{Context, Result};
use graspcue_log::grasp_log::write_grasp_log;
use graspcue_log::scenario::Scenario;
use graspcue_model::teleop::cue::PolicyId;
use graspcue_record::grasps::plan_grasps;
use graspcue_record::trial::record_trial;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Seeds of the demo's trials (per scenario and policy).
const TRIAL_SEEDS: std::ops::RangeInclusive<u64> = 1..=3;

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
    // Trials: seed 000's tasks (the scenarios naming an intuitive grasp), P1 and P7.
    let mut trial_logs = Vec::new();
    let stop = crate::interrupt_flag();
    for file in &files {
        let scenario = Scenario::load(file)?;
        if scenario.trial.intuitive_grasp.is_none() || scenario.task.is_none() {
            continue;
        }
        for id in [PolicyId::P1, PolicyId::P7] {
            let policy = scenario
                .trial
                .policy(id)
                .with_context(|| format!("policy {id}"))?;
            for seed in TRIAL_SEEDS {
                let log = out.join(format!("{}-{id}-seed{seed}.mcap", scenario.file.name));
                let (result, _) = record_trial(&scenario, file, policy, seed, &log, stop)?;
                let verified = graspcue_replay::verify::verify_grasp_log(&log)?;
                if !verified.passed() {
                    failed.push(log.display().to_string());
                }
                verify_text.push_str(&verified.to_text());
                println!(
                    "{} {id} seed {seed}: {}{}, log {}, verify {}",
                    scenario.file.name,
                    result.outcome.as_str(),
                    result
                        .time_to_grasp_secs
                        .map_or(String::new(), |t| format!(" (grasp at {t:.2} s)")),
                    log.display(),
                    if verified.passed() { "ok" } else { "FAILED" }
                );
                trial_logs.push(log);
                if stop.load(std::sync::atomic::Ordering::Relaxed) {
                    return Err(crate::Interrupted(
                        "demo interrupted; the logs written so far are finished".into(),
                    )
                    .into());
                }
            }
        }
    }
    let trials = trial_logs
        .iter()
        .map(|l| graspcue_analyze::trials::summarize(l))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let summaries = logs
        .iter()
        .map(|l| graspcue_analyze::grasp_pool::summarize(l))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let _ = writeln!(
        report,
        "## Teleop pools\n\n{}",
        graspcue_analyze::grasp_pool::markdown(&summaries)
    );
    let _ = writeln!(
        report,
        "## Trials\n\nThe simulated operator at a Panda master (seed 000), reaching first for \
         the scenario's intuitive grasp; P1 without cues, P7 with HG-2 (eqs. (9)–(11)).\n\n{}",
        graspcue_analyze::trials::markdown(&trials)
    );
    let _ = writeln!(report, "## Verification\n\n```\n{verify_text}```\n");
    let _ = writeln!(
        report,
        "## Not yet in the demo\n\nThe cue policies P2–P6, P8 and P9, the study runner, the polars \
         tables and figures, and the Rerun `.rrd` export arrive with later issues. The MCAP logs \
         above open directly in Rerun (`rerun FILE.mcap`) and Foxglove.\n"
    );
    let report_path = out.join("report.md");
    std::fs::write(&report_path, report)
        .with_context(|| format!("writing {}", report_path.display()))?;
    println!(
        "wrote {} grasp logs and {} trial logs into {}, and the report {}",
        logs.len(),
        trial_logs.len(),
        out.display(),
        report_path.display()
    );
    if !failed.is_empty() {
        return Err(ChecksFailed(format!("verification failed for {}", failed.join(", "))).into());
    }
    Ok(())
}
