//! The post-grasp phase: the autonomous motion `^r x_c(t) · ^c x_g` (its joint path solved from
//! the slave's configuration when the fingers closed), tracked by the slave with the object in
//! the hand, the executed motion checked for contact every `contact_check_period_secs`; it
//! ends in a collision, or in success once the path's end has settled. The master stands still
//! (the operator's hand and the cue are not part of this phase).

use super::state::{Now, Phase, Trial};
use super::Outcome;
use crate::RecordError;
use graspcue_log::msgs::TrialEvent;
use graspcue_model::contact::ContactChecker;
use graspcue_model::panda::{fk, FrameId, JointVector};
use graspcue_model::teleop::device::{track_joints_step, ArmState, JointTracking};
use nalgebra::Isometry3;

/// Settling time after the post-grasp motion ends, s.
pub(super) const SETTLE_SECS: f64 = 0.2;

/// The post-grasp motion under way.
pub(super) struct PostGrasp {
    /// Sim time at which the motion started (the fingers closed), s.
    pub(super) start_secs: f64,
    /// The path's sample period, s.
    pub(super) dt_secs: f64,
    pub(super) path_q: Vec<JointVector>,
    /// The object in the hand: `(^c x_g)⁻¹`.
    pub(super) tcp_from_com: Isometry3<f64>,
    pub(super) checker: ContactChecker,
    pub(super) nearest_m: Vec<f64>,
    pub(super) next_check_secs: f64,
    pub(super) checks: usize,
}

impl PostGrasp {
    /// The planned configuration and velocity at `tau` seconds into the motion.
    pub(super) fn desired(&self, tau: f64) -> ArmState {
        let n = self.path_q.len();
        let x = (tau / self.dt_secs).max(0.0);
        let k = (x.floor() as usize).min(n - 1);
        if k + 1 >= n {
            return ArmState::at_rest(self.path_q[n - 1]);
        }
        let frac = x - k as f64;
        let step = self.path_q[k + 1] - self.path_q[k];
        ArmState {
            q: self.path_q[k] + step * frac,
            qd: step / self.dt_secs,
        }
    }

    /// Sim time at which the path ends, s.
    pub(super) fn end_secs(&self) -> f64 {
        self.start_secs + self.dt_secs * (self.path_q.len().saturating_sub(1)) as f64
    }
}

impl Trial<'_> {
    /// One tick of the post-grasp motion: the slave's state (the master's is not repeated)
    /// and the object in the hand logged at `t_k`, the slave tracking the path's sample at
    /// `t_{k+1}`, the contact check when due.
    pub(super) fn post_grasp_tick(&mut self, now: &Now) -> Result<(), RecordError> {
        let Phase::PostGrasp(pg) = &self.phase else {
            unreachable!("post_grasp_tick runs in the post-grasp phase");
        };
        self.world_from_object = now.world_from_tcp * pg.tcp_from_com;
        self.log_joint_states(now, None);
        self.log_tf(now);
        let t_next = now.t + self.dt;
        let Phase::PostGrasp(pg) = &mut self.phase else {
            unreachable!("the phase does not change before the step");
        };
        let desired = pg.desired(t_next - pg.start_secs);
        self.slave_tau = track_joints_step(
            &self.model,
            &mut self.data,
            &mut self.slave,
            &desired,
            &JointVector::zeros(),
            &JointTracking::default(),
            self.dt,
        )?;
        if t_next + 1e-12 >= pg.next_check_secs {
            pg.next_check_secs += self.params.contact_check_period_secs;
            fk(&self.model, &mut self.data, &self.slave.q);
            let com = self.data.world_from(FrameId::Tcp).to_isometry() * pg.tcp_from_com;
            let hit = pg.checker.check(
                &self.model,
                &mut self.data,
                &self.slave.q,
                &com,
                pg.checks,
                t_next,
                &mut pg.nearest_m,
            );
            pg.checks += 1;
            if let Some(c) = hit {
                let stamp_next = super::state::tick_nanos(now.k + 1, self.dt_nanos);
                self.event(
                    stamp_next,
                    TrialEvent::KIND_COLLISION,
                    format!("{} with {} (depth {:.4} m)", c.link, c.obstacle, c.depth_m),
                    t_next,
                );
                self.end(now.k + 1, Outcome::Collision(c));
                return Ok(());
            }
        }
        if t_next >= pg.end_secs() + SETTLE_SECS {
            self.end(now.k + 1, Outcome::Success);
        }
        Ok(())
    }
}
