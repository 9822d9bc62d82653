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

#[test]
fn golden_grasp_log_verifies_and_replays_identically() {
    let path = golden("task2-grasps.mcap");
    let (code, out, err) = graspcue(&["verify", &path]);
    assert_eq!(code, 0, "the golden log no longer verifies:\n{out}{err}");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("golden");
    std::fs::create_dir_all(&dir).unwrap();
    let fresh = dir.join("task2-grasps.mcap");
    let (code, _, err) = graspcue(&[
        "grasps",
        "--scenario",
        &scenario_path("task2.toml"),
        "--seed",
        "1",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (_, want, _) = graspcue(&["dump", &path]);
    let (_, got, _) = graspcue(&["dump", fresh.to_str().unwrap()]);
    // The run metadata carries nothing time-dependent, so the dumps match line for line.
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
