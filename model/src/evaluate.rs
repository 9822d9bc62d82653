//! "What would this grasp cost me later?": one grasp `^c x_g` evaluated against a task.
//!
//! The post-grasp path is solved ([`crate::post_grasp`]), its collision cost `H` and
//! gradient computed ([`crate::cost`]) and the executed motion checked for real contact
//! ([`crate::contact`]).

use crate::contact::{check_path, Contact, ContactReport};
use crate::cost::{path_cost, CostParams, PathCost};
use crate::panda::{Data, JointVector, Model};
use crate::post_grasp::{post_grasp_path, PathOptions, PostGraspPath};
use crate::scene::trajectory::{Sample, Trajectory};
use crate::scene::{Polytope, Scene, SceneError};
use nalgebra::Isometry3;

/// The carried object and its motion.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskMotion<'a> {
    /// Index into `Scene::objects`.
    pub object: usize,
    pub trajectory: &'a Trajectory,
    pub dt_secs: f64,
}

/// Everything known about one grasp's post-grasp motion.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspEvaluation {
    pub samples: Vec<Sample>,
    pub path: PostGraspPath,
    pub cost: PathCost,
    pub contact: ContactReport,
}

/// Evaluate a grasp. `q_warm` seeds the IK of the first sample.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_grasp(
    model: &Model,
    data: &mut Data,
    scene: &Scene,
    task: &TaskMotion<'_>,
    com_from_grasp: &Isometry3<f64>,
    opening_m: f64,
    cost: &CostParams,
    q_warm: &JointVector,
) -> Result<GraspEvaluation, SceneError> {
    let samples = task.trajectory.sample(task.dt_secs)?;
    let path = post_grasp_path(
        model,
        data,
        &samples,
        com_from_grasp,
        q_warm,
        &PathOptions::default(),
    );
    let polytopes: Vec<Polytope> = scene.obstacles.iter().map(|o| o.polytope.clone()).collect();
    let cost = path_cost(model, data, &polytopes, &samples, &path.q, cost, true);
    let coms: Vec<Isometry3<f64>> = samples.iter().map(|s| s.world_from_com).collect();
    let contact = check_path(
        model,
        data,
        scene,
        scene.objects.get(task.object),
        &path.times_secs,
        &path.q,
        &coms,
        opening_m,
    );
    Ok(GraspEvaluation {
        samples,
        path,
        cost,
        contact,
    })
}

/// Seed 000 §II.C: a candidate is desired when its `H` is below the median of all candidates'
/// `H`, else undesired; unknown without a post-grasp motion. Infinite costs (see
/// `graspcue_record::grasps::class_costs`) count in the median and are undesired.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraspClass {
    Desired,
    Undesired,
    Unknown,
}

impl GraspClass {
    pub fn as_str(self) -> &'static str {
        match self {
            GraspClass::Desired => "desired",
            GraspClass::Undesired => "undesired",
            GraspClass::Unknown => "unknown",
        }
    }
}

/// The post-grasp verdict on one candidate.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateEvaluation {
    pub cost_h: f64,
    pub reachable: bool,
    pub collision: Option<Contact>,
}

/// The median-`H` classes of seed 000 §II.C.
pub fn classify(costs: &[Option<f64>]) -> Vec<GraspClass> {
    let mut known: Vec<f64> = costs
        .iter()
        .flatten()
        .copied()
        .filter(|h| !h.is_nan())
        .collect();
    known.sort_by(f64::total_cmp);
    let median = match known.len() {
        0 => return vec![GraspClass::Unknown; costs.len()],
        n if n % 2 == 1 => known[n / 2],
        n => 0.5 * (known[n / 2 - 1] + known[n / 2]),
    };
    costs
        .iter()
        .map(|c| match c {
            Some(h) if *h < median => GraspClass::Desired,
            Some(_) => GraspClass::Undesired,
            None => GraspClass::Unknown,
        })
        .collect()
}
