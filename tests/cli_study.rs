//! `graspcue study`: serial and parallel runs and shard splits give the same bytes; the
//! summary table has a row per trial; Ctrl-C finishes what ran.

mod common;
use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("cli_study")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn logs(d: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(d)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

fn study(out: &Path, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec![
        "study",
        "--scenarios",
        "task2",
        "--policies",
        "P1,P7",
        "--reps",
        "2",
        "--seed0",
        "4",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    graspcue(&args)
}

#[test]
fn serial_parallel_and_sharded_studies_give_the_same_logs() {
    let serial = dir("serial");
    let parallel = dir("parallel");
    let sharded = dir("sharded");
    let (code, out, err) = study(&serial, &["--jobs", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("4 of 4 trials ran"), "{out}");
    assert_eq!(study(&parallel, &["--jobs", "2"]).0, 0);
    assert_eq!(study(&sharded, &["--shard", "1/2"]).0, 0);
    assert_eq!(study(&sharded, &["--shard", "2/2"]).0, 0);
    let a = logs(&serial);
    assert_eq!(a.len(), 4);
    assert_eq!(
        a.keys().cloned().collect::<Vec<_>>(),
        [
            "task2-P1-seed4.mcap",
            "task2-P1-seed5.mcap",
            "task2-P7-seed4.mcap",
            "task2-P7-seed5.mcap"
        ]
    );
    assert!(
        a == logs(&parallel),
        "parallel logs differ from serial ones"
    );
    assert!(a == logs(&sharded), "two shards differ from one run");
    // The table: a header and a row per trial, and the shards' rows together are the whole.
    let whole = std::fs::read_to_string(serial.join("trials.csv")).unwrap();
    let rows: Vec<&str> = whole.lines().skip(1).collect();
    assert_eq!(rows.len(), 4);
    assert!(whole.starts_with("task,policy,master,seed,outcome,"));
    let mut shard_rows: Vec<String> = ["trials-shard-1-of-2.csv", "trials-shard-2-of-2.csv"]
        .iter()
        .flat_map(|f| {
            std::fs::read_to_string(sharded.join(f))
                .unwrap()
                .lines()
                .skip(1)
                .map(|l| l.replace(sharded.to_str().unwrap(), ""))
                .collect::<Vec<_>>()
        })
        .collect();
    let mut whole_rows: Vec<String> = rows
        .iter()
        .map(|l| l.replace(serial.to_str().unwrap(), ""))
        .collect();
    shard_rows.sort();
    whole_rows.sort();
    assert_eq!(shard_rows, whole_rows);
}

#[test]
fn bad_study_arguments_are_usage_errors() {
    let out = dir("bad");
    for extra in [
        ["--shard", "3/2"],
        ["--shard", "0/2"],
        ["--shard", "x"],
        ["--reps", "0"],
    ] {
        let (code, _, err) = study(&out, &extra);
        assert_eq!(code, 2, "{extra:?}: {err}");
    }
    let (code, _, err) = graspcue(&[
        "study",
        "--scenarios",
        "task2",
        "--policies",
        "P1,P42",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(!out.exists(), "nothing written on bad arguments");
}

#[test]
fn ctrl_c_ends_a_study_with_finished_logs_and_a_summary() {
    let out = dir("interrupted");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_graspcue"))
        .args([
            "study",
            "--scenarios",
            "task1,task2",
            "--policies",
            "P1,P7",
            "--reps",
            "5",
            "--jobs",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(2500));
    assert!(std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{stderr}");
    let table = std::fs::read_to_string(out.join("trials.csv")).unwrap();
    let rows = table.lines().count() - 1;
    assert!(rows < 20, "the study was cut short ({rows} rows)");
    // Every log written is a finished, undamaged file.
    let files = logs(&out);
    assert_eq!(files.len(), rows);
    for name in files.keys() {
        let log = graspcue_log::mcap_read::read_file(out.join(name)).unwrap();
        assert!(log.damage.is_empty(), "{name}: {}", log.damage);
    }
}
