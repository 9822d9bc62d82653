//! `graspcue verify` on trial logs: every tick's cue is recomputed, so a value changed on one
//! tick fails verify at exactly that tick, for each cue law (HG-2, HG-1, none, guidance); an
//! offline cost changed on a candidate whose path is unreachable is caught too. (The grasp
//! plan's own checks, LoCoMo's pool included, are `replay/tests/verify_plan.rs`.)

mod common;
use common::*;
use graspcue_log::dump::format_time;
use graspcue_log::mcap_read::{read_file, write_contents};
use graspcue_log::mcap_write::WriterOptions;
use graspcue_log::msgs::{Cost, Cue, GraspRanking, RosMessage};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("verify_trial");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn golden(name: &str) -> String {
    format!("datasets/golden/{name}")
}

/// Rewrite the `index`-th message of `topic` in a copy of `src`; returns its log time.
fn tamper<M: RosMessage>(
    src: &str,
    dst: &Path,
    topic: &str,
    select: impl Fn(usize, &M) -> bool,
    change: impl Fn(&mut M),
) -> u64 {
    let mut contents = read_file(src).unwrap();
    let channels: Vec<u16> = contents
        .channels
        .values()
        .filter(|c| c.topic == topic)
        .map(|c| c.id)
        .collect();
    let mut k = 0;
    let mut when = None;
    for m in contents.messages.iter_mut() {
        if !channels.contains(&m.channel_id) {
            continue;
        }
        let mut msg = M::decode(&m.data).unwrap();
        if when.is_none() && select(k, &msg) {
            change(&mut msg);
            m.data = msg.encode().unwrap();
            when = Some(m.log_time);
        }
        k += 1;
    }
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

fn tampered_cue_fails_at_its_tick(file: &str, index: usize) {
    let dst = scratch(&format!("cue-{file}"));
    let t = tamper::<Cue>(
        &golden(file),
        &dst,
        "/cue",
        |k, _| k == index,
        |c| c.cue_shaped[1] += 1e-3,
    );
    let (code, out) = verify(&dst);
    assert_eq!(code, 3, "{out}");
    let want = format!("/cue at {}: cue_shaped[1]", format_time(t));
    assert!(out.contains(&want), "wanted {want:?} in\n{out}");
    // Only the changed value fails: every other check of the cue passes.
    let failing: Vec<&str> = out
        .lines()
        .filter(|l| l.contains("FIRST MISMATCH"))
        .collect();
    assert_eq!(failing.len(), 1, "{out}");
}

#[test]
fn a_cue_changed_on_one_tick_fails_verify_at_that_tick_hg2() {
    tampered_cue_fails_at_its_tick("task1-p7-seed18.mcap", 2500);
}

#[test]
fn a_cue_changed_on_one_tick_fails_verify_at_that_tick_hg1() {
    tampered_cue_fails_at_its_tick("task2-p2-seed6.mcap", 3001);
}

#[test]
fn a_cue_changed_on_one_tick_fails_verify_at_that_tick_no_cue() {
    tampered_cue_fails_at_its_tick("task2-p1-seed2.mcap", 17);
}

#[test]
fn an_informative_torque_or_target_changed_on_one_tick_is_caught() {
    let dst = scratch("torque.mcap");
    let t = tamper::<Cue>(
        &golden("task1-p7-seed18.mcap"),
        &dst,
        "/cue",
        // The first tick after 1234 with a torque to change.
        |k, c: &Cue| k >= 1234 && c.informative_torques_nm[3].abs() > 0.1,
        |c| c.informative_torques_nm[3] *= 1.0 + 1e-6,
    );
    let (code, out) = verify(&dst);
    assert_eq!(code, 3, "{out}");
    assert!(
        out.contains(&format!(
            "/cue at {}: informative_torques_nm[3]",
            format_time(t)
        )),
        "{out}"
    );
    let dst = scratch("target.mcap");
    let t = tamper::<Cue>(
        &golden("task1-p7-seed18.mcap"),
        &dst,
        "/cue",
        |k, _| k == 4000,
        |c| c.target_grasp += 1,
    );
    let (code, out) = verify(&dst);
    assert_eq!(code, 3, "{out}");
    assert!(
        out.contains(&format!("/cue at {}: target_grasp", format_time(t))),
        "{out}"
    );
}

#[test]
fn an_online_hg1_cost_changed_is_caught() {
    let dst = scratch("online-cost.mcap");
    let t = tamper::<Cost>(
        &golden("task2-p2-seed6.mcap"),
        &dst,
        "/cost",
        |_, c| c.grasp_index == -1,
        |c| c.gradient_base[4] += 1e-3,
    );
    let (code, out) = verify(&dst);
    assert_eq!(code, 3, "{out}");
    assert!(
        out.contains(&format!("/cost at {}: gradient_base[4]", format_time(t))),
        "{out}"
    );
}

/// The gap the issue names: the H of a candidate whose post-grasp path is unreachable, changed
/// by +1.0, must fail (in the ranking and on its offline /cost).
#[test]
fn an_unreachable_candidates_cost_changed_is_caught() {
    let src = golden("task2-p1-seed2.mcap");
    let ranking = read_file(&src)
        .unwrap()
        .typed(&graspcue_log::topics::GRASP_RANKING)
        .into_iter()
        .find_map(|(_, m)| m.ok())
        .unwrap();
    let victim = ranking
        .candidates
        .iter()
        .find(|c| !c.reachable && c.cost_h.is_finite())
        .expect("Task II's pool has an unreachable candidate")
        .index;
    let dst = scratch("unreachable-h.mcap");
    tamper::<GraspRanking>(
        &src,
        &dst,
        "/grasps/ranking",
        |_, _| true,
        |r| {
            let c = r.candidates.iter_mut().find(|c| c.index == victim).unwrap();
            c.cost_h += 1.0;
        },
    );
    let (code, out) = verify(&dst);
    assert_eq!(code, 3, "{out}");
    assert!(
        out.contains(&format!("candidate {victim}: logged H")),
        "{out}"
    );
    let dst = scratch("unreachable-cost.mcap");
    tamper::<Cost>(
        &src,
        &dst,
        "/cost",
        |_, c| c.grasp_index == victim as i32,
        |c| c.cost_h += 1.0,
    );
    let (code, out) = verify(&dst);
    assert_eq!(code, 3, "{out}");
    assert!(
        out.contains(&format!("/cost candidate {victim}: cost_h")),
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
