//! LoCoMo grasp generation (seed 001 §II.B–C, `reference/locomo.md`) and dynamic re-ranking
//! (seed 001 §III.A, eq. (13)).
//!
//! Pure math on values: a [`PointCloud`] with normals goes in, [`GraspCandidate`]s come out.
//! The pipeline ([`generate`]):
//! 1. per-point local contact moment `C(p)` ([`metric`], eqs. (4)–(9)) with a k-d tree radius
//!    query of radius `rho`;
//! 2. ordered contact pairs within the gripper opening found with the same k-d tree
//!    ([`contact_pairs`]; equal to the reference code's all-pairs search,
//!    [`contact_pairs_brute_force`]), force closure with a `atan(mu)` friction cone;
//! 3. `rotations` gripper orientations about the closing axis, rejected when the open gripper
//!    (palm and finger boxes of a [`ParallelGripper`]) contains a cloud point or reaches below
//!    the table ([`collision`]: a bounding-volume hierarchy with exact point tests, equal to
//!    the brute-force [`free_rotations_brute_force`]);
//! 4. score `R = k · Π C_i^{w_i}` (eq. (11)), with `C_i` the contact point's `C` (the reference
//!    code) or the finger contact moment of eq. (10) ([`ContactMoment::FingerPad`]);
//! 5. the teleop pool: pose-space non-maximum suppression and a top-K cap.
//!
//! Re-ranking ([`rerank`], eq. (13)) scales each score by the normalised closeness of the
//! candidate to the current hand pose.
//!
//! Determinism: no randomness, no clocks; outputs are sorted with total orders (score
//! descending, then contact indices, then rotation index).

pub mod cloud;
pub mod collision;
pub mod generate;
pub mod gripper;
pub mod index;
pub mod metric;
pub mod pairs;
pub mod rerank;

pub use cloud::{voxel_downsample, voxel_representatives, Label, PointCloud};
pub use collision::{free_rotations, free_rotations_brute_force};
pub use generate::{
    attach_object_frames, generate, generate_raw, Contact, GraspCandidate, GraspSet,
};
pub use gripper::{GripperBox, PadSize, ParallelGripper};
pub use index::PointIndex;
pub use metric::{locomo_value, metric, pad_contact_moment, zero_moment_shift, zms_error};
pub use pairs::{cone_cos, contact_pairs, contact_pairs_brute_force, feature_frame, force_closure};
pub use rerank::{
    dual_quaternion_distance, rerank, rerank_poses, rerank_with_cost, DistanceKind, Rerank,
    RerankError,
};

/// Errors of the LoCoMo functions. Bad input is reported, never a panic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LocomoError {
    #[error("cloud vectors differ in length: {points} points, {normals} normals, {labels} labels")]
    LengthMismatch {
        points: usize,
        normals: usize,
        labels: usize,
    },
    #[error("cloud point {index} has a non-finite coordinate or normal")]
    NonFinitePoint { index: usize },
    #[error("cloud point {index} has a zero normal")]
    ZeroNormal { index: usize },
    #[error("invalid parameter: {0}")]
    InvalidParameter(&'static str),
    #[error("invalid gripper model (dimensions must be finite and positive, min ≤ max opening)")]
    InvalidGripper,
}

/// How the per-finger value entering the score of eq. (11) is computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactMoment {
    /// The contact point's own `C(p)`, as the reference code does (default).
    PerPoint,
    /// Seed 001 eq. (10): `1/Ns · Σ C` over the cloud points under the finger pad (within
    /// `depth_m` of the pad plane), `Ns` the most points the pad can cover at
    /// `LocomoParams::resolution_m` (see [`metric::pad_point_capacity`]).
    FingerPad { depth_m: f64 },
}

/// Parameters of the teleop pool (SPEC.md): non-maximum suppression and a top-K cap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoolParams {
    pub nms_translation_m: f64,
    pub nms_rotation_rad: f64,
    pub top_k: usize,
    /// Treat a grasp and its finger-swapped twin (a half turn about the approach axis) as one
    /// pose in the suppression: a symmetric two-finger hand grasps the object the same way.
    pub merge_half_turn: bool,
}

impl Default for PoolParams {
    fn default() -> Self {
        PoolParams {
            nms_translation_m: 0.01,
            nms_rotation_rad: 15f64.to_radians(),
            top_k: 64,
            merge_half_turn: true,
        }
    }
}

/// LoCoMo parameters. `Default` gives the authors' values (`reference/locomo.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocomoParams {
    /// Expected cloud resolution (distance between neighbouring points): 0.008 m.
    pub resolution_m: f64,
    /// Neighbourhood sphere radius `rho` = 4 × resolution = 0.032 m.
    pub rho_m: f64,
    /// `Sigma = sigma_per_rho · rho · I3`; the authors use `rho / 100`, i.e. 0.01.
    pub sigma_per_rho: f64,
    /// Friction coefficient; the cone half-angle is `atan(mu)` (mu = 1 → 45°).
    pub friction_coefficient: f64,
    /// Orientations about the closing axis, evenly spaced over 360° (10 → 36° steps).
    /// At most 64.
    pub rotations: usize,
    /// Weights `w_i` of eq. (11) (summing to 1): 1/2 each.
    pub weights: [f64; 2],
    /// Normalising factor `k` of eq. (11): 1.
    pub score_scale: f64,
    pub contact_moment: ContactMoment,
    /// Pre-grasp offset back along the approach axis: 0.1 m.
    pub pregrasp_distance_m: f64,
    /// Extra height above the table plane the gripper boxes must keep: 0 m.
    pub table_clearance_m: f64,
    /// When set, contact candidates are one representative point per voxel of this size
    /// (the metric and the collision checks still use every point). `None` (the reference):
    /// every point is a contact candidate.
    pub candidate_voxel_m: Option<f64>,
    /// When true, contact candidates are only points labelled as an object (a segmented
    /// scene, as the simulated camera's labels give); obstacle and table points still block
    /// the gripper. `false` (the reference): every point may be a contact.
    pub objects_only: bool,
    pub pool: PoolParams,
}

impl Default for LocomoParams {
    fn default() -> Self {
        LocomoParams {
            resolution_m: 0.008,
            rho_m: 0.032,
            sigma_per_rho: 0.01,
            friction_coefficient: 1.0,
            rotations: 10,
            weights: [0.5, 0.5],
            score_scale: 1.0,
            contact_moment: ContactMoment::PerPoint,
            pregrasp_distance_m: 0.1,
            table_clearance_m: 0.0,
            candidate_voxel_m: None,
            objects_only: false,
            pool: PoolParams::default(),
        }
    }
}

impl LocomoParams {
    /// The variance of `Sigma = sigma_var · I3` (seed 001 eq. (7)): `sigma_per_rho · rho`.
    pub fn sigma_var(&self) -> f64 {
        self.sigma_per_rho * self.rho_m
    }

    /// Checks every parameter is finite and in range.
    pub fn validate(&self) -> Result<(), LocomoError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !pos(self.resolution_m) {
            return Err(LocomoError::InvalidParameter("resolution_m must be > 0"));
        }
        if !pos(self.rho_m) {
            return Err(LocomoError::InvalidParameter("rho_m must be > 0"));
        }
        if !pos(self.sigma_per_rho) {
            return Err(LocomoError::InvalidParameter("sigma_per_rho must be > 0"));
        }
        if !nonneg(self.friction_coefficient) {
            return Err(LocomoError::InvalidParameter(
                "friction_coefficient must be >= 0",
            ));
        }
        if self.rotations == 0 || self.rotations > 64 {
            return Err(LocomoError::InvalidParameter("rotations must be in 1..=64"));
        }
        if !self.weights.iter().all(|&w| nonneg(w)) || !nonneg(self.score_scale) {
            return Err(LocomoError::InvalidParameter(
                "weights and score_scale must be >= 0",
            ));
        }
        if !self.pregrasp_distance_m.is_finite() || !self.table_clearance_m.is_finite() {
            return Err(LocomoError::InvalidParameter(
                "pregrasp_distance_m and table_clearance_m must be finite",
            ));
        }
        if let Some(v) = self.candidate_voxel_m {
            if !pos(v) {
                return Err(LocomoError::InvalidParameter(
                    "candidate_voxel_m must be > 0",
                ));
            }
        }
        if let ContactMoment::FingerPad { depth_m } = self.contact_moment {
            if !pos(depth_m) {
                return Err(LocomoError::InvalidParameter("pad depth_m must be > 0"));
            }
        }
        if !nonneg(self.pool.nms_translation_m) || !nonneg(self.pool.nms_rotation_rad) {
            return Err(LocomoError::InvalidParameter(
                "pool thresholds must be >= 0",
            ));
        }
        Ok(())
    }
}
