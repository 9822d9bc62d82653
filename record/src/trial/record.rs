//! Recording a trial into a log: the header (the plan's grasp log with the policy and master in
//! the run metadata), the log's layout, and [`record_trial`] and its variants around
//! [`run_trial`].

use super::{master_base, run_trial, Outcome, TrialInput, TrialResult};
use crate::grasps::GraspPlan;
use crate::RecordError;
use graspcue_log::mcap_write::{WriteSummary, WriterOptions};
use graspcue_log::trial_log::{MasterLayout, TrialLog};
use graspcue_model::panda::Model;
use graspcue_model::teleop::cue::{CueLaw, Policy};
use graspcue_model::teleop::MasterKind;
use graspcue_scenario::Scenario;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The log layout of a master.
pub fn master_layout(kind: &MasterKind) -> MasterLayout {
    match kind {
        MasterKind::Panda { .. } => MasterLayout::Panda {
            world_from_base: master_base(),
        },
        MasterKind::Impedance { .. } => MasterLayout::Impedance,
    }
}

/// The policy's parameters as metadata entries (`policy.<name>`).
pub fn policy_metadata(policy: &Policy) -> Vec<(String, String)> {
    let mut entries: Vec<(String, String)> = match &policy.law {
        CueLaw::None => return Vec::new(),
        CueLaw::Guide(g) => [
            ("stiffness_n_per_m", g.stiffness_n_per_m),
            ("damping_n_s_per_m", g.damping_n_s_per_m),
            ("stiffness_nm_per_rad", g.stiffness_nm_per_rad),
            ("damping_nm_s_per_rad", g.damping_nm_s_per_rad),
            ("hysteresis", g.hysteresis),
            ("cost_weight", g.cost_weight),
        ]
        .iter()
        .map(|(k, v)| (format!("policy.{k}"), format!("{v}")))
        .collect(),
        CueLaw::Hg1(h) => [
            ("km", h.km),
            ("damping_n_s_per_m", h.damping_n_s_per_m),
            ("damping_nm_s_per_rad", h.damping_nm_s_per_rad),
            ("update_period_secs", h.update_period_secs),
            ("velocity_floor_m_per_s", h.velocity_floor_m_per_s),
            ("d1_m", h.d1_m),
            ("d2_m", h.d2_m),
            ("sigma_per_m2", h.sigma_per_m2),
            ("ik_iterations", h.ik_iterations as f64),
        ]
        .iter()
        .map(|(k, v)| (format!("policy.{k}"), format!("{v}")))
        .chain([
            (
                "policy.projection".to_string(),
                format!("{:?}", h.projection),
            ),
            ("policy.fade_in".to_string(), h.fade_in.to_string()),
        ])
        .collect(),
        CueLaw::Hg2(h) => [
            ("kp_nm_per_rad", h.kp_nm_per_rad),
            ("kv_nm_s_per_rad", h.kv_nm_s_per_rad),
            ("kr_nm", h.kr_nm),
            ("d_r_m", h.d_r_m),
            ("d1_m", h.d1_m),
            ("d2_m", h.d2_m),
            ("sigma_per_m2", h.sigma_per_m2),
            ("switch_margin_m", h.switch_margin_m),
            ("rotation_weight_m_per_rad", h.rotation_weight_m_per_rad),
            ("blend_secs", h.blend_secs),
        ]
        .iter()
        .map(|(k, v)| (format!("policy.{k}"), format!("{v}")))
        .chain(std::iter::once((
            "policy.reading".to_string(),
            h.reading.as_str().to_string(),
        )))
        .collect(),
    };
    entries.push((
        "policy.max_cue_force_n".to_string(),
        format!("{}", policy.render.max_force_n),
    ));
    entries
}

/// Plan, then record one trial into `out`: the grasp plan of the scenario with `seed` (camera
/// noise: stream 0 of the seed; the operator: stream 1), the trial, the finished log.
pub fn record_trial(
    scenario: &Scenario,
    scenario_path: &Path,
    policy: Policy,
    seed: u64,
    out: &Path,
    stop: &AtomicBool,
) -> Result<(TrialResult, WriteSummary), RecordError> {
    record_trial_with(
        scenario,
        scenario_path,
        policy,
        seed,
        out,
        stop,
        RecordExtras::default(),
    )
}

/// What a recording may add that leaves the trial itself unchanged (same seed, same ticks,
/// same messages but for the URDF).
#[derive(Default)]
pub struct RecordExtras {
    /// `/robot_description` with franka_description's visual meshes under this URI prefix
    /// ([`graspcue_log::urdf::panda_urdf_with_meshes`]; the run metadata `urdf_meshes` says
    /// so, for verify and golden re-recording) instead of the primitive URDF.
    pub urdf_mesh_uri: Option<String>,
    /// Sees every message as it is written (the live Rerun stream of `graspcue record`).
    pub tap: Option<Box<dyn graspcue_log::mcap_write::WriteTap>>,
    /// Run-metadata entries added to the log (a sweep point's: [`crate::sweep`]); they change
    /// neither the trial nor what verify recomputes (the scenario text the log carries does).
    pub run_extra: std::collections::BTreeMap<String, String>,
}

/// The run metadata key of [`RecordExtras::urdf_mesh_uri`].
pub const URDF_MESHES_KEY: &str = "urdf_meshes";

/// [`record_trial`] with [`RecordExtras`].
pub fn record_trial_with(
    scenario: &Scenario,
    scenario_path: &Path,
    policy: Policy,
    seed: u64,
    out: &Path,
    stop: &AtomicBool,
    extras: RecordExtras,
) -> Result<(TrialResult, WriteSummary), RecordError> {
    let plan = crate::grasps::plan_grasps(scenario, seed)?;
    record_planned(
        scenario,
        scenario_path,
        &plan,
        policy,
        seed,
        out,
        stop,
        extras,
    )
}

/// The header of a trial log: the plan's grasp-log header without its planning-time `/tf`,
/// with the policy, its parameters, the master and `command = record` in the run metadata.
pub fn trial_log_header(
    scenario: &Scenario,
    scenario_path: &Path,
    plan: &GraspPlan,
    policy: &Policy,
    seed: u64,
) -> Result<graspcue_log::grasp_log::GraspLogInput, RecordError> {
    let mut header = crate::grasps::log_input(plan, scenario, scenario_path, seed, 0.0)?;
    // The loop writes /tf from its first tick (fingers open); the planning-time frames would
    // duplicate t = 0 with the fingers half closed.
    header.transforms = None;
    header.run.policy = policy.id.to_string();
    header.run.extra.insert("command".into(), "record".into());
    header
        .run
        .extra
        .insert("master".into(), scenario.trial.master.as_str().into());
    for (k, v) in policy_metadata(policy) {
        header.run.extra.insert(k, v);
    }
    Ok(header)
}

/// [`record_trial_with`] with the plan of `(scenario, seed)` made beforehand (a study shares
/// one plan between the policies of a seed; the log is the same byte for byte).
#[allow(clippy::too_many_arguments)]
pub fn record_trial_with_plan(
    scenario: &Scenario,
    scenario_path: &Path,
    plan: &GraspPlan,
    policy: Policy,
    seed: u64,
    out: &Path,
    stop: &AtomicBool,
    extras: RecordExtras,
) -> Result<(TrialResult, WriteSummary), RecordError> {
    record_planned(
        scenario,
        scenario_path,
        plan,
        policy,
        seed,
        out,
        stop,
        extras,
    )
}

#[allow(clippy::too_many_arguments)]
fn record_planned(
    scenario: &Scenario,
    scenario_path: &Path,
    plan: &GraspPlan,
    policy: Policy,
    seed: u64,
    out: &Path,
    stop: &AtomicBool,
    extras: RecordExtras,
) -> Result<(TrialResult, WriteSummary), RecordError> {
    let mut header = trial_log_header(scenario, scenario_path, plan, &policy, seed)?;
    for (k, v) in extras.run_extra {
        header.run.extra.insert(k, v);
    }
    if let Some(uri) = extras.urdf_mesh_uri {
        header.urdf = graspcue_log::urdf::panda_urdf_with_meshes(&Model::panda_with_hand(), &uri);
        header.run.extra.insert(URDF_MESHES_KEY.into(), uri);
    }
    let mut log = TrialLog::create_with_tap(
        out,
        &WriterOptions::default(),
        &header,
        master_layout(&scenario.trial.master),
        policy.id.as_str(),
        extras.tap,
    )?;
    let result = run_trial(
        &TrialInput {
            scenario,
            plan,
            policy,
            seed,
        },
        &mut log,
        stop,
    )?;
    let summary = log.finish()?;
    Ok((result, summary))
}

impl TrialResult {
    /// The `graspcue record` report of this result.
    pub fn report(
        &self,
        scenario: &Scenario,
        policy: &Policy,
        seed: u64,
        log: &Path,
    ) -> graspcue_log::trial_report::TrialReport {
        use graspcue_log::trial_report::{CollisionSummary, GraspSummary, TrialReport};
        TrialReport {
            scenario: scenario.file.name.clone(),
            policy: policy.id.to_string(),
            master: scenario.trial.master.as_str().to_string(),
            seed,
            outcome: self.outcome.as_str().to_string(),
            time_to_grasp_secs: self.time_to_grasp_secs,
            sim_secs: self.sim_secs,
            grasp: self.grasp.as_ref().map(|g| GraspSummary {
                rank: g.rank,
                object: g.object.clone(),
                class: g.class.as_str().to_string(),
                cost_h: g.cost_h,
                actual_cost_h: g.actual_cost_h,
            }),
            collision: match &self.outcome {
                Outcome::Collision(c) => Some(CollisionSummary {
                    link: c.link.clone(),
                    obstacle: c.obstacle.clone(),
                    time_secs: c.time_secs,
                }),
                _ => None,
            },
            retargets: self.retargets,
            hand_path_m: self.hand_path_m,
            log: log.display().to_string(),
        }
    }
}
