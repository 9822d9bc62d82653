//! Panda kinematics and dynamics on one core. Targets (issue 2): FK + TCP Jacobian ≤ 150 ns,
//! RNEA ≤ 400 ns, CRBA ≤ 400 ns. `baseline/sin_cos_7` (seven sin_cos calls, the floor of any
//! FK) is measured in the same run so figures can be read as ratios.
//!
//! The `shared/*` benchmarks (issue 13) cycle through the 1,000 states of
//! `support/states.rs`, one call per state, the same states and the same work as the C++
//! Pinocchio benchmark (`bench/pinocchio/`); `scripts/bench-report` puts them side by side.

#[allow(dead_code)]
#[path = "support/states.rs"]
mod states;

use criterion::{criterion_group, criterion_main, Criterion};
use graspcue_model::panda::{
    aba, crba, fk, forward_dynamics, frame_jacobian, frame_jacobian_into, ik, reference, rnea,
    Data, FrameId, IkOptions, JointVector, Model,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let q = JointVector::from_column_slice(&[0.1, -0.6, 0.2, -2.1, 0.15, 1.7, 0.6]);
    let qd = JointVector::from_column_slice(&[0.3, -0.2, 0.1, 0.4, -0.5, 0.2, 0.6]);
    let qdd = JointVector::from_column_slice(&[1.0, -0.5, 0.2, 0.7, -1.2, 0.3, 2.0]);

    c.bench_function("baseline/sin_cos_7", |b| {
        b.iter(|| {
            let q = black_box(&q);
            let mut acc = 0.0;
            for i in 0..7 {
                let (s, c) = q[i].sin_cos();
                acc += s * c;
            }
            acc
        })
    });
    c.bench_function("fk/all_frames", |b| {
        b.iter(|| {
            fk(&model, &mut data, black_box(&q));
            data.world_from_frame[9].translation.x
        })
    });
    c.bench_function("fk+jacobian/tcp", |b| {
        let mut jac = graspcue_model::panda::Jacobian::zeros();
        b.iter(|| {
            fk(&model, &mut data, black_box(&q));
            frame_jacobian_into(&data, FrameId::Tcp, &mut jac);
            black_box(&jac);
        })
    });
    c.bench_function("fk+jacobian/tcp_by_value", |b| {
        b.iter(|| {
            fk(&model, &mut data, black_box(&q));
            frame_jacobian(&data, FrameId::Tcp)
        })
    });
    c.bench_function("dynamics/rnea", |b| {
        b.iter(|| {
            rnea(
                &model,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
            )
        })
    });
    c.bench_function("dynamics/crba", |b| {
        b.iter(|| crba(&model, &mut data, black_box(&q)))
    });

    fk(&model, &mut data, &q);
    let start = data.world_from(FrameId::Tcp).to_isometry();
    let target = Isometry3::from_parts(
        Translation3::new(0.005, -0.004, 0.003),
        UnitQuaternion::from_euler_angles(0.01, -0.02, 0.015),
    ) * start;
    let options = IkOptions {
        restarts: 0,
        ..IkOptions::default()
    };
    c.bench_function("ik/warm_start_5mm", |b| {
        b.iter(|| {
            ik(
                &model,
                &mut data,
                black_box(&target),
                black_box(&q),
                &options,
            )
        })
    });
}

/// `f` on state `k`, `k` cycling through the shared states: one call per iteration.
fn cycle<T>(
    c: &mut Criterion,
    name: &str,
    states: &[states::State],
    mut f: impl FnMut(&states::State) -> T,
) {
    c.bench_function(name, |b| {
        let mut k = 0;
        b.iter(|| {
            let s = &states[k];
            k = if k + 1 == states.len() { 0 } else { k + 1 };
            f(black_box(s))
        })
    });
}

fn shared(c: &mut Criterion) {
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    let states = states::states();
    let v = |a: &[f64; 7]| JointVector::from_column_slice(a);
    let mut jac = graspcue_model::panda::Jacobian::zeros();
    cycle(c, "shared/fk+jacobian_tcp", &states, |s| {
        fk(&model, &mut data, &v(&s.q));
        frame_jacobian_into(&data, FrameId::Tcp, &mut jac);
        black_box(&jac);
        data.world_from_frame[9].translation.x
    });
    cycle(c, "shared/fk+jacobian_tcp_reference", &states, |s| {
        reference::fk(&model, &mut data, &v(&s.q));
        frame_jacobian_into(&data, FrameId::Tcp, &mut jac);
        black_box(&jac);
        data.world_from_frame[9].translation.x
    });
    cycle(c, "shared/fk", &states, |s| {
        fk(&model, &mut data, &v(&s.q));
        data.world_from_frame[9].translation.x
    });
    cycle(c, "shared/rnea", &states, |s| {
        rnea(&model, &mut data, &v(&s.q), &v(&s.qd), &v(&s.qdd))
    });
    cycle(c, "shared/rnea_reference", &states, |s| {
        reference::rnea(&model, &v(&s.q), &v(&s.qd), &v(&s.qdd))
    });
    cycle(c, "shared/crba", &states, |s| {
        crba(&model, &mut data, &v(&s.q))
    });
    cycle(c, "shared/crba_reference", &states, |s| {
        reference::crba(&model, &v(&s.q))
    });
    cycle(c, "shared/forward_dynamics", &states, |s| {
        forward_dynamics(&model, &mut data, &v(&s.q), &v(&s.qd), &v(&s.tau), None)
    });
    cycle(c, "shared/forward_dynamics_reference", &states, |s| {
        reference::forward_dynamics(&model, &v(&s.q), &v(&s.qd), &v(&s.tau), None)
    });
    cycle(c, "shared/aba", &states, |s| {
        aba(&model, &mut data, &v(&s.q), &v(&s.qd), &v(&s.tau))
    });
}

criterion_group!(benches, bench, shared);
criterion_main!(benches);
