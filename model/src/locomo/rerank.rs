//! Dynamic re-ranking of grasp candidates against the current hand pose (seed 001 eq. (13)),
//! and graspcue's cost-weighted variant for policy P9 (SPEC.md).

use nalgebra::{Isometry3, Matrix3, Quaternion, Vector3};

use super::generate::GraspCandidate;

/// How `d_j`, the distance between the hand and candidate `j`, is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DistanceKind {
    /// Euclidean distance between the TCP positions (the seed's choice).
    Translation,
    /// Magnitude of the dual-quaternion pose error, [`dual_quaternion_distance`].
    DualQuaternion,
}

/// The result of a re-ranking: per-candidate distance `d_j` and re-ranked score `R'_j`
/// (indexed like the input), and the index of the best `R'` (ties: lowest index; `None` for
/// empty input).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rerank {
    pub distances: Vec<f64>,
    pub scores: Vec<f64>,
    pub best: Option<usize>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RerankError {
    #[error("{what}: expected {expected} values, got {got}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("cost {index} is NaN")]
    NanCost { index: usize },
    #[error("cost weight must be finite and >= 0")]
    InvalidWeight,
}

/// A unit dual quaternion `q = r + ε·½·t·r` for a pose with rotation `r` and translation `t`.
fn dual_quaternion(iso: &Isometry3<f64>) -> (Quaternion<f64>, Quaternion<f64>) {
    let r = *iso.rotation.quaternion();
    let t = iso.translation.vector;
    let tq = Quaternion::new(0.0, t.x, t.y, t.z);
    (r, tq * r * 0.5)
}

/// The dual-quaternion pose error magnitude between two poses (graspcue's definition of the
/// seed's "magnitude of dual quaternion error", seed 001 §III.A):
///
/// `e = conj(q_a) ⊗ q_b` is the unit dual quaternion of `a⁻¹·b`; with the sign chosen so that
/// its real part has `w ≥ 0` (the double cover), `log e = ½ (ω + ε v)` where `(ω, v)` is the
/// twist of `a⁻¹·b` (`ω` the rotation vector, `v = V(ω)⁻¹ t` its linear part). The distance is
/// `2 |log e| = sqrt(|ω|² + |v|²)`: radians and metres weighted 1 : 1, equal to the rotation
/// angle for a pure rotation and to `|t|` for a pure translation. Symmetric in `a`, `b`.
pub fn dual_quaternion_distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let (ar, ad) = dual_quaternion(a);
    let (br, bd) = dual_quaternion(b);
    let (acr, acd) = (ar.conjugate(), ad.conjugate());
    let mut er = acr * br;
    let mut ed = acr * bd + acd * br;
    if er.w < 0.0 {
        er = -er;
        ed = -ed;
    }
    // Translation of the error transform: t = 2 · ed · conj(er).
    let tq = ed * er.conjugate() * 2.0;
    let t = Vector3::new(tq.i, tq.j, tq.k);
    let im = Vector3::new(er.i, er.j, er.k);
    let s = im.norm();
    let theta = 2.0 * s.atan2(er.w);
    let omega = if s > 1e-300 {
        im * (theta / s)
    } else {
        Vector3::zeros()
    };
    // V⁻¹ = I − ½W + c·W², c = (1 − θ sinθ / (2(1 − cosθ))) / θ²  (→ 1/12 as θ → 0).
    let w = Matrix3::new(
        0.0, -omega.z, omega.y, omega.z, 0.0, -omega.x, -omega.y, omega.x, 0.0,
    );
    let c = if theta < 1e-4 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        (1.0 - theta * theta.sin() / (2.0 * (1.0 - theta.cos()))) / (theta * theta)
    };
    let v_inv = Matrix3::identity() - w * 0.5 + w * w * c;
    let v = v_inv * t;
    (omega.norm_squared() + v.norm_squared()).sqrt()
}

fn distance(kind: DistanceKind, hand: &Isometry3<f64>, pose: &Isometry3<f64>) -> f64 {
    match kind {
        DistanceKind::Translation => (pose.translation.vector - hand.translation.vector).norm(),
        DistanceKind::DualQuaternion => dual_quaternion_distance(hand, pose),
    }
}

fn best_index(scores: &[f64]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, &s) in scores.iter().enumerate() {
        let s = if s.is_finite() { s } else { f64::NEG_INFINITY };
        match best {
            Some((_, b)) if s <= b => {}
            _ => best = Some((i, s)),
        }
    }
    best.map(|(i, _)| i)
}

/// Seed 001 eq. (13): `R'_j = (d_max − d_j)/(d_max − d_min) · R_j` for poses `poses[j]` with
/// scores `scores[j]`, `d_j` the distance of kind `kind` from `world_from_hand` (the current TCP
/// pose, same convention as `world_from_grasp`).
///
/// Edge cases: when every `d_j` is equal (`d_max == d_min`, one candidate included) the factor
/// is 1 and `R' = R`; a non-finite `d_j` or `R_j` gives `R'_j = 0` and is left out of
/// `d_min`/`d_max`; empty input gives an empty result with `best = None`.
pub fn rerank_poses(
    poses: &[Isometry3<f64>],
    scores: &[f64],
    world_from_hand: &Isometry3<f64>,
    kind: DistanceKind,
) -> Result<Rerank, RerankError> {
    if poses.len() != scores.len() {
        return Err(RerankError::LengthMismatch {
            what: "scores",
            expected: poses.len(),
            got: scores.len(),
        });
    }
    let distances: Vec<f64> = poses
        .iter()
        .map(|p| distance(kind, world_from_hand, p))
        .collect();
    let finite = distances.iter().copied().filter(|d| d.is_finite());
    let d_min = finite.clone().fold(f64::INFINITY, f64::min);
    let d_max = finite.fold(f64::NEG_INFINITY, f64::max);
    let span = d_max - d_min;
    let out: Vec<f64> = distances
        .iter()
        .zip(scores)
        .map(|(&d, &r)| {
            if !d.is_finite() || !r.is_finite() {
                0.0
            } else if span > 0.0 {
                (d_max - d) / span * r
            } else {
                r
            }
        })
        .collect();
    let best = best_index(&out);
    Ok(Rerank {
        distances,
        scores: out,
        best,
    })
}

/// [`rerank_poses`] on candidates' `world_from_grasp` and `score`.
pub fn rerank(
    candidates: &[GraspCandidate],
    world_from_hand: &Isometry3<f64>,
    kind: DistanceKind,
) -> Rerank {
    let poses: Vec<Isometry3<f64>> = candidates.iter().map(|c| c.world_from_grasp).collect();
    let scores: Vec<f64> = candidates.iter().map(|c| c.score).collect();
    // Lengths agree by construction.
    rerank_poses(&poses, &scores, world_from_hand, kind).unwrap_or_default()
}

/// Policy P9 (SPEC.md), graspcue's interpretation: eq. (13) further weighted by the post-grasp
/// collision cost `H_j` (`costs[j]`):
///
/// `R''_j = R'_j / (1 + weight · Ĥ_j)`, `Ĥ_j = (H_j − H_min)/(H_max − H_min)` in [0, 1] over the
/// finite costs (0 for all when they are equal); an infinite cost (e.g. an unreachable
/// post-grasp path) gets `Ĥ = 1`, the worst. `weight = 0` gives eq. (13) unchanged; a larger
/// weight favours collision-free grasps more strongly. Costs must not be NaN.
pub fn rerank_with_cost(
    candidates: &[GraspCandidate],
    world_from_hand: &Isometry3<f64>,
    kind: DistanceKind,
    costs: &[f64],
    weight: f64,
) -> Result<Rerank, RerankError> {
    if costs.len() != candidates.len() {
        return Err(RerankError::LengthMismatch {
            what: "costs",
            expected: candidates.len(),
            got: costs.len(),
        });
    }
    if !(weight.is_finite() && weight >= 0.0) {
        return Err(RerankError::InvalidWeight);
    }
    if let Some(index) = costs.iter().position(|c| c.is_nan()) {
        return Err(RerankError::NanCost { index });
    }
    let mut r = rerank(candidates, world_from_hand, kind);
    let finite = costs.iter().copied().filter(|c| c.is_finite());
    let h_min = finite.clone().fold(f64::INFINITY, f64::min);
    let h_max = finite.fold(f64::NEG_INFINITY, f64::max);
    let span = h_max - h_min;
    for (s, &h) in r.scores.iter_mut().zip(costs) {
        let hn = if !h.is_finite() {
            1.0
        } else if span > 0.0 {
            (h - h_min) / span
        } else {
            0.0
        };
        *s /= 1.0 + weight * hn;
    }
    r.best = best_index(&r.scores);
    Ok(r)
}
