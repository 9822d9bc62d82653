//! `graspcue compare`, `graspcue info` and `graspcue golden check`: end to end through the
//! binary, on the golden logs, tampered copies of them and a log of another recorder.

mod common;
use common::*;
use graspcue_log::dump::format_time;
use graspcue_log::mcap_read::{read_file, write_contents};
use graspcue_log::mcap_write::{LogWriter, RawChannel, WriterOptions};
use graspcue_log::msgs::{Cue, JointState, RosMessage, TFMessage, TransformStamped};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A golden log, relative to the package root (the tests' working directory), so the text
/// output does not depend on where the clone lives.
fn golden(name: &str) -> String {
    format!("datasets/golden/{name}")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("compare_info");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A copy of `src` with `cue_shaped[0]` of its `index`-th `/cue` message increased by `delta`;
/// returns the message's log time.
fn tampered_cue_copy(src: &str, dst: &Path, index: usize, delta: f64) -> (u64, f64, f64) {
    let mut contents = read_file(src).unwrap();
    assert!(contents.damage.is_empty());
    let cue_channels: Vec<u16> = contents
        .channels
        .values()
        .filter(|c| c.topic == "/cue")
        .map(|c| c.id)
        .collect();
    let m = contents
        .messages
        .iter_mut()
        .filter(|m| cue_channels.contains(&m.channel_id))
        .nth(index)
        .expect("the log has enough /cue messages");
    let mut cue = Cue::decode(&m.data).unwrap();
    let before = cue.cue_shaped[0];
    cue.cue_shaped[0] += delta;
    let after = cue.cue_shaped[0];
    m.data = cue.encode().unwrap();
    let t = m.log_time;
    write_contents(&contents, dst, &WriterOptions::default()).unwrap();
    (t, before, after)
}

#[test]
fn a_golden_log_equals_itself() {
    let p = golden("task2-grasps.mcap");
    let (code, out, err) = graspcue(&["compare", &p, &p]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.lines().next().unwrap().ends_with("equal (tolerance 0)"),
        "{out}"
    );
    assert!(!out.contains("first differences"), "{out}");
    let (code, out, _) = graspcue(&["compare", &p, &p, "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["equal"], true);
    assert_eq!(v["difference_count"], 0);
    assert_eq!(v["differences"].as_array().unwrap().len(), 0);
    assert_eq!(v["topics"]["/camera/points"]["compared"], 1);
    assert_eq!(v["metadata_compared"], 2);
    assert_eq!(v["attachments_compared"], 1);
}

#[test]
fn one_changed_cue_value_is_found_and_tolerated_or_filtered() {
    let src = golden("task2-p1-seed2.mcap");
    let copy = scratch("task2-p1-seed2-tampered.mcap");
    let (t, before, after) = tampered_cue_copy(&src, &copy, 1234, 0.5);
    let copy = copy.display().to_string();

    let (code, out, err) = graspcue(&["compare", &src, &copy]);
    assert_eq!(code, 3, "{out}{err}");
    let want = format!(
        "/cue t={} s cue_shaped[0]: A {before:?}, B {after:?}",
        format_time(t)
    );
    assert!(out.contains(&want), "no line {want:?} in:\n{out}");
    assert!(out.contains(": 1 difference (tolerance 0)"), "{out}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("differ"), "{err}");

    let (code, out, _) = graspcue(&["compare", &src, &copy, "--json"]);
    assert_eq!(code, 3);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["equal"], false);
    assert_eq!(v["difference_count"], 1);
    let d = &v["differences"][0];
    assert_eq!(d["topic"], "/cue");
    assert_eq!(d["path"], "cue_shaped[0]");
    assert_eq!(d["log_time_nanos"], t);
    assert_eq!(v["topics"]["/cue"]["differing"], 1);
    assert_eq!(v["topics"]["/tf"]["differing"], 0);

    // Within a tolerance larger than the change: equal; smaller: not.
    let (code, out, err) = graspcue(&["compare", &src, &copy, "--tolerance", "0.6"]);
    assert_eq!(code, 0, "{out}{err}");
    let (code, _, _) = graspcue(&["compare", &src, &copy, "--tolerance", "0.4"]);
    assert_eq!(code, 3);
    // Only /tf (and another untouched topic): the change is not looked at.
    let (code, out, err) = graspcue(&[
        "compare",
        &src,
        &copy,
        "--topics",
        "/tf,/slave/joint_states",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("topics /slave/joint_states,/tf only"), "{out}");
    assert!(!out.contains("/cue "), "{out}");
}

#[test]
fn a_different_trial_differs_everywhere_but_is_summarised() {
    let (code, out, _) = graspcue(&[
        "compare",
        &golden("task2-p1-seed2.mcap"),
        &golden("task2-p2-seed6.mcap"),
    ]);
    assert_eq!(code, 3);
    let listed = out
        .lines()
        .skip_while(|l| !l.starts_with("first differences"))
        .skip(1)
        .count();
    assert_eq!(listed, 20, "{out}");
    assert!(
        out.contains("metadata graspcue.policy: A \"P1\", B \"P2\""),
        "{out}"
    );
}

/// Messages per topic counted from the canonical dump (`topic time fields...`, or `? topic` /
/// `! topic` for messages that do not decode).
fn dump_counts(path: &str) -> BTreeMap<String, u64> {
    let (code, out, err) = graspcue(&["dump", path]);
    assert_eq!(code, 0, "{err}");
    let mut counts = BTreeMap::new();
    for line in out.lines() {
        let mut words = line.split(' ');
        let first = words.next().unwrap_or("");
        let topic = match first {
            "?" | "!" => words.next().unwrap_or(""),
            t if t.starts_with('/') => t,
            _ => continue,
        };
        *counts.entry(topic.to_owned()).or_insert(0) += 1;
    }
    counts
}

fn info_json_matches_dump(path: &str) {
    let (code, out, err) = graspcue(&["info", path, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let topics = v["topics"].as_object().unwrap();
    let from_info: BTreeMap<String, u64> = topics
        .iter()
        .map(|(t, x)| (t.clone(), x["message_count"].as_u64().unwrap()))
        .collect();
    let from_dump = dump_counts(path);
    assert_eq!(from_info, from_dump);
    assert_eq!(
        v["message_count"].as_u64().unwrap(),
        from_dump.values().sum::<u64>()
    );
    assert_eq!(v["damage"].as_array().unwrap().len(), 0);
    let names: Vec<&str> = topics.keys().map(String::as_str).collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted);
}

#[test]
fn info_of_the_golden_grasp_log() {
    let p = golden("task2-grasps.mcap");
    let (code, out, err) = graspcue(&["info", &p]);
    assert_eq!(code, 0, "{err}");
    insta::assert_snapshot!("info_task2_grasps", out);
    info_json_matches_dump(&p);
}

#[test]
fn info_of_the_golden_hg2_trial() {
    let p = golden("task1-p7-seed18.mcap");
    let (code, out, err) = graspcue(&["info", &p]);
    assert_eq!(code, 0, "{err}");
    insta::assert_snapshot!("info_task1_p7_seed18", out);
    info_json_matches_dump(&p);
    let (_, out, _) = graspcue(&["info", &p, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // The slave's joint states every 1 ms tick, from t = 0 to the end.
    let n = v["topics"]["/slave/joint_states"]["message_count"]
        .as_f64()
        .unwrap();
    let rate = v["topics"]["/slave/joint_states"]["rate_hz"]
        .as_f64()
        .unwrap();
    let duration = v["duration_secs"].as_f64().unwrap();
    assert!((rate - n / duration).abs() < 1e-9, "{rate}");
    assert!((rate - 1000.0).abs() < 1.0, "{rate}");
}

/// A log as rosbag2's MCAP storage plugin writes one: wall-clock times, its own QoS metadata,
/// a `rosbag2` metadata record, no graspcue metadata.
fn write_foreign_log(path: &Path) {
    let options = WriterOptions {
        library: "rosbag2_storage_mcap 0.15.9; mcap 1.1.0".into(),
        ..WriterOptions::default()
    };
    let mut w = LogWriter::create(path, &options).unwrap();
    let qos: BTreeMap<String, String> = [(
        "offered_qos_profiles".to_owned(),
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2".to_owned(),
    )]
    .into_iter()
    .collect();
    let channel = |topic: &str, name: &str, def: &str| RawChannel {
        topic: topic.into(),
        schema_name: name.into(),
        schema_encoding: "ros2msg".into(),
        schema_data: def.as_bytes().to_vec(),
        message_encoding: "cdr".into(),
        metadata: qos.clone(),
    };
    let js = w
        .add_raw_channel(&channel(
            "/joint_states",
            JointState::TYPE_NAME,
            JointState::DEFINITION,
        ))
        .unwrap();
    let tf = w
        .add_raw_channel(&channel("/tf", TFMessage::TYPE_NAME, TFMessage::DEFINITION))
        .unwrap();
    let t0: u64 = 1_700_000_000_000_000_000;
    for k in 0..100u64 {
        let t = t0 + k * 10_000_000;
        let msg = JointState {
            name: vec!["joint1".into(), "joint2".into()],
            position: vec![0.01 * k as f64, -0.02 * k as f64],
            ..JointState::default()
        };
        w.write_raw(js, t, t, &msg.encode().unwrap()).unwrap();
        if k % 2 == 0 {
            let mut frame = TransformStamped::default();
            frame.header.frame_id = "world".into();
            frame.child_frame_id = "base_link".into();
            frame.transform.translation.x = 0.001 * k as f64;
            frame.transform.rotation.w = 1.0;
            let msg = TFMessage {
                transforms: vec![frame],
            };
            w.write_raw(tf, t, t, &msg.encode().unwrap()).unwrap();
        }
    }
    w.write_metadata(
        "rosbag2",
        &[(
            "serialized_metadata".to_owned(),
            "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n  duration:\n    nanoseconds: 990000000\n".to_owned(),
        )]
        .into_iter()
        .collect(),
    )
    .unwrap();
    w.finish().unwrap();
}

#[test]
fn info_and_compare_on_a_foreign_rosbag2_log() {
    let path = scratch("rosbag2-style.mcap");
    write_foreign_log(&path);
    let p = path.display().to_string();
    let (code, out, err) = graspcue(&["info", &p]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("rosbag2_storage_mcap"), "{out}");
    assert!(out.contains("/joint_states"), "{out}");
    assert!(out.contains("sensor_msgs/msg/JointState"), "{out}");
    assert!(out.contains("attachments  none"), "{out}");
    let md = out
        .lines()
        .find(|l| l.trim_start().starts_with("rosbag2 "))
        .unwrap_or_else(|| panic!("no rosbag2 metadata line:\n{out}"));
    assert!(
        md.contains("serialized_metadata=") && md.ends_with("chars)"),
        "{md}"
    );
    let (code, out, _) = graspcue(&["info", &p, "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["message_count"], 150);
    assert!((v["duration_secs"].as_f64().unwrap() - 0.99).abs() < 1e-9);
    assert_eq!(v["topics"]["/joint_states"]["message_count"], 100);
    assert_eq!(v["topics"]["/tf"]["message_count"], 50);
    assert_eq!(v["topics"]["/tf"]["schema_name"], "tf2_msgs/msg/TFMessage");
    let rate = v["topics"]["/joint_states"]["rate_hz"].as_f64().unwrap();
    assert!((rate - 100.0 / 0.99).abs() < 1e-6, "{rate}");
    assert_eq!(v["metadata"][0]["name"], "rosbag2");
    assert_eq!(
        v["metadata"][0]["entries"]["serialized_metadata"]["shortened"],
        true
    );
    assert_eq!(v["compression"]["zstd"], 1);
    assert_eq!(v["chunk_count"], 1);
    // Compare needs no graspcue metadata either.
    let (code, out, err) = graspcue(&["compare", &p, &p]);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn golden_check_passes_on_the_shipped_golden_logs() {
    let (code, out, err) = graspcue(&["golden", "check", "datasets/golden"]);
    assert_eq!(code, 0, "{out}{err}");
    let mut files: Vec<String> = std::fs::read_dir("datasets/golden")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .map(|p| p.display().to_string())
        .collect();
    files.sort();
    assert_eq!(files.len(), 4);
    for f in &files {
        assert!(out.contains(&format!("{f}: ok")), "{f} not ok:\n{out}");
    }
    assert!(out.contains("golden check: 4 logs ok"), "{out}");
}

#[test]
fn golden_check_names_a_log_whose_scenario_was_edited() {
    let dir = scratch("golden-edited");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let src = golden("task2-grasps.mcap");
    // An intact copy, and one whose scenario metadata was edited after recording.
    std::fs::copy(&src, dir.join("a-intact.mcap")).unwrap();
    let mut contents = read_file(&src).unwrap();
    let sc = contents
        .metadata
        .iter_mut()
        .find(|m| m.name == "scenario")
        .unwrap();
    sc.entries
        .get_mut("text")
        .unwrap()
        .push_str("\n# edited after recording\n");
    let edited = dir.join("b-edited.mcap");
    write_contents(&contents, &edited, &WriterOptions::default()).unwrap();
    let (code, out, err) = graspcue(&["golden", "check", &dir.display().to_string()]);
    assert_eq!(code, 3, "{out}{err}");
    let intact = dir.join("a-intact.mcap").display().to_string();
    assert!(out.contains(&format!("{intact}: ok")), "{out}");
    let line = out
        .lines()
        .find(|l| l.starts_with(&edited.display().to_string()))
        .unwrap_or_else(|| panic!("no line for the edited log:\n{out}"));
    assert!(line.contains("DIFFERS"), "{line}");
    // The re-recording attaches the scenario text of the metadata: the attachment now differs.
    assert!(line.contains("attachment task2.toml.data"), "{line}");
    assert!(err.contains("b-edited.mcap"), "{err}");
    assert!(!err.contains("a-intact.mcap"), "{err}");
}

#[test]
fn bad_arguments_exit_2() {
    let p = golden("task2-grasps.mcap");
    for args in [
        vec!["compare", p.as_str()],
        vec!["compare", p.as_str(), p.as_str(), "--tolerance", "abc"],
        vec!["compare", p.as_str(), p.as_str(), "--tolerance", "nan"],
        vec!["compare", p.as_str(), p.as_str(), "--tolerance=-1"],
        vec![
            "compare",
            p.as_str(),
            p.as_str(),
            "--topics",
            "/no_such_topic",
        ],
        vec!["compare", p.as_str(), p.as_str(), "--topics", ""],
        vec!["info"],
        vec!["info", p.as_str(), "--bogus"],
        vec!["golden"],
        vec!["golden", "frobnicate"],
    ] {
        let (code, out, err) = graspcue(&args);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
    }
}

#[test]
fn a_missing_file_exits_1_with_one_line_naming_it() {
    let p = golden("task2-grasps.mcap");
    let missing = scratch("no-such-log.mcap").display().to_string();
    for args in [
        vec!["compare", missing.as_str(), p.as_str()],
        vec!["compare", p.as_str(), missing.as_str()],
        vec!["info", missing.as_str()],
    ] {
        let (code, out, err) = graspcue(&args);
        assert_eq!(code, 1, "{args:?}: {out}{err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(&missing), "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}: {out}");
    }
    let missing_dir = scratch("no-such-dir").display().to_string();
    let (code, _, err) = graspcue(&["golden", "check", &missing_dir]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(&missing_dir), "{err}");
}
