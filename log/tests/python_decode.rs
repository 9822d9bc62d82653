//! A file we write is decoded by the Python `mcap` + `mcap-ros2-support` packages from the
//! schemas in the file alone; every field of every message, the metadata, the attachments and
//! the channels' QoS metadata are compared with what was written.
//!
//! Needs `python3` (or `$GRASPCUE_PYTHON`) with `pip install mcap mcap-ros2-support`; the test
//! fails, with that instruction, when they are missing.

mod common;
#[path = "../../tests/common/flat.rs"]
mod flat;

use std::path::PathBuf;
use std::process::Command;

use flat::{first_difference, flatten, hex, ours};
use graspcue_log::mcap_write::{
    Compression, LogWriter, RunMetadata, WriterOptions, QOS_METADATA_KEY,
};
use graspcue_log::msgs::Decoded;
use graspcue_log::topics::{self, Durability};
use serde_json::Value;

fn python() -> String {
    std::env::var("GRASPCUE_PYTHON").unwrap_or_else(|_| "python3".to_owned())
}

fn run_python(file: &std::path::Path) -> Vec<Value> {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/decode_mcap.py");
    let out = Command::new(python())
        .arg(&script)
        .arg(file)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run {} ({e}): this test needs Python 3 with the packages mcap and \
                 mcap-ros2-support (pip install mcap mcap-ros2-support)",
                python()
            )
        });
    assert!(
        out.status.success(),
        "{} {} failed ({}): this test needs Python 3 with the packages mcap and \
         mcap-ros2-support (pip install mcap mcap-ros2-support)\nstderr:\n{}",
        python(),
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect()
}

struct Written {
    topic: String,
    log_time: u64,
    msg: Decoded,
}

fn write_all_types(path: &std::path::Path, compression: Compression) -> Vec<Written> {
    let mut opts = WriterOptions::with_compression(compression);
    opts.chunk_size = 2048; // several chunks
    let mut w = LogWriter::create(path, &opts).unwrap();
    let mut run = RunMetadata {
        seed: 42,
        policy: "P7".into(),
        tool_version: "0.1.0-test".into(),
        ..Default::default()
    };
    run.extra.insert("task".into(), "II".into());
    w.write_run_metadata(&run).unwrap();
    w.write_scenario_metadata("task2.toml", "[scene]\nname = \"task2\"\n")
        .unwrap();
    w.attach_scenario("task2.toml", "[scene]\nname = \"task2\"\n")
        .unwrap();
    let mut written = Vec::new();
    for (i, msg) in common::samples(11).into_iter().enumerate() {
        let topic = common::topic_for(&msg);
        let dur = topics::topic_info(&topic)
            .map(|t| t.durability)
            .unwrap_or(Durability::Volatile);
        let t = 1_000_000_000 + i as u64 * 1_000_003;
        w.write_decoded(&topic, dur, t, t + 7, &msg).unwrap();
        written.push(Written {
            topic,
            log_time: t,
            msg,
        });
    }
    // A typed write on a series topic too.
    let series = Decoded::from(graspcue_log::msgs::Float64MultiArray::series(
        "cost_h",
        vec![0.125],
    ));
    if let Decoded::Float64MultiArray(m) = &series {
        w.write(&topics::series("cost_h"), 5_000_000_000, m)
            .unwrap();
    }
    written.push(Written {
        topic: "/series/cost_h".into(),
        log_time: 5_000_000_000,
        msg: series,
    });
    w.finish().unwrap();
    written
}

fn check(compression: Compression) {
    let dir = std::env::temp_dir().join(format!(
        "graspcue-log-python-{}-{:?}",
        std::process::id(),
        compression
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("all_types.mcap");
    let written = write_all_types(&path, compression);
    let lines = run_python(&path);

    let summary = lines
        .iter()
        .find(|l| l["kind"] == "summary")
        .expect("summary");
    assert_eq!(summary["profile"], "ros2");
    assert_eq!(
        summary["message_count"].as_u64(),
        Some(written.len() as u64)
    );
    assert!(summary["chunk_count"].as_u64().unwrap() > 1);

    // Channels: schema encoding, message encoding and QoS metadata.
    for c in lines.iter().filter(|l| l["kind"] == "channel") {
        assert_eq!(c["message_encoding"], "cdr");
        assert_eq!(c["schema_encoding"], "ros2msg");
        let qos = c["metadata"][QOS_METADATA_KEY]
            .as_str()
            .expect("QoS metadata");
        let topic = c["topic"].as_str().unwrap();
        let latched =
            topics::topic_info(topic).is_some_and(|t| t.durability == Durability::TransientLocal);
        assert!(
            qos.contains(if latched {
                "durability: 1"
            } else {
                "durability: 2"
            }),
            "{topic}: {qos}"
        );
    }

    let md: Vec<&Value> = lines.iter().filter(|l| l["kind"] == "metadata").collect();
    assert_eq!(md.len(), 2);
    let run = md.iter().find(|m| m["name"] == "graspcue").unwrap();
    assert_eq!(run["entries"]["seed"], "42");
    assert_eq!(run["entries"]["policy"], "P7");
    assert_eq!(run["entries"]["tool_version"], "0.1.0-test");
    assert_eq!(run["entries"]["task"], "II");
    let sc = md.iter().find(|m| m["name"] == "scenario").unwrap();
    assert_eq!(sc["entries"]["text"], "[scene]\nname = \"task2\"\n");

    let att: Vec<&Value> = lines.iter().filter(|l| l["kind"] == "attachment").collect();
    assert_eq!(att.len(), 1);
    assert_eq!(att[0]["name"], "task2.toml");
    assert_eq!(att[0]["media_type"], "application/toml");
    assert_eq!(
        hex(att[0]["data"]["$bytes"].as_str().unwrap()),
        b"[scene]\nname = \"task2\"\n"
    );

    let msgs: Vec<&Value> = lines.iter().filter(|l| l["kind"] == "message").collect();
    assert_eq!(msgs.len(), written.len());
    for (w, m) in written.iter().zip(&msgs) {
        assert_eq!(m["topic"], w.topic.as_str());
        assert_eq!(m["schema"], w.msg.type_name());
        assert_eq!(m["log_time"].as_u64(), Some(w.log_time));
        let theirs = flatten(&m["fields"]);
        let mine = ours(&w.msg);
        assert_eq!(
            first_difference(&mine, &theirs),
            None,
            "{} on {}",
            w.msg.type_name(),
            w.topic
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn python_mcap_ros2_decodes_every_type_zstd() {
    check(Compression::Zstd);
}

#[test]
fn python_mcap_ros2_decodes_every_type_lz4_and_none() {
    check(Compression::Lz4);
    check(Compression::None);
}
