//! `verify`: recompute what a log claims from the log's own inputs, with `graspcue-model`.
//!
//! For a grasp log (`graspcue grasps --out`), the inputs are the scenario text and the seed in
//! the log's metadata. Each check reports how many values it compared, the largest error and
//! the first mismatch:
//! - `decode`: every message decodes with its schema;
//! - `robot_description`: the URDF equals the one this model generates (with franka_description's
//!   mesh visuals under the prefix in the run metadata `urdf_meshes`, when a recording asked for them);
//! - `robot_tf`: the link transforms on `/tf` equal forward kinematics of the joint states
//!   logged at the same time (a trial log: slave frames, and the Panda master's under
//!   `master/`), or of the scenario's start configuration (a grasp log);
//!
//! The grasp plan is run again ([`graspcue_scenario::plan::plan_grasps`], the recorder's own
//! function, from the logged scenario text and seed), and the log is compared with it:
//! - `camera_cloud`: the cloud equals the fresh capture (float32 storage);
//! - `locomo_pool`: LoCoMo's pool (seed 001 §II.B–C): its size and the raw hypothesis count,
//!   membership and order (candidate `i` of the log is candidate `i` of the plan, on the same
//!   object), and every candidate's base, pre-grasp and object poses, both contacts and
//!   normals, opening, both contact moments `C_i` (eq. (10)) and `R` (eq. (11));
//! - `pose_base`: within the log, every candidate's base pose equals `^r x_c · ^c x_g` of its
//!   object pose;
//! - `cost_h`, `reachable`, `collides`: every candidate's post-grasp cost `H` (seed 000 eqs.
//!   (1)–(4) offline), reachability and ground-truth collision, as the plan evaluated them;
//! - `class`: the median-H classes of seed 000 §II.C (unreachable paths count as infinite
//!   cost);
//! - `score_r_prime`: seed 001 eq. (13) from the start TCP pose, and the selected flag;
//! - `cost_grasp` (a trial log): the grasp as made, logged on `/cost` when the fingers closed
//!   (`H` and both gradients), against
//!   [`Scenario::evaluate_grasp_made`](graspcue_scenario::Scenario::evaluate_grasp_made) of the
//!   slave state logged at that time.
//!
//! The log is streamed ([`LogReader`]): the header topics (URDF, cloud, ranking; the first
//! chunks) are read first, then every message once, in log-time order, a log time at a time
//! (the joint states, `/tf`, `/cue` and `/cost` of one tick), so memory does not grow with the
//! length of the log.

use crate::ReplayError;
use graspcue_log::grasp_report::robot_transforms;
use graspcue_log::mcap_read::{LogIndex, LogReader, MessageRef};
use graspcue_log::msgs::{
    Cost, Cue, Decoded, GraspCandidate as CandidateMsg, GraspRanking, JointState, PointCloud2,
    Pose, RosMessage, StringMsg, TFMessage,
};
use graspcue_log::run_meta::LogMeta;
use graspcue_log::topics;
use graspcue_log::trial_log::{MASTER_FRAME_PREFIX, OBJECT_FRAME_PREFIX, TARGET_FRAME};
use graspcue_model::evaluate::{CandidateEvaluation, GraspClass};
use graspcue_model::panda::{Data, JointVector, Model};
use graspcue_model::teleop::cue::PlannedGrasp;
use graspcue_scenario::plan::{plan_grasps, GraspPlan};
use graspcue_scenario::Scenario;
use nalgebra::{Isometry3, Vector6};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// One verification check.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub name: &'static str,
    /// Values compared.
    pub count: usize,
    /// Largest absolute error (0 for exact checks).
    pub max_error: f64,
    /// Tolerance the error is held to.
    pub tolerance: f64,
    /// The first value out of tolerance, described.
    pub first_mismatch: Option<String>,
}

impl Check {
    pub(crate) fn new(name: &'static str, tolerance: f64) -> Check {
        Check {
            name,
            count: 0,
            max_error: 0.0,
            tolerance,
            first_mismatch: None,
        }
    }

    pub(crate) fn compare(&mut self, error: f64, what: impl FnOnce() -> String) {
        self.count += 1;
        let error = if error.is_nan() { f64::INFINITY } else { error };
        self.max_error = self.max_error.max(error);
        if error > self.tolerance && self.first_mismatch.is_none() {
            self.first_mismatch = Some(what());
        }
    }

    pub fn passed(&self) -> bool {
        self.first_mismatch.is_none()
    }
}

/// The result of verifying one log.
#[derive(Clone, Debug)]
pub struct VerifyReport {
    pub path: PathBuf,
    /// The reader's damage report, empty for an intact file.
    pub damage: String,
    pub checks: Vec<Check>,
    /// What could not be checked and why, and facts worth knowing (message rates).
    pub notes: Vec<String>,
}

impl VerifyReport {
    pub fn passed(&self) -> bool {
        self.damage.is_empty() && self.checks.iter().all(Check::passed)
    }

    /// The report as JSON: `path`, `passed`, `damage`, `notes`, and per check `name`, `count`,
    /// `max_error` (the check's own measure: absolute for frames and clouds, relative with a
    /// floor of 1 for costs and cues), `tolerance`, `passed`, `first_mismatch`.
    pub fn to_json(&self) -> serde_json::Value {
        let num = |x: f64| {
            if x.is_finite() {
                serde_json::json!(x)
            } else {
                serde_json::json!(x.to_string())
            }
        };
        serde_json::json!({
            "path": self.path.display().to_string(),
            "passed": self.passed(),
            "damage": if self.damage.is_empty() { serde_json::Value::Null } else { self.damage.clone().into() },
            "notes": self.notes,
            "checks": self.checks.iter().map(|c| serde_json::json!({
                "name": c.name,
                "count": c.count,
                "max_error": num(c.max_error),
                "tolerance": c.tolerance,
                "passed": c.passed(),
                "first_mismatch": c.first_mismatch,
            })).collect::<Vec<_>>(),
        })
    }

    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "verify {}: {}",
            self.path.display(),
            if self.passed() { "ok" } else { "FAILED" }
        );
        if !self.damage.is_empty() {
            let _ = writeln!(s, "  damage: {}", self.damage);
        }
        for n in &self.notes {
            let _ = writeln!(s, "  note: {n}");
        }
        for c in &self.checks {
            let _ = writeln!(
                s,
                "  {:<18} {:>6} values  max error {:.3e} (tolerance {:.1e})  {}",
                c.name,
                c.count,
                c.max_error,
                c.tolerance,
                c.first_mismatch
                    .as_deref()
                    .map(|m| format!("FIRST MISMATCH: {m}"))
                    .unwrap_or_else(|| "ok".into())
            );
        }
        s
    }
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm() + a.rotation.angle_to(&b.rotation)
}

fn scenario_of(path: &Path, meta: &LogMeta) -> Result<(Scenario, u64), ReplayError> {
    let missing = |what: &str| ReplayError::Missing {
        path: path.to_path_buf(),
        what: what.into(),
    };
    let sc = meta
        .scenario
        .as_ref()
        .ok_or_else(|| missing("metadata record \"scenario\""))?;
    let text = sc.text.as_ref().ok_or_else(|| missing("scenario text"))?;
    let scenario = Scenario::from_text(&path.join(sc.file_name()), text)?;
    let seed = meta
        .run
        .as_ref()
        .and_then(|r| r.seed)
        .ok_or_else(|| missing("metadata graspcue.seed"))?;
    Ok((scenario, seed))
}

/// A message decoded as `M`: the schema decode already done when it gave an `M` (our logs), else
/// a decode as `M` whatever the schema says (what reading a topic as `M` does).
fn typed<M: RosMessage>(
    index: &LogIndex,
    m: &MessageRef<'_>,
    decoded: &mut Option<Decoded>,
    pick: fn(Decoded) -> Result<M, Decoded>,
) -> graspcue_log::Result<M> {
    if let Some(d) = decoded.take() {
        match pick(d) {
            Ok(v) => return Ok(v),
            Err(d) => *decoded = Some(d),
        }
    }
    index.decode_as::<M>(m)
}

/// The messages of one log time the tick checks need.
#[derive(Default)]
struct Tick {
    time: u64,
    slave: Option<JointState>,
    master: Option<JointState>,
    tf: Vec<TFMessage>,
    cues: Vec<Cue>,
    online: Option<Cost>,
}

/// Verify a grasp log.
pub fn verify_grasp_log(path: &Path) -> Result<VerifyReport, ReplayError> {
    let mut reader = LogReader::open(path)?;
    let index = reader.index().clone();
    let damage = if index.damage.is_empty() {
        String::new()
    } else {
        index.damage.to_string()
    };
    let meta = index.log_meta();
    if meta.is_empty() {
        // Another recorder's log: check what can be checked without a scenario.
        let log = reader.into_contents()?;
        return Ok(crate::foreign::verify_foreign(path, &log, damage));
    }
    let (scenario, seed) = scenario_of(path, &meta).map_err(|e| match (&e, damage.is_empty()) {
        (ReplayError::Missing { path, what }, false) => ReplayError::Missing {
            path: path.clone(),
            what: format!("{what} (the file is damaged: {damage})"),
        },
        _ => e,
    })?;
    let model = Model::panda_with_hand();

    // The header topics first: the URDF, the cloud and the pool (the guidance of the cues).
    // A message that does not decode ends verify with an error; the first such error in the
    // order of the checks is the one reported.
    let mut urdf = Check::new("robot_description", 0.0);
    let mut cloud_check = Check::new("camera_cloud", 1e-6);
    let mut pose_base = Check::new("pose_base", 1e-9);
    let mut cost_h = Check::new("cost_h", 1e-9);
    let mut collides = Check::new("collides", 0.0);
    let mut reachable = Check::new("reachable", 0.0);
    let mut class = Check::new("class", 0.0);
    let mut reranked = Check::new("score_r_prime", 1e-12);
    let mut urdf_err: Option<ReplayError> = None;
    let mut cloud_err: Option<ReplayError> = None;
    let mut ranking_err: Option<ReplayError> = None;
    let mut locomo = Check::new("locomo_pool", 1e-9);
    // The plan the recorder ran, run again from the logged scenario and seed: the cloud,
    // LoCoMo's pool, every candidate's evaluation, the classes and the re-ranking.
    let fresh = plan_grasps(&scenario, seed);
    // Each pool candidate's evaluation, by pool index (none when the plan failed).
    let evaluations: &[Option<CandidateEvaluation>] = match &fresh {
        Ok(plan) => &plan.evaluations,
        Err(_) => &[],
    };
    let mut planned: Option<Vec<PlannedGrasp>> = None;
    // The primitive URDF, or the one with mesh visuals a recording asked for (run metadata
    // `urdf_meshes`, the meshes' URI prefix).
    let expected_urdf = match meta.run.as_ref().and_then(|r| r.urdf_meshes.as_deref()) {
        Some(prefix) => graspcue_log::urdf::panda_urdf_with_meshes(&model, prefix),
        None => graspcue_log::urdf::panda_urdf(&model),
    };
    {
        let (urdf_t, cloud_t, ranking_t) = (
            topics::ROBOT_DESCRIPTION,
            topics::CAMERA_POINTS,
            topics::GRASP_RANKING,
        );
        let header_topics = [urdf_t.name(), cloud_t.name(), ranking_t.name()];
        let mut stream = reader.messages_on(&header_topics);
        while let Some(m) = stream.next_message() {
            let m = m?;
            let topic = index.topic(m.channel_id);
            if topic == topics::ROBOT_DESCRIPTION.name() {
                if urdf_err.is_some() {
                    continue;
                }
                match index.decode_as::<StringMsg>(&m) {
                    Ok(m) => {
                        let same = m.data == expected_urdf;
                        urdf.compare(if same { 0.0 } else { 1.0 }, || {
                            "the URDF differs from this model's".into()
                        });
                    }
                    Err(e) => urdf_err = Some(e.into()),
                }
            } else if topic == topics::CAMERA_POINTS.name() {
                let Ok(GraspPlan { cloud: fresh, .. }) = &fresh else {
                    continue;
                };
                if cloud_err.is_some() {
                    continue;
                }
                let (pts, nrm) = match index
                    .decode_as::<PointCloud2>(&m)
                    .and_then(|m| m.points_normals())
                {
                    Ok(x) => x,
                    Err(e) => {
                        cloud_err = Some(e.into());
                        continue;
                    }
                };
                if pts.len() != fresh.points.len() {
                    cloud_check.compare(f64::INFINITY, || {
                        format!(
                            "{} points logged, {} recomputed",
                            pts.len(),
                            fresh.points.len()
                        )
                    });
                    continue;
                }
                for (i, (p, n)) in pts.iter().zip(&nrm).enumerate() {
                    let q = &fresh.points[i];
                    let k = &fresh.normals[i];
                    let err = (0..3)
                        .map(|a| (p[a] as f64 - q[a]).abs().max((n[a] as f64 - k[a]).abs()))
                        .fold(0.0, f64::max);
                    cloud_check.compare(err, || format!("point {i}"));
                }
            } else if topic == topics::GRASP_RANKING.name() {
                if ranking_err.is_some() {
                    continue;
                }
                let m = match index.decode_as::<GraspRanking>(&m) {
                    Ok(m) => m,
                    Err(e) => {
                        ranking_err = Some(e.into());
                        continue;
                    }
                };
                let Ok(plan) = &fresh else { continue };
                check_ranking(
                    &scenario,
                    plan,
                    &m,
                    &mut RankingChecks {
                        locomo: &mut locomo,
                        pose_base: &mut pose_base,
                        cost_h: &mut cost_h,
                        reachable: &mut reachable,
                        collides: &mut collides,
                        class: &mut class,
                        reranked: &mut reranked,
                    },
                );
                if planned.is_none() {
                    planned = Some(logged_pool(&scenario, &m, evaluations));
                }
            }
        }
    }

    // The cues of a trial log.
    let run = meta.run.as_ref();
    let command = run.and_then(|r| r.command.as_deref());
    let mut cues = if matches!(command, Some("record" | "cues")) {
        let policy = run.and_then(|r| r.policy.clone()).unwrap_or_default();
        Some(crate::cues::CueChecker::new(
            &model,
            &scenario,
            planned.as_deref().unwrap_or(&[]),
            &policy,
            command == Some("cues"),
        ))
    } else {
        None
    };

    // Every message once, a log time at a time.
    let mut decode = Check::new("decode", 0.0);
    let mut decode_errors = 0usize;
    let mut tf = Check::new("robot_tf", 1e-12);
    let mut tf_err: Option<ReplayError> = None;
    let mut offline = Check::new("cost_offline", 1e-9);
    // A trial log carries joint states: every /tf is checked against the FK of the joint
    // states at the same time (slave frames by their URDF names, the Panda master's under
    // `master/`). A grasp log has none: its /tf is the start configuration.
    let no_slave_states = index.message_count_on(topics::SLAVE_JOINT_STATES.name()) == 0;
    let start = robot_transforms(&model, &scenario.q_start, model.finger_opening_m, 0);
    // The master is not logged while it stands still (post-grasp): its last state holds.
    let mut master_last: Option<JointState> = None;
    let mut tick = Tick::default();
    let (slave_t, master_t, tf_t, cue_t, cost_t) = (
        topics::SLAVE_JOINT_STATES,
        topics::MASTER_JOINT_STATES,
        topics::TF,
        topics::CUE,
        topics::COST,
    );
    let slave_topic = slave_t.name();
    let master_topic = master_t.name();
    let tf_topic = tf_t.name();
    let cue_topic = cue_t.name();
    let cost_topic = cost_t.name();
    let mut ctx = TickContext {
        model: &model,
        data: Data::new(&model),
        scenario: &scenario,
        start: &start,
        no_slave_states,
        trial_log: command == Some("record"),
        grasp_cost: Check::new("cost_grasp", 1e-9),
        notes: Vec::new(),
    };
    {
        let mut stream = reader.messages();
        while let Some(m) = stream.next_message() {
            let m = m?;
            if m.log_time != tick.time {
                let t = std::mem::take(&mut tick);
                ctx.finish_tick(t, &mut master_last, &mut tf, &mut tf_err, cues.as_mut());
                tick.time = m.log_time;
            }
            decode.count += 1;
            let mut decoded = match index.decode(&m) {
                Ok(d) => Some(d),
                Err(e) => {
                    if decode.first_mismatch.is_none() {
                        decode.first_mismatch = Some(e.to_string());
                    }
                    decode_errors += 1;
                    None
                }
            };
            let topic = index.topic(m.channel_id);
            if topic == slave_topic || topic == master_topic {
                let js = typed::<JointState>(&index, &m, &mut decoded, |d| match d {
                    Decoded::JointState(j) => Ok(j),
                    d => Err(d),
                });
                if let Ok(js) = js {
                    if topic == slave_topic {
                        tick.slave = Some(js);
                    } else {
                        tick.master = Some(js);
                    }
                }
            } else if topic == tf_topic {
                if tf_err.is_some() {
                    continue;
                }
                match typed::<TFMessage>(&index, &m, &mut decoded, |d| match d {
                    Decoded::TFMessage(x) => Ok(x),
                    d => Err(d),
                }) {
                    Ok(x) => tick.tf.push(x),
                    Err(e) => tf_err = Some(e.into()),
                }
            } else if topic == cue_topic {
                if let Ok(c) = typed::<Cue>(&index, &m, &mut decoded, |d| match d {
                    Decoded::Cue(x) => Ok(x),
                    d => Err(d),
                }) {
                    tick.cues.push(c);
                }
            } else if topic == cost_topic {
                let Ok(c) = typed::<Cost>(&index, &m, &mut decoded, |d| match d {
                    Decoded::Cost(x) => Ok(x),
                    d => Err(d),
                }) else {
                    continue;
                };
                if c.grasp_index == -1 {
                    tick.online = Some(c);
                } else if c.grasp_index >= 0 {
                    check_offline_cost(&mut offline, evaluations, m.log_time, &c);
                }
            }
        }
        let t = std::mem::take(&mut tick);
        ctx.finish_tick(t, &mut master_last, &mut tf, &mut tf_err, cues.as_mut());
    }
    if decode_errors > 0 {
        decode.max_error = decode_errors as f64;
    }

    // Errors in the order the checks run.
    for e in [urdf_err, tf_err] {
        if let Some(e) = e {
            return Err(e);
        }
    }
    fresh?;
    for e in [cloud_err, ranking_err] {
        if let Some(e) = e {
            return Err(e);
        }
    }
    let mut checks = vec![decode, urdf, tf, cloud_check, locomo];
    checks.extend([pose_base, cost_h, reachable, collides, class, reranked]);
    if offline.count > 0 {
        checks.push(offline);
    }
    let TickContext {
        grasp_cost, notes, ..
    } = ctx;
    if grasp_cost.count > 0 {
        checks.push(grasp_cost);
    }
    if let Some(c) = cues {
        checks.extend(c?.finish());
    }
    Ok(VerifyReport {
        path: path.to_path_buf(),
        damage,
        checks,
        notes,
    })
}

struct TickContext<'a> {
    model: &'a Model,
    data: Data,
    scenario: &'a Scenario,
    start: &'a graspcue_log::msgs::TFMessage,
    no_slave_states: bool,
    /// A recorder's trial log (`graspcue record`): its grasp is logged on `/cost`.
    trial_log: bool,
    grasp_cost: Check,
    notes: Vec<String>,
}

impl TickContext<'_> {
    /// The checks of one log time: its `/tf` against FK of the joint states at that time (the
    /// master's last state at or before it), its `/cue` recomputed.
    fn finish_tick(
        &mut self,
        tick: Tick,
        master_last: &mut Option<JointState>,
        tf: &mut Check,
        tf_err: &mut Option<ReplayError>,
        cues: Option<&mut Result<crate::cues::CueChecker<'_>, ReplayError>>,
    ) {
        let model = self.model;
        let time = tick.time;
        let joints = |m: &JointState| -> Option<(JointVector, f64)> {
            (m.position.len() >= 7).then(|| {
                let q = JointVector::from_column_slice(&m.position[..7]);
                let opening = if m.position.len() >= 9 {
                    m.position[7] + m.position[8]
                } else {
                    model.finger_opening_m
                };
                (q, opening)
            })
        };
        if tf_err.is_none() && !tick.tf.is_empty() {
            let slave_expect = match &tick.slave {
                Some(js) => joints(js).map(|(q, o)| robot_transforms(model, &q, o, time)),
                None if self.no_slave_states => Some(self.start.clone()),
                None => None,
            };
            let master_expect = tick
                .master
                .as_ref()
                .or(master_last.as_ref())
                .and_then(joints)
                .map(|(q, _)| {
                    let opening = tick
                        .slave
                        .as_ref()
                        .and_then(joints)
                        .map(|(_, o)| o)
                        .unwrap_or(model.finger_opening_m);
                    robot_transforms(model, &q, opening, time)
                });
            for m in &tick.tf {
                check_tf(tf, m, time, slave_expect.as_ref(), master_expect.as_ref());
            }
        }
        // An online `/cost` beside the tick's cues is HG-1's update; one at a time without a
        // cue is the grasp as made, logged when the fingers closed.
        if let Some(c) = &tick.online {
            if tick.cues.is_empty() && self.trial_log {
                self.check_grasp_cost(time, c, tick.slave.as_ref());
            }
        }
        if let Some(Ok(k)) = cues {
            // The state logged at the cue's own time.
            let state = tick_state(&tick, k.uses_master());
            for c in &tick.cues {
                k.cue(time, c, state, tick.online.as_ref());
            }
        }
        if let Some(m) = tick.master {
            *master_last = Some(m);
        }
    }
}

impl TickContext<'_> {
    /// The grasp's `/cost` at time `t` against [`Scenario::evaluate_grasp_made`] of the slave
    /// state logged at the same time (the configuration and opening the fingers closed at).
    fn check_grasp_cost(&mut self, t: u64, m: &Cost, slave: Option<&JointState>) {
        let at = graspcue_log::dump::format_time(t);
        let Some(js) = slave.filter(|js| js.position.len() >= 9) else {
            self.notes.push(format!(
                "the grasp's /cost at {at} is not checked: no slave joint state (arm and \
                 fingers) is logged at that time (the trial ended there)"
            ));
            return;
        };
        let q = JointVector::from_column_slice(&js.position[..7]);
        let opening_m = js.position[7] + js.position[8];
        let fresh = self
            .scenario
            .evaluate_grasp_made(self.model, &mut self.data, &q, opening_m);
        let e = match fresh {
            Some(Ok((_, e))) => e,
            Some(Err(err)) => {
                self.grasp_cost.compare(f64::INFINITY, || {
                    format!("/cost at {at}: the grasp could not be evaluated: {err}")
                });
                return;
            }
            None => {
                self.grasp_cost.compare(f64::INFINITY, || {
                    format!("/cost at {at}: a grasp's cost in a scenario without a [task]")
                });
                return;
            }
        };
        compare_cost(
            &mut self.grasp_cost,
            m,
            (e.cost.total, &e.cost.gradient_object, &e.cost.gradient_base),
            &format!("/cost at {at}: the grasp's "),
        );
    }
}

/// The relative error of a logged value `a` against the recomputed `b`, `|a - b| / max(|b|, 1)`
/// (a floor of 1, so values near zero compare absolutely); 0 when equal (equal infinities
/// included). Every cost and cue check measures with it.
pub(crate) fn relative(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(1.0)
    }
}

/// The joint state of one arm logged at the tick's own time.
fn tick_state(tick: &Tick, master: bool) -> Option<&JointState> {
    if master {
        tick.master.as_ref()
    } else {
        tick.slave.as_ref()
    }
}

fn check_tf(
    tf: &mut Check,
    m: &TFMessage,
    time: u64,
    slave_expect: Option<&TFMessage>,
    master_expect: Option<&TFMessage>,
) {
    for t in &m.transforms {
        let (expect, child) = match t.child_frame_id.strip_prefix(MASTER_FRAME_PREFIX) {
            Some(child) => (master_expect, child),
            None => (slave_expect, t.child_frame_id.as_str()),
        };
        if t.child_frame_id.starts_with(OBJECT_FRAME_PREFIX) || t.child_frame_id == TARGET_FRAME {
            continue;
        }
        let want = expect.and_then(|e| e.transforms.iter().find(|w| w.child_frame_id == child));
        let err = match want {
            Some(w) => {
                let a = &t.transform;
                let b = &w.transform;
                ((a.translation.x - b.translation.x).abs()
                    + (a.translation.y - b.translation.y).abs()
                    + (a.translation.z - b.translation.z).abs())
                .max(
                    (a.rotation.x - b.rotation.x).abs()
                        + (a.rotation.y - b.rotation.y).abs()
                        + (a.rotation.z - b.rotation.z).abs()
                        + (a.rotation.w - b.rotation.w).abs(),
                )
            }
            None => f64::INFINITY,
        };
        tf.compare(err, || {
            format!(
                "/tf at {}: frame {}",
                graspcue_log::dump::format_time(time),
                t.child_frame_id
            )
        });
    }
}

/// The offline costs on /cost (one per evaluated candidate, before the first tick).
fn check_offline_cost(
    offline: &mut Check,
    evaluations: &[Option<CandidateEvaluation>],
    t: u64,
    m: &Cost,
) {
    let i = m.grasp_index as usize;
    let Some(e) = evaluations.get(i).and_then(Option::as_ref) else {
        offline.compare(f64::INFINITY, || {
            format!(
                "/cost at {}: candidate {i} is not an evaluated pool candidate",
                graspcue_log::dump::format_time(t)
            )
        });
        return;
    };
    compare_cost(
        offline,
        m,
        (e.cost_h, &e.gradient_object, &e.gradient_base),
        &format!("/cost candidate {i}: "),
    );
}

/// A logged `/cost` (`H` and both gradients) against a recomputed one, each value relative
/// with a floor of 1; `what` starts each mismatch's text.
fn compare_cost(
    check: &mut Check,
    m: &Cost,
    (cost_h, gradient_object, gradient_base): (f64, &Vector6<f64>, &Vector6<f64>),
    what: &str,
) {
    check.compare(relative(m.cost_h, cost_h), || {
        format!("{what}cost_h logged {} recomputed {cost_h}", m.cost_h)
    });
    for k in 0..6 {
        let (o, b) = (gradient_object[k], gradient_base[k]);
        check.compare(relative(m.gradient_object[k], o), || {
            format!(
                "{what}gradient_object[{k}] logged {} recomputed {o}",
                m.gradient_object[k]
            )
        });
        check.compare(relative(m.gradient_base[k], b), || {
            format!(
                "{what}gradient_base[{k}] logged {} recomputed {b}",
                m.gradient_base[k]
            )
        });
    }
}

struct RankingChecks<'a> {
    locomo: &'a mut Check,
    pose_base: &'a mut Check,
    cost_h: &'a mut Check,
    reachable: &'a mut Check,
    collides: &'a mut Check,
    class: &'a mut Check,
    reranked: &'a mut Check,
}

fn same(a: bool, b: bool) -> f64 {
    if a == b {
        0.0
    } else {
        1.0
    }
}

/// The `/grasps/ranking` message against the plan run again (`plan`): the pool (size, raw
/// count, membership and order) and every candidate's LoCoMo values (object, poses, contacts,
/// normals, opening, both contact moments `C_i` and `R` of seed 001 eq. (11)), its `H`,
/// reachability and ground-truth collision, its class (seed 000 §II.C) and `R'` with the
/// selected flag (eq. (13)); and, within the log, each base pose against `^r x_c · ^c x_g` of
/// its object pose.
fn check_ranking(
    scenario: &Scenario,
    plan: &GraspPlan,
    m: &GraspRanking,
    chk: &mut RankingChecks<'_>,
) {
    let logged = m.candidates.len();
    chk.locomo.compare(
        if logged == plan.candidates.len() {
            0.0
        } else {
            f64::INFINITY
        },
        || {
            format!(
                "{logged} pool candidates logged, {} recomputed",
                plan.candidates.len()
            )
        },
    );
    chk.locomo.compare(
        if m.raw_candidate_count == plan.raw_count as u64 {
            0.0
        } else {
            f64::INFINITY
        },
        || {
            format!(
                "raw candidate count logged {} recomputed {}",
                m.raw_candidate_count, plan.raw_count
            )
        },
    );
    for (i, c) in m.candidates.iter().enumerate() {
        // The logged base pose against its own object pose (the log is self-consistent).
        if let Some(obj) = scenario.scene.object_index(&c.object) {
            let world_from_grasp = scenario.scene.objects[obj].world_from_com
                * Pose::to_isometry_exact(&c.pose_object);
            chk.pose_base.compare(
                pose_error(&world_from_grasp, &Pose::to_isometry(&c.pose_base)),
                || format!("candidate {}", c.index),
            );
        }
        let Some(k) = plan.candidates.get(i) else {
            continue;
        };
        // Membership and order: the logged candidate `i` is the plan's candidate `i`.
        let name = k
            .object
            .and_then(|o| scenario.scene.objects.get(o))
            .map(|o| o.name.as_str())
            .unwrap_or("");
        let member = c.index as usize == i && c.object == name;
        chk.locomo
            .compare(if member { 0.0 } else { f64::INFINITY }, || {
                format!(
                    "candidate {i}: logged index {} on {:?}, recomputed on {name:?}",
                    c.index, c.object
                )
            });
        let what = |field: &'static str, logged: f64, fresh: f64| {
            move || format!("candidate {i}: logged {field} {logged} recomputed {fresh}")
        };
        for (field, pose, fresh) in [
            ("pose_base", &c.pose_base, Some(&k.world_from_grasp)),
            ("pre_grasp", &c.pre_grasp, Some(&k.world_from_pregrasp)),
            ("pose_object", &c.pose_object, k.object_from_grasp.as_ref()),
        ] {
            let Some(fresh) = fresh else { continue };
            let err = pose_error(&pose.to_isometry(), fresh);
            chk.locomo.compare(err, || {
                format!("candidate {i}: {field} differs by {err:.3e}")
            });
        }
        for f in 0..2 {
            let (p, n) = (&c.contacts[f], &c.normals[f]);
            let (kp, kn) = (&k.contacts[f].point, &k.contacts[f].normal);
            let err = (p.x - kp.x)
                .abs()
                .max((p.y - kp.y).abs())
                .max((p.z - kp.z).abs())
                .max((n.x - kn.x).abs())
                .max((n.y - kn.y).abs())
                .max((n.z - kn.z).abs());
            chk.locomo.compare(err, || {
                format!("candidate {i}: contact {f} differs by {err:.3e}")
            });
            chk.locomo.compare(
                (c.contact_moments[f] - k.locomo[f]).abs(),
                what("contact moment", c.contact_moments[f], k.locomo[f]),
            );
        }
        chk.locomo.compare(
            (c.opening_m - k.opening_m).abs(),
            what("opening_m", c.opening_m, k.opening_m),
        );
        chk.locomo
            .compare((c.score_r - k.score).abs(), what("R", c.score_r, k.score));

        // The evaluation of a candidate on the carried object: H on every path, reachable or
        // not (on an unreachable one it sums the best-effort IK solutions, which are just as
        // reproducible), reachability and ground-truth collision.
        let evaluation = plan.evaluations.get(i).and_then(Option::as_ref);
        match evaluation {
            Some(e) => {
                chk.cost_h
                    .compare(relative(c.cost_h, e.cost_h), what("H", c.cost_h, e.cost_h));
                chk.reachable.compare(same(e.reachable, c.reachable), || {
                    format!(
                        "candidate {i}: logged reachable={} recomputed {}",
                        c.reachable, e.reachable
                    )
                });
                chk.collides
                    .compare(same(e.collision.is_some(), c.collides), || {
                        format!(
                            "candidate {i}: logged collides={} recomputed {}",
                            c.collides,
                            e.collision.is_some()
                        )
                    });
            }
            // Not on the carried object: nothing evaluated, H not a number.
            None => chk.cost_h.compare(same(c.cost_h.is_nan(), true), || {
                format!(
                    "candidate {i}: H {} logged for an unevaluated candidate",
                    c.cost_h
                )
            }),
        }
        let want =
            CandidateMsg::class_code(plan.classes.get(i).copied().unwrap_or(GraspClass::Unknown));
        chk.class.compare(same(want == c.grasp_class, true), || {
            format!(
                "candidate {i}: logged class {} recomputed {want}",
                c.grasp_class
            )
        });
        // Seed 001 eq. (13) from the start TCP pose.
        if let Some(r) = plan.reranked.scores.get(i) {
            chk.reranked
                .compare((r - c.score_r_prime).abs(), what("R'", c.score_r_prime, *r));
        }
        chk.reranked
            .compare(same(plan.reranked.best == Some(i), c.selected), || {
                format!("candidate {i}: selected flag")
            });
    }
}

/// The logged pool as the cues' guidance, with the recomputed evaluations.
fn logged_pool(
    scenario: &Scenario,
    m: &GraspRanking,
    evaluations: &[Option<CandidateEvaluation>],
) -> Vec<PlannedGrasp> {
    m.candidates
        .iter()
        .map(|c| PlannedGrasp {
            world_from_grasp: Pose::to_isometry_exact(&c.pose_base),
            world_from_pregrasp: Pose::to_isometry_exact(&c.pre_grasp),
            score: c.score_r,
            opening_m: c.opening_m,
            object: scenario.scene.object_index(&c.object),
            class: c.class(),
            evaluation: evaluations
                .get(c.index as usize)
                .and_then(Option::as_ref)
                .cloned(),
        })
        .collect()
}
