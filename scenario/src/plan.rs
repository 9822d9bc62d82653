//! The grasp plan of a scenario, before any trial: the cameras see the scene, LoCoMo builds the
//! teleop pool (seed 001 §II.B–C), every candidate on the carried object gets its post-grasp
//! cost `H`, class (seed 000 §II.C) and ground-truth collision, and the pool is re-ranked from
//! the slave's start hand pose (seed 001 eq. (13)).
//!
//! [`plan_grasps`] is the one home of this pipeline: the recorder runs it before a trial (and
//! `graspcue grasps` to write a grasp log), and `verify` runs it again from a log's scenario
//! text and seed and compares every logged candidate with it.

use crate::rng::{rng, Stream};
use crate::Scenario;
use graspcue_model::camera::{capture_views, CameraError};
use graspcue_model::evaluate::{classify, CandidateEvaluation, GraspClass};
use graspcue_model::locomo::{
    attach_object_frames, generate, rerank, GraspCandidate, LocomoError, ParallelGripper,
    PointCloud, Rerank,
};
use graspcue_model::panda::{fk, Data, FrameId, Model};
use graspcue_model::scene::SceneError;
use nalgebra::Isometry3;
use rayon::prelude::*;

/// Why a plan could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("camera: {0}")]
    Camera(#[from] CameraError),
    #[error("LoCoMo: {0}")]
    Locomo(#[from] LocomoError),
    #[error("scene: {0}")]
    Scene(#[from] SceneError),
}

/// The teleop pool of a scenario with its evaluations, in rank order (LoCoMo score).
#[derive(Clone, Debug)]
pub struct GraspPlan {
    pub cloud: PointCloud,
    pub candidates: Vec<GraspCandidate>,
    /// One per candidate: `Some` for candidates on the task's object.
    pub evaluations: Vec<Option<CandidateEvaluation>>,
    pub classes: Vec<GraspClass>,
    /// The reference code's raw candidate count (collision-free hypotheses, all objects).
    pub raw_count: usize,
    /// Pool candidates dropped because their contacts are not both on one object.
    pub off_object: usize,
    /// The hand (TCP) pose the pool is re-ranked from: the slave's start configuration.
    pub world_from_hand: Isometry3<f64>,
    /// Seed 001 eq. (13) from that hand pose (Cartesian distance): `R'` and the best.
    pub reranked: Rerank,
}

/// The costs the classes are drawn from: `H`, or infinity when the post-grasp path is not
/// reachable (graspcue's reading: a grasp whose motion cannot be executed is undesired, and
/// its `H`, computed on best-effort joint values, is not comparable).
pub fn class_costs(evaluations: &[Option<CandidateEvaluation>]) -> Vec<Option<f64>> {
    evaluations
        .iter()
        .map(|e| {
            e.as_ref()
                .map(|e| if e.reachable { e.cost_h } else { f64::INFINITY })
        })
        .collect()
}

/// What a grasp plan depends on, as text: the scenario without its trial sections
/// ([`crate::trial_config::TRIAL_SECTIONS`]). [`plan_grasps`] reads the scene, the cameras,
/// LoCoMo's parameters, the task, the cost, the robot's start and the seed, never a trial
/// section, so two scenarios with the same key (the points of a sweep over operator or policy
/// keys) have the same plan for a seed, and a study plans it once. A text that does not parse
/// keeps itself as its key (no sharing).
pub fn plan_key(scenario: &Scenario) -> String {
    crate::overrides::without_tables(&scenario.text, &crate::trial_config::TRIAL_SECTIONS)
        .unwrap_or_else(|_| scenario.text.clone())
}

/// Run the cameras, LoCoMo, the post-grasp evaluation of every candidate on the task's object,
/// the classes and the re-ranking, for the run's `seed` (the cameras draw from
/// [`Stream::Plan`]). Deterministic: the same scenario and seed give the same plan at any
/// thread count.
pub fn plan_grasps(scenario: &Scenario, seed: u64) -> Result<GraspPlan, PlanError> {
    let scene = &scenario.scene;
    let shapes = scene.camera_shapes();
    let cloud = capture_views(
        &scenario.cameras,
        &shapes,
        Some(scene.table.height_m),
        scenario.merge_voxel_m,
        &mut rng(seed, Stream::Plan),
    )?;
    let set = generate(
        &cloud,
        &ParallelGripper::franka_hand(),
        &scenario.locomo,
        Some(scene.table.height_m),
    )?;
    let pool_len = set.candidates.len();
    let mut candidates: Vec<GraspCandidate> = set
        .candidates
        .into_iter()
        .filter(|c| c.object.is_some())
        .collect();
    let off_object = pool_len - candidates.len();
    attach_object_frames(&mut candidates, &scene.object_frames());
    let model = Model::panda_with_hand();
    // Each candidate is evaluated on its own `Data` (every evaluation writes all it reads), so
    // the evaluations are independent: rayon over the candidates, collected in pool order, the
    // same values at any thread count (`tests/cli_grasps.rs`); the first error in pool order
    // is the one reported.
    let evaluations = candidates
        .par_iter()
        .map(|c| match (&scenario.task, c.object, &c.object_from_grasp) {
            (Some(task), Some(obj), Some(com_from_grasp)) if obj == task.object => {
                let mut data = Data::new(&model);
                let e = scenario
                    .evaluate_grasp(&model, &mut data, com_from_grasp, c.opening_m)
                    .expect("the task exists in this arm")?;
                Ok(Some(CandidateEvaluation::from_evaluation(&e)))
            }
            _ => Ok(None),
        })
        .collect::<Vec<Result<Option<CandidateEvaluation>, PlanError>>>()
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
    let classes = classify(&class_costs(&evaluations));
    let mut data = Data::new(&model);
    fk(&model, &mut data, &scenario.q_start);
    let world_from_hand = data.world_from(FrameId::Tcp).to_isometry();
    let reranked = rerank(&candidates, &world_from_hand, scenario.rerank_distance);
    Ok(GraspPlan {
        cloud,
        candidates,
        evaluations,
        classes,
        raw_count: set.raw_count,
        off_object,
        world_from_hand,
        reranked,
    })
}
