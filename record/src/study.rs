//! A study: scenarios × policies × repetitions, one MCAP per trial, run in parallel.
//!
//! The trial list is fixed by the request alone (scenarios in the order given, then policies,
//! then repetitions, seed `seed0 + rep`), so a shard `K/N` (the trials whose position in the
//! list is `K - 1` modulo `N`) is the same slice on every machine, and the shards of one study
//! are disjoint and together complete. Trials of one (scenario, seed) share one grasp plan (the
//! plan depends on nothing else), and so do the trials of scenarios that differ only in their
//! trial sections ([`crate::grasps::plan_key`]: a sweep's points over operator or policy keys),
//! so every log is byte-identical whatever the number of threads, the shard split or the order
//! in which trials finish.

use crate::grasps::{plan_grasps, plan_key, GraspPlan};
use crate::trial::{record_trial_with_plan, Outcome, RecordExtras, TrialResult};
use crate::RecordError;
use graspcue_model::teleop::cue::PolicyId;
use graspcue_scenario::Scenario;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// A scenario of a study: where its logs go and what their run metadata adds (a sweep's
/// point).
#[derive(Clone, Debug)]
pub struct StudyScenario {
    pub scenario: Scenario,
    pub path: PathBuf,
    /// The directory of its logs.
    pub out: PathBuf,
    /// Run-metadata entries added to each of its logs.
    pub run_extra: BTreeMap<String, String>,
}

impl StudyScenario {
    /// A scenario whose logs go to `out` with nothing added.
    pub fn new(scenario: Scenario, path: PathBuf, out: &Path) -> StudyScenario {
        StudyScenario {
            scenario,
            path,
            out: out.to_path_buf(),
            run_extra: BTreeMap::new(),
        }
    }
}

/// One trial of a study.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StudyTrial {
    /// Position in the full trial list.
    pub index: usize,
    /// Index into the study's scenarios.
    pub scenario: usize,
    pub policy: PolicyId,
    pub repetition: u32,
    pub seed: u64,
}

/// A shard `K/N` (1-based `K`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { k: 1, n: 1 };

    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
}

/// The full trial list of a request.
pub fn trial_list(
    scenarios: usize,
    policies: &[PolicyId],
    reps: u32,
    seed0: u64,
) -> Vec<StudyTrial> {
    let mut out = Vec::new();
    for scenario in 0..scenarios {
        for &policy in policies {
            for repetition in 0..reps {
                out.push(StudyTrial {
                    index: out.len(),
                    scenario,
                    policy,
                    repetition,
                    seed: seed0 + repetition as u64,
                });
            }
        }
    }
    out
}

/// The log file of a trial: `<scenario>-<policy>-seed<S>.mcap`.
pub fn log_name(scenario: &Scenario, trial: &StudyTrial) -> String {
    format!(
        "{}-{}-seed{}.mcap",
        scenario.file.name, trial.policy, trial.seed
    )
}

/// A finished (or interrupted) trial of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyRecord {
    pub trial: StudyTrial,
    pub log: PathBuf,
    pub result: TrialResult,
}

/// Run `trials` (already filtered to a shard), each into its scenario's directory, `jobs`
/// threads (0: rayon's default).
/// `on_done` is called as each trial finishes (from the worker threads). When `stop` is set,
/// running trials finish their logs and no new one starts. Returns the records in trial-list
/// order.
#[allow(clippy::too_many_arguments)]
pub fn run_study(
    scenarios: &[StudyScenario],
    trials: &[StudyTrial],
    jobs: usize,
    stop: &AtomicBool,
    on_done: &(dyn Fn(&StudyRecord) + Sync),
) -> Result<Vec<StudyRecord>, RecordError> {
    // Log names are `<scenario name>-<policy>-seed<S>.mcap`: two scenarios of one name in one
    // directory would write the same files. Checked before anything is written.
    let mut named: BTreeMap<(&Path, &str), &Path> = BTreeMap::new();
    for s in scenarios {
        if let Some(first) = named.insert((&s.out, &s.scenario.file.name), &s.path) {
            return Err(RecordError::DuplicateScenarioName {
                name: s.scenario.file.name.clone(),
                first: first.to_path_buf(),
                second: s.path.clone(),
                out: s.out.clone(),
            });
        }
    }
    for s in scenarios {
        std::fs::create_dir_all(&s.out).map_err(|source| RecordError::CreateDir {
            path: s.out.clone(),
            source,
        })?;
    }
    // Group by (plan key, seed): one plan per group, shared by the scenarios whose plans are
    // the same (a sweep's points that change only trial sections).
    let keys: Vec<String> = scenarios.iter().map(|s| plan_key(&s.scenario)).collect();
    let mut groups: Vec<Vec<&StudyTrial>> = Vec::new();
    for t in trials {
        match groups
            .iter_mut()
            .find(|g| keys[g[0].scenario] == keys[t.scenario] && g[0].seed == t.seed)
        {
            Some(g) => g.push(t),
            None => groups.push(vec![t]),
        }
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
    let results: Vec<Result<Vec<StudyRecord>, RecordError>> = pool.install(|| {
        groups
            .par_iter()
            .map(|group| {
                let mut records = Vec::new();
                if stop.load(Ordering::Relaxed) {
                    return Ok(records);
                }
                let first = group[0];
                let plan: GraspPlan = plan_grasps(&scenarios[first.scenario].scenario, first.seed)?;
                for t in group {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let study_scenario = &scenarios[t.scenario];
                    let (scenario, path) = (&study_scenario.scenario, &study_scenario.path);
                    let policy = scenario.trial.policy(t.policy).ok_or_else(|| {
                        let policy = t.policy;
                        RecordError::PolicyUnavailable {
                            scenario: None,
                            policy,
                        }
                    })?;
                    let log = study_scenario.out.join(log_name(scenario, t));
                    let extras = RecordExtras {
                        run_extra: study_scenario.run_extra.clone(),
                        ..RecordExtras::default()
                    };
                    let (result, _) = record_trial_with_plan(
                        scenario, path, &plan, policy, t.seed, &log, stop, extras,
                    )?;
                    let record = StudyRecord {
                        trial: (*t).clone(),
                        log,
                        result,
                    };
                    on_done(&record);
                    records.push(record);
                }
                Ok(records)
            })
            .collect()
    });
    let mut all = Vec::new();
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|r| r.trial.index);
    Ok(all)
}

/// True when the study was cut short (a trial interrupted or not run).
pub fn interrupted(records: &[StudyRecord], planned: usize) -> bool {
    records.len() < planned
        || records
            .iter()
            .any(|r| r.result.outcome == Outcome::Interrupted)
}
