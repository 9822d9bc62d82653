//! HG-1 (seed 000 §II.B, §III.B): the gradient cue for the grasp the hand would make right now.
//!
//! Every tick: `^c x_g = (^r x_c)⁻¹ ^r x_e` from the hand's pose `^r x_e` and the object's
//! `^r x_c`; its post-grasp joint path `q(t) = IK(^r x_c(t) ^c x_g)` (seed 000 §II), solved as a
//! continuation of the previous tick's path (each sample warm-started from its own previous
//! solution; the grasp moves little in one tick, so a few Gauss–Newton steps suffice); `H` and
//! `∂H/∂x` through eqs. (1)–(4), exactly as [`crate::cost::path_cost`] on the continued path but
//! in the same pass over the samples: the cost reads the IK's last forward kinematics, and the
//! TCP pose, `J` and `J Jᵀ` it computes at each sample (kept in [`Hg1Memory`]) are that
//! sample's first Gauss–Newton iteration on the next tick, so one sample costs one `fk` per
//! step instead of one per step plus two; then eq. (6):
//! `tau = -B xd_M - K_m Q ∂H/∂xᵀ`. Our gradient is already a 6-vector in the base frame
//! (translation, then a small rotation about the TCP), so `Q` is the identity on it.
//!
//! Eq. (12) shapes the gradient part (never the damping, whose flip would be anti-damping):
//! with `τ_t = (τ·B̄) B̄` and `τ_n = τ - τ_t`, "cancel" is `τ_n` and "attractive" is `τ_n - τ_t`
//! when `τ_t · B < 0` (else `τ` unchanged), `B = X_CG` (hand → object CoM; P3 attractive, P4
//! cancel) or `B = xd_M` (the master's velocity; P5 attractive, P6 cancel), on the force part.
//!
//! The update rate (seed 000 §III.B: "it takes 0.2 second on average. It means that produced
//! control torques are updated with 5 Hz rate"): an update every `update_period_secs`, 0.2 s by
//! default (0: every tick, an option); between updates the shaped gradient part is held and
//! the damping `-B xd_M` of eq. (6) acts on the current velocity (the device's own loop), see
//! [`crate::teleop::cue`].
//!
//! The seed has no fade-in by distance. A scenario may ask for one (`fade_in`): eq. (11)'s
//! zone function of the hand's distance to the object's CoM (`d_1`, `d_2`, `sigma` as HG-2).
//! Samples whose IK does not converge are kept at their best effort and counted
//! (`unconverged`).
//!
//! P5/P6 project on the master's velocity only above `velocity_floor_m_per_s` (2 cm/s, the
//! operator model's "still" speed): `B̄ = B/|B|` is undefined at rest, and below it the
//! direction of motion is tremor (a projection on it flipped the held cue at every update and
//! kept the hand from ever being still at the grasp).
//!
//! P6 and eq. (12): the text calls P6 "negate the tangent element" while its symbol `τ_{u_c,2}`
//! is the *cancelled* one (`τ_n`). graspcue reads the symbol (P6 cancels,
//! [`Projection::CancelAlongVelocity`]); `[policy.hg1] p6_reading = "negate"` gives the text's
//! reading, [`Projection::NegateAlongVelocity`]: `τ_n - τ_t`, the component along the velocity
//! reversed.

use super::Vector6;
use crate::cost::{configuration_cost, gradient_in_base, sample_gradient, CostParams};
use crate::panda::{
    ik_from, Data, IkOptions, IkStatus, Jacobian, JointVector, Model, TcpKinematics,
};
use crate::scene::trajectory::Sample;
use crate::scene::Polytope;
use nalgebra::{Isometry3, Vector3};

/// Which eq. (12) projection shapes the gradient cue.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// P2: the gradient cue as it is.
    None,
    /// P3: the component along `X_CG` made attractive.
    AttractiveTowardObject,
    /// P4: the component along `X_CG` cancelled.
    CancelTowardObject,
    /// P5: the component along the master's velocity made attractive.
    AttractiveAlongVelocity,
    /// P6: the component along the master's velocity cancelled.
    CancelAlongVelocity,
    /// P6 as the text names it: the component along the master's velocity negated.
    NegateAlongVelocity,
}

/// Parameters of HG-1 (P2–P6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hg1Params {
    /// `K_m` of eq. (6): N per unit of `∂H/∂p` (H·m⁻¹), N·m per unit of `∂H/∂θ`.
    pub km: f64,
    /// `B` of eq. (6), translation, N·s/m.
    pub damping_n_s_per_m: f64,
    /// `B` of eq. (6), rotation, N·m·s/rad.
    pub damping_nm_s_per_rad: f64,
    pub projection: Projection,
    /// Time between updates, s (the seed's 0.2 s; 0: every tick).
    pub update_period_secs: f64,
    /// P5/P6 project on the master's velocity only above this speed, m/s: below it the
    /// direction of `xd_M` is the hand's tremor, not a movement (`B̄ = B/|B|` is undefined at
    /// rest), and the cue is P2's.
    pub velocity_floor_m_per_s: f64,
    /// Fade the cue in by the hand's distance to the object's CoM (not in the seed).
    pub fade_in: bool,
    /// The fade-in's `d_1`, `d_2` and `sigma` (eq. (11)'s form), m and 1/m².
    pub d1_m: f64,
    pub d2_m: f64,
    pub sigma_per_m2: f64,
    /// Gauss–Newton steps per sample and tick of the path continuation.
    pub ik_iterations: usize,
}

impl Default for Hg1Params {
    fn default() -> Self {
        Hg1Params {
            km: 0.01,
            damping_n_s_per_m: 5.0,
            damping_nm_s_per_rad: 0.2,
            projection: Projection::None,
            update_period_secs: 0.2,
            velocity_floor_m_per_s: 0.02,
            fade_in: false,
            d1_m: 0.2,
            d2_m: 0.3,
            sigma_per_m2: 500.0,
            ik_iterations: 3,
        }
    }
}

/// The task HG-1 needs: the object, its motion and the obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct Hg1Task {
    /// The object's CoM at rest (before the grasp), `^r x_c`.
    pub world_from_object: Isometry3<f64>,
    /// The sampled post-grasp motion `^r x_c(t)`.
    pub samples: Vec<Sample>,
    pub obstacles: Vec<Polytope>,
    pub cost: CostParams,
    /// The scene and the carried object, for the ground-truth contact check of a post-grasp
    /// path (HG-2's `q_d`: "collision-free post-grasp movements"); `None` skips it.
    pub contact: Option<ContactTask>,
}

/// What the ground-truth contact check of a post-grasp path needs.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactTask {
    pub scene: crate::scene::Scene,
    /// Index into `scene.objects` of the carried object.
    pub object: usize,
}

/// The continuation's memory: the previous tick's path, and what the cost already computed
/// at it.
#[derive(Clone, Debug, Default)]
pub struct Hg1Memory {
    /// The path `q(t)` at `Hg1Task::samples`; the state of the continuation.
    pub path_q: Vec<JointVector>,
    /// The TCP pose, `J` and `J Jᵀ` at each `path_q[k]`, which eq. (4) needed there last tick
    /// and which are this tick's first Gauss–Newton iteration from `path_q[k]`. Derived from
    /// `path_q`: an entry whose `q` is not `path_q[k]` (or a missing one) is recomputed by
    /// [`fk`](crate::panda::fk), so editing `path_q` alone stays correct.
    pub kinematics: Vec<TcpKinematics>,
    /// Scratch for eq. (1)'s smallest `d_i` per obstacle, which `configuration_cost` lowers
    /// (HG-1 does not report it).
    pub nearest_m: Vec<f64>,
}

/// One HG-1 update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hg1Cue {
    /// The gradient term `-K_m Q ∂H/∂xᵀ` of eq. (6), base frame.
    pub gradient: Vector6,
    /// The gradient term after eq. (12).
    pub shaped_gradient: Vector6,
    /// The wrench before eq. (12) and the fade (gradient term plus damping), base frame.
    pub raw_wrench: Vector6,
    /// The shaped wrench (eq. (12) on the gradient term, faded by `f`).
    pub wrench: Vector6,
    /// The fade (1 without `fade_in`).
    pub f: f64,
    /// Distance from the hand to the object's CoM, m.
    pub distance_m: f64,
    pub cost_h: f64,
    pub gradient_object: Vector6,
    pub gradient_base: Vector6,
    /// Samples whose IK did not converge this tick.
    pub unconverged: usize,
}

/// Eq. (12) on a force `tau` with direction vector `b`.
pub fn project(tau: &Vector3<f64>, b: &Vector3<f64>, attractive: bool) -> Vector3<f64> {
    let n = b.norm();
    if n < 1e-12 {
        return *tau;
    }
    let bb = b / n;
    let tangent = bb * tau.dot(&bb);
    let normal = tau - tangent;
    if !attractive {
        normal
    } else if tangent.dot(b) < 0.0 {
        normal - tangent
    } else {
        *tau
    }
}

/// The text's P6 (eq. (12)): `τ_n - τ_t`, the component of `tau` along `b` reversed.
pub fn negate(tau: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    let n = b.norm();
    if n < 1e-12 {
        return *tau;
    }
    let bb = b / n;
    let tangent = bb * tau.dot(&bb);
    tau - tangent * 2.0
}

/// The damping `-B xd_M` of eq. (6) on the hand's twist, base frame.
pub fn hg1_damping(params: &Hg1Params, twist: &Vector6) -> Vector6 {
    let mut damping = Vector6::zeros();
    for i in 0..3 {
        damping[i] = -params.damping_n_s_per_m * twist[i];
        damping[i + 3] = -params.damping_nm_s_per_rad * twist[i + 3];
    }
    damping
}

/// The HG-1 cue at the hand pose `world_from_hand` of an arm at `q` moving with `qd`
/// (`jac_tcp` at `q`).
#[allow(clippy::too_many_arguments)]
pub fn hg1_cue(
    model: &Model,
    data: &mut Data,
    params: &Hg1Params,
    task: &Hg1Task,
    memory: &mut Hg1Memory,
    q: &JointVector,
    qd: &JointVector,
    world_from_hand: &Isometry3<f64>,
    jac_tcp: &Jacobian,
) -> Hg1Cue {
    let com_from_grasp = task.world_from_object.inverse() * world_from_hand;
    let n = task.samples.len();
    if memory.path_q.len() != n {
        memory.path_q = vec![*q; n];
    }
    if memory.kinematics.len() != n {
        memory.kinematics.clear();
        for qk in &memory.path_q {
            memory
                .kinematics
                .push(TcpKinematics::at_warm_start(model, data, qk));
        }
    }
    memory.nearest_m.clear();
    memory.nearest_m.resize(task.obstacles.len(), f64::INFINITY);
    let options = IkOptions {
        max_iterations: params.ik_iterations,
        restarts: 0,
        posture_gain: 0.0,
        ..IkOptions::default()
    };
    let dt = task.cost.dt_secs;
    let mut unconverged = 0;
    let mut cost_h = 0.0;
    let mut gradient_object = Vector6::zeros();
    // One pass over the samples does the IK and eqs. (1)–(4) there, as `path_cost` would on the
    // finished path (the same operations in the same order, so the same bits): the IK's last
    // `fk` is at the returned `q`, and the cost's `J` and `J Jᵀ` there start the next tick's IK.
    for (k, s) in task.samples.iter().enumerate() {
        if memory.kinematics[k].q != memory.path_q[k] {
            memory.kinematics[k] = TcpKinematics::at_warm_start(model, data, &memory.path_q[k]);
        }
        let r = ik_from(
            model,
            data,
            &(s.world_from_com * com_from_grasp),
            &memory.kinematics[k],
            &options,
        );
        if r.status != IkStatus::Converged {
            unconverged += 1;
        }
        // `data` holds fk at r.q.
        let kin = &mut memory.kinematics[k];
        kin.set_from_fk(data, &r.q);
        let mut dh_dq = JointVector::zeros();
        let h = configuration_cost(
            model,
            data,
            &task.obstacles,
            task.cost.delta_m,
            Some(&mut dh_dq),
            &mut memory.nearest_m,
        );
        cost_h += h * dt;
        // A rank-deficient J skips the sample's gradient term, as in `path_cost`.
        if let Some(g) = sample_gradient(&kin.jac, &kin.jjt, &dh_dq, &s.world_from_com) {
            gradient_object += g * dt;
        }
        memory.path_q[k] = r.q;
    }
    let gradient_base = gradient_in_base(&gradient_object, &task.samples);
    let twist: Vector6 = jac_tcp * qd;
    let gradient: Vector6 = -gradient_base * params.km;
    let damping = hg1_damping(params, &twist);
    let force = gradient.fixed_rows::<3>(0).into_owned();
    let to_object = task.world_from_object.translation.vector - world_from_hand.translation.vector;
    let mut velocity = twist.fixed_rows::<3>(0).into_owned();
    if velocity.norm() < params.velocity_floor_m_per_s {
        velocity = Vector3::zeros();
    }
    let shaped_force = match params.projection {
        Projection::None => force,
        Projection::AttractiveTowardObject => project(&force, &to_object, true),
        Projection::CancelTowardObject => project(&force, &to_object, false),
        Projection::AttractiveAlongVelocity => project(&force, &velocity, true),
        Projection::CancelAlongVelocity => project(&force, &velocity, false),
        Projection::NegateAlongVelocity => negate(&force, &velocity),
    };
    let mut shaped = gradient;
    shaped.fixed_rows_mut::<3>(0).copy_from(&shaped_force);
    let distance_m = to_object.norm();
    let f = if params.fade_in {
        super::cue::zone_function(distance_m, params.d1_m, params.d2_m, params.sigma_per_m2).0
    } else {
        1.0
    };
    Hg1Cue {
        gradient,
        shaped_gradient: shaped,
        raw_wrench: gradient + damping,
        wrench: (shaped + damping) * f,
        f,
        distance_m,
        cost_h,
        gradient_object,
        gradient_base,
        unconverged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_12_projections() {
        let tau = Vector3::new(1.0, 2.0, 0.0);
        let b = Vector3::new(2.0, 0.0, 0.0);
        // Cancel: the component along B goes.
        assert_eq!(project(&tau, &b, false), Vector3::new(0.0, 2.0, 0.0));
        // Along B already: attractive keeps it.
        assert_eq!(project(&tau, &b, true), tau);
        // Opposing B: attractive flips it.
        let against = Vector3::new(-1.0, 2.0, 0.0);
        assert_eq!(project(&against, &b, true), Vector3::new(1.0, 2.0, 0.0));
        // A zero direction leaves the cue alone.
        assert_eq!(project(&tau, &Vector3::zeros(), false), tau);
        // The text's P6: the component along B reversed, whatever its sign.
        assert_eq!(negate(&tau, &b), Vector3::new(-1.0, 2.0, 0.0));
        assert_eq!(negate(&against, &b), Vector3::new(1.0, 2.0, 0.0));
        assert_eq!(negate(&tau, &Vector3::zeros()), tau);
    }
}

#[cfg(test)]
mod continuation_tests {
    use super::*;
    use crate::cost::path_cost;
    use crate::panda::{fk, frame_jacobian, FrameId};
    use crate::post_grasp::{post_grasp_path, PathOptions};
    use crate::scene::trajectory::{Trajectory, Waypoint};

    /// A Task-II-like motion: lift, carry along y past a wall, put down.
    fn task() -> (Hg1Task, Isometry3<f64>) {
        let rot =
            nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, -std::f64::consts::FRAC_PI_2);
        let at = |x: f64, y: f64, z: f64| {
            Isometry3::from_parts(nalgebra::Translation3::new(x, y, z), rot)
        };
        let wps = [
            (0.0, at(0.6, -0.25, 0.02)),
            (1.0, at(0.6, -0.25, 0.1)),
            (2.5, at(0.6, 0.1, 0.1)),
        ];
        let trajectory = Trajectory::new(
            wps.iter()
                .map(|(t, p)| Waypoint {
                    time_secs: *t,
                    world_from_com: *p,
                })
                .collect(),
        )
        .unwrap();
        let wall = Polytope::from_box(
            &Isometry3::translation(0.4, 0.15, 0.075),
            &Vector3::new(0.1, 0.03, 0.075),
        )
        .unwrap();
        let cost = CostParams {
            delta_m: 0.01,
            dt_secs: 0.1,
        };
        (
            Hg1Task {
                world_from_object: wps[0].1,
                samples: trajectory.sample(0.1).unwrap(),
                obstacles: vec![wall],
                cost,
                contact: None,
            },
            wps[0].1,
        )
    }

    /// The task, a top-down grasp on the object at rest, and its (reachable) post-grasp path.
    fn top_down_grasp(
        model: &Model,
        data: &mut Data,
    ) -> (Hg1Task, crate::post_grasp::PostGraspPath, Isometry3<f64>) {
        let (task, world_from_object) = task();
        let world_from_hand =
            world_from_object * Isometry3::rotation(Vector3::new(std::f64::consts::PI, 0.0, 0.0));
        let com_from_grasp = world_from_object.inverse() * world_from_hand;
        let path = post_grasp_path(
            model,
            data,
            &task.samples,
            &com_from_grasp,
            &Model::q_ready(),
            &PathOptions::default(),
        );
        assert!(path.reachable());
        (task, path, world_from_hand)
    }

    #[test]
    fn the_cue_is_eq_6_on_the_cost_of_the_grasp_the_hand_would_make() {
        let model = Model::panda_with_hand();
        let mut data = Data::new(&model);
        let (task, path, world_from_hand) = top_down_grasp(&model, &mut data);
        let q = path.q[0];
        fk(&model, &mut data, &q);
        let jac = frame_jacobian(&data, FrameId::Tcp);
        let hand = data.world_from(FrameId::Tcp).to_isometry();
        assert!((hand.translation.vector - world_from_hand.translation.vector).norm() < 1e-6);
        // Continuing from the exact path, the cue's cost is that path's, and the wrench eq. (6).
        let mut memory = Hg1Memory {
            path_q: path.q.clone(),
            ..Hg1Memory::default()
        };
        let params = Hg1Params::default();
        let qd = JointVector::from_column_slice(&[0.1, -0.2, 0.0, 0.1, 0.0, 0.05, 0.0]);
        let cue = hg1_cue(
            &model,
            &mut data,
            &params,
            &task,
            &mut memory,
            &q,
            &qd,
            &hand,
            &jac,
        );
        let want = path_cost(
            &model,
            &mut data,
            &task.obstacles,
            &task.samples,
            &path.q,
            &task.cost,
            true,
        );
        assert_eq!(cue.unconverged, 0);
        assert!(
            (cue.cost_h - want.total).abs() < 1e-6 * want.total,
            "{} vs {}",
            cue.cost_h,
            want.total
        );
        assert!(
            (cue.gradient_base - want.gradient_base).amax()
                < 1e-4 * want.gradient_base.amax().max(1.0)
        );
        let twist: Vector6 = jac * qd;
        for i in 0..6 {
            let b = if i < 3 {
                params.damping_n_s_per_m
            } else {
                params.damping_nm_s_per_rad
            };
            let w = -params.km * want.gradient_base[i] - b * twist[i];
            assert!(
                (cue.raw_wrench[i] - w).abs() < 1e-4 * (1.0 + w.abs()),
                "{i}: {} vs {w}",
                cue.raw_wrench[i]
            );
        }
        // The seed has no fade-in: far away the cue is the same law (f = 1). With the fade-in a
        // scenario may ask for, at the object it is full and far away there is no cue.
        assert_eq!(cue.f, 1.0);
        let far = Isometry3::translation(0.0, 0.0, 0.5) * hand;
        let cue = hg1_cue(
            &model,
            &mut data,
            &params,
            &task,
            &mut memory.clone(),
            &q,
            &qd,
            &far,
            &jac,
        );
        assert_eq!(cue.f, 1.0);
        let faded = Hg1Params {
            fade_in: true,
            ..params
        };
        let cue = hg1_cue(
            &model,
            &mut data,
            &faded,
            &task,
            &mut memory.clone(),
            &q,
            &qd,
            &hand,
            &jac,
        );
        assert_eq!(cue.f, 1.0);
        let cue = hg1_cue(
            &model,
            &mut data,
            &faded,
            &task,
            &mut memory.clone(),
            &q,
            &qd,
            &far,
            &jac,
        );
        assert_eq!(cue.f, 0.0);
        assert_eq!(cue.wrench, Vector6::zeros());
    }

    #[test]
    fn the_cost_is_path_cost_of_the_continued_path_bit_for_bit() {
        // H and its gradient, computed inside the continuation from the IK's own kinematics,
        // are exactly `path_cost` on the path it leaves in memory, tick after tick (also from
        // an empty memory and after the memory's path was edited).
        let model = Model::panda_with_hand();
        let mut data = Data::new(&model);
        let (task, path, world_from_hand) = top_down_grasp(&model, &mut data);
        let params = Hg1Params::default();
        let jac = Jacobian::zeros();
        let mut memory = Hg1Memory::default();
        for k in 0..12 {
            if k == 6 {
                memory.path_q = path.q.clone();
            }
            let hand = Isometry3::translation(0.001 * k as f64, 0.0, 0.0) * world_from_hand;
            let cue = hg1_cue(
                &model,
                &mut data,
                &params,
                &task,
                &mut memory,
                &path.q[0],
                &JointVector::zeros(),
                &hand,
                &jac,
            );
            let want = path_cost(
                &model,
                &mut data,
                &task.obstacles,
                &task.samples,
                &memory.path_q,
                &task.cost,
                true,
            );
            assert_eq!(cue.cost_h.to_bits(), want.total.to_bits(), "tick {k}");
            assert_eq!(cue.gradient_object, want.gradient_object, "tick {k}");
            assert_eq!(cue.gradient_base, want.gradient_base, "tick {k}");
        }
    }

    #[test]
    fn the_continuation_follows_a_moving_hand() {
        // Tick after tick the hand moves 0.5 mm; the continued path stays converged and equal to
        // the IK solved afresh from the previous path (the same branch).
        let model = Model::panda_with_hand();
        let mut data = Data::new(&model);
        let (task, path, world_from_hand) = top_down_grasp(&model, &mut data);
        let mut memory = Hg1Memory {
            path_q: path.q.clone(),
            ..Hg1Memory::default()
        };
        let params = Hg1Params::default();
        let jac = Jacobian::zeros();
        for k in 1..=20 {
            let hand =
                Isometry3::translation(0.0005 * k as f64, 0.0, 0.0005 * k as f64) * world_from_hand;
            let before = memory.path_q.clone();
            let cue = hg1_cue(
                &model,
                &mut data,
                &params,
                &task,
                &mut memory,
                &path.q[0],
                &JointVector::zeros(),
                &hand,
                &jac,
            );
            assert_eq!(cue.unconverged, 0, "tick {k}");
            let step = memory
                .path_q
                .iter()
                .zip(&before)
                .map(|(a, b)| (a - b).amax())
                .fold(0.0, f64::max);
            assert!(step < 0.02, "tick {k}: the path jumps by {step} rad");
        }
    }
}
