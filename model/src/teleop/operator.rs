//! The simulated operator of SPEC.md: a seeded, stochastic model of a person at the master.
//!
//! - **Targets**: the operator aims at one candidate of the carried object at a time; the first
//!   is the intuitive one (the scenario names it).
//! - **Reaching** is a sequence of minimum-jerk submovements ([`super::motion`]): first to the
//!   pre-grasp pose (the grasp backed off along its approach axis), then to the grasp. Each
//!   submovement's duration follows Fitts' law; its end point carries signal-dependent noise
//!   (standard deviation proportional to its amplitude, Harris & Wolpert 1998), so corrective
//!   submovements follow. A correction shifts the reference by the error the operator *sees*
//!   (the slave's hand, through the reaction delay), so a steady push is answered by a steady
//!   counter-force, as a person leans against a spring.
//! - **Hand impedance**: the hand is a mass–spring–damper on that reference,
//!   `W_h = K (x_ref - x) + B (xd_ref - xd) + m_h xdd_ref` (+ rotation), plus motor noise (an
//!   Ornstein–Uhlenbeck force). The hand's mass is added to the device's inertia by the device.
//! - **Internal model** (Shadmehr & Mussa-Ivaldi 1994; Flanagan & Wing 1997): the adapted hand
//!   also supplies the feedforward wrench that moves the device's own dynamics along the plan
//!   (`internal_model_gain`, [`super::device::Feedforward`]), so translation and the wrist's
//!   turn follow the planned submovement together (reach-to-grasp: the hand turns to the
//!   target's orientation from the start of the reach, Fan, He & Helms Tillery 2006).
//! - **Reaction delay**: every decision reads the percept (hand pose and twist, the cue force)
//!   as it was `reaction_delay_secs` ago.
//! - **Decision time** (Hick 1952; Hyman 1953): after the reaction delay the operator chooses
//!   among the task's grasp alternatives in `b log2(n + 1)` (`n` = 1 when the cue names the
//!   target from the start).
//! - **Compliance with force cues** (Abbink et al. 2012; Lee & See 2004): each correction
//!   yields to the felt force by `compliance · F / K_hand` instead of fighting it; a force that
//!   leads, consistently for `retarget_dwell_secs / compliance`, to another grasp (the cue's
//!   equilibrium: HG-2's and P8/P9's target) against or across the way to the operator's
//!   target makes that grasp the target; a target the cue steered them away from is not taken
//!   again. A gradient cue without an equilibrium (HG-1) is only yielded to. Within
//!   `commit_distance_m` of the target the operator no longer re-targets.
//! - **Stalls**: a hand that gets no nearer its target by `stall_progress_m` for `stall_secs`
//!   backs off to the pre-grasp pose and re-plans; on the second stall the target is given up
//!   for the nearest other one.
//! - **Depth perception**: through a camera view the part of an error along the line of sight
//!   is misjudged; each planned movement scales it by `1 + b + e`: `b = depth_bias_ratio`, the
//!   systematic compression of distances in mediated views (Renner, Velichkovsky & Helmert
//!   2013: about 74 % of the modelled distance on average, `b` = −0.26), and
//!   `e ~ N(0, depth_error_ratio)`, a spread from movement to movement. The error shrinks
//!   with the distance left, so it costs corrective submovements, not accuracy (seed 001:
//!   guidance diminishes "problems associated with the spatial awareness caused due to lack
//!   of direct depth perception").
//! - **Corrections** are planned once the seen hand has settled (slower than
//!   `settle_speed_m_per_s`), so the lag of a moving hand is not mistaken for an error.
//! - **Grasp decision**: within the grasp tolerances of the target (position, and orientation
//!   up to the finger-swapped twin) and nearly still, the operator checks visually for a time
//!   that grows with the precision the grasp needs (Fitts' index of difficulty of the fingers'
//!   clearance), then closes the gripper; under HG-2 a cue that has fallen below the force
//!   detection threshold replaces the check (seed 000: the torques "converging to zero
//!   informing the operator of reaching the desired grasp pose"). Held still off the target but
//!   within the tolerances of another candidate (a cue holding the hand there), they grasp that
//!   one (SPEC: "within tolerance of a candidate").
//!
//! docs/operator-model.md cites each mechanism and its defaults.
//!
//! Everything random comes from the `rng` the caller passes (the trial's operator stream).

use super::motion::{fitts_duration_secs, PoseReference, Submovement};
use super::Vector6;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use std::f64::consts::PI;

/// Every parameter of the operator (defaults in [`OperatorParams::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatorParams {
    /// Hand mass moving with the device, kg.
    pub hand_mass_kg: f64,
    /// Hand translational damping, N·s/m.
    pub hand_damping_n_s_per_m: f64,
    /// Hand translational stiffness, N/m.
    pub hand_stiffness_n_per_m: f64,
    /// Hand rotational stiffness, N·m/rad.
    pub hand_stiffness_nm_per_rad: f64,
    /// Hand rotational damping, N·m·s/rad.
    pub hand_damping_nm_s_per_rad: f64,
    /// Reaction delay of perception and decisions, s.
    pub reaction_delay_secs: f64,
    /// Fitts' law intercept `a`, s.
    pub fitts_a_secs: f64,
    /// Fitts' law slope `b`, s/bit.
    pub fitts_b_secs_per_bit: f64,
    /// Metres of Fitts distance per radian of rotation.
    pub rotation_radius_m: f64,
    /// Submovement end-point noise: standard deviation per unit amplitude.
    pub endpoint_noise_ratio: f64,
    /// Motor noise force (per axis, stationary standard deviation), N.
    pub force_noise_n: f64,
    /// Motor noise torque (per axis), N·m.
    pub torque_noise_nm: f64,
    /// Correlation time of the motor noise, s.
    pub noise_time_constant_secs: f64,
    /// Pre-grasp back-off along the approach axis, m.
    pub pre_grasp_offset_m: f64,
    /// Position tolerance that ends the pre-grasp stage, m.
    pub pre_grasp_tolerance_m: f64,
    /// Grasp position tolerance, m.
    pub grasp_tolerance_m: f64,
    /// Grasp orientation tolerance, rad.
    pub grasp_tolerance_rad: f64,
    /// "Nearly still": hand speed below this, m/s ...
    pub still_speed_m_per_s: f64,
    /// ... and angular speed below this, rad/s.
    pub still_angular_speed_rad_per_s: f64,
    /// Cue force that counts as pushing elsewhere or repelling, N.
    pub retarget_force_n: f64,
    /// How long the push must persist (at full compliance), s.
    pub retarget_dwell_secs: f64,
    /// Compliance with force cues, 0 (ignores them) ... 1: how far the operator yields to the
    /// rendered force (a correction goes `compliance · F / K_hand` along it instead of fighting
    /// it) and how readily they adopt a consistent cue's equilibrium as their target (after
    /// `retarget_dwell_secs / compliance`). Abbink et al. 2012 (haptic shared control: the
    /// operator's grip sets how much authority the guidance gets); Lee & See 2004 (reliance on
    /// automation grows with trust).
    pub cue_compliance: f64,
    /// Hick–Hyman: the decision time grows by this per bit of choice, `b log2(n + 1)` for `n`
    /// grasp alternatives (Hick 1952; Hyman 1953), s/bit.
    pub hick_b_secs_per_bit: f64,
    /// The smallest cue force the hand perceives, N (below it HG-2's torque has "fallen to
    /// zero", seed 000's signal to close).
    pub force_detection_n: f64,
    /// A hand that gets no nearer its target by `stall_progress_m` for this long has stalled:
    /// it backs off to the pre-grasp pose and re-plans; a target stalled on twice is given up, s.
    pub stall_secs: f64,
    /// The progress that counts against a stall, m.
    pub stall_progress_m: f64,
    /// Within this distance of the target the operator is committed (no re-targeting), m.
    pub commit_distance_m: f64,
    /// A correction is planned only once the seen hand moves slower than this, m/s.
    pub settle_speed_m_per_s: f64,
    /// Fraction of the seen error a correction removes (below 1, corrections do not overshoot
    /// through the reaction delay).
    pub correction_gain: f64,
    /// The furthest a correction puts the reference from the aim, m.
    pub max_lead_m: f64,
    /// Depth misjudgement: each planned movement scales the part of the seen error along the
    /// line of sight (from `eye_m` through the hand) by `1 + e`, `e` normal with this standard
    /// deviation (0: perfect depth perception). Seed 001 names the "lack of direct depth
    /// perception" of teleoperation through camera views as what its guidance diminishes.
    pub depth_error_ratio: f64,
    /// Systematic depth misjudgement: the mean of the scale above is `1 + depth_bias_ratio`
    /// (negative: distances along the line of sight are underestimated; 0: none). Renner,
    /// Velichkovsky & Helmert (2013, ACM Computing Surveys 46(2)) found distances in virtual
    /// views estimated at about 74 % of the modelled ones on average: −0.26.
    pub depth_bias_ratio: f64,
    /// Where the operator views the scene from (world frame, m); the scenario's first camera
    /// view unless `[operator] eye_m` says otherwise.
    pub eye_m: Option<Vector3<f64>>,
    /// The share of the held device's dynamics (inertia and viscous damping along the planned
    /// motion) the operator's internal model cancels by feedforward, 0 (a hand that only tracks
    /// its reference, the default) ... 1 (an operator fully adapted to the device). Shadmehr &
    /// Mussa-Ivaldi 1994: with practice people learn a device's dynamics and their hand paths
    /// return to those without it ([`super::device::Feedforward`]). Off by default: at 1 this
    /// operator's delayed correction loop can fall into a limit cycle of 2–3 cm about the grasp
    /// (docs/operator-model.md).
    pub internal_model_gain: f64,
}

impl Default for OperatorParams {
    fn default() -> Self {
        OperatorParams {
            hand_mass_kg: 1.5,
            hand_damping_n_s_per_m: 15.0,
            hand_stiffness_n_per_m: 300.0,
            hand_stiffness_nm_per_rad: 10.0,
            hand_damping_nm_s_per_rad: 0.8,
            reaction_delay_secs: 0.15,
            fitts_a_secs: 0.3,
            fitts_b_secs_per_bit: 0.2,
            rotation_radius_m: 0.05,
            endpoint_noise_ratio: 0.04,
            force_noise_n: 0.3,
            torque_noise_nm: 0.01,
            noise_time_constant_secs: 0.05,
            pre_grasp_offset_m: 0.06,
            pre_grasp_tolerance_m: 0.02,
            grasp_tolerance_m: 0.01,
            grasp_tolerance_rad: 0.15,
            still_speed_m_per_s: 0.02,
            still_angular_speed_rad_per_s: 0.2,
            retarget_force_n: 1.5,
            retarget_dwell_secs: 0.3,
            cue_compliance: 0.5,
            hick_b_secs_per_bit: 0.15,
            force_detection_n: 0.5,
            stall_secs: 2.0,
            stall_progress_m: 0.01,
            commit_distance_m: 0.02,
            settle_speed_m_per_s: 0.05,
            correction_gain: 0.8,
            max_lead_m: 0.05,
            depth_error_ratio: 0.0,
            depth_bias_ratio: 0.0,
            eye_m: None,
            internal_model_gain: 0.0,
        }
    }
}

/// What the operator senses at one tick (before the delay).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Percept {
    pub time_secs: f64,
    /// The slave's TCP (what the operator watches).
    pub world_from_hand: Isometry3<f64>,
    /// Its twist, linear then angular.
    pub hand_twist: Vector6,
    /// The rendered cue force felt at the hand, base-frame axes, N.
    pub cue_force_n: Vector3<f64>,
    /// The rendered cue torque felt at the hand, base-frame axes, N·m.
    pub cue_torque_nm: Vector3<f64>,
    /// Pool index of the grasp the cue's force field leads to (its equilibrium: HG-2's and
    /// P8/P9's target); `None` for a cue without one (HG-1's gradient) or no cue.
    pub cue_target: Option<usize>,
}

/// The cue as the operator perceives it at one tick: the force when it reaches
/// `force_detection_n`, the torque when its force equivalent at the hand's rotation radius
/// (`|τ| / rotation_radius_m`) does.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Felt {
    force_n: Option<Vector3<f64>>,
    torque_nm: Option<Vector3<f64>>,
}

/// A candidate the operator may aim at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatorTarget {
    /// Index in the pool.
    pub index: usize,
    pub world_from_grasp: Isometry3<f64>,
    /// The fingers' width when closed on it (the object's width there), m.
    pub opening_m: f64,
}

/// What the operator knows of the task and the policy before the first tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatorTask {
    /// Grasp alternatives the operator weighs at the start (Hick–Hyman): the scenario's named
    /// grasps on the object, 1 when the policy's cue names the target from the start.
    pub choices: usize,
    /// The policy's cue falls to zero at the desired grasp (HG-2): below `force_detection_n`
    /// it replaces the visual check before closing (seed 000).
    pub zero_force_means_arrived: bool,
    /// The gripper's opening during the reach, m.
    pub open_width_m: f64,
}

impl Default for OperatorTask {
    fn default() -> Self {
        OperatorTask {
            choices: 1,
            zero_force_means_arrived: false,
            open_width_m: crate::panda::MAX_OPENING_M,
        }
    }
}

/// Which pose the operator is reaching for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Waiting out the reaction delay at the start.
    Start,
    PreGrasp,
    Grasp,
}

impl Stage {
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Start => "start",
            Stage::PreGrasp => "reach",
            Stage::Grasp => "approach",
        }
    }
}

/// Why the operator changed target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RetargetReason {
    /// The cue pushed away from the target.
    Repelled,
    /// The cue pushed sideways.
    PulledElsewhere,
    /// The hand stalled on the target twice.
    Stalled,
}

/// What the operator decided this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision {
    Continue,
    Retarget {
        from: usize,
        to: usize,
        reason: RetargetReason,
    },
    /// Close the gripper on this pool candidate.
    Grasp {
        index: usize,
    },
}

/// The operator's state.
#[derive(Clone, Debug)]
pub struct Operator {
    params: OperatorParams,
    task: OperatorTask,
    targets: Vec<OperatorTarget>,
    current: usize,
    rejected: Vec<bool>,
    /// Stalls per target.
    stalls: Vec<u32>,
    /// The nearest the seen hand has come to the stage's aim (pre-grasp pose or grasp) since the
    /// last progress, m, and when.
    best_distance_m: f64,
    progress_secs: f64,
    /// The cue target the current push leads to.
    push_target: Option<usize>,
    /// When the visual check before closing ends (while the hand stays on the target).
    check_until_secs: Option<f64>,
    stage: Stage,
    movement: Submovement,
    /// Ring buffer of percepts covering the reaction delay.
    percepts: Vec<Percept>,
    slots: usize,
    head: usize,
    filled: usize,
    push_secs: f64,
    refractory_until_secs: f64,
    /// The orientation of the target (or its finger-swapped twin) adopted from a cue's torque;
    /// `None`: the one nearer the hand.
    adopted_rotation: Option<UnitQuaternion<f64>>,
    /// How long a cue leading to the target has turned the hand toward the other twin, s.
    twin_push_secs: f64,
    retargets: u32,
    noise: Vector6,
}

/// A standard normal draw (Box–Muller on two uniforms of `rng`).
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn gaussian_vector<R: Rng + ?Sized>(rng: &mut R, sigma: f64) -> Vector3<f64> {
    Vector3::new(
        standard_normal(rng),
        standard_normal(rng),
        standard_normal(rng),
    ) * sigma
}

/// The rotation of `target` or its finger-swapped twin (half turn about its z), whichever is
/// nearer `current`.
pub fn nearest_twin_rotation(
    target: &UnitQuaternion<f64>,
    current: &UnitQuaternion<f64>,
) -> UnitQuaternion<f64> {
    let twin = target * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
    if twin.angle_to(current) < target.angle_to(current) {
        twin
    } else {
        *target
    }
}

/// The operator's hand wrench on a device at `pose` with `twist`, tracking `reference`, in the
/// device's frame: `K (x_ref - x) + B (xd_ref - xd) + m_h xdd_ref`, and for rotation
/// `K_r log(R_ref Rᵀ) + B_r (w_ref - w)`. Motor noise is added by the caller.
pub fn hand_wrench(
    params: &OperatorParams,
    reference: &PoseReference,
    pose: &Isometry3<f64>,
    twist: &Vector6,
) -> Vector6 {
    let dp = reference.world_from_ref.translation.vector - pose.translation.vector;
    let dr = (reference.world_from_ref.rotation * pose.rotation.inverse()).scaled_axis();
    let mut w = Vector6::zeros();
    for i in 0..3 {
        w[i] = params.hand_stiffness_n_per_m * dp[i]
            + params.hand_damping_n_s_per_m * (reference.velocity[i] - twist[i])
            + params.hand_mass_kg * reference.acceleration[i];
        w[i + 3] = params.hand_stiffness_nm_per_rad * dr[i]
            + params.hand_damping_nm_s_per_rad * (reference.velocity[i + 3] - twist[i + 3]);
    }
    w
}

impl Operator {
    /// An operator at `world_from_start` (the hand at rest), aiming first at `targets[first]`.
    /// `dt_secs` sizes the delay buffer. `targets` must not be empty.
    pub fn new(
        params: OperatorParams,
        task: OperatorTask,
        targets: Vec<OperatorTarget>,
        first: usize,
        world_from_start: Isometry3<f64>,
        dt_secs: f64,
    ) -> Operator {
        let slots = (params.reaction_delay_secs / dt_secs).round().max(0.0) as usize + 1;
        let n = targets.len();
        Operator {
            params,
            task,
            current: first.min(n.saturating_sub(1)),
            rejected: vec![false; n],
            stalls: vec![0; n],
            best_distance_m: f64::INFINITY,
            progress_secs: 0.0,
            push_target: None,
            check_until_secs: None,
            targets,
            stage: Stage::Start,
            movement: Submovement::new(world_from_start, world_from_start, 0.0, 1.0),
            percepts: Vec::with_capacity(slots),
            slots,
            head: 0,
            filled: 0,
            push_secs: 0.0,
            refractory_until_secs: 0.0,
            adopted_rotation: None,
            twin_push_secs: 0.0,
            retargets: 0,
            noise: Vector6::zeros(),
        }
    }

    pub fn params(&self) -> &OperatorParams {
        &self.params
    }

    /// Pool index of the current target.
    pub fn target_index(&self) -> Option<usize> {
        self.targets.get(self.current).map(|t| t.index)
    }

    pub fn stage(&self) -> Stage {
        self.stage
    }

    pub fn retargets(&self) -> u32 {
        self.retargets
    }

    /// The reference at `time_secs` (task frame).
    pub fn reference(&self, time_secs: f64) -> PoseReference {
        self.movement.at(time_secs)
    }

    /// Hick–Hyman: the time to choose among the task's grasp alternatives, `b log2(n + 1)`, s.
    pub fn decision_secs(&self) -> f64 {
        self.params.hick_b_secs_per_bit * ((self.task.choices.max(1) + 1) as f64).log2()
    }

    /// The visual check before closing on target `k`: Fitts' index of difficulty of the
    /// fingers' clearance, `b log2(1 + opening / clearance)`, with the clearance per side
    /// `(open - width) / 2` (at least 1 mm): the tighter the fit, the longer the check, s.
    pub fn check_secs(&self, k: usize) -> f64 {
        let open = self.task.open_width_m;
        let clearance = ((open - self.targets[k].opening_m) / 2.0).max(1e-3);
        self.params.fitts_b_secs_per_bit * (1.0 + open / clearance).log2()
    }

    /// Take target `k` (stage by distance) and plan toward it.
    fn take<R: Rng + ?Sized>(&mut self, k: usize, t: f64, seen: &Isometry3<f64>, rng: &mut R) {
        self.current = k;
        let far =
            (self.targets[k].world_from_grasp.translation.vector - seen.translation.vector).norm();
        self.stage = if far > 2.0 * self.params.pre_grasp_offset_m {
            Stage::PreGrasp
        } else {
            Stage::Grasp
        };
        self.best_distance_m = f64::INFINITY;
        self.progress_secs = t;
        self.check_until_secs = None;
        self.adopted_rotation = None;
        self.twin_push_secs = 0.0;
        self.plan(t, seen, &Felt::default(), rng);
    }

    fn remember(&mut self, p: Percept) -> Percept {
        let cap = self.slots;
        if self.percepts.len() < cap {
            self.percepts.push(p);
        } else {
            self.percepts[self.head] = p;
        }
        self.head = (self.head + 1) % cap;
        self.filled = (self.filled + 1).min(cap);
        // The oldest slot is the one written `cap - 1` ticks ago.
        if self.filled < cap {
            self.percepts[0]
        } else {
            self.percepts[self.head]
        }
    }

    /// Where the hand aims in `stage`: the target's pose (backed off along its approach axis
    /// for the pre-grasp), in the orientation of the target or of its finger-swapped twin (the
    /// same grasp for a parallel gripper) adopted from the cue, else the nearer one.
    fn aim(&self, stage: Stage, hand: &Isometry3<f64>) -> Isometry3<f64> {
        let t = &self.targets[self.current].world_from_grasp;
        let rotation = self
            .adopted_rotation
            .unwrap_or_else(|| nearest_twin_rotation(&t.rotation, &hand.rotation));
        let mut position = t.translation.vector;
        if stage == Stage::PreGrasp {
            position -= (t.rotation * Vector3::z()) * self.params.pre_grasp_offset_m;
        }
        Isometry3::from_parts(Translation3::from(position), rotation)
    }

    /// Plan a submovement starting at the current reference, correcting by what the operator
    /// sees: `goal = ref + g (aim - hand)` (`g` = `correction_gain`) plus end-point noise, and,
    /// with a cue felt, yielding to it: by `compliance · F / K_hand` to its force and by
    /// `compliance · τ / K_hand,rot` to its torque (the same compliance about both, as the
    /// operator's grip sets the guidance's authority over the whole hand: Abbink et al. 2012).
    fn plan<R: Rng + ?Sized>(
        &mut self,
        time_secs: f64,
        seen: &Isometry3<f64>,
        felt: &Felt,
        rng: &mut R,
    ) {
        let aim = self.aim(self.stage, seen);
        let now = self.movement.at(time_secs).world_from_ref;
        let gain = self.params.correction_gain;
        let mut error = aim.translation.vector - seen.translation.vector;
        let (bias, spread) = (self.params.depth_bias_ratio, self.params.depth_error_ratio);
        if let (Some(eye), true) = (self.params.eye_m, spread > 0.0 || bias != 0.0) {
            let sight = seen.translation.vector - eye;
            let range = sight.norm();
            if range > 1e-9 {
                let u = sight / range;
                // The spread is drawn only where there is one, so a scene without it draws
                // from the trial's RNG exactly as before the bias existed.
                let misjudged = bias
                    + if spread > 0.0 {
                        standard_normal(rng) * spread
                    } else {
                        0.0
                    };
                error += u * (error.dot(&u) * misjudged);
            }
        }
        let mut shift = error * gain;
        // Yielding to the cue, except once committed (within `commit_distance_m` of the target
        // the operator holds firm, as they no longer re-target there).
        let committed = (self.targets[self.current]
            .world_from_grasp
            .translation
            .vector
            - seen.translation.vector)
            .norm()
            <= self.params.commit_distance_m;
        let p = &self.params;
        if let (Some(f), true, false) = (felt.force_n, p.hand_stiffness_n_per_m > 0.0, committed) {
            shift += f * (p.cue_compliance / p.hand_stiffness_n_per_m);
        }
        let mut turn = (aim.rotation * seen.rotation.inverse()).scaled_axis() * gain;
        if let (Some(tau), true, false) =
            (felt.torque_nm, p.hand_stiffness_nm_per_rad > 0.0, committed)
        {
            turn += tau * (p.cue_compliance / p.hand_stiffness_nm_per_rad);
        }
        let amplitude = shift.norm();
        let angle = turn.norm();
        let noise_p = gaussian_vector(rng, p.endpoint_noise_ratio * amplitude);
        let noise_r = gaussian_vector(rng, p.endpoint_noise_ratio * angle);
        // A person leans into a spring but does not push the hand's reference ever further
        // from the target: the reference leads the aim by at most `max_lead_m`.
        let mut goal_p = now.translation.vector + shift;
        let lead = goal_p - aim.translation.vector;
        if lead.norm() > p.max_lead_m {
            goal_p = aim.translation.vector + lead * (p.max_lead_m / lead.norm());
        }
        let goal = Isometry3::from_parts(
            Translation3::from(goal_p + noise_p),
            UnitQuaternion::from_scaled_axis(turn + noise_r) * now.rotation,
        );
        let width = 2.0
            * if self.stage == Stage::PreGrasp {
                p.pre_grasp_tolerance_m
            } else {
                p.grasp_tolerance_m
            };
        let duration = fitts_duration_secs(
            p.fitts_a_secs,
            p.fitts_b_secs_per_bit,
            amplitude + p.rotation_radius_m * angle,
            width,
        );
        self.movement = Submovement::new(now, goal, time_secs, duration);
    }

    /// One tick: read the percept (delayed internally), decide, and return the reference.
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        now: Percept,
        dt_secs: f64,
        rng: &mut R,
    ) -> (PoseReference, Decision) {
        let t = now.time_secs;
        let seen = self.remember(now);
        let p = self.params;
        let mut decision = Decision::Continue;
        if self.targets.is_empty() {
            return (self.movement.at(t), decision);
        }
        let force = seen.cue_force_n;
        let torque = seen.cue_torque_nm;
        let felt = Felt {
            force_n: (force.norm() >= p.force_detection_n).then_some(force),
            torque_nm: (torque.norm() >= p.force_detection_n * p.rotation_radius_m)
                .then_some(torque),
        };
        // Adopting the cue's orientation: a cue leading to the operator's own target whose
        // torque turns the hand away from the finger assignment aimed at and toward the other,
        // consistently for the dwell (the rule that adopts a cue's target, so a transient
        // torque, such as damping during a turn, does not count), makes that assignment the aim.
        let leads_here = seen
            .cue_target
            .is_some_and(|i| self.targets.get(self.current).is_some_and(|g| g.index == i));
        match (
            felt.torque_nm,
            leads_here && p.cue_compliance > 0.0,
            self.stage,
        ) {
            (Some(tau), true, Stage::PreGrasp | Stage::Grasp) => {
                let hand_rotation = seen.world_from_hand.rotation;
                let aimed = self.aim(self.stage, &seen.world_from_hand).rotation;
                let other = aimed * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
                let lead =
                    |r: &UnitQuaternion<f64>| tau.dot(&(r * hand_rotation.inverse()).scaled_axis());
                // Turning the hand away from the aimed assignment and toward the other.
                if lead(&aimed) < 0.0 && lead(&other) > 0.0 {
                    self.twin_push_secs += dt_secs;
                } else {
                    self.twin_push_secs = 0.0;
                }
                if self.twin_push_secs >= p.retarget_dwell_secs / p.cue_compliance {
                    self.adopted_rotation = Some(other);
                    self.twin_push_secs = 0.0;
                }
            }
            _ => self.twin_push_secs = 0.0,
        }
        if self.stage == Stage::Start {
            // The reaction delay, then the choice among the grasp alternatives (Hick–Hyman).
            if t + 1e-12 >= p.reaction_delay_secs + self.decision_secs() {
                let k = self.current;
                self.take(k, t, &seen.world_from_hand, rng);
            }
            return (self.movement.at(t), decision);
        }
        let hand = seen.world_from_hand.translation.vector;
        let to_target = self.targets[self.current]
            .world_from_grasp
            .translation
            .vector
            - hand;
        let dist = to_target.norm();
        // Adopting the cue's equilibrium: a force that leads, consistently for the dwell, to
        // another grasp than the operator's (against or across the way to their target) makes
        // that grasp the target. The more compliant, the sooner; at 0, never.
        let (along, sideways) = if dist > 1e-6 {
            let u = to_target / dist;
            let a = force.dot(&u);
            (a, (force - u * a).norm())
        } else {
            (0.0, 0.0)
        };
        let elsewhere = seen
            .cue_target
            .and_then(|i| self.targets.iter().position(|g| g.index == i))
            .filter(|k| *k != self.current && !self.rejected[*k]);
        let pushing = dist > p.commit_distance_m
            && p.cue_compliance > 0.0
            && elsewhere.is_some()
            && (along < -p.retarget_force_n || sideways > p.retarget_force_n);
        if pushing && t >= self.refractory_until_secs && elsewhere == self.push_target {
            self.push_secs += dt_secs;
        } else {
            self.push_secs = 0.0;
            self.push_target = if pushing { elsewhere } else { None };
        }
        if let (Some(k), true) = (
            elsewhere,
            self.push_secs >= p.retarget_dwell_secs / p.cue_compliance.max(1e-9),
        ) {
            self.push_secs = 0.0;
            self.push_target = None;
            self.refractory_until_secs = t + p.retarget_dwell_secs;
            let reason = if along < -p.retarget_force_n {
                RetargetReason::Repelled
            } else {
                RetargetReason::PulledElsewhere
            };
            // The cue steered the operator away: they do not go back to this target.
            self.rejected[self.current] = true;
            let from = self.targets[self.current].index;
            self.retargets += 1;
            self.take(k, t, &seen.world_from_hand, rng);
            decision = Decision::Retarget {
                from,
                to: self.targets[k].index,
                reason,
            };
            return (self.movement.at(t), decision);
        }
        // Stall: no progress toward what the hand aims at now (the pre-grasp pose, then the
        // grasp) for `stall_secs` (not within the commit distance of the grasp, where the last
        // corrections are smaller than the progress that counts). Measured to the stage's aim,
        // not to the grasp: on the way to the pre-grasp a hand may pass nearer the grasp than
        // the pre-grasp is, and backing out to it is progress, not a stall.
        let aim_dist = (self
            .aim(self.stage, &seen.world_from_hand)
            .translation
            .vector
            - hand)
            .norm();
        if aim_dist < self.best_distance_m - p.stall_progress_m
            || !self.best_distance_m.is_finite()
            || dist <= p.commit_distance_m
        {
            self.best_distance_m = aim_dist;
            self.progress_secs = t;
        } else if t - self.progress_secs >= p.stall_secs {
            self.stalls[self.current] += 1;
            if self.stalls[self.current] >= 2 {
                // Given up: the nearest target not given up or rejected.
                self.rejected[self.current] = true;
                let next = self
                    .targets
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| !self.rejected[*k])
                    .min_by(|(_, a), (_, b)| {
                        let da = (a.world_from_grasp.translation.vector - hand).norm();
                        let db = (b.world_from_grasp.translation.vector - hand).norm();
                        da.total_cmp(&db)
                    })
                    .map(|(k, _)| k);
                if let Some(k) = next {
                    let from = self.targets[self.current].index;
                    self.retargets += 1;
                    self.take(k, t, &seen.world_from_hand, rng);
                    return (
                        self.movement.at(t),
                        Decision::Retarget {
                            from,
                            to: self.targets[k].index,
                            reason: RetargetReason::Stalled,
                        },
                    );
                }
                self.rejected[self.current] = false;
            }
            // Back off to the pre-grasp pose and plan again from there.
            self.stage = Stage::PreGrasp;
            self.best_distance_m = f64::INFINITY;
            self.progress_secs = t;
            self.check_until_secs = None;
            self.plan(t, &seen.world_from_hand, &felt, rng);
            return (self.movement.at(t), decision);
        }
        // The end of the current submovement, seen through the delay, once the hand settles.
        let seen_speed = seen.hand_twist.fixed_rows::<3>(0).norm();
        if t >= self.movement.end_secs() + p.reaction_delay_secs
            && seen_speed < p.settle_speed_m_per_s
        {
            let aim = self.aim(self.stage, &seen.world_from_hand);
            let err_m = (aim.translation.vector - hand).norm();
            let err_rad = aim.rotation.angle_to(&seen.world_from_hand.rotation);
            match self.stage {
                Stage::PreGrasp if err_m < p.pre_grasp_tolerance_m => {
                    self.stage = Stage::Grasp;
                    // A new aim: progress is measured afresh.
                    self.best_distance_m = f64::INFINITY;
                    self.progress_secs = t;
                    self.plan(t, &seen.world_from_hand, &felt, rng);
                }
                Stage::Grasp => {
                    let v = seen.hand_twist.fixed_rows::<3>(0).norm();
                    let w = seen.hand_twist.fixed_rows::<3>(3).norm();
                    let still = v < p.still_speed_m_per_s && w < p.still_angular_speed_rad_per_s;
                    let on_target = err_m < p.grasp_tolerance_m && err_rad < p.grasp_tolerance_rad;
                    let on = match (still, on_target, self.graspable(&seen.world_from_hand)) {
                        (true, true, _) => Some(self.current),
                        // Held off the target but on another candidate: grasp that one.
                        (true, false, Some(k)) => Some(k),
                        (_, true, _) => None,
                        _ => {
                            self.check_until_secs = None;
                            self.plan(t, &seen.world_from_hand, &felt, rng);
                            None
                        }
                    };
                    if let Some(k) = on {
                        // The visual check before closing, unless HG-2's torque has fallen to
                        // zero (seed 000: "informing the operator of reaching the desired grasp
                        // pose and allowing to perform grasping operation").
                        let arrived = self.task.zero_force_means_arrived && felt.force_n.is_none();
                        let until = *self.check_until_secs.get_or_insert(if arrived {
                            t
                        } else {
                            t + self.check_secs(k)
                        });
                        if t + 1e-12 >= until {
                            self.check_until_secs = None;
                            decision = Decision::Grasp {
                                index: self.targets[k].index,
                            };
                        }
                    }
                }
                _ => self.plan(t, &seen.world_from_hand, &felt, rng),
            }
        }
        (self.movement.at(t), decision)
    }

    /// The nearest target (pose distance) within the grasp tolerances of the hand, rejected
    /// ones aside.
    fn graspable(&self, hand: &Isometry3<f64>) -> Option<usize> {
        let p = &self.params;
        self.targets
            .iter()
            .enumerate()
            .filter(|(k, _)| !self.rejected[*k])
            .filter_map(|(k, t)| {
                let d = (t.world_from_grasp.translation.vector - hand.translation.vector).norm();
                let a = super::cue::twin_angle(&t.world_from_grasp.rotation, &hand.rotation);
                (d < p.grasp_tolerance_m && a < p.grasp_tolerance_rad)
                    .then_some((k, d + p.rotation_radius_m * a))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
    }

    /// Advance the motor noise (Ornstein–Uhlenbeck, exact discretisation) and return it.
    pub fn motor_noise<R: Rng + ?Sized>(&mut self, dt_secs: f64, rng: &mut R) -> Vector6 {
        let p = &self.params;
        let decay = (-dt_secs / p.noise_time_constant_secs.max(1e-9)).exp();
        let gain = (1.0 - decay * decay).sqrt();
        for i in 0..6 {
            let sigma = if i < 3 {
                p.force_noise_n
            } else {
                p.torque_noise_nm
            };
            self.noise[i] = self.noise[i] * decay + sigma * gain * standard_normal(rng);
        }
        self.noise
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn target_at(x: f64, y: f64, z: f64) -> OperatorTarget {
        OperatorTarget {
            index: 7,
            world_from_grasp: Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
            ),
            opening_m: 0.02,
        }
    }

    fn operator(
        params: OperatorParams,
        targets: Vec<OperatorTarget>,
        start: Isometry3<f64>,
    ) -> Operator {
        Operator::new(params, OperatorTask::default(), targets, 0, start, 1e-3)
    }

    /// An ideal device: the hand pose follows the reference exactly (no cue).
    fn run_ideal(op: &mut Operator, seconds: f64, rng: &mut ChaCha8Rng) -> Option<(f64, usize)> {
        let dt = 1e-3;
        for k in 0..(seconds / dt) as usize {
            let t = k as f64 * dt;
            let r = op.reference(t);
            let percept = Percept {
                time_secs: t,
                world_from_hand: r.world_from_ref,
                hand_twist: r.velocity,
                cue_force_n: Vector3::zeros(),
                cue_torque_nm: Vector3::zeros(),
                cue_target: None,
            };
            let (_, d) = op.step(percept, dt, rng);
            if let Decision::Grasp { index } = d {
                return Some((t, index));
            }
        }
        None
    }

    #[test]
    fn reaches_and_grasps_the_target_on_an_ideal_device() {
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut op = operator(
            OperatorParams::default(),
            vec![target_at(0.55, -0.2, 0.05)],
            start,
        );
        let (t, index) = run_ideal(&mut op, 10.0, &mut rng).expect("grasps");
        assert_eq!(index, 7);
        // Two Fitts movements of about 0.5 m and 6 cm, plus the delays.
        assert!(t > 1.0 && t < 6.0, "time to grasp {t}");
    }

    #[test]
    fn same_seed_same_behaviour_other_seed_other_timing() {
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut op = operator(
                OperatorParams::default(),
                vec![target_at(0.55, -0.2, 0.05)],
                start,
            );
            run_ideal(&mut op, 10.0, &mut rng).unwrap().0
        };
        assert_eq!(run(1), run(1));
        let times: Vec<f64> = (1..6).map(run).collect();
        assert!(
            times.iter().any(|t| (t - times[0]).abs() > 1e-3),
            "{times:?}"
        );
    }

    #[test]
    fn a_persistent_sideways_cue_retargets_toward_it() {
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.3),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let mut a = target_at(0.6, 0.0, 0.05);
        a.index = 1;
        let mut b = target_at(0.6, 0.3, 0.05);
        b.index = 2;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let params = OperatorParams::default();
        let mut op = operator(params, vec![a, b], start);
        let mut retarget = None;
        for k in 0..4000 {
            let t = k as f64 * 1e-3;
            let percept = Percept {
                time_secs: t,
                world_from_hand: start,
                hand_twist: Vector6::zeros(),
                cue_force_n: Vector3::new(0.0, 3.0, 0.0),
                cue_torque_nm: Vector3::zeros(),
                cue_target: Some(2),
            };
            if let (_, Decision::Retarget { from, to, reason }) = op.step(percept, 1e-3, &mut rng) {
                retarget = Some((t, from, to, reason));
                break;
            }
        }
        let (t, from, to, reason) = retarget.expect("retargets");
        assert_eq!((from, to, reason), (1, 2, RetargetReason::PulledElsewhere));
        // Not before the reaction delay, the decision and the dwell at this compliance.
        assert!(
            t >= params.reaction_delay_secs
                + op.decision_secs()
                + params.retarget_dwell_secs / params.cue_compliance
                - 1e-9,
            "{t}"
        );
        assert_eq!(op.target_index(), Some(2));
    }

    /// The goal of the movement `op` plans from a hand seen at `hand` (at rest, reference
    /// there too) toward a target at `target`, and the operator's rng after it.
    fn planned_goal(
        params: OperatorParams,
        hand: Vector3<f64>,
        target: Vector3<f64>,
        seed: u64,
    ) -> Vector3<f64> {
        planned_goal_and_next_draw(params, hand, target, seed).0
    }

    /// The depth tests' operator: no end-point noise, corrections that remove the whole seen
    /// error, no lead cap, eyes at `eye`.
    fn line_of_sight_params(eye: Vector3<f64>) -> OperatorParams {
        OperatorParams {
            endpoint_noise_ratio: 0.0,
            correction_gain: 1.0,
            max_lead_m: 1.0,
            eye_m: Some(eye),
            ..OperatorParams::default()
        }
    }

    #[test]
    fn depth_misjudgement_scales_only_the_error_along_the_line_of_sight() {
        let eye = Vector3::new(1.0, 0.0, 0.5);
        let hand = Vector3::new(0.5, 0.0, 0.5);
        let params = OperatorParams {
            depth_error_ratio: 0.3,
            ..line_of_sight_params(eye)
        };
        // Across the line of sight (y, z here) the error is seen exactly.
        for seed in 0..20 {
            let target = hand + Vector3::new(0.0, 0.1, -0.05);
            let goal = planned_goal(params, hand, target, seed);
            assert!((goal - target).norm() < 1e-12, "{goal:?} vs {target:?}");
        }
        // Along it (x here) the movement is scaled by 1 + e, e ~ N(0, 0.3): the goals' spread,
        // relative to the 0.1 m error, is the ratio; across it nothing moves.
        let n = 4000;
        let target = hand + Vector3::new(-0.1, 0.0, 0.0);
        let (mut sum, mut sum2) = (0.0, 0.0);
        for seed in 0..n {
            let goal = planned_goal(params, hand, target, seed);
            assert!(goal.y.abs() < 1e-12 && (goal.z - hand.z).abs() < 1e-12);
            let scale = (goal.x - hand.x) / (target.x - hand.x);
            sum += scale;
            sum2 += scale * scale;
        }
        let mean = sum / n as f64;
        let sd = (sum2 / n as f64 - mean * mean).sqrt();
        assert!((mean - 1.0).abs() < 0.03, "mean scale {mean}");
        assert!((sd - 0.3).abs() < 0.02, "sd {sd}");
        // Without the error (the default), the goal is the target exactly, for any view.
        let exact = OperatorParams {
            depth_error_ratio: 0.0,
            ..params
        };
        assert!((planned_goal(exact, hand, target, 1) - target).norm() < 1e-12);
    }

    /// The planned goal and the next draw of the trial's RNG after planning it.
    fn planned_goal_and_next_draw(
        params: OperatorParams,
        hand: Vector3<f64>,
        target: Vector3<f64>,
        seed: u64,
    ) -> (Vector3<f64>, u64) {
        let down = UnitQuaternion::from_euler_angles(PI, 0.0, 0.0);
        let start = Isometry3::from_parts(Translation3::from(hand), down);
        let mut op = operator(params, vec![target_at(target.x, target.y, target.z)], start);
        op.stage = Stage::Grasp;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        op.plan(0.0, &start, &Felt::default(), &mut rng);
        (op.movement.end.translation.vector, rng.next_u64())
    }

    #[test]
    fn depth_bias_compresses_the_error_along_the_line_of_sight() {
        let eye = Vector3::new(1.0, 0.0, 0.5);
        let hand = Vector3::new(0.5, 0.0, 0.5);
        let biased = OperatorParams {
            depth_bias_ratio: -0.26,
            ..line_of_sight_params(eye)
        };
        // An error partly along the line of sight (x) and partly across it (y, z): the
        // movement covers 74 % of the part along it (Renner et al. 2013's mean), all of the
        // part across it, for every seed; and it draws from the RNG exactly what the operator
        // without the bias draws (the spread is 0, so no extra normal).
        let error = Vector3::new(-0.1, 0.04, -0.03);
        let target = hand + error;
        let unbiased = OperatorParams {
            depth_bias_ratio: 0.0,
            ..biased
        };
        for seed in 0..20 {
            let (goal, next) = planned_goal_and_next_draw(biased, hand, target, seed);
            let expected = hand + Vector3::new(0.74 * error.x, error.y, error.z);
            assert!((goal - expected).norm() < 1e-12, "{goal:?} vs {expected:?}");
            let (exact, next_unbiased) = planned_goal_and_next_draw(unbiased, hand, target, seed);
            assert!((exact - target).norm() < 1e-12);
            assert_eq!(
                next, next_unbiased,
                "seed {seed}: the bias drew from the RNG"
            );
        }
        // With a spread as well, the scale along the line of sight has mean 1 + b and the
        // spread as its standard deviation.
        let both = OperatorParams {
            depth_error_ratio: 0.2,
            ..biased
        };
        let n = 4000;
        let along = hand + Vector3::new(-0.1, 0.0, 0.0);
        let scales: Vec<f64> = (0..n)
            .map(|seed| (planned_goal(both, hand, along, seed).x - hand.x) / -0.1)
            .collect();
        let mean = scales.iter().sum::<f64>() / n as f64;
        let sd = (scales.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean - 0.74).abs() < 0.02, "mean scale {mean}");
        assert!((sd - 0.2).abs() < 0.015, "sd {sd}");
    }

    #[test]
    fn a_compressed_depth_costs_corrections_not_the_grasp() {
        // The eye behind the start, looking along the reach: most of the error lies along the
        // line of sight. With Renner et al.'s compression each movement falls 26 % short along
        // it, so the operator still grasps the target (the error shrinks with what is left)
        // but needs more corrective submovements. The bias draws nothing from the RNG, so
        // each seed's noise is the same with and without it: the comparison is seed by seed.
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let target = Vector3::new(0.55, -0.2, 0.05);
        let eye = start.translation.vector - (target - start.translation.vector).normalize();
        let run = |bias: f64, seed: u64| {
            let params = OperatorParams {
                depth_bias_ratio: bias,
                eye_m: Some(eye),
                ..OperatorParams::default()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut op = operator(params, vec![target_at(target.x, target.y, target.z)], start);
            run_ideal(&mut op, 20.0, &mut rng).expect("grasps")
        };
        let mut slower = 0;
        for seed in 0..10 {
            let (t_exact, i_exact) = run(0.0, seed);
            let (t_compressed, i_compressed) = run(-0.26, seed);
            assert_eq!((i_exact, i_compressed), (7, 7), "seed {seed}");
            if t_compressed > t_exact {
                slower += 1;
            }
        }
        assert!(slower >= 8, "compressed slower in {slower} of 10 seeds");
    }

    #[test]
    fn motor_noise_has_the_stationary_deviation() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut op = operator(
            OperatorParams::default(),
            vec![target_at(0.5, 0.0, 0.1)],
            Isometry3::identity(),
        );
        let n = 200_000;
        let mut sum2 = 0.0;
        for _ in 0..n {
            sum2 += op.motor_noise(1e-3, &mut rng)[0].powi(2);
        }
        let sd = (sum2 / n as f64).sqrt();
        let want = OperatorParams::default().force_noise_n;
        assert!((sd - want).abs() < 0.1 * want, "{sd} vs {want}");
    }

    #[test]
    fn the_decision_time_follows_hick_hyman() {
        let p = OperatorParams::default();
        let start = Isometry3::identity();
        for (n, bits) in [(1usize, 1.0f64), (3, 2.0), (7, 3.0)] {
            let op = Operator::new(
                p,
                OperatorTask {
                    choices: n,
                    ..OperatorTask::default()
                },
                vec![target_at(0.5, 0.0, 0.1)],
                0,
                start,
                1e-3,
            );
            assert!((op.decision_secs() - p.hick_b_secs_per_bit * bits).abs() < 1e-12);
        }
    }

    #[test]
    fn the_visual_check_grows_with_the_precision_the_grasp_needs() {
        let p = OperatorParams::default();
        let open = OperatorTask::default().open_width_m;
        let mut loose = target_at(0.5, 0.0, 0.1);
        loose.opening_m = 0.02;
        let mut tight = loose;
        tight.opening_m = open - 0.01;
        let op = operator(p, vec![loose, tight], Isometry3::identity());
        // Fitts' index of difficulty of the clearance per side: (0.08-0.02)/2 = 3 cm and 5 mm.
        let want = |clearance: f64| p.fitts_b_secs_per_bit * (1.0 + open / clearance).log2();
        assert!((op.check_secs(0) - want((open - 0.02) / 2.0)).abs() < 1e-12);
        assert!((op.check_secs(1) - want(0.005)).abs() < 1e-12);
        assert!(op.check_secs(1) > op.check_secs(0));
    }

    /// The rotation of the goal `op` plans from a hand at rest at `start` (reference there too)
    /// with `felt`, noise off.
    fn planned_turn(params: OperatorParams, start: Isometry3<f64>, felt: &Felt) -> Vector3<f64> {
        let mut op = operator(params, vec![target_at(0.5, 0.0, 0.3)], start);
        op.stage = Stage::Grasp;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        op.plan(0.0, &start, felt, &mut rng);
        (op.movement.end.rotation * start.rotation.inverse()).scaled_axis()
    }

    /// Law: a felt torque adds `compliance · τ / K_rot` to the planned turn, the rotational
    /// twin of the yield to a force; at compliance 0 nothing; once committed, nothing.
    #[test]
    fn the_operator_yields_to_a_felt_torque_by_compliance_over_wrist_stiffness() {
        // The hand 10 cm above the target, turned 0.2 rad about x from its orientation.
        let start = Isometry3::from_parts(
            Translation3::new(0.5, 0.0, 0.4),
            UnitQuaternion::from_euler_angles(PI + 0.2, 0.0, 0.0),
        );
        let tau = Vector3::new(0.0, 0.3, -0.2);
        let felt = Felt {
            force_n: None,
            torque_nm: Some(tau),
        };
        for compliance in [0.0, 0.5, 1.0] {
            let params = OperatorParams {
                endpoint_noise_ratio: 0.0,
                cue_compliance: compliance,
                ..OperatorParams::default()
            };
            let without = planned_turn(params, start, &Felt::default());
            let with = planned_turn(params, start, &felt);
            let want = tau * (compliance / params.hand_stiffness_nm_per_rad);
            // The turns are small: composing them is adding them to first order; here the
            // planned rotation is built as exp(turn) exactly, so the difference is exact.
            assert!(
                ((with - without) - want).norm() < 1e-12,
                "{compliance}: {with} {without}"
            );
        }
        // Within the commit distance the operator holds firm.
        let close = Isometry3::from_parts(Translation3::new(0.5, 0.0, 0.31), start.rotation);
        let params = OperatorParams {
            endpoint_noise_ratio: 0.0,
            ..OperatorParams::default()
        };
        assert_eq!(
            planned_turn(params, close, &felt),
            planned_turn(params, close, &Felt::default())
        );
    }

    /// Run `op` on an ideal device for `seconds`, feeling `torque` (from a cue leading to its
    /// target when `leads`) from `from_secs` on; the aimed rotation at the end.
    fn aim_after_torque(
        params: OperatorParams,
        torque: Vector3<f64>,
        from_secs: f64,
        until_secs: f64,
        seconds: f64,
    ) -> UnitQuaternion<f64> {
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.3),
        );
        let mut op = operator(params, vec![target_at(0.55, -0.2, 0.05)], start);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let dt = 1e-3;
        for k in 0..(seconds / dt) as usize {
            let t = k as f64 * dt;
            let r = op.reference(t);
            let on = t >= from_secs && t < until_secs;
            let percept = Percept {
                time_secs: t,
                world_from_hand: r.world_from_ref,
                hand_twist: r.velocity,
                cue_force_n: Vector3::zeros(),
                cue_torque_nm: if on { torque } else { Vector3::zeros() },
                cue_target: on.then_some(7),
            };
            op.step(percept, dt, &mut rng);
        }
        let hand = op.reference(seconds).world_from_ref;
        op.aim(op.stage, &hand).rotation
    }

    /// A cue leading to the operator's target whose torque keeps turning the hand away from the
    /// finger assignment it aims at (and toward the twin) for the dwell makes the twin the aim;
    /// a shorter torque, or compliance 0, leaves the nearer assignment.
    #[test]
    fn a_consistent_torque_toward_the_twin_makes_it_the_aim() {
        let params = OperatorParams {
            endpoint_noise_ratio: 0.0,
            force_noise_n: 0.0,
            torque_noise_nm: 0.0,
            ..OperatorParams::default()
        };
        let own = target_at(0.55, -0.2, 0.05).world_from_grasp.rotation;
        let twin = own * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
        // The hand starts 0.3 rad about z from the target's own assignment; a torque about the
        // target's z (world -z for a hand pointing down), against the turn back to it.
        let hand0 = UnitQuaternion::from_euler_angles(PI, 0.0, 0.3);
        let back = (own * hand0.inverse()).scaled_axis();
        let tau = -back.normalize() * 0.5;
        let dwell = params.retarget_dwell_secs / params.cue_compliance;
        let aimed = aim_after_torque(params, tau, 1.0, 10.0, 1.0 + dwell + 0.3);
        assert!(
            aimed.angle_to(&twin) < 1e-9,
            "aims {} rad from the twin",
            aimed.angle_to(&twin)
        );
        let brief = aim_after_torque(params, tau, 1.0, 1.0 + 0.5 * dwell, 1.0 + dwell + 0.3);
        assert!(
            brief.angle_to(&own) < 1e-9,
            "a brief torque changed the aim"
        );
        let ignoring = OperatorParams {
            cue_compliance: 0.0,
            ..params
        };
        let kept = aim_after_torque(ignoring, tau, 1.0, 10.0, 1.0 + dwell + 0.3);
        assert!(kept.angle_to(&own) < 1e-9, "compliance 0 changed the aim");
    }

    /// Time to grasp on an ideal device with a constant felt force `force` (N) throughout.
    fn grasp_time(task: OperatorTask, force: f64) -> f64 {
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let params = OperatorParams {
            endpoint_noise_ratio: 0.0,
            ..OperatorParams::default()
        };
        let mut op = Operator::new(
            params,
            task,
            vec![target_at(0.55, -0.2, 0.05)],
            0,
            start,
            1e-3,
        );
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for k in 0..20_000 {
            let t = k as f64 * 1e-3;
            let r = op.reference(t);
            let percept = Percept {
                time_secs: t,
                world_from_hand: r.world_from_ref,
                hand_twist: r.velocity,
                cue_force_n: Vector3::new(0.0, 0.0, force),
                cue_torque_nm: Vector3::zeros(),
                cue_target: Some(7),
            };
            if let (_, Decision::Grasp { .. }) = op.step(percept, 1e-3, &mut rng) {
                return t;
            }
        }
        panic!("no grasp");
    }

    #[test]
    fn hg2s_torque_falling_to_zero_replaces_the_visual_check() {
        let hg2 = OperatorTask {
            zero_force_means_arrived: true,
            ..OperatorTask::default()
        };
        // No force felt at the grasp under HG-2: no check; a force still felt: the check.
        // (The force is along z, the target's approach axis, below the re-target threshold.)
        let op = operator(
            OperatorParams::default(),
            vec![target_at(0.55, -0.2, 0.05)],
            Isometry3::identity(),
        );
        let check = op.check_secs(0);
        let without = grasp_time(hg2, 0.0);
        let with = grasp_time(hg2, 1.0);
        let other_law = grasp_time(OperatorTask::default(), 0.0);
        assert!(
            (with - without - check).abs() < 0.01,
            "{with} {without} {check}"
        );
        assert!((other_law - with).abs() < 0.01, "{other_law} {with}");
    }

    #[test]
    fn a_hand_that_makes_no_progress_backs_off_then_gives_the_target_up() {
        // The seen hand never moves (a jammed arm): after stall_secs the operator backs off
        // (a new plan toward the pre-grasp), after twice that they give the target up for the
        // other one.
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.3),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let mut a = target_at(0.6, 0.0, 0.05);
        a.index = 1;
        let mut b = target_at(0.3, 0.3, 0.05);
        b.index = 2;
        let p = OperatorParams::default();
        let mut op = operator(p, vec![a, b], start);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut decisions = Vec::new();
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            let percept = Percept {
                time_secs: t,
                world_from_hand: start,
                hand_twist: Vector6::zeros(),
                cue_force_n: Vector3::zeros(),
                cue_torque_nm: Vector3::zeros(),
                cue_target: None,
            };
            if let (_, Decision::Retarget { from, to, reason }) = op.step(percept, 1e-3, &mut rng) {
                decisions.push((t, from, to, reason));
            }
        }
        let (t, from, to, reason) = decisions[0];
        assert_eq!((from, to, reason), (1, 2, RetargetReason::Stalled));
        let start_secs = p.reaction_delay_secs + op.decision_secs();
        assert!((t - (start_secs + 2.0 * p.stall_secs)).abs() < 0.01, "{t}");
        assert_eq!(op.target_index(), Some(2));
    }

    #[test]
    fn backing_out_to_the_pre_grasp_is_progress_not_a_stall() {
        // The seen hand passes 1.4 cm from the grasp on its way in, then backs out slowly
        // toward the pre-grasp pose (6 cm above the grasp): it gets further from the grasp but
        // nearer the pose it aims at. Measured to the grasp, this was two stalls and a target
        // given up within 5 s (clutter, seed 17: P8 timed out); measured to the stage's aim,
        // none. A pre-grasp 12 cm back keeps the hand backing out for the whole 8 s.
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.3),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let mut a = target_at(0.6, 0.0, 0.05);
        a.index = 1;
        let mut b = target_at(0.3, 0.3, 0.05);
        b.index = 2;
        let p = OperatorParams {
            pre_grasp_offset_m: 0.12,
            ..OperatorParams::default()
        };
        let mut op = operator(p, vec![a, b], start);
        let pre_grasp_z = 0.05 + p.pre_grasp_offset_m;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let taken_secs = p.reaction_delay_secs + op.decision_secs();
        let near_secs = taken_secs + 0.5;
        // 0.8 cm/s: 1 cm of progress every 1.25 s, within the 2 s a stall takes.
        let speed = 0.008;
        let mut stages = Vec::new();
        let end_secs = near_secs + 8.0;
        for k in 0..(end_secs / 1e-3) as usize {
            let t = k as f64 * 1e-3;
            let z = if t < near_secs {
                0.3
            } else {
                (0.06 + speed * (t - near_secs)).min(pre_grasp_z - 0.025)
            };
            let world_from_hand = Isometry3::from_parts(
                Translation3::new(if t < near_secs { 0.3 } else { 0.61 }, 0.0, z),
                start.rotation,
            );
            let twist = if t >= near_secs && z < pre_grasp_z - 0.025 {
                Vector6::new(0.0, 0.0, speed, 0.0, 0.0, 0.0)
            } else {
                Vector6::zeros()
            };
            let percept = Percept {
                time_secs: t,
                world_from_hand,
                hand_twist: twist,
                cue_force_n: Vector3::zeros(),
                cue_torque_nm: Vector3::zeros(),
                cue_target: None,
            };
            let (_, d) = op.step(percept, 1e-3, &mut rng);
            assert!(
                !matches!(d, Decision::Retarget { .. }),
                "{t:.3} s: {d:?} (the hand backing out toward the pre-grasp was taken for a stall)"
            );
            if t > near_secs {
                stages.push(op.stage());
            }
        }
        // While it backs out, the operator stays on target 1 and aims at the pre-grasp.
        assert_eq!(op.target_index(), Some(1));
        assert!(
            stages.iter().all(|s| *s == Stage::PreGrasp),
            "{:?}",
            stages.last()
        );
    }

    #[test]
    fn an_operator_who_ignores_cues_never_adopts_one() {
        let start = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.3),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let mut a = target_at(0.6, 0.0, 0.05);
        a.index = 1;
        let mut b = target_at(0.6, 0.3, 0.05);
        b.index = 2;
        let params = OperatorParams {
            cue_compliance: 0.0,
            stall_secs: 100.0,
            ..OperatorParams::default()
        };
        let mut op = operator(params, vec![a, b], start);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for k in 0..5000 {
            let percept = Percept {
                time_secs: k as f64 * 1e-3,
                world_from_hand: start,
                hand_twist: Vector6::zeros(),
                cue_force_n: Vector3::new(0.0, 3.0, 0.0),
                cue_torque_nm: Vector3::zeros(),
                cue_target: Some(2),
            };
            let (_, d) = op.step(percept, 1e-3, &mut rng);
            assert!(!matches!(d, Decision::Retarget { .. }), "tick {k}");
        }
        assert_eq!(op.target_index(), Some(1));
    }

    #[test]
    fn a_compliant_operator_yields_to_the_force() {
        // The planned goal moves along the felt force by compliance · F / K_hand.
        let down = UnitQuaternion::from_euler_angles(PI, 0.0, 0.0);
        let hand = Isometry3::from_parts(Translation3::new(0.5, 0.0, 0.2), down);
        let params = OperatorParams {
            endpoint_noise_ratio: 0.0,
            ..OperatorParams::default()
        };
        let goal = |force: Option<&Vector3<f64>>| {
            let mut op = operator(params, vec![target_at(0.5, 0.1, 0.2)], hand);
            op.stage = Stage::Grasp;
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let felt = Felt {
                force_n: force.copied(),
                torque_nm: None,
            };
            op.plan(0.0, &hand, &felt, &mut rng);
            op.movement.at(100.0).world_from_ref.translation.vector
        };
        let f = Vector3::new(3.0, 0.0, 0.0);
        let shift = goal(Some(&f)) - goal(None);
        let want = f * (params.cue_compliance / params.hand_stiffness_n_per_m);
        assert!((shift - want).norm() < 1e-12, "{shift:?} vs {want:?}");
    }

    #[test]
    fn hand_wrench_is_a_spring_damper_with_feed_forward() {
        let p = OperatorParams::default();
        let mut r = PoseReference::at_rest(Isometry3::translation(0.01, 0.0, 0.0));
        r.acceleration[1] = 2.0;
        let w = hand_wrench(
            &p,
            &r,
            &Isometry3::identity(),
            &Vector6::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
        );
        assert!((w[0] - 0.01 * p.hand_stiffness_n_per_m).abs() < 1e-12);
        assert!((w[1] - 2.0 * p.hand_mass_kg).abs() < 1e-12);
        assert!((w[2] + 0.1 * p.hand_damping_n_s_per_m).abs() < 1e-12);
    }
}
