//! The grasp plan of Task II (`graspcue grasps --scenario datasets/scenarios/task2.toml`,
//! `plan_grasps`): the cameras, the LoCoMo pool, every candidate on the task object evaluated
//! over several IK starts, the classes and the re-ranking. Target (issue 22): at most 0.2 s.
//!
//! `plan/task2` runs on rayon's global pool (every core); `plan/task2_one_thread` is the same
//! plan in a one-thread pool, measured in the same run as the baseline of the ratio (the plan is
//! the same, bit for bit, at any thread count). `plan/task2_locomo` is LoCoMo's share: the
//! pool generated from the plan's cloud.
//!
//! `cargo bench --workspace --bench plan`

use criterion::{criterion_group, criterion_main, Criterion};
use graspcue_model::locomo::{generate, ParallelGripper};
use graspcue_record::grasps::plan_grasps;
use graspcue_scenario::Scenario;
use std::hint::black_box;
use std::path::Path;

const SCENARIO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../datasets/scenarios/task2.toml"
);

fn bench_plan(c: &mut Criterion) {
    let scenario = Scenario::load(Path::new(SCENARIO)).unwrap();
    let plan = || plan_grasps(black_box(&scenario), scenario.seed).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let cloud = plan().cloud;
    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    g.bench_function("task2", |b| b.iter(plan));
    g.bench_function("task2_one_thread", |b| b.iter(|| one.install(plan)));
    g.bench_function("task2_locomo", |b| {
        b.iter(|| {
            generate(
                black_box(&cloud),
                &ParallelGripper::franka_hand(),
                &scenario.locomo,
                Some(scenario.scene.table.height_m),
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_plan);
criterion_main!(benches);
