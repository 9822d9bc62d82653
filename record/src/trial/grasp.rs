//! The grasp phase: the gripper closes at its real speed while the operator holds the hand (no
//! cue); when the fingers reach the target's width the grasp as made is evaluated (`^c x_g`
//! from the hand pose, its post-grasp path from the slave's configuration) and the post-grasp
//! motion starts, or the trial ends in an IK failure.

use super::entry::Entry;
use super::post_grasp::PostGrasp;
use super::state::{tick_nanos, Now, Phase, Trial};
use super::targets::target_class;
use super::{GraspChoice, Outcome};
use crate::RecordError;
use graspcue_log::msgs::TrialEvent;
use graspcue_model::contact::ContactChecker;
use graspcue_model::teleop::cue::{CueLaw, Policy};

impl Trial<'_> {
    /// One tick of the grasp: the master held at the operator's hold reference (the cue off),
    /// the slave following it, the fingers closing.
    pub(super) fn grasp_tick(&mut self, now: &Now) -> Result<(), RecordError> {
        let Phase::Grasp(closing) = &self.phase else {
            unreachable!("grasp_tick runs in the grasp phase");
        };
        let hold = closing.hold;
        let policy = Policy {
            law: CueLaw::None,
            ..self.policy
        };
        let cue = self.cue(now, &policy);
        let noise = self.operator.motor_noise(self.dt, &mut self.rng);
        self.log_joint_states(now, Some(&cue));
        self.log_tf(now);
        self.teleop_step(now, &hold, noise, &cue)?;
        self.close_fingers(now)
    }

    /// After the step of tick `now`: the fingers close by the gripper's speed times `dt`, down
    /// to the target's width; there the grasp is made.
    pub(super) fn close_fingers(&mut self, now: &Now) -> Result<(), RecordError> {
        let Phase::Grasp(closing) = &self.phase else {
            unreachable!("the fingers close in the grasp phase");
        };
        let (index, target_opening_m) = (closing.index, closing.target_opening_m);
        self.opening =
            (self.opening - self.params.gripper_speed_m_per_s * self.dt).max(target_opening_m);
        if self.opening <= target_opening_m + 1e-12 {
            self.fingers_closed(now, index)?;
        }
        Ok(())
    }

    /// The fingers closed on target `index` at the end of tick `now`: the grasp as made, its
    /// cost on `/cost` at `t_{k+1}`, then the post-grasp motion (its joint path from the
    /// slave's configuration) or an IK failure.
    fn fingers_closed(&mut self, now: &Now, index: usize) -> Result<(), RecordError> {
        let scenario = self.scenario;
        let task = self.task;
        let t_next = now.t + self.dt;
        let stamp_next = tick_nanos(now.k + 1, self.dt_nanos);
        let (com_from_grasp, eval) = scenario
            .evaluate_grasp_made(&self.model, &mut self.data, &self.slave.q, self.opening)
            .ok_or_else(|| RecordError::NoTask(scenario.path.clone()))??;
        self.entries.push(Entry::Cost {
            stamp_nanos: stamp_next,
            index: None,
            cost_h: eval.cost.total,
            gradient_object: eval.cost.gradient_object,
            gradient_base: eval.cost.gradient_base,
            nearest_m: eval.cost.nearest_seed_distance_m.clone(),
        });
        let (offline, class) = target_class(scenario, self.plan, index)?;
        self.grasp = Some(GraspChoice {
            rank: (index < self.plan.candidates.len()).then_some(index),
            object: self.object_name().to_string(),
            class,
            cost_h: offline,
            actual_cost_h: eval.cost.total,
            com_from_grasp,
        });
        if !eval.path.reachable() {
            self.event(
                stamp_next,
                TrialEvent::KIND_IK_FAILURE,
                format!("{:?}", eval.path.issues.first()),
                t_next,
            );
            self.end(now.k + 1, Outcome::IkFailure);
            return Ok(());
        }
        self.phase = Phase::PostGrasp(PostGrasp {
            start_secs: t_next,
            dt_secs: task.dt_secs,
            path_q: eval.path.q,
            tcp_from_com: com_from_grasp.inverse(),
            checker: ContactChecker::new(
                &self.model,
                &scenario.scene,
                Some(&scenario.scene.objects[task.object]),
                self.opening,
            ),
            nearest_m: vec![f64::INFINITY; scenario.scene.obstacles.len()],
            next_check_secs: t_next,
            checks: 0,
        });
        self.entries.push(Entry::Flush);
        Ok(())
    }
}
