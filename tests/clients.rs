//! Real clients on every kind of log we write (issue 12.1): a grasp log, trial logs of every law
//! family (P1 no cues, P2 HG-1, P7 HG-2, P8/P9 guidance; Tasks I, II and the clutter scene)
//! and an offline cues log (`graspcue cues`, no master).
//!
//! - Python `mcap` + `mcap-ros2-support` and Foxglove's decoders (`@mcap/core`,
//!   `@foxglove/rosmsg2-serialization`) decode every message from the schemas in the file, and
//!   every field of every message equals ours, bit for bit (floats by their bits), with the
//!   same topic and log time in the same order.
//! - Rerun's own MCAP importer (`rerun mcap convert`) reads each log and `rerun rrd verify`
//!   accepts the result; our own `.rrd` of each log (`graspcue rerun --save`) verifies with the
//!   `rerun` CLI of the crate's version.
//!
//! The readers come from `scripts/test` (a venv with the Python packages and `rerun-sdk`,
//! `npm ci --prefix tests/foxglove`); a missing one fails the test with that instruction.

mod common;
#[path = "common/flat.rs"]
mod flat;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use common::{graspcue, rerun_imports, scenario_path};
use flat::{first_difference, flatten, ours};
use graspcue_log::mcap_read::{read_file, LogContents};
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("graspcue-clients-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Every kind of log: (what it is, its path). The golden logs, plus trials recorded here for
/// the laws and device no golden log covers, plus an offline cues log.
fn logs() -> &'static [(String, PathBuf)] {
    static LOGS: OnceLock<Vec<(String, PathBuf)>> = OnceLock::new();
    LOGS.get_or_init(|| {
        let golden = root().join("datasets/golden");
        let mut logs = vec![
            ("grasp log".to_owned(), golden.join("task2-grasps.mcap")),
            (
                "trial P7, Panda master".to_owned(),
                golden.join("task1-p7-seed18.mcap"),
            ),
            ("trial P1".to_owned(), golden.join("task2-p1-seed2.mcap")),
            (
                "trial P2 (HG-1)".to_owned(),
                golden.join("task2-p2-seed6.mcap"),
            ),
        ];
        let dir = scratch();
        for (what, scenario, policy) in [
            ("trial P8, clutter", "clutter.toml", "P8"),
            ("trial P9", "task2.toml", "P9"),
        ] {
            let out = dir.join(format!("{policy}.mcap"));
            let (code, stdout, stderr) = graspcue(&[
                "record",
                "--scenario",
                &scenario_path(scenario),
                "--policy",
                policy,
                "--seed",
                "3",
                "--out",
                &s(&out),
            ]);
            assert_eq!(code, 0, "record {policy}: {stdout}{stderr}");
            logs.push((what.to_owned(), out));
        }
        let cues = dir.join("cues-p7.mcap");
        let (code, stdout, stderr) = graspcue(&[
            "cues",
            "--scenario",
            &scenario_path("task2.toml"),
            &s(&golden.join("task2-p1-seed2.mcap")),
            "--joint-states",
            "/slave/joint_states",
            "--policy",
            "P7",
            "--seed",
            "2",
            "--out",
            &s(&cues),
        ]);
        assert_eq!(code, 0, "cues: {stdout}{stderr}");
        logs.push(("offline cues P7 (no master)".to_owned(), cues));
        logs
    })
}

/// Run a reader; its stdout as JSON lines. Fails with the install instruction when the reader
/// cannot run.
fn json_lines(program: &str, args: &[&Path], install: &str) -> Vec<Value> {
    let out = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {program} ({e}): {install}"));
    assert!(
        out.status.success(),
        "{program} {:?} failed ({}): {install}\n{}",
        args,
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect()
}

/// Messages of another reader (topic, log time, fields) against ours, in log-time order:
/// the same count and, message by message, the same topic, time and every field.
fn check_messages(what: &str, reader: &str, log: &LogContents, theirs: &[&Value]) {
    assert_eq!(
        theirs.len(),
        log.messages.len(),
        "{what}: {reader} decoded {} messages, we read {}",
        theirs.len(),
        log.messages.len()
    );
    let mut per_schema = BTreeMap::<String, usize>::new();
    for (i, (m, t)) in log.messages.iter().zip(theirs).enumerate() {
        let topic = log.topic_of(m);
        let decoded = log
            .decode(m)
            .unwrap_or_else(|e| panic!("{what}: we cannot decode message {i} on {topic}: {e}"));
        assert_eq!(t["topic"], topic, "{what}: {reader}, message {i}");
        let time: u64 = match &t["log_time"] {
            Value::String(x) => x.parse().unwrap(),
            v => v.as_u64().unwrap(),
        };
        assert_eq!(time, m.log_time, "{what}: {reader}, message {i} on {topic}");
        assert_eq!(
            t["schema"],
            decoded.type_name(),
            "{what}: {reader}, message {i}"
        );
        let difference = first_difference(&ours(&decoded), &flatten(&t["fields"]));
        assert_eq!(
            difference, None,
            "{what}: {reader}, message {i} on {topic} at {} ns",
            m.log_time
        );
        *per_schema
            .entry(decoded.type_name().to_owned())
            .or_default() += 1;
    }
    assert!(!per_schema.is_empty(), "{what}: no messages");
}

fn python() -> String {
    std::env::var("GRASPCUE_PYTHON").unwrap_or_else(|_| "python3".to_owned())
}

#[test]
fn python_mcap_ros2_decodes_every_field_of_every_kind_of_log() {
    let script = root().join("log/tests/python/decode_mcap.py");
    for (what, path) in logs() {
        let lines = json_lines(
            &python(),
            &[&script, path],
            "needs Python 3 with mcap and mcap-ros2-support (scripts/test installs them)",
        );
        let log = read_file(path).unwrap();
        assert!(log.damage.is_empty(), "{what}: {}", log.damage);
        let summary = lines.iter().find(|l| l["kind"] == "summary").unwrap();
        assert_eq!(summary["profile"], "ros2", "{what}");
        assert_eq!(
            summary["message_count"].as_u64(),
            Some(log.messages.len() as u64),
            "{what}: summary statistics"
        );
        let messages: Vec<&Value> = lines.iter().filter(|l| l["kind"] == "message").collect();
        check_messages(what, "Python mcap-ros2", &log, &messages);
        // Metadata and attachments, entry by entry.
        let metadata: Vec<&Value> = lines.iter().filter(|l| l["kind"] == "metadata").collect();
        assert_eq!(
            metadata.len(),
            log.metadata.len(),
            "{what}: metadata records"
        );
        for (theirs, md) in metadata.iter().zip(&log.metadata) {
            assert_eq!(theirs["name"], md.name.as_str(), "{what}");
            let entries: BTreeMap<String, String> =
                serde_json::from_value(theirs["entries"].clone()).unwrap();
            assert_eq!(entries, md.entries, "{what}: metadata {}", md.name);
        }
        let attachments: Vec<&Value> = lines.iter().filter(|l| l["kind"] == "attachment").collect();
        assert_eq!(attachments.len(), log.attachments.len(), "{what}");
        for (theirs, a) in attachments.iter().zip(&log.attachments) {
            assert_eq!(theirs["name"], a.name.as_str(), "{what}");
            assert_eq!(
                flat::hex(theirs["data"]["$bytes"].as_str().unwrap()),
                a.data,
                "{what}: attachment {}",
                a.name
            );
        }
    }
}

#[test]
fn foxglove_decodes_every_field_of_every_kind_of_log() {
    let script = root().join("tests/foxglove/fields.mjs");
    for (what, path) in logs() {
        let lines = json_lines(
            "node",
            &[&script, path],
            "needs node and `npm ci --prefix tests/foxglove` (scripts/test does it)",
        );
        let log = read_file(path).unwrap();
        let summary = lines.last().unwrap();
        assert_eq!(
            summary["summary"]["channels"].as_u64(),
            Some(log.channels.len() as u64),
            "{what}: channels"
        );
        let messages: Vec<&Value> = lines.iter().filter(|l| l.get("fields").is_some()).collect();
        check_messages(what, "Foxglove", &log, &messages);
    }
}

#[test]
fn rerun_imports_every_kind_of_log_and_our_rrd_of_each_verifies() {
    let dir = scratch();
    let rerun = std::env::var("GRASPCUE_RERUN").unwrap_or_else(|_| "rerun".into());
    for (i, (what, path)) in logs().iter().enumerate() {
        let log = read_file(path).unwrap();
        // Rerun names what it imported; every one of these topics the log has must be there.
        let entities: Vec<&str> = [
            "/tf",
            "/cue",
            "/slave/joint_states",
            "/camera/points",
            "/grasps/ranking",
        ]
        .into_iter()
        .filter(|t| log.messages_on(t).next().is_some())
        .collect();
        assert!(entities.len() >= 2, "{what}: {entities:?}");
        rerun_imports(path, &dir.join(format!("imported-{i}.rrd")), &[], &entities);

        let ours = dir.join(format!("ours-{i}.rrd"));
        let (code, stdout, stderr) = graspcue(&["rerun", &s(path), "--save", &s(&ours)]);
        assert_eq!(code, 0, "{what}: graspcue rerun: {stdout}{stderr}");
        let verify = Command::new(&rerun)
            .args(["rrd", "verify", &s(&ours)])
            .env("RERUN_ANALYTICS", "0")
            .output()
            .unwrap_or_else(|e| panic!("`{rerun}` must be installed (scripts/test): {e}"));
        assert!(
            verify.status.success(),
            "{what}: rerun rrd verify of our .rrd: {}",
            String::from_utf8_lossy(&verify.stderr)
        );
    }
}
