//! `graspcue verify` on trial logs, through the binary: the golden logs verify with their cues
//! recomputed; P8 and P9 trials recorded fresh verify, and a cue changed on one tick fails at
//! that tick; the text and JSON reports; a directory of logs. (Each check's behaviour on a
//! single changed value is `replay/tests/verify_trial.rs`; the grasp plan's, LoCoMo's pool
//! included, `replay/tests/verify_plan.rs`.)

mod common;
use common::*;
use graspcue_log::dump::format_time;
use graspcue_log::mcap_read::{read_file, write_contents};
use graspcue_log::mcap_write::WriterOptions;
use graspcue_log::msgs::{Cue, RosMessage};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("verify_trial");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn golden(name: &str) -> String {
    format!("datasets/golden/{name}")
}

/// Rewrite the first message of `topic` that `select` picks in a copy of `src`; returns its
/// log time.
fn tamper<M: RosMessage>(
    src: &str,
    dst: &Path,
    topic: &str,
    select: impl Fn(usize, &M) -> bool,
    change: impl Fn(&mut M),
) -> u64 {
    let mut contents = read_file(src).unwrap();
    let when = contents.rewrite_first(topic, select, change).unwrap();
    write_contents(&contents, dst, &WriterOptions::default()).unwrap();
    when.expect("a message was selected")
}

fn verify(path: &Path) -> (i32, String) {
    let (code, out, err) = graspcue(&["verify", path.to_str().unwrap()]);
    (code, format!("{out}{err}"))
}

#[test]
fn every_golden_trial_log_verifies_with_its_cues_recomputed() {
    for f in [
        "task1-p7-seed18.mcap",
        "task2-p1-seed2.mcap",
        "task2-p2-seed6.mcap",
    ] {
        let (code, out) = verify(Path::new(&golden(f)));
        assert_eq!(code, 0, "{out}");
        for check in [
            "cue_raw",
            "cue_shaped",
            "informative_torques",
            "cue_scalars",
            "cue_zone_target",
            "cost_offline",
        ] {
            let line = out
                .lines()
                .find(|l| l.trim_start().starts_with(check))
                .unwrap_or_else(|| panic!("{f}: no {check} check:\n{out}"));
            let count: usize = line.split_whitespace().nth(1).unwrap().parse().unwrap();
            assert!(count > 0, "{f}: {line}");
        }
    }
    // HG-1's online cost, recomputed at every update.
    let (_, out) = verify(Path::new(&golden("task2-p2-seed6.mcap")));
    assert!(
        out.lines()
            .any(|l| l.trim_start().starts_with("cost_online") && !l.contains(" 0 values")),
        "{out}"
    );
}

/// Guidance (P8) and collision-aware guidance (P9) logs, recorded fresh, verify too.
#[test]
fn guidance_trials_verify_with_their_cues_recomputed() {
    for policy in ["P8", "P9"] {
        let out = scratch(&format!("task2-{policy}.mcap"));
        let (code, _, err) = graspcue(&[
            "record",
            "--scenario",
            &scenario_path("task2.toml"),
            "--policy",
            policy,
            "--seed",
            "4",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let (code, text) = verify(&out);
        assert_eq!(code, 0, "{text}");
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with("cue_shaped"))
            .unwrap();
        let count: usize = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!(count > 1000, "{line}");
        // And a change on one tick is found there.
        let bad = scratch(&format!("task2-{policy}-bad.mcap"));
        let t = tamper::<Cue>(
            out.to_str().unwrap(),
            &bad,
            "/cue",
            |k, _| k == 1500,
            |c| c.cue_shaped[0] -= 1e-4,
        );
        let (code, text) = verify(&bad);
        assert_eq!(code, 3, "{text}");
        assert!(
            text.contains(&format!("/cue at {}: cue_shaped[0]", format_time(t))),
            "{text}"
        );
    }
}

/// The text and JSON of verify, snapshot-tested on the golden logs (paths relative to the
/// package root, so the text does not depend on where the clone lives).
#[test]
fn verify_text_and_json_of_the_golden_logs() {
    for f in ["task2-grasps.mcap", "task1-p7-seed18.mcap"] {
        let (code, out, err) = graspcue(&["verify", &golden(f)]);
        assert_eq!(code, 0, "{err}");
        insta::assert_snapshot!(format!("verify_{f}"), out);
        let (code, json, err) = graspcue(&["verify", "--json", &golden(f)]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let report = &v[0];
        assert_eq!(report["passed"], true);
        // The JSON holds the same checks with the same counts as the text.
        for c in report["checks"].as_array().unwrap() {
            let name = c["name"].as_str().unwrap();
            let line = out
                .lines()
                .find(|l| l.trim_start().starts_with(&format!("{name} ")))
                .unwrap();
            let count: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
            assert_eq!(c["count"].as_u64().unwrap(), count, "{name}");
        }
    }
}

#[test]
fn verify_of_a_directory_verifies_each_log_in_it_and_fails_on_a_tampered_one() {
    // A study directory with a sub-directory (as shards are written), the logs copied in.
    let dir = scratch("study-dir");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("shard-2")).unwrap();
    std::fs::copy(
        golden("task2-p1-seed2.mcap"),
        dir.join("task2-P1-seed2.mcap"),
    )
    .unwrap();
    std::fs::copy(golden("task2-grasps.mcap"), dir.join("task2-grasps.mcap")).unwrap();
    std::fs::copy(
        golden("task2-p2-seed6.mcap"),
        dir.join("shard-2/task2-P2-seed6.mcap"),
    )
    .unwrap();
    std::fs::write(dir.join("trials.csv"), "not a log\n").unwrap();
    let (code, json, err) = graspcue(&["verify", "--json", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mut logs: Vec<String> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            assert_eq!(r["passed"], true, "{r}");
            r["path"]
                .as_str()
                .unwrap()
                .rsplit('/')
                .next()
                .unwrap()
                .to_string()
        })
        .collect();
    logs.sort();
    assert_eq!(
        logs,
        [
            "task2-P1-seed2.mcap",
            "task2-P2-seed6.mcap",
            "task2-grasps.mcap"
        ]
    );
    // Output not on a terminal: no progress bar on stderr.
    assert!(err.trim().is_empty(), "stderr: {err:?}");

    // One log of the directory tampered: verify fails (exit 3) and names it.
    tamper::<Cue>(
        &golden("task2-p2-seed6.mcap"),
        &dir.join("shard-2/task2-P2-seed6.mcap"),
        "/cue",
        |k, _| k == 3001,
        |c| c.cue_shaped[1] += 1e-3,
    );
    let (code, out, err) = graspcue(&["verify", dir.to_str().unwrap()]);
    assert_eq!(code, 3, "{out}{err}");
    assert!(err.contains("task2-P2-seed6.mcap"), "{err}");
    assert!(!err.contains("task2-P1-seed2.mcap"), "{err}");
}
