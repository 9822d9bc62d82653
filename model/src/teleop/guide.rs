//! Seed 001 §III (P8) and its collision-aware variant (P9): virtual force guidance toward the
//! best re-ranked grasp.
//!
//! Every cycle the pool is re-ranked by eq. (13) from the hand's pose (P9: further weighted by
//! the post-grasp cost, [`crate::locomo::rerank_with_cost`]); the best candidate becomes the
//! target, switching only when another one's score exceeds the target's by a relative margin
//! (hysteresis, so the guidance does not chatter), and never on the approach (the hand nearer
//! the target's grasp than its pre-grasp is) while the target stays reachable. On a switch a
//! zero-force path is laid from the hand to the target's pre-grasp pose and on to its grasp
//! pose, and the tool is aligned toward the orientation in which the target is reachable. The
//! guidance force is a spring–damper toward the nearest point of that path, with no force (and
//! no damping) along it: `F = K (c - p) - D (v - (v·t) t)`, `c` the nearest point, `t` the
//! path's tangent there.
//!
//! Orientation: seed 001 aligns the tool automatically while the master drives the position.
//! With a master whose joints are the slave's (the Panda of seed 000) the orientation cannot be
//! set behind the operator's back, so graspcue renders the alignment as a rotational
//! spring–damper toward the orientation interpolated along the path (the start orientation
//! slerped to the target's by the progress along the path), for both masters alike. The
//! target's orientation is the finger assignment (the grasp or its finger-swapped twin) in
//! which the reachability test found it reachable from the arm's configuration: on a switch
//! asked afresh, and while the target is kept, following each re-check (docs/cue-laws.md).

use super::operator::nearest_twin_rotation;
use super::Vector6;
use crate::locomo::{rerank_poses, DistanceKind};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// Parameters of P8/P9.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuideParams {
    /// Spring toward the path, N/m.
    pub stiffness_n_per_m: f64,
    /// Damping of the velocity across the path, N·s/m.
    pub damping_n_s_per_m: f64,
    /// Orientation alignment spring, N·m/rad.
    pub stiffness_nm_per_rad: f64,
    /// Orientation alignment damping, N·m·s/rad.
    pub damping_nm_s_per_rad: f64,
    /// A new best replaces the target only when its score exceeds the target's by this
    /// fraction.
    pub hysteresis: f64,
    /// P9's weight of the post-grasp cost in the re-ranking (0: eq. (13) alone, P8).
    pub cost_weight: f64,
    /// The distance of eq. (13).
    pub distance: DistanceKind,
    /// A candidate's reachability from the arm's configuration is re-checked this long after
    /// it was last checked, s.
    pub recheck_secs: f64,
}

impl Default for GuideParams {
    fn default() -> Self {
        GuideParams {
            stiffness_n_per_m: 150.0,
            damping_n_s_per_m: 8.0,
            stiffness_nm_per_rad: 3.0,
            damping_nm_s_per_rad: 0.2,
            hysteresis: 0.15,
            cost_weight: 0.0,
            distance: DistanceKind::Translation,
            recheck_secs: 1.0,
        }
    }
}

/// A pool candidate as the guidance sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct PoolGrasp {
    pub index: usize,
    pub world_from_grasp: Isometry3<f64>,
    pub world_from_pregrasp: Isometry3<f64>,
    /// LoCoMo's `R` (eq. (11)).
    pub score: f64,
    /// The fingers' width closed on it, m.
    pub opening_m: f64,
    /// The post-grasp cost `H` (infinite when its path is not clean; NaN when unknown).
    pub cost_h: f64,
}

/// The guidance's memory: the target and its path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GuideMemory {
    /// Position in the pool of the target.
    pub target: Option<usize>,
    /// The path: the hand when the target was chosen, the pre-grasp, the grasp.
    pub path: [Vector3<f64>; 3],
    pub start_rotation: UnitQuaternion<f64>,
    pub target_rotation: UnitQuaternion<f64>,
    /// Target switches so far.
    pub switches: u32,
    /// Per pool position: the orientation in which the candidate was reachable from the arm's
    /// configuration (its grasp's or its finger-swapped twin's; `None`: unreachable), and when
    /// that was checked, s.
    pub verdicts: Vec<Option<(Option<UnitQuaternion<f64>>, f64)>>,
}

/// One cycle's guidance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuideCue {
    pub wrench: Vector6,
    /// Pool index of the target.
    pub target: Option<usize>,
    /// Distance from the hand to the path, m.
    pub off_path_m: f64,
    /// Distance from the hand to the target grasp, m.
    pub to_target_m: f64,
    /// The target's re-ranked score.
    pub score: f64,
}

/// The point of the polyline `path` nearest `p`: (point, unit tangent, arc length to it, total
/// length).
pub fn nearest_on_path(
    path: &[Vector3<f64>],
    p: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, f64, f64) {
    let mut best = (path[0], Vector3::zeros(), 0.0, f64::INFINITY);
    let mut walked = 0.0;
    for w in path.windows(2) {
        let seg = w[1] - w[0];
        let len = seg.norm();
        if len < 1e-12 {
            continue;
        }
        let t = seg / len;
        let s = (p - w[0]).dot(&t).clamp(0.0, len);
        let c = w[0] + t * s;
        let d = (p - c).norm();
        if d < best.3 {
            best = (c, t, walked + s, d);
        }
        walked += len;
    }
    (best.0, best.1, best.2, walked)
}

/// Whether a hand at `hand` is on candidate `g`'s approach: nearer its grasp than its pre-grasp
/// is.
fn on_approach(g: &PoolGrasp, hand: &Vector3<f64>) -> bool {
    let grasp = g.world_from_grasp.translation.vector;
    (grasp - hand).norm() <= (grasp - g.world_from_pregrasp.translation.vector).norm()
}

/// The indices of the finite `scores`, best first (score descending, ties by index: the
/// order of a sort by that total order), each found by a scan of the ones left.
struct BestFirst<'a> {
    scores: &'a [f64],
    left: Vec<usize>,
}

impl<'a> BestFirst<'a> {
    fn new(scores: &'a [f64]) -> Self {
        BestFirst {
            scores,
            left: (0..scores.len())
                .filter(|&k| scores[k].is_finite())
                .collect(),
        }
    }
}

impl Iterator for BestFirst<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        let s = self.scores;
        let (at, _) = self.left.iter().enumerate().reduce(|best, cur| {
            let (b, c) = (*best.1, *cur.1);
            if s[c].total_cmp(&s[b]).then(b.cmp(&c)).is_gt() {
                cur
            } else {
                best
            }
        })?;
        Some(self.left.swap_remove(at))
    }
}

/// The guidance at the hand pose `world_from_hand` moving with `twist` (base frame) at sim time
/// `time_secs`. `reachable(k)` says whether pool candidate `k` can be grasped from the arm's
/// current configuration, and in which orientation (its grasp's, or its finger-swapped twin's,
/// the same grasp for a parallel gripper); it is asked lazily, best-ranked first, and its
/// answer kept for `recheck_secs`, so the target is the best *reachable* candidate (seed 001:
/// the update "depends on the current pose and reachability of the slave robot") and the tool
/// is aligned to the orientation in which it is reachable (the nearer of the two when both
/// are: the reachability test tries that one first).
pub fn guide_cue(
    params: &GuideParams,
    pool: &[PoolGrasp],
    memory: &mut GuideMemory,
    time_secs: f64,
    world_from_hand: &Isometry3<f64>,
    twist: &Vector6,
    reachable: &mut dyn FnMut(usize) -> Option<UnitQuaternion<f64>>,
) -> GuideCue {
    let none = GuideCue {
        wrench: Vector6::zeros(),
        target: None,
        off_path_m: f64::INFINITY,
        to_target_m: f64::INFINITY,
        score: 0.0,
    };
    if pool.is_empty() {
        return none;
    }
    let poses: Vec<Isometry3<f64>> = pool.iter().map(|g| g.world_from_grasp).collect();
    let scores: Vec<f64> = pool.iter().map(|g| g.score).collect();
    let Ok(mut ranked) = rerank_poses(&poses, &scores, world_from_hand, params.distance) else {
        return none;
    };
    if params.cost_weight > 0.0 {
        // P9: R'' = R' / (1 + w Ĥ), Ĥ the cost normalised over the pool (infinite: 1).
        let finite = pool.iter().map(|g| g.cost_h).filter(|h| h.is_finite());
        let h_min = finite.clone().fold(f64::INFINITY, f64::min);
        let h_max = finite.fold(f64::NEG_INFINITY, f64::max);
        for (s, g) in ranked.scores.iter_mut().zip(pool) {
            let hn = if g.cost_h.is_nan() {
                0.0
            } else if !g.cost_h.is_finite() {
                1.0
            } else if h_max > h_min {
                (g.cost_h - h_min) / (h_max - h_min)
            } else {
                0.0
            };
            *s /= 1.0 + params.cost_weight * hn;
        }
    }
    if memory.verdicts.len() != pool.len() {
        memory.verdicts = vec![None; pool.len()];
    }
    let mut is_reachable = |k: usize, memory: &mut GuideMemory| match memory.verdicts[k] {
        Some((v, at)) if time_secs - at < params.recheck_secs => v.is_some(),
        _ => {
            let v = reachable(k);
            memory.verdicts[k] = Some((v, time_secs));
            v.is_some()
        }
    };
    // Best first (ties by pool order); the first reachable one is the best. The walk usually
    // ends at the first or second candidate, so the order is drawn lazily (`BestFirst`)
    // rather than sorted whole: the same order, the same reachability checks.
    let target_ok = memory
        .target
        .filter(|t| *t < pool.len())
        .is_some_and(|t| is_reachable(t, memory));
    let mut best = None;
    for k in BestFirst::new(&ranked.scores) {
        if Some(k) == memory.target && target_ok {
            best = Some(k);
            break;
        }
        if is_reachable(k, memory) {
            best = Some(k);
            break;
        }
    }
    let Some(best) = best else {
        memory.target = None;
        return none;
    };
    // On the approach (the hand nearer the target's grasp than its pre-grasp is) the target is
    // kept while it stays reachable: the operator is committed there, as the operator model
    // does not re-target within its commit distance.
    let approaching = memory
        .target
        .filter(|t| *t < pool.len())
        .is_some_and(|t| on_approach(&pool[t], &world_from_hand.translation.vector));
    let switch = match memory.target {
        None => true,
        Some(_) if !target_ok => true,
        Some(_) if approaching => false,
        Some(t) => t != best && ranked.scores[best] > ranked.scores[t] * (1.0 + params.hysteresis),
    };
    let hand = world_from_hand.translation.vector;
    if switch {
        let g = &pool[best];
        memory.target = Some(best);
        memory.path = [
            hand,
            g.world_from_pregrasp.translation.vector,
            g.world_from_grasp.translation.vector,
        ];
        memory.start_rotation = world_from_hand.rotation;
        // The orientation in which the target is reachable now: a verdict kept from an earlier
        // cycle was found from another hand pose (the assignment nearer the hand then tried
        // first), so the new target's is asked again; the nearer twin should the answer lack
        // one.
        if memory.verdicts[best].is_some_and(|(_, at)| at != time_secs) {
            memory.verdicts[best] = Some((reachable(best), time_secs));
        }
        memory.target_rotation = memory.verdicts[best]
            .and_then(|(v, _)| v)
            .unwrap_or_else(|| {
                nearest_twin_rotation(&g.world_from_grasp.rotation, &world_from_hand.rotation)
            });
        memory.switches += 1;
    } else if let Some((Some(rotation), _)) = memory.target.and_then(|t| memory.verdicts[t]) {
        // The target kept: its orientation follows its latest verdict (re-checked every
        // `recheck_secs` from the arm's configuration then, the assignment nearer the hand
        // first), so a hand that has turned to the other assignment, reachable too, is not
        // turned back.
        memory.target_rotation = rotation;
    }
    let t = memory.target.unwrap_or(best);
    let (c, tangent, s, total) = nearest_on_path(&memory.path, &hand);
    let v = twist.fixed_rows::<3>(0).into_owned();
    let across = v - tangent * v.dot(&tangent);
    let force = (c - hand) * params.stiffness_n_per_m - across * params.damping_n_s_per_m;
    let progress = if total > 1e-9 {
        (s / total).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let aim = memory
        .start_rotation
        .slerp(&memory.target_rotation, progress);
    let turn = (aim * world_from_hand.rotation.inverse()).scaled_axis();
    let w = twist.fixed_rows::<3>(3).into_owned();
    let torque = turn * params.stiffness_nm_per_rad - w * params.damping_nm_s_per_rad;
    GuideCue {
        wrench: Vector6::new(force.x, force.y, force.z, torque.x, torque.y, torque.z),
        target: Some(pool[t].index),
        off_path_m: (hand - c).norm(),
        to_target_m: (pool[t].world_from_grasp.translation.vector - hand).norm(),
        score: ranked.scores[t],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn grasp(index: usize, x: f64, y: f64, score: f64, cost_h: f64) -> PoolGrasp {
        let g = Isometry3::from_parts(
            nalgebra::Translation3::new(x, y, 0.02),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        PoolGrasp {
            index,
            world_from_grasp: g,
            world_from_pregrasp: g * Isometry3::translation(0.0, 0.0, -0.06),
            score,
            opening_m: 0.02,
            cost_h,
        }
    }

    #[test]
    fn no_force_along_the_path_and_a_spring_across_it() {
        let p = GuideParams::default();
        let pool = vec![grasp(0, 0.6, 0.0, 1.0, 1.0)];
        let start = Isometry3::from_parts(
            nalgebra::Translation3::new(0.3, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
        );
        let mut m = GuideMemory::default();
        let c = guide_cue(
            &p,
            &pool,
            &mut m,
            0.0,
            &start,
            &Vector6::zeros(),
            &mut |_| Some(UnitQuaternion::identity()),
        );
        assert_eq!(c.target, Some(0));
        // On the path at its start, at rest: no force.
        assert!(c.wrench.fixed_rows::<3>(0).norm() < 1e-12);
        // Moving along the path: no damping either.
        let along = (m.path[1] - m.path[0]).normalize() * 0.3;
        let tw = Vector6::new(along.x, along.y, along.z, 0.0, 0.0, 0.0);
        let c = guide_cue(&p, &pool, &mut m, 0.0, &start, &tw, &mut |_| {
            Some(UnitQuaternion::identity())
        });
        assert!(c.wrench.fixed_rows::<3>(0).norm() < 1e-9);
        // 1 cm off the path: pulled back by K · 1 cm.
        let off = Isometry3::translation(0.0, 0.01, 0.0) * start;
        let c = guide_cue(&p, &pool, &mut m, 0.0, &off, &Vector6::zeros(), &mut |_| {
            Some(UnitQuaternion::identity())
        });
        assert!(
            (c.wrench[1] + 0.01 * p.stiffness_n_per_m).abs() < 1e-9,
            "{}",
            c.wrench
        );
        assert!((c.off_path_m - 0.01).abs() < 1e-12);
    }

    #[test]
    fn the_target_switches_only_past_the_hysteresis() {
        let p = GuideParams::default();
        let hand = Isometry3::translation(0.5, 0.0, 0.3);
        let mut m = GuideMemory::default();
        let pool = vec![
            grasp(0, 0.6, 0.0, 1.0, 1.0),
            grasp(1, 0.6, 0.1, 1.05, 1.0),
            grasp(2, 0.9, 0.5, 0.1, 1.0),
        ];
        let c = guide_cue(
            &p,
            &pool,
            &mut m,
            0.0,
            &hand,
            &Vector6::zeros(),
            &mut |_| Some(UnitQuaternion::identity()),
        );
        let first = c.target;
        // A candidate 5 % better does not take over.
        let mut pool2 = pool.clone();
        if first == Some(0) {
            pool2[1].score = 1.1;
        } else {
            pool2[0].score = 1.1;
        }
        assert_eq!(
            guide_cue(
                &p,
                &pool2,
                &mut m,
                0.0,
                &hand,
                &Vector6::zeros(),
                &mut |_| Some(UnitQuaternion::identity())
            )
            .target,
            first
        );
        // One twice as good does.
        let other = if first == Some(0) { 1 } else { 0 };
        pool2[other].score = 3.0;
        assert_eq!(
            guide_cue(
                &p,
                &pool2,
                &mut m,
                0.0,
                &hand,
                &Vector6::zeros(),
                &mut |_| Some(UnitQuaternion::identity())
            )
            .target,
            Some(other)
        );
        assert_eq!(m.switches, 2);
    }

    #[test]
    fn the_cost_weight_turns_away_from_a_colliding_grasp() {
        let hand = Isometry3::translation(0.6, 0.0, 0.3);
        // Equal scores and distances; one candidate's post-grasp cost is the pool's worst.
        let pool = vec![
            grasp(0, 0.6, 0.05, 1.0, 300.0),
            grasp(1, 0.6, -0.05, 1.0, 100.0),
        ];
        let mut p8 = GuideParams::default();
        p8.hysteresis = 0.0;
        let p9 = GuideParams {
            cost_weight: 2.0,
            ..p8
        };
        let c9 = guide_cue(
            &p9,
            &pool,
            &mut GuideMemory::default(),
            0.0,
            &hand,
            &Vector6::zeros(),
            &mut |_| Some(UnitQuaternion::identity()),
        );
        assert_eq!(c9.target, Some(1));
        let pool_swapped = vec![
            grasp(0, 0.6, 0.05, 1.0, 100.0),
            grasp(1, 0.6, -0.05, 1.0, 300.0),
        ];
        let c9 = guide_cue(
            &p9,
            &pool_swapped,
            &mut GuideMemory::default(),
            0.0,
            &hand,
            &Vector6::zeros(),
            &mut |_| Some(UnitQuaternion::identity()),
        );
        assert_eq!(c9.target, Some(0));
    }

    #[test]
    fn the_target_is_the_best_reachable_and_unreachable_ones_are_rechecked() {
        let hand = Isometry3::translation(0.6, 0.0, 0.3);
        let p = GuideParams::default();
        // Candidate 0 scores best but cannot be reached; 1 can.
        let pool = vec![grasp(0, 0.6, 0.0, 2.0, 1.0), grasp(1, 0.6, 0.1, 1.0, 1.0)];
        let asked = std::cell::RefCell::new(Vec::new());
        let mut reach = |k: usize| {
            asked.borrow_mut().push(k);
            (k == 1).then(UnitQuaternion::identity)
        };
        let mut m = GuideMemory::default();
        let c = guide_cue(&p, &pool, &mut m, 0.0, &hand, &Vector6::zeros(), &mut reach);
        assert_eq!(c.target, Some(1));
        assert_eq!(*asked.borrow(), vec![0, 1]);
        // Within recheck_secs nothing is asked again.
        let c = guide_cue(&p, &pool, &mut m, 0.5, &hand, &Vector6::zeros(), &mut reach);
        assert_eq!(c.target, Some(1));
        assert_eq!(*asked.borrow(), vec![0, 1]);
        // After it, 0 (still better ranked) is asked again, and 1, the target, too.
        let mut now_reachable = |k: usize| {
            asked.borrow_mut().push(k);
            Some(UnitQuaternion::identity())
        };
        let c = guide_cue(
            &p,
            &pool,
            &mut m,
            1.5,
            &hand,
            &Vector6::zeros(),
            &mut now_reachable,
        );
        assert_eq!(
            c.target,
            Some(0),
            "reachable now and better by more than the hysteresis"
        );
        assert_eq!(*asked.borrow(), vec![0, 1, 1, 0]);
        // Nothing reachable: no target, no force.
        let c = guide_cue(
            &p,
            &pool,
            &mut GuideMemory::default(),
            0.0,
            &hand,
            &Vector6::zeros(),
            &mut |_| None,
        );
        assert_eq!(c.target, None);
        assert_eq!(c.wrench, Vector6::zeros());
    }

    #[test]
    fn on_the_approach_the_target_is_kept() {
        let p = GuideParams::default();
        // (A third candidate far away keeps eq. (13)'s normalised distances below 1.)
        let pool = vec![
            grasp(0, 0.6, 0.0, 1.0, 1.0),
            grasp(1, 0.6, 0.2, 1.0, 1.0),
            grasp(2, 0.6, -0.8, 1.0, 1.0),
        ];
        let mut m = GuideMemory::default();
        let far = Isometry3::translation(0.6, 0.0, 0.4);
        let c = guide_cue(&p, &pool, &mut m, 0.0, &far, &Vector6::zeros(), &mut |_| {
            Some(UnitQuaternion::identity())
        });
        assert_eq!(c.target, Some(0));
        // Candidate 1 now scores far better.
        let better = vec![
            pool[0].clone(),
            grasp(1, 0.6, 0.2, 100.0, 1.0),
            pool[2].clone(),
        ];
        // 3 cm from 0's grasp (its pre-grasp is 6 cm away): kept.
        let near = Isometry3::translation(0.6, 0.0, 0.05);
        let c = guide_cue(
            &p,
            &better,
            &mut m,
            0.1,
            &near,
            &Vector6::zeros(),
            &mut |_| Some(UnitQuaternion::identity()),
        );
        assert_eq!(c.target, Some(0));
        // Unless it is no longer reachable.
        let c = guide_cue(
            &p,
            &better,
            &mut m,
            5.0,
            &near,
            &Vector6::zeros(),
            &mut |k| (k != 0).then(UnitQuaternion::identity),
        );
        assert_eq!(c.target, Some(1));
        // Off the approach, the better one takes over.
        let mut m = GuideMemory::default();
        guide_cue(&p, &pool, &mut m, 0.0, &far, &Vector6::zeros(), &mut |_| {
            Some(UnitQuaternion::identity())
        });
        let c = guide_cue(
            &p,
            &better,
            &mut m,
            0.1,
            &far,
            &Vector6::zeros(),
            &mut |_| Some(UnitQuaternion::identity()),
        );
        assert_eq!(c.target, Some(1));
    }

    #[test]
    fn the_tool_is_aligned_to_the_orientation_in_which_the_target_is_reachable() {
        let p = GuideParams::default();
        let pool = vec![grasp(0, 0.6, 0.0, 1.0, 1.0), grasp(1, 0.6, -0.8, 1.0, 1.0)];
        let g = pool[0].world_from_grasp;
        let twin = g.rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI);
        // The hand 2 cm above candidate 0's grasp, turned 1 rad about the vertical from the
        // grasp's orientation (so pi - 1 from its finger-swapped twin's).
        let turned = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0) * g.rotation;
        let start = Isometry3::from_parts(nalgebra::Translation3::new(0.6, 0.0, 0.04), turned);
        // Then held at the grasp position (the end of the path: the aim is the target's).
        let at_grasp = Isometry3::from_parts(g.translation, turned);
        let torque_at_grasp = |reach: &mut dyn FnMut(usize) -> Option<UnitQuaternion<f64>>| {
            let mut m = GuideMemory::default();
            let c = guide_cue(&p, &pool, &mut m, 0.0, &start, &Vector6::zeros(), reach);
            assert_eq!(c.target, Some(0));
            let c = guide_cue(&p, &pool, &mut m, 0.01, &at_grasp, &Vector6::zeros(), reach);
            (m.target_rotation, c.wrench.fixed_rows::<3>(3).into_owned())
        };
        // Reachable as it is: the nearer orientation, back by 1 rad about -z.
        let (aim, torque) = torque_at_grasp(&mut |k| Some(pool[k].world_from_grasp.rotation));
        assert!(aim.angle_to(&g.rotation) < 1e-12);
        let expected = Vector3::new(0.0, 0.0, -p.stiffness_nm_per_rad);
        assert!((torque - expected).norm() < 1e-9, "{torque}");
        // Reachable only as the twin (the farther one, say the wrist's limit is in the way):
        // the tool is turned the other way, by pi - 1 about +z, to the twin.
        let (aim, torque) = torque_at_grasp(&mut |_| Some(twin));
        assert!(aim.angle_to(&twin) < 1e-12);
        let expected = Vector3::new(0.0, 0.0, (PI - 1.0) * p.stiffness_nm_per_rad);
        assert!((torque - expected).norm() < 1e-9, "{torque}");
        // The target kept, its orientation follows the latest verdict: reachable as it is at
        // first, as the twin only at the re-check after `recheck_secs`.
        let mut m = GuideMemory::default();
        let mut at = |t: f64, reach: &mut dyn FnMut(usize) -> Option<UnitQuaternion<f64>>| {
            let c = guide_cue(&p, &pool, &mut m, t, &start, &Vector6::zeros(), reach);
            (c.target, m.target_rotation)
        };
        let (_, aim) = at(0.0, &mut |k| Some(pool[k].world_from_grasp.rotation));
        assert!(aim.angle_to(&g.rotation) < 1e-12);
        let (_, aim) = at(p.recheck_secs * 0.5, &mut |_| Some(twin));
        assert!(aim.angle_to(&g.rotation) < 1e-12, "not re-checked yet");
        let (target, aim) = at(p.recheck_secs * 1.5, &mut |_| Some(twin));
        assert_eq!(target, Some(0));
        assert!(aim.angle_to(&twin) < 1e-12);
    }

    /// The lazy best-first walk is the order of a sort by score descending, ties by index,
    /// over the finite scores (ties and non-finite scores drawn often).
    #[test]
    fn best_first_is_the_sorted_order() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for n in 0..40 {
            let scores: Vec<f64> = (0..n)
                .map(|_| match next() % 8 {
                    0 => f64::NAN,
                    1 => f64::INFINITY,
                    2 => -f64::INFINITY,
                    3 => 0.5,
                    _ => (next() % 1000) as f64 / 250.0 - 1.0,
                })
                .collect();
            let mut sorted: Vec<usize> = (0..n).filter(|&k| scores[k].is_finite()).collect();
            sorted.sort_by(|a, b| scores[*b].total_cmp(&scores[*a]).then(a.cmp(b)));
            let walked: Vec<usize> = BestFirst::new(&scores).collect();
            assert_eq!(walked, sorted, "scores {scores:?}");
        }
    }

    #[test]
    fn nearest_point_on_a_polyline() {
        let path = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
        ];
        let (c, t, s, total) = nearest_on_path(&path, &Vector3::new(0.5, 0.2, 0.0));
        assert_eq!(c, Vector3::new(0.5, 0.0, 0.0));
        assert_eq!(t, Vector3::x());
        assert!((s - 0.5).abs() < 1e-12 && (total - 2.0).abs() < 1e-12);
        let (c, _, s, _) = nearest_on_path(&path, &Vector3::new(1.3, 0.7, 0.0));
        assert_eq!(c, Vector3::new(1.0, 0.7, 0.0));
        assert!((s - 1.7).abs() < 1e-12);
    }
}
