//! `graspcue study`: scenarios × policies × repetitions, one log per trial and `trials.csv`.

use crate::{interrupt_flag, progress, Interrupted, UsageError};
use anyhow::{Context, Result};
use graspcue_log::scenario::Scenario;
use std::path::{Path, PathBuf};

/// A scenario argument: a path, or the name of a shipped scenario.
fn scenario_arg(arg: &str) -> PathBuf {
    let p = PathBuf::from(arg);
    if p.exists() || p.extension().is_some() || arg.contains('/') {
        return p;
    }
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/scenarios"))
        .join(format!("{arg}.toml"))
}

fn parse_policies(s: &str) -> Result<Vec<graspcue_model::teleop::cue::PolicyId>> {
    use graspcue_model::teleop::cue::{Policy, PolicyId};
    if s.trim() == "all" {
        return Ok(PolicyId::ALL.to_vec());
    }
    let mut out = Vec::new();
    for part in s.split(',') {
        let id: PolicyId =
            part.parse()
                .map_err(|e: graspcue_model::teleop::cue::UnknownPolicy| {
                    UsageError(format!("--policies: {e}"))
                })?;
        if Policy::with_defaults(id).is_none() {
            return Err(UsageError(format!("--policies: {id} is not available yet")).into());
        }
        if !out.contains(&id) {
            out.push(id);
        }
    }
    Ok(out)
}

fn parse_shard(s: Option<&str>) -> Result<graspcue_record::study::Shard> {
    let Some(s) = s else {
        return Ok(graspcue_record::study::Shard::WHOLE);
    };
    let bad = || UsageError(format!("--shard {s:?}: expected K/N with 1 <= K <= N"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || n == 0 || k > n {
        return Err(bad().into());
    }
    Ok(graspcue_record::study::Shard { k, n })
}

pub(crate) fn run(
    scenario_args: &[String],
    policies: &str,
    reps: u32,
    seed0: u64,
    jobs: usize,
    shard: Option<&str>,
    out: &Path,
) -> Result<()> {
    use graspcue_record::study::{interrupted, run_study, trial_list, StudyRecord};
    let policies = parse_policies(policies)?;
    let shard = parse_shard(shard)?;
    if reps == 0 {
        return Err(UsageError("--reps must be at least 1".into()).into());
    }
    let mut scenarios = Vec::new();
    for a in scenario_args {
        let path = scenario_arg(a);
        scenarios.push((Scenario::load(&path)?, path));
    }
    let trials: Vec<_> = trial_list(scenarios.len(), &policies, reps, seed0)
        .into_iter()
        .filter(|t| shard.contains(t.index))
        .collect();
    let stop = interrupt_flag();
    let bar = progress::bar(trials.len() as u64, "trials");
    let counts = std::sync::Mutex::new(std::collections::BTreeMap::<&'static str, usize>::new());
    let on_done = |r: &StudyRecord| {
        let mut c = counts.lock().unwrap_or_else(|e| e.into_inner());
        *c.entry(r.result.outcome.as_str()).or_default() += 1;
        bar.set_message(
            c.iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", "),
        );
        bar.inc(1);
    };
    let records = run_study(&scenarios, &trials, out, jobs, stop, &on_done)?;
    bar.finish();
    let reports: Vec<_> = records
        .iter()
        .map(|r| {
            let (scenario, _) = &scenarios[r.trial.scenario];
            let policy = scenario
                .trial
                .policy(r.trial.policy)
                .expect("the policies were checked");
            r.result.report(scenario, &policy, r.trial.seed, &r.log)
        })
        .collect();
    let table = if shard == graspcue_record::study::Shard::WHOLE {
        out.join("trials.csv")
    } else {
        out.join(format!("trials-shard-{}-of-{}.csv", shard.k, shard.n))
    };
    std::fs::write(&table, graspcue_log::study_table::trials_csv(&reports))
        .with_context(|| format!("writing {}", table.display()))?;
    let counts = counts.into_inner().unwrap_or_else(|e| e.into_inner());
    println!(
        "{} of {} trials ran ({}); logs in {}, summary {}",
        records.len(),
        trials.len(),
        counts
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", "),
        out.display(),
        table.display()
    );
    if interrupted(&records, trials.len()) {
        return Err(Interrupted(format!(
            "study interrupted: {} of {} trials ran; their logs and {} are finished",
            records.len(),
            trials.len(),
            table.display()
        ))
        .into());
    }
    Ok(())
}
