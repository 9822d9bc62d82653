//! `graspcue demo`: the main job. It dispatches the crates in order and decides nothing
//! itself: for every shipped scenario it plans grasps (`graspcue-record`), writes the grasp log
//! (`graspcue-log`) and verifies it by recomputation (`graspcue-replay`); for the scenarios that
//! name the operator's intuitive grasp (seed 000's Tasks I and II) it runs a small parallel
//! study (every policy, a few seeds) and verifies every trial log (`verify.txt`); then
//! `graspcue-analyze` writes the tables, figures and report (`report/report.html`, `.md`), and
//! `graspcue-replay` the Rerun recording of one trial.

use crate::ChecksFailed;
use anyhow::{Context, Result};
use graspcue_log::grasp_log::write_grasp_log;
use graspcue_model::teleop::cue::{Policy, PolicyId};
use graspcue_record::grasps::{log_input, plan_grasps};
use graspcue_record::study::{interrupted, run_study, trial_list, StudyScenario};
use graspcue_scenario::Scenario;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Repetitions (seeds 1, 2, ...) of the demo's trials per scenario and policy.
const TRIAL_REPS: u32 = 3;

/// The demo's sensitivity sweep (one at a time around the scenarios' values): two parameters
/// with no published value, three points each, so the report always has its robustness table.
const SWEEP: [&str; 2] = [
    "operator.cue_compliance=0.25:0.75:3",
    "policy.p7.kp_nm_per_rad=2:8:3",
];

/// Repetitions of the sweep's trials per point, scenario and policy.
const SWEEP_REPS: u32 = 2;

pub fn run(out: &Path, scenarios_dir: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenarios_dir)
        .with_context(|| format!("reading {}", scenarios_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut logs = Vec::new();
    let mut verify_text = String::new();
    let mut failed = Vec::new();
    for file in &files {
        let scenario = Scenario::load(file)?;
        let plan = plan_grasps(&scenario, scenario.seed)?;
        let log = out.join(format!("{}-grasps.mcap", scenario.file.name));
        let input = log_input(&plan, &scenario, file, scenario.seed, 0.0)?;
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
    // Trials: seed 000's Tasks I and II, every policy, a few seeds, as one parallel study (the
    // clutter scene has its own behaviour test; `graspcue study` runs it).
    let stop = crate::interrupt_flag();
    let mut trial_scenarios = Vec::new();
    for file in &files {
        let is_task = file
            .file_name()
            .is_some_and(|n| n == "task1.toml" || n == "task2.toml");
        if !is_task {
            continue;
        }
        let scenario = Scenario::load(file)?;
        if scenario.task.is_some() {
            trial_scenarios.push(StudyScenario::new(scenario, file.clone(), out));
        }
    }
    let policies: Vec<PolicyId> = PolicyId::ALL
        .into_iter()
        .filter(|p| Policy::with_defaults(*p).is_some())
        .collect();
    let list = trial_list(trial_scenarios.len(), &policies, TRIAL_REPS, 1);
    let records = run_study(&trial_scenarios, &list, 0, stop, &|r| {
        println!(
            "{} {} seed {}: {}{}, log {}",
            trial_scenarios[r.trial.scenario].scenario.file.name,
            r.trial.policy,
            r.trial.seed,
            r.result.outcome.as_str(),
            r.result
                .time_to_grasp_secs
                .map_or(String::new(), |t| format!(" (grasp at {t:.2} s)")),
            r.log.display()
        )
    })?;
    // Verify every trial log tick by tick, in parallel (the reports keep the study's order).
    let verified: Vec<_> = records
        .par_iter()
        .map(|r| graspcue_replay::verify::verify_grasp_log(&r.log))
        .collect();
    let mut trial_logs = Vec::new();
    for (r, v) in records.iter().zip(verified) {
        let v = v?;
        if !v.passed() {
            failed.push(r.log.display().to_string());
        }
        verify_text.push_str(&v.to_text());
        trial_logs.push(r.log.clone());
    }
    println!(
        "verified {} trial logs: {}",
        records.len(),
        if failed.is_empty() { "ok" } else { "FAILED" }
    );
    if interrupted(&records, list.len()) {
        return Err(crate::Interrupted(
            "demo interrupted; the logs written so far are finished".into(),
        )
        .into());
    }
    // The sensitivity sweep, into `sweep/point-NNN` (analysed with the rest: the report's
    // body is the study's, the sweep has its own section).
    let loaded: Vec<(Scenario, PathBuf)> = trial_scenarios
        .iter()
        .map(|s| (s.scenario.clone(), s.path.clone()))
        .collect();
    let sweep_dir = out.join("sweep");
    let specs: Vec<String> = SWEEP.iter().map(|s| s.to_string()).collect();
    let sweep = graspcue_record::sweep::build(
        &specs,
        graspcue_record::sweep::Design::OneAtATime,
        1,
        &loaded,
        &sweep_dir,
    )?;
    super::study::write_manifest(&sweep, &sweep_dir)?;
    let sweep_list = trial_list(sweep.scenarios.len(), &policies, SWEEP_REPS, 1);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let sweep_records = run_study(&sweep.scenarios, &sweep_list, 0, stop, &|_| {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if n % 36 == 0 || n == sweep_list.len() {
            println!("sweep: {n} of {} trials", sweep_list.len());
        }
    })?;
    if interrupted(&sweep_records, sweep_list.len()) {
        return Err(crate::Interrupted(
            "demo interrupted during the sweep; the logs written so far are finished".into(),
        )
        .into());
    }
    let verify_path = out.join("verify.txt");
    std::fs::write(&verify_path, &verify_text)
        .with_context(|| format!("writing {}", verify_path.display()))?;
    // The analysis of everything written: tables, figures, the report.
    let analysis = graspcue_analyze::report::analyze(
        &[out.to_path_buf()],
        &out.join("report"),
        &graspcue_analyze::report::Options::default(),
    )?;
    print!("{}", super::analyze::analysis_text(&analysis));
    // A Rerun recording of one trial: Task II with HG-2, the first seed (else the first trial).
    let shown = trial_logs
        .iter()
        .find(|l| {
            l.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("task2-P7-"))
        })
        .or(trial_logs.first());
    let rrd = match shown {
        Some(log) => {
            let rrd = log.with_extension("rrd");
            let summary = graspcue_replay::rerun_export::export_to(
                log,
                &graspcue_replay::rerun_export::Sink::Save(rrd.clone()),
                &crate::viz::export_options(),
            )?;
            println!(
                "Rerun recording of {}: {} ({} entities, {} rows; links: {})",
                log.display(),
                rrd.display(),
                summary.entities.len(),
                summary.total_rows(),
                summary.geometry
            );
            Some(rrd)
        }
        None => None,
    };
    println!(
        "wrote {} grasp logs and {} trial logs into {}, verification {}, the report {} ({}){}",
        logs.len(),
        trial_logs.len(),
        out.display(),
        verify_path.display(),
        analysis.report_html.display(),
        analysis.report_md.display(),
        rrd.map_or(String::new(), |r| format!(
            ", the Rerun recording {} (open with `rerun {}`)",
            r.display(),
            r.display()
        ))
    );
    if !failed.is_empty() {
        return Err(ChecksFailed(format!("verification failed for {}", failed.join(", "))).into());
    }
    Ok(())
}
