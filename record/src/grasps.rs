//! The grasp plan's outputs as files: its report (JSON, text) and its grasp log. The plan
//! itself is [`graspcue_scenario::plan`] (re-exported here), which `verify` runs too.

use crate::RecordError;
use graspcue_log::grasp_log::{GraspLogInput, ScenarioFile};
use graspcue_log::grasp_report::{self, GraspReport};
use graspcue_log::mcap_write::RunMetadata;
use graspcue_model::panda::Model;
pub use graspcue_scenario::plan::{class_costs, plan_grasps, plan_key, GraspPlan, PlanError};
use graspcue_scenario::Scenario;
use std::path::Path;

/// The report of this plan (JSON, text, ranking messages); `generation_secs` is the wall
/// clock the caller measured.
pub fn report<'a>(
    plan: &'a GraspPlan,
    scenario: &'a Scenario,
    generation_secs: f64,
) -> GraspReport<'a> {
    GraspReport {
        scenario: &scenario.file.name,
        scene: &scenario.scene,
        candidates: &plan.candidates,
        evaluations: &plan.evaluations,
        classes: &plan.classes,
        raw_count: plan.raw_count,
        off_object: plan.off_object,
        reranked: &plan.reranked,
        cloud_points: plan.cloud.points.len(),
        generation_secs,
    }
}

/// The grasp log of this plan: URDF, camera and robot frames, scene, cloud, ranking and
/// metadata (seed, tool version, the scenario text and file).
pub fn log_input(
    plan: &GraspPlan,
    scenario: &Scenario,
    scenario_path: &Path,
    seed: u64,
    generation_secs: f64,
) -> Result<GraspLogInput, RecordError> {
    let model = Model::panda_with_hand();
    let report = report(plan, scenario, generation_secs);
    let (candidates, ranking) = report.ranking(0);
    let mut extra = std::collections::BTreeMap::new();
    extra.insert("command".to_string(), "grasps".to_string());
    Ok(GraspLogInput {
        urdf: graspcue_log::urdf::panda_urdf(&model),
        static_transforms: grasp_report::camera_transforms(&scenario.cameras, 0),
        transforms: Some(grasp_report::robot_transforms(
            &model,
            &scenario.q_start,
            model.finger_opening_m,
            0,
        )),
        scene: grasp_report::scene_markers(&scenario.scene, 0),
        cloud: grasp_report::cloud_msg(&plan.cloud, 0)?,
        candidates,
        ranking,
        run: RunMetadata {
            seed,
            policy: String::new(),
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            extra,
        },
        scenario: Some(ScenarioFile {
            name: scenario_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario.toml".into()),
            text: scenario.text.clone(),
        }),
        stamp_nanos: 0,
    })
}
