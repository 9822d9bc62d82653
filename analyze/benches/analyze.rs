//! `graspcue analyze` on 100 trial logs: the golden trial logs (Task I P7, Task II P1 and P2,
//! 3.6–4.4 MB and 9–13 k ticks each) copied to 102 files, analysed into tables, figures and the
//! report. Target: a few seconds at most on two cores. Baseline in the same run: only reading
//! the same 102 logs (decompress + index every message, `read_file`), the floor any analysis
//! of these files pays.

use criterion::{criterion_group, criterion_main, Criterion};
use graspcue_analyze::report::{analyze, Options};
use rayon::prelude::*;
use std::path::PathBuf;

fn logs() -> (PathBuf, Vec<PathBuf>) {
    let golden = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../datasets/golden");
    let dir = std::env::temp_dir().join("graspcue-bench-analyze");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for i in 0..34 {
        for f in ["task1-p7-seed18", "task2-p1-seed2", "task2-p2-seed6"] {
            let to = dir.join(format!("{f}-copy{i:02}.mcap"));
            std::fs::copy(golden.join(format!("{f}.mcap")), &to).unwrap();
            files.push(to);
        }
    }
    (dir, files)
}

fn bench(c: &mut Criterion) {
    let (dir, files) = logs();
    let out = std::env::temp_dir().join("graspcue-bench-analyze-report");
    let mut g = c.benchmark_group("analyze");
    g.sample_size(10);
    g.bench_function("read_only_102_logs", |b| {
        b.iter(|| {
            let n: usize = files
                .par_iter()
                .map(|f| {
                    graspcue_log::mcap_read::read_file(f)
                        .unwrap()
                        .messages
                        .len()
                })
                .sum();
            assert!(n > 1_000_000);
        })
    });
    g.bench_function("analyze_102_logs", |b| {
        b.iter(|| {
            let a = analyze(std::slice::from_ref(&dir), &out, &Options::default()).unwrap();
            assert_eq!(a.trial_logs, 102);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
