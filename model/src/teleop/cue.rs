//! Cue policies as values: a [`Policy`] is an id and a [`CueLaw`] with its own parameters;
//! [`compute_cue`] is a pure function of the state and the policy's small memory
//! ([`CueMemory`]), so replay recomputes every tick from the log.
//!
//! P7 (seed 000 HG-2, eqs. (9)–(11)), in the reading of SPEC.md:
//! - offline: every pool candidate's post-grasp cost `H`, the median classes (§II.C) and, for
//!   each desired candidate, `q_d`, the arm configuration at the grasp of its best clean path;
//! - attraction, eq. (9): `-k_v (qd - qd_d) - k_p (q - q_d)` with `qd_d = 0`, toward the desired
//!   candidate nearest the hand in pose (position distance plus a weight times the rotation
//!   angle, so candidates at one point with other orientations are told apart), switching only
//!   when another is nearer by a margin, so the target does not chatter between neighbours;
//! - repulsion: `k_r alpha(d_u) J_vᵀ u`, `alpha` of eq. (10), `u` the unit vector from the
//!   nearest undesired candidate to the hand, `d_u` its pose distance (as for the target);
//! - both scaled by the zone function `f(d_e)` of eq. (11), `d_e` the distance from the hand to
//!   the target.
//!
//! Candidate orientations come in finger-swapped twins (a half turn about the approach axis
//! grips the same way). The TCP's z axis is joint 7's, so a twin's configuration is `q_d` with
//! `q_7 ± π`; the attraction uses whichever of `q_7`, `q_7 ± π` (within the limits) is nearest
//! the arm's, so it never pulls the wrist through a half turn.
//!
//! The informative torques are the cue alone, without dynamics compensation (seed 000 Fig.
//! 7a/7c). The equivalent wrench at the hand is `W = J⁺ᵀ tau`.

use super::device::pseudo_inverse_transpose;
use super::guide::{guide_cue, GuideMemory, GuideParams, PoolGrasp};
use super::hg1::{hg1_cue, Hg1Memory, Hg1Params, Hg1Task, Projection};
use super::Vector6;
use crate::evaluate::{CandidateEvaluation, GraspClass};
use crate::panda::{Data, Jacobian, JointVector, Model};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// The nine policies of SPEC.md.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PolicyId {
    P1,
    P2,
    P3,
    P4,
    P5,
    P6,
    P7,
    P8,
    P9,
}

impl PolicyId {
    pub const ALL: [PolicyId; 9] = [
        PolicyId::P1,
        PolicyId::P2,
        PolicyId::P3,
        PolicyId::P4,
        PolicyId::P5,
        PolicyId::P6,
        PolicyId::P7,
        PolicyId::P8,
        PolicyId::P9,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            PolicyId::P1 => "P1",
            PolicyId::P2 => "P2",
            PolicyId::P3 => "P3",
            PolicyId::P4 => "P4",
            PolicyId::P5 => "P5",
            PolicyId::P6 => "P6",
            PolicyId::P7 => "P7",
            PolicyId::P8 => "P8",
            PolicyId::P9 => "P9",
        }
    }
}

impl fmt::Display for PolicyId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A policy name that is not `P1` ... `P9`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown policy {0:?} (expected P1 ... P9)")]
pub struct UnknownPolicy(pub String);

impl FromStr for PolicyId {
    type Err = UnknownPolicy;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PolicyId::ALL
            .iter()
            .copied()
            .find(|p| p.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| UnknownPolicy(s.to_string()))
    }
}

/// Parameters of HG-2 (P7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hg2Params {
    /// `k_p` of eq. (9), N·m/rad.
    pub kp_nm_per_rad: f64,
    /// `k_v` of eq. (9), N·m·s/rad.
    pub kv_nm_s_per_rad: f64,
    /// `k_r` of the repulsion, N·m (`k_r alpha` is a force, `alpha` in 1/m).
    pub kr_nm: f64,
    /// `d_r` of eq. (10), m.
    pub d_r_m: f64,
    /// `d_1` of eq. (11), m.
    pub d1_m: f64,
    /// `d_2` of eq. (11), m.
    pub d2_m: f64,
    /// `sigma` of eq. (11), 1/m².
    pub sigma_per_m2: f64,
    /// The attraction target switches only to a desired candidate nearer by this, m.
    pub switch_margin_m: f64,
    /// Metres per radian in the pose distance that picks the nearest candidates (position
    /// distance plus this times the rotation angle, up to the finger-swapped twin).
    pub rotation_weight_m_per_rad: f64,
}

impl Default for Hg2Params {
    /// `d_1 = 0.2`, `d_2 = 0.3`, `sigma = 500` (seed 000 §II.C); gains chosen here.
    fn default() -> Self {
        Hg2Params {
            kp_nm_per_rad: 4.0,
            kv_nm_s_per_rad: 0.8,
            kr_nm: 0.2,
            d_r_m: 0.05,
            d1_m: 0.2,
            d2_m: 0.3,
            sigma_per_m2: 500.0,
            switch_margin_m: 0.02,
            rotation_weight_m_per_rad: 0.05,
        }
    }
}

/// The law a policy applies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CueLaw {
    /// P1: no cue.
    None,
    /// P2–P6: HG-1, the gradient cue with one of eq. (12)'s projections.
    Hg1(Hg1Params),
    /// P7: HG-2.
    Hg2(Hg2Params),
    /// P8 (`cost_weight = 0`) and P9: seed 001's guidance toward the best re-ranked grasp.
    Guide(GuideParams),
}

/// A policy: its id and its law with parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Policy {
    pub id: PolicyId,
    pub law: CueLaw,
}

impl Policy {
    /// The policy with its default parameters; `None` for ids whose law is not built yet.
    pub fn with_defaults(id: PolicyId) -> Option<Policy> {
        let hg1 = |projection| {
            CueLaw::Hg1(Hg1Params {
                projection,
                ..Hg1Params::default()
            })
        };
        let law = match id {
            PolicyId::P1 => CueLaw::None,
            PolicyId::P2 => hg1(Projection::None),
            PolicyId::P3 => hg1(Projection::AttractiveTowardObject),
            PolicyId::P4 => hg1(Projection::CancelTowardObject),
            PolicyId::P5 => hg1(Projection::AttractiveAlongVelocity),
            PolicyId::P6 => hg1(Projection::CancelAlongVelocity),
            PolicyId::P7 => CueLaw::Hg2(Hg2Params::default()),
            PolicyId::P8 => CueLaw::Guide(GuideParams::default()),
            PolicyId::P9 => CueLaw::Guide(GuideParams {
                cost_weight: P9_COST_WEIGHT,
                ..GuideParams::default()
            }),
        };
        Some(Policy { id, law })
    }
}

/// P9's default weight of the post-grasp cost in the re-ranking: the costliest grasp's score is
/// divided by `1 + 30 = 31`, so the guidance favours the low-cost grasps strongly (over 10 seeds
/// of Task II, weights 3 / 10 / 30 gave 4 / 3 / 1 collisions against P8's 4).
pub const P9_COST_WEIGHT: f64 = 30.0;

/// A pool candidate as the cue laws see it.
#[derive(Clone, Debug, PartialEq)]
pub struct GuidanceGrasp {
    /// Index in the pool (the ranking's order).
    pub index: usize,
    pub world_from_grasp: Isometry3<f64>,
    /// Desired (seed 000 §II.C) or undesired.
    pub desired: bool,
    /// The arm's configuration at the grasp of the candidate's best clean path (desired ones).
    pub q_grasp: Option<JointVector>,
}

/// What the policies know before the first tick: the classified candidates of the carried
/// object (HG-2) and the task (HG-1's online cost).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Guidance {
    pub grasps: Vec<GuidanceGrasp>,
    pub task: Option<Hg1Task>,
    /// The whole pool, every object (P8/P9 re-rank it every cycle).
    pub pool: Vec<PoolGrasp>,
}

/// One candidate of the teleop pool, with what the policies need of it: its poses, LoCoMo's
/// score, its class and, for candidates on the carried object, its evaluation against the task.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedGrasp {
    pub world_from_grasp: Isometry3<f64>,
    pub world_from_pregrasp: Isometry3<f64>,
    /// LoCoMo's `R`.
    pub score: f64,
    /// The object its contacts are on.
    pub object: Option<usize>,
    pub class: GraspClass,
    pub evaluation: Option<CandidateEvaluation>,
}

impl Guidance {
    /// The guidance of a pool (in its ranking's order) for the task that carries `task.0`:
    /// HG-2's classified candidates of the carried object (unclassified ones left out; `q_d`
    /// from each desired candidate's clean path), HG-1's task, and the whole pool for P8/P9
    /// with `H` (infinite when the path is not clean, NaN when not evaluated). The recorder
    /// and replay build it with this one function, from the plan and from the log.
    pub fn build(task: Option<(usize, Hg1Task)>, pool: &[PlannedGrasp]) -> Guidance {
        let Some((object, task)) = task else {
            return Guidance::default();
        };
        let grasps = pool
            .iter()
            .enumerate()
            .filter(|(_, c)| c.object == Some(object) && c.class != GraspClass::Unknown)
            .map(|(i, c)| {
                let desired = c.class == GraspClass::Desired;
                GuidanceGrasp {
                    index: i,
                    world_from_grasp: c.world_from_grasp,
                    desired,
                    q_grasp: c
                        .evaluation
                        .as_ref()
                        .filter(|e| e.reachable && desired)
                        .map(|e| e.q_grasp),
                }
            })
            .collect();
        let pool = pool
            .iter()
            .enumerate()
            .map(|(i, c)| PoolGrasp {
                index: i,
                world_from_grasp: c.world_from_grasp,
                world_from_pregrasp: c.world_from_pregrasp,
                score: c.score,
                cost_h: c.evaluation.as_ref().map_or(f64::NAN, |e| {
                    if e.reachable {
                        e.cost_h
                    } else {
                        f64::INFINITY
                    }
                }),
            })
            .collect();
        Guidance {
            grasps,
            task: Some(task),
            pool,
        }
    }
}

/// The policy's memory between ticks.
#[derive(Clone, Debug, Default)]
pub struct CueMemory {
    /// Position in `Guidance::grasps` of the attraction target.
    pub target: Option<usize>,
    /// HG-1's path continuation.
    pub hg1: Hg1Memory,
    /// P8/P9's target and path.
    pub guide: GuideMemory,
}

/// The zones of seed 000 §II.C.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Zone {
    /// `d_e >= d_2`: no haptic force.
    Outside,
    /// `d_1 < d_e < d_2`.
    Transition,
    /// `d_e <= d_1`.
    Guided,
    /// The policy has no zones.
    NotApplicable,
}

/// The state a cue law reads, for the arm the torques act on (the Panda master; the slave when
/// the master is the impedance device).
#[derive(Clone, Copy, Debug)]
pub struct CueInput<'a> {
    pub q: &'a JointVector,
    pub qd: &'a JointVector,
    pub world_from_hand: &'a Isometry3<f64>,
    /// TCP Jacobian at `q`.
    pub jac_tcp: &'a Jacobian,
}

/// One tick's cue.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cue {
    /// Joint torques before shaping, N·m.
    pub raw_torques_nm: JointVector,
    /// The informative torques (after shaping), N·m.
    pub torques_nm: JointVector,
    /// `J⁺ᵀ` of the raw torques: force N, torque N·m at the hand, base frame.
    pub raw_wrench: Vector6,
    /// `J⁺ᵀ` of the informative torques.
    pub wrench: Vector6,
    pub zone: Zone,
    /// `f(d_e)` of eq. (11) (0 without zones).
    pub f: f64,
    /// `alpha(d_u)` of eq. (10) (0 without zones).
    pub alpha: f64,
    /// Distance from the hand to the attraction target (nearest desired), m; infinity if none.
    pub d_e_m: f64,
    /// Distance from the hand to the nearest undesired candidate, m; infinity if none.
    pub d_u_m: f64,
    /// Pool index of the attraction target.
    pub target: Option<usize>,
    /// Pool index of the nearest undesired candidate.
    pub nearest_undesired: Option<usize>,
    /// HG-1's online cost of the grasp the hand would make now: `H`, `∂H/∂(^c x_g)` and
    /// `∂H/∂x` (base frame); `None` for the other laws.
    pub cost: Option<(f64, Vector6, Vector6)>,
}

/// Seed 000 eq. (11): `f = exp(-sigma (d_e - d_1)²)` for `d_1 < d_e < d_2`, 1 below `d_1`, 0 at
/// or beyond `d_2`.
pub fn zone_function(d_e_m: f64, d1_m: f64, d2_m: f64, sigma_per_m2: f64) -> (f64, Zone) {
    if d_e_m <= d1_m {
        (1.0, Zone::Guided)
    } else if d_e_m < d2_m {
        (
            (-sigma_per_m2 * (d_e_m - d1_m).powi(2)).exp(),
            Zone::Transition,
        )
    } else {
        (0.0, Zone::Outside)
    }
}

/// Seed 000 eq. (10): `alpha = exp(-(d_u / d_r)² / 2) / (d_r sqrt(2 pi))`, 1/m.
pub fn alpha(d_u_m: f64, d_r_m: f64) -> f64 {
    (-0.5 * (d_u_m / d_r_m).powi(2)).exp() / (d_r_m * (2.0 * PI).sqrt())
}

/// `q_d` with joint 7 turned by `±π` (the finger-swapped twin) when that is within the limits
/// and nearer the arm's `q_7`.
pub fn nearest_twin(model: &Model, q_d: &JointVector, q: &JointVector) -> JointVector {
    let mut best = *q_d;
    for shift in [PI, -PI] {
        let q7 = q_d[6] + shift;
        if q7 >= model.q_min_rad[6]
            && q7 <= model.q_max_rad[6]
            && (q7 - q[6]).abs() < (best[6] - q[6]).abs()
        {
            best[6] = q7;
        }
    }
    best
}

fn distance(a: &Isometry3<f64>, p: &Vector3<f64>) -> f64 {
    (a.translation.vector - p).norm()
}

/// Rotation angle between a candidate and the hand, up to the finger-swapped twin (a half turn
/// about the candidate's z). With `r = c⁻¹ h = (w, x, y, z)` the angle to the candidate is
/// `2 atan2(|(x, y, z)|, |w|)`, and to the twin (`R_z(π)⁻¹ r`, whose scalar part is `z`)
/// `2 atan2(|(w, x, y)|, |z|)`: the smaller is the one whose cosine part, `|w|` or `|z|`, is
/// larger — one `atan2` instead of two.
pub fn twin_angle(candidate: &UnitQuaternion<f64>, hand: &UnitQuaternion<f64>) -> f64 {
    let r = (candidate.inverse() * hand).into_inner();
    let (w, z) = (r.w.abs(), r.k.abs());
    let (c, s2) = if w >= z {
        (w, r.i * r.i + r.j * r.j + r.k * r.k)
    } else {
        (z, r.i * r.i + r.j * r.j + r.w * r.w)
    };
    2.0 * s2.sqrt().atan2(c)
}

/// The cue of `policy` at `input`. `memory` carries the attraction target (and HG-1's path)
/// between ticks; `data` is scratch space.
pub fn compute_cue(
    model: &Model,
    data: &mut Data,
    policy: &Policy,
    guidance: &Guidance,
    memory: &mut CueMemory,
    input: &CueInput<'_>,
) -> Cue {
    let hand = input.world_from_hand.translation.vector;
    let weight = match &policy.law {
        CueLaw::Hg2(p) => p.rotation_weight_m_per_rad,
        CueLaw::None | CueLaw::Hg1(_) | CueLaw::Guide(_) => {
            Hg2Params::default().rotation_weight_m_per_rad
        }
    };
    let pose_distance = |g: &GuidanceGrasp| {
        distance(&g.world_from_grasp, &hand)
            + weight
                * twin_angle(
                    &g.world_from_grasp.rotation,
                    &input.world_from_hand.rotation,
                )
    };
    // Nearest desired (with hysteresis) and nearest undesired, in pose distance.
    let mut best_desired: Option<(usize, f64)> = None;
    let mut best_undesired: Option<(usize, f64)> = None;
    for (k, g) in guidance.grasps.iter().enumerate() {
        let d = pose_distance(g);
        let slot = if g.desired {
            &mut best_desired
        } else {
            &mut best_undesired
        };
        if slot.is_none_or(|(_, b)| d < b) {
            *slot = Some((k, d));
        }
    }
    let margin = match &policy.law {
        CueLaw::Hg2(p) => p.switch_margin_m,
        CueLaw::None | CueLaw::Hg1(_) | CueLaw::Guide(_) => 0.0,
    };
    let target = match (memory.target, best_desired) {
        (Some(t), Some((b, db))) if t < guidance.grasps.len() && guidance.grasps[t].desired => {
            let dt = pose_distance(&guidance.grasps[t]);
            if db < dt - margin {
                Some((b, db))
            } else {
                Some((t, dt))
            }
        }
        (_, best) => best,
    };
    memory.target = target.map(|(k, _)| k);
    // Eq. (11)'s d_e is the Euclidean distance to the target.
    let d_e_m = target.map_or(f64::INFINITY, |(k, _)| {
        distance(&guidance.grasps[k].world_from_grasp, &hand)
    });
    // d_u of eq. (10): the pose distance to the nearest undesired candidate (a candidate at
    // the hand's position but turned away is another grasp, farther away).
    let d_u_m = best_undesired.map_or(f64::INFINITY, |(_, d)| d);
    let mut cue = Cue {
        raw_torques_nm: JointVector::zeros(),
        torques_nm: JointVector::zeros(),
        raw_wrench: Vector6::zeros(),
        wrench: Vector6::zeros(),
        zone: Zone::NotApplicable,
        f: 0.0,
        alpha: 0.0,
        d_e_m,
        d_u_m,
        target: target.map(|(k, _)| guidance.grasps[k].index),
        nearest_undesired: best_undesired.map(|(k, _)| guidance.grasps[k].index),
        cost: None,
    };
    if let (CueLaw::Hg1(p), Some(task)) = (&policy.law, &guidance.task) {
        let h = hg1_cue(
            model,
            data,
            p,
            task,
            &mut memory.hg1,
            input.q,
            input.qd,
            input.world_from_hand,
            input.jac_tcp,
        );
        let (_, zone) = zone_function(h.distance_m, p.d1_m, p.d2_m, p.sigma_per_m2);
        cue.zone = zone;
        cue.f = h.f;
        cue.raw_wrench = h.raw_wrench;
        cue.wrench = h.wrench;
        cue.raw_torques_nm = input.jac_tcp.transpose() * h.raw_wrench;
        cue.torques_nm = input.jac_tcp.transpose() * h.wrench;
        cue.cost = Some((h.cost_h, h.gradient_object, h.gradient_base));
        return cue;
    }
    if let CueLaw::Guide(p) = &policy.law {
        let twist: Vector6 = input.jac_tcp * input.qd;
        let g = guide_cue(
            p,
            &guidance.pool,
            &mut memory.guide,
            input.world_from_hand,
            &twist,
        );
        cue.f = 1.0;
        cue.raw_wrench = g.wrench;
        cue.wrench = g.wrench;
        cue.raw_torques_nm = input.jac_tcp.transpose() * g.wrench;
        cue.torques_nm = cue.raw_torques_nm;
        cue.d_e_m = g.to_target_m;
        cue.target = g.target;
        return cue;
    }
    let CueLaw::Hg2(p) = &policy.law else {
        return cue;
    };
    let (f, zone) = zone_function(d_e_m, p.d1_m, p.d2_m, p.sigma_per_m2);
    cue.f = f;
    cue.zone = zone;
    let mut raw = JointVector::zeros();
    if let Some((k, _)) = target {
        if let Some(q_grasp) = &guidance.grasps[k].q_grasp {
            let q_d = nearest_twin(model, q_grasp, input.q);
            // Eq. (9) with qd_d = 0.
            raw -= input.qd * p.kv_nm_s_per_rad + (input.q - q_d) * p.kp_nm_per_rad;
        }
    }
    if let Some((k, d_u)) = best_undesired {
        cue.alpha = alpha(d_u, p.d_r_m);
        let away = hand - guidance.grasps[k].world_from_grasp.translation.vector;
        if away.norm() > 1e-3 {
            let u = away.normalize();
            let jv = input.jac_tcp.fixed_rows::<3>(0);
            raw += jv.transpose() * u * (p.kr_nm * cue.alpha);
        }
    }
    cue.raw_torques_nm = raw;
    cue.torques_nm = raw * f;
    if let Some(jpt) = pseudo_inverse_transpose(input.jac_tcp) {
        cue.raw_wrench = jpt * raw;
        cue.wrench = cue.raw_wrench * f;
    }
    cue
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::panda::{fk, frame_jacobian, FrameId};

    #[test]
    fn zone_function_follows_eq_11() {
        assert_eq!(zone_function(0.1, 0.2, 0.3, 500.0), (1.0, Zone::Guided));
        assert_eq!(zone_function(0.2, 0.2, 0.3, 500.0), (1.0, Zone::Guided));
        let (f, z) = zone_function(0.25, 0.2, 0.3, 500.0);
        assert_eq!(z, Zone::Transition);
        assert!((f - (-500.0f64 * 0.0025).exp()).abs() < 1e-15);
        assert_eq!(zone_function(0.3, 0.2, 0.3, 500.0), (0.0, Zone::Outside));
        // Continuous at d_1; at d_2 the seed's law drops from exp(-5) to 0.
        let (below, _) = zone_function(0.2 + 1e-9, 0.2, 0.3, 500.0);
        assert!((below - 1.0).abs() < 1e-12);
    }

    #[test]
    fn alpha_is_the_gaussian_density() {
        let d_r = 0.05;
        let peak = alpha(0.0, d_r);
        assert!((peak - 1.0 / (d_r * (2.0 * PI).sqrt())).abs() < 1e-12);
        assert!((alpha(d_r, d_r) / peak - (-0.5f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn policy_ids_parse() {
        assert_eq!("p7".parse::<PolicyId>().unwrap(), PolicyId::P7);
        assert!("P10".parse::<PolicyId>().is_err());
        for p in PolicyId::ALL {
            assert_eq!(p.as_str().parse::<PolicyId>().unwrap(), p);
        }
    }

    fn setup(q: &JointVector) -> (Model, Jacobian, Isometry3<f64>) {
        let model = Model::panda_with_hand();
        let mut data = crate::panda::Data::new(&model);
        fk(&model, &mut data, q);
        let jac = frame_jacobian(&data, FrameId::Tcp);
        let hand = data.world_from(FrameId::Tcp).to_isometry();
        (model, jac, hand)
    }

    #[test]
    fn hg2_torque_is_zero_outside_and_vanishes_at_the_desired_grasp() {
        let q = Model::q_ready();
        let (model, jac, hand) = setup(&q);
        let policy = Policy::with_defaults(PolicyId::P7).unwrap();
        // A desired grasp exactly at the hand with q_d = q: torque zero (no undesired).
        let g = Guidance {
            grasps: vec![GuidanceGrasp {
                index: 3,
                world_from_grasp: hand,
                desired: true,
                q_grasp: Some(q),
            }],
            task: None,
            pool: Vec::new(),
        };
        let mut mem = CueMemory::default();
        let zero = JointVector::zeros();
        let input = CueInput {
            q: &q,
            qd: &zero,
            world_from_hand: &hand,
            jac_tcp: &jac,
        };
        let c = compute_cue(
            &model,
            &mut crate::panda::Data::new(&model),
            &policy,
            &g,
            &mut mem,
            &input,
        );
        assert_eq!(c.zone, Zone::Guided);
        assert_eq!(c.target, Some(3));
        assert!(c.torques_nm.amax() < 1e-15);
        // Far away: outside, zero torque although q differs from q_d.
        let far = Guidance {
            grasps: vec![GuidanceGrasp {
                index: 0,
                world_from_grasp: Isometry3::translation(0.3069, 0.5, 0.4869),
                desired: true,
                q_grasp: Some(q + JointVector::repeat(0.3)),
            }],
            task: None,
            pool: Vec::new(),
        };
        let c = compute_cue(
            &model,
            &mut crate::panda::Data::new(&model),
            &policy,
            &far,
            &mut CueMemory::default(),
            &input,
        );
        assert_eq!(c.zone, Zone::Outside);
        assert!((c.d_e_m - 0.5).abs() < 1e-9);
        assert_eq!(c.torques_nm, JointVector::zeros());
        assert!(c.raw_torques_nm.amax() > 1.0);
    }

    #[test]
    fn hg2_attraction_is_eq_9_and_repulsion_pushes_away() {
        let q = Model::q_ready();
        let (model, jac, hand) = setup(&q);
        let p = Hg2Params::default();
        let policy = Policy {
            id: PolicyId::P7,
            law: CueLaw::Hg2(p),
        };
        let q_d = q + JointVector::from_column_slice(&[0.1, -0.05, 0.0, 0.02, 0.0, 0.0, 0.1]);
        let qd = JointVector::from_column_slice(&[0.2, 0.0, 0.0, 0.0, 0.0, 0.0, -0.1]);
        let near = hand * Isometry3::translation(0.0, 0.05, 0.0);
        let undesired = hand * Isometry3::translation(0.03, 0.0, 0.0);
        let g = Guidance {
            grasps: vec![
                GuidanceGrasp {
                    index: 0,
                    world_from_grasp: near,
                    desired: true,
                    q_grasp: Some(q_d),
                },
                GuidanceGrasp {
                    index: 1,
                    world_from_grasp: undesired,
                    desired: false,
                    q_grasp: None,
                },
            ],
            task: None,
            pool: Vec::new(),
        };
        let input = CueInput {
            q: &q,
            qd: &qd,
            world_from_hand: &hand,
            jac_tcp: &jac,
        };
        let c = compute_cue(
            &model,
            &mut crate::panda::Data::new(&model),
            &policy,
            &g,
            &mut CueMemory::default(),
            &input,
        );
        let u = (hand.translation.vector - undesired.translation.vector).normalize();
        let rep = jac.fixed_rows::<3>(0).transpose() * u * (p.kr_nm * alpha(0.03, p.d_r_m));
        let want = -qd * p.kv_nm_s_per_rad - (q - q_d) * p.kp_nm_per_rad + rep;
        assert!((c.raw_torques_nm - want).amax() < 1e-12);
        assert_eq!(c.f, 1.0);
        // The repulsive part alone pushes the hand along u.
        let jpt = pseudo_inverse_transpose(&jac).unwrap();
        let w = jpt * rep;
        assert!(w.fixed_rows::<3>(0).normalize().dot(&u) > 0.999);
    }

    #[test]
    fn attraction_target_switches_with_hysteresis() {
        let q = Model::q_ready();
        let (model, jac, hand) = setup(&q);
        let policy = Policy::with_defaults(PolicyId::P7).unwrap();
        let mk = |dx: f64, index| GuidanceGrasp {
            index,
            world_from_grasp: Isometry3::translation(dx, 0.0, 0.0) * hand,
            desired: true,
            q_grasp: Some(q),
        };
        let zero = JointVector::zeros();
        let input = CueInput {
            q: &q,
            qd: &zero,
            world_from_hand: &hand,
            jac_tcp: &jac,
        };
        let mut mem = CueMemory {
            target: Some(0),
            ..CueMemory::default()
        };
        // Candidate 1 is nearer by 1 cm only: keep 0.
        let g = Guidance {
            grasps: vec![mk(0.05, 0), mk(0.04, 1)],
            task: None,
            pool: Vec::new(),
        };
        assert_eq!(
            compute_cue(
                &model,
                &mut crate::panda::Data::new(&model),
                &policy,
                &g,
                &mut mem,
                &input
            )
            .target,
            Some(0)
        );
        // Nearer by 3 cm: switch.
        let g = Guidance {
            grasps: vec![mk(0.05, 0), mk(0.02, 1)],
            task: None,
            pool: Vec::new(),
        };
        assert_eq!(
            compute_cue(
                &model,
                &mut crate::panda::Data::new(&model),
                &policy,
                &g,
                &mut mem,
                &input
            )
            .target,
            Some(1)
        );
    }

    #[test]
    fn twin_angle_is_the_smaller_of_the_two_angles() {
        // Against the definition: the angle to the candidate or to its half-turned twin.
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let c = UnitQuaternion::from_euler_angles(a.sin() * 3.0, (1.3 * a).cos(), 2.0 * a);
            let h = UnitQuaternion::from_euler_angles((0.7 * a).cos() * 3.0, a.sin(), -a);
            let twin = c * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
            let want = c.angle_to(&h).min(twin.angle_to(&h));
            assert!((twin_angle(&c, &h) - want).abs() < 1e-12, "{k}");
        }
    }

    #[test]
    fn twin_configuration_turns_joint_7() {
        let model = Model::panda_with_hand();
        let mut q_d = Model::q_ready();
        q_d[6] = 2.0;
        let mut q = Model::q_ready();
        q[6] = -1.0;
        let t = nearest_twin(&model, &q_d, &q);
        assert!((t[6] - (2.0 - PI)).abs() < 1e-15);
        q[6] = 1.9;
        assert_eq!(nearest_twin(&model, &q_d, &q)[6], 2.0);
    }
}
