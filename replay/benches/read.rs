//! Reading and verifying a trial log, against the Python `mcap` + `mcap-ros2-support` reader
//! on the same file (issue 22, item 5: decode + FK at least 30 times faster than Python's
//! decoding; verify at least 20x the log's simulated time). The file is the golden Task II P2
//! trial (32,289 messages). Measured here:
//! - `decode_all`: scan, stream every message in log-time order and decode it by its schema
//!   (what `mcap_ros2.reader.read_ros2_messages` does: every message, decoded);
//! - `decode_fk`: the same, and the model's forward kinematics (`panda::fk`, every frame) of the
//!   positions of every joint state message (`/slave/joint_states` and
//!   `/master/joint_states`, as verify's `/tf` check takes them: the first 7 positions);
//! - `verify/task2-p1-seed2`, `verify/task2-p2-seed6`: `graspcue verify` of the golden P1 and P2
//!   trials in-process (decode, FK of every `/tf`, every cue and cost recomputed).
//!
//! - `write/*/task1-p7-seed18`: the log writer alone on every message of the golden Task I P7
//!   trial (24,197 messages, 9.49 s simulated; read into memory once, outside the timing),
//!   written inline (no writer thread) with the recorder's zstd level 1 and, for comparison, lz4
//!   and no compression: the work the recorder's writer thread does for such a trial, the floor
//!   under a trial loop with full logging whatever the loop's own cost.
//!
//! The Python figure and `graspcue verify`'s wall time come from `scripts/bench-report`, run in
//! the same sitting.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use graspcue_log::mcap_read::{write_contents, LogReader};
use graspcue_log::mcap_write::{Compression, WriterOptions};
use graspcue_log::msgs::Decoded;
use graspcue_model::panda::{fk, Data, JointVector, Model};
use std::path::PathBuf;

fn golden(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../datasets/golden")
        .join(name)
}

fn bench(c: &mut Criterion) {
    let p2 = golden("task2-p2-seed6.mcap");
    let p1 = golden("task2-p1-seed2.mcap");
    let n = LogReader::open(&p2).unwrap().index().message_count;
    let mut g = c.benchmark_group("read");
    g.throughput(Throughput::Elements(n));
    g.bench_function("decode_all/task2-p2-seed6", |b| {
        b.iter(|| {
            let mut r = LogReader::open(&p2).unwrap();
            let index = r.index().clone();
            let mut s = r.messages();
            let mut k = 0u64;
            while let Some(m) = s.next_message() {
                let m = m.unwrap();
                let d = index.decode(&m).unwrap();
                std::hint::black_box(&d);
                k += 1;
            }
            assert_eq!(k, n);
        })
    });
    let model = Model::panda_with_hand();
    let mut data = Data::new(&model);
    g.bench_function("decode_fk/task2-p2-seed6", |b| {
        b.iter(|| {
            let mut r = LogReader::open(&p2).unwrap();
            let index = r.index().clone();
            let mut s = r.messages();
            let (mut k, mut fks) = (0u64, 0u64);
            while let Some(m) = s.next_message() {
                let m = m.unwrap();
                let d = index.decode(&m).unwrap();
                if let Decoded::JointState(js) = &d {
                    if js.position.len() >= 7 {
                        let q = JointVector::from_column_slice(&js.position[..7]);
                        fk(&model, &mut data, &q);
                        std::hint::black_box(&data.world_from_frame);
                        fks += 1;
                    }
                }
                std::hint::black_box(&d);
                k += 1;
            }
            assert_eq!(k, n);
            assert!(fks > 0, "no joint states in {n} messages");
        })
    });
    g.finish();
    let p7 = golden("task1-p7-seed18.mcap");
    let contents = graspcue_log::mcap_read::read_file(&p7).unwrap();
    let out =
        std::env::temp_dir().join(format!("graspcue-bench-write-{}.mcap", std::process::id()));
    let mut g = c.benchmark_group("write");
    g.sample_size(20);
    g.throughput(Throughput::Elements(contents.messages.len() as u64));
    for (name, compression) in [
        ("zstd1", Compression::Zstd),
        ("lz4", Compression::Lz4),
        ("none", Compression::None),
    ] {
        let options = WriterOptions {
            background: false,
            ..WriterOptions::with_compression(compression)
        };
        g.bench_function(format!("{name}_inline/task1-p7-seed18"), |b| {
            b.iter(|| {
                let s = write_contents(&contents, &out, &options).unwrap();
                assert_eq!(s.message_count, contents.messages.len() as u64);
            })
        });
    }
    g.finish();
    let _ = std::fs::remove_file(&out);
    let mut g = c.benchmark_group("verify");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n));
    g.bench_function("task2-p2-seed6", |b| {
        b.iter(|| {
            let r = graspcue_replay::verify::verify_grasp_log(&p2).unwrap();
            assert!(r.passed());
        })
    });
    let n1 = LogReader::open(&p1).unwrap().index().message_count;
    g.throughput(Throughput::Elements(n1));
    g.bench_function("task2-p1-seed2", |b| {
        b.iter(|| {
            let r = graspcue_replay::verify::verify_grasp_log(&p1).unwrap();
            assert!(r.passed());
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
