//! Golden logs: a log recorded by an earlier build must verify today, and recording it again
//! must give the same canonical dump (any change of behaviour is a reviewable difference).

mod common;
use common::*;
use std::path::PathBuf;

fn golden(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/golden")
        .join(name)
        .display()
        .to_string()
}

/// Compare two canonical dumps line by line, naming the first difference.
fn same_dump(want: &str, got: &str) {
    for (i, (w, g)) in want.lines().zip(got.lines()).enumerate() {
        if w != g {
            let at = w
                .chars()
                .zip(g.chars())
                .position(|(a, b)| a != b)
                .unwrap_or(0);
            let around =
                |s: &str| -> String { s.chars().skip(at.saturating_sub(80)).take(160).collect() };
            panic!(
                "dump line {} differs from the golden log at column {at}:\n golden: ...{}\n   now:  ...{}\n(see datasets/golden/README.md to regenerate after an intended change)",
                i + 1,
                around(w),
                around(g)
            );
        }
    }
    assert_eq!(want.lines().count(), got.lines().count());
}

/// `graspcue dump`, which must succeed (exit 0: the file is intact) and print something.
fn dump(path: &str) -> String {
    let (code, out, err) = graspcue(&["dump", path]);
    assert_eq!(code, 0, "dump {path}: {err}");
    assert!(out.lines().count() > 10, "dump {path} is nearly empty");
    out
}

fn fresh(name: &str) -> String {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("golden");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name).display().to_string()
}

#[test]
fn golden_grasp_log_verifies_and_replays_identically() {
    let path = golden("task2-grasps.mcap");
    let (code, out, err) = graspcue(&["verify", &path]);
    assert_eq!(code, 0, "the golden log no longer verifies:\n{out}{err}");
    let fresh = fresh("task2-grasps.mcap");
    let (code, _, err) = graspcue(&[
        "grasps",
        "--scenario",
        &scenario_path("task2.toml"),
        "--seed",
        "1",
        "--out",
        &fresh,
    ]);
    assert_eq!(code, 0, "{err}");
    // The run metadata carries nothing time-dependent, so the dumps match line for line.
    same_dump(&dump(&path), &dump(&fresh));
}

/// A golden trial: it verifies, and recording it again gives the same dump and report.
fn golden_trial(file: &str, scenario: &str, policy: &str, seed: &str) -> String {
    let path = golden(file);
    let (code, out, err) = graspcue(&["verify", &path]);
    assert_eq!(code, 0, "the golden trial no longer verifies:\n{out}{err}");
    let again = fresh(file);
    let (code, report, err) = graspcue(&[
        "record",
        "--scenario",
        &scenario_path(scenario),
        "--policy",
        policy,
        "--seed",
        seed,
        "--out",
        &again,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    same_dump(&dump(&path), &dump(&again));
    let mut v: serde_json::Value = serde_json::from_str(&report).unwrap();
    // What the recorder reported equals what analysis reads back from the log's events.
    let read = graspcue_analyze::trial_data::TrialData::read(std::path::Path::new(&path)).unwrap();
    assert!(read.is_trial(), "{path}: not read as a trial log");
    assert_eq!(read.outcome(), Some(v["outcome"].as_str().unwrap()));
    assert_eq!(read.policy, policy);
    assert_eq!(read.seed.to_string(), seed);
    assert_eq!(read.retargets() as u64, v["retargets"].as_u64().unwrap());
    match (
        read.grasp().map(|(t, _)| t),
        v["time_to_grasp_secs"].as_f64(),
    ) {
        (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{a} vs {b}"),
        (a, b) => assert_eq!(a, b),
    }
    assert_eq!(read.collision().is_some(), !v["collision"].is_null());
    // The report without the log's path (which differs).
    v["log"] = serde_json::Value::Null;
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn golden_task1_hg2_trial_replays_identically() {
    let report = golden_trial("task1-p7-seed18.mcap", "task1.toml", "P7", "18");
    insta::assert_snapshot!("golden_task1_p7_seed18_report", report);
}

#[test]
fn golden_task2_no_cue_trial_replays_identically() {
    let report = golden_trial("task2-p1-seed2.mcap", "task2.toml", "P1", "2");
    insta::assert_snapshot!("golden_task2_p1_seed2_report", report);
}

#[test]
fn golden_task2_hg1_trial_replays_identically() {
    let report = golden_trial("task2-p2-seed6.mcap", "task2.toml", "P2", "6");
    insta::assert_snapshot!("golden_task2_p2_seed6_report", report);
}
