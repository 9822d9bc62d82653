//! `graspcue record`: JSON fields, text, exit codes, and nothing written on bad input.

mod common;
use common::*;
use std::path::PathBuf;

fn out(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_record");
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

#[test]
fn record_prints_the_documented_json_fields() {
    let path = out("p7.mcap");
    let (code, stdout, err) = graspcue(&[
        "record",
        "--scenario",
        &scenario_path("task1.toml"),
        "--policy",
        "P7",
        "--seed",
        "2",
        "--out",
        path.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for field in [
        "outcome",
        "time_to_grasp_secs",
        "sim_secs",
        "grasp",
        "collision",
        "log",
        "policy",
        "master",
        "seed",
        "retargets",
        "hand_path_m",
    ] {
        assert!(v.get(field).is_some(), "missing {field}: {v}");
    }
    let outcome = v["outcome"].as_str().unwrap();
    assert!(["success", "collision", "ik_failure", "timeout"].contains(&outcome));
    if outcome != "timeout" {
        let g = &v["grasp"];
        for field in ["rank", "object", "class", "H"] {
            assert!(g.get(field).is_some(), "grasp.{field}");
        }
        assert!(v["time_to_grasp_secs"].as_f64().unwrap() > 0.0);
        assert!(v["sim_secs"].as_f64().unwrap() > v["time_to_grasp_secs"].as_f64().unwrap());
    }
    if outcome == "collision" {
        for field in ["link", "obstacle", "time_secs"] {
            assert!(v["collision"].get(field).is_some());
        }
    } else {
        assert!(v["collision"].is_null());
    }
    assert_eq!(v["log"], path.display().to_string());
    assert!(path.exists());
    // The text form names the same outcome.
    let (code, text, _) = graspcue(&[
        "record",
        "--scenario",
        &scenario_path("task1.toml"),
        "--policy",
        "P7",
        "--seed",
        "2",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    assert!(text.lines().next().unwrap().ends_with(outcome), "{text}");
}

#[test]
fn an_unknown_policy_is_a_usage_error_and_writes_nothing() {
    for policy in ["P10", "hg2", "P0"] {
        let path = out(&format!("bad-{policy}.mcap"));
        let (code, _, err) = graspcue(&[
            "record",
            "--scenario",
            &scenario_path("task2.toml"),
            "--policy",
            policy,
            "--out",
            path.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{policy}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(err.contains("--policy"), "{err}");
        assert!(!path.exists());
    }
}

#[test]
fn a_bad_scenario_is_an_error_naming_the_file_and_writes_nothing() {
    let dir = out("x").parent().unwrap().to_path_buf();
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(scenario_path("task2.toml")).unwrap();
    std::fs::write(
        &bad,
        text.replace("reaction_delay_secs", "x")
            .replace("[operator]\n", "[operator]\nreaction_delay_secs = 5.0\n"),
    )
    .unwrap();
    let missing = dir.join("missing.toml");
    for (scenario, what) in [
        (&bad, "operator.reaction_delay_secs"),
        (&missing, "missing.toml"),
    ] {
        let path = out("bad-scenario.mcap");
        let (code, _, err) = graspcue(&[
            "record",
            "--scenario",
            scenario.to_str().unwrap(),
            "--policy",
            "P1",
            "--out",
            path.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(what), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!path.exists());
    }
}

#[test]
fn ctrl_c_finishes_the_log_and_exits_130() {
    let path = out("interrupted.mcap");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_graspcue"))
        .args([
            "record",
            "--scenario",
            &scenario_path("task2.toml"),
            "--policy",
            "P7",
            "--out",
            path.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The handler is installed right after the scenario loads; the plan takes longer than this.
    std::thread::sleep(std::time::Duration::from_millis(150));
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let log = graspcue_log::mcap_read::read_file(&path).unwrap();
    assert!(log.damage.is_empty(), "{}", log.damage);
    let events: Vec<String> = log
        .typed(&graspcue_log::topics::TRIAL_EVENTS)
        .into_iter()
        .map(|(_, e)| e.unwrap().detail)
        .collect();
    assert_eq!(events.last().map(String::as_str), Some("interrupted"));
}
