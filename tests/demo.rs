//! `graspcue demo`, the main job, end to end: it records, verifies, analyzes and exports, and
//! says where everything went; every log it wrote verifies, the report resolves, and the Rerun
//! recording passes the Rerun CLI's own verification.

mod common;
use common::*;
use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_demo_writes_verified_logs_a_report_and_a_rerun_recording() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("demo");
    let _ = std::fs::remove_dir_all(&out);
    let (code, stdout, err) = graspcue(&["demo", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let logs: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    // Three grasp logs and 9 policies x 2 tasks x 3 seeds.
    assert_eq!(logs.len(), 3 + 54, "{logs:?}");
    let verify = std::fs::read_to_string(out.join("verify.txt")).unwrap();
    assert_eq!(verify.matches(": ok\n").count(), 57, "{verify}");
    assert!(!verify.contains("FAILED"));
    // The analysis: every table, the report in both formats.
    for f in [
        "trials.csv",
        "trials.parquet",
        "policies.csv",
        "policies.parquet",
        "ticks.parquet",
    ] {
        assert!(out.join("report/tables").join(f).is_file(), "{f}");
    }
    let md = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    for part in md.split("](").skip(1) {
        let target = &part[..part.find(')').unwrap()];
        assert!(
            out.join("report").join(target).is_file(),
            "missing {target}"
        );
    }
    let policies = std::fs::read_to_string(out.join("report/tables/policies.csv")).unwrap();
    assert_eq!(policies.lines().count(), 1 + 18, "{policies}");
    // The Rerun recording, checked by Rerun's own CLI.
    let rrd = out.join("task2-P7-seed1.rrd");
    assert!(rrd.is_file(), "{stdout}");
    let rerun = std::env::var("GRASPCUE_RERUN").unwrap_or_else(|_| "rerun".into());
    let v = Command::new(&rerun)
        .args(["rrd", "verify", rrd.to_str().unwrap()])
        .env("RERUN_ANALYTICS", "0")
        .output()
        .unwrap_or_else(|e| {
            panic!("`{rerun}` must be installed (scripts/test installs rerun-sdk 0.36.3): {e}")
        });
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    // It ends by saying where everything went.
    let last = stdout.lines().last().unwrap();
    for what in [
        "verify.txt",
        "report.html",
        "report.md",
        "task2-P7-seed1.rrd",
    ] {
        assert!(last.contains(what), "{last}");
    }
}
