//! One trial of the simulated teleop loop, in sim time at the scenario's `dt` (1 kHz).
//!
//! Signal path per tick: the operator (reading a delayed percept of the slave's hand and the
//! cue it feels) → hand wrench on the master → master dynamics → coupling → slave dynamics; the
//! policy's cue is computed from the state at the start of the tick and acts on the master in
//! the same tick. Everything logged for tick `k` is the state at `t_k = k dt` and what was
//! computed from it, so replay can recompute the cue from the logged joint states.
//!
//! Phases: reach-to-grasp (operator in control, cues on) → grasp (the gripper closes at its
//! real speed; the operator holds) → post-grasp (the autonomous motion `^r x_c(t) · ^c x_g`,
//! `^c x_g = (^r x_c)⁻¹ ^r x_e` at the moment the fingers closed, its joint path solved from
//! the slave's actual configuration, tracked by the slave, with the ground-truth contact check
//! of the executed motion) → done. Outcomes: success, collision (link, obstacle, time), IK
//! failure (the post-grasp path has no clean solution from the slave's configuration), timeout
//! (no grasp within `timeout_secs`).
//!
//! Everything before the first tick happens before it: the plan (cameras, LoCoMo pool, offline
//! costs and classes, `q_d` of every desired candidate) is an input.
//!
//! The loop is a state machine, [`Trial`]: [`Trial::new`] builds everything it carries,
//! [`Trial::tick`] advances one `dt` and gives the tick's log [`Entry`]s (it never sees the
//! log), one method per phase (`reach.rs`, `grasp.rs`, `post_grasp.rs`); [`run_trial`] loops
//! over the ticks, writes the entries and polls the stop flag.
//!
//! - `state.rs`: [`Trial`], its construction and the work common to the phases.
//! - `entry.rs`: [`Entry`], what a tick gives the log, and its writing into a [`TrialLog`].
//! - `targets.rs`: the operator's targets and the guidance from the plan.
//! - `record.rs`: the log header and [`record_trial`] and its variants.

mod entry;
mod grasp;
mod post_grasp;
mod reach;
mod record;
mod state;
mod targets;

pub use entry::{Entry, MasterJoints};
pub use record::{
    master_layout, policy_metadata, record_trial, record_trial_with, record_trial_with_plan,
    trial_log_header, RecordExtras, URDF_MESHES_KEY,
};
pub use state::{PhaseKind, Trial};
pub use targets::{guidance, intuitive_grasp, operator_targets};

use crate::grasps::GraspPlan;
use crate::RecordError;
use graspcue_log::trial_log::TrialLog;
use graspcue_model::contact::Contact;
use graspcue_model::evaluate::GraspClass;
use graspcue_model::teleop::cue::Policy;
use graspcue_scenario::Scenario;
use nalgebra::Isometry3;
use std::sync::atomic::{AtomicBool, Ordering};

/// Where the Panda master stands in the world (beside the slave, as in seed 000 Fig. 1); its
/// joint space is the slave's.
pub fn master_base() -> Isometry3<f64> {
    Isometry3::translation(0.0, 1.0, 0.0)
}

/// How a trial ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Success,
    Collision(Contact),
    IkFailure,
    Timeout,
    /// Stopped from outside (Ctrl-C); the log is finished up to here.
    Interrupted,
}

impl Outcome {
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Collision(_) => "collision",
            Outcome::IkFailure => "ik_failure",
            Outcome::Timeout => "timeout",
            Outcome::Interrupted => "interrupted",
        }
    }
}

/// The candidate the operator grasped.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspChoice {
    /// Index in the pool (its rank by LoCoMo score); `None` for the scenario's intuitive grasp
    /// when the operator took it though the planner did not propose it.
    pub rank: Option<usize>,
    pub object: String,
    pub class: GraspClass,
    /// The candidate's offline `H` (infinite when its path is not clean).
    pub cost_h: f64,
    /// `H` of the grasp actually made (`^c x_g` from the hand pose, path from the slave's
    /// configuration).
    pub actual_cost_h: f64,
    /// The grasp as made, `^c x_g = (^r x_c)⁻¹ ^r x_e` when the fingers closed.
    pub com_from_grasp: Isometry3<f64>,
}

/// What a trial produced.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    pub outcome: Outcome,
    pub time_to_grasp_secs: Option<f64>,
    pub sim_secs: f64,
    pub grasp: Option<GraspChoice>,
    pub retargets: u32,
    /// Length of the slave hand's path during the reach, m.
    pub hand_path_m: f64,
    pub ticks: u64,
}

/// A trial's inputs: the scenario, its plan, the policy, the seed.
#[derive(Clone, Copy)]
pub struct TrialInput<'a> {
    pub scenario: &'a Scenario,
    pub plan: &'a GraspPlan,
    pub policy: Policy,
    pub seed: u64,
}

/// Run one trial, writing every tick into `log`. `stop` is polled every tick (Ctrl-C): when
/// set, the trial ends as [`Outcome::Interrupted`] and the log stays valid.
pub fn run_trial(
    input: &TrialInput<'_>,
    log: &mut TrialLog,
    stop: &AtomicBool,
) -> Result<TrialResult, RecordError> {
    let mut trial = Trial::new(input)?;
    let object = trial.object_name().to_string();
    while trial.outcome().is_none() {
        let ticked = if stop.load(Ordering::Relaxed) {
            trial.interrupt();
            Ok(())
        } else {
            trial.tick().map(|_| ())
        };
        // What the tick gave, also when it failed part way (as far as it got).
        for e in trial.entries() {
            e.write(log, &object)?;
        }
        ticked?;
    }
    Ok(trial.result().expect("the trial is done"))
}

#[cfg(test)]
mod tests;
