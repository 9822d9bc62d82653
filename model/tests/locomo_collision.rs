//! The accelerated gripper-vs-cloud collision check ([`locomo::free_rotations`]) against the
//! brute-force reference (every cloud point against every open gripper box at every rotation,
//! [`locomo::free_rotations_brute_force`]): random hypotheses on random and box clouds, points
//! placed on the box faces, and every contact pair of the h-shaped object seen by cameras,
//! whose collision-free hypotheses must also be exactly those `generate_raw` returns.

use std::collections::BTreeSet;

use graspcue_model::camera::{self, DepthCamera, Intrinsics, SceneShape};
use graspcue_model::locomo::{
    self, contact_pairs, feature_frame, free_rotations, free_rotations_brute_force, generate_raw,
    Label, LocomoParams, ParallelGripper, PointCloud,
};
use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::shape::SharedShape;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_cloud(n: usize, seed: u64) -> PointCloud {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cloud = PointCloud::new();
    for _ in 0..n {
        let p = Point3::new(
            rng.random_range(-0.08..0.08),
            rng.random_range(-0.08..0.08),
            rng.random_range(0.0..0.1),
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

/// Points on the faces of an axis-aligned box, spacing about `s`.
fn box_cloud(c: Vector3<f64>, h: Vector3<f64>, s: f64) -> PointCloud {
    let mut cloud = PointCloud::new();
    cloud.push_box_faces(c, h, s, Label::Object(1));
    cloud
}

fn random_pairs(n_points: usize, n: usize, seed: u64) -> Vec<(usize, usize)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pairs: Vec<(usize, usize)> = (0..n)
        .map(|_| (rng.random_range(0..n_points), rng.random_range(0..n_points)))
        .collect();
    // Runs sharing the first contact, as generate produces them (exercises the witnesses).
    pairs.sort_unstable();
    pairs
}

/// Compares the two checks and returns (free, total) rotation counts.
fn compare(
    cloud: &PointCloud,
    gripper: &ParallelGripper,
    params: &LocomoParams,
    table_z: Option<f64>,
    pairs: &[(usize, usize)],
) -> (u32, u32) {
    let fast = free_rotations(cloud, gripper, params, table_z, pairs).unwrap();
    let slow = free_rotations_brute_force(cloud, gripper, params, table_z, pairs).unwrap();
    assert_eq!(fast.len(), pairs.len());
    for (p, (a, b)) in pairs.iter().zip(fast.iter().zip(&slow)) {
        assert_eq!(
            a, b,
            "pair {p:?}: fast {a:#b} vs brute force {b:#b} ({} rotations, table {table_z:?})",
            params.rotations
        );
    }
    let free = fast.iter().map(|m| m.count_ones()).sum();
    (free, (pairs.len() * params.rotations) as u32)
}

#[test]
fn collision_check_equals_brute_force_on_random_hypotheses() {
    let franka = ParallelGripper::franka_hand();
    let schunk = ParallelGripper::schunk_pg70();
    let on_table = box_cloud(
        Vector3::new(0.0, 0.0, 0.025),
        Vector3::new(0.03, 0.1, 0.025),
        0.006,
    );
    let cases: Vec<(PointCloud, &ParallelGripper, usize, Option<f64>, u64)> = vec![
        (random_cloud(150, 1), &franka, 10, Some(0.0), 11),
        (random_cloud(60, 2), &franka, 10, None, 12),
        (random_cloud(300, 3), &schunk, 7, Some(-0.02), 13),
        (random_cloud(40, 4), &franka, 64, Some(0.01), 14),
        (random_cloud(100, 5), &schunk, 1, None, 15),
        (on_table.clone(), &franka, 10, Some(0.0), 16),
        (on_table, &schunk, 13, None, 17),
    ];
    for (cloud, gripper, rotations, table_z, seed) in cases {
        let params = LocomoParams {
            rotations,
            ..LocomoParams::default()
        };
        let pairs = random_pairs(cloud.len(), 300, seed);
        let (free, total) = compare(&cloud, gripper, &params, table_z, &pairs);
        // The cases are not trivial: some hypotheses free, some blocked.
        assert!(free > 0 && free < total, "{free} of {total} free");
    }
}

#[test]
fn collision_check_equals_brute_force_with_points_on_box_faces() {
    // Two contacts 2 cm apart, and points on the faces, edges and corners of the gripper boxes
    // at one rotation (within rounding of the boundary, so either side), each repeated nine
    // times so that the hierarchy has zero-size nodes right on the faces.
    let gripper = ParallelGripper::franka_hand();
    let params = LocomoParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut blocked = 0;
    for _ in 0..20 {
        let p0 = Point3::new(
            rng.random_range(-0.05..0.05),
            rng.random_range(-0.05..0.05),
            rng.random_range(0.0..0.1),
        );
        let u = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0f64),
        )
        .normalize();
        let n0 = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0f64),
        )
        .normalize();
        let p1 = p0 + u * 0.02;
        let (mid, f) = feature_frame(&p0, &n0, &p1).unwrap();
        let m = f.matrix();
        let (xf, yf, zf) = (m.column(0), m.column(1), m.column(2));
        let k = rng.random_range(0..params.rotations);
        let t = std::f64::consts::TAU * k as f64 / params.rotations as f64;
        let (c, s) = (t.cos(), t.sin());
        for b in gripper.open_boxes() {
            let h = b.half_extents();
            for sx in [-1.0, 0.0, 1.0] {
                for sy in [-1.0, 0.0, 1.0] {
                    for sz in [-1.0, 0.0, 1.0] {
                        if sx == 0.0 && sy == 0.0 && sz == 0.0 {
                            continue; // on the boundary only
                        }
                        let mut cloud = PointCloud::new();
                        cloud.push(p0, n0, Label::Object(0));
                        cloud.push(p1, -u, Label::Object(0));
                        // TCP point -> feature coordinates (a, b, e) -> world.
                        let (x, y, z) = (
                            b.center.x + sx * h.x,
                            b.center.y + sy * h.y,
                            b.center.z + sz * h.z,
                        );
                        let (a, bb, e) = (y, z * c - x * s, x * c + z * s);
                        let p = mid + xf * a + yf * bb + zf * e;
                        for _ in 0..9 {
                            cloud.push(p, Vector3::z(), Label::Object(0));
                        }
                        let pairs = [(0, 1)];
                        let (free, total) = compare(&cloud, &gripper, &params, None, &pairs);
                        blocked += total - free;
                    }
                }
            }
        }
    }
    // Rounding puts some boundary points inside.
    assert!(blocked > 0);
}

fn h_cloud() -> PointCloud {
    let vertical = (Vector3::new(0.0, 0.0, 0.02), Vector3::new(0.02, 0.12, 0.02));
    let horizontal = (Vector3::new(0.1, 0.0, 0.02), Vector3::new(0.08, 0.02, 0.02));
    let shapes: Vec<SceneShape> = [vertical, horizontal]
        .iter()
        .map(|(c, h)| SceneShape {
            object_id: Some(1),
            world_from_shape: Isometry3::translation(c.x, c.y, c.z),
            shape: SharedShape::cuboid(h.x, h.y, h.z),
        })
        .collect();
    let center = Point3::new(0.05, 0.0, 0.02);
    let cams: Vec<DepthCamera> = (0..4)
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / 4.0;
            let eye = center + Vector3::new(0.45 * a.cos(), 0.45 * a.sin(), 0.45);
            let pose = camera::look_at(&eye, &center, &Vector3::z()).unwrap();
            DepthCamera::new(Intrinsics::from_fov(320, 240, 1.0), pose)
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    camera::capture_views(&cams, &shapes, Some(0.0), Some(0.008), &mut rng).unwrap()
}

#[test]
fn collision_check_equals_brute_force_on_h_object() {
    let cloud = h_cloud();
    assert!(cloud.len() > 200);
    let gripper = ParallelGripper::franka_hand();
    let params = LocomoParams::default();
    let table_z = Some(0.0);
    let all: Vec<usize> = (0..cloud.len()).collect();
    let pairs = contact_pairs(
        &cloud,
        &all,
        gripper.min_opening_m,
        gripper.max_opening_m,
        locomo::cone_cos(params.friction_coefficient),
    );
    assert!(pairs.len() > 1000);
    let (free, total) = compare(&cloud, &gripper, &params, table_z, &pairs);
    assert!(free > 0 && free < total, "{free} of {total} free");
    // generate_raw keeps exactly the brute-force collision-free hypotheses.
    let masks = free_rotations_brute_force(&cloud, &gripper, &params, table_z, &pairs).unwrap();
    let expected: BTreeSet<(usize, usize, usize)> = pairs
        .iter()
        .zip(&masks)
        .flat_map(|(&(i, j), &m)| {
            (0..params.rotations)
                .filter(move |k| m & (1 << k) != 0)
                .map(move |k| (i, j, k))
        })
        .collect();
    let raw = generate_raw(&cloud, &gripper, &params, table_z).unwrap();
    let got: BTreeSet<(usize, usize, usize)> = raw
        .iter()
        .map(|c| (c.point_indices[0], c.point_indices[1], c.rotation_index))
        .collect();
    assert_eq!(got.len(), raw.len());
    assert_eq!(got, expected);
    // Random hypotheses on the same cloud, without and with the table.
    let random = random_pairs(cloud.len(), 400, 5);
    compare(&cloud, &gripper, &params, None, &random);
    compare(&cloud, &gripper, &params, table_z, &random);
}
