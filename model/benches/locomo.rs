//! LoCoMo benchmarks: grasp generation on a 5,000-point single box and on a 4-object clutter,
//! the pair search with the k-d tree against the reference all-pairs loop, and the collision
//! check of the box's hypotheses against the brute-force reference.
//!
//! `cargo bench -p graspcue-model --bench locomo`

use criterion::{criterion_group, criterion_main, Criterion};
use graspcue_model::locomo::{
    self, contact_pairs, contact_pairs_brute_force, free_rotations, free_rotations_brute_force,
    generate, voxel_representatives, Label, LocomoParams, ParallelGripper, PointCloud,
};
use nalgebra::{Point3, Vector3};
use std::hint::black_box;

/// Points on the faces of an axis-aligned box, spacing about `s`, outward normals.
fn box_cloud(c: Vector3<f64>, h: Vector3<f64>, s: f64, id: usize, cloud: &mut PointCloud) {
    cloud.push_box_faces(c, h, s, Label::Object(id));
}

/// An upright cylinder (axis z) of radius `r`, height `2·hz`, centred at `c`, spacing about `s`.
fn cylinder_cloud(c: Vector3<f64>, r: f64, hz: f64, s: f64, id: usize, cloud: &mut PointCloud) {
    let n_around = ((std::f64::consts::TAU * r / s).round() as usize).max(3);
    let n_up = ((2.0 * hz / s).round() as usize).max(1);
    for i in 0..n_around {
        let a = std::f64::consts::TAU * (i as f64 + 0.5) / n_around as f64;
        let n = Vector3::new(a.cos(), a.sin(), 0.0);
        for k in 0..n_up {
            let z = -hz + (k as f64 + 0.5) * 2.0 * hz / n_up as f64;
            cloud.push(
                Point3::from(c + n * r + Vector3::z() * z),
                n,
                Label::Object(id),
            );
        }
    }
    let rings = ((r / s).round() as usize).max(1);
    for sign in [-1.0, 1.0] {
        for ring in 0..rings {
            let rr = (ring as f64 + 0.5) * r / rings as f64;
            let m = ((std::f64::consts::TAU * rr / s).round() as usize).max(1);
            for i in 0..m {
                let a = std::f64::consts::TAU * (i as f64 + 0.5) / m as f64;
                let p = c + Vector3::new(rr * a.cos(), rr * a.sin(), sign * hz);
                cloud.push(Point3::from(p), Vector3::z() * sign, Label::Object(id));
            }
        }
    }
}

/// A 0.06 × 0.2 × 0.05 box with about 5,000 surface points (spacing ≈ 3.2 mm).
fn single_box() -> PointCloud {
    let h = Vector3::new(0.03, 0.1, 0.025);
    let area: f64 = 8.0 * (h.x * h.y + h.y * h.z + h.x * h.z);
    let s = (area / 5000.0).sqrt();
    let mut cloud = PointCloud::new();
    box_cloud(Vector3::new(0.0, 0.0, h.z), h, s, 0, &mut cloud);
    cloud
}

/// Four objects on a table at z = 0, at the method's 8 mm resolution.
fn clutter(s: f64) -> PointCloud {
    let mut cloud = PointCloud::new();
    box_cloud(
        Vector3::new(0.0, 0.0, 0.025),
        Vector3::new(0.03, 0.1, 0.025),
        s,
        0,
        &mut cloud,
    );
    box_cloud(
        Vector3::new(0.15, 0.05, 0.05),
        Vector3::new(0.025, 0.025, 0.05),
        s,
        1,
        &mut cloud,
    );
    cylinder_cloud(Vector3::new(0.05, 0.2, 0.06), 0.03, 0.06, s, 2, &mut cloud);
    box_cloud(
        Vector3::new(-0.15, 0.1, 0.015),
        Vector3::new(0.035, 0.035, 0.015),
        s,
        3,
        &mut cloud,
    );
    cloud
}

fn bench_generate(c: &mut Criterion) {
    let gripper = ParallelGripper::franka_hand();
    let params = LocomoParams::default();
    let single = single_box();
    let method_res = LocomoParams {
        candidate_voxel_m: Some(0.008),
        ..LocomoParams::default()
    };
    let clutter8 = clutter(0.008);
    let clutter4 = clutter(0.004);
    eprintln!(
        "single box: {} points; clutter: {} points (8 mm), {} points (4 mm)",
        single.len(),
        clutter8.len(),
        clutter4.len()
    );
    let mut g = c.benchmark_group("locomo_generate");
    g.sample_size(10);
    g.bench_function("box_5000_all_points", |b| {
        b.iter(|| generate(black_box(&single), &gripper, &params, Some(0.0)).unwrap())
    });
    g.bench_function("box_5000_candidates_8mm", |b| {
        b.iter(|| generate(black_box(&single), &gripper, &method_res, Some(0.0)).unwrap())
    });
    g.bench_function("clutter4_8mm", |b| {
        b.iter(|| generate(black_box(&clutter8), &gripper, &params, Some(0.0)).unwrap())
    });
    g.bench_function("clutter4_4mm_candidates_8mm", |b| {
        b.iter(|| generate(black_box(&clutter4), &gripper, &method_res, Some(0.0)).unwrap())
    });
    g.finish();
}

fn bench_stages(c: &mut Criterion) {
    let single = single_box();
    let params = LocomoParams::default();
    let all: Vec<usize> = (0..single.len()).collect();
    let cos = locomo::cone_cos(1.0);
    let mut g = c.benchmark_group("locomo_stages");
    g.sample_size(10);
    g.bench_function("metric_5000", |b| {
        b.iter(|| locomo::metric(black_box(&single), &params).unwrap())
    });
    g.bench_function("pairs_kdtree_5000", |b| {
        b.iter(|| contact_pairs(black_box(&single), &all, 0.002, 0.08, cos))
    });
    g.bench_function("pairs_all_pairs_5000", |b| {
        b.iter(|| contact_pairs_brute_force(black_box(&single), &all, 0.002, 0.08, cos))
    });
    // The collision check of every (pair, rotation) hypothesis of the box with one contact
    // candidate per 8 mm voxel (what `box_5000_candidates_8mm` runs), and the brute-force
    // reference (every point, box and rotation) on every 100th pair.
    let gripper = ParallelGripper::franka_hand();
    let reps = voxel_representatives(&single, 0.008);
    let pairs = contact_pairs(&single, &reps, 0.002, 0.08, cos);
    let sample: Vec<(usize, usize)> = pairs.iter().step_by(100).copied().collect();
    eprintln!(
        "collision: {} pairs, brute force on {}",
        pairs.len(),
        sample.len()
    );
    g.bench_function("collision_all_pairs_8mm", |b| {
        b.iter(|| free_rotations(black_box(&single), &gripper, &params, Some(0.0), &pairs).unwrap())
    });
    g.bench_function("collision_1pct_pairs_8mm", |b| {
        b.iter(|| {
            free_rotations(black_box(&single), &gripper, &params, Some(0.0), &sample).unwrap()
        })
    });
    g.bench_function("collision_brute_force_1pct_pairs_8mm", |b| {
        b.iter(|| {
            free_rotations_brute_force(black_box(&single), &gripper, &params, Some(0.0), &sample)
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_generate, bench_stages);
criterion_main!(benches);
