//! Bounded memory on a long log: a real trial whose operator never grasps (Task I, P7, a grasp
//! tolerance no hand reaches, a long timeout) recorded to well over 100 MB, then `dump` (to a
//! null sink), `verify`, `info` and `compare` run on it as child processes. Each one's peak
//! resident memory (`ru_maxrss` of `wait4`, this child alone) must stay far below the size of the
//! file: they stream the log chunk by chunk instead of holding it. (The 2 GB figures of the
//! report were measured outside CI the same way; see the README.)

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Simulated seconds of the trial (about 0.53 MB of log per second): 600 in CI, or
/// `GRASPCUE_LARGE_LOG_SECS` (4,000 gives the 2 GB log of the README's figures).
fn trial_secs() -> f64 {
    match std::env::var("GRASPCUE_LARGE_LOG_SECS") {
        Ok(v) => v
            .parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && *s >= 600.0)
            .unwrap_or_else(|| {
                panic!("GRASPCUE_LARGE_LOG_SECS={v}: want a number of seconds >= 600")
            }),
        Err(_) => 600.0,
    }
}

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("large_log");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A Task I scenario whose operator never grasps: the reach runs until the timeout.
fn never_grasping_scenario(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(common::scenario_path("task1.toml")).unwrap();
    assert!(text.contains("\n[operator]\n"));
    let text = text.replace(
        "\n[operator]\n",
        "\n[operator]\ngrasp_tolerance_m = 1e-9\ngrasp_tolerance_rad = 1e-9\n",
    );
    let text = format!("{text}\n[trial]\ntimeout_secs = {}\n", trial_secs());
    let path = dir.join("task1-never-grasps.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `graspcue args`, its standard output to `/dev/null`; returns its exit code and peak
/// resident memory in bytes.
fn run_measured(args: &[&str]) -> (i32, u64) {
    let child = Command::new(env!("CARGO_BIN_EXE_graspcue"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: `rusage` is plain data that wait4 fills; `pid` is our own child, not yet waited.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4: {}", std::io::Error::last_os_error());
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        -1
    };
    // Linux reports ru_maxrss in KiB.
    (code, usage.ru_maxrss as u64 * 1024)
}

#[test]
fn dump_verify_info_and_compare_of_a_long_log_stay_in_bounded_memory() {
    let d = dir();
    let scenario = never_grasping_scenario(&d);
    let log = d.join("long.mcap");
    let (code, out, err) = common::graspcue(&[
        "record",
        "--scenario",
        scenario.to_str().unwrap(),
        "--policy",
        "P7",
        "--seed",
        "3",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let size = std::fs::metadata(&log).unwrap().len();
    assert!(size > 100 << 20, "the log is only {size} bytes");
    let l = log.to_str().unwrap();
    let copy = d.join("long-copy.mcap");
    std::fs::copy(&log, &copy).unwrap();
    let c = copy.to_str().unwrap();
    let mut report = Vec::new();
    for args in [
        vec!["info", l],
        vec!["dump", l],
        vec!["verify", l],
        vec!["compare", l, c],
    ] {
        let started = std::time::Instant::now();
        let (code, peak) = run_measured(&args);
        assert_eq!(code, 0, "{args:?} exited {code}");
        report.push(format!(
            "{}: {} MiB peak RSS in {:.1} s",
            args[0],
            peak >> 20,
            started.elapsed().as_secs_f64()
        ));
        // A small multiple of a chunk and the program itself, whatever the file's size.
        assert!(
            peak < size / 3 && peak < 80 << 20,
            "{args:?}: peak RSS {peak} bytes on a {size}-byte log"
        );
    }
    eprintln!("{} MiB log: {}", size >> 20, report.join(", "));
}
