//! The collision cost of seed 000 eqs. (1)–(2) and its gradient, for one grasp over a 50-sample
//! post-grasp path with the model's body points (16) and two box obstacles. Target: H +
//! gradient ≤ 50 µs (seed 000 needed 0.2 s per update; this is what lets HG-1 run at 1 kHz).
//! `path_ik/50` (re-solving the warm-started post-grasp IK for a new grasp) is measured in the
//! same run: HG-1 needs it whenever the grasp the hand would make changes.
//! `hg1/50_samples_tick` is one whole HG-1 update (the path continued by one tick's IK, then `H`
//! and its gradient) while the hand moves 0.1 mm between ticks, as it does at 1 kHz.

use criterion::{criterion_group, criterion_main, Criterion};
use graspcue_model::cost::{
    configuration_cost, configuration_cost_portable, path_cost, CostParams,
};
use graspcue_model::panda::{fk, Data, IkOptions, Jacobian, JointVector, Model};
use graspcue_model::scene::Polytope as Obstacle;

type CostFn = fn(&Model, &Data, &[Obstacle], f64, Option<&mut JointVector>, &mut [f64]) -> f64;
use graspcue_model::post_grasp::{continue_path, post_grasp_path, PathOptions};
use graspcue_model::scene::trajectory::{Trajectory, Waypoint};
use graspcue_model::scene::Polytope;
use graspcue_model::teleop::hg1::{hg1_cue, Hg1Memory, Hg1Params, Hg1Task};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let wp = |t: f64, x: f64, y: f64, z: f64| Waypoint {
        time_secs: t,
        world_from_com: Isometry3::translation(x, y, z),
    };
    let traj = Trajectory::new(vec![
        wp(0.0, 0.5, -0.25, 0.02),
        wp(1.0, 0.5, -0.25, 0.08),
        wp(2.45, 0.5, 0.15, 0.08),
    ])
    .unwrap();
    let samples = traj.sample(0.05).unwrap();
    assert_eq!(samples.len(), 50);
    let obstacles = vec![
        Polytope::from_box(
            &Isometry3::translation(0.5, 0.30, 0.15),
            &Vector3::new(0.15, 0.03, 0.15),
        )
        .unwrap(),
        Polytope::from_box(
            &Isometry3::translation(0.25, -0.35, 0.1),
            &Vector3::new(0.05, 0.05, 0.1),
        )
        .unwrap(),
    ];
    let grasp = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, std::f64::consts::FRAC_PI_2),
    );
    let path = post_grasp_path(
        &model,
        &mut data,
        &samples,
        &grasp,
        &Model::q_ready(),
        &PathOptions::default(),
    );
    assert!(path.reachable());
    let params = CostParams::default();
    c.bench_function("cost/H/50_samples", |b| {
        b.iter(|| {
            path_cost(
                &model,
                &mut data,
                black_box(&obstacles),
                &samples,
                black_box(&path.q),
                &params,
                false,
            )
            .total
        })
    });
    c.bench_function("cost/H+gradient/50_samples", |b| {
        b.iter(|| {
            path_cost(
                &model,
                &mut data,
                black_box(&obstacles),
                &samples,
                black_box(&path.q),
                &params,
                true,
            )
            .gradient_object
        })
    });
    // eq. (2) with its gradient at the path's 50 configurations: the dispatched build (AVX2 on
    // a CPU that has it) against the portable one, same inputs, same run.
    let fks: Vec<Data> = path
        .q
        .iter()
        .map(|q| {
            let mut d = Data::new(&model);
            fk(&model, &mut d, q);
            d
        })
        .collect();
    for (name, f) in [
        (
            "h+dh_dq/50_configurations/dispatched",
            configuration_cost as CostFn,
        ),
        (
            "h+dh_dq/50_configurations/portable",
            configuration_cost_portable as CostFn,
        ),
    ] {
        let mut nearest = vec![f64::INFINITY; obstacles.len()];
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut total = 0.0;
                for d in &fks {
                    let mut g = JointVector::zeros();
                    total += f(
                        &model,
                        d,
                        black_box(&obstacles),
                        params.delta_m,
                        Some(&mut g),
                        &mut nearest,
                    ) + g[0];
                }
                total
            })
        });
    }
    let shifted = Isometry3::from_parts(Translation3::new(0.002, -0.001, 0.0), grasp.rotation);
    let options = IkOptions {
        restarts: 0,
        ..IkOptions::default()
    };
    c.bench_function("path_ik/50_samples_warm", |b| {
        b.iter(|| {
            continue_path(
                &model,
                &mut data,
                &samples,
                black_box(&shifted),
                &path.q,
                &options,
            )
        })
    });
    let task = Hg1Task {
        world_from_object: samples[0].world_from_com,
        samples: samples.clone(),
        obstacles: obstacles.clone(),
        cost: params,
        contact: None,
    };
    let world_from_hand = samples[0].world_from_com * grasp;
    let mut memory = Hg1Memory {
        path_q: path.q.clone(),
        ..Hg1Memory::default()
    };
    let hg1 = Hg1Params::default();
    let mut tick = 0u64;
    c.bench_function("hg1/50_samples_tick", |b| {
        b.iter(|| {
            // The hand alternates between two poses 0.1 mm apart: one tick's motion each update.
            tick += 1;
            let dx = if tick % 2 == 0 { 0.0 } else { 1e-4 };
            let hand = Isometry3::translation(dx, 0.0, 0.0) * world_from_hand;
            hg1_cue(
                &model,
                &mut data,
                &hg1,
                &task,
                &mut memory,
                &path.q[0],
                &JointVector::zeros(),
                black_box(&hand),
                &Jacobian::zeros(),
            )
            .gradient_base
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
