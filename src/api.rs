//! The commands of the CLI as library calls, and the tables of the Python package.
//!
//! `graspcue robot`, `cost`, `record`, `verify` and `info` call these functions and print what
//! they return; the Python package (`python/`) calls the same functions and hands the same JSON
//! text (`serde_json`) to Python, so a value is bit for bit what `--json` prints and an error's
//! message is the CLI's (the text after `error: `). [`ApiError`]'s variants are the CLI's exit
//! codes.
//!
//! Messages name the CLI's flags (`--policy`, `--object`, `--opening`, `--grasp`): the Python
//! functions' arguments of the same meaning carry the same messages.

use graspcue_analyze::tables;
use graspcue_analyze::trial_data::TrialData;
use graspcue_log::mcap_read::read_file;
use graspcue_log::robot_state::RobotState;
use graspcue_log::trial_report::TrialReport;
use graspcue_model::panda::{JointVector, Model, MAX_OPENING_M, NQ};
use graspcue_model::teleop::cue::{PolicyId, UnknownPolicy};
use graspcue_record::trial::{record_trial_with, Outcome, RecordExtras};
use graspcue_replay::info::Info;
use graspcue_replay::verify::VerifyReport;
use graspcue_scenario::Scenario;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use polars::prelude::DataFrame;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Why a command did not succeed; the variant is the CLI's exit code, the text its message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ApiError {
    /// Bad arguments or input values (exit code 2).
    #[error("{0}")]
    Usage(String),
    /// The command could not do its work: a file that cannot be read or written, a scenario
    /// or a log that is not valid (exit code 1).
    #[error("{0}")]
    Failed(String),
    /// Checks ran and failed: a log that does not verify, a damaged log (exit code 3).
    #[error("{0}")]
    ChecksFailed(String),
    /// Stopped by Ctrl-C after finishing its files (exit code 130).
    #[error("{0}")]
    Interrupted(String),
}

impl ApiError {
    /// The CLI's exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            ApiError::Usage(_) => 2,
            ApiError::Failed(_) => 1,
            ApiError::ChecksFailed(_) => 3,
            ApiError::Interrupted(_) => 130,
        }
    }

    /// The message (what the CLI prints after `error: `).
    pub fn message(&self) -> &str {
        match self {
            ApiError::Usage(m)
            | ApiError::Failed(m)
            | ApiError::ChecksFailed(m)
            | ApiError::Interrupted(m) => m,
        }
    }

    /// An error of a library crate, with its causes (exit code 1).
    fn failed(e: &(dyn std::error::Error + 'static)) -> ApiError {
        ApiError::Failed(error_text(e))
    }
}

/// An error's messages, outermost first, joined by `: `, each said once: a cause whose text
/// its wrapper already quotes (an OS error inside "FILE: read: ...") is not repeated.
pub fn chain_text(causes: impl IntoIterator<Item = String>) -> String {
    let mut out = String::new();
    for s in causes {
        if out.contains(&s) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&s);
    }
    out
}

/// [`chain_text`] of an error and its sources.
pub fn error_text(e: &(dyn std::error::Error + 'static)) -> String {
    chain_text(std::iter::successors(Some(e), |e| e.source()).map(|e| e.to_string()))
}

/// Joint values given as numbers (the Python package): exactly seven, all finite. `name` names
/// the argument in errors.
pub fn joint_values(name: &str, values: &[f64]) -> Result<JointVector, ApiError> {
    if values.len() != NQ {
        return Err(ApiError::Usage(format!(
            "{name}: expected {NQ} numbers, got {}",
            values.len()
        )));
    }
    if let Some((i, x)) = values.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(ApiError::Usage(format!(
            "{name}: value {} ({x}) is not finite",
            i + 1
        )));
    }
    Ok(JointVector::from_column_slice(values))
}

/// The Panda's state at `(q, qd, qdd)` (`graspcue robot`), and a warning per joint outside its
/// limits (the state is still computed).
pub struct RobotOutput {
    pub state: RobotState,
    pub warnings: Vec<String>,
}

/// `graspcue robot`.
pub fn robot(q: &JointVector, qd: &JointVector, qdd: &JointVector) -> RobotOutput {
    let model = Model::panda_with_hand();
    let warnings = (0..NQ)
        .filter(|&i| q[i] < model.q_min_rad[i] || q[i] > model.q_max_rad[i])
        .map(|i| {
            format!(
                "q{} = {} rad is outside the joint limits [{}, {}]",
                i + 1,
                q[i],
                model.q_min_rad[i],
                model.q_max_rad[i]
            )
        })
        .collect();
    RobotOutput {
        state: RobotState::compute(&model, q, qd, qdd),
        warnings,
    }
}

/// `^c x_g` from `x, y, z, qx, qy, qz, qw` (m, a unit quaternion within 1e-3); the values
/// are finite (the callers check that while parsing their input).
pub fn grasp_pose(v: &[f64; 7]) -> Result<Isometry3<f64>, ApiError> {
    let q = Quaternion::new(v[6], v[3], v[4], v[5]);
    let norm = q.norm();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(ApiError::Usage(format!(
            "--grasp: quaternion norm is {norm:.6}, expected 1"
        )));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// `graspcue cost --json`: what the grasp `com_from_grasp` (`^c x_g`, object CoM frame) of the
/// scenario's task object would cost later (fields in the README).
pub fn cost(
    scenario_path: &Path,
    com_from_grasp: &Isometry3<f64>,
    object: Option<&str>,
    opening: f64,
) -> Result<serde_json::Value, ApiError> {
    if !(0.0..=MAX_OPENING_M).contains(&opening) {
        return Err(ApiError::Usage(format!(
            "--opening: {opening} m is outside 0..0.08 m"
        )));
    }
    let scenario = Scenario::load(scenario_path).map_err(|e| ApiError::failed(&e))?;
    let task = scenario.task.as_ref().ok_or_else(|| {
        ApiError::Usage(format!(
            "{}: the scenario has no [task], so a grasp has no post-grasp motion",
            scenario_path.display()
        ))
    })?;
    if let Some(name) = object {
        let idx = scenario.scene.object_index(name).ok_or_else(|| {
            ApiError::Usage(format!(
                "--object: {}: no object named {name:?}",
                scenario_path.display()
            ))
        })?;
        if idx != task.object {
            return Err(ApiError::Usage(format!(
                "--object: {}: the task carries {:?}, not {name:?}",
                scenario_path.display(),
                scenario.scene.objects[task.object].name
            )));
        }
    }
    let model = Model::panda_with_hand();
    let mut data = graspcue_model::panda::Data::new(&model);
    let eval = scenario
        .evaluate_grasp(&model, &mut data, com_from_grasp, opening)
        .ok_or_else(|| ApiError::Failed("the scenario's task went missing".into()))?
        .map_err(|e| ApiError::failed(&e))?;
    Ok(graspcue_log::cost_report::cost_json(
        &scenario.file.name,
        &scenario.scene,
        task.object,
        com_from_grasp,
        &eval,
        task.dt_secs,
    ))
}

/// A recorded trial (`graspcue record`).
pub struct Recorded {
    /// The `record` report (`to_json()` is `record --json`).
    pub report: TrialReport,
    /// Where the log went.
    pub log: PathBuf,
    /// `Some` when `stop` was set before the trial ended: the log is finished up to there and
    /// valid; the error is the CLI's (exit code 130).
    pub interrupted: Option<ApiError>,
}

/// `graspcue record`: one trial of `policy` (`P1` ... `P9`) on the scenario with `seed`
/// (default the scenario's), logged to `out` (default `<scenario>-<policy>-<seed>.mcap` in the
/// current directory). The trial stops, finishing its log, when `stop` is set.
pub fn record(
    scenario_path: &Path,
    policy: &str,
    seed: Option<u64>,
    out: Option<&Path>,
    stop: &AtomicBool,
) -> Result<Recorded, ApiError> {
    record_with(scenario_path, policy, seed, out, stop, |_| {
        Ok(RecordExtras::default())
    })
}

/// [`record`] with what a recording may add ([`RecordExtras`]: the mesh URDF, a tap on the
/// messages written), made by `extras` from the log's path once the arguments are checked and
/// before the trial starts (`graspcue record --meshes`, `--rerun-connect`).
pub fn record_with(
    scenario_path: &Path,
    policy: &str,
    seed: Option<u64>,
    out: Option<&Path>,
    stop: &AtomicBool,
    extras: impl FnOnce(&Path) -> Result<RecordExtras, ApiError>,
) -> Result<Recorded, ApiError> {
    let id: PolicyId = policy
        .parse()
        .map_err(|e: UnknownPolicy| ApiError::Usage(format!("--policy: {e}")))?;
    let scenario = Scenario::load(scenario_path).map_err(|e| ApiError::failed(&e))?;
    let policy = scenario
        .trial
        .policy(id)
        .ok_or_else(|| ApiError::Usage(format!("--policy: {id} is not available")))?;
    let seed = seed.unwrap_or(scenario.seed);
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(format!("{}-{}-{}.mcap", scenario.file.name, id, seed)));
    let extras = extras(&out)?;
    let (result, _summary) =
        record_trial_with(&scenario, scenario_path, policy, seed, &out, stop, extras)
            .map_err(|e| ApiError::failed(&e))?;
    let report = result.report(&scenario, &policy, seed, &out);
    let interrupted = matches!(result.outcome, Outcome::Interrupted).then(|| {
        ApiError::Interrupted(format!(
            "interrupted at {:.3} s sim time; {} is finished and valid",
            result.sim_secs,
            out.display()
        ))
    });
    Ok(Recorded {
        report,
        log: out,
        interrupted,
    })
}

/// `graspcue verify` of one log: the report (`passed()` false when a check failed or the log is
/// damaged); an error only when the log cannot be read at all.
pub fn verify(path: &Path) -> Result<VerifyReport, ApiError> {
    graspcue_replay::verify::verify_grasp_log(path).map_err(|e| ApiError::failed(&e))
}

/// The error `graspcue verify` ends with when some logs did not pass (exit code 3).
pub fn verification_failed(paths: &[String]) -> ApiError {
    ApiError::ChecksFailed(format!("verification failed: {}", paths.join(", ")))
}

/// `graspcue info`: what any MCAP log holds (damage is reported, not an error).
pub fn info(path: &Path) -> Result<Info, ApiError> {
    graspcue_replay::info::info(path).map_err(|e| ApiError::failed(&e))
}

/// The error for a damaged log read without `allow_damage`: the line `graspcue dump` writes to
/// standard error for it (exit code 3).
fn damaged(path: &Path, damage: &graspcue_log::mcap_read::DamageReport) -> ApiError {
    ApiError::ChecksFailed(format!("{}: damaged: {damage}", path.display()))
}

/// Reads a graspcue log (trial or grasp log) and its contents for analysis.
fn read_log(
    path: &Path,
    allow_damage: bool,
) -> Result<(graspcue_log::mcap_read::LogContents, TrialData), ApiError> {
    let log = read_file(path).map_err(|e| ApiError::failed(&e))?;
    if !allow_damage && !log.damage.is_empty() {
        return Err(damaged(path, &log.damage));
    }
    let data = TrialData::from_contents(path, &log).map_err(|e| ApiError::failed(&e))?;
    Ok((log, data))
}

/// A trial log's ticks, one row per tick: [`tables::ticks_frame`]'s columns (`trial`,
/// `t_secs`, `phase`, TCP pose, shaped cue, `H`, `f`, `alpha`, `d_e`, `d_u`, zone, target,
/// informative torques) with `log_time_nanos` after `t_secs`, then
/// [`tables::joint_states_frame`]'s slave and master joint states. A damaged log is an error
/// unless `allow_damage` (then the rows are what survived).
pub fn read_trial(path: &Path, allow_damage: bool) -> Result<DataFrame, ApiError> {
    let (log, data) = read_log(path, allow_damage)?;
    if !data.is_trial() {
        return Err(ApiError::Failed(format!(
            "{}: not a trial log (no ticks on /slave/joint_states or no policy in its metadata); read_pool reads a grasp log's pool",
            path.display()
        )));
    }
    let table = |e: graspcue_analyze::AnalyzeError| ApiError::failed(&e);
    let polars = |e: polars::prelude::PolarsError| ApiError::Failed(format!("table: {e}"));
    let mut frame = tables::ticks_frame(&[&data]).map_err(table)?;
    let mut joints = tables::joint_states_frame(&log)
        .map_err(table)?
        .into_columns();
    // `log_time_nanos` (the joint-state frame's first column) goes after `t_secs`.
    let after_time = frame
        .get_column_index("t_secs")
        .map_or(frame.width(), |i| i + 1);
    frame
        .insert_column(after_time, joints.remove(0))
        .map_err(polars)?;
    frame.hstack(&joints).map_err(polars)
}

/// A study's per-trial table ([`tables::trials_frame`], `graspcue analyze`'s `trials.csv`) of
/// the trial logs in `inputs` (directories with their sub-directories one level deep, or
/// files), and the files that could not be read, with the reason.
pub struct Study {
    pub trials: DataFrame,
    pub skipped: Vec<(PathBuf, String)>,
}

/// The per-trial table of a study, as `graspcue analyze` builds it.
pub fn read_study(inputs: &[PathBuf]) -> Result<Study, ApiError> {
    let (data, skipped) =
        graspcue_analyze::report::read_logs(inputs).map_err(|e| ApiError::failed(&e))?;
    if data.is_empty() {
        return Err(ApiError::failed(
            &graspcue_analyze::report::no_graspcue_logs(&skipped),
        ));
    }
    let trials: Vec<&TrialData> = data.iter().filter(|d| d.is_trial()).collect();
    let trials = tables::trials_frame(&trials).map_err(|e| ApiError::failed(&e))?;
    Ok(Study { trials, skipped })
}

/// A log's teleop pool ([`tables::pool_frame`]): a grasp log's ranking, or the one a trial
/// log carries. A damaged log is an error unless `allow_damage`.
pub fn read_pool(path: &Path, allow_damage: bool) -> Result<DataFrame, ApiError> {
    let (_, data) = read_log(path, allow_damage)?;
    if data.pool.is_empty() {
        return Err(ApiError::Failed(format!(
            "{}: no /grasps/ranking message",
            path.display()
        )));
    }
    tables::pool_frame(&data).map_err(|e| ApiError::failed(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn golden(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("datasets/golden")
            .join(name)
    }

    #[test]
    fn chain_text_says_each_cause_once() {
        let causes = [
            "a.mcap: open: gone (os error 2)",
            "gone (os error 2)",
            "deeper",
        ];
        assert_eq!(
            chain_text(causes.map(String::from)),
            "a.mcap: open: gone (os error 2): deeper"
        );
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        assert_eq!(error_text(&io), "gone");
    }

    #[test]
    fn exit_codes_are_the_clis() {
        let codes = [
            ApiError::Failed("x".into()),
            ApiError::Usage("x".into()),
            ApiError::ChecksFailed("x".into()),
            ApiError::Interrupted("x".into()),
        ]
        .map(|e| (e.exit_code(), e.message().to_owned()));
        assert_eq!(codes.clone().map(|c| c.0), [1, 2, 3, 130]);
        assert!(codes.iter().all(|c| c.1 == "x"));
    }

    #[test]
    fn argument_values_are_checked() {
        assert_eq!(
            joint_values("q", &[0.0; 3]).unwrap_err(),
            ApiError::Usage("q: expected 7 numbers, got 3".into())
        );
        let mut q = [0.0; 7];
        q[4] = f64::NAN;
        assert_eq!(
            joint_values("qd", &q).unwrap_err(),
            ApiError::Usage("qd: value 5 (NaN) is not finite".into())
        );
        assert_eq!(
            grasp_pose(&[0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.5]).unwrap_err(),
            ApiError::Usage("--grasp: quaternion norm is 0.707107, expected 1".into())
        );
        let p = grasp_pose(&[0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0]).unwrap();
        assert_eq!(p.translation.vector.as_slice(), &[0.1, 0.2, 0.3]);
    }

    #[test]
    fn robot_warns_outside_the_limits_and_still_computes() {
        let mut q = JointVector::zeros();
        q[3] = 0.5;
        let out = robot(&q, &JointVector::zeros(), &JointVector::zeros());
        assert_eq!(out.warnings.len(), 1);
        assert!(out.warnings[0].starts_with("q4 = 0.5 rad is outside the joint limits"));
        assert!(!out.state.within_limits);
    }

    #[test]
    fn record_rejects_an_unknown_policy_before_reading_anything() {
        let out = std::env::temp_dir().join("graspcue-api-never.mcap");
        let e = record(
            Path::new("/nonexistent/scenario.toml"),
            "P0",
            None,
            Some(&out),
            &AtomicBool::new(false),
        )
        .err()
        .unwrap();
        assert_eq!(
            e,
            ApiError::Usage("--policy: unknown policy \"P0\" (expected P1 ... P9)".into())
        );
        assert!(!out.exists());
    }

    #[test]
    fn the_trial_table_has_one_row_per_tick_with_joint_states() {
        let df = read_trial(&golden("task2-p1-seed2.mcap"), false).unwrap();
        let data = TrialData::read(&golden("task2-p1-seed2.mcap")).unwrap();
        assert_eq!(df.height(), data.ticks.len());
        let names: Vec<String> = df
            .get_column_names()
            .iter()
            .map(|n| n.to_string())
            .collect();
        assert_eq!(names[..4], ["trial", "t_secs", "log_time_nanos", "phase"]);
        assert!(names.contains(&"slave_panda_joint7_effort".to_string()));
        assert!(names.contains(&"master_panda_joint7_position".to_string()));
        // The slave's joint 1 is the FK input of the TCP columns: the same ticks.
        let q1 = df.column("slave_panda_joint1_position").unwrap();
        assert_eq!(q1.null_count(), 0);
    }

    #[test]
    fn a_grasp_log_has_a_pool_and_no_ticks() {
        let e = read_trial(&golden("task2-grasps.mcap"), false).unwrap_err();
        assert!(
            matches!(&e, ApiError::Failed(m) if m.contains("not a trial log")),
            "{e}"
        );
        let pool = read_pool(&golden("task2-grasps.mcap"), false).unwrap();
        let data = TrialData::read(&golden("task2-grasps.mcap")).unwrap();
        assert_eq!(pool.height(), data.pool.len());
        assert!(pool.height() > 5);
    }
}
