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

use crate::grasps::GraspPlan;
use crate::RecordError;
use graspcue_log::mcap_write::{WriteSummary, WriterOptions};
use graspcue_log::msgs::TrialEvent;
use graspcue_log::trial_log::{MasterLayout, MasterSample, TrialLog};
use graspcue_model::contact::{Contact, ContactChecker};
use graspcue_model::evaluate::GraspClass;
use graspcue_model::panda::{fk, frame_jacobian_into, Data, FrameId, Jacobian, JointVector, Model};
use graspcue_model::teleop::cue::{
    cue_after_fk, secs_of_nanos, CueLaw, CueMemory, Guidance, PlannedGrasp, Policy,
};
use graspcue_model::teleop::device::{
    cartesian_slave_step, coupling_wrench, impedance_device_step, impedance_feedforward_wrench,
    panda_master_step, track_joints_step, ArmState, DeviceState, Feedforward, JointTracking,
    WorkspaceMap,
};
use graspcue_model::teleop::motion::PoseReference;
use graspcue_model::teleop::operator::{
    hand_wrench, Decision, Operator, OperatorTarget, OperatorTask, Percept,
};
use graspcue_model::teleop::{MasterKind, Vector6};
use graspcue_scenario::Scenario;
use nalgebra::Isometry3;
use std::path::Path;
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

/// The classified candidates of the carried object, as the cue laws see them.
pub fn guidance(scenario: &Scenario, plan: &GraspPlan) -> Guidance {
    let pool: Vec<PlannedGrasp> = plan
        .candidates
        .iter()
        .enumerate()
        .map(|(i, c)| PlannedGrasp {
            world_from_grasp: c.world_from_grasp,
            world_from_pregrasp: c.world_from_pregrasp,
            score: c.score,
            opening_m: c.opening_m,
            object: c.object,
            class: plan.classes.get(i).copied().unwrap_or(GraspClass::Unknown),
            evaluation: plan.evaluations[i].clone(),
        })
        .collect();
    Guidance::build(scenario.hg1_task(), &pool)
}

/// The operator's targets: the carried object's pool candidates (`index` = pool index) and,
/// when the scenario names an intuitive grasp, that grasp itself (`index` = the pool's size): a
/// person without cues grasps where intuition says, whether or not the planner proposed it.
/// The first target is the intuitive grasp, else the candidate nearest the hand.
pub fn operator_targets(
    scenario: &Scenario,
    plan: &GraspPlan,
    world_from_hand: &Isometry3<f64>,
) -> (Vec<OperatorTarget>, usize) {
    let object = scenario.task.as_ref().map(|t| t.object);
    let mut targets: Vec<OperatorTarget> = plan
        .candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| object.is_none() || c.object == object)
        .map(|(i, c)| OperatorTarget {
            index: i,
            world_from_grasp: c.world_from_grasp,
            opening_m: c.opening_m,
        })
        .collect();
    if let Some(g) = intuitive_grasp(scenario) {
        targets.push(OperatorTarget {
            index: plan.candidates.len(),
            world_from_grasp: scenario.scene.objects[g.object].world_from_com * g.com_from_grasp,
            opening_m: g.opening_m,
        });
        return (targets.clone(), targets.len() - 1);
    }
    let first = targets
        .iter()
        .enumerate()
        .min_by(|(_, a), (_, b)| {
            let da =
                (a.world_from_grasp.translation.vector - world_from_hand.translation.vector).norm();
            let db =
                (b.world_from_grasp.translation.vector - world_from_hand.translation.vector).norm();
            da.total_cmp(&db)
        })
        .map(|(k, _)| k)
        .unwrap_or(0);
    (targets, first)
}

/// The scenario's intuitive grasp (`[operator] intuitive_grasp`), if named.
pub fn intuitive_grasp(scenario: &Scenario) -> Option<&graspcue_scenario::NamedGrasp> {
    scenario
        .trial
        .intuitive_grasp
        .and_then(|g| scenario.grasps.get(g))
}

/// The pose and closing width of an operator target `index` (see [`operator_targets`]).
fn target_of(scenario: &Scenario, plan: &GraspPlan, index: usize) -> Option<(Isometry3<f64>, f64)> {
    match plan.candidates.get(index) {
        Some(c) => Some((c.world_from_grasp, c.opening_m)),
        None => intuitive_grasp(scenario).map(|g| {
            (
                scenario.scene.objects[g.object].world_from_com * g.com_from_grasp,
                g.opening_m,
            )
        }),
    }
}

/// The offline cost and class of an operator target: a pool candidate's from the plan; the
/// intuitive grasp's evaluated like the pool and classed against the pool's median.
fn target_class(
    scenario: &Scenario,
    plan: &GraspPlan,
    index: usize,
) -> Result<(f64, GraspClass), RecordError> {
    if index < plan.candidates.len() {
        let h = plan.evaluations[index]
            .as_ref()
            .map(|e| if e.reachable { e.cost_h } else { f64::INFINITY })
            .unwrap_or(f64::NAN);
        return Ok((
            h,
            plan.classes
                .get(index)
                .copied()
                .unwrap_or(GraspClass::Unknown),
        ));
    }
    let Some(g) = intuitive_grasp(scenario) else {
        return Ok((f64::NAN, GraspClass::Unknown));
    };
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let h = match scenario.evaluate_grasp(&model, &mut data, &g.com_from_grasp, g.opening_m) {
        Some(Ok(e)) if e.path.reachable() => e.cost.total,
        Some(Ok(_)) => f64::INFINITY,
        Some(Err(e)) => return Err(RecordError::Scene(e.to_string())),
        None => f64::NAN,
    };
    let mut costs = crate::grasps::class_costs(&plan.evaluations);
    costs.push(Some(h));
    let classes = graspcue_model::evaluate::classify(&costs);
    Ok((h, classes.last().copied().unwrap_or(GraspClass::Unknown)))
}

/// The master's state (one per trial; the size difference of the variants does not matter).
#[allow(clippy::large_enum_variant)]
enum Master {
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
        device: graspcue_model::teleop::device::ImpedanceDevice,
        coupling: graspcue_model::teleop::device::CartesianCoupling,
    },
}

enum Phase {
    Reach,
    Closing { index: usize, target_opening_m: f64 },
    PostGrasp(PostGrasp),
}

struct PostGrasp {
    start_secs: f64,
    dt_secs: f64,
    path_q: Vec<JointVector>,
    tcp_from_com: Isometry3<f64>,
    checker: ContactChecker,
    nearest_m: Vec<f64>,
    next_check_secs: f64,
    checks: usize,
}

impl PostGrasp {
    /// The planned configuration and velocity at `tau` seconds into the motion.
    fn desired(&self, tau: f64) -> ArmState {
        let n = self.path_q.len();
        let x = (tau / self.dt_secs).max(0.0);
        let k = (x.floor() as usize).min(n - 1);
        if k + 1 >= n {
            return ArmState::at_rest(self.path_q[n - 1]);
        }
        let frac = x - k as f64;
        let step = self.path_q[k + 1] - self.path_q[k];
        ArmState {
            q: self.path_q[k] + step * frac,
            qd: step / self.dt_secs,
        }
    }

    fn end_secs(&self) -> f64 {
        self.start_secs + self.dt_secs * (self.path_q.len().saturating_sub(1)) as f64
    }
}

fn tick_nanos(k: u64, dt_nanos: u64) -> u64 {
    k * dt_nanos
}

fn log_err(e: graspcue_log::LogError) -> RecordError {
    RecordError::Log(e.to_string())
}

/// Settling time after the post-grasp motion ends, s.
const SETTLE_SECS: f64 = 0.2;

/// Run one trial, writing every tick into `log`. `stop` is polled every tick (Ctrl-C): when
/// set, the trial ends as [`Outcome::Interrupted`] and the log stays valid.
pub fn run_trial(
    input: &TrialInput<'_>,
    log: &mut TrialLog,
    stop: &AtomicBool,
) -> Result<TrialResult, RecordError> {
    let scenario = input.scenario;
    let plan = input.plan;
    let setup = &scenario.trial;
    let p = setup.params;
    let dt = p.dt_secs;
    let dt_nanos = (dt * 1e9).round() as u64;
    let tf_every = ((scenario.trial.log.tf_period_secs / dt).round() as u64).max(1);
    let series_every = ((scenario.trial.log.series_period_secs / dt).round() as u64).max(1);
    let task = scenario.task.as_ref().ok_or_else(|| {
        RecordError::Scene(format!(
            "{}: a trial needs a [task] (the post-grasp motion)",
            scenario.path.display()
        ))
    })?;
    let object_name = scenario.scene.objects[task.object].name.clone();
    let world_from_object_rest = scenario.scene.objects[task.object].world_from_com;
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let mut slave = ArmState::at_rest(scenario.q_start);
    let mut jac_s = Jacobian::zeros();
    fk(&model, &mut data, &slave.q);
    let world_from_start = data.world_from(FrameId::Tcp).to_isometry();
    let mut master = match setup.master {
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
        return Err(RecordError::Scene(format!(
            "{}: the pool has no candidate on {object_name:?}",
            scenario.path.display()
        )));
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
    let mut operator = Operator::new(
        setup.operator,
        operator_task,
        targets,
        first,
        world_from_start,
        dt,
    );
    let mut rng = graspcue_scenario::rng::rng(input.seed, graspcue_scenario::rng::Stream::Trial);
    let mut memory = CueMemory::default();
    let mut cue_data = Data::new(&model);
    let mut felt_force = nalgebra::Vector3::zeros();
    let mut felt_target: Option<usize> = None;
    let mut opening = p.open_width_m;
    let mut phase = Phase::Reach;
    let mut slave_tau = JointVector::zeros();
    let mut time_to_grasp = None;
    let mut grasp: Option<GraspChoice> = None;
    let mut hand_path_m = 0.0;
    let mut last_hand = world_from_start.translation.vector;
    let mut world_from_object = world_from_object_rest;
    let mut hold: Option<PoseReference> = None;

    // Offline costs of the pool on /cost, and the start event.
    for (i, e) in plan.evaluations.iter().enumerate() {
        if let Some(e) = e {
            log.cost(
                0,
                Some(i),
                e.cost_h,
                &e.gradient_object,
                &e.gradient_base,
                &e.nearest_seed_distance_m,
            )
            .map_err(log_err)?;
        }
    }
    log.event(
        0,
        TrialEvent::KIND_START,
        format!(
            "policy {} master {} target {}",
            input.policy.id,
            setup.master.as_str(),
            operator.target_index().unwrap_or(0)
        ),
        0.0,
    )
    .map_err(log_err)?;
    log.flush().map_err(log_err)?;

    let mut logged_master_q: Option<JointVector> = None;
    let mut k: u64 = 0;
    let outcome = loop {
        let t = k as f64 * dt;
        let stamp = tick_nanos(k, dt_nanos);
        if stop.load(Ordering::Relaxed) {
            break Outcome::Interrupted;
        }
        // Kinematics of the slave (and the Panda master) at the start of the tick.
        fk(&model, &mut data, &slave.q);
        frame_jacobian_into(&data, FrameId::Tcp, &mut jac_s);
        let world_from_tcp = data.world_from(FrameId::Tcp).to_isometry();
        let slave_twist: Vector6 = jac_s * slave.qd;
        if let Master::Panda {
            state,
            data: dm,
            jac,
            ..
        } = &mut master
        {
            fk(&model, dm, &state.q);
            frame_jacobian_into(dm, FrameId::Tcp, jac);
        }
        let in_reach = matches!(phase, Phase::Reach);
        if in_reach && t >= p.timeout_secs {
            break Outcome::Timeout;
        }
        // The cue, from the arm it acts on, at the tick's log time.
        let cue = {
            // The arm's FK was run above (the Panda master's into its own data, the slave's
            // into `data`): `cue_after_fk` is `cue_at` without running it again.
            let (q, qd, arm_data) = match &master {
                Master::Panda {
                    state, data: dm, ..
                } => (state.q, state.qd, &**dm),
                Master::Impedance { .. } => (slave.q, slave.qd, &data),
            };
            let policy = if in_reach {
                input.policy
            } else {
                Policy {
                    law: CueLaw::None,
                    ..input.policy
                }
            };
            cue_after_fk(
                &model,
                arm_data,
                &mut cue_data,
                &policy,
                &guidance,
                &mut memory,
                secs_of_nanos(stamp),
                &q,
                &qd,
            )
        };
        // The operator.
        let (reference, decision) = match (&phase, hold) {
            (Phase::Reach, _) => operator.step(
                Percept {
                    time_secs: t,
                    world_from_hand: world_from_tcp,
                    hand_twist: slave_twist,
                    cue_force_n: felt_force,
                    cue_target: felt_target,
                },
                dt,
                &mut rng,
            ),
            (_, Some(h)) => (h, Decision::Continue),
            (_, None) => (PoseReference::at_rest(world_from_tcp), Decision::Continue),
        };
        let noise = operator.motor_noise(dt, &mut rng);
        // Log the state at t_k and what was computed from it.
        let master_sample_pose;
        let master_sample_twist;
        let informative = cue.torques_nm;
        let master_sample = match &master {
            Master::Panda { state, .. } => MasterSample::Panda {
                q: &state.q,
                qd: &state.qd,
                informative_nm: &informative,
            },
            Master::Impedance { state, .. } => {
                let r = state.rotation.scaled_axis();
                master_sample_pose = Vector6::new(
                    state.position_m.x,
                    state.position_m.y,
                    state.position_m.z,
                    r.x,
                    r.y,
                    r.z,
                );
                master_sample_twist = state.twist();
                MasterSample::Impedance {
                    pose: &master_sample_pose,
                    twist: &master_sample_twist,
                    cue_wrench: &cue.wrench,
                }
            }
        };
        // The master is frozen during the autonomous post-grasp motion: its states are not
        // repeated there.
        let master_moves = !matches!(phase, Phase::PostGrasp(_));
        if let (true, Master::Panda { state, .. }) = (master_moves, &master) {
            logged_master_q = Some(state.q);
        }
        log.joint_states(
            stamp,
            master_moves.then_some(master_sample),
            &slave.q,
            &slave.qd,
            &slave_tau,
            opening,
        )
        .map_err(log_err)?;
        if in_reach {
            let series_tick = k.is_multiple_of(series_every);
            // HG-1 updates its cost every tick: each update on /cost.
            if let Some((h, gradient_object, gradient_base)) = &cue.cost {
                log.cost(stamp, None, *h, gradient_object, gradient_base, &[])
                    .map_err(log_err)?;
            }
            log.cue(stamp, &cue, &world_from_tcp, series_tick)
                .map_err(log_err)?;
            if series_tick {
                log.intent(
                    stamp,
                    operator.target_index(),
                    operator.stage().as_str(),
                    &reference.world_from_ref,
                    operator.retargets(),
                )
                .map_err(log_err)?;
            }
        }
        if let Phase::PostGrasp(pg) = &phase {
            world_from_object = world_from_tcp * pg.tcp_from_com;
        }
        if k.is_multiple_of(tf_every) {
            // The master's frames as its joint states last said (it is not logged, and stands
            // still, after the grasp).
            let master_q = logged_master_q;
            let target = operator
                .target_index()
                .and_then(|i| target_of(scenario, plan, i))
                .map(|(pose, _)| pose);
            log.tf(
                stamp,
                &slave.q,
                opening,
                master_q.as_ref(),
                (&object_name, &world_from_object),
                target.as_ref(),
            )
            .map_err(log_err)?;
        }
        match decision {
            Decision::Retarget { from, to, reason } => {
                log.event(
                    stamp,
                    TrialEvent::KIND_RETARGET,
                    format!("{from} -> {to} ({reason:?})"),
                    to as f64,
                )
                .map_err(log_err)?;
            }
            Decision::Grasp { index } => {
                time_to_grasp = Some(t);
                hold = Some(PoseReference::at_rest(reference.world_from_ref));
                let target_opening_m = target_of(scenario, plan, index)
                    .map_or(opening, |(_, w)| w)
                    .min(opening);
                log.event(
                    stamp,
                    TrialEvent::KIND_GRASP,
                    format!("candidate {index}"),
                    index as f64,
                )
                .map_err(log_err)?;
                log.flush().map_err(log_err)?;
                phase = Phase::Closing {
                    index,
                    target_opening_m,
                };
            }
            Decision::Continue => {}
        }
        if in_reach {
            hand_path_m += (world_from_tcp.translation.vector - last_hand).norm();
            last_hand = world_from_tcp.translation.vector;
        }

        // Dynamics: the master under the hand and the cue, the slave under the coupling (or
        // the post-grasp tracking).
        let post = matches!(phase, Phase::PostGrasp(_));
        let master_holds = !post;
        match &mut master {
            Master::Panda {
                state,
                data: dm,
                jac,
                tracking,
                damping,
            } => {
                if master_holds {
                    let tcp_m = dm.world_from(FrameId::Tcp).to_isometry();
                    let twist_m: Vector6 = *jac * state.qd;
                    let w = hand_wrench(operator.params(), &reference, &tcp_m, &twist_m) + noise;
                    let feedforward = Feedforward {
                        velocity: reference.velocity,
                        acceleration: reference.acceleration,
                        gain: operator.params().internal_model_gain,
                    };
                    panda_master_step(
                        &model,
                        dm,
                        state,
                        jac,
                        &cue.torques_nm,
                        &w,
                        &feedforward,
                        operator.params().hand_mass_kg,
                        *damping,
                        dt,
                    )?;
                }
                if !post {
                    slave_tau = track_joints_step(
                        &model,
                        &mut data,
                        &mut slave,
                        state,
                        &JointVector::zeros(),
                        tracking,
                        dt,
                    )?;
                }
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
                    &world_from_tcp,
                    &slave_twist,
                );
                if master_holds {
                    let reference_device = PoseReference {
                        world_from_ref: map.device_from_world(&reference.world_from_ref),
                        velocity: map.device_twist(&reference.velocity),
                        acceleration: map.device_twist(&reference.acceleration),
                    };
                    let feedforward = Feedforward {
                        velocity: reference_device.velocity,
                        acceleration: reference_device.acceleration,
                        gain: operator.params().internal_model_gain,
                    };
                    let w = hand_wrench(
                        operator.params(),
                        &reference_device,
                        &state.pose(),
                        &state.twist(),
                    ) + impedance_feedforward_wrench(device, &feedforward)
                        + noise;
                    impedance_device_step(
                        device,
                        state,
                        &w,
                        &(-f_s),
                        &cue.wrench,
                        operator.params().hand_mass_kg,
                        dt,
                    );
                }
                if !post {
                    slave_tau = cartesian_slave_step(
                        &model,
                        &mut data,
                        &mut slave,
                        &jac_s,
                        &f_s,
                        &scenario.q_start,
                        coupling,
                        dt,
                    )?;
                }
            }
        }
        // What the operator feels next tick: the rendered force, and where a cue with an
        // equilibrium leads (HG-2's and P8/P9's target; HG-1's gradient has none).
        felt_force = cue.wrench.fixed_rows::<3>(0).into_owned();
        felt_target = match input.policy.law {
            CueLaw::Hg2(_) | CueLaw::Guide(_) if cue.wrench != Vector6::zeros() => cue.target,
            _ => None,
        };

        // Phase logic after the step.
        let t_next = t + dt;
        match &mut phase {
            Phase::Reach => {}
            Phase::Closing {
                index,
                target_opening_m,
            } => {
                opening = (opening - p.gripper_speed_m_per_s * dt).max(*target_opening_m);
                if opening <= *target_opening_m + 1e-12 {
                    let index = *index;
                    fk(&model, &mut data, &slave.q);
                    let world_from_hand = data.world_from(FrameId::Tcp).to_isometry();
                    let com_from_grasp = world_from_object_rest.inverse() * world_from_hand;
                    let eval = graspcue_model::evaluate::evaluate_grasp(
                        &model,
                        &mut data,
                        &scenario.scene,
                        &graspcue_model::evaluate::TaskMotion {
                            object: task.object,
                            trajectory: &task.trajectory,
                            dt_secs: task.dt_secs,
                        },
                        &com_from_grasp,
                        opening,
                        &scenario.cost,
                        &slave.q,
                    )
                    .map_err(|e| RecordError::Scene(e.to_string()))?;
                    let stamp_next = tick_nanos(k + 1, dt_nanos);
                    log.cost(
                        stamp_next,
                        None,
                        eval.cost.total,
                        &eval.cost.gradient_object,
                        &eval.cost.gradient_base,
                        &eval.cost.nearest_seed_distance_m,
                    )
                    .map_err(log_err)?;
                    let (offline, class) = target_class(scenario, plan, index)?;
                    grasp = Some(GraspChoice {
                        rank: (index < plan.candidates.len()).then_some(index),
                        object: object_name.clone(),
                        class,
                        cost_h: offline,
                        actual_cost_h: eval.cost.total,
                        com_from_grasp,
                    });
                    if !eval.path.reachable() {
                        log.event(
                            stamp_next,
                            TrialEvent::KIND_IK_FAILURE,
                            format!("{:?}", eval.path.issues.first()),
                            t_next,
                        )
                        .map_err(log_err)?;
                        k += 1;
                        break Outcome::IkFailure;
                    }
                    phase = Phase::PostGrasp(PostGrasp {
                        start_secs: t_next,
                        dt_secs: task.dt_secs,
                        path_q: eval.path.q,
                        tcp_from_com: com_from_grasp.inverse(),
                        checker: ContactChecker::new(
                            &model,
                            &scenario.scene,
                            Some(&scenario.scene.objects[task.object]),
                            opening,
                        ),
                        nearest_m: vec![f64::INFINITY; scenario.scene.obstacles.len()],
                        next_check_secs: t_next,
                        checks: 0,
                    });
                    log.flush().map_err(log_err)?;
                }
            }
            Phase::PostGrasp(pg) => {
                let tau = t_next - pg.start_secs;
                let desired = pg.desired(tau);
                slave_tau = track_joints_step(
                    &model,
                    &mut data,
                    &mut slave,
                    &desired,
                    &JointVector::zeros(),
                    &JointTracking::default(),
                    dt,
                )?;
                if t_next + 1e-12 >= pg.next_check_secs {
                    pg.next_check_secs += p.contact_check_period_secs;
                    fk(&model, &mut data, &slave.q);
                    let com = data.world_from(FrameId::Tcp).to_isometry() * pg.tcp_from_com;
                    let hit = pg.checker.check(
                        &model,
                        &mut data,
                        &slave.q,
                        &com,
                        pg.checks,
                        t_next,
                        &mut pg.nearest_m,
                    );
                    pg.checks += 1;
                    if let Some(c) = hit {
                        let stamp_next = tick_nanos(k + 1, dt_nanos);
                        log.event(
                            stamp_next,
                            TrialEvent::KIND_COLLISION,
                            format!("{} with {} (depth {:.4} m)", c.link, c.obstacle, c.depth_m),
                            t_next,
                        )
                        .map_err(log_err)?;
                        k += 1;
                        break Outcome::Collision(c);
                    }
                }
                if t_next >= pg.end_secs() + SETTLE_SECS {
                    k += 1;
                    break Outcome::Success;
                }
            }
        }
        k += 1;
    };
    let end_stamp = tick_nanos(k, dt_nanos);
    match &outcome {
        Outcome::Success => log
            .event(
                end_stamp,
                TrialEvent::KIND_SUCCESS,
                String::new(),
                k as f64 * dt,
            )
            .map_err(log_err)?,
        Outcome::Timeout => log
            .event(
                end_stamp,
                TrialEvent::KIND_TIMEOUT,
                String::new(),
                k as f64 * dt,
            )
            .map_err(log_err)?,
        _ => {}
    }
    log.event(
        end_stamp,
        TrialEvent::KIND_END,
        outcome.as_str().to_string(),
        k as f64 * dt,
    )
    .map_err(log_err)?;
    Ok(TrialResult {
        outcome,
        time_to_grasp_secs: time_to_grasp,
        sim_secs: k as f64 * dt,
        grasp,
        retargets: operator.retargets(),
        hand_path_m,
        ticks: k,
    })
}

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
    )
    .map_err(log_err)?;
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
    let summary = log.finish().map_err(log_err)?;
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
