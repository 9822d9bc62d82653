//! The study's tables as polars data frames, written as CSV and Parquet (pandas and Python
//! polars read both):
//! - [`ticks_frame`]: one row per control tick of each trial;
//! - [`joint_states_frame`]: the same ticks' slave and master joint states (the Python
//!   package's `read_trial` puts it beside [`ticks_frame`]);
//! - [`pool_frame`]: one row per candidate of a log's teleop pool;
//! - [`trials_frame`]: one row per trial;
//! - [`policies_frame`]: one row per (task, policy), by a lazy group-by of the trial table,
//!   with 95 % confidence intervals (Student's t for the mean time to grasp, Wilson score for
//!   the rates).
//!
//! "Time to completion" is seed 000's reach-to-grasp time: the sim time of the `grasp` event.
//! Trials that never grasp (time-outs) count in the rates and not in the time statistics.

use crate::trial_data::{tick_joint_states, Phase, TrialData};
use crate::AnalyzeError;
use graspcue_log::mcap_read::LogContents;
use graspcue_log::msgs::{GraspCandidate, JointState};
use graspcue_log::topics;
use polars::prelude::*;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::collections::BTreeMap;
use std::path::Path;

/// The file name of a trial's log (its id in every table).
pub fn trial_id(t: &TrialData) -> String {
    t.path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn class_name(c: u8) -> &'static str {
    match c {
        GraspCandidate::CLASS_DESIRED => "desired",
        GraspCandidate::CLASS_UNDESIRED => "undesired",
        _ => "unknown",
    }
}

/// One row per tick of every trial log: time, phase, TCP pose, shaped cue (force, torque,
/// magnitude), `H`, `f`, `alpha`, `d_e`, `d_u`, zone, target, informative torques.
/// Cue columns are null outside the reach; `H` is null unless the policy updates it per tick.
pub fn ticks_frame(trials: &[&TrialData]) -> Result<DataFrame, AnalyzeError> {
    let n: usize = trials.iter().map(|t| t.ticks.len()).sum();
    let mut trial = Vec::with_capacity(n);
    let mut time = Vec::with_capacity(n);
    let mut phase = Vec::with_capacity(n);
    let mut pos: [Vec<f64>; 3] = Default::default();
    let mut quat: [Vec<f64>; 4] = Default::default();
    let mut force: [Vec<Option<f64>>; 3] = Default::default();
    let mut torque: [Vec<Option<f64>>; 3] = Default::default();
    let mut force_norm = Vec::with_capacity(n);
    let mut h = Vec::with_capacity(n);
    let mut f = Vec::with_capacity(n);
    let mut alpha = Vec::with_capacity(n);
    let mut d_e = Vec::with_capacity(n);
    let mut d_u = Vec::with_capacity(n);
    let mut zone = Vec::with_capacity(n);
    let mut target = Vec::with_capacity(n);
    let mut tau: [Vec<Option<f64>>; 7] = Default::default();
    for t in trials {
        let id = trial_id(t);
        for r in &t.ticks {
            trial.push(id.clone());
            time.push(r.t_secs);
            phase.push(r.phase.as_str());
            for k in 0..3 {
                pos[k].push(r.tcp_position_m[k]);
            }
            for k in 0..4 {
                quat[k].push(r.tcp_quat_xyzw[k]);
            }
            let c = r.cue.as_ref();
            for k in 0..3 {
                force[k].push(c.map(|c| c.force_n[k]));
                torque[k].push(c.map(|c| c.torque_nm[k]));
            }
            force_norm.push(c.map(|c| c.force_norm_n()));
            h.push(r.cost_h);
            f.push(c.map(|c| c.f));
            alpha.push(c.map(|c| c.alpha));
            d_e.push(c.map(|c| c.d_e_m));
            d_u.push(c.map(|c| c.d_u_m));
            zone.push(c.map(|c| c.zone as u32));
            target.push(c.map(|c| c.target_grasp));
            for k in 0..7 {
                tau[k].push(c.map(|c| c.informative_torques_nm[k]));
            }
        }
    }
    let mut cols = vec![
        Column::new("trial".into(), trial),
        Column::new("t_secs".into(), time),
        Column::new("phase".into(), phase),
    ];
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        cols.push(Column::new(
            format!("tcp_{a}_m").into(),
            std::mem::take(&mut pos[k]),
        ));
    }
    for (k, a) in ["qx", "qy", "qz", "qw"].iter().enumerate() {
        cols.push(Column::new(
            format!("tcp_{a}").into(),
            std::mem::take(&mut quat[k]),
        ));
    }
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        cols.push(Column::new(
            format!("cue_f{a}_n").into(),
            std::mem::take(&mut force[k]),
        ));
    }
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        cols.push(Column::new(
            format!("cue_t{a}_nm").into(),
            std::mem::take(&mut torque[k]),
        ));
    }
    cols.extend([
        Column::new("cue_force_n".into(), force_norm),
        Column::new("cost_h".into(), h),
        Column::new("f".into(), f),
        Column::new("alpha".into(), alpha),
        Column::new("d_e_m".into(), d_e),
        Column::new("d_u_m".into(), d_u),
        Column::new("zone".into(), zone),
        Column::new("target_grasp".into(), target),
    ]);
    for (k, v) in tau.iter_mut().enumerate() {
        cols.push(Column::new(
            format!("informative_torque_{}_nm", k + 1).into(),
            std::mem::take(v),
        ));
    }
    DataFrame::new(n, cols).map_err(AnalyzeError::from)
}

/// The joint states of one log's ticks, one row per row of [`ticks_frame`] for that log (the
/// ticks of [`tick_joint_states`]): `log_time_nanos`, then per joint of the slave's
/// `/slave/joint_states` `slave_<joint>_position`, `_velocity`, `_effort`, then per joint of
/// the master's `/master/joint_states` `master_<joint>_...` (a joint name's own `master_`
/// prefix dropped: `master_panda_joint1_position`, `master_device_x_position`). Joints are
/// those of the first message of each topic, matched by name in the others. Master values are
/// those logged at the tick's log time and null where there is none (the master is not logged
/// after the grasp, nor at all without a master); a value a message does not carry is null.
pub fn joint_states_frame(log: &LogContents) -> Result<DataFrame, AnalyzeError> {
    let ticks = tick_joint_states(log);
    let master: BTreeMap<u64, JointState> = log
        .typed(&topics::MASTER_JOINT_STATES)
        .into_iter()
        .filter_map(|(t, m)| m.ok().map(|m| (t, m)))
        .collect();
    let n = ticks.len();
    let mut cols = vec![Column::new(
        "log_time_nanos".into(),
        ticks.iter().map(|(t, _)| *t).collect::<Vec<u64>>(),
    )];
    let slave: Vec<Option<&JointState>> = ticks.iter().map(|(_, js)| Some(js)).collect();
    joint_columns(&mut cols, "slave", &slave);
    let master: Vec<Option<&JointState>> = ticks.iter().map(|(t, _)| master.get(t)).collect();
    joint_columns(&mut cols, "master", &master);
    DataFrame::new(n, cols).map_err(AnalyzeError::from)
}

/// `<prefix>_<joint>_{position,velocity,effort}` for each joint of the first message present.
fn joint_columns(cols: &mut Vec<Column>, prefix: &str, rows: &[Option<&JointState>]) {
    let Some(first) = rows.iter().flatten().next() else {
        return;
    };
    for (j, name) in first.name.iter().enumerate() {
        let short = name.strip_prefix("master_").unwrap_or(name);
        for (field, label) in ["position", "velocity", "effort"].iter().enumerate() {
            let values: Vec<Option<f64>> = rows
                .iter()
                .map(|js| js.and_then(|js| joint_value(js, j, name, field)))
                .collect();
            cols.push(Column::new(
                format!("{prefix}_{short}_{label}").into(),
                values,
            ));
        }
    }
}

/// Field `field` (0 position, 1 velocity, 2 effort) of joint `name`, expected at index `j`.
fn joint_value(js: &JointState, j: usize, name: &str, field: usize) -> Option<f64> {
    let k = if js.name.get(j).is_some_and(|n| n == name) {
        j
    } else {
        js.name.iter().position(|n| n == name)?
    };
    let values = match field {
        0 => &js.position,
        1 => &js.velocity,
        _ => &js.effort,
    };
    values.get(k).copied()
}

/// One row per candidate of a log's teleop pool (its first `/grasps/ranking`), in rank order:
/// `index`, `object`, `part`, `R` (`score_r`), `R'` (`score_r_prime`), `H` (`cost_h`), `class`
/// (`desired`, `undesired`, `unknown`), `collides`, `reachable`, `selected`, the grasp
/// position in the base frame (`base_x_m`, `base_y_m`, `base_z_m`), the grasp in the object's
/// CoM frame `^c x_g` (`object_x_m`, `object_y_m`, `object_z_m`, `object_qx` ... `object_qw`:
/// what `graspcue cost --grasp` takes) and the gripper opening (`opening_m`).
pub fn pool_frame(t: &TrialData) -> Result<DataFrame, AnalyzeError> {
    let p = &t.pool;
    let base = |k: usize| -> Vec<f64> { p.iter().map(|c| c.position_m[k]).collect() };
    let object = |k: usize| -> Vec<f64> { p.iter().map(|c| c.pose_object[k]).collect() };
    DataFrame::new(
        p.len(),
        vec![
            Column::new(
                "index".into(),
                p.iter().map(|c| c.index as u32).collect::<Vec<u32>>(),
            ),
            Column::new(
                "object".into(),
                p.iter().map(|c| c.object.as_str()).collect::<Vec<&str>>(),
            ),
            Column::new(
                "part".into(),
                p.iter().map(|c| c.part.as_str()).collect::<Vec<&str>>(),
            ),
            Column::new(
                "score_r".into(),
                p.iter().map(|c| c.score_r).collect::<Vec<f64>>(),
            ),
            Column::new(
                "score_r_prime".into(),
                p.iter().map(|c| c.score_r_prime).collect::<Vec<f64>>(),
            ),
            Column::new(
                "cost_h".into(),
                p.iter().map(|c| c.cost_h).collect::<Vec<f64>>(),
            ),
            Column::new(
                "class".into(),
                p.iter().map(|c| class_name(c.class)).collect::<Vec<&str>>(),
            ),
            Column::new(
                "collides".into(),
                p.iter().map(|c| c.collides).collect::<Vec<bool>>(),
            ),
            Column::new(
                "reachable".into(),
                p.iter().map(|c| c.reachable).collect::<Vec<bool>>(),
            ),
            Column::new(
                "selected".into(),
                p.iter().map(|c| c.selected).collect::<Vec<bool>>(),
            ),
            Column::new("base_x_m".into(), base(0)),
            Column::new("base_y_m".into(), base(1)),
            Column::new("base_z_m".into(), base(2)),
            Column::new("object_x_m".into(), object(0)),
            Column::new("object_y_m".into(), object(1)),
            Column::new("object_z_m".into(), object(2)),
            Column::new("object_qx".into(), object(3)),
            Column::new("object_qy".into(), object(4)),
            Column::new("object_qz".into(), object(5)),
            Column::new("object_qw".into(), object(6)),
            Column::new(
                "opening_m".into(),
                p.iter().map(|c| c.opening_m).collect::<Vec<f64>>(),
            ),
        ],
    )
    .map_err(AnalyzeError::from)
}

/// One row per trial log.
pub fn trials_frame(trials: &[&TrialData]) -> Result<DataFrame, AnalyzeError> {
    let mut c = TrialColumns::default();
    for t in trials {
        c.push(t);
    }
    c.frame()
}

#[derive(Default)]
struct TrialColumns {
    trial: Vec<String>,
    task: Vec<String>,
    policy: Vec<String>,
    seed: Vec<u64>,
    master: Vec<String>,
    outcome: Vec<String>,
    success: Vec<bool>,
    time_to_grasp: Vec<Option<f64>>,
    grasp_index: Vec<Option<u32>>,
    grasp_part: Vec<Option<String>>,
    grasp_h: Vec<Option<f64>>,
    grasp_class: Vec<Option<&'static str>>,
    desired: Vec<Option<bool>>,
    collision: Vec<bool>,
    collision_detail: Vec<Option<String>>,
    collision_time: Vec<Option<f64>>,
    retargets: Vec<u32>,
    hand_path: Vec<f64>,
    mean_force: Vec<Option<f64>>,
    peak_force: Vec<Option<f64>>,
    mean_abs_tau: Vec<Option<f64>>,
    agreement: Vec<Option<f64>>,
    reach_secs: Vec<f64>,
    cost_rate: Vec<Option<f64>>,
    lost: Vec<u64>,
}

impl TrialColumns {
    fn push(&mut self, t: &TrialData) {
        let outcome = t.outcome().unwrap_or("unfinished").to_string();
        self.success.push(outcome == "success");
        self.outcome.push(outcome);
        self.trial.push(trial_id(t));
        self.task.push(t.scenario.clone());
        self.policy.push(t.policy.clone());
        self.seed.push(t.seed);
        self.master.push(t.master.clone());
        let grasp = t.grasp();
        self.time_to_grasp.push(grasp.map(|g| g.0));
        self.grasp_index.push(grasp.map(|g| g.1 as u32));
        self.grasp_part.push(t.grasp_part.clone());
        let h = grasp.and_then(|(_, i)| {
            t.pool
                .iter()
                .find(|c| c.index == i)
                .map(|c| c.cost_h)
                .or(t.grasp_cost_h)
        });
        self.grasp_h.push(h);
        let class = t.grasp_class();
        self.grasp_class.push(class.map(class_name));
        self.desired
            .push(class.map(|c| c == GraspCandidate::CLASS_DESIRED));
        let col = t.collision();
        self.collision.push(col.is_some());
        self.collision_detail.push(col.map(|c| c.1.to_string()));
        self.collision_time.push(col.map(|c| c.0));
        self.retargets.push(t.retargets() as u32);
        self.hand_path.push(t.hand_path_m());
        let forces: Vec<f64> = t.reach_ticks().map(|(_, c)| c.force_norm_n()).collect();
        let n = forces.len();
        self.mean_force
            .push((n > 0).then(|| forces.iter().sum::<f64>() / n as f64));
        self.peak_force
            .push((n > 0).then(|| forces.iter().fold(0.0f64, |a, b| a.max(*b))));
        self.mean_abs_tau.push((n > 0).then(|| {
            t.reach_ticks()
                .map(|(_, c)| c.torque_abs_sum_nm() / 7.0)
                .sum::<f64>()
                / n as f64
        }));
        self.agreement.push(t.cue_velocity_agreement());
        let reach: Vec<f64> = t
            .ticks
            .iter()
            .filter(|r| {
                r.cue.is_some() && matches!(r.phase, Phase::Reach | Phase::Approach | Phase::Start)
            })
            .map(|r| r.t_secs)
            .collect();
        let reach_secs = match (reach.first(), reach.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        self.reach_secs.push(reach_secs);
        self.cost_rate.push(
            (t.cost_updates_in_reach > 0 && reach_secs > 0.0)
                .then(|| t.cost_updates_in_reach as f64 / reach_secs),
        );
        self.lost.push(t.messages_lost);
    }

    fn frame(self) -> Result<DataFrame, AnalyzeError> {
        let n = self.trial.len();
        DataFrame::new(
            n,
            vec![
                Column::new("trial".into(), self.trial),
                Column::new("task".into(), self.task),
                Column::new("policy".into(), self.policy),
                Column::new("seed".into(), self.seed),
                Column::new("master".into(), self.master),
                Column::new("outcome".into(), self.outcome),
                Column::new("success".into(), self.success),
                Column::new("time_to_grasp_secs".into(), self.time_to_grasp),
                Column::new("grasp_index".into(), self.grasp_index),
                Column::new("grasp_part".into(), self.grasp_part),
                Column::new("grasp_h".into(), self.grasp_h),
                Column::new("grasp_class".into(), self.grasp_class),
                Column::new("desired".into(), self.desired),
                Column::new("collision".into(), self.collision),
                Column::new("collision_detail".into(), self.collision_detail),
                Column::new("collision_time_secs".into(), self.collision_time),
                Column::new("retargets".into(), self.retargets),
                Column::new("hand_path_m".into(), self.hand_path),
                Column::new("mean_cue_force_n".into(), self.mean_force),
                Column::new("peak_cue_force_n".into(), self.peak_force),
                Column::new("mean_abs_informative_torque_nm".into(), self.mean_abs_tau),
                Column::new("cue_velocity_agreement".into(), self.agreement),
                Column::new("reach_secs".into(), self.reach_secs),
                Column::new("cost_update_rate_hz".into(), self.cost_rate),
                Column::new("messages_lost".into(), self.lost),
            ],
        )
        .map_err(AnalyzeError::from)
    }
}

/// Two-sided 95 % Student-t half-width of a mean: `t_{0.975, n-1} · sd / √n`.
pub fn t_half_width(sd: f64, n: usize) -> Option<f64> {
    if n < 2 || !sd.is_finite() {
        return None;
    }
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .ok()?
        .inverse_cdf(0.975);
    Some(t * sd / (n as f64).sqrt())
}

/// Wilson score 95 % interval of a proportion `k / n`.
pub fn wilson(k: f64, n: f64) -> Option<(f64, f64)> {
    if n <= 0.0 {
        return None;
    }
    let z = 1.959_963_984_540_054_f64;
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// One row per (task, policy), sorted: n, grasps, mean / sd / 95 % CI of the time to grasp,
/// success, collision and desired-grasp rates with Wilson 95 % intervals, mean hand path,
/// mean cue force, mean |informative torque|, mean cue–velocity agreement.
pub fn policies_frame(trials: &DataFrame) -> Result<DataFrame, AnalyzeError> {
    let f64c = |name: &str| col(name).cast(DataType::Float64);
    let g = trials
        .clone()
        .lazy()
        .group_by([col("task"), col("policy")])
        .agg([
            len().cast(DataType::UInt32).alias("n"),
            col("time_to_grasp_secs")
                .count()
                .cast(DataType::UInt32)
                .alias("n_grasped"),
            col("time_to_grasp_secs").mean().alias("time_mean_secs"),
            col("time_to_grasp_secs").std(1).alias("time_sd_secs"),
            f64c("success").sum().alias("successes"),
            f64c("collision").sum().alias("collisions"),
            f64c("desired").sum().alias("desired_grasps"),
            col("hand_path_m").mean().alias("hand_path_mean_m"),
            col("mean_cue_force_n").mean().alias("cue_force_mean_n"),
            col("mean_abs_informative_torque_nm")
                .mean()
                .alias("informative_torque_mean_nm"),
            col("cue_velocity_agreement")
                .mean()
                .alias("cue_velocity_agreement"),
        ])
        .sort(["task", "policy"], SortMultipleOptions::default())
        .collect()?;
    // The intervals, from the group's counts.
    let get_u = |name: &str| -> Result<Vec<u32>, AnalyzeError> {
        Ok(g.column(name)?
            .u32()?
            .iter()
            .map(|v| v.unwrap_or(0))
            .collect())
    };
    let get_f = |name: &str| -> Result<Vec<Option<f64>>, AnalyzeError> {
        Ok(g.column(name)?.f64()?.iter().collect())
    };
    let n = get_u("n")?;
    let n_grasped = get_u("n_grasped")?;
    let mean = get_f("time_mean_secs")?;
    let sd = get_f("time_sd_secs")?;
    let mut time_lo = Vec::new();
    let mut time_hi = Vec::new();
    for i in 0..n.len() {
        let hw = sd[i].and_then(|s| t_half_width(s, n_grasped[i] as usize));
        time_lo.push(mean[i].zip(hw).map(|(m, h)| m - h));
        time_hi.push(mean[i].zip(hw).map(|(m, h)| m + h));
    }
    let mut out = g.clone();
    out.with_column(Column::new("time_ci95_lo_secs".into(), time_lo))?;
    out.with_column(Column::new("time_ci95_hi_secs".into(), time_hi))?;
    for (count, denom_grasped, name) in [
        ("successes", false, "success"),
        ("collisions", false, "collision"),
        ("desired_grasps", true, "desired"),
    ] {
        let k = get_f(count)?;
        let (mut rate, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n.len() {
            let d = if denom_grasped { n_grasped[i] } else { n[i] } as f64;
            let ki = k[i].unwrap_or(0.0);
            rate.push((d > 0.0).then(|| ki / d));
            let w = wilson(ki, d);
            lo.push(w.map(|w| w.0));
            hi.push(w.map(|w| w.1));
        }
        out.with_column(Column::new(format!("{name}_rate").into(), rate))?;
        out.with_column(Column::new(format!("{name}_ci95_lo").into(), lo))?;
        out.with_column(Column::new(format!("{name}_ci95_hi").into(), hi))?;
    }
    Ok(out)
}

/// Write a frame as `<stem>.csv` and `<stem>.parquet` in `dir`.
pub fn write_both(df: &mut DataFrame, dir: &Path, stem: &str) -> Result<(), AnalyzeError> {
    write_csv(df, &dir.join(format!("{stem}.csv")))?;
    write_parquet(df, &dir.join(format!("{stem}.parquet")))
}

/// Write a frame as CSV.
pub fn write_csv(df: &mut DataFrame, path: &Path) -> Result<(), AnalyzeError> {
    let file = std::fs::File::create(path).map_err(|e| AnalyzeError::io(path, e))?;
    CsvWriter::new(std::io::BufWriter::new(file))
        .include_header(true)
        .finish(df)
        .map_err(|source| AnalyzeError::TableFile {
            path: path.to_path_buf(),
            source: Box::new(source),
        })
}

/// Write a frame as Parquet (zstd).
pub fn write_parquet(df: &mut DataFrame, path: &Path) -> Result<(), AnalyzeError> {
    let file = std::fs::File::create(path).map_err(|e| AnalyzeError::io(path, e))?;
    ParquetWriter::new(std::io::BufWriter::new(file))
        .finish(df)
        .map(|_| ())
        .map_err(|source| AnalyzeError::TableFile {
            path: path.to_path_buf(),
            source: Box::new(source),
        })
}

/// One row of [`policies_frame`], as Rust values (for the figures, the claims and the report).
#[derive(Clone, Debug, PartialEq)]
pub struct GroupRow {
    pub task: String,
    pub policy: String,
    pub n: usize,
    pub n_grasped: usize,
    pub time_mean_secs: Option<f64>,
    pub time_sd_secs: Option<f64>,
    pub time_ci95_secs: Option<(f64, f64)>,
    pub successes: usize,
    pub success_rate: Option<f64>,
    pub success_ci95: Option<(f64, f64)>,
    pub collisions: usize,
    pub collision_rate: Option<f64>,
    pub collision_ci95: Option<(f64, f64)>,
    pub desired_grasps: usize,
    pub desired_rate: Option<f64>,
    pub desired_ci95: Option<(f64, f64)>,
    pub hand_path_mean_m: Option<f64>,
    pub cue_force_mean_n: Option<f64>,
    pub informative_torque_mean_nm: Option<f64>,
    pub cue_velocity_agreement: Option<f64>,
}

/// The rows of a [`policies_frame`], in its (sorted) order.
pub fn group_rows(df: &DataFrame) -> Result<Vec<GroupRow>, AnalyzeError> {
    let s = |name: &str| -> Result<Vec<String>, AnalyzeError> {
        Ok(df
            .column(name)?
            .str()?
            .iter()
            .map(|v| v.unwrap_or_default().to_string())
            .collect())
    };
    let u = |name: &str| -> Result<Vec<usize>, AnalyzeError> {
        Ok(df
            .column(name)?
            .cast(&DataType::Float64)?
            .f64()?
            .iter()
            .map(|v| v.unwrap_or(0.0).round() as usize)
            .collect())
    };
    let f = |name: &str| -> Result<Vec<Option<f64>>, AnalyzeError> {
        Ok(df
            .column(name)?
            .f64()?
            .iter()
            .map(|v| v.filter(|x| x.is_finite()))
            .collect())
    };
    let pair = |a: &[Option<f64>], b: &[Option<f64>], i: usize| a[i].zip(b[i]);
    let (task, policy) = (s("task")?, s("policy")?);
    let (n, n_grasped) = (u("n")?, u("n_grasped")?);
    let (succ, coll, des) = (u("successes")?, u("collisions")?, u("desired_grasps")?);
    let (tm, tsd, tlo, thi) = (
        f("time_mean_secs")?,
        f("time_sd_secs")?,
        f("time_ci95_lo_secs")?,
        f("time_ci95_hi_secs")?,
    );
    let (sr, slo, shi) = (
        f("success_rate")?,
        f("success_ci95_lo")?,
        f("success_ci95_hi")?,
    );
    let (cr, clo, chi) = (
        f("collision_rate")?,
        f("collision_ci95_lo")?,
        f("collision_ci95_hi")?,
    );
    let (dr, dlo, dhi) = (
        f("desired_rate")?,
        f("desired_ci95_lo")?,
        f("desired_ci95_hi")?,
    );
    let (hp, cf, it, ag) = (
        f("hand_path_mean_m")?,
        f("cue_force_mean_n")?,
        f("informative_torque_mean_nm")?,
        f("cue_velocity_agreement")?,
    );
    Ok((0..task.len())
        .map(|i| GroupRow {
            task: task[i].clone(),
            policy: policy[i].clone(),
            n: n[i],
            n_grasped: n_grasped[i],
            time_mean_secs: tm[i],
            time_sd_secs: tsd[i],
            time_ci95_secs: pair(&tlo, &thi, i),
            successes: succ[i],
            success_rate: sr[i],
            success_ci95: pair(&slo, &shi, i),
            collisions: coll[i],
            collision_rate: cr[i],
            collision_ci95: pair(&clo, &chi, i),
            desired_grasps: des[i],
            desired_rate: dr[i],
            desired_ci95: pair(&dlo, &dhi, i),
            hand_path_mean_m: hp[i],
            cue_force_mean_n: cf[i],
            informative_torque_mean_nm: it[i],
            cue_velocity_agreement: ag[i],
        })
        .collect())
}
