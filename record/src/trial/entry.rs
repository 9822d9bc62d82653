//! What a trial gives its log: one [`Entry`] per message (or flush), in the order the log
//! writes them. The simulation produces entries and never sees the log; [`Entry::write`] is
//! the one place they become messages, so a tick can be inspected (tests) or written (the
//! recorder) alike, and the order of the messages in the file is the order of the entries.

use graspcue_log::trial_log::{MasterSample, TrialLog};
use graspcue_log::LogError;
use graspcue_model::panda::JointVector;
use graspcue_model::teleop::cue::Cue;
use graspcue_model::teleop::device::ArmState;
use graspcue_model::teleop::Vector6;
use nalgebra::Isometry3;

/// The master's joint states of a tick, as its layout logs them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MasterJoints {
    /// The Panda master: joints, velocities and the informative torques it renders.
    Panda {
        q: JointVector,
        qd: JointVector,
        informative_nm: JointVector,
    },
    /// The impedance device: handle pose (position, scaled axis), twist and the cue wrench.
    Impedance {
        pose: Vector6,
        twist: Vector6,
        cue_wrench: Vector6,
    },
}

/// One message of a trial's log (or a flush of the writer), with its log time.
#[derive(Clone, Debug, PartialEq)]
pub enum Entry {
    /// The slave's joint states (and the master's while it moves: `None` during the
    /// autonomous post-grasp motion).
    JointStates {
        stamp_nanos: u64,
        master: Option<MasterJoints>,
        slave: ArmState,
        slave_tau_nm: JointVector,
        opening_m: f64,
    },
    /// `/cost`: a pool candidate's offline cost (`index`), an HG-1 update or the grasp as made
    /// (`None`).
    Cost {
        stamp_nanos: u64,
        index: Option<usize>,
        cost_h: f64,
        gradient_object: Vector6,
        gradient_base: Vector6,
        nearest_m: Vec<f64>,
    },
    /// `/cue` (and its series when `series`), from the hand pose of the tick.
    Cue {
        stamp_nanos: u64,
        cue: Cue,
        world_from_hand: Isometry3<f64>,
        series: bool,
    },
    /// `/operator/intent`.
    Intent {
        stamp_nanos: u64,
        target: Option<usize>,
        stage: &'static str,
        world_from_reference: Isometry3<f64>,
        retargets: u32,
    },
    /// `/tf`: the slave (and the master as its joint states last said), the object, the
    /// operator's target.
    Tf {
        stamp_nanos: u64,
        slave_q: JointVector,
        opening_m: f64,
        master_q: Option<JointVector>,
        world_from_object: Isometry3<f64>,
        world_from_target: Option<Isometry3<f64>>,
    },
    /// `/trial/events`: `kind` is one of `TrialEvent::KIND_*`.
    Event {
        stamp_nanos: u64,
        kind: &'static str,
        detail: String,
        value: f64,
    },
    /// The writer closes its chunk here (at the start and at each phase change, so what is
    /// written survives a crash).
    Flush,
}

impl Entry {
    /// Write this entry into `log`; `object` names the carried object's `/tf` frame.
    pub fn write(&self, log: &mut TrialLog, object: &str) -> Result<(), LogError> {
        match self {
            Entry::JointStates {
                stamp_nanos,
                master,
                slave,
                slave_tau_nm,
                opening_m,
            } => log.joint_states(
                *stamp_nanos,
                master.as_ref().map(|m| match m {
                    MasterJoints::Panda {
                        q,
                        qd,
                        informative_nm,
                    } => MasterSample::Panda {
                        q,
                        qd,
                        informative_nm,
                    },
                    MasterJoints::Impedance {
                        pose,
                        twist,
                        cue_wrench,
                    } => MasterSample::Impedance {
                        pose,
                        twist,
                        cue_wrench,
                    },
                }),
                &slave.q,
                &slave.qd,
                slave_tau_nm,
                *opening_m,
            ),
            Entry::Cost {
                stamp_nanos,
                index,
                cost_h,
                gradient_object,
                gradient_base,
                nearest_m,
            } => log.cost(
                *stamp_nanos,
                *index,
                *cost_h,
                gradient_object,
                gradient_base,
                nearest_m,
            ),
            Entry::Cue {
                stamp_nanos,
                cue,
                world_from_hand,
                series,
            } => log.cue(*stamp_nanos, cue, world_from_hand, *series),
            Entry::Intent {
                stamp_nanos,
                target,
                stage,
                world_from_reference,
                retargets,
            } => log.intent(
                *stamp_nanos,
                *target,
                stage,
                world_from_reference,
                *retargets,
            ),
            Entry::Tf {
                stamp_nanos,
                slave_q,
                opening_m,
                master_q,
                world_from_object,
                world_from_target,
            } => log.tf(
                *stamp_nanos,
                slave_q,
                *opening_m,
                master_q.as_ref(),
                (object, world_from_object),
                world_from_target.as_ref(),
            ),
            Entry::Event {
                stamp_nanos,
                kind,
                detail,
                value,
            } => log.event(*stamp_nanos, kind, detail.clone(), *value),
            Entry::Flush => log.flush(),
        }
    }
}
