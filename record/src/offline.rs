//! Offline cues: what a policy's cues would have been along a motion recorded elsewhere
//! (`graspcue cues`), written as a trial log that `analyze`, `rerun` and `verify` read.
//!
//! The source is any MCAP log with `sensor_msgs/msg/JointState` messages naming the seven arm
//! joints `panda_joint1..7` (in any order, fingers and other joints alongside): a real Panda's
//! rosbag2 from franka_ros2 (`/joint_states`), or a graspcue trial log (`/slave/joint_states`).
//! Joints are mapped by name; a message without all seven (or with a non-finite position, or
//! at the log time of the previous one) is skipped and counted. Velocities are the message's
//! when it has one per named joint, else central finite differences of the positions over log
//! time (one-sided at the ends).
//!
//! The cue law is the recorder's and verify's: the scenario's grasp plan with the seed (camera
//! noise on stream 0), [`crate::trial::guidance`], and per message in log-time order FK, the
//! TCP pose and Jacobian, and `compute_cue` with one `CueMemory` carried across messages, the
//! policy on throughout (there is no grasp event to end the reach).
//!
//! The output: the recorder's trial-log header (`command = cues`, `source`,
//! `joint_states_topic`), the pool's offline `/cost` at the header's time, then per message at
//! the source's log time: `/slave/joint_states` (the recorded motion; `effort` the message's
//! when it has one per joint, else zero), `/cue`, HG-1's `/cost` update (`grasp_index = -1`),
//! at the scenario's `[log]` periods `/cue/wrench` + `/series/*` and `/tf` (the arm, the task's
//! object at rest, the cue's target grasp). No master, no operator, no events. The header is
//! stamped at the first message's log time (a wall-clock source keeps its times). The file is
//! written next to `out` under a temporary name and renamed when finished: on an error nothing
//! is left at `out`.

use crate::grasps::plan_grasps;
use crate::trial::{guidance, trial_log_header};
use crate::RecordError;
use graspcue_log::mcap_read::LogContents;
use graspcue_log::mcap_write::WriterOptions;
use graspcue_log::msgs::{JointState, RosMessage};
use graspcue_log::robot_state::panda_arm;
use graspcue_log::topics::{Durability, Topic, SLAVE_JOINT_STATES};
use graspcue_log::trial_log::{MasterLayout, TrialLog};
use graspcue_model::panda::{tcp_pose, Data, JointVector, Model};
use graspcue_model::teleop::cue::{cue_at, secs_of_nanos, CueMemory, PolicyId};
use graspcue_scenario::Scenario;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The default joint-state topic of a foreign log (franka_ros2).
pub const FOREIGN_JOINT_STATES: &str = "/joint_states";

/// What to compute and how to name it.
#[derive(Clone, Debug, PartialEq)]
pub struct OfflineOptions {
    pub policy: PolicyId,
    /// Seed of the grasp plan (default: the scenario's `seed`).
    pub seed: Option<u64>,
    /// The joint-state topic (default: `/joint_states` if the log has it, else
    /// `/slave/joint_states`).
    pub joint_states_topic: Option<String>,
    /// The source log's file name, for messages and the `source` metadata entry.
    pub source_name: String,
}

/// What [`offline_cues`] read and wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct OfflineSummary {
    pub policy: PolicyId,
    pub seed: u64,
    pub joint_states_topic: String,
    /// Messages on the topic.
    pub messages_read: usize,
    /// Skipped messages by reason.
    pub skipped: BTreeMap<String, usize>,
    /// Messages whose velocity came from finite differences (they had none per joint).
    pub velocity_by_differences: usize,
    /// `/cue` messages written (one per used message).
    pub cues_written: usize,
    /// HG-1's online `/cost` updates written.
    pub cost_updates: usize,
    /// Log times of the first and last cue, ns.
    pub first_nanos: u64,
    pub last_nanos: u64,
    pub out: PathBuf,
    pub bytes_written: u64,
}

/// One used joint-state message.
struct Sample {
    t_nanos: u64,
    q: JointVector,
    qd: Option<JointVector>,
    tau: JointVector,
    opening_m: f64,
}

fn source_err(opts: &OfflineOptions, what: String) -> RecordError {
    RecordError::Source(format!("{}: {what}", opts.source_name))
}

/// The arm of a joint-state message, by name, or why it is skipped.
fn sample_of(
    js: &JointState,
    t_nanos: u64,
    default_opening_m: f64,
) -> Result<Sample, &'static str> {
    let arm = panda_arm(js).ok_or("missing arm joints")?;
    if arm.q.iter().any(|x| !x.is_finite()) {
        return Err("non-finite position");
    }
    let finite = |v: Option<JointVector>| v.filter(|x| x.iter().all(|x| x.is_finite()));
    let opening_m = arm
        .finger_opening_m
        .filter(|x| x.is_finite())
        .unwrap_or(default_opening_m);
    Ok(Sample {
        t_nanos,
        q: arm.q,
        qd: finite(arm.qd),
        tau: finite(arm.effort).unwrap_or_else(JointVector::zeros),
        opening_m,
    })
}

/// Central finite difference of the positions at `i` (one-sided at the ends; zero for a single
/// sample), rad/s.
fn difference(samples: &[Sample], i: usize) -> JointVector {
    let a = i.saturating_sub(1);
    let b = (i + 1).min(samples.len() - 1);
    if a == b {
        return JointVector::zeros();
    }
    let dt_secs = (samples[b].t_nanos - samples[a].t_nanos) as f64 * 1e-9;
    (samples[b].q - samples[a].q) / dt_secs
}

/// A period on log time: due at the first time, then at the first time at or after each
/// multiple of the period after it.
struct Every {
    period_nanos: u64,
    next: Option<u64>,
}

impl Every {
    fn new(period_secs: f64) -> Every {
        let p = (period_secs * 1e9).round();
        Every {
            period_nanos: if p.is_finite() && p >= 1.0 {
                p as u64
            } else {
                0
            },
            next: None,
        }
    }

    fn due(&mut self, t: u64) -> bool {
        let p = self.period_nanos;
        match self.next {
            _ if p == 0 => true,
            None => {
                self.next = Some(t.saturating_add(p));
                true
            }
            Some(n) if t >= n => {
                self.next = Some(n.saturating_add(p.saturating_mul((t - n) / p + 1)));
                true
            }
            Some(_) => false,
        }
    }
}

/// The joint-state topic to read: the requested one, else `/joint_states`, else
/// `/slave/joint_states`.
fn topic_of(source: &LogContents, opts: &OfflineOptions) -> Result<String, RecordError> {
    let has = |t: &str| source.channels.values().any(|c| c.topic == t);
    match &opts.joint_states_topic {
        Some(t) if has(t) => Ok(t.clone()),
        Some(t) => Err(source_err(opts, format!("no topic {t}"))),
        None if has(FOREIGN_JOINT_STATES) => Ok(FOREIGN_JOINT_STATES.to_string()),
        None if has(SLAVE_JOINT_STATES.name()) => Ok(SLAVE_JOINT_STATES.name().to_string()),
        None => Err(source_err(
            opts,
            format!(
                "no {FOREIGN_JOINT_STATES} or {} topic (name one with --joint-states)",
                SLAVE_JOINT_STATES.name()
            ),
        )),
    }
}

/// Compute `opts.policy`'s cues along the motion of `source` and write them to `out` (see the
/// module documentation).
pub fn offline_cues(
    scenario: &Scenario,
    scenario_path: &Path,
    source: &LogContents,
    opts: &OfflineOptions,
    out: &Path,
) -> Result<OfflineSummary, RecordError> {
    let policy =
        scenario
            .trial
            .policy(opts.policy)
            .ok_or_else(|| RecordError::PolicyUnavailable {
                scenario: Some(scenario_path.to_path_buf()),
                policy: opts.policy,
            })?;
    let topic_name = topic_of(source, opts)?;
    for c in source.channels.values().filter(|c| c.topic == topic_name) {
        if let Some(s) = source.schemas.get(&c.schema_id) {
            if s.name != JointState::TYPE_NAME {
                return Err(source_err(
                    opts,
                    format!("{topic_name} is {}, not {}", s.name, JointState::TYPE_NAME),
                ));
            }
        }
    }
    let model = Model::panda_with_hand();

    // The motion: every usable message, in log-time order.
    let topic: Topic<JointState> = Topic::owned(topic_name.clone(), Durability::Volatile);
    let messages = source.typed(&topic);
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    let mut samples: Vec<Sample> = Vec::with_capacity(messages.len());
    for (t, m) in &messages {
        let why = match m {
            Err(_) => Some("undecodable"),
            Ok(_) if samples.last().is_some_and(|s| s.t_nanos == *t) => Some("duplicate log time"),
            Ok(js) => match sample_of(js, *t, model.finger_opening_m) {
                Ok(s) => {
                    samples.push(s);
                    None
                }
                Err(why) => Some(why),
            },
        };
        if let Some(why) = why {
            *skipped.entry(why.to_string()).or_default() += 1;
        }
    }
    if samples.is_empty() {
        let reasons = skipped
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(source_err(
            opts,
            format!(
                "{topic_name}: no joint state with the seven arm joints panda_joint1..panda_joint7 \
                 ({} messages{}{reasons})",
                messages.len(),
                if reasons.is_empty() { "" } else { ": " }
            ),
        ));
    }

    // Everything before the first message: the plan, the guidance, the header.
    let seed = opts.seed.unwrap_or(scenario.seed);
    let plan = plan_grasps(scenario, seed)?;
    let guidance = guidance(scenario, &plan);
    let mut header = trial_log_header(scenario, scenario_path, &plan, &policy, seed)?;
    let extra = &mut header.run.extra;
    extra.insert("command".into(), "cues".into());
    extra.insert("source".into(), opts.source_name.clone());
    extra.insert("joint_states_topic".into(), topic_name.clone());
    let first_nanos = samples[0].t_nanos;
    header.stamp_nanos = first_nanos;

    if let Some(dir) = out
        .parent()
        .filter(|d| !d.as_os_str().is_empty() && !d.is_dir())
    {
        return Err(RecordError::NoDirectory {
            out: out.to_path_buf(),
            dir: dir.to_path_buf(),
        });
    }
    let file_name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "cues.mcap".into());
    let tmp = out.with_file_name(format!(".{file_name}.{}.tmp", std::process::id()));
    let written = write_log(
        &WriteInput {
            scenario,
            plan: &plan,
            guidance: &guidance,
            policy: &policy,
            model: &model,
            samples: &samples,
        },
        &header,
        &tmp,
    )
    .and_then(|w| {
        std::fs::rename(&tmp, out).map_err(|source| RecordError::Rename {
            from: tmp.clone(),
            to: out.to_path_buf(),
            source,
        })?;
        Ok(w)
    });
    let (cues_written, cost_updates, velocity_by_differences, bytes_written) = match written {
        Ok(w) => w,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
    };
    Ok(OfflineSummary {
        policy: opts.policy,
        seed,
        joint_states_topic: topic_name,
        messages_read: messages.len(),
        skipped,
        velocity_by_differences,
        cues_written,
        cost_updates,
        first_nanos,
        last_nanos: samples[samples.len() - 1].t_nanos,
        out: out.to_path_buf(),
        bytes_written,
    })
}

struct WriteInput<'a> {
    scenario: &'a Scenario,
    plan: &'a crate::grasps::GraspPlan,
    guidance: &'a graspcue_model::teleop::cue::Guidance,
    policy: &'a graspcue_model::teleop::cue::Policy,
    model: &'a Model,
    samples: &'a [Sample],
}

/// Write the log to `path`: (cues, cost updates, velocities by differences, bytes).
fn write_log(
    input: &WriteInput<'_>,
    header: &graspcue_log::grasp_log::GraspLogInput,
    path: &Path,
) -> Result<(usize, usize, usize, u64), RecordError> {
    let scenario = input.scenario;
    let model = input.model;
    let mut log = TrialLog::create(
        path,
        &WriterOptions::default(),
        header,
        MasterLayout::None,
        input.policy.id.as_str(),
    )?;
    for (i, e) in input.plan.evaluations.iter().enumerate() {
        if let Some(e) = e {
            log.cost(
                header.stamp_nanos,
                Some(i),
                e.cost_h,
                &e.gradient_object,
                &e.gradient_base,
                &e.nearest_seed_distance_m,
            )?;
        }
    }
    log.flush()?;
    // The carried object (at rest: the motion after a grasp is not known) for /tf.
    let object = scenario
        .task
        .as_ref()
        .map(|t| t.object)
        .or((!scenario.scene.objects.is_empty()).then_some(0))
        .map(|i| {
            let o = &scenario.scene.objects[i];
            (o.name.clone(), o.world_from_com)
        });
    let mut series = Every::new(scenario.trial.log.series_period_secs);
    let mut tf = Every::new(scenario.trial.log.tf_period_secs);
    let mut data = Data::new(model);
    let mut cue_data = Data::new(model);
    let mut memory = CueMemory::default();
    let (mut cues, mut costs, mut differences) = (0, 0, 0);
    for (i, s) in input.samples.iter().enumerate() {
        let qd = match s.qd {
            Some(qd) => qd,
            None => {
                differences += 1;
                difference(input.samples, i)
            }
        };
        let t = s.t_nanos;
        let cue = cue_at(
            model,
            &mut data,
            &mut cue_data,
            input.policy,
            input.guidance,
            &mut memory,
            secs_of_nanos(t),
            &s.q,
            &qd,
        );
        // `data` holds the fk of `s.q`.
        let hand = tcp_pose(&data);
        log.joint_states(t, None, &s.q, &qd, &s.tau, s.opening_m)?;
        if let Some((h, gradient_object, gradient_base)) = &cue.cost {
            log.cost(t, None, *h, gradient_object, gradient_base, &[])?;
            costs += 1;
        }
        log.cue(t, &cue, &hand, series.due(t))?;
        cues += 1;
        if let (true, Some((name, pose))) = (tf.due(t), &object) {
            let target = cue
                .target
                .and_then(|k| input.plan.candidates.get(k))
                .map(|c| c.world_from_grasp);
            log.tf(t, &s.q, s.opening_m, None, (name, pose), target.as_ref())?;
        }
    }
    let summary = log.finish()?;
    Ok((cues, costs, differences, summary.file_bytes))
}
