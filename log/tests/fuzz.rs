//! Property-based fuzzing of the robust reader (proptest; 256 cases per property by default,
//! `PROPTEST_CASES=N` for longer runs): arbitrary bytes, and a valid log (zstd, lz4 and
//! uncompressed chunks) with arbitrary byte edits and an arbitrary truncation. The reader never
//! panics and reports damage whenever a message is missing. A truncation alone returns a prefix
//! of the intact file's messages (in log-time order, byte for byte). With edits too, a message
//! the intact file does not hold can only come from a chunk the cut left short, whose CRC
//! could not be checked: no more of them than the report says were salvaged (an edit inside
//! the part before the cut is invisible there; MCAP has no finer check than the chunk CRC).

mod common;

use std::collections::HashSet;
use std::sync::OnceLock;

use graspcue_log::mcap_read::{read_bytes, DamageKind, LogContents};
use graspcue_log::mcap_write::{Compression, LogWriter, RunMetadata, WriterOptions};
use graspcue_log::topics;
use proptest::prelude::*;

type Key = (String, u64, Vec<u8>);

fn keys(c: &LogContents) -> Vec<Key> {
    c.messages
        .iter()
        .map(|m| (c.topic_of(m).to_string(), m.log_time, m.data.clone()))
        .collect()
}

/// Messages salvaged from chunks cut short, as the report counts them.
fn salvaged(c: &LogContents) -> u64 {
    c.damage
        .items
        .iter()
        .filter_map(|d| match &d.kind {
            DamageKind::Truncated {
                salvaged: Some(s), ..
            } => Some(s.messages),
            _ => None,
        })
        .sum()
}

type Reference = (Vec<u8>, HashSet<Key>, usize, Vec<Key>);

/// Three small reference logs, one per chunk compression: (bytes, every message, how many,
/// the messages in order).
fn references() -> &'static Vec<Reference> {
    static REFS: OnceLock<Vec<Reference>> = OnceLock::new();
    REFS.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("graspcue-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        [Compression::Zstd, Compression::Lz4, Compression::None]
            .into_iter()
            .map(|compression| {
                let path = dir.join(format!("{compression:?}.mcap"));
                let mut opts = WriterOptions::with_compression(compression);
                opts.chunk_size = 2048;
                let mut w = LogWriter::create(&path, &opts).unwrap();
                w.write_run_metadata(&RunMetadata {
                    seed: 1,
                    policy: "P7".into(),
                    tool_version: "fuzz".into(),
                    ..Default::default()
                })
                .unwrap();
                let r = &mut common::rng(3);
                for i in 0..60u64 {
                    w.write(&topics::CUE, i * 1_000_000, &common::cue(r))
                        .unwrap();
                    w.write(
                        &topics::MASTER_JOINT_STATES,
                        i * 1_000_000,
                        &common::joint_state(r, 7),
                    )
                    .unwrap();
                }
                w.finish().unwrap();
                let bytes = std::fs::read(&path).unwrap();
                let whole = read_bytes(&bytes);
                assert!(whole.damage.is_empty());
                let n = whole.messages.len();
                let ordered = keys(&whole);
                (bytes, ordered.iter().cloned().collect(), n, ordered)
            })
            .collect()
    })
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let c = read_bytes(&data);
        // Arbitrary bytes hold no log (no magic): no message, and the damage is reported.
        prop_assert!(c.messages.is_empty());
        prop_assert!(!c.damage.is_empty());
    }

    #[test]
    fn an_edited_log_returns_only_intact_messages(
        which in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 0..24),
        cut in proptest::option::of(any::<prop::sample::Index>()),
    ) {
        let (bytes, all, total, ordered) = &references()[which];
        let mut b = bytes.clone();
        for (i, x) in &edits {
            let k = i.index(b.len());
            b[k] ^= *x;
        }
        if let Some(c) = cut {
            b.truncate(c.index(b.len()));
        }
        let got = read_bytes(&b);
        let got_keys = keys(&got);
        let invented = got_keys.iter().filter(|k| !all.contains(*k)).count() as u64;
        prop_assert!(
            invented <= salvaged(&got),
            "{invented} invented messages, {} salvaged from a cut chunk: {}",
            salvaged(&got),
            got.damage
        );
        if edits.is_empty() {
            // A truncation alone: a prefix of the intact messages, nothing invented.
            prop_assert_eq!(invented, 0);
            prop_assert_eq!(&got_keys[..], &ordered[..got_keys.len()]);
        }
        if got.messages.len() < *total {
            prop_assert!(!got.damage.is_empty(), "{} of {} messages, no damage reported", got.messages.len(), total);
        }
    }
}
