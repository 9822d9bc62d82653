//! LoCoMo tests: metric, pairs, force closure, collision rejection, pool, re-ranking,
//! determinism, and grasps on an h-shaped object seen by cameras.

use graspcue_model::camera::{self, DepthCamera, Intrinsics, SceneShape};
use graspcue_model::locomo::{
    self, attach_object_frames, contact_pairs, contact_pairs_brute_force, dual_quaternion_distance,
    generate, generate_raw, rerank, rerank_poses, rerank_with_cost, ContactMoment, DistanceKind,
    GraspCandidate, Label, LocomoError, LocomoParams, ParallelGripper, PointCloud, PointIndex,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape::SharedShape;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Points on the six faces of an axis-aligned box (centre `c`, half extents `h`), spacing `s`.
fn box_cloud(c: Vector3<f64>, h: Vector3<f64>, s: f64, label: Label) -> PointCloud {
    let mut cloud = PointCloud::new();
    cloud.push_box_faces(c, h, s, label);
    cloud
}

fn plane_cloud(half: f64, s: f64) -> PointCloud {
    let mut cloud = PointCloud::new();
    let n = (2.0 * half / s).round() as i64;
    for i in 0..=n {
        for j in 0..=n {
            let p = Point3::new(-half + i as f64 * s, -half + j as f64 * s, 0.0);
            cloud.push(p, Vector3::z(), Label::Object(0));
        }
    }
    cloud
}

#[test]
fn flat_face_interior_is_near_one() {
    let params = LocomoParams::default();
    let cloud = plane_cloud(0.1, 0.004);
    let c = locomo::metric(&cloud, &params).unwrap();
    let mut interior = 0;
    for (p, &v) in cloud.points.iter().zip(&c) {
        // Points whose whole rho-sphere lies on the plane: zms = 0 by symmetry, so C = 1.
        if p.x.abs() < 0.1 - params.rho_m && p.y.abs() < 0.1 - params.rho_m {
            assert!(v > 0.95, "interior C = {v} at {p:?}");
            interior += 1;
        }
        assert!(v > 0.0 && v <= 1.0);
    }
    assert!(interior > 100);
}

/// C(p) = exp(-1/2 · |zms|² / (rho/100)) = exp(-50 |zms|² / rho) (seed 001 eqs. (7)–(9)).
/// At an edge of a box the rho-sphere holds two half-disks of radius rho, each with its
/// centroid 4·rho/(3π) into its face, so |zms| = 4·rho/(3π)/√2 ≈ 0.300·rho and
/// C_edge = exp(-50 · 0.090 · rho) = exp(-0.144) ≈ 0.866 for rho = 0.032. At a corner, three
/// quarter-disks with centroids (4 rho/3π)(a + b): |zms| = (2/3)(4/3π)√3 · rho ≈ 0.490·rho and
/// C_corner = exp(-50 · 0.240 · rho) = exp(-0.384) ≈ 0.681. (So with the authors' Sigma an edge
/// is not below 0.5; the thresholds below follow from these values with a margin for the
/// discrete grid.)
#[test]
fn box_edges_and_corners_score_lower_than_faces() {
    let params = LocomoParams::default();
    let h = Vector3::new(0.1, 0.1, 0.1);
    let s = 0.0025;
    let cloud = box_cloud(Vector3::zeros(), h, s, Label::Object(0));
    let c = locomo::metric(&cloud, &params).unwrap();
    let rho = params.rho_m;
    let edge_expected =
        (-50.0 * (4.0 / (3.0 * std::f64::consts::PI) / 2f64.sqrt()).powi(2) * rho).exp();
    let corner_expected =
        (-50.0 * ((2.0 / 3.0) * (4.0 / (3.0 * std::f64::consts::PI)) * 3f64.sqrt()).powi(2) * rho)
            .exp();
    assert!((edge_expected - 0.866).abs() < 0.001);
    assert!((corner_expected - 0.681).abs() < 0.001);
    let (mut n_face, mut n_edge, mut n_corner) = (0, 0, 0);
    for (p, &v) in cloud.points.iter().zip(&c) {
        // Distance to the box surface's edges: count axes where the point is within s of +-h.
        let near: Vec<bool> = (0..3).map(|a| h[a] - p[a].abs() < s).collect();
        let far_from_edges = (0..3)
            .filter(|&a| h[a] - p[a].abs() > 1e-9)
            .all(|a| h[a] - p[a].abs() > rho + s);
        match near.iter().filter(|&&b| b).count() {
            1 if far_from_edges => {
                assert!(v > 0.95, "face C = {v}");
                n_face += 1;
            }
            2 => {
                // Middle of an edge (away from corners).
                let along = (0..3).find(|&a| !near[a]).unwrap();
                if p[along].abs() < h[along] - rho - s {
                    assert!(v < 0.9 && (v - edge_expected).abs() < 0.04, "edge C = {v}");
                    n_edge += 1;
                }
            }
            3 => {
                // The grid point nearest a corner sits s/2 from both edges, which pulls C a
                // little above the exact-corner value.
                assert!(
                    v < 0.75 && (v - corner_expected).abs() < 0.05,
                    "corner C = {v}"
                );
                n_corner += 1;
            }
            _ => {}
        }
    }
    assert!(
        n_face > 100 && n_edge > 20 && n_corner == 24,
        "{n_face} {n_edge} {n_corner}"
    );
}

fn random_cloud(n: usize, seed: u64) -> PointCloud {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cloud = PointCloud::new();
    for _ in 0..n {
        let p = Point3::new(
            rng.random_range(-0.06..0.06),
            rng.random_range(-0.06..0.06),
            rng.random_range(-0.06..0.06),
        );
        let nrm = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0f64),
        );
        let nrm = if nrm.norm() < 1e-3 {
            Vector3::z()
        } else {
            nrm.normalize()
        };
        cloud.push(p, nrm, Label::Object(0));
    }
    cloud
}

#[test]
fn spatial_index_pairs_equal_brute_force() {
    let cloud = random_cloud(300, 7);
    let index = PointIndex::new(&cloud.points);
    let all: Vec<usize> = (0..cloud.len()).collect();
    let cos = locomo::cone_cos(1.0);
    // The radius query itself equals a linear scan.
    let mut found = Vec::new();
    for p in cloud.points.iter().step_by(17) {
        index.within(p, 0.03, &mut found);
        let scan: Vec<usize> = (0..cloud.len())
            .filter(|&j| (cloud.points[j] - p).norm_squared() <= 0.03 * 0.03)
            .collect();
        assert_eq!(found, scan);
    }
    let fast = contact_pairs(&cloud, &all, 0.002, 0.08, cos);
    let slow = contact_pairs_brute_force(&cloud, &all, 0.002, 0.08, cos);
    assert!(
        fast.len() > 100,
        "too few pairs to be a test: {}",
        fast.len()
    );
    assert_eq!(fast, slow);
    // A wider cone (mu = 2, 63°) takes the opening-sphere branch.
    assert_eq!(
        contact_pairs(&cloud, &all, 0.002, 0.08, locomo::cone_cos(2.0)),
        contact_pairs_brute_force(&cloud, &all, 0.002, 0.08, locomo::cone_cos(2.0))
    );
    // A dense box (4 mm grid): many pairs lie exactly on the 45° cone or at the opening
    // (the exact branch of the pair search's division-free screen).
    let dense = box_cloud(
        Vector3::new(0.0, 0.0, 0.025),
        Vector3::new(0.03, 0.1, 0.025),
        0.004,
        Label::Object(0),
    );
    let every: Vec<usize> = (0..dense.len()).collect();
    for (lo, hi) in [(0.002, 0.08), (0.002, 0.06), (0.05, 0.072)] {
        let fast = contact_pairs(&dense, &every, lo, hi, cos);
        assert!(fast.len() > 1000, "{}", fast.len());
        assert_eq!(
            fast,
            contact_pairs_brute_force(&dense, &every, lo, hi, cos),
            "dense box, opening {lo}..{hi}"
        );
    }
    // And a subset of candidates.
    let some: Vec<usize> = (0..cloud.len()).step_by(3).collect();
    assert_eq!(
        contact_pairs(&cloud, &some, 0.01, 0.05, cos),
        contact_pairs_brute_force(&cloud, &some, 0.01, 0.05, cos)
    );
}

/// Independent force-closure check by angles: each inward normal within atan(mu) of the
/// direction its finger pushes.
fn closure_by_angles(c: &GraspCandidate, mu: f64) -> bool {
    let cone = mu.atan() + 1e-9;
    let d = (c.contacts[1].point - c.contacts[0].point).normalize();
    let a0 = (-c.contacts[0].normal).angle(&d);
    let a1 = (-c.contacts[1].normal).angle(&(-d));
    a0 <= cone && a1 <= cone
}

/// Brute-force containment with boxes shrunk by 1e-9 (ignores points exactly on a face).
fn gripper_contains(g: &ParallelGripper, pose: &Isometry3<f64>, p: &Point3<f64>) -> bool {
    let local = pose.inverse_transform_point(p).coords;
    g.open_boxes().iter().any(|b| {
        let d = local - b.center;
        let h = b.half_extents();
        (0..3).all(|a| d[a].abs() < h[a] - 1e-9)
    })
}

fn table_box_cloud() -> PointCloud {
    // A 0.06 × 0.2 × 0.05 box resting on a table at z = 0, 8 mm resolution.
    box_cloud(
        Vector3::new(0.0, 0.0, 0.025),
        Vector3::new(0.03, 0.1, 0.025),
        0.008,
        Label::Object(3),
    )
}

#[test]
fn raw_candidates_respect_force_closure_collision_and_table() {
    let cloud = table_box_cloud();
    let gripper = ParallelGripper::franka_hand();
    let params = LocomoParams::default();
    let table_z = Some(0.0);
    let raw = generate_raw(&cloud, &gripper, &params, table_z).unwrap();
    let all: Vec<usize> = (0..cloud.len()).collect();
    let pairs = contact_pairs(&cloud, &all, 0.002, 0.08, locomo::cone_cos(1.0));
    assert!(!raw.is_empty());
    // Rejection does something: fewer candidates than pairs × rotations.
    assert!(
        raw.len() < pairs.len() * params.rotations,
        "{} vs {}",
        raw.len(),
        pairs.len()
    );
    for c in &raw {
        assert!(closure_by_angles(c, 1.0));
        assert!(c.opening_m <= 0.08 + 1e-12 && c.opening_m >= 0.002);
        assert!(gripper.lowest_z(&c.world_from_grasp) >= -1e-9);
        for p in &cloud.points {
            assert!(!gripper_contains(&gripper, &c.world_from_grasp, p));
        }
        assert_eq!(c.object, Some(3));
    }
    // Sorted by score, descending.
    assert!(raw.windows(2).all(|w| w[0].score >= w[1].score));
    // The oracle is meaningful: the best grasp's pose pushed 3 cm deeper along its approach
    // axis puts the palm or fingers into the box.
    let deeper = raw[0].world_from_grasp * Isometry3::translation(0.0, 0.0, 0.05);
    assert!(cloud
        .points
        .iter()
        .any(|p| gripper_contains(&gripper, &deeper, p)));
}

#[test]
fn candidate_pose_convention() {
    let cloud = table_box_cloud();
    let params = LocomoParams::default();
    let set = generate(&cloud, &ParallelGripper::franka_hand(), &params, Some(0.0)).unwrap();
    assert!(!set.candidates.is_empty());
    for c in &set.candidates {
        let w = &c.world_from_grasp;
        let mid = Point3::from((c.contacts[0].point.coords + c.contacts[1].point.coords) / 2.0);
        assert!((w.translation.vector - mid.coords).norm() < 1e-12);
        let y = w.rotation * Vector3::y();
        let closing = (c.contacts[1].point - c.contacts[0].point).normalize();
        assert!((y - closing).norm() < 1e-9);
        // Contact 0 at -y, contact 1 at +y, half the opening from the TCP.
        let l0 = w.inverse_transform_point(&c.contacts[0].point);
        assert!((l0.y + c.opening_m / 2.0).abs() < 1e-9 && l0.x.abs() < 1e-9 && l0.z.abs() < 1e-9);
        // Pre-grasp 0.1 m back along the approach axis.
        let z = w.rotation * Vector3::z();
        let back = w.translation.vector - z * 0.1;
        assert!((c.world_from_pregrasp.translation.vector - back).norm() < 1e-12);
        assert!(c.world_from_pregrasp.rotation.angle_to(&w.rotation) < 1e-12);
        // Score of eq. (11) with w = 1/2.
        let expected = (c.locomo[0] * c.locomo[1]).sqrt();
        assert!((c.score - expected).abs() < 1e-12);
    }
    // On a box lying on the table every kept grasp approaches from above or the side, never
    // upward from below the table.
    for c in &set.candidates {
        let z = c.world_from_grasp.rotation * Vector3::z();
        assert!(z.z < 0.5, "approach {z:?}");
    }
}

#[test]
fn pool_is_distinct_sorted_and_capped() {
    let cloud = table_box_cloud();
    let mut params = LocomoParams::default();
    params.pool.top_k = 20;
    let set = generate(&cloud, &ParallelGripper::franka_hand(), &params, Some(0.0)).unwrap();
    assert!(set.candidates.len() <= 20 && !set.candidates.is_empty());
    assert!(set.raw_count > set.candidates.len());
    assert!(set.pair_count > 0);
    let cs = &set.candidates;
    assert!(cs.windows(2).all(|w| w[0].score >= w[1].score));
    for a in 0..cs.len() {
        for b in (a + 1)..cs.len() {
            let dt = (cs[a].world_from_grasp.translation.vector
                - cs[b].world_from_grasp.translation.vector)
                .norm();
            let dr = cs[a]
                .world_from_grasp
                .rotation
                .angle_to(&cs[b].world_from_grasp.rotation);
            assert!(
                dt > 0.01 || dr > 15f64.to_radians(),
                "{a} and {b} too close"
            );
            // Nor is one the other with the fingers swapped (half turn about the approach z).
            let half_turn = nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::z_axis(),
                std::f64::consts::PI,
            );
            let dr_flip = cs[a]
                .world_from_grasp
                .rotation
                .angle_to(&(cs[b].world_from_grasp.rotation * half_turn));
            assert!(
                dt > 0.01 || dr_flip > 15f64.to_radians(),
                "{a} and {b} are finger-swapped twins"
            );
        }
    }
    // Without the merge, twins survive: the pool is larger or equal for the same cap.
    let mut twins = params;
    twins.pool.merge_half_turn = false;
    twins.pool.top_k = 10_000;
    let mut merged = params;
    merged.pool.top_k = 10_000;
    let n_twins = generate(&cloud, &ParallelGripper::franka_hand(), &twins, Some(0.0))
        .unwrap()
        .candidates
        .len();
    let n_merged = generate(&cloud, &ParallelGripper::franka_hand(), &merged, Some(0.0))
        .unwrap()
        .candidates
        .len();
    assert!(n_merged < n_twins, "{n_merged} vs {n_twins}");
    // The pool's best is the raw best.
    let raw = generate_raw(&cloud, &ParallelGripper::franka_hand(), &params, Some(0.0)).unwrap();
    assert_eq!(raw.len(), set.raw_count);
    assert_eq!(raw[0], cs[0]);
}

#[test]
fn finger_pad_contact_moment_option() {
    let cloud = table_box_cloud();
    let params = LocomoParams {
        contact_moment: ContactMoment::FingerPad { depth_m: 0.004 },
        ..LocomoParams::default()
    };
    let gripper = ParallelGripper::franka_hand();
    let raw = generate_raw(&cloud, &gripper, &params, Some(0.0)).unwrap();
    assert!(!raw.is_empty());
    let metric = locomo::metric(&cloud, &params).unwrap();
    for c in raw.iter().take(200) {
        for (f, &pi) in c.point_indices.iter().enumerate() {
            let v = c.locomo[f];
            assert!((0.0..=1.0).contains(&v));
            // Recompute eq. (10) directly: sum of C over points under the pad / Ns.
            let w = &c.world_from_grasp;
            let mut sum = 0.0;
            for (q, &cq) in cloud.points.iter().zip(&metric) {
                let d = w.inverse_transform_vector(&(q - cloud.points[pi]));
                if d.z.abs() <= 0.009 && d.x.abs() <= 0.0075 && d.y.abs() <= 0.004 {
                    sum += cq;
                }
            }
            // Ns = (floor(0.018/0.008)+1)(floor(0.015/0.008)+1) = 3 · 2 = 6.
            let expected = (sum / 6.0).min(1.0);
            assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
        }
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let params = LocomoParams::default();
    let g = ParallelGripper::franka_hand();
    let mut cloud = table_box_cloud();
    cloud.normals.pop();
    assert!(matches!(
        generate(&cloud, &g, &params, None),
        Err(LocomoError::LengthMismatch { .. })
    ));
    let mut cloud = table_box_cloud();
    cloud.points[5].x = f64::NAN;
    assert!(matches!(
        locomo::metric(&cloud, &params),
        Err(LocomoError::NonFinitePoint { index: 5 })
    ));
    let empty = generate(&PointCloud::new(), &g, &params, None).unwrap();
    assert!(empty.candidates.is_empty() && empty.raw_count == 0);
    let bad = LocomoParams {
        rotations: 0,
        ..LocomoParams::default()
    };
    assert!(generate(&table_box_cloud(), &g, &bad, None).is_err());
    let mut bad_g = g.clone();
    bad_g.max_opening_m = -1.0;
    assert!(matches!(
        generate(&table_box_cloud(), &bad_g, &params, None),
        Err(LocomoError::InvalidGripper)
    ));
    assert!(generate(&table_box_cloud(), &g, &params, Some(f64::NAN)).is_err());
}

#[test]
fn other_gripper_is_a_value() {
    // The PG70 opens 0.05 m: on a 0.06 × 0.2 × 0.04 box the 0.06 m side no longer fits, only
    // the 0.04 m height does.
    let cloud = box_cloud(
        Vector3::new(0.0, 0.0, 0.02),
        Vector3::new(0.03, 0.1, 0.02),
        0.008,
        Label::Object(3),
    );
    let pg70 = ParallelGripper::schunk_pg70();
    let raw = generate_raw(&cloud, &pg70, &LocomoParams::default(), None).unwrap();
    assert!(!raw.is_empty());
    for c in &raw {
        assert!(c.opening_m <= 0.05 + 1e-12);
        assert!(closure_by_angles(c, 1.0));
        for p in &cloud.points {
            assert!(!gripper_contains(&pg70, &c.world_from_grasp, p));
        }
    }
    // Franka: grasps across the 0.06 m width exist.
    let franka = generate_raw(
        &cloud,
        &ParallelGripper::franka_hand(),
        &LocomoParams::default(),
        None,
    )
    .unwrap();
    assert!(franka.iter().any(|c| c.opening_m > 0.055));
}

#[test]
fn attach_object_frames_composes_back() {
    let cloud = table_box_cloud();
    let mut set = generate(
        &cloud,
        &ParallelGripper::franka_hand(),
        &LocomoParams::default(),
        Some(0.0),
    )
    .unwrap();
    let world_from_object = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.025),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
    );
    attach_object_frames(
        &mut set.candidates,
        &[(9, Isometry3::identity()), (3, world_from_object)],
    );
    for c in &set.candidates {
        let o = c.object_from_grasp.expect("object 3 is listed");
        let back = world_from_object * o;
        assert!((back.translation.vector - c.world_from_grasp.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&c.world_from_grasp.rotation) < 1e-9);
    }
    attach_object_frames(&mut set.candidates, &[(9, Isometry3::identity())]);
    assert!(set.candidates.iter().all(|c| c.object_from_grasp.is_none()));
}

fn candidate_at(x: f64, score: f64) -> GraspCandidate {
    let p = Point3::new(x, 0.0, 0.0);
    GraspCandidate {
        world_from_grasp: Isometry3::translation(x, 0.0, 0.0),
        world_from_pregrasp: Isometry3::translation(x, 0.0, -0.1),
        contacts: [
            locomo::Contact {
                point: p,
                normal: -Vector3::y(),
            },
            locomo::Contact {
                point: p,
                normal: Vector3::y(),
            },
        ],
        point_indices: [0, 1],
        rotation_index: 0,
        opening_m: 0.04,
        locomo: [score, score],
        score,
        object: None,
        object_from_grasp: None,
    }
}

#[test]
fn rerank_prefers_the_nearer_of_equal_scores() {
    let cands = vec![candidate_at(0.5, 0.8), candidate_at(0.1, 0.8)];
    let hand = Isometry3::translation(0.0, 0.0, 0.0);
    for kind in [DistanceKind::Translation, DistanceKind::DualQuaternion] {
        let r = rerank(&cands, &hand, kind);
        assert_eq!(r.best, Some(1), "{kind:?}");
        assert!(r.scores[1] > r.scores[0]);
        // eq. (13): nearest gets (dmax - dmin)/(dmax - dmin) · R = R, farthest 0.
        assert!((r.scores[1] - 0.8).abs() < 1e-12 && r.scores[0].abs() < 1e-12);
    }
    // The dual-quaternion kind also sees orientation: same position, one rotated.
    let mut rotated = candidate_at(0.1, 0.8);
    rotated.world_from_grasp.rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, 2.0);
    let cands = vec![rotated, candidate_at(0.1, 0.8)];
    let r = rerank(&cands, &hand, DistanceKind::DualQuaternion);
    assert_eq!(r.best, Some(1));
    let r = rerank(&cands, &hand, DistanceKind::Translation);
    assert_eq!(r.scores, vec![0.8, 0.8]); // equal distances: R' = R
    assert_eq!(r.best, Some(0)); // ties to the lowest index
}

#[test]
fn rerank_formula_and_edge_cases() {
    let cands = vec![
        candidate_at(0.3, 0.5),
        candidate_at(0.1, 0.2),
        candidate_at(0.2, 0.9),
    ];
    let hand = Isometry3::identity();
    let r = rerank(&cands, &hand, DistanceKind::Translation);
    let (dmin, dmax) = (0.1, 0.3);
    for (j, c) in cands.iter().enumerate() {
        let d = c.world_from_grasp.translation.vector.norm();
        assert!((r.distances[j] - d).abs() < 1e-12);
        assert!((r.scores[j] - (dmax - d) / (dmax - dmin) * c.score).abs() < 1e-12);
    }
    assert_eq!(r.best, Some(2)); // 0.5 · 0.9 = 0.45 beats 1.0 · 0.2
    let empty = rerank(&[], &hand, DistanceKind::Translation);
    assert!(empty.scores.is_empty() && empty.best.is_none());
    let one = rerank(&cands[..1], &hand, DistanceKind::DualQuaternion);
    assert_eq!(one.scores, vec![0.5]);
    assert!(rerank_poses(&[hand], &[], &hand, DistanceKind::Translation).is_err());
}

#[test]
fn dual_quaternion_distance_properties() {
    let a = Isometry3::from_parts(
        Translation3::new(0.1, -0.2, 0.3),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
    );
    // Pure translation in a's frame: distance = |t|.
    let t = Isometry3::translation(0.03, 0.04, 0.0);
    assert!((dual_quaternion_distance(&a, &(a * t)) - 0.05).abs() < 1e-12);
    // Pure rotation about a's origin: distance = angle.
    let r = Isometry3::rotation(Vector3::new(0.0, 0.7, 0.0));
    assert!((dual_quaternion_distance(&a, &(a * r)) - 0.7).abs() < 1e-12);
    // Rotation near pi stays finite and equals the angle.
    let r = Isometry3::rotation(Vector3::new(3.1, 0.0, 0.0));
    assert!((dual_quaternion_distance(&a, &(a * r)) - 3.1).abs() < 1e-9);
    // Symmetric, zero on identity, and independent of the common left frame.
    let b = a * Isometry3::from_parts(
        Translation3::new(0.05, 0.0, -0.02),
        UnitQuaternion::from_euler_angles(0.4, 0.1, 0.0),
    );
    let dab = dual_quaternion_distance(&a, &b);
    assert!((dab - dual_quaternion_distance(&b, &a)).abs() < 1e-12);
    assert!(dual_quaternion_distance(&a, &a) < 1e-12);
    let g =
        Isometry3::rotation(Vector3::new(0.2, 0.5, -0.3)) * Isometry3::translation(1.0, 2.0, 3.0);
    assert!((dual_quaternion_distance(&(g * a), &(g * b)) - dab).abs() < 1e-9);
    assert!(dab > 0.0);
}

#[test]
fn rerank_with_cost_lowers_costly_grasps() {
    let cands = vec![
        candidate_at(0.1, 0.8),
        candidate_at(0.1, 0.8),
        candidate_at(0.1, 0.8),
    ];
    let hand = Isometry3::identity();
    let r = rerank_with_cost(
        &cands,
        &hand,
        DistanceKind::Translation,
        &[5.0, 1.0, f64::INFINITY],
        1.0,
    )
    .unwrap();
    // H normalised: 1, 0, worst (1): R'' = 0.8/2, 0.8, 0.8/2.
    assert!((r.scores[0] - 0.4).abs() < 1e-12);
    assert!((r.scores[1] - 0.8).abs() < 1e-12);
    assert!((r.scores[2] - 0.4).abs() < 1e-12);
    assert_eq!(r.best, Some(1));
    let zero = rerank_with_cost(
        &cands,
        &hand,
        DistanceKind::Translation,
        &[5.0, 1.0, 2.0],
        0.0,
    )
    .unwrap();
    assert_eq!(
        zero.scores,
        rerank(&cands, &hand, DistanceKind::Translation).scores
    );
    assert!(rerank_with_cost(&cands, &hand, DistanceKind::Translation, &[1.0], 1.0).is_err());
    assert!(rerank_with_cost(
        &cands,
        &hand,
        DistanceKind::Translation,
        &[1.0, f64::NAN, 0.0],
        1.0
    )
    .is_err());
    assert!(rerank_with_cost(
        &cands,
        &hand,
        DistanceKind::Translation,
        &[1.0, 1.0, 0.0],
        -1.0
    )
    .is_err());
}

/// Two bars of one object (id 1) on a table at z = 0: a vertical bar along y and a horizontal
/// bar along x joined to its side, 4 cm thick.
/// Centre and half extents of a box.
type BoxSpec = (Vector3<f64>, Vector3<f64>);

fn h_object() -> (Vec<SceneShape>, [BoxSpec; 2]) {
    let vertical = (Vector3::new(0.0, 0.0, 0.02), Vector3::new(0.02, 0.12, 0.02));
    let horizontal = (Vector3::new(0.1, 0.0, 0.02), Vector3::new(0.08, 0.02, 0.02));
    let shapes = [vertical, horizontal]
        .iter()
        .map(|(c, h)| SceneShape {
            object_id: Some(1),
            world_from_shape: Isometry3::translation(c.x, c.y, c.z),
            shape: SharedShape::cuboid(h.x, h.y, h.z),
        })
        .collect();
    (shapes, [vertical, horizontal])
}

fn ring_cameras(center: Point3<f64>, radius: f64, height: f64, n: usize) -> Vec<DepthCamera> {
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
            let eye = center + Vector3::new(radius * a.cos(), radius * a.sin(), height);
            let pose = camera::look_at(&eye, &center, &Vector3::z()).unwrap();
            DepthCamera::new(Intrinsics::from_fov(320, 240, 1.0), pose)
        })
        .collect()
}

#[test]
fn h_shaped_object_has_grasps_on_both_bars() {
    let (shapes, bars) = h_object();
    let cams = ring_cameras(Point3::new(0.05, 0.0, 0.02), 0.45, 0.45, 4);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let cloud = camera::capture_views(&cams, &shapes, Some(0.0), Some(0.008), &mut rng).unwrap();
    assert!(cloud.len() > 200);
    assert!(cloud.labels.iter().all(|&l| l == Label::Object(1)));
    let set = generate(
        &cloud,
        &ParallelGripper::franka_hand(),
        &LocomoParams::default(),
        Some(0.0),
    )
    .unwrap();
    let inside = |c: &GraspCandidate, (ctr, h): (Vector3<f64>, Vector3<f64>)| {
        let t = c.world_from_grasp.translation.vector - ctr;
        (0..3).all(|a| t[a].abs() <= h[a] + 1e-6)
    };
    let on_vertical = set.candidates.iter().filter(|c| inside(c, bars[0])).count();
    let on_horizontal = set
        .candidates
        .iter()
        .filter(|c| inside(c, bars[1]) && !inside(c, bars[0]))
        .count();
    assert!(
        on_vertical > 0 && on_horizontal > 0,
        "{on_vertical} / {on_horizontal}"
    );
    assert!(set.candidates.iter().all(|c| c.object == Some(1)));
}

#[test]
fn results_are_deterministic_for_a_seed() {
    let (shapes, _) = h_object();
    let mut cams = ring_cameras(Point3::new(0.05, 0.0, 0.02), 0.45, 0.45, 3);
    for c in &mut cams {
        c.noise_sigma_m = 0.001;
    }
    let run = |seed: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cloud =
            camera::capture_views(&cams, &shapes, Some(0.0), Some(0.008), &mut rng).unwrap();
        let set = generate(
            &cloud,
            &ParallelGripper::franka_hand(),
            &LocomoParams::default(),
            Some(0.0),
        )
        .unwrap();
        (cloud, set)
    };
    let (c1, s1) = run(11);
    let (c2, s2) = run(11);
    let (c3, _) = run(12);
    assert_eq!(c1, c2);
    assert_eq!(s1, s2);
    assert!(!s1.candidates.is_empty());
    assert_ne!(c1, c3);
}

/// The hypotheses of the reference pipeline, composed from the reference functions in the
/// order the code once ran them: all-pairs search, the brute-force collision check, the
/// per-point metric and eq. (11) `R = k · C_i^{w_0} · C_j^{w_1}` on each free rotation, sorted
/// by score descending, then `(i, j, k)`. Returns `(i, j, k, score bits, [C_i, C_j] bits)`.
///
/// The contact candidates are every point, or one per voxel of `params.candidate_voxel_m`
/// (`voxel_representatives`), the object points only with `params.objects_only`; the metric is
/// every point's.
fn reference_hypotheses(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
) -> Vec<(usize, usize, usize, u64, [u64; 2])> {
    let metric = locomo::metric(cloud, params).unwrap();
    let mut candidates: Vec<usize> = match params.candidate_voxel_m {
        Some(v) => locomo::voxel_representatives(cloud, v),
        None => (0..cloud.len()).collect(),
    };
    if params.objects_only {
        candidates.retain(|&i| matches!(cloud.labels[i], Label::Object(_)));
    }
    let pairs = contact_pairs_brute_force(
        cloud,
        &candidates,
        gripper.min_opening_m,
        gripper.max_opening_m,
        locomo::cone_cos(params.friction_coefficient),
    );
    let free = locomo::free_rotations_brute_force(cloud, gripper, params, table_z, &pairs).unwrap();
    let mut out = Vec::new();
    for (&(i, j), &mask) in pairs.iter().zip(&free) {
        for k in 0..params.rotations {
            if mask & (1 << k) != 0 {
                let c = [metric[i], metric[j]];
                let score = params.score_scale
                    * c[0].max(0.0).powf(params.weights[0])
                    * c[1].max(0.0).powf(params.weights[1]);
                out.push((i, j, k, score, c));
            }
        }
    }
    out.sort_by(|a, b| {
        b.3.total_cmp(&a.3)
            .then(a.0.cmp(&b.0))
            .then(a.1.cmp(&b.1))
            .then(a.2.cmp(&b.2))
    });
    out.into_iter()
        .map(|(i, j, k, s, c)| (i, j, k, s.to_bits(), [c[0].to_bits(), c[1].to_bits()]))
        .collect()
}

#[test]
fn raw_candidates_equal_the_reference_pipeline_at_any_thread_count() {
    let gripper = ParallelGripper::franka_hand();
    let mut clouds = vec![(table_box_cloud(), Some(0.0))];
    for seed in 0..4 {
        // Random points and normals (mostly the opening-sphere and cone branches of the pair
        // search, every rotation's collision test), with and without a table.
        clouds.push((random_cloud(250, 100 + seed), None));
        clouds.push((random_cloud(250, 200 + seed), Some(-0.03)));
    }
    // Object, table and obstacle points mixed, for the object-only candidates.
    let mut mixed = random_cloud(250, 300);
    for (k, l) in mixed.labels.iter_mut().enumerate() {
        *l = match k % 3 {
            0 => Label::Table,
            1 => Label::Obstacle,
            _ => Label::Object(0),
        };
    }
    clouds.push((mixed, None));
    let params = [
        LocomoParams::default(),
        LocomoParams {
            rotations: 7,
            weights: [0.3, 0.7],
            score_scale: 2.0,
            friction_coefficient: 2.0,
            ..LocomoParams::default()
        },
        // Contact candidates a subset of the points (the metric then computed at them only).
        LocomoParams {
            candidate_voxel_m: Some(0.012),
            ..LocomoParams::default()
        },
        LocomoParams {
            candidate_voxel_m: Some(0.01),
            objects_only: true,
            weights: [0.3, 0.7],
            ..LocomoParams::default()
        },
    ];
    for (n, (cloud, table_z)) in clouds.iter().enumerate() {
        for p in &params {
            let want = reference_hypotheses(cloud, &gripper, p, *table_z);
            assert!(!want.is_empty(), "cloud {n}: no hypotheses to compare");
            for threads in [1, 2, 5] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let raw = pool.install(|| generate_raw(cloud, &gripper, p, *table_z).unwrap());
                let got: Vec<_> = raw
                    .iter()
                    .map(|c| {
                        (
                            c.point_indices[0],
                            c.point_indices[1],
                            c.rotation_index,
                            c.score.to_bits(),
                            [c.locomo[0].to_bits(), c.locomo[1].to_bits()],
                        )
                    })
                    .collect();
                assert_eq!(got, want, "cloud {n}, {threads} threads");
                let set = pool.install(|| generate(cloud, &gripper, p, *table_z).unwrap());
                assert_eq!(set.raw_count, want.len());
            }
        }
    }
}
