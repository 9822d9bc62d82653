//! What the operator may grasp and what the cue laws guide to: the plan's pool (and the
//! scenario's intuitive grasp) as operator targets and as [`Guidance`], and the offline cost and
//! class of the target grasped.

use crate::grasps::GraspPlan;
use crate::RecordError;
use graspcue_model::evaluate::GraspClass;
use graspcue_model::panda::{Data, Model};
use graspcue_model::teleop::cue::{Guidance, PlannedGrasp};
use graspcue_model::teleop::operator::OperatorTarget;
use graspcue_scenario::Scenario;
use nalgebra::Isometry3;

/// The classified candidates of the carried object, as the cue laws see them.
pub fn guidance(scenario: &Scenario, plan: &GraspPlan) -> Guidance {
    let pool: Vec<PlannedGrasp> = plan
        .candidates
        .iter()
        .enumerate()
        .map(|(i, c)| PlannedGrasp {
            world_from_grasp: c.world_from_grasp,
            world_from_pregrasp: c.world_from_pregrasp,
            score: c.score,
            opening_m: c.opening_m,
            object: c.object,
            class: plan.classes.get(i).copied().unwrap_or(GraspClass::Unknown),
            evaluation: plan.evaluations[i].clone(),
        })
        .collect();
    Guidance::build(scenario.hg1_task(), &pool)
}

/// The operator's targets: the carried object's pool candidates (`index` = pool index) and,
/// when the scenario names an intuitive grasp, that grasp itself (`index` = the pool's size): a
/// person without cues grasps where intuition says, whether or not the planner proposed it.
/// The first target is the intuitive grasp, else the candidate nearest the hand.
pub fn operator_targets(
    scenario: &Scenario,
    plan: &GraspPlan,
    world_from_hand: &Isometry3<f64>,
) -> (Vec<OperatorTarget>, usize) {
    let object = scenario.task.as_ref().map(|t| t.object);
    let mut targets: Vec<OperatorTarget> = plan
        .candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| object.is_none() || c.object == object)
        .map(|(i, c)| OperatorTarget {
            index: i,
            world_from_grasp: c.world_from_grasp,
            opening_m: c.opening_m,
        })
        .collect();
    if let Some(g) = intuitive_grasp(scenario) {
        targets.push(OperatorTarget {
            index: plan.candidates.len(),
            world_from_grasp: scenario.scene.objects[g.object].world_from_com * g.com_from_grasp,
            opening_m: g.opening_m,
        });
        return (targets.clone(), targets.len() - 1);
    }
    let first = targets
        .iter()
        .enumerate()
        .min_by(|(_, a), (_, b)| {
            let da =
                (a.world_from_grasp.translation.vector - world_from_hand.translation.vector).norm();
            let db =
                (b.world_from_grasp.translation.vector - world_from_hand.translation.vector).norm();
            da.total_cmp(&db)
        })
        .map(|(k, _)| k)
        .unwrap_or(0);
    (targets, first)
}

/// The scenario's intuitive grasp (`[operator] intuitive_grasp`), if named.
pub fn intuitive_grasp(scenario: &Scenario) -> Option<&graspcue_scenario::NamedGrasp> {
    scenario
        .trial
        .intuitive_grasp
        .and_then(|g| scenario.grasps.get(g))
}

/// The pose and closing width of an operator target `index` (see [`operator_targets`]).
pub(super) fn target_of(
    scenario: &Scenario,
    plan: &GraspPlan,
    index: usize,
) -> Option<(Isometry3<f64>, f64)> {
    match plan.candidates.get(index) {
        Some(c) => Some((c.world_from_grasp, c.opening_m)),
        None => intuitive_grasp(scenario).map(|g| {
            (
                scenario.scene.objects[g.object].world_from_com * g.com_from_grasp,
                g.opening_m,
            )
        }),
    }
}

/// The offline cost and class of an operator target: a pool candidate's from the plan; the
/// intuitive grasp's evaluated like the pool and classed against the pool's median.
pub(super) fn target_class(
    scenario: &Scenario,
    plan: &GraspPlan,
    index: usize,
) -> Result<(f64, GraspClass), RecordError> {
    if index < plan.candidates.len() {
        let h = plan.evaluations[index]
            .as_ref()
            .map(|e| if e.reachable { e.cost_h } else { f64::INFINITY })
            .unwrap_or(f64::NAN);
        return Ok((
            h,
            plan.classes
                .get(index)
                .copied()
                .unwrap_or(GraspClass::Unknown),
        ));
    }
    let Some(g) = intuitive_grasp(scenario) else {
        return Ok((f64::NAN, GraspClass::Unknown));
    };
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let h = match scenario.evaluate_grasp(&model, &mut data, &g.com_from_grasp, g.opening_m) {
        Some(Ok(e)) if e.path.reachable() => e.cost.total,
        Some(Ok(_)) => f64::INFINITY,
        Some(Err(e)) => return Err(e.into()),
        None => f64::NAN,
    };
    let mut costs = crate::grasps::class_costs(&plan.evaluations);
    costs.push(Some(h));
    let classes = graspcue_model::evaluate::classify(&costs);
    Ok((h, classes.last().copied().unwrap_or(GraspClass::Unknown)))
}
