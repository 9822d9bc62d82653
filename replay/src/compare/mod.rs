//! `compare`: two logs message by message.
//!
//! Messages are matched per topic in log-time order: the i-th message of topic `T` in log A is
//! compared with the i-th message of `T` in log B. Two messages with the same schema and the
//! same payload bytes are equal; otherwise both are decoded by schema name and compared leaf by
//! leaf through the field visitor ([`graspcue_log::fields`]): floats within an absolute
//! tolerance (0 = exact; NaN equals NaN, infinities equal themselves), integers, booleans,
//! strings, byte blobs and array lengths exactly. Payloads of unknown schemas are compared as
//! bytes.
//!
//! Also compared: the set of topics and their schema names, the message count per topic, each
//! pair's log time (exactly), the metadata records (name and entries, the i-th record of a name
//! against the i-th), the attachments (name, media type, bytes). The reader's damage report of
//! either file is a difference: a damaged file is compared as far as it survived.
//!
//! With a topic filter only the named topics are compared (their messages, schemas and counts);
//! metadata and attachments are then left out, damage is still reported.
//!
//! The report counts every difference and keeps the first [`CompareOptions::max_differences`]:
//! differences of the files as a whole first (damage, metadata, attachments, then per topic:
//! presence, schema, count), then message differences in log-time order (ties by topic, then
//! field order).
//!
//! The parts: `report` (the report and its text and JSON), `plan` (each side's topics and
//! counts, the whole-file differences, the messages read in step and paired), `fields` (one
//! message pair, field by field), `records` (metadata records and attachments).

mod fields;
mod plan;
mod records;
mod report;

pub use report::{differences_text, CompareReport, Difference, DifferenceKind, TopicComparison};

use crate::ReplayError;
use graspcue_log::mcap_read::{LogContents, LogReader};
use plan::{Messages, Plan, Side};
use std::collections::{BTreeMap, BTreeSet};
use std::io::{Read, Seek};
use std::path::Path;

/// Default number of differences a report keeps.
pub const DEFAULT_MAX_DIFFERENCES: usize = 20;

/// How to compare.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareOptions {
    /// Absolute tolerance of float fields (0: exact). Finite, `>= 0`.
    pub tolerance: f64,
    /// Compare only these topics (`None`: every topic, metadata and attachments).
    pub topics: Option<BTreeSet<String>>,
    /// Differences kept in the report (all are counted).
    pub max_differences: usize,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            tolerance: 0.0,
            topics: None,
            max_differences: DEFAULT_MAX_DIFFERENCES,
        }
    }
}

/// What a value absent on one side is shown as.
const ABSENT: &str = "<absent>";

/// Reads both files and compares them, streaming their messages (memory bounded by a chunk of
/// each and the messages one log has and the other has not yet reached). Fails only when a
/// file cannot be read (the error names it) or the options are invalid.
pub fn compare_files(
    a: &Path,
    b: &Path,
    options: &CompareOptions,
) -> Result<CompareReport, ReplayError> {
    check_options(options)?;
    let mut ra = LogReader::open(a)?;
    let mut rb = LogReader::open(b)?;
    compare_readers(a, &mut ra, b, &mut rb, options)
}

/// Compares two logs being read (see [`compare_files`]).
pub fn compare_readers<R1: Read + Seek, R2: Read + Seek>(
    a_path: &Path,
    a: &mut LogReader<R1>,
    b_path: &Path,
    b: &mut LogReader<R2>,
    options: &CompareOptions,
) -> Result<CompareReport, ReplayError> {
    check_options(options)?;
    // The indexes are small (no messages): copies let the streams borrow the readers.
    let ia = a.index().clone();
    let ib = b.index().clone();
    let sa = Side::of_index(&ia);
    let sb = Side::of_index(&ib);
    let mut plan = Plan::new(&sa, &sb, options)?;
    let streamed: Vec<&str> = plan.streamed();
    let mut ma = Messages::Stream(a.messages_on(&streamed));
    let mut mb = Messages::Stream(b.messages_on(&streamed));
    plan.run(&sa, &mut ma, &sb, &mut mb)?;
    Ok(plan.finish(a_path, &sa, b_path, &sb, options))
}

fn check_options(options: &CompareOptions) -> Result<(), ReplayError> {
    if !(options.tolerance.is_finite() && options.tolerance >= 0.0) {
        return Err(ReplayError::BadTolerance(options.tolerance));
    }
    if let Some(t) = &options.topics {
        if t.is_empty() || t.iter().any(|t| t.is_empty()) {
            return Err(ReplayError::BadTopicFilter(
                "empty topic name in the filter".into(),
            ));
        }
    }
    Ok(())
}

/// Compares already read logs; `a_path` and `b_path` only label the report.
pub fn compare_contents(
    a_path: &Path,
    a: &LogContents,
    b_path: &Path,
    b: &LogContents,
    options: &CompareOptions,
) -> Result<CompareReport, ReplayError> {
    check_options(options)?;
    let count = |log: &LogContents| {
        let mut n: BTreeMap<u16, u64> = BTreeMap::new();
        for m in &log.messages {
            if log.channels.contains_key(&m.channel_id) {
                *n.entry(m.channel_id).or_default() += 1;
            }
        }
        n
    };
    let (ca, cb) = (count(a), count(b));
    let sa = Side::of_contents(a, &ca);
    let sb = Side::of_contents(b, &cb);
    let mut plan = Plan::new(&sa, &sb, options)?;
    let mut ma: Messages<'_, std::io::Empty> = Messages::Contents(a.messages.iter());
    let mut mb: Messages<'_, std::io::Empty> = Messages::Contents(b.messages.iter());
    plan.run(&sa, &mut ma, &sb, &mut mb)?;
    Ok(plan.finish(a_path, &sa, b_path, &sb, options))
}

#[cfg(test)]
mod tests {
    use super::fields::{compare_fields, string_text};
    use super::*;
    use graspcue_log::mcap_read::{
        read_bytes, ChannelInfo, LogMessage, MetadataRecord, SchemaInfo,
    };
    use graspcue_log::msgs::{Cue, Decoded, RosMessage};

    fn log_with(values: &[(u64, f64)]) -> LogContents {
        let mut log = LogContents::default();
        log.schemas.insert(
            1,
            SchemaInfo {
                id: 1,
                name: Cue::TYPE_NAME.into(),
                encoding: "ros2msg".into(),
                data: Cue::DEFINITION.as_bytes().to_vec(),
            },
        );
        log.channels.insert(
            1,
            ChannelInfo {
                id: 1,
                schema_id: 1,
                topic: "/cue".into(),
                message_encoding: "cdr".into(),
                metadata: BTreeMap::new(),
            },
        );
        for (i, (t, v)) in values.iter().enumerate() {
            let mut cue = Cue::default();
            cue.cue_shaped[2] = *v;
            log.messages.push(LogMessage {
                channel_id: 1,
                sequence: i as u32,
                log_time: *t,
                publish_time: *t,
                data: cue.encode().unwrap(),
            });
        }
        log.metadata.push(MetadataRecord {
            name: "graspcue".into(),
            entries: [("seed".to_owned(), "1".to_owned())].into_iter().collect(),
        });
        log
    }

    fn cmp(a: &LogContents, b: &LogContents, tolerance: f64) -> CompareReport {
        let o = CompareOptions {
            tolerance,
            ..CompareOptions::default()
        };
        compare_contents(Path::new("a"), a, Path::new("b"), b, &o).unwrap()
    }

    #[test]
    fn equal_logs_have_no_differences() {
        let a = log_with(&[(0, 1.0), (1_000_000, 2.0)]);
        let r = cmp(&a, &a.clone(), 0.0);
        assert!(r.equal(), "{}", r.to_text());
        assert_eq!(r.topics["/cue"].compared, 2);
        assert_eq!(r.metadata_compared, 1);
    }

    #[test]
    fn a_changed_float_is_named_with_its_path_and_time() {
        let a = log_with(&[(0, 1.0), (1_500_000_000, 2.0)]);
        let b = log_with(&[(0, 1.0), (1_500_000_000, 2.25)]);
        let r = cmp(&a, &b, 0.0);
        assert_eq!(r.difference_count, 1);
        let d = &r.differences[0];
        assert_eq!(d.topic, "/cue");
        assert_eq!(d.path, "cue_shaped[2]");
        assert_eq!(d.log_time_nanos, Some(1_500_000_000));
        assert_eq!((d.a.as_str(), d.b.as_str()), ("2.0", "2.25"));
        assert_eq!(r.topics["/cue"].differing, 1);
        assert_eq!(r.max_float_error, 0.25);
        assert!(r
            .to_text()
            .contains("/cue t=1.500000000 s cue_shaped[2]: A 2.0, B 2.25"));
        assert!(cmp(&a, &b, 0.3).equal());
        assert!(!cmp(&a, &b, 0.2).equal());
    }

    #[test]
    fn nan_equals_nan_and_infinities_compare() {
        let a = log_with(&[(0, f64::NAN), (1, f64::INFINITY)]);
        assert!(cmp(&a, &a.clone(), 0.0).equal());
        let b = log_with(&[(0, 0.0), (1, f64::NEG_INFINITY)]);
        let r = cmp(&a, &b, 1e9);
        assert_eq!(r.difference_count, 2);
        assert_eq!(r.max_float_error, f64::INFINITY);
        assert_eq!(r.to_json()["max_float_error"], "inf");
    }

    #[test]
    fn counts_times_metadata_and_topics_differ() {
        let a = log_with(&[(0, 1.0), (5, 2.0)]);
        let mut b = log_with(&[(0, 1.0), (6, 2.0), (7, 3.0)]);
        b.metadata[0].entries.insert("seed".into(), "2".into());
        b.channels.get_mut(&1).unwrap().topic = "/cue".into();
        let r = cmp(&a, &b, 0.0);
        let paths: Vec<&str> = r.differences.iter().map(|d| d.path.as_str()).collect();
        assert_eq!(
            paths,
            [
                "graspcue.seed",
                "<message_count>",
                "<log_time>",
                "<message>"
            ],
            "{}",
            r.to_text()
        );
        assert_eq!(r.differences[3].b, "message 2");
        assert_eq!(r.metadata_differing, 1);
        // A topic only in one log.
        let mut c = a.clone();
        c.channels.get_mut(&1).unwrap().topic = "/other".into();
        let r = cmp(&a, &c, 0.0);
        assert_eq!(r.difference_count, 2);
        assert!(r.differences.iter().all(|d| d.path == "<topic>"));
    }

    #[test]
    fn topic_filter_and_bad_options() {
        let a = log_with(&[(0, 1.0)]);
        let mut b = log_with(&[(0, 1.0)]);
        b.metadata.clear();
        let only = |t: &str| CompareOptions {
            topics: Some([t.to_owned()].into_iter().collect()),
            ..CompareOptions::default()
        };
        let r = compare_contents(Path::new("a"), &a, Path::new("b"), &b, &only("/cue")).unwrap();
        assert!(r.equal(), "metadata is not compared with a topic filter");
        assert!(matches!(
            compare_contents(Path::new("a"), &a, Path::new("b"), &b, &only("/nope")),
            Err(ReplayError::BadTopicFilter(_))
        ));
        for t in [-1.0, f64::NAN, f64::INFINITY] {
            let o = CompareOptions {
                tolerance: t,
                ..CompareOptions::default()
            };
            assert!(matches!(
                compare_contents(Path::new("a"), &a, Path::new("b"), &b, &o),
                Err(ReplayError::BadTolerance(_))
            ));
        }
    }

    #[test]
    fn arrays_of_different_length_report_the_length_only() {
        use graspcue_log::msgs::Float64MultiArray;
        let x = Decoded::Float64MultiArray(Float64MultiArray {
            data: vec![1.0, 2.0],
            ..Default::default()
        });
        let y = Decoded::Float64MultiArray(Float64MultiArray {
            data: vec![1.0, 2.0, 3.0],
            ..Default::default()
        });
        let mut out = Vec::new();
        let mut e = 0.0;
        compare_fields(&x, &y, 0.0, &mut out, &mut e);
        assert_eq!(
            out,
            [(
                "data.len".to_owned(),
                "len 2".to_owned(),
                "len 3".to_owned()
            )]
        );
    }

    #[test]
    fn damage_is_a_difference_and_long_strings_are_excerpted() {
        let a = log_with(&[(0, 1.0)]);
        let damaged = read_bytes(b"not an mcap file at all");
        let r = cmp(&a, &damaged, 0.0);
        assert_eq!(r.differences[0].kind, DifferenceKind::Damage);
        let long = "x".repeat(100) + "A" + &"y".repeat(100);
        let other = "x".repeat(100) + "B" + &"y".repeat(100);
        let s = string_text(&long, Some(&other));
        assert!(s.contains("201 chars, first difference at char 100"), "{s}");
        assert!(s.contains('A'));
    }
}
