//! verify runs the grasp plan again (cameras, LoCoMo, evaluations, classes, re-ranking) and
//! compares every logged candidate with it: a change to one candidate's LoCoMo values, or to
//! the pool's membership or order, fails `locomo_pool` with the candidate named, even where the
//! log stays consistent with itself (an `R` changed together with its `R'`).

use graspcue_log::mcap_read::{read_file, write_contents};
use graspcue_log::mcap_write::WriterOptions;
use graspcue_log::msgs::GraspRanking;
use graspcue_replay::verify::{verify_grasp_log, Check};
use std::path::{Path, PathBuf};

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../datasets/golden")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("verify_plan");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A copy of `src` with its `/grasps/ranking` message changed.
fn tamper(src: &Path, dst: &Path, change: &dyn Fn(&mut GraspRanking)) {
    let mut contents = read_file(src).unwrap();
    let when = contents
        .rewrite_first("/grasps/ranking", |_, _: &GraspRanking| true, change)
        .unwrap();
    assert!(when.is_some(), "{}: no /grasps/ranking", src.display());
    write_contents(&contents, dst, &WriterOptions::default()).unwrap();
}

fn locomo(checks: &[Check]) -> &Check {
    checks.iter().find(|c| c.name == "locomo_pool").unwrap()
}

/// `check(change, expect)`: the changed log fails `locomo_pool`, and its first mismatch
/// contains `expect`.
fn check(name: &str, change: &dyn Fn(&mut GraspRanking), expect: &str) {
    let dst = scratch(&format!("{name}.mcap"));
    tamper(&golden("task2-grasps.mcap"), &dst, change);
    let report = verify_grasp_log(&dst).unwrap();
    assert!(!report.passed(), "{name}: {}", report.to_text());
    let first = locomo(&report.checks).first_mismatch.clone();
    assert!(
        first.as_deref().is_some_and(|m| m.contains(expect)),
        "{name}: locomo_pool's first mismatch is {first:?}, expected {expect:?}"
    );
}

#[test]
fn the_golden_grasp_log_matches_the_plan_run_again() {
    let report = verify_grasp_log(&golden("task2-grasps.mcap")).unwrap();
    assert!(report.passed(), "{}", report.to_text());
    let pool = locomo(&report.checks);
    // Pool size and raw count, then ten values per candidate (membership, three poses, two
    // contacts, two contact moments, the opening, R).
    let n = read_file(golden("task2-grasps.mcap"))
        .unwrap()
        .typed(&graspcue_log::topics::GRASP_RANKING)
        .into_iter()
        .find_map(|(_, m)| m.ok())
        .unwrap()
        .candidates
        .len();
    assert!(n > 10, "{n} candidates");
    assert_eq!(pool.count, 2 + 10 * n);
}

#[test]
fn a_changed_locomo_value_or_pool_fails_verify() {
    check(
        "r-and-r-prime",
        &|r| {
            let c = &mut r.candidates[3];
            c.score_r *= 1.001;
            c.score_r_prime *= 1.001;
        },
        "candidate 3: logged R ",
    );
    check(
        "contact-moment",
        &|r| r.candidates[5].contact_moments[1] += 1e-6,
        "candidate 5: logged contact moment",
    );
    check(
        "contact-point",
        &|r| r.candidates[2].contacts[0].z += 1e-6,
        "candidate 2: contact 0 differs",
    );
    check(
        "normal",
        &|r| r.candidates[2].normals[1].x += 1e-6,
        "candidate 2: contact 1 differs",
    );
    check(
        "opening",
        &|r| r.candidates[1].opening_m += 1e-6,
        "candidate 1: logged opening_m",
    );
    check(
        "pre-grasp",
        &|r| r.candidates[4].pre_grasp.position.x += 1e-6,
        "candidate 4: pre_grasp differs",
    );
    check(
        "object-pose",
        &|r| r.candidates[6].pose_object.position.y += 1e-6,
        "candidate 6: pose_object differs",
    );
    check(
        "dropped",
        &|r| {
            r.candidates.pop();
        },
        "pool candidates logged",
    );
    check(
        "swapped",
        &|r| r.candidates.swap(0, 1),
        "candidate 0: logged index 1",
    );
    check(
        "raw-count",
        &|r| r.raw_candidate_count += 1,
        "raw candidate count logged",
    );
}
