//! The robust reader on damaged files: truncation at many offsets, random byte flips, inserted
//! garbage and zeroed regions never panic, return only intact messages, return every message of
//! every chunk the damage did not touch, and report what was lost; `recover` rewrites what
//! survived as a file the strict `mcap` reader accepts.

mod common;

use std::collections::HashMap;
use std::path::Path;

use graspcue_log::mcap_read::{read_bytes, read_file, recover, DamageKind, LogContents};
use graspcue_log::mcap_write::{Compression, LogWriter, RunMetadata, WriterOptions};
use graspcue_log::msgs::*;
use graspcue_log::topics;
use rand::Rng;

/// Identity of a message: topic, log time, payload.
type Key = (String, u64, Vec<u8>);

struct Reference {
    bytes: Vec<u8>,
    /// `(start, end)` byte range of each chunk, with its messages.
    chunks: Vec<(usize, usize, Vec<Key>)>,
    all: HashMap<Key, usize>,
    total: usize,
}

fn build(dir: &Path, compression: Compression, ticks: usize) -> Reference {
    let path = dir.join(format!("ref-{compression:?}.mcap"));
    let mut opts = WriterOptions::with_compression(compression);
    opts.chunk_size = 4096;
    let mut w = LogWriter::create(&path, &opts).unwrap();
    w.write_run_metadata(&RunMetadata {
        seed: 5,
        policy: "P7".into(),
        tool_version: "test".into(),
        ..Default::default()
    })
    .unwrap();
    w.write_scenario_metadata("t.toml", "x = 1\n").unwrap();
    w.attach_scenario("t.toml", "x = 1\n").unwrap();
    w.write(
        &topics::ROBOT_DESCRIPTION,
        0,
        &StringMsg {
            data: "<robot name=\"panda\"/>".into(),
        },
    )
    .unwrap();
    let r = &mut common::rng(17);
    for i in 0..ticks {
        let t = i as u64 * 1_000_000;
        w.write(&topics::CUE, t, &common::cue(r)).unwrap();
        w.write(&topics::MASTER_JOINT_STATES, t, &common::joint_state(r, 7))
            .unwrap();
        if i % 10 == 0 {
            w.write(
                &topics::TRIAL_EVENTS,
                t,
                &TrialEvent {
                    header: Header::new(t, ""),
                    kind: "retarget".into(),
                    detail: format!("{i}"),
                    value: 0.0,
                },
            )
            .unwrap();
        }
    }
    w.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let (msgs, summary) = common::strict_read(&bytes);
    let key = |m: &mcap::Message| (m.channel.topic.clone(), m.log_time, m.data.to_vec());
    let mut all = HashMap::new();
    for m in &msgs {
        *all.entry(key(m)).or_insert(0) += 1;
    }
    let chunks = summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let ms: Vec<Key> = summary
                .stream_chunk(&bytes, ci)
                .unwrap()
                .map(|m| key(&m.unwrap()))
                .collect();
            let start = ci.chunk_start_offset as usize;
            (start, start + ci.chunk_length as usize, ms)
        })
        .collect::<Vec<_>>();
    assert!(chunks.len() > 10, "{} chunks", chunks.len());
    Reference {
        bytes,
        chunks,
        all,
        total: msgs.len(),
    }
}

fn keys(c: &LogContents) -> HashMap<Key, usize> {
    let mut out = HashMap::new();
    for m in &c.messages {
        *out.entry((c.topic_of(m).to_owned(), m.log_time, m.data.clone()))
            .or_insert(0) += 1;
    }
    out
}

/// The checks every damaged read must pass. `intact` says which chunks (by index) the damage
/// left untouched.
fn check(reference: &Reference, c: &LogContents, intact: impl Fn(usize) -> bool, what: &str) {
    let got = keys(c);
    for (k, n) in &got {
        let have = reference.all.get(k).copied().unwrap_or(0);
        assert!(
            *n <= have,
            "{what}: returned a message that was not written: {} at {}",
            k.0,
            k.1
        );
    }
    // A message of an intact chunk may only go missing when its channel was defined nowhere
    // trustworthy: its chunk-level record in a damaged chunk, and the summary's copy in a
    // summary whose CRC fails (then not used: a flipped byte there would rename the topic).
    let untrusted_definition = c
        .damage
        .items
        .iter()
        .any(|d| matches!(d.kind, DamageKind::SummaryCrcMismatch { .. }))
        && c.damage
            .items
            .iter()
            .any(|d| matches!(d.kind, DamageKind::UnknownChannel { .. }));
    for (i, (_, _, ms)) in reference.chunks.iter().enumerate() {
        if intact(i) && !untrusted_definition {
            for k in ms {
                assert!(
                    got.contains_key(k),
                    "{what}: lost {} at {} of intact chunk {i}",
                    k.0,
                    k.1
                );
            }
        }
    }
    let (_, errors) = c.decode_all();
    assert!(errors.is_empty(), "{what}: {:?}", errors.first());
    let n: usize = got.values().sum();
    if n < reference.total {
        assert!(
            !c.damage.is_empty(),
            "{what}: lost {} messages without a report",
            reference.total - n
        );
        assert!(c.damage.to_string().len() > 10);
    }
}

#[test]
fn truncation_at_every_97_bytes() {
    let dir = common::temp_dir("truncate");
    for compression in [Compression::Zstd, Compression::None, Compression::Lz4] {
        let reference = build(&dir, compression, 250);
        let len = reference.bytes.len();
        let mut cuts: Vec<usize> = (0..len).step_by(97).collect();
        cuts.extend([1, 7, 8, 9, 17, len - 1, len - 8, len - 9]);
        for cut in cuts {
            let c = read_bytes(&reference.bytes[..cut]);
            let what = format!("{compression:?} cut at {cut} of {len}");
            check(&reference, &c, |i| reference.chunks[i].1 <= cut, &what);
            assert!(!c.damage.is_empty(), "{what}: truncation not reported");
            // A cut inside a chunk says so.
            if let Some((start, _, _)) = reference
                .chunks
                .iter()
                .find(|(s, e, _)| *s < cut && cut < *e)
            {
                let d = c
                    .damage
                    .items
                    .iter()
                    .find(|d| d.offset == *start as u64)
                    .unwrap_or_else(|| {
                        panic!("{what}: no damage at the cut chunk {start}: {}", c.damage)
                    });
                assert!(
                    matches!(d.kind, DamageKind::Truncated { opcode: 0x06, .. }),
                    "{what}: {d}"
                );
                assert!(
                    d.to_string()
                        .contains(&format!("file truncated at offset {cut}")),
                    "{d}"
                );
            }
        }
    }
}

#[test]
fn random_byte_flips() {
    let dir = common::temp_dir("flips");
    let mut rng = common::rng(2024);
    for compression in [Compression::Zstd, Compression::None] {
        let reference = build(&dir, compression, 200);
        let len = reference.bytes.len();
        for trial in 0..400 {
            let mut bytes = reference.bytes.clone();
            let n = rng.random_range(1..=4);
            let mut at = Vec::new();
            for _ in 0..n {
                let i = rng.random_range(0..len);
                bytes[i] ^= rng.random_range(1..=255u8);
                at.push(i);
            }
            let c = read_bytes(&bytes);
            let what = format!("{compression:?} trial {trial}: flips at {at:?}");
            check(
                &reference,
                &c,
                |i| {
                    let (s, e, _) = &reference.chunks[i];
                    !at.iter().any(|p| (s..e).contains(&p))
                },
                &what,
            );
            assert!(!c.damage.is_empty() || keys(&c) == reference.all, "{what}");
        }
    }
}

#[test]
fn inserted_garbage_and_zeroed_regions() {
    let dir = common::temp_dir("garbage");
    let mut rng = common::rng(77);
    let reference = build(&dir, Compression::Zstd, 200);
    let len = reference.bytes.len();
    for trial in 0..60 {
        let at = rng.random_range(9..len - 9);
        let n = rng.random_range(1..3000);
        // Inserted garbage: chunks before and after the insertion point are intact.
        let mut bytes = reference.bytes[..at].to_vec();
        bytes.extend((0..n).map(|_| rng.random::<u8>()));
        bytes.extend_from_slice(&reference.bytes[at..]);
        let c = read_bytes(&bytes);
        check(
            &reference,
            &c,
            |i| {
                let (s, e, _) = &reference.chunks[i];
                !(*s < at && at < *e)
            },
            &format!("{n} garbage bytes inserted at {at}"),
        );
        assert!(!c.damage.is_empty());
        // A zeroed region (a bad disk block).
        let mut bytes = reference.bytes.clone();
        let end = (at + n).min(len);
        bytes[at..end].fill(0);
        let c = read_bytes(&bytes);
        check(
            &reference,
            &c,
            |i| {
                let (s, e, _) = &reference.chunks[i];
                *e <= at || *s >= end
            },
            &format!("trial {trial}: zeroed {at}..{end}"),
        );
    }
}

#[test]
fn the_report_names_the_damage() {
    let dir = common::temp_dir("report");
    let reference = build(&dir, Compression::None, 120);
    // A flipped byte inside the records of an uncompressed chunk: CRC mismatch, and exactly that
    // chunk's messages lost.
    let (start, end, ms) = &reference.chunks[3];
    let mut bytes = reference.bytes.clone();
    bytes[(start + end) / 2] ^= 0x40;
    let c = read_bytes(&bytes);
    let d = c
        .damage
        .items
        .iter()
        .find(|d| d.offset == *start as u64)
        .expect("damage at the chunk");
    assert!(matches!(d.kind, DamageKind::ChunkCrcMismatch { .. }), "{d}");
    assert_eq!(d.messages_lost, Some(ms.len() as u64));
    assert!(
        d.to_string()
            .starts_with(&format!("chunk at offset {start}: CRC mismatch")),
        "{d}"
    );
    assert_eq!(c.messages.len(), reference.total - ms.len());
    assert_eq!(c.damage.messages_lost(), ms.len() as u64);
    // The summary still counts them.
    assert!(c.damage.items.iter().any(|d| matches!(
        d.kind,
        DamageKind::MessagesMissing { expected, .. } if expected as usize == reference.total
    )));

    // Cut right after the last chunk's message indexes: every message, but no summary.
    let data_end = {
        let last = reference.chunks.last().unwrap().1;
        // Skip the message index records (opcode 0x07) after the last chunk.
        let mut p = last;
        while reference.bytes[p] == 0x07 {
            let l = u64::from_le_bytes(reference.bytes[p + 1..p + 9].try_into().unwrap());
            p += 9 + l as usize;
        }
        p
    };
    let c = read_bytes(&reference.bytes[..data_end]);
    assert_eq!(c.messages.len(), reference.total);
    let kinds: Vec<&DamageKind> = c.damage.items.iter().map(|d| &d.kind).collect();
    assert!(kinds.contains(&&DamageKind::MissingDataEnd), "{}", c.damage);
    assert!(kinds.contains(&&DamageKind::MissingSummary), "{}", c.damage);
    assert!(kinds.contains(&&DamageKind::MissingFooter), "{}", c.damage);
    assert!(c.damage.to_string().contains("missing summary section"));
    // Metadata and attachments survive too.
    assert!(c.metadata_named("graspcue").is_some());
    assert_eq!(c.attachments.len(), 1);

    // Bad end magic.
    let mut bytes = reference.bytes.clone();
    let n = bytes.len();
    bytes[n - 1] ^= 1;
    let c = read_bytes(&bytes);
    assert_eq!(c.messages.len(), reference.total);
    assert!(
        c.damage
            .items
            .iter()
            .any(|d| d.kind == DamageKind::BadEndMagic),
        "{}",
        c.damage
    );

    // Not an MCAP file at all.
    let c = read_bytes(b"hello, this is not an MCAP file at all");
    assert!(c.messages.is_empty());
    assert!(c
        .damage
        .items
        .iter()
        .any(|d| d.kind == DamageKind::BadStartMagic));
    assert!(read_bytes(&[]).messages.is_empty());
}

#[test]
fn recover_rewrites_what_survived() {
    let dir = common::temp_dir("recover");
    let reference = build(&dir, Compression::Zstd, 200);
    let len = reference.bytes.len();
    let mut rng = common::rng(99);
    let mut variants: Vec<(String, Vec<u8>)> = vec![
        (
            "cut at 60%".into(),
            reference.bytes[..len * 6 / 10].to_vec(),
        ),
        ("intact".into(), reference.bytes.clone()),
    ];
    let mut flipped = reference.bytes.clone();
    for _ in 0..3 {
        let i = rng.random_range(0..len);
        flipped[i] ^= 0x5a;
    }
    variants.push(("flipped".into(), flipped));
    let mut inserted = reference.bytes[..len / 3].to_vec();
    inserted.extend((0..500).map(|_| rng.random::<u8>()));
    inserted.extend_from_slice(&reference.bytes[len / 3..]);
    variants.push(("garbage inserted".into(), inserted));

    for (i, (what, bytes)) in variants.iter().enumerate() {
        let damaged = dir.join(format!("damaged{i}.mcap"));
        let fixed = dir.join(format!("fixed{i}.mcap"));
        std::fs::write(&damaged, bytes).unwrap();
        let before = read_file(&damaged).unwrap();
        let report = recover(&damaged, &fixed).unwrap();
        assert_eq!(report, before.damage, "{what}");
        if *what == "intact" {
            assert!(report.is_empty());
        } else {
            assert!(!report.is_empty(), "{what}");
        }
        let out = std::fs::read(&fixed).unwrap();
        let (strict, summary) = common::strict_read(&out);
        assert_eq!(strict.len(), before.messages.len(), "{what}");
        assert_eq!(
            summary.stats.unwrap().message_count as usize,
            before.messages.len()
        );
        let after = read_file(&fixed).unwrap();
        assert!(after.damage.is_empty(), "{what}: {}", after.damage);
        assert_eq!(keys(&after), keys(&before), "{what}");
        let seqs = |c: &LogContents| {
            c.messages
                .iter()
                .map(|m| (m.log_time, m.sequence))
                .collect::<Vec<_>>()
        };
        assert_eq!(seqs(&after), seqs(&before), "{what}");
        assert_eq!(after.metadata, before.metadata, "{what}");
        assert_eq!(after.attachments, before.attachments, "{what}");
        let chans = |c: &LogContents| {
            let mut v: Vec<_> = c
                .channels
                .values()
                .map(|ch| (ch.topic.clone(), ch.metadata.clone()))
                .collect();
            v.sort();
            v
        };
        assert_eq!(chans(&after), chans(&before), "{what}");
    }
}
