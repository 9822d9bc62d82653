//! `graspcue golden check|update`: the golden logs re-recorded from their own metadata (the
//! same library calls as the `record` and `grasps` subcommands) and compared exactly
//! (`graspcue_replay::compare`), or overwritten.

use super::emit;
use crate::{interrupt_flag, ChecksFailed, Interrupted};
use anyhow::{anyhow, Context, Result};
use graspcue_log::mcap_read::{read_file, LogContents};
use graspcue_replay::compare::{differences_text, CompareOptions, CompareReport};
use graspcue_scenario::Scenario;
use std::path::{Path, PathBuf};

/// `graspcue golden check|update [DIR]`.
#[derive(clap::Subcommand)]
pub(crate) enum GoldenCommand {
    /// Re-record every golden log from its own metadata and compare it exactly (exit 3 if one
    /// differs).
    Check {
        /// Directory of golden logs.
        #[arg(default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/golden"))]
        dir: PathBuf,
    },
    /// Re-record every golden log and overwrite it in place, printing what changed.
    Update {
        /// Directory of golden logs.
        #[arg(default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/golden"))]
        dir: PathBuf,
    },
}

pub(crate) fn run(cmd: GoldenCommand) -> Result<()> {
    match cmd {
        GoldenCommand::Check { dir } => golden_check(&dir),
        GoldenCommand::Update { dir } => golden_update(&dir),
    }
}

/// The `.mcap` files of `dir`, sorted by name.
fn golden_logs(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("reading directory {}", dir.display()))?;
    let mut logs = Vec::new();
    for e in entries {
        let e = e.with_context(|| format!("reading directory {}", dir.display()))?;
        let p = e.path();
        if p.extension().is_some_and(|x| x == "mcap") && p.is_file() {
            logs.push(p);
        }
    }
    logs.sort();
    if logs.is_empty() {
        return Err(anyhow!("{}: no .mcap files", dir.display()));
    }
    Ok(logs)
}

/// A directory removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<TempDir> {
        static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let p = std::env::temp_dir().join(format!("graspcue-golden-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).with_context(|| format!("creating {}", p.display()))?;
        Ok(TempDir(p))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Records `golden` again into `out` from its own metadata: `graspcue.command` (`record` or
/// `grasps`), `policy`, `seed`, and the scenario text of record `scenario`, written to a file of
/// the recorded name in `work` (the name is part of the log).
fn re_record(golden: &Path, log: &LogContents, work: &Path, out: &Path) -> Result<()> {
    let missing = |what: &str| anyhow!("{}: no {what} in the metadata", golden.display());
    let meta = log.log_meta();
    let run = meta.run.ok_or_else(|| missing("record \"graspcue\""))?;
    let sc = meta
        .scenario
        .ok_or_else(|| missing("record \"scenario\""))?;
    let command = run
        .command
        .clone()
        .ok_or_else(|| missing("graspcue.command"))?;
    let seed: u64 = match (
        run.seed,
        run.extra.contains_key(graspcue_log::run_meta::SEED),
    ) {
        (Some(seed), _) => seed,
        (None, true) => {
            return Err(anyhow!(
                "{}: graspcue.seed is not a number",
                golden.display()
            ))
        }
        (None, false) => return Err(missing("graspcue.seed")),
    };
    let name = sc.name.ok_or_else(|| missing("scenario.name"))?;
    let text = sc.text.ok_or_else(|| missing("scenario.text"))?;
    let file_name = Path::new(&name)
        .file_name()
        .filter(|n| !n.is_empty())
        .ok_or_else(|| {
            anyhow!(
                "{}: scenario.name {name:?} is no file name",
                golden.display()
            )
        })?;
    let scenario_path = work.join(file_name);
    std::fs::write(&scenario_path, &text)
        .with_context(|| format!("writing {}", scenario_path.display()))?;
    let scenario = Scenario::load(&scenario_path)
        .with_context(|| format!("{}: the scenario in its metadata", golden.display()))?;
    match command.as_str() {
        "record" => {
            let policy = run
                .policy
                .clone()
                .ok_or_else(|| missing("graspcue.policy"))?;
            let id: graspcue_model::teleop::cue::PolicyId =
                policy
                    .parse()
                    .map_err(|e: graspcue_model::teleop::cue::UnknownPolicy| {
                        anyhow!("{}: graspcue.policy: {e}", golden.display())
                    })?;
            let policy = scenario
                .trial
                .policy(id)
                .ok_or_else(|| anyhow!("{}: policy {id} is not available", golden.display()))?;
            // A log that carried the mesh URDF is re-recorded with it.
            // A sweep point's entries are kept.
            let extras = graspcue_record::trial::RecordExtras {
                urdf_mesh_uri: run.urdf_meshes.clone(),
                tap: None,
                run_extra: run
                    .extra
                    .iter()
                    .filter(|(k, _)| k.starts_with(graspcue_log::run_meta::SWEEP_PREFIX))
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect(),
            };
            let (result, _) = graspcue_record::trial::record_trial_with(
                &scenario,
                &scenario_path,
                policy,
                seed,
                out,
                interrupt_flag(),
                extras,
            )?;
            if matches!(result.outcome, graspcue_record::trial::Outcome::Interrupted) {
                return Err(Interrupted(format!(
                    "interrupted while re-recording {}",
                    golden.display()
                ))
                .into());
            }
        }
        "grasps" => {
            let plan = graspcue_record::grasps::plan_grasps(&scenario, seed)?;
            // The planning time is reported by `grasps`, not logged; 0 here.
            let input =
                graspcue_record::grasps::log_input(&plan, &scenario, &scenario_path, seed, 0.0)?;
            graspcue_log::grasp_log::write_grasp_log(out, &input)?;
        }
        other => {
            return Err(anyhow!(
                "{}: graspcue.command {other:?} is neither \"record\" nor \"grasps\"",
                golden.display()
            ))
        }
    }
    Ok(())
}

/// Re-records `golden` into `out` and compares (exactly) the golden log with it.
fn re_record_and_compare(golden: &Path, out: &Path) -> Result<CompareReport> {
    let log = read_file(golden)?;
    let work = TempDir::new()?;
    re_record(golden, &log, &work.0, out)?;
    let fresh = read_file(out)?;
    let report = graspcue_replay::compare::compare_contents(
        golden,
        &log,
        out,
        &fresh,
        &CompareOptions::default(),
    )?;
    Ok(report)
}

fn is_interrupt(e: &anyhow::Error) -> bool {
    e.downcast_ref::<Interrupted>().is_some()
}

fn golden_check(dir: &Path) -> Result<()> {
    let logs = golden_logs(dir)?;
    let out_dir = TempDir::new()?;
    let (mut differ, mut errors) = (Vec::new(), Vec::new());
    let bar = crate::progress::bar(logs.len() as u64, "logs re-recorded");
    let say = |text: &str| bar.suspend(|| emit(text));
    for golden in &logs {
        let name = golden.file_name().unwrap_or_default();
        bar.set_message(name.to_string_lossy().into_owned());
        let out = out_dir.0.join(name);
        match re_record_and_compare(golden, &out) {
            Ok(r) if r.equal() => say(&format!("{}: ok\n", golden.display()))?,
            Ok(r) => {
                say(&format!(
                    "{}: DIFFERS ({}; A golden, B re-recorded): {}\n",
                    golden.display(),
                    differences_text(r.difference_count),
                    r.first_differences_line(3)
                ))?;
                differ.push(golden.display().to_string());
            }
            Err(e) if is_interrupt(&e) => return Err(e),
            Err(e) => {
                say(&format!(
                    "{}: ERROR: {}\n",
                    golden.display(),
                    crate::error_text(&e)
                ))?;
                errors.push(golden.display().to_string());
            }
        }
        let _ = std::fs::remove_file(&out);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if !errors.is_empty() {
        return Err(anyhow!(
            "golden check: {} of {} logs could not be re-recorded: {}",
            errors.len(),
            logs.len(),
            errors.join(", ")
        ));
    }
    if !differ.is_empty() {
        return Err(ChecksFailed(format!(
            "golden check: {} of {} logs differ from a fresh recording: {} (if intended, run `graspcue golden update`)",
            differ.len(),
            logs.len(),
            differ.join(", ")
        ))
        .into());
    }
    emit(&format!("golden check: {} logs ok\n", logs.len()))?;
    Ok(())
}

fn golden_update(dir: &Path) -> Result<()> {
    let logs = golden_logs(dir)?;
    let mut errors = Vec::new();
    let bar = crate::progress::bar(logs.len() as u64, "logs re-recorded");
    let say = |text: &str| bar.suspend(|| emit(text));
    for golden in &logs {
        let name = golden
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        bar.set_message(name.clone());
        // Same directory (so the rename is atomic), not ending in `.mcap`.
        let tmp = golden.with_file_name(format!(".{name}.new"));
        let result = re_record_and_compare(golden, &tmp).and_then(|r| {
            let same_bytes = std::fs::read(golden).ok() == std::fs::read(&tmp).ok();
            std::fs::rename(&tmp, golden)
                .with_context(|| format!("renaming {} to {}", tmp.display(), golden.display()))?;
            Ok((r, same_bytes))
        });
        match result {
            Ok((_, true)) => say(&format!("{}: equal\n", golden.display()))?,
            Ok((r, false)) if r.equal() => say(&format!(
                "{}: equal (rewritten: the bytes differ only where compare does not look, e.g. the header's library)\n",
                golden.display()
            ))?,
            Ok((r, false)) => say(&format!(
                "{}: updated ({}; A old, B new): {}\n",
                golden.display(),
                differences_text(r.difference_count),
                r.first_differences_line(3)
            ))?,
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                if is_interrupt(&e) {
                    return Err(e);
                }
                say(&format!("{}: ERROR: {}\n", golden.display(), crate::error_text(&e)))?;
                errors.push(golden.display().to_string());
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if !errors.is_empty() {
        return Err(anyhow!(
            "golden update: {} of {} logs could not be re-recorded (left as they were): {}",
            errors.len(),
            logs.len(),
            errors.join(", ")
        ));
    }
    Ok(())
}
