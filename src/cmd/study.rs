//! `graspcue study`: scenarios × policies × repetitions, one log per trial and `trials.csv`;
//! with `--sweep`, the same at every point of a parameter sweep (`graspcue_record::sweep`), one
//! directory per point and the manifest `sweep.csv`.

use crate::{interrupt_flag, progress, Interrupted, UsageError};
use anyhow::{Context, Result};
use graspcue_record::study::StudyScenario;
use graspcue_record::sweep::{self, Design};
use graspcue_scenario::Scenario;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `graspcue study`.
#[derive(clap::Args)]
pub(crate) struct StudyArgs {
    /// Scenario files, comma-separated (a bare name such as `task2` means the shipped one).
    #[arg(long, value_delimiter = ',', required = true)]
    scenarios: Vec<String>,
    /// Policies, comma-separated, or `all`.
    #[arg(long, default_value = "all")]
    policies: String,
    /// Repetitions per (scenario, policy); repetition r uses seed `seed0 + r`.
    #[arg(long, default_value_t = 3)]
    reps: u32,
    /// Seed of the first repetition.
    #[arg(long, default_value_t = 1)]
    seed0: u64,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Run only the K-th of N disjoint slices of the trial list: "K/N".
    #[arg(long)]
    shard: Option<String>,
    /// Output directory (shards of one study may share it).
    #[arg(long)]
    out: PathBuf,
    /// Sweep scenario parameters by TOML path: KEY=LO:HI:N (N evenly spaced values), several
    /// comma-separated or the option repeated, e.g. `operator.cue_compliance=0.25:0.75:3`.
    /// One at a time around the scenarios' values unless --grid or --samples; each point is a
    /// directory `point-NNN` with its own `trials.csv`, listed in `sweep.csv`.
    #[arg(long, value_name = "KEY=LO:HI:N")]
    sweep: Vec<String>,
    /// Every combination of the swept values.
    #[arg(long, requires = "sweep", conflicts_with = "samples")]
    grid: bool,
    /// A Latin hypercube of N points over the swept ranges (KEY=LO:HI; N is then not needed).
    #[arg(long, requires = "sweep", value_name = "N")]
    samples: Option<usize>,
}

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

/// The study's scenarios: the files as given, or each point of the sweep with each file
/// (`graspcue_record::sweep::build`, which validates every point before any trial runs), with
/// the manifest `sweep.csv` written.
fn study_scenarios(
    args: &StudyArgs,
    loaded: Vec<(Scenario, PathBuf)>,
) -> Result<Vec<StudyScenario>> {
    if args.sweep.is_empty() {
        return Ok(loaded
            .into_iter()
            .map(|(s, p)| StudyScenario::new(s, p, &args.out))
            .collect());
    }
    let design = match (args.grid, args.samples) {
        (true, _) => Design::Grid,
        (false, Some(n)) => Design::LatinHypercube(n),
        (false, None) => Design::OneAtATime,
    };
    let sweep = sweep::build(&args.sweep, design, args.seed0, &loaded, &args.out)
        .map_err(|e| UsageError(e.to_string()))?;
    write_manifest(&sweep, &args.out)?;
    Ok(sweep.scenarios)
}

/// Write a sweep's `sweep.csv` into `out` and say so.
pub(crate) fn write_manifest(sweep: &sweep::Sweep, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let manifest = out.join(sweep::MANIFEST);
    std::fs::write(&manifest, sweep.manifest_csv())
        .with_context(|| format!("writing {}", manifest.display()))?;
    println!(
        "sweep: {} points ({}) of {}, manifest {}",
        sweep.points.len(),
        sweep.design.as_str(),
        sweep
            .axes
            .iter()
            .map(|a| a.key.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        manifest.display()
    );
    Ok(())
}

pub(crate) fn run(args: StudyArgs) -> Result<()> {
    use graspcue_record::study::{interrupted, run_study, trial_list, StudyRecord};
    let policies = parse_policies(&args.policies)?;
    let shard = parse_shard(args.shard.as_deref())?;
    if args.reps == 0 {
        return Err(UsageError("--reps must be at least 1".into()).into());
    }
    let mut loaded = Vec::new();
    for a in &args.scenarios {
        let path = scenario_arg(a);
        loaded.push((Scenario::load(&path)?, path));
    }
    let scenarios = study_scenarios(&args, loaded)?;
    let trials: Vec<_> = trial_list(scenarios.len(), &policies, args.reps, args.seed0)
        .into_iter()
        .filter(|t| shard.contains(t.index))
        .collect();
    let stop = interrupt_flag();
    let bar = progress::bar(trials.len() as u64, "trials");
    let counts = std::sync::Mutex::new(BTreeMap::<&'static str, usize>::new());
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
    let records = run_study(&scenarios, &trials, args.jobs, stop, &on_done)?;
    bar.finish();
    // One table per output directory (the study's, or each sweep point's), in trial order.
    let mut by_dir: BTreeMap<&Path, Vec<_>> = BTreeMap::new();
    for s in &scenarios {
        by_dir.entry(s.out.as_path()).or_default();
    }
    for r in &records {
        let s = &scenarios[r.trial.scenario];
        let policy = s
            .scenario
            .trial
            .policy(r.trial.policy)
            .expect("the policies were checked");
        by_dir
            .entry(s.out.as_path())
            .or_default()
            .push(r.result.report(&s.scenario, &policy, r.trial.seed, &r.log));
    }
    let table_name = if shard == graspcue_record::study::Shard::WHOLE {
        "trials.csv".to_string()
    } else {
        format!("trials-shard-{}-of-{}.csv", shard.k, shard.n)
    };
    let mut tables = Vec::new();
    for (dir, reports) in &by_dir {
        let table = dir.join(&table_name);
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        std::fs::write(&table, graspcue_log::study_table::trials_csv(reports))
            .with_context(|| format!("writing {}", table.display()))?;
        tables.push(table);
    }
    let summary = if tables.len() == 1 {
        tables[0].display().to_string()
    } else {
        format!(
            "{} in each of {} point directories",
            table_name,
            tables.len()
        )
    };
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
        args.out.display(),
        summary
    );
    if interrupted(&records, trials.len()) {
        return Err(Interrupted(format!(
            "study interrupted: {} of {} trials ran; their logs and {} are finished",
            records.len(),
            trials.len(),
            summary
        ))
        .into());
    }
    Ok(())
}
