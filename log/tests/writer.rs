//! The writer: compressions, strict read-back, QoS metadata, metadata and attachments, sim-time
//! stamps, bounded buffering, finishing on drop, crash recovery, the grasp log helper, and the
//! canonical dump.

mod common;

use graspcue_log::dump::{dump, dump_to_string, format_time};
use graspcue_log::fields::format_float;
use graspcue_log::grasp_log::{write_grasp_log, GraspLogInput, ScenarioFile};
use graspcue_log::mcap_read::{read_file, DamageKind};
use graspcue_log::mcap_write::{
    Compression, LogWriter, RunMetadata, WriterOptions, BACKGROUND_BATCH_BYTES,
    BACKGROUND_QUEUE_BATCHES, FILE_BUFFER_BYTES, QOS_METADATA_KEY,
};
use graspcue_log::msgs::*;
use graspcue_log::topics::{self, Topic};
use graspcue_log::LogError;
use rand::Rng;

fn write_ticks(w: &mut LogWriter, n: usize, seed: u64) -> Vec<(u64, Cue)> {
    let r = &mut common::rng(seed);
    let mut out = Vec::new();
    for i in 0..n {
        let t = i as u64 * 1_000_000; // 1 kHz sim time
        let cue = common::cue(r);
        w.write(&topics::CUE, t, &cue).unwrap();
        let js = common::joint_state(r, 7);
        w.write(&topics::SLAVE_JOINT_STATES, t, &js).unwrap();
        w.write(
            &topics::series("f"),
            t,
            &Float64MultiArray::series("f", vec![cue.f]),
        )
        .unwrap();
        out.push((t, cue));
    }
    out
}

#[test]
fn every_compression_reads_back_strictly_and_robustly() {
    let dir = common::temp_dir("compressions");
    for (compression, name) in [
        (Compression::None, ""),
        (Compression::Lz4, "lz4"),
        (Compression::Zstd, "zstd"),
    ] {
        let path = dir.join(format!("c{name}.mcap"));
        let mut opts = WriterOptions::with_compression(compression);
        opts.chunk_size = 16 * 1024;
        let mut w = LogWriter::create(&path, &opts).unwrap();
        w.write_run_metadata(&RunMetadata {
            seed: 7,
            policy: "P2".into(),
            tool_version: "t".into(),
            ..Default::default()
        })
        .unwrap();
        w.attach_scenario("s.toml", "a = 1\n").unwrap();
        let cues = write_ticks(&mut w, 300, 1);
        let summary = w.finish().unwrap();
        assert_eq!(summary.message_count, 900);
        assert!(summary.chunk_count > 3, "{summary:?}");
        assert_eq!(summary.metadata_count, 1);
        assert_eq!(summary.attachment_count, 1);
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(summary.file_bytes, bytes.len() as u64);

        // Strict: the mcap crate with CRC validation, and its summary.
        let (msgs, s) = common::strict_read(&bytes);
        assert_eq!(msgs.len(), 900);
        let stats = s.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, 900);
        assert_eq!(stats.chunk_count as usize, s.chunk_indexes.len());
        assert!(s.chunk_indexes.iter().all(|c| c.compression == name));
        // Message indexes after every chunk, for each of its channels.
        assert!(s
            .chunk_indexes
            .iter()
            .all(|c| c.message_index_offsets.len() == 3 && c.message_index_length > 0));
        assert_eq!(s.attachment_indexes.len(), 1);
        assert_eq!(s.metadata_indexes.len(), 1);
        for m in &msgs {
            assert_eq!(m.channel.message_encoding, "cdr");
            let schema = m.channel.schema.as_ref().unwrap();
            assert_eq!(schema.encoding, "ros2msg");
            assert_eq!(m.log_time, m.publish_time);
            assert!(m.channel.metadata.contains_key(QOS_METADATA_KEY));
        }

        // Ours: no damage, same messages in log-time order.
        let c = read_file(&path).unwrap();
        assert!(c.damage.is_empty(), "{}", c.damage);
        assert_eq!(c.profile.as_deref(), Some("ros2"));
        assert_eq!(c.messages.len(), 900);
        assert!(c
            .messages
            .windows(2)
            .all(|w| w[0].log_time <= w[1].log_time));
        let got = c.typed(&topics::CUE);
        assert_eq!(got.len(), cues.len());
        for ((t, r), (t0, cue)) in got.iter().zip(&cues) {
            assert_eq!(t, t0);
            assert_eq!(r.as_ref().unwrap(), cue);
        }
        let (decoded, errors) = c.decode_all();
        assert!(errors.is_empty());
        assert_eq!(decoded.len(), 900);
        assert!(c.schema_mismatches().is_empty());
        assert_eq!(
            c.metadata_named("graspcue").unwrap().entries["policy"],
            "P2"
        );
        assert_eq!(c.attachments[0].data, b"a = 1\n");
        assert_eq!(c.attachments[0].media_type, "application/toml");
    }
}

#[test]
fn latched_topics_offer_transient_local() {
    let dir = common::temp_dir("qos");
    let path = dir.join("q.mcap");
    let mut w = LogWriter::create(&path, &WriterOptions::default()).unwrap();
    w.write(
        &topics::ROBOT_DESCRIPTION,
        0,
        &StringMsg {
            data: "<robot/>".into(),
        },
    )
    .unwrap();
    w.write(&topics::TF, 0, &TFMessage::default()).unwrap();
    w.finish().unwrap();
    let c = read_file(&path).unwrap();
    let qos = |topic: &str| {
        c.channels
            .values()
            .find(|ch| ch.topic == topic)
            .unwrap()
            .metadata[QOS_METADATA_KEY]
            .clone()
    };
    let latched = qos("/robot_description");
    assert!(latched.starts_with("- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n"));
    assert!(latched.contains("avoid_ros_namespace_conventions: false"));
    assert!(qos("/tf").contains("durability: 2"));
}

#[test]
fn a_topic_keeps_its_type() {
    let dir = common::temp_dir("types");
    let mut w = LogWriter::create(dir.join("t.mcap"), &WriterOptions::default()).unwrap();
    let a: Topic<Cue> = Topic::new("/x");
    let b: Topic<Cost> = Topic::new("/x");
    w.write(&a, 0, &Cue::default()).unwrap();
    let e = w.write(&b, 1, &Cost::default()).unwrap_err();
    assert!(matches!(e, LogError::TopicTypeMismatch { .. }), "{e}");
    assert!(e.to_string().contains("/x"), "{e}");
    w.finish().unwrap();
}

/// The writer streams chunks into the file as they fill: what it holds back never exceeds a
/// chunk (plus the file buffer, and with the background thread the batches in flight),
/// however many messages are written. Payloads are random bytes, which no compressor shrinks,
/// so the bytes reaching the file track the bytes written.
#[test]
fn buffering_stays_below_a_chunk() {
    let dir = common::temp_dir("memory");
    let chunk = 64 * 1024u64;
    for (compression, background) in [Compression::None, Compression::Zstd, Compression::Lz4]
        .into_iter()
        .flat_map(|c| [(c, false), (c, true)])
    {
        let path = dir.join(format!("{compression:?}-{background}.mcap"));
        let mut opts = WriterOptions::with_compression(compression);
        opts.chunk_size = chunk;
        opts.background = background;
        // The batch being filled, the queue's, the one the thread writes, each up to a
        // message (1 kB here) over the batch size.
        let in_flight = if background {
            (BACKGROUND_QUEUE_BATCHES as u64 + 2) * (BACKGROUND_BATCH_BYTES as u64 + 1100)
        } else {
            0
        };
        let mut w = LogWriter::create(&path, &opts).unwrap();
        let topic: Topic<MeshFile> = Topic::new("/blob");
        let r = &mut common::rng(9);
        let mut max_lag = 0u64;
        for i in 0..6000u64 {
            let data: Vec<u8> = (0..1000).map(|_| r.random()).collect();
            w.write(
                &topic,
                i,
                &MeshFile {
                    filename: String::new(),
                    data,
                },
            )
            .unwrap();
            let lag = w.message_bytes().saturating_sub(w.bytes_written());
            max_lag = max_lag.max(lag);
        }
        assert!(w.message_bytes() >= 6_000_000);
        assert!(
            max_lag <= chunk + FILE_BUFFER_BYTES as u64 + in_flight,
            "{compression:?} (background {background}): {max_lag} bytes held back"
        );
        assert!(
            w.bytes_written() > 5_000_000,
            "{compression:?}: file did not grow while writing"
        );
        w.finish().unwrap();
    }
}

#[test]
fn dropping_an_unfinished_writer_finishes_the_file() {
    let dir = common::temp_dir("drop");
    let path = dir.join("d.mcap");
    {
        let mut w = LogWriter::create(&path, &WriterOptions::default()).unwrap();
        write_ticks(&mut w, 50, 2);
        // No finish(): dropped here, e.g. by an early return or a panic unwinding.
    }
    let bytes = std::fs::read(&path).unwrap();
    let (msgs, summary) = common::strict_read(&bytes);
    assert_eq!(msgs.len(), 150);
    assert_eq!(summary.stats.unwrap().message_count, 150);
    assert!(read_file(&path).unwrap().damage.is_empty());
}

/// A recorder that dies without unwinding (simulated with `mem::forget`, which skips every
/// destructor, so even the file buffer is not flushed) leaves every chunk closed so far
/// readable.
#[test]
fn a_dead_recorder_leaves_its_completed_chunks_readable() {
    let dir = common::temp_dir("dead");
    let path = dir.join("dead.mcap");
    // Chunks only close on flush().
    let opts = WriterOptions {
        chunk_size: 1 << 30,
        ..Default::default()
    };
    let mut w = LogWriter::create(&path, &opts).unwrap();
    let first = write_ticks(&mut w, 40, 3);
    w.flush().unwrap(); // checkpoint: closes the chunk
    write_ticks(&mut w, 40, 4);
    std::mem::forget(w);
    let c = read_file(&path).unwrap();
    assert_eq!(c.messages.len(), 120, "{}", c.damage);
    let got = c.typed(&topics::CUE);
    assert_eq!(got.len(), first.len());
    for ((_, r), (_, cue)) in got.iter().zip(&first) {
        assert_eq!(r.as_ref().unwrap(), cue);
    }
    assert!(!c.damage.is_empty());
    assert!(c
        .damage
        .items
        .iter()
        .any(|d| matches!(d.kind, DamageKind::MissingSummary)));
}

#[test]
fn grasp_log_helper_writes_a_complete_log() {
    let dir = common::temp_dir("grasp");
    let path = dir.join("grasps.mcap");
    let r = &mut common::rng(5);
    let ranking = GraspRanking {
        header: Header::new(0, "panda_link0"),
        candidates: (0..4).map(|i| common::candidate(r, i)).collect(),
        raw_candidate_count: 122_604,
    };
    let input = GraspLogInput {
        urdf: "<robot name=\"panda\"/>".into(),
        static_transforms: vec![common::transform_stamped(r, "world", "panda_link0")],
        transforms: Some(TFMessage {
            transforms: vec![common::transform_stamped(r, "panda_link0", "panda_link1")],
        }),
        scene: MarkerArray {
            markers: vec![common::marker(r, 0)],
        },
        cloud: common::cloud(r, 100),
        candidates: PoseArray {
            header: Header::new(0, "panda_link0"),
            poses: ranking.candidates.iter().map(|c| c.pose_base).collect(),
        },
        ranking,
        run: RunMetadata {
            seed: 1,
            policy: String::new(),
            tool_version: "x".into(),
            ..Default::default()
        },
        scenario: Some(ScenarioFile {
            name: "task1.toml".into(),
            text: "[task]\n".into(),
        }),
        stamp_nanos: 0,
    };
    let s = write_grasp_log(&path, &input).unwrap();
    assert_eq!(s.message_count, 7);
    let bytes = std::fs::read(&path).unwrap();
    common::strict_read(&bytes);
    let c = read_file(&path).unwrap();
    assert!(c.damage.is_empty(), "{}", c.damage);
    let topics_in: Vec<&str> = c.messages.iter().map(|m| c.topic_of(m)).collect();
    assert_eq!(
        topics_in,
        [
            "/robot_description",
            "/tf_static",
            "/tf",
            "/scene/markers",
            "/camera/points",
            "/grasps/candidates",
            "/grasps/ranking"
        ]
    );
    assert_eq!(
        c.typed(&topics::GRASP_RANKING)[0].1.as_ref().unwrap(),
        &input.ranking
    );
    assert_eq!(
        c.typed(&topics::CAMERA_POINTS)[0].1.as_ref().unwrap(),
        &input.cloud
    );
    assert_eq!(
        c.typed(&topics::ROBOT_DESCRIPTION)[0]
            .1
            .as_ref()
            .unwrap()
            .data,
        input.urdf
    );
    assert_eq!(
        c.metadata_named("scenario").unwrap().entries["text"],
        "[task]\n"
    );
    assert_eq!(c.attachments.len(), 1);
}

#[test]
fn dump_is_canonical() {
    assert_eq!(format_float(-0.0), "0.000000");
    assert_eq!(format_float(-0.0000001), "0.000000");
    assert_eq!(format_float(-0.5), "-0.500000");
    assert_eq!(format_float(f64::NAN), "nan");
    assert_eq!(format_time(1_250_000_001), "1.250000001");

    let dir = common::temp_dir("dump");
    let path = dir.join("d.mcap");
    let mut w = LogWriter::create(&path, &WriterOptions::default()).unwrap();
    w.write_metadata(
        "zeta",
        &[
            ("b".to_owned(), "2".to_owned()),
            ("a".to_owned(), "1".to_owned()),
        ]
        .into(),
    )
    .unwrap();
    w.write_run_metadata(&RunMetadata {
        seed: 3,
        policy: "P1".into(),
        tool_version: "v".into(),
        ..Default::default()
    })
    .unwrap();
    w.attach("b.txt", "text/plain", 5, b"bee").unwrap();
    w.attach("a.txt", "text/plain", 9, b"ay").unwrap();
    w.write(
        &topics::CUE_WRENCH,
        2_000_000_000,
        &WrenchStamped {
            header: Header::new(2_000_000_000, "panda_hand"),
            wrench: Wrench {
                force: Vector3::new(-0.0, 1.0 / 3.0, -2.5),
                torque: Vector3::default(),
            },
        },
    )
    .unwrap();
    w.write(
        &topics::TRIAL_EVENTS,
        1_000_000_000,
        &TrialEvent {
            header: Header::new(1_000_000_000, ""),
            kind: "start".into(),
            detail: "say \"hi\"".into(),
            value: 0.0,
        },
    )
    .unwrap();
    w.finish().unwrap();

    let (text, report) = dump_to_string(path.as_path()).unwrap();
    assert!(report.is_empty());
    let again = dump_to_string(&path).unwrap().0;
    assert_eq!(text, again, "dump is deterministic");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "# graspcue-log dump v1");
    assert_eq!(lines[1], "profile \"ros2\"");
    assert!(lines[2].starts_with("channel /cue/wrench type=geometry_msgs/msg/WrenchStamped encoding=cdr offered_qos_profiles=\"- history: 1\\n"));
    assert!(lines[3].starts_with("channel /trial/events type=graspcue_msgs/msg/TrialEvent"));
    assert_eq!(
        lines[4],
        "metadata graspcue policy=\"P1\" seed=\"3\" tool_version=\"v\""
    );
    assert_eq!(lines[5], "metadata zeta a=\"1\" b=\"2\"");
    assert_eq!(lines[6], "attachment a.txt media_type=\"text/plain\" log_time=0.000000009 create_time=0.000000009 size=2 crc32=".to_owned() + &format!("{:08x}", crc32fast_hash(b"ay")));
    assert!(lines[7].starts_with("attachment b.txt "));
    assert_eq!(
        lines[8],
        "/trial/events 1.000000000 header.stamp.sec=1 header.stamp.nanosec=0 header.frame_id=\"\" kind=\"start\" detail=\"say \\\"hi\\\"\" value=0.000000"
    );
    assert_eq!(
        lines[9],
        "/cue/wrench 2.000000000 header.stamp.sec=2 header.stamp.nanosec=0 header.frame_id=\"panda_hand\" wrench.force.x=0.000000 wrench.force.y=0.333333 wrench.force.z=-2.500000 wrench.torque.x=0.000000 wrench.torque.y=0.000000 wrench.torque.z=0.000000"
    );
    assert_eq!(lines.len(), 10);

    // The same through a reader and bytes.
    let bytes = std::fs::read(&path).unwrap();
    let mut out = Vec::new();
    dump(graspcue_log::dump::FromReader(&bytes[..]), &mut out).unwrap();
    assert_eq!(String::from_utf8(out).unwrap(), text);
    assert_eq!(dump_to_string(&bytes).unwrap().0, text);

    // A damaged file dumps what survived and ends with its damage lines.
    let (cut, report) = dump_to_string(&bytes[..bytes.len() - 20]).unwrap();
    assert!(!report.is_empty());
    assert!(cut.lines().last().unwrap().starts_with("damage "), "{cut}");
    assert!(cut.contains("/cue/wrench 2.000000000"));
}

fn crc32fast_hash(b: &[u8]) -> u32 {
    // The dump's CRC is the standard CRC-32 (IEEE); computed here bit by bit to check it.
    let mut crc = !0u32;
    for &byte in b {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Same content, same bytes: no wall clock, single-threaded zstd.
#[test]
fn files_are_byte_identical_across_runs() {
    let dir = common::temp_dir("determinism");
    let write = |name: &str| {
        let path = dir.join(name);
        let mut w = LogWriter::create(&path, &WriterOptions::default()).unwrap();
        w.write_scenario_metadata("s.toml", "k = 2\n").unwrap();
        w.attach_scenario("s.toml", "k = 2\n").unwrap();
        write_ticks(&mut w, 400, 8);
        w.finish().unwrap();
        std::fs::read(&path).unwrap()
    };
    assert_eq!(write("a.mcap"), write("b.mcap"));
}

#[test]
fn errors_name_the_file_and_the_problem() {
    let dir = common::temp_dir("errors");
    let path = dir.join("no/such/dir/x.mcap");
    let e = LogWriter::create(&path, &WriterOptions::default()).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("no/such/dir/x.mcap") && text.contains("create"),
        "{text}"
    );
    let e = read_file(dir.join("missing.mcap")).unwrap_err();
    assert!(e.to_string().contains("missing.mcap"), "{e}");

    // A payload that does not decode names the type, topic and field.
    let path = dir.join("bad.mcap");
    let mut w = LogWriter::create(&path, &WriterOptions::default()).unwrap();
    let id = w
        .add_raw_channel(&graspcue_log::mcap_write::RawChannel {
            topic: "/cue".into(),
            schema_name: Cue::TYPE_NAME.into(),
            schema_encoding: "ros2msg".into(),
            schema_data: Cue::DEFINITION.as_bytes().to_vec(),
            message_encoding: "cdr".into(),
            metadata: Default::default(),
        })
        .unwrap();
    let mut bytes = Cue {
        policy: "P7".into(),
        ..Default::default()
    }
    .encode()
    .unwrap();
    bytes.truncate(100);
    w.write_raw(id, 0, 0, &bytes).unwrap();
    w.finish().unwrap();
    let c = read_file(&path).unwrap();
    let (ok, errors) = c.decode_all();
    assert!(ok.is_empty());
    let text = errors[0].to_string();
    assert!(
        text.contains("graspcue_msgs/msg/Cue")
            && text.contains("/cue")
            && text.contains("cue_shaped"),
        "{text}"
    );
    let (dump, _) = dump_to_string(&path).unwrap();
    assert!(
        dump.lines()
            .any(|l| l.starts_with("! /cue 0.000000000 decode error:")),
        "{dump}"
    );
}

/// The background thread writes the file the caller would have written inline, byte for byte:
/// channels registered as messages arrive, metadata, an attachment, a checkpoint, small
/// chunks (so chunks close mid-batch), every compression.
#[test]
fn the_background_thread_writes_the_inline_file_byte_for_byte() {
    let dir = common::temp_dir("background");
    for compression in [Compression::None, Compression::Zstd, Compression::Lz4] {
        let mut files = Vec::new();
        for background in [false, true] {
            let path = dir.join(format!("{compression:?}-{background}.mcap"));
            let mut opts = WriterOptions::with_compression(compression);
            opts.chunk_size = 8 * 1024;
            opts.background = background;
            let mut w = LogWriter::create(&path, &opts).unwrap();
            w.write_run_metadata(&RunMetadata {
                seed: 3,
                policy: "P7".into(),
                ..Default::default()
            })
            .unwrap();
            w.attach_scenario("s.toml", "name = \"s\"\n").unwrap();
            write_ticks(&mut w, 300, 5);
            w.flush().unwrap();
            w.write_scenario_metadata("s", "text").unwrap();
            write_ticks(&mut w, 700, 6);
            let summary = w.finish().unwrap();
            assert_eq!(summary.message_count, 3000);
            let bytes = std::fs::read(&path).unwrap();
            assert_eq!(summary.file_bytes, bytes.len() as u64);
            files.push(bytes);
        }
        assert!(files[0] == files[1], "{compression:?}: the files differ");
    }
}

/// A device that takes no bytes (`/dev/full`): both writers report the failure with the file
/// and what failed, then refuse further writes; neither panics.
#[test]
fn a_write_failure_is_reported_with_the_file_and_the_action() {
    let path = std::path::Path::new("/dev/full");
    if !path.exists() {
        return;
    }
    for background in [false, true] {
        let opts = WriterOptions {
            chunk_size: 4 * 1024,
            background,
            ..WriterOptions::default()
        };
        let mut w = LogWriter::create(path, &opts).unwrap();
        let r = &mut common::rng(1);
        let topic: Topic<MeshFile> = Topic::new("/blob");
        // Random payloads: the file buffer (256 kB) overflows after a few hundred messages.
        let failure = (0..5000u64).find_map(|i| {
            let data: Vec<u8> = (0..1000).map(|_| r.random()).collect();
            let msg = MeshFile {
                filename: String::new(),
                data,
            };
            w.write(&topic, i, &msg).err()
        });
        let e = match failure {
            Some(e) => e,
            None => w.finish().unwrap_err(),
        };
        let text = e.to_string();
        assert!(
            text.contains("/dev/full"),
            "background {background}: {text}"
        );
        assert!(
            text.contains("write message on /blob"),
            "background {background}: the topic named: {text}"
        );
    }
}

/// `LogContents::rewrite_first`: the picked message is changed in place (its record, times
/// and every other message kept, so the rewritten file differs from the original exactly
/// there); nothing picked is `None`; a message of the wrong type is an error naming the
/// type and the topic.
#[test]
fn rewrite_first_changes_exactly_the_picked_message() {
    let path = common::temp_dir("rewrite").join("src.mcap");
    let mut w = LogWriter::create(&path, &WriterOptions::default()).unwrap();
    let ticks = write_ticks(&mut w, 50, 7);
    w.finish().unwrap();
    let original = read_file(&path).unwrap();

    let mut contents = read_file(&path).unwrap();
    // The cue of the 30th tick, picked by its count on the topic.
    let when = contents
        .rewrite_first("/cue", |k, _: &Cue| k == 30, |c| c.f = -1.0)
        .unwrap();
    assert_eq!(when, Some(ticks[30].0));
    assert_eq!(contents.messages.len(), original.messages.len());
    let changed: Vec<usize> = (0..contents.messages.len())
        .filter(|&i| contents.messages[i] != original.messages[i])
        .collect();
    assert_eq!(changed.len(), 1, "one message changed: {changed:?}");
    let (a, b) = (
        &original.messages[changed[0]],
        &contents.messages[changed[0]],
    );
    assert_eq!(
        (a.channel_id, a.sequence, a.log_time, a.publish_time),
        (b.channel_id, b.sequence, b.log_time, b.publish_time)
    );
    let cue = Cue::decode(&b.data).unwrap();
    let expected = Cue {
        f: -1.0,
        ..ticks[30].1.clone()
    };
    assert_eq!(cue, expected);

    // Picked by content: the first cue whose f is below -0.5 is the one just changed.
    let again = contents
        .rewrite_first("/cue", |_, c: &Cue| c.f < -0.5, |c| c.f = 0.25)
        .unwrap();
    assert_eq!(again, Some(ticks[30].0));
    assert_eq!(
        contents
            .rewrite_first("/cue", |k, _: &Cue| k == 50, |_| {})
            .unwrap(),
        None,
        "50 cues: none has count 50"
    );
    assert_eq!(
        contents
            .rewrite_first("/no/such", |_, _: &Cue| true, |_| {})
            .unwrap(),
        None
    );
    let err = contents
        .rewrite_first("/cue", |_, _: &JointState| true, |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("sensor_msgs/msg/JointState") && err.contains("/cue"),
        "{err}"
    );
}
