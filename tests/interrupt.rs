//! SIGINT at random moments (seeded, so the test is repeatable): `record` and `study` leave
//! valid, finished files that `verify` passes, and `study` reports what ran. Either the signal
//! lands while the work runs (exit 130) or after it finished (exit 0); both must leave clean
//! files.

mod common;
use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("interrupt")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn interrupt_after(args: &[&str], delay_ms: u64) -> (i32, String) {
    let child = Command::new(env!("CARGO_BIN_EXE_graspcue"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(delay_ms));
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn verifies(path: &Path) {
    let (code, out, err) = graspcue(&["verify", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{}: {out}{err}", path.display());
}

#[test]
fn record_interrupted_at_random_moments_leaves_a_verified_log() {
    let d = dir("record");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for k in 0..4 {
        let delay = rng.random_range(150..1500);
        let path = d.join(format!("cut-{k}.mcap"));
        let (code, err) = interrupt_after(
            &[
                "record",
                "--scenario",
                &scenario_path("task1.toml"),
                "--policy",
                "P7",
                "--out",
                path.to_str().unwrap(),
            ],
            delay,
        );
        assert!(
            code == 130 || code == 0,
            "after {delay} ms: exit {code}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        verifies(&path);
    }
}

#[test]
fn study_interrupted_at_random_moments_leaves_verified_logs_and_its_table() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for k in 0..3 {
        let d = dir(&format!("study-{k}"));
        let delay = rng.random_range(1500..4000);
        let (code, err) = interrupt_after(
            &[
                "study",
                "--scenarios",
                "task2",
                "--policies",
                "P1,P7",
                "--reps",
                "4",
                "--jobs",
                "2",
                "--out",
                d.to_str().unwrap(),
            ],
            delay,
        );
        assert!(
            code == 130 || code == 0,
            "after {delay} ms: exit {code}: {err}"
        );
        let table = std::fs::read_to_string(d.join("trials.csv")).unwrap();
        let rows = table.lines().count() - 1;
        let logs: Vec<PathBuf> = std::fs::read_dir(&d)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
            .collect();
        assert_eq!(
            logs.len(),
            rows,
            "after {delay} ms: the table lists every log written"
        );
        for l in &logs {
            verifies(l);
        }
    }
}
