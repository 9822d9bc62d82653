//! The scenario sections of a trial: `[trial]`, `[master]`, `[operator]`, `[policy.*]` and
//! `[log]`, each optional, every field optional with the model's default. They become `model`
//! values once ([`TrialSetup`]); the loop never sees these types.
//!
//! ```toml
//! [trial]
//! dt_secs = 0.001                     # control period (1 kHz)
//! timeout_secs = 20.0                 # the reach phase ends in a timeout after this
//! gripper_speed_m_per_s = 0.1         # finger closing speed (total opening rate)
//! open_width_m = 0.08                 # gripper opening during the reach
//! contact_check_period_secs = 0.01    # ground-truth check of the executed post-grasp motion
//!
//! [master]
//! kind = "panda"                      # seed 000: a second Panda, joint mirroring
//! tracking_kp_per_s2 = 2500.0         # slave's computed-torque tracking gains
//! tracking_kd_per_s = 100.0
//! joint_damping_nm_s_per_rad = 2.0    # the master controller's joint damping
//! max_cue_force_n = 30.0              # the cue-force limit of the master as a haptic display
//! # kind = "impedance"                # seed 001: 6-DoF impedance device, Cartesian coupling
//! # mass_kg = 0.4, inertia_kg_m2 = 0.002, damping_n_s_per_m = 2.0, damping_nm_s_per_rad = 0.02,
//! # workspace_scale = 1.5, max_force_n = 30.0, max_torque_nm = 3.0,
//! # stiffness_n_per_m = 1500.0, coupling_damping_n_s_per_m = 80.0 (eq. (1) K_s, K_d),
//! # stiffness_nm_per_rad = 40.0, coupling_damping_nm_s_per_rad = 1.5,
//! # null_stiffness_nm_per_rad = 5.0, null_damping_nm_s_per_rad = 1.0
//!
//! [operator]                          # the simulated operator (model::teleop::operator)
//! intuitive_grasp = "horizontal_bar"  # a [[grasps]] name: the first target is the pool
//!                                     # candidate nearest it (default: the nearest candidate)
//! hand_mass_kg = 1.5                  # hand impedance
//! hand_damping_n_s_per_m = 15.0
//! hand_stiffness_n_per_m = 300.0
//! hand_stiffness_nm_per_rad = 10.0
//! hand_damping_nm_s_per_rad = 0.8
//! reaction_delay_secs = 0.15
//! fitts_a_secs = 0.3                  # Fitts' law MT = a + b log2(D / W + 1)
//! fitts_b_secs_per_bit = 0.2
//! rotation_radius_m = 0.05            # Fitts distance per radian of rotation
//! endpoint_noise_ratio = 0.04         # submovement end-point noise per unit amplitude
//! force_noise_n = 0.3                 # motor noise (Ornstein–Uhlenbeck) ...
//! torque_noise_nm = 0.01
//! noise_time_constant_secs = 0.05     # ... and its correlation time
//! pre_grasp_offset_m = 0.06           # pre-grasp back-off along the approach axis
//! pre_grasp_tolerance_m = 0.02
//! grasp_tolerance_m = 0.01            # grasp when this close ...
//! grasp_tolerance_rad = 0.15
//! still_speed_m_per_s = 0.02          # ... and nearly still
//! still_angular_speed_rad_per_s = 0.2
//! retarget_force_n = 1.5              # adopt the cue's target when it pushes elsewhere this hard ...
//! retarget_dwell_secs = 0.3           # ... for this long / cue_compliance
//! cue_compliance = 0.5                # 0 ignores cues ... 1 yields and adopts readily
//! hick_b_secs_per_bit = 0.15          # decision time b log2(n + 1) for n grasp alternatives
//! force_detection_n = 0.5             # below this a cue is not felt (HG-2: "arrived")
//! stall_secs = 2.0                    # no progress this long: back off and re-plan ...
//! stall_progress_m = 0.01             # ... progress that counts
//! commit_distance_m = 0.02            # no re-targeting (and no stall) this close to the target
//! settle_speed_m_per_s = 0.05         # corrections wait until the seen hand is this slow
//! correction_gain = 0.8               # a correction removes this fraction of the seen error
//! max_lead_m = 0.05                   # ... and puts the reference at most this far past the aim
//! depth_error_ratio = 0.0             # depth misjudgement along the line of sight, per movement
//! depth_bias_ratio = 0.0              # systematic: -0.26 judges depth at 74 % (Renner et al. 2013)
//! # eye_m = [1.05, 0.0, 0.55]         # the viewpoint (default: the first [[camera.views]])
//! internal_model_gain = 0.0           # share of the device's dynamics cancelled by feedforward
//!
//! [policy.hg1]                        # HG-1, P2-P6 (seed 000 eqs. (3)-(6), (12))
//! km = 0.01                           # K_m of eq. (6): N per unit of dH/dp
//! damping_n_s_per_m = 5.0             # B of eq. (6)
//! damping_nm_s_per_rad = 0.2
//! update_period_secs = 0.2            # seed 000: 5 Hz, the cue held between updates (0: every tick)
//! velocity_floor_m_per_s = 0.02      # P5/P6 project on the velocity only above this speed
//! fade_in = false                     # fade-in by the hand's distance to the object (not in the seed)
//! p6_reading = "cancel"               # eq. (12)'s symbol; "negate": the text's reading
//! d1_m = 0.2                          # the fade-in's eq. (11) form
//! d2_m = 0.3
//! sigma_per_m2 = 500.0
//! ik_iterations = 3                   # Gauss-Newton steps per sample and tick
//!
//! [policy.guide]                      # P8/P9 (seed 001 §III): guidance to the re-ranked best
//! stiffness_n_per_m = 150.0           # spring toward the zero-force path
//! damping_n_s_per_m = 8.0             # damping across it (none along it)
//! stiffness_nm_per_rad = 3.0          # orientation alignment along the path
//! damping_nm_s_per_rad = 0.2
//! hysteresis = 0.15                   # a new best must beat the target's score by 15 %
//! cost_weight = 30.0                  # P9: R'' = R' / (1 + w H_normalised)
//!
//! [policy.p7]                         # HG-2 (seed 000 eqs. (9)-(11))
//! reading = "literal"                 # alpha x PD, eq. (9) as written; or "attraction_plus_repulsion"
//! kp_nm_per_rad = 4.0                 # (N m^2/rad in the literal reading: alpha is 1/m)
//! kv_nm_s_per_rad = 0.8
//! kr_nm = 0.2                         # repulsion gain of the second reading (k_r alpha is a force)
//! d_r_m = 0.05                        # eq. (10)
//! d1_m = 0.2                          # eq. (11)
//! d2_m = 0.3
//! sigma_per_m2 = 500.0
//! switch_margin_m = 0.02              # hysteresis of the attraction target
//! rotation_weight_m_per_rad = 0.05    # pose distance: m + this x rad picks the nearest
//! blend_secs = 0.3                    # q_d moves to a new target's over this (minimum jerk)
//!
//! [log]
//! tf_period_secs = 0.02               # /tf of both arms, hand, object and target
//! series_period_secs = 0.01           # /series/* plot topics
//! ```

use crate::scenario::{NamedGrasp, ScenarioError, Validator};
use graspcue_model::teleop::cue::{
    CueLaw, Hg2Params, Hg2Reading, Policy, PolicyId, RenderLimits, P9_COST_WEIGHT,
};
use graspcue_model::teleop::device::{CartesianCoupling, ImpedanceDevice, JointTracking};
use graspcue_model::teleop::guide::GuideParams;
use graspcue_model::teleop::hg1::{Hg1Params, Projection};
use graspcue_model::teleop::operator::OperatorParams;
use graspcue_model::teleop::{MasterKind, TrialParams};
use serde::{Deserialize, Serialize};

/// The top-level tables of the trial sections: what a trial reads and the grasp plan does not.
pub const TRIAL_SECTIONS: [&str; 5] = ["trial", "master", "operator", "policy", "log"];

/// How often the derived topics are written (joint states and cues are every tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogRates {
    pub tf_period_secs: f64,
    pub series_period_secs: f64,
}

impl Default for LogRates {
    fn default() -> Self {
        LogRates {
            tf_period_secs: 0.02,
            series_period_secs: 0.01,
        }
    }
}

/// A section of numbers, each defaulting to a model value and checked on load. The defaults
/// are `<$model>::default()`, or what the function `= $defaults` returns when the trial's defaults differ
/// from the model type's (`[policy.guide]`: P9's cost weight), so that a table that leaves a
/// field out leaves it at the trial's default.
macro_rules! section {
    (@defaults $model:ty) => { <$model>::default() };
    (@defaults $model:ty, $defaults:path) => { $defaults() };
    (
        $(#[$m:meta])* $name:ident => $model:ty $(= $defaults:path)? {
            $( $field:ident : $ty:ty => $check:ident ),* $(,)?
        } $( extra { $( $(#[$em:meta])* $efield:ident : $ety:ty ),* $(,)? } )?
    ) => {
        $(#[$m])*
        #[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $( pub $field: $ty, )*
            $( $( $(#[$em])* pub $efield: $ety, )* )?
        }

        impl Default for $name {
            fn default() -> Self {
                let d: $model = section!(@defaults $model $(, $defaults)?);
                $name {
                    $( $field: d.$field, )*
                    $( $( $efield: Default::default(), )* )?
                }
            }
        }

        impl $name {
            fn check(&self, v: &Validator<'_>, prefix: &str) -> Result<(), ScenarioError> {
                $( v.$check(&format!("{prefix}.{}", stringify!($field)), self.$field as f64)?; )*
                Ok(())
            }

            fn apply(&self, m: &mut $model) {
                $( m.$field = self.$field; )*
            }
        }
    };
}

section! {
    /// `[trial]`.
    TrialSection => TrialParams {
        dt_secs: f64 => positive_step,
        timeout_secs: f64 => positive_one,
        gripper_speed_m_per_s: f64 => positive_one,
        open_width_m: f64 => opening,
        contact_check_period_secs: f64 => positive_one,
    }
}

section! {
    /// `[operator]`.
    OperatorSection => OperatorParams {
        hand_mass_kg: f64 => non_negative_one,
        hand_damping_n_s_per_m: f64 => non_negative_one,
        hand_stiffness_n_per_m: f64 => non_negative_one,
        hand_stiffness_nm_per_rad: f64 => non_negative_one,
        hand_damping_nm_s_per_rad: f64 => non_negative_one,
        reaction_delay_secs: f64 => delay,
        fitts_a_secs: f64 => non_negative_one,
        fitts_b_secs_per_bit: f64 => non_negative_one,
        rotation_radius_m: f64 => non_negative_one,
        endpoint_noise_ratio: f64 => non_negative_one,
        force_noise_n: f64 => non_negative_one,
        torque_noise_nm: f64 => non_negative_one,
        noise_time_constant_secs: f64 => positive_one,
        pre_grasp_offset_m: f64 => non_negative_one,
        pre_grasp_tolerance_m: f64 => positive_one,
        grasp_tolerance_m: f64 => positive_one,
        grasp_tolerance_rad: f64 => positive_one,
        still_speed_m_per_s: f64 => positive_one,
        still_angular_speed_rad_per_s: f64 => positive_one,
        retarget_force_n: f64 => non_negative_one,
        retarget_dwell_secs: f64 => non_negative_one,
        cue_compliance: f64 => fraction,
        hick_b_secs_per_bit: f64 => non_negative_one,
        force_detection_n: f64 => non_negative_one,
        stall_secs: f64 => positive_one,
        stall_progress_m: f64 => non_negative_one,
        commit_distance_m: f64 => non_negative_one,
        settle_speed_m_per_s: f64 => positive_one,
        correction_gain: f64 => positive_one,
        max_lead_m: f64 => non_negative_one,
        depth_error_ratio: f64 => non_negative_one,
        depth_bias_ratio: f64 => depth_bias,
        internal_model_gain: f64 => fraction,
    } extra {
        /// A `[[grasps]]` name: the first target is the pool candidate nearest it.
        intuitive_grasp: Option<String>,
        /// Where the operator views the scene from, m (default: the first camera view).
        eye_m: Option<[f64; 3]>,
    }
}

section! {
    /// `[policy.p7]`.
    Hg2Section => Hg2Params {
        kp_nm_per_rad: f64 => non_negative_one,
        kv_nm_s_per_rad: f64 => non_negative_one,
        kr_nm: f64 => non_negative_one,
        d_r_m: f64 => positive_one,
        d1_m: f64 => non_negative_one,
        d2_m: f64 => positive_one,
        sigma_per_m2: f64 => non_negative_one,
        switch_margin_m: f64 => non_negative_one,
        rotation_weight_m_per_rad: f64 => non_negative_one,
        blend_secs: f64 => non_negative_one,
    } extra {
        /// How eq. (9) is read: `"literal"` (default) or `"attraction_plus_repulsion"`.
        reading: Option<String>,
    }
}

/// The guidance parameters of a scenario that sets none: the model's, with P9's cost weight
/// (P8 ignores it: [`TrialSetup::policy`] sets it to 0 for P8).
fn guide_defaults() -> GuideParams {
    GuideParams {
        cost_weight: P9_COST_WEIGHT,
        ..GuideParams::default()
    }
}

section! {
    /// `[policy.hg1]` (P2–P6; the projection is the policy's).
    Hg1Section => Hg1Params {
        km: f64 => non_negative_one,
        damping_n_s_per_m: f64 => non_negative_one,
        damping_nm_s_per_rad: f64 => non_negative_one,
        update_period_secs: f64 => non_negative_one,
        velocity_floor_m_per_s: f64 => non_negative_one,
        d1_m: f64 => non_negative_one,
        d2_m: f64 => positive_one,
        sigma_per_m2: f64 => non_negative_one,
        ik_iterations: usize => positive_one,
    } extra {
        /// Fade the cue in by the hand's distance to the object (not in the seed).
        fade_in: bool,
        /// P6's reading of eq. (12): `"cancel"` (the symbol, default) or `"negate"` (the text).
        p6_reading: Option<String>,
    }
}

section! {
    /// `[policy.guide]` (P8 and P9; `cost_weight` is P9's).
    GuideSection => GuideParams = guide_defaults {
        stiffness_n_per_m: f64 => non_negative_one,
        damping_n_s_per_m: f64 => non_negative_one,
        stiffness_nm_per_rad: f64 => non_negative_one,
        damping_nm_s_per_rad: f64 => non_negative_one,
        hysteresis: f64 => non_negative_one,
        cost_weight: f64 => non_negative_one,
    }
}

/// The slave's tracking gains under the Panda master, and the master's joint damping.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PandaMasterSection {
    pub tracking_kp_per_s2: f64,
    pub tracking_kd_per_s: f64,
    pub joint_damping_nm_s_per_rad: f64,
    /// The cue-force limit of the master as a haptic display, N.
    pub max_cue_force_n: f64,
}

impl Default for PandaMasterSection {
    fn default() -> Self {
        let t = JointTracking::default();
        PandaMasterSection {
            tracking_kp_per_s2: t.kp_per_s2,
            tracking_kd_per_s: t.kd_per_s,
            joint_damping_nm_s_per_rad: MasterKind::PANDA_JOINT_DAMPING_NM_S_PER_RAD,
            max_cue_force_n: RenderLimits::default().max_force_n,
        }
    }
}

/// The impedance device and its coupling.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ImpedanceMasterSection {
    pub mass_kg: f64,
    pub inertia_kg_m2: f64,
    pub damping_n_s_per_m: f64,
    pub damping_nm_s_per_rad: f64,
    pub workspace_scale: f64,
    pub max_force_n: f64,
    pub max_torque_nm: f64,
    pub stiffness_n_per_m: f64,
    pub coupling_damping_n_s_per_m: f64,
    pub stiffness_nm_per_rad: f64,
    pub coupling_damping_nm_s_per_rad: f64,
    pub null_stiffness_nm_per_rad: f64,
    pub null_damping_nm_s_per_rad: f64,
}

impl Default for ImpedanceMasterSection {
    fn default() -> Self {
        let d = ImpedanceDevice::default();
        let c = CartesianCoupling::default();
        ImpedanceMasterSection {
            mass_kg: d.mass_kg,
            inertia_kg_m2: d.inertia_kg_m2,
            damping_n_s_per_m: d.damping_n_s_per_m,
            damping_nm_s_per_rad: d.damping_nm_s_per_rad,
            workspace_scale: d.workspace_scale,
            max_force_n: d.max_force_n,
            max_torque_nm: d.max_torque_nm,
            stiffness_n_per_m: c.stiffness_n_per_m,
            coupling_damping_n_s_per_m: c.damping_n_s_per_m,
            stiffness_nm_per_rad: c.stiffness_nm_per_rad,
            coupling_damping_nm_s_per_rad: c.damping_nm_s_per_rad,
            null_stiffness_nm_per_rad: c.null_stiffness_nm_per_rad,
            null_damping_nm_s_per_rad: c.null_damping_nm_s_per_rad,
        }
    }
}

/// `[master]`: `kind = "panda"` (the default, also when `kind` is left out) or `"impedance"`.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum MasterSection {
    Panda(PandaMasterSection),
    Impedance(ImpedanceMasterSection),
}

/// By hand: serde's internally tagged enums need the tag, and `[master]` without `kind` is the
/// Panda master (so `max_cue_force_n = 20.0` alone, or a sweep of it, means the default master).
impl<'de> Deserialize<'de> for MasterSection {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let kind = match table.remove("kind") {
            None => "panda".to_string(),
            Some(toml::Value::String(s)) => s,
            Some(v) => {
                return Err(D::Error::custom(format!(
                    "`kind`: expected a string, found {}",
                    v.type_str()
                )))
            }
        };
        let rest = toml::Value::Table(table);
        match kind.as_str() {
            "panda" => PandaMasterSection::deserialize(rest)
                .map(MasterSection::Panda)
                .map_err(D::Error::custom),
            "impedance" => ImpedanceMasterSection::deserialize(rest)
                .map(MasterSection::Impedance)
                .map_err(D::Error::custom),
            other => Err(D::Error::custom(format!(
                "unknown variant `{other}`, expected `panda` or `impedance`"
            ))),
        }
    }
}

impl Default for MasterSection {
    fn default() -> Self {
        MasterSection::Panda(PandaMasterSection::default())
    }
}

/// `[policy]`: one sub-table per parametrised policy.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PolicySection {
    pub hg1: Hg1Section,
    pub guide: GuideSection,
    pub p7: Hg2Section,
}

/// `[log]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LogSection {
    pub tf_period_secs: f64,
    pub series_period_secs: f64,
}

impl Default for LogSection {
    fn default() -> Self {
        let r = LogRates::default();
        LogSection {
            tf_period_secs: r.tf_period_secs,
            series_period_secs: r.series_period_secs,
        }
    }
}

/// The trial sections of a scenario file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrialSections<'a> {
    pub trial: Option<&'a TrialSection>,
    pub master: Option<&'a MasterSection>,
    pub operator: Option<&'a OperatorSection>,
    pub policy: Option<&'a PolicySection>,
    pub log: Option<&'a LogSection>,
}

/// A trial's parameters in model values.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialSetup {
    pub params: TrialParams,
    pub master: MasterKind,
    pub operator: OperatorParams,
    /// Index into `Scenario::grasps` of the operator's intuitive grasp.
    pub intuitive_grasp: Option<usize>,
    pub hg1: Hg1Params,
    /// P6's projection (eq. (12)'s reading).
    pub p6: Projection,
    pub hg2: Hg2Params,
    /// P8/P9; `guide.cost_weight` is P9's (P8 re-ranks by eq. (13) alone).
    pub guide: GuideParams,
    /// What the master renders of every policy's cue.
    pub render: RenderLimits,
    pub log: LogRates,
}

impl TrialSetup {
    /// The policy `id` with this scenario's parameters; `None` for ids whose law does not
    /// exist yet.
    pub fn policy(&self, id: PolicyId) -> Option<Policy> {
        let mut p = Policy::with_defaults(id)?;
        p.render = self.render;
        match &mut p.law {
            CueLaw::Hg2(h) => *h = self.hg2,
            CueLaw::Hg1(h) => {
                *h = Hg1Params {
                    projection: if id == PolicyId::P6 {
                        self.p6
                    } else {
                        h.projection
                    },
                    ..self.hg1
                }
            }
            CueLaw::Guide(g) => {
                let cost_weight = if id == PolicyId::P9 {
                    self.guide.cost_weight
                } else {
                    0.0
                };
                *g = GuideParams {
                    cost_weight,
                    ..self.guide
                }
            }
            CueLaw::None => {}
        }
        Some(p)
    }
}

pub(crate) fn trial_setup(
    v: &Validator<'_>,
    s: &TrialSections<'_>,
    grasps: &[NamedGrasp],
) -> Result<TrialSetup, ScenarioError> {
    let mut params = TrialParams::default();
    if let Some(t) = s.trial {
        t.check(v, "trial")?;
        t.apply(&mut params);
    }
    let mut operator = OperatorParams::default();
    let mut intuitive_grasp = None;
    if let Some(o) = s.operator {
        o.check(v, "operator")?;
        o.apply(&mut operator);
        if let Some(eye) = &o.eye_m {
            v.finite("operator.eye_m", eye)?;
            operator.eye_m = Some((*eye).into());
        }
        if let Some(name) = &o.intuitive_grasp {
            intuitive_grasp =
                Some(grasps.iter().position(|g| &g.name == name).ok_or_else(|| {
                    v.err(
                        "operator.intuitive_grasp",
                        format!("no [[grasps]] entry named {name:?}"),
                    )
                })?);
        }
    }
    let mut hg2 = Hg2Params::default();
    let mut hg1 = Hg1Params::default();
    let mut p6 = Projection::CancelAlongVelocity;
    let mut guide = guide_defaults();
    if let Some(p) = s.policy {
        p.guide.check(v, "policy.guide")?;
        p.guide.apply(&mut guide);
        p.hg1.check(v, "policy.hg1")?;
        p.hg1.apply(&mut hg1);
        hg1.fade_in = p.hg1.fade_in;
        if hg1.d2_m <= hg1.d1_m {
            return Err(v.err("policy.hg1.d2_m", "must exceed d1_m"));
        }
        match p.hg1.p6_reading.as_deref() {
            None | Some("cancel") => {}
            Some("negate") => p6 = Projection::NegateAlongVelocity,
            Some(other) => {
                return Err(v.err(
                    "policy.hg1.p6_reading",
                    format!("{other:?} is not \"cancel\" or \"negate\""),
                ))
            }
        }
        p.p7.check(v, "policy.p7")?;
        p.p7.apply(&mut hg2);
        if hg2.d2_m <= hg2.d1_m {
            return Err(v.err("policy.p7.d2_m", "must exceed d1_m"));
        }
        if let Some(name) = &p.p7.reading {
            hg2.reading = Hg2Reading::from_name(name).ok_or_else(|| {
                v.err(
                    "policy.p7.reading",
                    format!(
                        "{name:?} is not one of {}",
                        Hg2Reading::ALL
                            .iter()
                            .map(|r| format!("{:?}", r.as_str()))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?;
        }
    }
    let mut render = RenderLimits::default();
    let master = match s.master.cloned().unwrap_or_default() {
        MasterSection::Panda(m) => {
            v.positive_one("master.tracking_kp_per_s2", m.tracking_kp_per_s2)?;
            v.positive_one("master.tracking_kd_per_s", m.tracking_kd_per_s)?;
            v.non_negative_one(
                "master.joint_damping_nm_s_per_rad",
                m.joint_damping_nm_s_per_rad,
            )?;
            v.positive_one("master.max_cue_force_n", m.max_cue_force_n)?;
            render.max_force_n = m.max_cue_force_n;
            MasterKind::Panda {
                tracking: JointTracking {
                    kp_per_s2: m.tracking_kp_per_s2,
                    kd_per_s: m.tracking_kd_per_s,
                },
                joint_damping_nm_s_per_rad: m.joint_damping_nm_s_per_rad,
            }
        }
        MasterSection::Impedance(m) => {
            for (f, x) in [
                ("mass_kg", m.mass_kg),
                ("inertia_kg_m2", m.inertia_kg_m2),
                ("workspace_scale", m.workspace_scale),
                ("max_force_n", m.max_force_n),
                ("max_torque_nm", m.max_torque_nm),
            ] {
                v.positive_one(&format!("master.{f}"), x)?;
            }
            for (f, x) in [
                ("damping_n_s_per_m", m.damping_n_s_per_m),
                ("damping_nm_s_per_rad", m.damping_nm_s_per_rad),
                ("stiffness_n_per_m", m.stiffness_n_per_m),
                ("coupling_damping_n_s_per_m", m.coupling_damping_n_s_per_m),
                ("stiffness_nm_per_rad", m.stiffness_nm_per_rad),
                (
                    "coupling_damping_nm_s_per_rad",
                    m.coupling_damping_nm_s_per_rad,
                ),
                ("null_stiffness_nm_per_rad", m.null_stiffness_nm_per_rad),
                ("null_damping_nm_s_per_rad", m.null_damping_nm_s_per_rad),
            ] {
                v.non_negative_one(&format!("master.{f}"), x)?;
            }
            // The device renders the cue within its own force limit.
            render.max_force_n = m.max_force_n;
            MasterKind::Impedance {
                device: ImpedanceDevice {
                    mass_kg: m.mass_kg,
                    inertia_kg_m2: m.inertia_kg_m2,
                    damping_n_s_per_m: m.damping_n_s_per_m,
                    damping_nm_s_per_rad: m.damping_nm_s_per_rad,
                    workspace_scale: m.workspace_scale,
                    max_force_n: m.max_force_n,
                    max_torque_nm: m.max_torque_nm,
                },
                coupling: CartesianCoupling {
                    stiffness_n_per_m: m.stiffness_n_per_m,
                    damping_n_s_per_m: m.coupling_damping_n_s_per_m,
                    stiffness_nm_per_rad: m.stiffness_nm_per_rad,
                    damping_nm_s_per_rad: m.coupling_damping_nm_s_per_rad,
                    null_stiffness_nm_per_rad: m.null_stiffness_nm_per_rad,
                    null_damping_nm_s_per_rad: m.null_damping_nm_s_per_rad,
                },
            }
        }
    };
    let mut log = LogRates::default();
    if let Some(l) = s.log {
        v.positive_one("log.tf_period_secs", l.tf_period_secs)?;
        v.positive_one("log.series_period_secs", l.series_period_secs)?;
        log = LogRates {
            tf_period_secs: l.tf_period_secs,
            series_period_secs: l.series_period_secs,
        };
    }
    Ok(TrialSetup {
        params,
        master,
        operator,
        intuitive_grasp,
        hg1,
        p6,
        hg2,
        guide,
        render,
        log,
    })
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;
    use graspcue_model::teleop::cue::{CueLaw, Policy, PolicyId, P9_COST_WEIGHT};
    use std::path::Path;

    const TASK2: &str = include_str!("../../datasets/scenarios/task2.toml");

    fn policy(extra: &str, id: PolicyId) -> Policy {
        let text = format!("{TASK2}\n{extra}\n");
        let s = Scenario::from_text(Path::new("task2-variant.toml"), &text)
            .unwrap_or_else(|e| panic!("{extra:?}: {e}"));
        s.trial.policy(id).unwrap()
    }

    fn cost_weight(p: &Policy) -> f64 {
        match p.law {
            CueLaw::Guide(g) => g.cost_weight,
            _ => panic!("{:?} is not a guidance law", p.id),
        }
    }

    /// A table that sets a field to its default, or sets some other section, leaves P9 as
    /// it is without the table (regression: any `[policy.*]` table used to set P9's cost weight
    /// to 0, so P9 ran as P8).
    fn check(extra: &str) {
        let plain = policy("", PolicyId::P9);
        assert_eq!(cost_weight(&plain), P9_COST_WEIGHT);
        assert_eq!(policy(extra, PolicyId::P9), plain, "{extra:?}");
        assert_eq!(cost_weight(&policy(extra, PolicyId::P8)), 0.0, "{extra:?}");
    }

    #[test]
    fn a_policy_table_without_cost_weight_keeps_p9s_weight() {
        let g = graspcue_model::teleop::guide::GuideParams::default();
        check(&format!("[policy.guide]\nhysteresis = {:?}", g.hysteresis));
        check("[policy.guide]");
        let h = graspcue_model::teleop::cue::Hg2Params::default();
        check(&format!(
            "[policy.p7]\nkp_nm_per_rad = {:?}",
            h.kp_nm_per_rad
        ));
        check("[policy.hg1]");
    }

    #[test]
    fn a_cost_weight_given_is_p9s_and_never_p8s() {
        let p9 = policy("[policy.guide]\ncost_weight = 3.0", PolicyId::P9);
        assert_eq!(cost_weight(&p9), 3.0);
        let p8 = policy("[policy.guide]\ncost_weight = 3.0", PolicyId::P8);
        assert_eq!(cost_weight(&p8), 0.0);
    }

    fn setup(extra: &str) -> Result<super::TrialSetup, String> {
        let text = format!("{TASK2}\n{extra}\n");
        Scenario::from_text(Path::new("task2-variant.toml"), &text)
            .map(|s| s.trial)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn a_master_table_without_kind_is_the_panda_master() {
        let plain = setup("").unwrap();
        let same = setup("[master]").unwrap();
        assert_eq!(same, plain);
        let named = setup("[master]\nkind = \"panda\"\nmax_cue_force_n = 12.0").unwrap();
        let bare = setup("[master]\nmax_cue_force_n = 12.0").unwrap();
        assert_eq!(bare, named);
        assert_eq!(bare.render.max_force_n, 12.0);
        assert_ne!(bare, plain);
        let imp = setup("[master]\nkind = \"impedance\"\nmax_force_n = 9.0").unwrap();
        assert_eq!(imp.master.as_str(), "impedance");
        for (extra, want) in [
            ("[master]\nkind = \"haptic\"", "unknown variant `haptic`"),
            ("[master]\nkind = 3", "`kind`: expected a string"),
            ("[master]\nmax_force_n = 9.0", "unknown field `max_force_n`"),
        ] {
            let e = setup(extra).unwrap_err();
            assert!(e.contains(want) && e.contains("master"), "{extra}: {e}");
        }
    }

    /// The leaves of a value's `Debug` form (`field: value` and bare values), in order: two
    /// setups with the same structure have leaf lists of the same length, and a field changed
    /// is a leaf that differs.
    fn leaves(x: &impl std::fmt::Debug) -> Vec<String> {
        format!("{x:?}")
            .replace(['{', '}', '(', ')', '[', ']'], ",")
            .split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(str::to_string)
            .collect()
    }

    fn differing(a: &super::TrialSetup, b: &super::TrialSetup) -> Vec<(String, String)> {
        let (la, lb) = (leaves(a), leaves(b));
        assert_eq!(la.len(), lb.len(), "the setups differ in structure");
        la.into_iter().zip(lb).filter(|(x, y)| x != y).collect()
    }

    /// A value other than `x` that every check of the field accepts.
    fn other(x: &toml::Value) -> Option<toml::Value> {
        match x {
            toml::Value::Float(x) if *x > 0.0 => Some(toml::Value::Float(x * 0.9)),
            toml::Value::Float(_) => Some(toml::Value::Float(0.01)),
            toml::Value::Integer(i) => Some(toml::Value::Integer(i + 1)),
            toml::Value::Boolean(b) => Some(toml::Value::Boolean(!b)),
            _ => None,
        }
    }

    /// Every field of every trial section, enumerated from the section's own defaults: an
    /// empty table is the model's defaults, and setting any one field changes exactly one value
    /// of the trial's setup (the class of bug where a table without `cost_weight` set P9's
    /// weight to 0: an empty `[policy.guide]`, or one setting `hysteresis` alone, changed a
    /// second value).
    #[test]
    fn an_empty_section_is_the_defaults_and_one_field_changes_one_value() {
        use super::*;
        use graspcue_model::teleop::cue::{Hg2Params, RenderLimits};
        use graspcue_model::teleop::MasterKind;
        let bare = crate::overrides::without_tables(TASK2, &TRIAL_SECTIONS).unwrap();
        let load = |extra: &str| {
            Scenario::from_text(Path::new("task2-bare.toml"), &format!("{bare}\n{extra}\n"))
                .map(|s| s.trial)
                .unwrap_or_else(|e| panic!("{extra:?}: {e}"))
        };
        let plain = load("");
        // The trial's defaults are the model's (P9's cost weight is the guidance default the
        // trial sections document; P8 zeroes it in `policy`).
        assert_eq!(plain.params, graspcue_model::teleop::TrialParams::default());
        // The operator's eye defaults to the first camera view (the scenario's, not a model
        // constant); every other operator value is the model's.
        let eye = plain
            .operator
            .eye_m
            .expect("the eye defaults to the first camera view");
        let view = crate::Scenario::from_text(Path::new("task2-bare.toml"), &bare)
            .unwrap()
            .cameras[0]
            .world_from_camera
            .translation
            .vector;
        assert_eq!(eye, view);
        assert_eq!(
            plain.operator,
            graspcue_model::teleop::operator::OperatorParams {
                eye_m: Some(eye),
                ..Default::default()
            }
        );
        assert_eq!(plain.hg1, Hg1Params::default());
        assert_eq!(plain.hg2, Hg2Params::default());
        assert_eq!(
            plain.guide,
            GuideParams {
                cost_weight: P9_COST_WEIGHT,
                ..GuideParams::default()
            }
        );
        assert_eq!(plain.master, MasterKind::default());
        assert_eq!(plain.render, RenderLimits::default());
        assert_eq!(plain.log, LogRates::default());
        assert_eq!(plain.p6, Projection::CancelAlongVelocity);
        assert_eq!(plain.intuitive_grasp, None);

        let table = |x: toml::Value| match x {
            toml::Value::Table(t) => t,
            _ => unreachable!("a section serializes as a table"),
        };
        let impedance = "[master]\nkind = \"impedance\"";
        let sections: Vec<(&str, &str, toml::Table)> = vec![
            (
                "trial",
                "",
                table(toml::Value::try_from(TrialSection::default()).unwrap()),
            ),
            (
                "operator",
                "",
                table(toml::Value::try_from(OperatorSection::default()).unwrap()),
            ),
            (
                "policy.hg1",
                "",
                table(toml::Value::try_from(Hg1Section::default()).unwrap()),
            ),
            (
                "policy.guide",
                "",
                table(toml::Value::try_from(GuideSection::default()).unwrap()),
            ),
            (
                "policy.p7",
                "",
                table(toml::Value::try_from(Hg2Section::default()).unwrap()),
            ),
            (
                "master",
                "",
                table(toml::Value::try_from(PandaMasterSection::default()).unwrap()),
            ),
            (
                "master",
                impedance,
                table(toml::Value::try_from(ImpedanceMasterSection::default()).unwrap()),
            ),
            (
                "log",
                "",
                table(toml::Value::try_from(LogSection::default()).unwrap()),
            ),
        ];
        let mut fields = 0;
        for (name, header, defaults) in &sections {
            let head = if header.is_empty() {
                format!("[{name}]")
            } else {
                header.to_string()
            };
            let base = load(header);
            assert_eq!(differing(&load(&head), &base), vec![], "empty [{name}]");
            for (field, value) in defaults {
                let Some(new) = other(value) else { continue };
                let changed = load(&format!("{head}\n{field} = {new}"));
                let diff = differing(&base, &changed);
                // The one field that is two values by design: the impedance device's force
                // limit is also what it renders of a cue (`render.max_force_n`).
                let values = if !header.is_empty() && field == "max_force_n" {
                    2
                } else {
                    1
                };
                assert_eq!(diff.len(), values, "[{name}] {field} = {new}: {diff:?}");
                fields += 1;
            }
        }
        // Every numeric and boolean field was tried (the sections' sizes today: 5 + 32 + 11 +
        // 6 + 10 + 4 + 13 + 2; the count follows the types, so a new field is tried too).
        assert!(fields >= 80, "{fields} fields tried");
    }
}
