//! The per-tick recomputation of a trial log's cues, for every policy P1–P9.
//!
//! The cue law is a pure function of the state at the tick's start and of the policy's memory
//! (`graspcue_model::teleop::cue::compute_cue`); the recorder logs that state (the master's
//! joint states for a Panda master, the slave's for the impedance device and for a
//! `graspcue cues` log, whose slave is the recorded motion) and the cue computed
//! from it at the same log time. Replay rebuilds the guidance from the log (the pool's logged
//! poses, scores and classes, each candidate's evaluation recomputed from the scenario), starts
//! from an empty memory and runs the law over every `/cue` message in order, so a changed value
//! shows at the tick where it was changed. [`CueChecker`] is fed one tick at a time (the
//! messages of one log time), so a log of any length is checked in constant memory.
//!
//! Checks: `cue_raw`, `cue_shaped` (force N, torque N·m), `informative_torques`, `cue_scalars`
//! (`f`, `alpha`, `d_e`, `d_u`, `saturation`), `cue_zone_target` (zone code and target index,
//! exact), for P7 `cue_q_desired` (`q_d` of eq. (9), joint by joint), and for HG-1
//! `cost_online` (each update's `H` and gradients on `/cost`, `grasp_index = -1`, and no update
//! logged where the law made none).

use crate::verify::relative as rel;
use crate::verify::Check;
use crate::ReplayError;
use graspcue_log::msgs::{Cost, Cue, JointState};
use graspcue_log::trial_log::{distance_or_none, zone_code};
use graspcue_model::panda::{Data, JointVector, Model};
use graspcue_model::teleop::cue::{
    cue_at, secs_of_nanos, CueMemory, Guidance, PlannedGrasp, Policy, PolicyId,
};
use graspcue_model::teleop::MasterKind;
use graspcue_scenario::Scenario;
use std::str::FromStr;

fn secs(t: u64) -> String {
    graspcue_log::dump::format_time(t)
}

/// Recomputes every `/cue` (and HG-1's online `/cost`) of a trial log, tick by tick.
pub(crate) struct CueChecker<'m> {
    model: &'m Model,
    policy: Policy,
    guidance: Guidance,
    /// The input arm: the Panda master's joint states, or the slave's.
    panda_master: bool,
    arm: &'static str,
    raw: Check,
    shaped: Check,
    torques: Check,
    scalars: Check,
    discrete: Check,
    q_desired: Check,
    cost: Check,
    data: Data,
    cue_data: Data,
    memory: CueMemory,
}

impl<'m> CueChecker<'m> {
    /// `offline`: a `graspcue cues` log (no master: its cues were computed from the logged
    /// slave motion).
    pub(crate) fn new(
        model: &'m Model,
        scenario: &Scenario,
        planned: &[PlannedGrasp],
        policy: &str,
        offline: bool,
    ) -> Result<Self, ReplayError> {
        let id = PolicyId::from_str(policy).map_err(|e| {
            ReplayError::Scenario(format!("policy {policy:?} in the metadata: {e}"))
        })?;
        let policy = scenario.trial.policy(id).ok_or_else(|| {
            ReplayError::Scenario(format!("the scenario has no parameters for {id}"))
        })?;
        let guidance = Guidance::build(scenario.hg1_task(), planned);
        let panda_master = !offline && matches!(scenario.trial.master, MasterKind::Panda { .. });
        let tol = 1e-9;
        Ok(CueChecker {
            model,
            policy,
            guidance,
            panda_master,
            arm: if panda_master {
                "/master/joint_states"
            } else {
                "/slave/joint_states"
            },
            raw: Check::new("cue_raw", tol),
            shaped: Check::new("cue_shaped", tol),
            torques: Check::new("informative_torques", tol),
            scalars: Check::new("cue_scalars", tol),
            discrete: Check::new("cue_zone_target", 0.0),
            q_desired: Check::new("cue_q_desired", tol),
            cost: Check::new("cost_online", tol),
            data: Data::new(model),
            cue_data: Data::new(model),
            memory: CueMemory::default(),
        })
    }

    /// Whether the cues are recomputed from the master's joint states (else the slave's).
    pub(crate) fn uses_master(&self) -> bool {
        self.panda_master
    }

    /// One `/cue` at log time `t`, with the input arm's joint state and HG-1's online `/cost`
    /// logged at the same time (the last of each).
    pub(crate) fn cue(
        &mut self,
        t: u64,
        m: &Cue,
        state: Option<&JointState>,
        online: Option<&Cost>,
    ) {
        let arm = self.arm;
        let Some(js) = state else {
            self.discrete.compare(f64::INFINITY, || {
                format!(
                    "/cue at {}: no {arm} at the same log time to recompute it from",
                    secs(t)
                )
            });
            return;
        };
        if js.position.len() < 7 || js.velocity.len() < 7 {
            self.discrete.compare(f64::INFINITY, || {
                format!(
                    "/cue at {}: the {arm} at the same log time has {} positions and {} \
                     velocities, the cue needs 7 of each",
                    secs(t),
                    js.position.len(),
                    js.velocity.len()
                )
            });
            return;
        }
        let model = self.model;
        let q = JointVector::from_column_slice(&js.position[..7]);
        let qd = JointVector::from_column_slice(&js.velocity[..7]);
        let cue = cue_at(
            model,
            &mut self.data,
            &mut self.cue_data,
            &self.policy,
            &self.guidance,
            &mut self.memory,
            secs_of_nanos(t),
            &q,
            &qd,
        );
        let mismatch = |field: String, logged: f64, recomputed: f64| {
            move || {
                format!(
                    "/cue at {}: {field} logged {logged} recomputed {recomputed}",
                    secs(t)
                )
            }
        };
        for k in 0..6 {
            self.raw.compare(
                rel(m.cue_raw[k], cue.raw_wrench[k]),
                mismatch(format!("cue_raw[{k}]"), m.cue_raw[k], cue.raw_wrench[k]),
            );
            self.shaped.compare(
                rel(m.cue_shaped[k], cue.wrench[k]),
                mismatch(format!("cue_shaped[{k}]"), m.cue_shaped[k], cue.wrench[k]),
            );
        }
        for k in 0..7 {
            self.torques.compare(
                rel(m.informative_torques_nm[k], cue.torques_nm[k]),
                mismatch(
                    format!("informative_torques_nm[{k}]"),
                    m.informative_torques_nm[k],
                    cue.torques_nm[k],
                ),
            );
        }
        for (name, logged, recomputed) in [
            ("f", m.f, cue.f),
            ("alpha", m.alpha, cue.alpha),
            ("d_e_m", m.d_e_m, distance_or_none(cue.d_e_m)),
            ("d_u_m", m.d_u_m, distance_or_none(cue.d_u_m)),
            ("saturation", m.saturation, cue.saturation),
        ] {
            self.scalars.compare(
                rel(logged, recomputed),
                mismatch(name.into(), logged, recomputed),
            );
        }
        // P7's q_d: the same length (none on both sides, or 7 joints), then joint by joint.
        let q_d = cue
            .q_desired
            .map(|q| q.as_slice().to_vec())
            .unwrap_or_default();
        if q_d.len() != m.q_desired_rad.len() {
            self.q_desired.compare(f64::INFINITY, || {
                format!(
                    "/cue at {}: q_desired_rad logged {} joints recomputed {}",
                    secs(t),
                    m.q_desired_rad.len(),
                    q_d.len()
                )
            });
        } else {
            for (k, (logged, recomputed)) in m.q_desired_rad.iter().zip(&q_d).enumerate() {
                self.q_desired.compare(
                    rel(*logged, *recomputed),
                    mismatch(format!("q_desired_rad[{k}]"), *logged, *recomputed),
                );
            }
        }
        let zone = zone_code(cue.zone);
        self.discrete
            .compare(if zone == m.zone { 0.0 } else { 1.0 }, || {
                format!(
                    "/cue at {}: zone logged {} recomputed {zone}",
                    secs(t),
                    m.zone
                )
            });
        let target = cue.target.map_or(-1, |i| i as i64);
        self.discrete.compare(
            if target == m.target_grasp as i64 {
                0.0
            } else {
                1.0
            },
            || {
                format!(
                    "/cue at {}: target_grasp logged {} recomputed {target}",
                    secs(t),
                    m.target_grasp
                )
            },
        );
        if let (None, Some(c)) = (&cue.cost, online) {
            self.cost.compare(f64::INFINITY, || {
                format!(
                    "/cost at {}: an update (H {}) is logged where the law made none",
                    secs(t),
                    c.cost_h
                )
            });
        }
        if let Some((h, g_object, g_base)) = &cue.cost {
            match online {
                None => self.cost.compare(f64::INFINITY, || {
                    format!("/cost at {}: the update (H {h}) is not logged", secs(t))
                }),
                Some(c) => {
                    self.cost.compare(rel(c.cost_h, *h), || {
                        format!(
                            "/cost at {}: cost_h logged {} recomputed {h}",
                            secs(t),
                            c.cost_h
                        )
                    });
                    for k in 0..6 {
                        self.cost
                            .compare(rel(c.gradient_object[k], g_object[k]), || {
                                format!(
                                    "/cost at {}: gradient_object[{k}] logged {} recomputed {}",
                                    secs(t),
                                    c.gradient_object[k],
                                    g_object[k]
                                )
                            });
                        self.cost.compare(rel(c.gradient_base[k], g_base[k]), || {
                            format!(
                                "/cost at {}: gradient_base[{k}] logged {} recomputed {}",
                                secs(t),
                                c.gradient_base[k],
                                g_base[k]
                            )
                        });
                    }
                }
            }
        }
    }

    /// The checks, in report order.
    pub(crate) fn finish(self) -> Vec<Check> {
        let mut out = vec![
            self.raw,
            self.shaped,
            self.torques,
            self.scalars,
            self.discrete,
        ];
        if self.q_desired.count > 0 {
            out.push(self.q_desired);
        }
        // HG-1's updates, and any online /cost logged where the law made none.
        if self.cost.count > 0 {
            out.push(self.cost);
        }
        out
    }
}
