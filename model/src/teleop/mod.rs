//! The laws of the teleoperation loop, as pure functions of state (the loop itself lives in
//! `graspcue-record`; replay calls the same functions).
//!
//! - [`device`]: the two masters and the slave. A second Panda with joint mirroring and
//!   dynamics compensation (seed 000 eqs. (5), (7), (8)); a 6-DoF impedance device with
//!   Cartesian bilateral spring–damper coupling (seed 001 eqs. (1)–(3)); the slaves integrated
//!   with [`crate::panda::aba`] (RNEA for `c + g` and the computed torque), the Panda master
//!   with [`crate::panda::crba`] + the hand's inertia + [`crate::panda::MassCholesky`].
//! - [`cue`]: the cue policies as values ([`cue::Policy`]): P1 (none), P2–P6 (HG-1, [`hg1`]:
//!   the gradient cue of eqs. (3)–(6) with eq. (12)'s projections, recomputed every tick) and
//!   P7 (HG-2, seed 000 eqs. (9)–(11)), with the zone function and the repulsion shaping, and
//!   P8/P9 ([`guide`]: seed 001's re-ranking every cycle, a zero-force path to the target's
//!   pre-grasp and grasp, orientation alignment; P9 weights the ranking by the post-grasp cost).
//! - [`operator`]: the simulated operator (seeded, stochastic): intuitive first target,
//!   minimum-jerk submovements timed by Fitts' law, hand impedance, reaction delay, motor
//!   noise, re-targeting on a persistent cue, the grasp decision.
//! - [`motion`]: minimum-jerk SE(3) submovements with their velocity and acceleration.
//!
//! Frames: the slave's base `panda_link0` is the world. The Panda master's joint space is the
//! slave's (mirroring), so poses of the master's TCP in its own base compare directly with the
//! slave's; the impedance device has its own workspace, mapped to the slave's by a scale factor.

pub mod cue;
pub mod device;
pub mod guide;
pub mod hg1;
pub mod motion;
pub mod operator;

/// A 6-vector: linear part first (force N or velocity m/s), then angular (torque N·m or rad/s).
pub type Vector6 = nalgebra::Vector6<f64>;

/// Which master the operator holds, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MasterKind {
    /// A second Panda; the slave mirrors its joints (seed 000).
    Panda {
        tracking: device::JointTracking,
        /// The master controller's joint damping, N·m·s/rad.
        joint_damping_nm_s_per_rad: f64,
    },
    /// A 6-DoF impedance device with Cartesian bilateral coupling (seed 001).
    Impedance {
        device: device::ImpedanceDevice,
        coupling: device::CartesianCoupling,
    },
}

impl MasterKind {
    /// The Panda master controller's default joint damping, N·m·s/rad: graspcue's choice (the
    /// seed gives none), the light damping a compliant joint controller adds for stability.
    pub const PANDA_JOINT_DAMPING_NM_S_PER_RAD: f64 = 2.0;

    pub fn as_str(&self) -> &'static str {
        match self {
            MasterKind::Panda { .. } => "panda",
            MasterKind::Impedance { .. } => "impedance",
        }
    }
}

/// The Panda master (seed 000) with the default tracking and joint damping.
impl Default for MasterKind {
    fn default() -> Self {
        MasterKind::Panda {
            tracking: device::JointTracking::default(),
            joint_damping_nm_s_per_rad: MasterKind::PANDA_JOINT_DAMPING_NM_S_PER_RAD,
        }
    }
}

/// The loop's own parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialParams {
    /// Control period, s (1 kHz by default, the Panda's FCI rate).
    pub dt_secs: f64,
    /// The reach phase ends in a timeout after this, s.
    pub timeout_secs: f64,
    /// Finger closing speed (total opening rate), m/s (panda.md: the driver limits it to 0.1).
    pub gripper_speed_m_per_s: f64,
    /// Opening of the gripper during the reach, m.
    pub open_width_m: f64,
    /// The ground-truth contact check of the executed post-grasp motion runs this often, s.
    pub contact_check_period_secs: f64,
}

impl Default for TrialParams {
    fn default() -> Self {
        TrialParams {
            dt_secs: 1e-3,
            timeout_secs: 20.0,
            gripper_speed_m_per_s: 0.1,
            open_width_m: crate::panda::MAX_OPENING_M,
            contact_check_period_secs: 0.01,
        }
    }
}
