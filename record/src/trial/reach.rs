//! The reach-to-grasp phase: the operator in control with the policy's cue on; it ends when the
//! operator decides to close the gripper (the grasp phase starts in the same tick) or in a
//! timeout.

use super::entry::Entry;
use super::state::{Closing, Now, Phase, Trial};
use super::targets::target_of;
use super::Outcome;
use crate::RecordError;
use graspcue_log::msgs::TrialEvent;
use graspcue_model::teleop::cue::{Cue, CueLaw};
use graspcue_model::teleop::motion::PoseReference;
use graspcue_model::teleop::operator::{Decision, Percept};
use graspcue_model::teleop::Vector6;

impl Trial<'_> {
    /// One tick of the reach: the cue from the state at `t_k`, the operator's decision on what
    /// they sensed, the state and what was computed from it logged, the teleop step.
    pub(super) fn reach_tick(&mut self, now: &Now) -> Result<(), RecordError> {
        if now.t >= self.params.timeout_secs {
            self.end(now.k, Outcome::Timeout);
            return Ok(());
        }
        let policy = self.policy;
        let cue = self.cue(now, &policy);
        let (reference, decision) = self.operator.step(
            Percept {
                time_secs: now.t,
                world_from_hand: now.world_from_tcp,
                hand_twist: now.slave_twist,
                cue_force_n: self.felt_force,
                cue_torque_nm: self.felt_torque,
                cue_target: self.felt_target,
            },
            self.dt,
            &mut self.rng,
        );
        let noise = self.operator.motor_noise(self.dt, &mut self.rng);
        self.log_joint_states(now, Some(&cue));
        let series = now.k.is_multiple_of(self.series_every);
        // HG-1 updates its cost every tick: each update on /cost.
        if let Some((h, gradient_object, gradient_base)) = cue.cost {
            self.entries.push(Entry::Cost {
                stamp_nanos: now.stamp,
                index: None,
                cost_h: h,
                gradient_object,
                gradient_base,
                nearest_m: Vec::new(),
            });
        }
        self.entries.push(Entry::Cue {
            stamp_nanos: now.stamp,
            cue,
            world_from_hand: now.world_from_tcp,
            series,
        });
        if series {
            self.entries.push(Entry::Intent {
                stamp_nanos: now.stamp,
                target: self.operator.target_index(),
                stage: self.operator.stage().as_str(),
                world_from_reference: reference.world_from_ref,
                retargets: self.operator.retargets(),
            });
        }
        self.log_tf(now);
        match decision {
            Decision::Retarget { from, to, reason } => self.event(
                now.stamp,
                TrialEvent::KIND_RETARGET,
                format!("{from} -> {to} ({reason:?})"),
                to as f64,
            ),
            Decision::Grasp { index } => self.decide_grasp(now, index, &reference),
            Decision::Continue => {}
        }
        self.hand_path_m += (now.world_from_tcp.translation.vector - self.last_hand).norm();
        self.last_hand = now.world_from_tcp.translation.vector;
        self.teleop_step(now, &reference, noise, &cue)?;
        self.feel(&cue);
        if matches!(self.phase, Phase::Grasp(_)) {
            // The fingers start closing in the tick the operator decided.
            self.close_fingers(now)?;
        }
        Ok(())
    }

    /// The operator closes the gripper on target `index`: the hand held at rest where they
    /// aimed, the fingers to close to the target's width (never wider than they are).
    fn decide_grasp(&mut self, now: &Now, index: usize, reference: &PoseReference) {
        self.time_to_grasp = Some(now.t);
        let target_opening_m = target_of(self.scenario, self.plan, index)
            .map_or(self.opening, |(_, w)| w)
            .min(self.opening);
        self.event(
            now.stamp,
            TrialEvent::KIND_GRASP,
            format!("candidate {index}"),
            index as f64,
        );
        self.entries.push(Entry::Flush);
        self.phase = Phase::Grasp(Closing {
            index,
            target_opening_m,
            hold: PoseReference::at_rest(reference.world_from_ref),
        });
    }

    /// What the operator feels next tick: the rendered force and torque, and where a cue with an
    /// equilibrium leads (HG-2's and P8/P9's target; HG-1's gradient has none).
    fn feel(&mut self, cue: &Cue) {
        self.felt_force = cue.wrench.fixed_rows::<3>(0).into_owned();
        self.felt_torque = cue.wrench.fixed_rows::<3>(3).into_owned();
        self.felt_target = match self.policy.law {
            CueLaw::Hg2(_) | CueLaw::Guide(_) if cue.wrench != Vector6::zeros() => cue.target,
            _ => None,
        };
    }
}
