//! TEMPORARY (removed in the next commit): the loop as it was before the `Trial` state machine,
//! one function, kept only so that `tests::same_log_as_the_function_it_replaces` can compare
//! the two byte for byte on the cases the golden logs do not cover. `stop_at_tick` stands in
//! for a stop flag set before that tick.
#![allow(clippy::all)]

use super::targets::{guidance, operator_targets, target_class, target_of};
use super::{log_err, GraspChoice, Outcome, TrialInput, TrialResult};
use crate::RecordError;
use graspcue_log::msgs::TrialEvent;
use graspcue_log::trial_log::{MasterSample, TrialLog};
use graspcue_model::contact::ContactChecker;
use graspcue_model::panda::{fk, frame_jacobian_into, Data, FrameId, Jacobian, JointVector, Model};
use graspcue_model::teleop::cue::{cue_after_fk, secs_of_nanos, CueLaw, CueMemory, Policy};
use graspcue_model::teleop::device::{
    cartesian_slave_step, coupling_wrench, impedance_device_step, impedance_feedforward_wrench,
    panda_master_step, track_joints_step, ArmState, DeviceState, Feedforward, JointTracking,
    WorkspaceMap,
};
use graspcue_model::teleop::motion::PoseReference;
use graspcue_model::teleop::operator::{hand_wrench, Decision, Operator, OperatorTask, Percept};
use graspcue_model::teleop::{MasterKind, Vector6};
use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};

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

/// Settling time after the post-grasp motion ends, s.
const SETTLE_SECS: f64 = 0.2;

/// Run one trial, writing every tick into `log`. `stop` is polled every tick (Ctrl-C): when
/// set, the trial ends as [`Outcome::Interrupted`] and the log stays valid.
pub fn run_trial_legacy(
    input: &TrialInput<'_>,
    log: &mut TrialLog,
    stop: &AtomicBool,
    stop_at_tick: Option<u64>,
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
    let mut rng = ChaCha8Rng::seed_from_u64(input.seed);
    rng.set_stream(1);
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
        if stop.load(Ordering::Relaxed) || stop_at_tick == Some(k) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasps::{plan_grasps, GraspPlan};
    use crate::trial::{master_layout, run_trial, trial_log_header, Trial};
    use graspcue_log::scenario::Scenario;
    use graspcue_model::teleop::cue::PolicyId;
    use std::path::{Path, PathBuf};

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("graspcue-legacy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn create_log(input: &TrialInput<'_>, path: &Path) -> TrialLog {
        let header = trial_log_header(
            input.scenario,
            &input.scenario.path,
            input.plan,
            &input.policy,
            input.seed,
        )
        .unwrap();
        TrialLog::create(
            path,
            &graspcue_log::mcap_write::WriterOptions::default(),
            &header,
            master_layout(&input.scenario.trial.master),
            input.policy.id.as_str(),
        )
        .unwrap()
    }

    /// The new loop driven by hand, interrupted before tick `stop_at`.
    fn run_new(input: &TrialInput<'_>, log: &mut TrialLog, stop_at: u64) -> TrialResult {
        let mut trial = Trial::new(input).unwrap();
        let object = trial.object_name().to_string();
        while trial.outcome().is_none() {
            let entries = if trial.ticks() == stop_at {
                trial.interrupt()
            } else {
                trial.tick().unwrap()
            };
            for e in entries {
                e.write(log, &object).unwrap();
            }
        }
        trial.result().unwrap()
    }

    /// Both loops on one case: the same result, the same bytes.
    fn same(
        tag: &str,
        scenario: &Scenario,
        plan: Option<&GraspPlan>,
        policy: PolicyId,
        seed: u64,
        stop_at: Option<u64>,
    ) -> TrialResult {
        let own;
        let plan = match plan {
            Some(p) => p,
            None => {
                own = plan_grasps(scenario, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
                &own
            }
        };
        let input = TrialInput {
            scenario,
            plan,
            policy: scenario.trial.policy(policy).unwrap(),
            seed,
        };
        let (a, b) = (
            tmp(&format!("{tag}-old.mcap")),
            tmp(&format!("{tag}-new.mcap")),
        );
        let mut log = create_log(&input, &a);
        let old = run_trial_legacy(&input, &mut log, &AtomicBool::new(false), stop_at).unwrap();
        log.finish().unwrap();
        let mut log = create_log(&input, &b);
        let new = match stop_at {
            None => run_trial(&input, &mut log, &AtomicBool::new(false)).unwrap(),
            Some(k) => run_new(&input, &mut log, k),
        };
        log.finish().unwrap();
        assert_eq!(old, new, "{tag}");
        assert!(
            std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
            "{tag}: the logs differ"
        );
        eprintln!(
            "{tag}: {} after {} ticks, same bytes",
            new.outcome.as_str(),
            new.ticks
        );
        let _ = (std::fs::remove_file(&a), std::fs::remove_file(&b));
        new
    }

    fn load(name: &str) -> Scenario {
        Scenario::load(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../datasets/scenarios")
                .join(name),
        )
        .unwrap()
    }

    #[test]
    fn same_log_as_the_function_it_replaces() {
        let task2 = load("task2.toml");
        let task1 = load("task1.toml");
        let clutter = load("clutter.toml");
        let text = std::fs::read_to_string(&task2.path).unwrap();
        let impedance = Scenario::from_text(
            &task2.path,
            &text.replace("[operator]", "[master]\nkind = \"impedance\"\n\n[operator]"),
        )
        .unwrap();
        let mut outcomes = std::collections::BTreeSet::new();
        for seed in [5, 6] {
            let plan = plan_grasps(&task2, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
            let plan = Some(&plan);
            for (tag, scenario) in [("panda", &task2), ("impedance", &impedance)] {
                for policy in [
                    PolicyId::P1,
                    PolicyId::P2,
                    PolicyId::P7,
                    PolicyId::P8,
                    PolicyId::P9,
                ] {
                    let r = same(
                        &format!("{tag}-{policy}-{seed}"),
                        scenario,
                        plan,
                        policy,
                        seed,
                        None,
                    );
                    outcomes.insert(r.outcome.as_str());
                    // Interrupted in each phase.
                    if let Some(t) = r.time_to_grasp_secs {
                        let k = (t / scenario.trial.params.dt_secs).round() as u64;
                        for stop in [k / 2, k, k + 1, k + 7, k + 600, r.ticks - 1] {
                            same(
                                &format!("{tag}-{policy}-{seed}-stop{stop}"),
                                scenario,
                                plan,
                                policy,
                                seed,
                                Some(stop),
                            );
                        }
                    }
                }
            }
        }
        same("t1-p7-18", &task1, None, PolicyId::P7, 18, None);
        same("t1-p1-3", &task1, None, PolicyId::P1, 3, None);
        same("clutter-p8-1", &clutter, None, PolicyId::P8, 1, None);
        same("stop0", &task2, None, PolicyId::P7, 1, Some(0));
        // Timeouts, for both masters.
        for scenario in [&task2, &impedance] {
            let mut s = scenario.clone();
            s.trial.params.timeout_secs = 0.7;
            let r = same("timeout", &s, None, PolicyId::P7, 3, None);
            outcomes.insert(r.outcome.as_str());
        }
        // IK failures: the task's last waypoint out of the arm's reach.
        for (tag, t) in [
            ("panda", text.clone()),
            (
                "impedance",
                text.replace("[operator]", "[master]\nkind = \"impedance\"\n\n[operator]"),
            ),
        ] {
            let far = Scenario::from_text(
                &task2.path,
                &t.replace(
                    "position_m = [0.42, 0.29, 0.02]",
                    "position_m = [1.6, 0.29, 0.02]",
                ),
            )
            .unwrap();
            let r = same(&format!("ik-{tag}"), &far, None, PolicyId::P1, 2, None);
            outcomes.insert(r.outcome.as_str());
        }
        eprintln!("outcomes: {outcomes:?}");
        for o in ["success", "collision", "timeout", "ik_failure"] {
            assert!(outcomes.contains(o), "no {o} among {outcomes:?}");
        }
    }
}
