//! Property-based fuzzing of the robust reader (proptest; 256 cases per property by default,
//! `PROPTEST_CASES=N` for longer runs): arbitrary bytes, and a valid log (zstd, lz4 and
//! uncompressed chunks) with arbitrary byte edits and an arbitrary truncation. The reader never
//! panics, never returns a message the intact file does not hold, and reports damage whenever
//! a message is missing.

mod common;

use std::collections::HashSet;
use std::sync::OnceLock;

use graspcue_log::mcap_read::{read_bytes, LogContents};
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

/// Three small reference logs, one per chunk compression: (bytes, every message).
fn references() -> &'static Vec<(Vec<u8>, HashSet<Key>, usize)> {
    static REFS: OnceLock<Vec<(Vec<u8>, HashSet<Key>, usize)>> = OnceLock::new();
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
                (bytes, keys(&whole).into_iter().collect(), n)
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
        let (bytes, all, total) = &references()[which];
        let mut b = bytes.clone();
        for (i, x) in &edits {
            let k = i.index(b.len());
            b[k] ^= *x;
        }
        if let Some(c) = cut {
            b.truncate(c.index(b.len()));
        }
        let got = read_bytes(&b);
        for k in keys(&got) {
            prop_assert!(all.contains(&k), "an invented message on {} at {}", k.0, k.1);
        }
        if got.messages.len() < *total {
            prop_assert!(!got.damage.is_empty(), "{} of {} messages, no damage reported", got.messages.len(), total);
        }
    }
}
