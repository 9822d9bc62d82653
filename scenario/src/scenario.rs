//! Scenario files (TOML): the world, the task and every parameter of a session.
//!
//! Every table rejects unknown fields; a parse error names the file, the line and column and
//! the field. Values are validated after parsing (finite numbers, positive sizes, increasing
//! waypoint times, names that resolve) and the error names the file and the field path, e.g.
//! `task1.toml: obstacles[0].half_extents_m: must be finite and positive`.
//!
//! Conventions: lengths in m, angles in rad, times in s; the world frame is the Panda base
//! `panda_link0` (z up). Orientations are roll-pitch-yaw `rpy_rad = [r, p, y]` meaning
//! `R = Rz(y) Ry(p) Rx(r)` (URDF convention).
//!
//! ```toml
//! name = "task1"                      # identifier, used in logs and reports
//! description = "..."                 # free text (optional)
//!
//! [robot]
//! q_start_rad = [0, -0.785, 0, -2.356, 0, 1.571, 0.785]   # slave start (optional: q_ready)
//!
//! [table]
//! height_m = 0.0                      # the table top is the plane z = height_m
//! center_xy_m = [0.5, 0.0]            # drawing only
//! size_xy_m = [1.0, 1.4]              # drawing only
//!
//! [[obstacles]]                       # convex polytopes A x <= b
//! name = "wall"
//! kind = "box"                        # "box" or "hull"
//! center_m = [0.5, 0.3, 0.15]         # box: centre ...
//! half_extents_m = [0.2, 0.02, 0.15]  # ... half sizes ...
//! rpy_rad = [0, 0, 0]                 # ... and orientation (optional)
//! # kind = "hull": points_m = [[x, y, z], ...] (at least 4, not coplanar)
//!
//! [[objects]]
//! name = "bar"
//! position_m = [0.5, -0.2, 0.02]      # ^r x_c at rest: the CoM frame
//! rpy_rad = [0, 0, 0]
//! [[objects.parts]]                   # in the CoM frame
//! kind = "box"                        # "box" (size_m) or "cylinder" (radius_m, height_m, axis z)
//! center_m = [0, 0, 0]
//! size_m = [0.04, 0.16, 0.04]
//!
//! [task]                              # the post-grasp motion (optional)
//! object = "bar"                      # which object is carried
//! dt_secs = 0.05                      # sampling step of the post-grasp path and of H
//! [[task.waypoints]]                  # ^r x_c(t), joined by minimum-jerk segments
//! time_secs = 0.0
//! position_m = [0.5, -0.2, 0.02]
//! rpy_rad = [0, 0, 0]
//!
//! [cost]
//! delta_m = 0.01                      # delta of seed 000 eq. (2)
//!
//! [camera]                            # the simulated RGB-D sensor (optional: defaults below)
//! width = 320                         # pixels
//! height = 240
//! hfov_rad = 1.0                      # horizontal field of view
//! min_depth_m = 0.1
//! max_depth_m = 3.0
//! noise_sigma_m = 0.0005              # Gaussian depth noise (seeded)
//! merge_voxel_m = 0.004               # voxel downsampling of the merged views (optional)
//! keep_table = false                  # keep or drop the table points ...
//! table_crop_m = 0.003                # ... and anything this close above it
//! [[camera.views]]                    # one or more calibrated views
//! position_m = [1.0, 0.0, 0.6]
//! look_at_m = [0.5, 0.0, 0.0]
//!
//! [locomo]                            # seed 001 §II.B–C (optional: the authors' values)
//! resolution_m = 0.008                # expected cloud resolution
//! rho_m = 0.032                       # neighbourhood sphere radius
//! friction_coefficient = 1.0          # 45° cone
//! rotations = 10                      # orientations about the closing axis
//! candidate_voxel_m = 0.008           # one contact candidate per voxel (omit: every point)
//! finger_pad = false                  # eq. (10) pad moment instead of the per-point value
//! objects_only = true                 # contacts only on object points (obstacles still block)
//! rerank_distance = "translation"     # eq. (13) distance: "translation" or "dual_quaternion"
//! nms_translation_m = 0.01            # teleop pool: pose-space non-maximum suppression ...
//! nms_rotation_rad = 0.2618
//! top_k = 64                          # ... and a cap
//!
//! seed = 1                            # top level: the RNG seed of camera noise and operator
//!
//! [[grasps]]                          # named grasps ^c x_g (object frame), e.g. the intuitive one
//! name = "intuitive"
//! object = "bar"
//! position_m = [0, 0, 0]
//! rpy_rad = [3.14159, 0, 0]           # TCP z (approach) down
//! opening_m = 0.04                    # finger opening when closed on the object
//! ```

use crate::trial_config::{
    trial_setup, LogSection, MasterSection, OperatorSection, PolicySection, TrialSection,
    TrialSections, TrialSetup,
};
use graspcue_model::camera::{look_at, DepthCamera, Intrinsics};
use graspcue_model::cost::CostParams;
use graspcue_model::evaluate::{
    evaluate_grasp, evaluate_grasp_best_start, GraspEvaluation, TaskMotion,
};
use graspcue_model::locomo::{ContactMoment, DistanceKind, LocomoParams};
use graspcue_model::panda::{fk, Data, FrameId, JointVector, Model};
use graspcue_model::scene::trajectory::{Trajectory, Waypoint};
use graspcue_model::scene::{Object, Obstacle, Part, Polytope, Scene, SceneError, Table};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A scenario file that could not be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown field, wrong type, missing field); the message
    /// carries toml's line, column and field.
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    /// A value that parsed but makes no sense.
    #[error("{path}: {field}: {problem}")]
    Invalid {
        path: PathBuf,
        field: String,
        problem: String,
    },
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub robot: RobotSection,
    pub table: TableSection,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSection>,
    pub objects: Vec<ObjectSection>,
    pub task: Option<TaskSection>,
    #[serde(default)]
    pub cost: CostSection,
    #[serde(default)]
    pub grasps: Vec<GraspSection>,
    #[serde(default)]
    pub camera: Option<CameraSection>,
    #[serde(default = "default_locomo_section")]
    pub locomo: LocomoSection,
    /// Seed of the run's one RNG (camera noise, operator); default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The trial sections (see [`crate::trial_config`]).
    pub trial: Option<TrialSection>,
    pub master: Option<MasterSection>,
    pub operator: Option<OperatorSection>,
    pub policy: Option<PolicySection>,
    pub log: Option<LogSection>,
}

fn default_locomo_section() -> LocomoSection {
    LocomoSection {
        resolution_m: None,
        rho_m: None,
        friction_coefficient: None,
        rotations: None,
        candidate_voxel_m: None,
        finger_pad: false,
        objects_only: true,
        rerank_distance: RerankDistance::Translation,
        nms_translation_m: None,
        nms_rotation_rad: None,
        top_k: None,
    }
}

fn default_seed() -> u64 {
    1
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    #[serde(default = "default_width")]
    pub width: u32,
    #[serde(default = "default_height")]
    pub height: u32,
    #[serde(default = "default_hfov")]
    pub hfov_rad: f64,
    #[serde(default = "default_min_depth")]
    pub min_depth_m: f64,
    #[serde(default = "default_max_depth")]
    pub max_depth_m: f64,
    #[serde(default)]
    pub noise_sigma_m: f64,
    pub merge_voxel_m: Option<f64>,
    #[serde(default)]
    pub keep_table: bool,
    #[serde(default = "default_table_crop")]
    pub table_crop_m: f64,
    pub views: Vec<ViewSection>,
}

fn default_width() -> u32 {
    320
}
fn default_height() -> u32 {
    240
}
fn default_hfov() -> f64 {
    1.0
}
fn default_min_depth() -> f64 {
    0.1
}
fn default_max_depth() -> f64 {
    3.0
}
fn default_table_crop() -> f64 {
    0.003
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ViewSection {
    #[serde(deserialize_with = "exact::array")]
    pub position_m: [f64; 3],
    #[serde(deserialize_with = "exact::array")]
    pub look_at_m: [f64; 3],
}

/// The `[locomo] rerank_distance` choice.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RerankDistance {
    #[default]
    Translation,
    DualQuaternion,
}

fn default_true() -> bool {
    true
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LocomoSection {
    pub resolution_m: Option<f64>,
    pub rho_m: Option<f64>,
    pub friction_coefficient: Option<f64>,
    pub rotations: Option<usize>,
    pub candidate_voxel_m: Option<f64>,
    #[serde(default)]
    pub finger_pad: bool,
    /// Contacts only on object points (default true: the camera's labels segment the scene).
    #[serde(default = "default_true")]
    pub objects_only: bool,
    /// Distance of the eq. (13) re-ranking: "translation" (the seed's) or "dual_quaternion".
    #[serde(default)]
    pub rerank_distance: RerankDistance,
    pub nms_translation_m: Option<f64>,
    pub nms_rotation_rad: Option<f64>,
    pub top_k: Option<usize>,
}

#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Slave joint configuration at the start of a trial; default `q_ready`.
    #[serde(default, deserialize_with = "exact::option_array")]
    pub q_start_rad: Option<[f64; 7]>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TableSection {
    pub height_m: f64,
    #[serde(default = "default_table_center")]
    #[serde(deserialize_with = "exact::array")]
    pub center_xy_m: [f64; 2],
    #[serde(default = "default_table_size")]
    #[serde(deserialize_with = "exact::array")]
    pub size_xy_m: [f64; 2],
}

fn default_table_center() -> [f64; 2] {
    [0.5, 0.0]
}

fn default_table_size() -> [f64; 2] {
    [1.0, 1.4]
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ObstacleSection {
    Box {
        name: String,
        #[serde(deserialize_with = "exact::array")]
        center_m: [f64; 3],
        #[serde(deserialize_with = "exact::array")]
        half_extents_m: [f64; 3],
        #[serde(default)]
        #[serde(deserialize_with = "exact::array")]
        rpy_rad: [f64; 3],
    },
    Hull {
        name: String,
        points_m: Vec<[f64; 3]>,
    },
}

impl ObstacleSection {
    pub fn name(&self) -> &str {
        match self {
            ObstacleSection::Box { name, .. } | ObstacleSection::Hull { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectSection {
    pub name: String,
    #[serde(deserialize_with = "exact::array")]
    pub position_m: [f64; 3],
    #[serde(default)]
    #[serde(deserialize_with = "exact::array")]
    pub rpy_rad: [f64; 3],
    pub parts: Vec<PartSection>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum PartSection {
    Box {
        #[serde(default)]
        #[serde(deserialize_with = "exact::array")]
        center_m: [f64; 3],
        #[serde(default)]
        #[serde(deserialize_with = "exact::array")]
        rpy_rad: [f64; 3],
        #[serde(deserialize_with = "exact::array")]
        size_m: [f64; 3],
    },
    Cylinder {
        #[serde(default)]
        #[serde(deserialize_with = "exact::array")]
        center_m: [f64; 3],
        #[serde(default)]
        #[serde(deserialize_with = "exact::array")]
        rpy_rad: [f64; 3],
        radius_m: f64,
        height_m: f64,
    },
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaskSection {
    pub object: String,
    #[serde(default = "default_dt")]
    pub dt_secs: f64,
    pub waypoints: Vec<WaypointSection>,
}

fn default_dt() -> f64 {
    0.05
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WaypointSection {
    pub time_secs: f64,
    #[serde(deserialize_with = "exact::array")]
    pub position_m: [f64; 3],
    #[serde(default)]
    #[serde(deserialize_with = "exact::array")]
    pub rpy_rad: [f64; 3],
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CostSection {
    #[serde(default = "default_delta")]
    pub delta_m: f64,
}

impl Default for CostSection {
    fn default() -> Self {
        CostSection {
            delta_m: default_delta(),
        }
    }
}

fn default_delta() -> f64 {
    0.01
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GraspSection {
    pub name: String,
    pub object: String,
    #[serde(deserialize_with = "exact::array")]
    pub position_m: [f64; 3],
    #[serde(default)]
    #[serde(deserialize_with = "exact::array")]
    pub rpy_rad: [f64; 3],
    #[serde(default = "default_opening")]
    pub opening_m: f64,
}

fn default_opening() -> f64 {
    0.04
}

/// A named grasp `^c x_g`.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedGrasp {
    pub name: String,
    pub object: usize,
    pub com_from_grasp: Isometry3<f64>,
    pub opening_m: f64,
}

/// The post-grasp task in model values.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    pub object: usize,
    pub dt_secs: f64,
    pub trajectory: Trajectory,
}

/// A validated scenario: the source text and its model values.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub path: PathBuf,
    /// The file's text, exactly as read (logged as metadata and attachment).
    pub text: String,
    pub file: ScenarioFile,
    pub scene: Scene,
    pub q_start: JointVector,
    pub task: Option<Task>,
    pub cost: CostParams,
    pub grasps: Vec<NamedGrasp>,
    /// The cameras (defaults: two views over the table when the file has no `[camera]`).
    pub cameras: Vec<DepthCamera>,
    pub merge_voxel_m: Option<f64>,
    pub locomo: LocomoParams,
    /// The distance of seed 001 eq. (13).
    pub rerank_distance: DistanceKind,
    pub seed: u64,
    /// The trial's parameters: loop, master, operator, policies, log rates.
    pub trial: TrialSetup,
}

/// Fixed-size arrays that reject a wrong length (serde's arrays accept trailing elements from
/// TOML and drop them silently).
mod exact {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer};

    pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        let n = v.len();
        v.try_into()
            .map_err(|_| D::Error::invalid_length(n, &format!("an array of {N} numbers").as_str()))
    }

    pub fn option_array<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<Option<[f64; N]>, D::Error> {
        array(d).map(Some)
    }
}

/// `R = Rz(y) Ry(p) Rx(r)`.
pub fn pose_from_rpy(position_m: &[f64; 3], rpy_rad: &[f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(position_m[0], position_m[1], position_m[2]),
        UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2]),
    )
}

pub(crate) struct Validator<'a> {
    path: &'a Path,
}

impl Validator<'_> {
    pub(crate) fn err(
        &self,
        field: impl Into<String>,
        problem: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::Invalid {
            path: self.path.to_path_buf(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    pub(crate) fn finite(&self, field: &str, v: &[f64]) -> Result<(), ScenarioError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(self.err(field, "must be finite numbers"))
        }
    }

    fn positive(&self, field: &str, v: &[f64]) -> Result<(), ScenarioError> {
        if v.iter().all(|x| x.is_finite() && *x > 0.0) {
            Ok(())
        } else {
            Err(self.err(field, "must be finite and positive"))
        }
    }

    fn within(&self, field: &str, x: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
        if x.is_finite() && x >= lo && x <= hi {
            Ok(())
        } else {
            Err(self.err(field, format!("must be between {lo} and {hi}")))
        }
    }

    pub(crate) fn positive_one(&self, field: &str, x: f64) -> Result<(), ScenarioError> {
        self.positive(field, &[x])
    }

    pub(crate) fn non_negative_one(&self, field: &str, x: f64) -> Result<(), ScenarioError> {
        if x.is_finite() && x >= 0.0 {
            Ok(())
        } else {
            Err(self.err(field, "must be finite and non-negative"))
        }
    }

    /// A control period: 10 µs to 10 ms.
    pub(crate) fn positive_step(&self, field: &str, x: f64) -> Result<(), ScenarioError> {
        self.within(field, x, 1e-5, 1e-2)
    }

    pub(crate) fn opening(&self, field: &str, x: f64) -> Result<(), ScenarioError> {
        self.within(field, x, 0.0, graspcue_model::panda::MAX_OPENING_M)
    }

    /// A reaction delay: 0 to 1 s.
    pub(crate) fn delay(&self, field: &str, x: f64) -> Result<(), ScenarioError> {
        self.within(field, x, 0.0, 1.0)
    }

    /// A fraction: 0 to 1.
    pub(crate) fn fraction(&self, field: &str, x: f64) -> Result<(), ScenarioError> {
        self.within(field, x, 0.0, 1.0)
    }

    /// A systematic depth misjudgement, as the mean of a scale `1 + b`: above -0.9 (a view
    /// that removes nine tenths of every depth error is not one to correct by) and at most 1.
    pub(crate) fn depth_bias(&self, field: &str, x: f64) -> Result<(), ScenarioError> {
        self.within(field, x, -0.9, 1.0)
    }
}

/// Two views over the table: front-high and side-high, both looking at the table centre.
fn default_camera_section(scene: &Scene) -> CameraSection {
    let [cx, cy] = scene.table.center_xy_m;
    let z = scene.table.height_m;
    CameraSection {
        width: default_width(),
        height: default_height(),
        hfov_rad: default_hfov(),
        min_depth_m: default_min_depth(),
        max_depth_m: default_max_depth(),
        noise_sigma_m: 0.0,
        merge_voxel_m: Some(0.004),
        keep_table: false,
        table_crop_m: default_table_crop(),
        views: vec![
            ViewSection {
                position_m: [cx + 0.6, cy, z + 0.6],
                look_at_m: [cx, cy, z],
            },
            ViewSection {
                position_m: [cx, cy - 0.6, z + 0.6],
                look_at_m: [cx, cy, z],
            },
        ],
    }
}

fn cameras(
    v: &Validator<'_>,
    section: Option<&CameraSection>,
    scene: &Scene,
) -> Result<(Vec<DepthCamera>, Option<f64>), ScenarioError> {
    let default = default_camera_section(scene);
    let c = section.unwrap_or(&default);
    if c.width == 0 || c.height == 0 || c.width > 4096 || c.height > 4096 {
        return Err(v.err("camera.width", "image size must be 1..4096 pixels"));
    }
    if !(c.hfov_rad.is_finite() && c.hfov_rad > 0.0 && c.hfov_rad < 3.0) {
        return Err(v.err("camera.hfov_rad", "must be in (0, 3) rad"));
    }
    v.positive("camera.min_depth_m", &[c.min_depth_m])?;
    v.positive("camera.max_depth_m", &[c.max_depth_m])?;
    if c.max_depth_m <= c.min_depth_m {
        return Err(v.err("camera.max_depth_m", "must exceed min_depth_m"));
    }
    if !(c.noise_sigma_m.is_finite() && c.noise_sigma_m >= 0.0) {
        return Err(v.err("camera.noise_sigma_m", "must be finite and non-negative"));
    }
    if let Some(m) = c.merge_voxel_m {
        v.positive("camera.merge_voxel_m", &[m])?;
    }
    if !(c.table_crop_m.is_finite() && c.table_crop_m >= 0.0) {
        return Err(v.err("camera.table_crop_m", "must be finite and non-negative"));
    }
    if c.views.is_empty() {
        return Err(v.err("camera.views", "at least one view is needed"));
    }
    let mut out = Vec::new();
    for (i, view) in c.views.iter().enumerate() {
        let f = format!("camera.views[{i}]");
        v.finite(&format!("{f}.position_m"), &view.position_m)?;
        v.finite(&format!("{f}.look_at_m"), &view.look_at_m)?;
        let eye = Point3::from(view.position_m);
        let target = Point3::from(view.look_at_m);
        let pose = look_at(&eye, &target, &Vector3::z())
            .or_else(|| look_at(&eye, &target, &Vector3::x()))
            .ok_or_else(|| v.err(format!("{f}.look_at_m"), "must differ from position_m"))?;
        let mut cam = DepthCamera::new(Intrinsics::from_fov(c.width, c.height, c.hfov_rad), pose);
        cam.min_depth_m = c.min_depth_m;
        cam.max_depth_m = c.max_depth_m;
        cam.noise_sigma_m = c.noise_sigma_m;
        cam.keep_table = c.keep_table;
        cam.table_crop_m = c.table_crop_m;
        out.push(cam);
    }
    Ok((out, c.merge_voxel_m))
}

fn locomo_params(v: &Validator<'_>, s: &LocomoSection) -> Result<LocomoParams, ScenarioError> {
    let mut p = LocomoParams::default();
    if let Some(x) = s.resolution_m {
        p.resolution_m = x;
    }
    if let Some(x) = s.rho_m {
        p.rho_m = x;
    }
    if let Some(x) = s.friction_coefficient {
        p.friction_coefficient = x;
    }
    if let Some(x) = s.rotations {
        p.rotations = x;
    }
    p.candidate_voxel_m = s.candidate_voxel_m;
    p.objects_only = s.objects_only;
    if s.finger_pad {
        p.contact_moment = ContactMoment::FingerPad {
            depth_m: p.resolution_m,
        };
    }
    if let Some(x) = s.nms_translation_m {
        p.pool.nms_translation_m = x;
    }
    if let Some(x) = s.nms_rotation_rad {
        p.pool.nms_rotation_rad = x;
    }
    if let Some(x) = s.top_k {
        p.pool.top_k = x;
    }
    p.validate().map_err(|e| v.err("locomo", e.to_string()))?;
    Ok(p)
}

/// A TOML error on one line: `line L, column C, field `table.key`: problem` (toml's own
/// message is several lines with a source excerpt).
fn parse_message(text: &str, e: &toml::de::Error) -> String {
    let problem = e.message().trim().replace('\n', " ");
    let Some(span) = e.span() else {
        return problem;
    };
    let start = span.start.min(text.len());
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let column = before.chars().rev().take_while(|c| *c != '\n').count() + 1;
    let this_line = text[start..].lines().next().unwrap_or("");
    let line_text = format!("{}{}", before.rsplit('\n').next().unwrap_or(""), this_line);
    // The table the line is in: the nearest header above it.
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|h| h.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    let key = line_text
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('#') && !k.starts_with('['));
    let field = match (table, key) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (None, Some(k)) => Some(k),
        (Some(_), None) if line_text.trim().starts_with('[') => Some(
            line_text
                .trim()
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string(),
        ),
        (t, None) => t,
    };
    match field {
        Some(f) => format!("line {line}, column {column}, field `{f}`: {problem}"),
        None => format!("line {line}, column {column}: {problem}"),
    }
}

impl Scenario {
    /// Read, parse and validate a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_text(path, &text)
    }

    /// Parse and validate scenario text; `path` names it in errors.
    pub fn from_text(path: &Path, text: &str) -> Result<Scenario, ScenarioError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: parse_message(text, &e),
        })?;
        let v = Validator { path };
        let model = Model::panda_with_hand();
        let q_start = match file.robot.q_start_rad {
            Some(q) => {
                v.finite("robot.q_start_rad", &q)?;
                let q = JointVector::from_column_slice(&q);
                if !model.within_limits(&q, 0.0) {
                    return Err(v.err("robot.q_start_rad", "outside the Panda's joint limits"));
                }
                q
            }
            None => Model::q_ready(),
        };
        let t = &file.table;
        v.finite("table.height_m", &[t.height_m])?;
        v.finite("table.center_xy_m", &t.center_xy_m)?;
        v.positive("table.size_xy_m", &t.size_xy_m)?;
        let mut obstacles = Vec::new();
        let mut names = std::collections::BTreeSet::new();
        for (i, o) in file.obstacles.iter().enumerate() {
            let field = |f: &str| format!("obstacles[{i}].{f}");
            if !names.insert(o.name().to_string()) {
                return Err(v.err(
                    field("name"),
                    format!("duplicate obstacle name {:?}", o.name()),
                ));
            }
            let polytope = match o {
                ObstacleSection::Box {
                    center_m,
                    half_extents_m,
                    rpy_rad,
                    ..
                } => {
                    v.finite(&field("center_m"), center_m)?;
                    v.finite(&field("rpy_rad"), rpy_rad)?;
                    v.positive(&field("half_extents_m"), half_extents_m)?;
                    Polytope::from_box(
                        &pose_from_rpy(center_m, rpy_rad),
                        &Vector3::from(*half_extents_m),
                    )
                    .map_err(|e| v.err(field("half_extents_m"), e.to_string()))?
                }
                ObstacleSection::Hull { points_m, .. } => {
                    for (k, p) in points_m.iter().enumerate() {
                        v.finite(&field(&format!("points_m[{k}]")), p)?;
                    }
                    let pts: Vec<Point3<f64>> = points_m.iter().map(|p| Point3::from(*p)).collect();
                    Polytope::from_hull(&pts)
                        .map_err(|e| v.err(field("points_m"), e.to_string()))?
                }
            };
            obstacles.push(Obstacle {
                name: o.name().to_string(),
                polytope,
            });
        }
        let mut objects = Vec::new();
        if file.objects.is_empty() {
            return Err(v.err("objects", "at least one object is needed"));
        }
        let mut object_names = std::collections::BTreeSet::new();
        for (i, o) in file.objects.iter().enumerate() {
            let field = |f: &str| format!("objects[{i}].{f}");
            if !object_names.insert(o.name.clone()) {
                return Err(v.err(field("name"), format!("duplicate object name {:?}", o.name)));
            }
            v.finite(&field("position_m"), &o.position_m)?;
            v.finite(&field("rpy_rad"), &o.rpy_rad)?;
            if o.parts.is_empty() {
                return Err(v.err(field("parts"), "an object needs at least one part"));
            }
            let mut parts = Vec::new();
            for (k, p) in o.parts.iter().enumerate() {
                let pf = |f: &str| format!("objects[{i}].parts[{k}].{f}");
                parts.push(match p {
                    PartSection::Box {
                        center_m,
                        rpy_rad,
                        size_m,
                    } => {
                        v.finite(&pf("center_m"), center_m)?;
                        v.finite(&pf("rpy_rad"), rpy_rad)?;
                        v.positive(&pf("size_m"), size_m)?;
                        Part::Box {
                            com_from_part: pose_from_rpy(center_m, rpy_rad),
                            half_extents_m: Vector3::from(*size_m) * 0.5,
                        }
                    }
                    PartSection::Cylinder {
                        center_m,
                        rpy_rad,
                        radius_m,
                        height_m,
                    } => {
                        v.finite(&pf("center_m"), center_m)?;
                        v.finite(&pf("rpy_rad"), rpy_rad)?;
                        v.positive(&pf("radius_m"), &[*radius_m])?;
                        v.positive(&pf("height_m"), &[*height_m])?;
                        Part::Cylinder {
                            com_from_part: pose_from_rpy(center_m, rpy_rad),
                            radius_m: *radius_m,
                            half_height_m: height_m / 2.0,
                        }
                    }
                });
            }
            objects.push(Object {
                name: o.name.clone(),
                world_from_com: pose_from_rpy(&o.position_m, &o.rpy_rad),
                parts,
            });
        }
        let scene = Scene {
            table: Table {
                height_m: t.height_m,
                center_xy_m: t.center_xy_m,
                size_xy_m: t.size_xy_m,
            },
            obstacles,
            objects,
        };
        let task = match &file.task {
            None => None,
            Some(ts) => {
                let object = scene.object_index(&ts.object).ok_or_else(|| {
                    v.err("task.object", format!("no object named {:?}", ts.object))
                })?;
                v.positive("task.dt_secs", &[ts.dt_secs])?;
                let mut wps = Vec::new();
                for (k, w) in ts.waypoints.iter().enumerate() {
                    v.finite(&format!("task.waypoints[{k}].time_secs"), &[w.time_secs])?;
                    v.finite(&format!("task.waypoints[{k}].position_m"), &w.position_m)?;
                    v.finite(&format!("task.waypoints[{k}].rpy_rad"), &w.rpy_rad)?;
                    wps.push(Waypoint {
                        time_secs: w.time_secs,
                        world_from_com: pose_from_rpy(&w.position_m, &w.rpy_rad),
                    });
                }
                let trajectory =
                    Trajectory::new(wps).map_err(|e| v.err("task.waypoints", e.to_string()))?;
                let samples = (trajectory.end_secs() - trajectory.start_secs()) / ts.dt_secs;
                if ts.dt_secs < 1e-4 || samples > 100_000.0 {
                    return Err(v.err(
                        "task.dt_secs",
                        format!(
                            "{} s gives {samples:.0} samples; at least 1e-4 s and at most 100000 samples",
                            ts.dt_secs
                        ),
                    ));
                }
                Some(Task {
                    object,
                    dt_secs: ts.dt_secs,
                    trajectory,
                })
            }
        };
        v.positive("cost.delta_m", &[file.cost.delta_m])?;
        let cost = CostParams {
            delta_m: file.cost.delta_m,
            dt_secs: task.as_ref().map(|t| t.dt_secs).unwrap_or(default_dt()),
        };
        let mut grasps = Vec::new();
        for (i, g) in file.grasps.iter().enumerate() {
            let field = |f: &str| format!("grasps[{i}].{f}");
            let object = scene
                .object_index(&g.object)
                .ok_or_else(|| v.err(field("object"), format!("no object named {:?}", g.object)))?;
            v.finite(&field("position_m"), &g.position_m)?;
            v.finite(&field("rpy_rad"), &g.rpy_rad)?;
            if !(g.opening_m.is_finite()
                && g.opening_m >= 0.0
                && g.opening_m <= graspcue_model::panda::MAX_OPENING_M)
            {
                return Err(v.err(field("opening_m"), "must be between 0 and 0.08 m"));
            }
            grasps.push(NamedGrasp {
                name: g.name.clone(),
                object,
                com_from_grasp: pose_from_rpy(&g.position_m, &g.rpy_rad),
                opening_m: g.opening_m,
            });
        }
        let (cameras, merge_voxel_m) = cameras(&v, file.camera.as_ref(), &scene)?;
        let locomo = locomo_params(&v, &file.locomo)?;
        let mut trial = trial_setup(
            &v,
            &TrialSections {
                trial: file.trial.as_ref(),
                master: file.master.as_ref(),
                operator: file.operator.as_ref(),
                policy: file.policy.as_ref(),
                log: file.log.as_ref(),
            },
            &grasps,
        )?;
        // The operator watches through the first camera view unless told otherwise.
        if trial.operator.eye_m.is_none() {
            trial.operator.eye_m = cameras
                .first()
                .map(|c| c.world_from_camera.translation.vector);
        }
        let rerank_distance = match file.locomo.rerank_distance {
            RerankDistance::Translation => DistanceKind::Translation,
            RerankDistance::DualQuaternion => DistanceKind::DualQuaternion,
        };
        // P8/P9 re-rank with the scenario's eq. (13) distance.
        trial.guide.distance = rerank_distance;
        Ok(Scenario {
            trial,
            cameras,
            merge_voxel_m,
            locomo,
            rerank_distance,
            seed: file.seed,
            path: path.to_path_buf(),
            text: text.to_string(),
            file,
            scene,
            q_start,
            task,
            cost,
            grasps,
        })
    }

    /// "What would this grasp cost me later?": the post-grasp path (seed 000 §II), cost,
    /// gradient and ground truth of `^c x_g` on the task's carried object. The seed is silent
    /// on the arm configuration at the grasp; graspcue's reading is the best clean path over
    /// several initial configurations, chosen deterministically ([`evaluate_grasp_best_start`]
    /// from the start configuration with the default
    /// [`StartOptions`](graspcue_model::evaluate::StartOptions)). `None` when the scenario has
    /// no `[task]`.
    pub fn evaluate_grasp(
        &self,
        model: &Model,
        data: &mut Data,
        com_from_grasp: &Isometry3<f64>,
        opening_m: f64,
    ) -> Option<Result<GraspEvaluation, SceneError>> {
        let task = self.task.as_ref()?;
        let motion = TaskMotion {
            object: task.object,
            trajectory: &task.trajectory,
            dt_secs: task.dt_secs,
        };
        Some(evaluate_grasp_best_start(
            model,
            data,
            &self.scene,
            &motion,
            com_from_grasp,
            opening_m,
            &self.cost,
            &self.q_start,
            &graspcue_model::evaluate::StartOptions::default(),
        ))
    }

    /// The grasp as the slave made it: its TCP at `q_slave` relative to the carried object at
    /// rest (`^c x_g`), and that grasp's post-grasp path (seed 000 §II), cost and ground truth
    /// from `q_slave` itself (the arm is where it is: one start, warm from `q_slave`). The
    /// recorder logs it on `/cost` when the fingers close; verify recomputes it from the
    /// logged slave state. `None` without a `[task]`.
    pub fn evaluate_grasp_made(
        &self,
        model: &Model,
        data: &mut Data,
        q_slave: &JointVector,
        opening_m: f64,
    ) -> Option<Result<(Isometry3<f64>, GraspEvaluation), SceneError>> {
        let task = self.task.as_ref()?;
        fk(model, data, q_slave);
        let world_from_hand = data.world_from(FrameId::Tcp).to_isometry();
        let com_from_grasp =
            self.scene.objects[task.object].world_from_com.inverse() * world_from_hand;
        let motion = TaskMotion {
            object: task.object,
            trajectory: &task.trajectory,
            dt_secs: task.dt_secs,
        };
        Some(
            evaluate_grasp(
                model,
                data,
                &self.scene,
                &motion,
                &com_from_grasp,
                opening_m,
                &self.cost,
                q_slave,
            )
            .map(|e| (com_from_grasp, e)),
        )
    }

    /// HG-1's task (seed 000 eqs. (1)–(4) online): the carried object's index and pose, the
    /// path's samples every `dt_secs`, the obstacles and the cost parameters. `None` without a
    /// `[task]`.
    pub fn hg1_task(&self) -> Option<(usize, graspcue_model::teleop::hg1::Hg1Task)> {
        let task = self.task.as_ref()?;
        Some((
            task.object,
            graspcue_model::teleop::hg1::Hg1Task {
                world_from_object: self.scene.objects[task.object].world_from_com,
                samples: task.trajectory.sample(task.dt_secs).unwrap_or_default(),
                obstacles: self
                    .scene
                    .obstacles
                    .iter()
                    .map(|o| o.polytope.clone())
                    .collect(),
                cost: self.cost,
                contact: Some(graspcue_model::teleop::hg1::ContactTask {
                    scene: self.scene.clone(),
                    object: task.object,
                }),
            },
        ))
    }

    /// The named grasp `name`.
    pub fn grasp(&self, name: &str) -> Option<&NamedGrasp> {
        self.grasps.iter().find(|g| g.name == name)
    }
}
