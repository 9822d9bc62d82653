//! The trial's state machine: [`Trial`] holds everything the loop carries from tick to tick
//! (built once by [`Trial::new`]: nothing is allocated per tick but the entries' buffer, which
//! is reused) and [`Trial::tick`] advances it by one `dt`. The work common to the phases is
//! here (kinematics at the tick's start, the cue, the logged state, the teleop step); each
//! phase's tick is in its own file: `reach.rs`, `grasp.rs`, `post_grasp.rs`.

use super::entry::{Entry, MasterJoints};
use super::post_grasp::PostGrasp;
use super::targets::{guidance, operator_targets, target_of};
use super::{GraspChoice, Outcome, TrialInput, TrialResult};
use crate::grasps::GraspPlan;
use crate::RecordError;
use graspcue_log::msgs::TrialEvent;
use graspcue_model::panda::{fk, frame_jacobian_into, Data, FrameId, Jacobian, JointVector, Model};
use graspcue_model::teleop::cue::{
    cue_after_fk, secs_of_nanos, Cue, CueLaw, CueMemory, Guidance, Policy,
};
use graspcue_model::teleop::device::{
    cartesian_slave_step, coupling_wrench, impedance_device_step, impedance_feedforward_wrench,
    panda_master_step, track_joints_step, ArmState, CartesianCoupling, DeviceState, Feedforward,
    ImpedanceDevice, JointTracking, WorkspaceMap,
};
use graspcue_model::teleop::motion::PoseReference;
use graspcue_model::teleop::operator::{hand_wrench, Operator, OperatorTask};
use graspcue_model::teleop::{MasterKind, TrialParams, Vector6};
use graspcue_scenario::{Scenario, Task};
use nalgebra::{Isometry3, Vector3};
use rand_chacha::ChaCha8Rng;

/// The master's state (one per trial; the size difference of the variants does not matter).
#[allow(clippy::large_enum_variant)]
pub(super) enum Master {
    Panda {
        state: ArmState,
        data: Box<Data>,
        jac: Jacobian,
        tracking: JointTracking,
        damping: f64,
    },
    Impedance {
        state: DeviceState,
        map: WorkspaceMap,
        device: ImpedanceDevice,
        coupling: CartesianCoupling,
    },
}

/// The phase a trial is in (see [`Trial::phase`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseKind {
    /// Reach-to-grasp: the operator in control, the policy's cues on.
    Reach,
    /// The gripper closes at its real speed; the operator holds the hand where they decided.
    Grasp,
    /// The autonomous post-grasp motion, checked for contact.
    PostGrasp,
    /// The trial has its outcome.
    Done,
}

/// The gripper closing on the grasp the operator chose.
pub(super) struct Closing {
    /// The operator target grasped (pool index, or the pool's size for the intuitive grasp).
    pub(super) index: usize,
    pub(super) target_opening_m: f64,
    /// Where the operator holds the hand: at rest at their reference when they decided.
    pub(super) hold: PoseReference,
}

pub(super) enum Phase {
    Reach,
    Grasp(Closing),
    PostGrasp(PostGrasp),
    Done(Outcome),
}

/// The state at the start of a tick: its index and time, and the slave's hand.
pub(super) struct Now {
    pub(super) k: u64,
    pub(super) t: f64,
    pub(super) stamp: u64,
    pub(super) world_from_tcp: Isometry3<f64>,
    pub(super) slave_twist: Vector6,
}

pub(super) fn tick_nanos(k: u64, dt_nanos: u64) -> u64 {
    k * dt_nanos
}

/// One trial of the teleop loop, advanced one `dt` at a time by [`Trial::tick`].
pub struct Trial<'a> {
    pub(super) scenario: &'a Scenario,
    pub(super) plan: &'a GraspPlan,
    pub(super) policy: Policy,
    pub(super) task: &'a Task,
    pub(super) params: TrialParams,
    pub(super) dt: f64,
    pub(super) dt_nanos: u64,
    pub(super) tf_every: u64,
    pub(super) series_every: u64,
    object_name: String,
    /// The carried object now (it follows the hand in the post-grasp motion).
    pub(super) world_from_object: Isometry3<f64>,
    pub(super) model: Model,
    /// The slave's kinematics (FK at the tick's start, then the dynamics' scratch).
    pub(super) data: Data,
    pub(super) jac_s: Jacobian,
    pub(super) slave: ArmState,
    /// The slave's joint torques of the last step (logged with the next state).
    pub(super) slave_tau: JointVector,
    pub(super) master: Master,
    /// The master's joints as its joint states last said (the Panda master's `/tf`).
    logged_master_q: Option<JointVector>,
    pub(super) guidance: Guidance,
    pub(super) operator: Operator,
    /// The operator's stream (stream 1 of the seed).
    pub(super) rng: ChaCha8Rng,
    memory: CueMemory,
    cue_data: Data,
    /// What the operator feels: the rendered force and the cue's equilibrium, from the last
    /// tick's cue.
    pub(super) felt_force: Vector3<f64>,
    pub(super) felt_torque: Vector3<f64>,
    pub(super) felt_target: Option<usize>,
    /// The gripper's opening, m.
    pub(super) opening: f64,
    pub(super) phase: Phase,
    pub(super) time_to_grasp: Option<f64>,
    pub(super) grasp: Option<GraspChoice>,
    pub(super) hand_path_m: f64,
    pub(super) last_hand: nalgebra::Vector3<f64>,
    /// The next tick's index (after the end: the tick count).
    pub(super) k: u64,
    /// The start entries (offline costs, start event) have been given out.
    started: bool,
    /// What the current tick gives the log.
    pub(super) entries: Vec<Entry>,
}

impl<'a> Trial<'a> {
    /// Everything the loop needs before its first tick: the arms at the scenario's start, the
    /// master of its kind, the guidance and the operator's targets from the plan, the
    /// operator's stream of the seed (stream 1).
    pub fn new(input: &TrialInput<'a>) -> Result<Trial<'a>, RecordError> {
        let scenario = input.scenario;
        let plan = input.plan;
        let setup = &scenario.trial;
        let p = setup.params;
        let dt = p.dt_secs;
        let dt_nanos = (dt * 1e9).round() as u64;
        let tf_every = ((scenario.trial.log.tf_period_secs / dt).round() as u64).max(1);
        let series_every = ((scenario.trial.log.series_period_secs / dt).round() as u64).max(1);
        let task = scenario
            .task
            .as_ref()
            .ok_or_else(|| RecordError::NoTask(scenario.path.clone()))?;
        let object_name = scenario.scene.objects[task.object].name.clone();
        let world_from_object_rest = scenario.scene.objects[task.object].world_from_com;
        let model = Model::panda_with_hand();
        let mut data = Data::new(&model);
        let slave = ArmState::at_rest(scenario.q_start);
        fk(&model, &mut data, &slave.q);
        let world_from_start = data.world_from(FrameId::Tcp).to_isometry();
        let master = match setup.master {
            MasterKind::Panda {
                tracking,
                joint_damping_nm_s_per_rad,
            } => Master::Panda {
                state: ArmState::at_rest(scenario.q_start),
                data: Box::new(Data::new(&model)),
                jac: Jacobian::zeros(),
                tracking,
                damping: joint_damping_nm_s_per_rad,
            },
            MasterKind::Impedance { device, coupling } => Master::Impedance {
                state: DeviceState::home(),
                map: WorkspaceMap {
                    world_from_home: world_from_start,
                    scale: device.workspace_scale,
                },
                device,
                coupling,
            },
        };
        let guidance = guidance(scenario, plan);
        let (targets, first) = operator_targets(scenario, plan, &world_from_start);
        if targets.is_empty() {
            return Err(RecordError::NoCandidate {
                path: scenario.path.clone(),
                object: object_name,
            });
        }
        let operator_task = OperatorTask {
            // The grasp alternatives a person weighs: the scenario's named grasps on the object
            // (one when the policy's guidance names the target from the start, P8/P9).
            choices: if matches!(input.policy.law, CueLaw::Guide(_)) {
                1
            } else {
                scenario
                    .grasps
                    .iter()
                    .filter(|g| g.object == task.object)
                    .count()
                    .max(1)
            },
            zero_force_means_arrived: matches!(input.policy.law, CueLaw::Hg2(_)),
            open_width_m: p.open_width_m,
        };
        let operator = Operator::new(
            setup.operator,
            operator_task,
            targets,
            first,
            world_from_start,
            dt,
        );
        let rng = graspcue_scenario::rng::rng(input.seed, graspcue_scenario::rng::Stream::Trial);
        let cue_data = Data::new(&model);
        Ok(Trial {
            scenario,
            plan,
            policy: input.policy,
            task,
            params: p,
            dt,
            dt_nanos,
            tf_every,
            series_every,
            object_name,
            world_from_object: world_from_object_rest,
            model,
            data,
            jac_s: Jacobian::zeros(),
            slave,
            slave_tau: JointVector::zeros(),
            master,
            logged_master_q: None,
            guidance,
            operator,
            rng,
            memory: CueMemory::default(),
            cue_data,
            felt_force: Vector3::zeros(),
            felt_torque: Vector3::zeros(),
            felt_target: None,
            opening: p.open_width_m,
            phase: Phase::Reach,
            time_to_grasp: None,
            grasp: None,
            hand_path_m: 0.0,
            last_hand: world_from_start.translation.vector,
            k: 0,
            started: false,
            entries: Vec::new(),
        })
    }

    /// Advance one `dt` from the state at `t_k = k dt`: the entries of the tick, in the order
    /// the log writes them (the first tick's begin with the pool's offline costs and the start
    /// event; the last one's end with the outcome's events). A finished trial gives nothing.
    /// On an error the tick is cut short; [`Trial::entries`] still holds what it gave before.
    pub fn tick(&mut self) -> Result<&[Entry], RecordError> {
        self.begin();
        if matches!(self.phase, Phase::Done(_)) {
            return Ok(&self.entries);
        }
        let now = self.sense();
        match self.phase {
            Phase::Reach => self.reach_tick(&now)?,
            Phase::Grasp(_) => self.grasp_tick(&now)?,
            Phase::PostGrasp(_) => self.post_grasp_tick(&now)?,
            Phase::Done(_) => unreachable!("checked above"),
        }
        if !matches!(self.phase, Phase::Done(_)) {
            self.k += 1;
        }
        Ok(&self.entries)
    }

    /// Stop the trial before the next tick (Ctrl-C): it ends as [`Outcome::Interrupted`] at
    /// the state it has reached; the entries say so (the end event). A finished trial is left
    /// as it is and gives nothing.
    pub fn interrupt(&mut self) -> &[Entry] {
        self.begin();
        if !matches!(self.phase, Phase::Done(_)) {
            self.end(self.k, Outcome::Interrupted);
        }
        &self.entries
    }

    /// What the last [`Trial::tick`] or [`Trial::interrupt`] gave the log.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    pub fn phase(&self) -> PhaseKind {
        match self.phase {
            Phase::Reach => PhaseKind::Reach,
            Phase::Grasp(_) => PhaseKind::Grasp,
            Phase::PostGrasp(_) => PhaseKind::PostGrasp,
            Phase::Done(_) => PhaseKind::Done,
        }
    }

    /// The outcome, once the trial is done.
    pub fn outcome(&self) -> Option<&Outcome> {
        match &self.phase {
            Phase::Done(o) => Some(o),
            _ => None,
        }
    }

    /// Ticks run so far (the index of the next one).
    pub fn ticks(&self) -> u64 {
        self.k
    }

    /// The gripper's opening now, m.
    pub fn opening_m(&self) -> f64 {
        self.opening
    }

    /// The slave arm's state now.
    pub fn slave(&self) -> &ArmState {
        &self.slave
    }

    /// The name of the carried object (its `/tf` frame).
    pub fn object_name(&self) -> &str {
        &self.object_name
    }

    /// What the trial produced, once it is done.
    pub fn result(&self) -> Option<TrialResult> {
        Some(TrialResult {
            outcome: self.outcome()?.clone(),
            time_to_grasp_secs: self.time_to_grasp,
            sim_secs: self.k as f64 * self.dt,
            grasp: self.grasp.clone(),
            retargets: self.operator.retargets(),
            hand_path_m: self.hand_path_m,
            ticks: self.k,
        })
    }

    /// Clear the entries for a new tick; before the first, the offline costs of the pool on
    /// `/cost` and the start event.
    fn begin(&mut self) {
        self.entries.clear();
        if self.started {
            return;
        }
        self.started = true;
        for (i, e) in self.plan.evaluations.iter().enumerate() {
            if let Some(e) = e {
                self.entries.push(Entry::Cost {
                    stamp_nanos: 0,
                    index: Some(i),
                    cost_h: e.cost_h,
                    gradient_object: e.gradient_object,
                    gradient_base: e.gradient_base,
                    nearest_m: e.nearest_seed_distance_m.clone(),
                });
            }
        }
        let detail = format!(
            "policy {} master {} target {}",
            self.policy.id,
            self.scenario.trial.master.as_str(),
            self.operator.target_index().unwrap_or(0)
        );
        self.event(0, TrialEvent::KIND_START, detail, 0.0);
        self.entries.push(Entry::Flush);
    }

    /// Kinematics of the slave (and the Panda master) at the start of the tick.
    fn sense(&mut self) -> Now {
        let k = self.k;
        fk(&self.model, &mut self.data, &self.slave.q);
        frame_jacobian_into(&self.data, FrameId::Tcp, &mut self.jac_s);
        let world_from_tcp = self.data.world_from(FrameId::Tcp).to_isometry();
        let slave_twist: Vector6 = self.jac_s * self.slave.qd;
        if let Master::Panda {
            state, data, jac, ..
        } = &mut self.master
        {
            fk(&self.model, data, &state.q);
            frame_jacobian_into(data, FrameId::Tcp, jac);
        }
        Now {
            k,
            t: k as f64 * self.dt,
            stamp: tick_nanos(k, self.dt_nanos),
            world_from_tcp,
            slave_twist,
        }
    }

    /// The cue of `policy` from the arm it acts on (the Panda master, or the slave under the
    /// impedance device), at the tick's log time. The arm's FK was run by [`Trial::sense`]:
    /// `cue_after_fk` is `cue_at` without running it again.
    pub(super) fn cue(&mut self, now: &Now, policy: &Policy) -> Cue {
        let (q, qd, arm_data) = match &self.master {
            Master::Panda { state, data, .. } => (state.q, state.qd, &**data),
            Master::Impedance { .. } => (self.slave.q, self.slave.qd, &self.data),
        };
        cue_after_fk(
            &self.model,
            arm_data,
            &mut self.cue_data,
            policy,
            &self.guidance,
            &mut self.memory,
            secs_of_nanos(now.stamp),
            &q,
            &qd,
        )
    }

    /// The master's joint states with this tick's `cue` (the master moves: reach and grasp).
    fn master_joints(&self, cue: &Cue) -> MasterJoints {
        match &self.master {
            Master::Panda { state, .. } => MasterJoints::Panda {
                q: state.q,
                qd: state.qd,
                informative_nm: cue.torques_nm,
            },
            Master::Impedance { state, .. } => {
                let r = state.rotation.scaled_axis();
                MasterJoints::Impedance {
                    pose: Vector6::new(
                        state.position_m.x,
                        state.position_m.y,
                        state.position_m.z,
                        r.x,
                        r.y,
                        r.z,
                    ),
                    twist: state.twist(),
                    cue_wrench: cue.wrench,
                }
            }
        }
    }

    /// The joint states at `t_k`: the master's with `cue` while it moves (`None`: it stands
    /// still during the post-grasp motion and its states are not repeated there).
    pub(super) fn log_joint_states(&mut self, now: &Now, cue: Option<&Cue>) {
        let master = cue.map(|c| self.master_joints(c));
        if let Some(MasterJoints::Panda { q, .. }) = master {
            self.logged_master_q = Some(q);
        }
        self.entries.push(Entry::JointStates {
            stamp_nanos: now.stamp,
            master,
            slave: self.slave,
            slave_tau_nm: self.slave_tau,
            opening_m: self.opening,
        });
    }

    /// `/tf` at its rate: the slave at `t_k`, the master as its joint states last said, the
    /// object, the operator's target.
    pub(super) fn log_tf(&mut self, now: &Now) {
        if !now.k.is_multiple_of(self.tf_every) {
            return;
        }
        let target = self
            .operator
            .target_index()
            .and_then(|i| target_of(self.scenario, self.plan, i))
            .map(|(pose, _)| pose);
        self.entries.push(Entry::Tf {
            stamp_nanos: now.stamp,
            slave_q: self.slave.q,
            opening_m: self.opening,
            master_q: self.logged_master_q,
            world_from_object: self.world_from_object,
            world_from_target: target,
        });
    }

    pub(super) fn event(
        &mut self,
        stamp_nanos: u64,
        kind: &'static str,
        detail: String,
        value: f64,
    ) {
        self.entries.push(Entry::Event {
            stamp_nanos,
            kind,
            detail,
            value,
        });
    }

    /// The teleop step of reach and grasp: the master under the operator's hand (toward
    /// `reference`, with `noise`) and the `cue`, the slave under the coupling.
    pub(super) fn teleop_step(
        &mut self,
        now: &Now,
        reference: &PoseReference,
        noise: Vector6,
        cue: &Cue,
    ) -> Result<(), RecordError> {
        let operator = self.operator.params();
        match &mut self.master {
            Master::Panda {
                state,
                data,
                jac,
                tracking,
                damping,
            } => {
                let tcp_m = data.world_from(FrameId::Tcp).to_isometry();
                let twist_m: Vector6 = *jac * state.qd;
                let w = hand_wrench(operator, reference, &tcp_m, &twist_m) + noise;
                let feedforward = Feedforward {
                    velocity: reference.velocity,
                    acceleration: reference.acceleration,
                    gain: operator.internal_model_gain,
                };
                panda_master_step(
                    &self.model,
                    data,
                    state,
                    jac,
                    &cue.torques_nm,
                    &w,
                    &feedforward,
                    operator.hand_mass_kg,
                    *damping,
                    self.dt,
                )?;
                self.slave_tau = track_joints_step(
                    &self.model,
                    &mut self.data,
                    &mut self.slave,
                    state,
                    &JointVector::zeros(),
                    tracking,
                    self.dt,
                )?;
            }
            Master::Impedance {
                state,
                map,
                device,
                coupling,
            } => {
                let target = map.world_from_device_target(&state.pose());
                let f_s = coupling_wrench(
                    coupling,
                    &target,
                    &map.world_twist(&state.twist()),
                    &now.world_from_tcp,
                    &now.slave_twist,
                );
                let reference_device = PoseReference {
                    world_from_ref: map.device_from_world(&reference.world_from_ref),
                    velocity: map.device_twist(&reference.velocity),
                    acceleration: map.device_twist(&reference.acceleration),
                };
                let feedforward = Feedforward {
                    velocity: reference_device.velocity,
                    acceleration: reference_device.acceleration,
                    gain: operator.internal_model_gain,
                };
                let w = hand_wrench(operator, &reference_device, &state.pose(), &state.twist())
                    + impedance_feedforward_wrench(device, &feedforward)
                    + noise;
                impedance_device_step(
                    device,
                    state,
                    &w,
                    &(-f_s),
                    &cue.wrench,
                    operator.hand_mass_kg,
                    self.dt,
                );
                self.slave_tau = cartesian_slave_step(
                    &self.model,
                    &mut self.data,
                    &mut self.slave,
                    &self.jac_s,
                    &f_s,
                    &self.scenario.q_start,
                    coupling,
                    self.dt,
                )?;
            }
        }
        Ok(())
    }

    /// The trial ends with `outcome` at tick `k_end` (its log time and the sim time): the
    /// outcome's event (success, timeout) and the end event.
    pub(super) fn end(&mut self, k_end: u64, outcome: Outcome) {
        let end_stamp = tick_nanos(k_end, self.dt_nanos);
        let secs = k_end as f64 * self.dt;
        match &outcome {
            Outcome::Success => {
                self.event(end_stamp, TrialEvent::KIND_SUCCESS, String::new(), secs)
            }
            Outcome::Timeout => {
                self.event(end_stamp, TrialEvent::KIND_TIMEOUT, String::new(), secs)
            }
            _ => {}
        }
        self.event(
            end_stamp,
            TrialEvent::KIND_END,
            outcome.as_str().to_string(),
            secs,
        );
        self.k = k_end;
        self.phase = Phase::Done(outcome);
    }
}
