//! `graspcue study`: runs, thread counts and shard splits give the same bytes (and the same
//! analysis); the summary table has a row per trial; Ctrl-C finishes what ran.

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
        "P1,P2,P7,P8",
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

/// Rows of `trials.csv` files, the directory removed from the log paths, sorted.
fn rows(d: &Path, files: &[&str]) -> Vec<String> {
    let mut rows: Vec<String> = files
        .iter()
        .flat_map(|f| {
            std::fs::read_to_string(d.join(f))
                .unwrap()
                .lines()
                .skip(1)
                .map(|l| l.replace(d.to_str().unwrap(), ""))
                .collect::<Vec<_>>()
        })
        .collect();
    rows.sort();
    rows
}

/// The same trials give the same bytes across runs, thread counts (one, two, and more threads
/// than cores) and shard splits (2 and 3 shards into one directory), for four law families
/// (P1, HG-1, HG-2, guidance); the analysis of the study is byte-identical whatever its
/// thread count.
#[test]
fn runs_thread_counts_and_shard_splits_give_the_same_logs() {
    let serial = dir("serial");
    let again = dir("again");
    let parallel = dir("parallel");
    let many = dir("many");
    let halves = dir("halves");
    let thirds = dir("thirds");
    let (code, out, err) = study(&serial, &["--jobs", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("8 of 8 trials ran"), "{out}");
    assert_eq!(study(&again, &["--jobs", "1"]).0, 0);
    assert_eq!(study(&parallel, &["--jobs", "2"]).0, 0);
    assert_eq!(study(&many, &["--jobs", "5"]).0, 0);
    for k in ["1/2", "2/2"] {
        assert_eq!(study(&halves, &["--shard", k]).0, 0);
    }
    for k in ["1/3", "2/3", "3/3"] {
        assert_eq!(study(&thirds, &["--shard", k]).0, 0);
    }
    let a = logs(&serial);
    let mut expected = Vec::new();
    for policy in ["P1", "P2", "P7", "P8"] {
        for seed in [4, 5] {
            expected.push(format!("task2-{policy}-seed{seed}.mcap"));
        }
    }
    assert_eq!(a.keys().cloned().collect::<Vec<_>>(), expected);
    for (what, d) in [
        ("a second serial run", &again),
        ("--jobs 2", &parallel),
        ("--jobs 5", &many),
        ("two shards", &halves),
        ("three shards", &thirds),
    ] {
        let b = logs(d);
        for (name, bytes) in &a {
            assert!(b.get(name) == Some(bytes), "{what}: {name} differs");
        }
        assert_eq!(b.len(), a.len(), "{what}");
    }
    // The table: a header and a row per trial; the shards' rows together are the whole.
    let whole = std::fs::read_to_string(serial.join("trials.csv")).unwrap();
    assert_eq!(whole.lines().skip(1).count(), 8);
    assert!(whole.starts_with("task,policy,master,seed,outcome,"));
    let whole_rows = rows(&serial, &["trials.csv"]);
    assert_eq!(
        rows(
            &halves,
            &["trials-shard-1-of-2.csv", "trials-shard-2-of-2.csv"]
        ),
        whole_rows
    );
    assert_eq!(
        rows(
            &thirds,
            &[
                "trials-shard-1-of-3.csv",
                "trials-shard-2-of-3.csv",
                "trials-shard-3-of-3.csv"
            ]
        ),
        whole_rows
    );
    // The analysis, on one thread and on three, of the merged three-shard directory.
    let mut reports = Vec::new();
    for threads in ["1", "3"] {
        let report = dir(&format!("report-{threads}"));
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_graspcue"))
            .args(["analyze", thirds.to_str().unwrap(), "--out"])
            .arg(&report)
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let files: BTreeMap<String, Vec<u8>> = walk(&report)
            .into_iter()
            .map(|p| {
                (
                    p.strip_prefix(&report).unwrap().display().to_string(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect();
        assert!(files.contains_key("tables/trials.csv") && files.contains_key("report.md"));
        reports.push(files);
    }
    assert_eq!(
        reports[0].keys().collect::<Vec<_>>(),
        reports[1].keys().collect::<Vec<_>>()
    );
    for (name, bytes) in &reports[0] {
        assert!(
            &reports[1][name] == bytes,
            "analysis output {name} differs between 1 and 3 threads"
        );
    }
}

/// Every file under `d`, sorted.
fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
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
fn two_scenarios_of_one_name_are_refused_before_anything_is_written() {
    // Logs are named `<scenario name>-<policy>-seed<S>.mcap`: a copy of task2.toml under
    // another file name keeps `name = "task2"`, and its logs would overwrite task2's.
    let d = dir("same_name");
    std::fs::create_dir_all(&d).unwrap();
    let copy = d.join("task2-copy.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/scenarios/task2.toml"),
        &copy,
    )
    .unwrap();
    let out = d.join("out");
    let scenarios = format!("task2,{}", copy.display());
    let (code, _, err) = graspcue(&[
        "study",
        "--scenarios",
        &scenarios,
        "--policies",
        "P1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    for needle in [
        "task2-copy.toml",
        "task2.toml",
        "name = \"task2\"",
        "overwrite",
    ] {
        assert!(err.contains(needle), "{needle:?} not in: {err}");
    }
    assert!(!out.exists(), "nothing written: {err}");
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
