//! Damaged logs: a trial log truncated at 120 random offsets and a grasp log with 1,000 random
//! single-byte flips. The reader never panics, never invents a message (everything it returns
//! is a message of the intact file, byte for byte), loses nothing it could not (a truncated log
//! gives back a prefix of the intact log's messages in log-time order, growing with the
//! truncation offset, including the complete messages of the chunk the cut lands in; the whole
//! file gives everything), and reports the damage whenever something is missing. `dump`,
//! `verify` and `info` on a truncated file exit without a panic. (`log/tests/salvage.rs`
//! checks message by message what a chunk cut short gives back.)

mod common;
use common::*;
use graspcue_log::mcap_read::{read_bytes, DamageKind, LogContents};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;
use std::path::PathBuf;

type Key = (String, u64, Vec<u8>);

fn keys(c: &LogContents) -> Vec<Key> {
    c.messages
        .iter()
        .map(|m| (c.topic_of(m).to_string(), m.log_time, m.data.clone()))
        .collect()
}

fn check_subset(intact: &BTreeSet<Key>, got: &LogContents, what: &str) {
    for k in keys(got) {
        assert!(
            intact.contains(&k),
            "{what}: a message that is not in the intact file ({} at {})",
            k.0,
            k.1
        );
    }
}

#[test]
fn truncated_trial_logs_give_back_what_survived() {
    let bytes = std::fs::read("datasets/golden/task2-p1-seed2.mcap").unwrap();
    let whole = read_bytes(&bytes);
    assert!(whole.damage.is_empty());
    let all: BTreeSet<Key> = keys(&whole).into_iter().collect();
    assert_eq!(all.len(), whole.messages.len(), "messages are distinct");
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut offsets: Vec<usize> = (0..120).map(|_| rng.random_range(0..bytes.len())).collect();
    offsets.extend([0, 1, 7, 8, 9, bytes.len() - 1]);
    offsets.sort_unstable();
    let ordered = keys(&whole);
    let mut last = 0;
    let (mut inside_chunks, mut salvaged) = (0, 0u64);
    for off in offsets {
        let got = read_bytes(&bytes[..off]);
        check_subset(&all, &got, &format!("cut at {off}"));
        // A prefix of the intact messages: nothing skipped before the cut.
        let got_keys = keys(&got);
        assert_eq!(
            got_keys[..],
            ordered[..got_keys.len()],
            "cut at {off}: not a prefix of the intact messages"
        );
        assert!(
            got.messages.len() >= last,
            "cut at {off}: {} messages, fewer than a shorter cut's {last}",
            got.messages.len()
        );
        last = got.messages.len();
        assert!(!got.damage.is_empty(), "cut at {off}: no damage reported");
        for d in &got.damage.items {
            if let DamageKind::Truncated {
                opcode: 0x06,
                salvaged: Some(s),
                ..
            } = &d.kind
            {
                inside_chunks += 1;
                salvaged += s.messages;
                assert!(
                    d.to_string().contains("its CRC could not be checked"),
                    "{d}"
                );
            }
        }
    }
    // Most random cuts land inside the big chunks of the ticks, and give back their start.
    assert!(
        inside_chunks > 60 && salvaged > 100 * inside_chunks as u64,
        "{inside_chunks} cuts inside chunks salvaged {salvaged} messages"
    );
    // A cut late in the data section keeps most of the log (every complete chunk before it).
    let late = read_bytes(&bytes[..bytes.len() * 9 / 10]);
    assert!(
        late.messages.len() * 10 >= whole.messages.len() * 8,
        "{} of {}",
        late.messages.len(),
        whole.messages.len()
    );
}

#[test]
fn flipped_bytes_never_invent_messages() {
    let bytes = std::fs::read("datasets/golden/task2-grasps.mcap").unwrap();
    let whole = read_bytes(&bytes);
    let all: BTreeSet<Key> = keys(&whole).into_iter().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(34);
    let mut damaged_reports = 0;
    for _ in 0..1000 {
        let mut b = bytes.clone();
        let i = rng.random_range(0..b.len());
        let flip: u8 = rng.random_range(1..=255);
        b[i] ^= flip;
        let got = read_bytes(&b);
        check_subset(&all, &got, &format!("byte {i} ^ {flip:#04x}"));
        if got.messages.len() < whole.messages.len() {
            assert!(
                !got.damage.is_empty(),
                "byte {i}: messages lost without a damage report"
            );
        }
        if !got.damage.is_empty() {
            damaged_reports += 1;
        }
    }
    // Most flips land in CRC-checked chunks or records and are reported.
    assert!(
        damaged_reports > 500,
        "{damaged_reports} of 1000 flips reported"
    );
}

/// 1,000 single-byte flips of a trial log. Besides never inventing a message and reporting
/// every loss, every message of the chunks before the flipped byte comes back (a flip loses at
/// most what follows it): the messages the file cut at the damaged chunk's start (or, for a byte
/// between chunks, at the previous chunk's end) gives, a cut that keeps whole chunks only.
#[test]
fn flipped_bytes_of_a_trial_log_lose_nothing_before_them() {
    let bytes = std::fs::read("datasets/golden/task2-p1-seed2.mcap").unwrap();
    let whole = read_bytes(&bytes);
    assert!(whole.damage.is_empty());
    let all: BTreeSet<Key> = keys(&whole).into_iter().collect();
    // Chunk extents from the summary, read by the mcap crate (not by the reader under test).
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let mut chunks: Vec<(usize, usize)> = summary
        .chunk_indexes
        .iter()
        .map(|c| {
            let start = c.chunk_start_offset as usize;
            (start, start + c.chunk_length as usize)
        })
        .collect();
    chunks.sort_unstable();
    assert!(chunks.len() >= 4, "only {} chunks", chunks.len());
    let mut before_cut: std::collections::BTreeMap<usize, BTreeSet<Key>> = Default::default();
    let mut rng = ChaCha8Rng::seed_from_u64(56);
    let (mut in_chunks, mut everything_back) = (0, 0);
    for _ in 0..1000 {
        let i = rng.random_range(0..bytes.len());
        let flip: u8 = rng.random_range(1..=255);
        // Where whole chunks end before the flipped byte.
        let cut = chunks
            .iter()
            .filter(|(start, _)| *start <= i)
            .next_back()
            .map(|&(start, end)| if i < end { start } else { end })
            .unwrap_or(0);
        if chunks.iter().any(|&(s, e)| s <= i && i < e) {
            in_chunks += 1;
        }
        let expected = before_cut
            .entry(cut)
            .or_insert_with(|| keys(&read_bytes(&bytes[..cut])).into_iter().collect());
        let mut b = bytes.clone();
        b[i] ^= flip;
        let got = read_bytes(&b);
        let what = format!("byte {i} ^ {flip:#04x}");
        check_subset(&all, &got, &what);
        let got_keys: BTreeSet<Key> = keys(&got).into_iter().collect();
        let missing = expected.difference(&got_keys).count();
        assert_eq!(
            missing,
            0,
            "{what}: {missing} of the {} messages before the damage (cut at {cut}) lost",
            expected.len()
        );
        if got.messages.len() < whole.messages.len() {
            assert!(
                !got.damage.is_empty(),
                "{what}: messages lost without a damage report"
            );
        } else {
            everything_back += 1;
        }
    }
    // Most of the file is chunks, and most flips outside them (indexes, summary) lose nothing.
    assert!(in_chunks > 800, "{in_chunks} of 1000 flips inside chunks");
    eprintln!("{in_chunks} of 1000 flips inside chunks; {everything_back} gave every message back");
}

#[test]
fn the_tools_survive_a_truncated_log() {
    let bytes = std::fs::read("datasets/golden/task1-p7-seed18.mcap").unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("damage");
    std::fs::create_dir_all(&dir).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let c = cut.to_str().unwrap();
    for args in [vec!["dump", c], vec!["info", c], vec!["verify", c]] {
        let (code, _, err) = graspcue(&args);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!([0, 1, 3].contains(&code), "{args:?}: exit {code}: {err}");
    }
    // dump says what was lost, and exits 3.
    let (code, out, err) = graspcue(&["dump", c]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("damaged"), "{err}");
    assert!(out.lines().count() > 1000);
}
