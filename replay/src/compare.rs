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

use crate::ReplayError;
use graspcue_log::dump::format_time;
use graspcue_log::fields::{field_list, FieldValue};
use graspcue_log::mcap_read::{
    decode_message, AttachmentRecord, ChannelInfo, DamageReport, LogContents, LogIndex, LogMessage,
    LogReader, MessageRef, MessageStream, MetadataRecord, SchemaInfo,
};
use graspcue_log::msgs::Decoded;
use graspcue_log::LogError;
use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::fmt::Write as _;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

/// Default number of differences a report keeps.
pub const DEFAULT_MAX_DIFFERENCES: usize = 20;

/// Longest string value shown whole in a difference; longer ones are shown as an excerpt
/// around the first differing character, with their length.
const MAX_SHOWN_CHARS: usize = 80;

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

/// What a difference is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum DifferenceKind {
    /// A file is damaged (the reader's report).
    Damage,
    /// A metadata record or entry.
    Metadata,
    /// An attachment.
    Attachment,
    /// A topic is missing on one side, or its schema or message count differ.
    Topic,
    /// A message: its log time, a field, its payload, or its absence on one side.
    Message,
}

impl DifferenceKind {
    /// Stable name (JSON).
    pub fn as_str(self) -> &'static str {
        match self {
            DifferenceKind::Damage => "damage",
            DifferenceKind::Topic => "topic",
            DifferenceKind::Metadata => "metadata",
            DifferenceKind::Attachment => "attachment",
            DifferenceKind::Message => "message",
        }
    }
}

/// One difference between the logs.
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    pub kind: DifferenceKind,
    /// Topic (empty when the difference is not about a topic).
    pub topic: String,
    /// Log time of the message in A (or B when A has none), ns.
    pub log_time_nanos: Option<u64>,
    /// What differs: a field path (`cue_shaped[2]`), `<log_time>`, `<payload>`, `<message>`,
    /// `<schema>`, `<message_count>`, `<topic>`, a metadata `name.key`, an attachment name's
    /// `media_type` / `data`, or `<damage>`.
    pub path: String,
    /// The value in A, as text (`<absent>` when A has none).
    pub a: String,
    /// The value in B.
    pub b: String,
}

impl Difference {
    /// Log time in seconds.
    pub fn log_time_secs(&self) -> Option<f64> {
        self.log_time_nanos.map(|t| t as f64 * 1e-9)
    }

    /// One line: `/cue t=1.250000000 s cue_shaped[0]: A 0.5, B 0.75`.
    pub fn to_line(&self) -> String {
        let mut s = String::new();
        match self.kind {
            DifferenceKind::Message | DifferenceKind::Topic => s.push_str(&self.topic),
            k => s.push_str(k.as_str()),
        }
        if let Some(t) = self.log_time_nanos {
            let _ = write!(s, " t={} s", format_time(t));
        }
        let _ = write!(s, " {}: A {}, B {}", self.path, self.a, self.b);
        s
    }

    fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": self.kind.as_str(),
            "topic": self.topic,
            "log_time_nanos": self.log_time_nanos,
            "log_time_secs": self.log_time_secs(),
            "path": self.path,
            "a": self.a,
            "b": self.b,
        })
    }
}

/// Per-topic counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TopicComparison {
    /// Schema names in A (several when the topic has several channels), empty when absent.
    pub schema_a: String,
    /// Schema names in B.
    pub schema_b: String,
    /// Messages in A.
    pub messages_a: u64,
    /// Messages in B.
    pub messages_b: u64,
    /// Message pairs compared.
    pub compared: u64,
    /// Pairs that differ (log time or content).
    pub differing: u64,
}

/// The result of comparing two logs.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareReport {
    pub a: PathBuf,
    pub b: PathBuf,
    pub tolerance: f64,
    /// The topic filter, if any.
    pub topic_filter: Option<Vec<String>>,
    /// Every compared topic, by name.
    pub topics: BTreeMap<String, TopicComparison>,
    /// Metadata records compared (pairs) and those differing; 0 with a topic filter.
    pub metadata_compared: u64,
    pub metadata_differing: u64,
    /// Attachments compared (pairs) and those differing; 0 with a topic filter.
    pub attachments_compared: u64,
    pub attachments_differing: u64,
    /// Largest absolute difference of float fields in the compared message pairs (0 when all
    /// were bit-equal; infinite when one side is NaN or infinite and the other is not).
    pub max_float_error: f64,
    /// Every difference found.
    pub difference_count: u64,
    /// The first differences (see the module documentation for the order).
    pub differences: Vec<Difference>,
}

impl CompareReport {
    /// Whether the logs are equal within the tolerance.
    pub fn equal(&self) -> bool {
        self.difference_count == 0
    }

    /// Human-readable report: a summary line, the per-topic table, the first differences.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "compare {} {}: {} (tolerance {})",
            self.a.display(),
            self.b.display(),
            if self.equal() {
                "equal".to_owned()
            } else {
                differences_text(self.difference_count)
            },
            self.tolerance
        );
        if let Some(t) = &self.topic_filter {
            let _ = write!(s, ", topics {} only", t.join(","));
        }
        s.push('\n');
        let topic_w = self
            .topics
            .keys()
            .map(|t| t.chars().count())
            .chain(std::iter::once(5))
            .max()
            .unwrap_or(5);
        let schema_w = self
            .topics
            .values()
            .map(|c| schema_label(c).chars().count())
            .chain(std::iter::once(6))
            .max()
            .unwrap_or(6);
        let _ = writeln!(
            s,
            "  {:<topic_w$}  {:<schema_w$}  {:>9}  {:>9}  {:>9}  {:>9}",
            "topic", "schema", "A", "B", "compared", "differing"
        );
        for (topic, c) in &self.topics {
            let _ = writeln!(
                s,
                "  {:<topic_w$}  {:<schema_w$}  {:>9}  {:>9}  {:>9}  {:>9}",
                topic,
                schema_label(c),
                c.messages_a,
                c.messages_b,
                c.compared,
                c.differing
            );
        }
        if self.topic_filter.is_none() {
            let _ = writeln!(
                s,
                "  metadata records: {} compared, {} differing; attachments: {} compared, {} differing",
                self.metadata_compared,
                self.metadata_differing,
                self.attachments_compared,
                self.attachments_differing
            );
        }
        let _ = writeln!(s, "  max float error: {:e}", self.max_float_error);
        if !self.differences.is_empty() {
            let _ = writeln!(
                s,
                "first differences ({} of {}):",
                self.differences.len(),
                self.difference_count
            );
            for d in &self.differences {
                let _ = writeln!(s, "  {}", d.to_line());
            }
        }
        s
    }

    /// Stable JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let topics: serde_json::Map<String, serde_json::Value> = self
            .topics
            .iter()
            .map(|(t, c)| {
                (
                    t.clone(),
                    serde_json::json!({
                        "schema_a": c.schema_a,
                        "schema_b": c.schema_b,
                        "messages_a": c.messages_a,
                        "messages_b": c.messages_b,
                        "compared": c.compared,
                        "differing": c.differing,
                    }),
                )
            })
            .collect();
        serde_json::json!({
            "a": self.a.display().to_string(),
            "b": self.b.display().to_string(),
            "equal": self.equal(),
            "tolerance": self.tolerance,
            "topic_filter": self.topic_filter,
            "topics": topics,
            "metadata_compared": self.metadata_compared,
            "metadata_differing": self.metadata_differing,
            "attachments_compared": self.attachments_compared,
            "attachments_differing": self.attachments_differing,
            "max_float_error": json_f64(self.max_float_error),
            "difference_count": self.difference_count,
            "differences": self.differences.iter().map(Difference::to_json).collect::<Vec<_>>(),
        })
    }

    /// The first `n` differences on one line, `; `-separated (for one-line summaries).
    pub fn first_differences_line(&self, n: usize) -> String {
        let mut parts: Vec<String> = self
            .differences
            .iter()
            .take(n)
            .map(Difference::to_line)
            .collect();
        if self.difference_count > parts.len() as u64 {
            parts.push(format!(
                "... {} more",
                self.difference_count - parts.len() as u64
            ));
        }
        parts.join("; ")
    }
}

/// `1 difference`, `3 differences`.
pub fn differences_text(n: u64) -> String {
    format!("{n} difference{}", if n == 1 { "" } else { "s" })
}

/// Infinite or NaN numbers have no JSON form: they are written as strings.
fn json_f64(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::json!(x.to_string())
    }
}

fn schema_label(c: &TopicComparison) -> String {
    if c.schema_a == c.schema_b {
        c.schema_a.clone()
    } else {
        format!(
            "{} | {}",
            if c.schema_a.is_empty() {
                "-"
            } else {
                &c.schema_a
            },
            if c.schema_b.is_empty() {
                "-"
            } else {
                &c.schema_b
            }
        )
    }
}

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

/// What one side is, besides its messages.
struct Side<'a> {
    schemas: &'a BTreeMap<u16, SchemaInfo>,
    channels: &'a BTreeMap<u16, ChannelInfo>,
    metadata: &'a [MetadataRecord],
    attachments: &'a [AttachmentRecord],
    damage: &'a DamageReport,
    /// Messages per topic (every topic of a channel, 0 when it has none).
    counts: BTreeMap<&'a str, u64>,
    schemas_of: BTreeMap<&'a str, BTreeSet<&'a str>>,
    topic_of: HashMap<u16, &'a str>,
}

impl<'a> Side<'a> {
    fn new(
        schemas: &'a BTreeMap<u16, SchemaInfo>,
        channels: &'a BTreeMap<u16, ChannelInfo>,
        metadata: &'a [MetadataRecord],
        attachments: &'a [AttachmentRecord],
        damage: &'a DamageReport,
        per_channel: &BTreeMap<u16, u64>,
    ) -> Self {
        let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
        let mut schemas_of: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
        for c in channels.values() {
            *counts.entry(c.topic.as_str()).or_default() +=
                per_channel.get(&c.id).copied().unwrap_or(0);
            schemas_of.entry(c.topic.as_str()).or_default().insert(
                schemas
                    .get(&c.schema_id)
                    .map(|s| s.name.as_str())
                    .unwrap_or(""),
            );
        }
        let topic_of = channels
            .values()
            .map(|c| (c.id, c.topic.as_str()))
            .collect();
        Side {
            schemas,
            channels,
            metadata,
            attachments,
            damage,
            counts,
            schemas_of,
            topic_of,
        }
    }

    fn of_contents(log: &'a LogContents, per_channel: &BTreeMap<u16, u64>) -> Self {
        Side::new(
            &log.schemas,
            &log.channels,
            &log.metadata,
            &log.attachments,
            &log.damage,
            per_channel,
        )
    }

    fn of_index(index: &'a LogIndex) -> Self {
        Side::new(
            &index.schemas,
            &index.channels,
            &index.metadata,
            &index.attachments,
            &index.damage,
            &index.channel_message_counts,
        )
    }

    fn schema_text(&self, topic: &str) -> String {
        self.schemas_of
            .get(topic)
            .map(|s| s.iter().copied().collect::<Vec<_>>().join(","))
            .unwrap_or_default()
    }

    fn decode(&self, m: &MessageRef<'_>) -> Result<Decoded, LogError> {
        decode_message(self.schemas, self.channels, m)
    }
}

/// One side's messages in log-time order: read whole, or streamed.
enum Messages<'a, R> {
    Contents(std::slice::Iter<'a, LogMessage>),
    Stream(MessageStream<'a, R>),
}

impl<R: Read + Seek> Messages<'_, R> {
    fn next(&mut self) -> Option<Result<MessageRef<'_>, LogError>> {
        match self {
            Messages::Contents(it) => it.next().map(|m| {
                Ok(MessageRef {
                    channel_id: m.channel_id,
                    sequence: m.sequence,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                    data: &m.data,
                })
            }),
            Messages::Stream(s) => s.next_message(),
        }
    }
}

/// Collects differences: counts all, keeps the whole-file ones and the first `max` of each
/// topic (merged by log time at the end).
struct Sink {
    max: usize,
    count: u64,
    file_level: Vec<Difference>,
    messages: Vec<Difference>,
}

impl Sink {
    /// Whole-file differences are few (one per topic, metadata entry, attachment): all kept
    /// until the report is put in order.
    fn file(&mut self, d: Difference) {
        self.count += 1;
        self.file_level.push(d);
    }
}

const ABSENT: &str = "<absent>";

/// A message waiting for its pair.
struct Waiting {
    log_time: u64,
    channel_id: u16,
    data: Vec<u8>,
}

/// One compared topic.
struct TopicState {
    comparison: TopicComparison,
    /// Present in both logs.
    both: bool,
    /// Messages are compared pair by pair (present in both, same schemas).
    paired: bool,
    /// Differences kept for this topic.
    kept: usize,
    /// Messages seen per side.
    seen: [u64; 2],
    /// Messages of one side still waiting for the other's (only one side waits at a time).
    waiting: VecDeque<Waiting>,
    waiting_side: usize,
    /// The first message one side has and the other has not (index `min(counts)`).
    extra: Option<(usize, u64)>,
}

/// The comparison: whole-file differences first, then the messages of the compared topics.
struct Plan<'o> {
    options: &'o CompareOptions,
    sink: Sink,
    topics: BTreeMap<String, TopicState>,
    max_err: f64,
}

impl<'o> Plan<'o> {
    fn new(sa: &Side<'_>, sb: &Side<'_>, options: &'o CompareOptions) -> Result<Self, ReplayError> {
        let mut sink = Sink {
            max: options.max_differences,
            count: 0,
            file_level: Vec::new(),
            messages: Vec::new(),
        };
        for (side, damage) in [("A", sa.damage), ("B", sb.damage)] {
            if !damage.is_empty() {
                let text = damage
                    .items
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join("; ");
                let (va, vb) = if side == "A" {
                    (format!("damaged: {text}"), "-".to_owned())
                } else {
                    ("-".to_owned(), format!("damaged: {text}"))
                };
                sink.file(Difference {
                    kind: DifferenceKind::Damage,
                    topic: String::new(),
                    log_time_nanos: None,
                    path: "<damage>".into(),
                    a: va,
                    b: vb,
                });
            }
        }
        let all_topics: BTreeSet<&str> =
            sa.counts.keys().chain(sb.counts.keys()).copied().collect();
        let names: Vec<String> = match &options.topics {
            Some(filter) => {
                let unknown: Vec<String> = filter
                    .iter()
                    .filter(|t| !all_topics.contains(t.as_str()))
                    .cloned()
                    .collect();
                if !unknown.is_empty() {
                    return Err(ReplayError::BadTopicFilter(format!(
                        "not a topic of either log: {}",
                        unknown.join(", ")
                    )));
                }
                filter.iter().cloned().collect()
            }
            None => all_topics.iter().map(|t| (*t).to_owned()).collect(),
        };
        let mut topics = BTreeMap::new();
        for topic in names {
            let na = sa.counts.get(topic.as_str()).copied();
            let nb = sb.counts.get(topic.as_str()).copied();
            let c = TopicComparison {
                schema_a: sa.schema_text(&topic),
                schema_b: sb.schema_text(&topic),
                messages_a: na.unwrap_or(0),
                messages_b: nb.unwrap_or(0),
                compared: 0,
                differing: 0,
            };
            let topic_diff = |path: &str, a: String, b: String| Difference {
                kind: DifferenceKind::Topic,
                topic: topic.clone(),
                log_time_nanos: None,
                path: path.to_owned(),
                a,
                b,
            };
            let both = na.is_some() && nb.is_some();
            if !both {
                let present = |p: bool| if p { "present" } else { ABSENT }.to_owned();
                sink.file(topic_diff(
                    "<topic>",
                    present(na.is_some()),
                    present(nb.is_some()),
                ));
            } else {
                if c.schema_a != c.schema_b {
                    sink.file(topic_diff(
                        "<schema>",
                        c.schema_a.clone(),
                        c.schema_b.clone(),
                    ));
                    // Different types: their fields cannot be matched; only the counts are
                    // compared.
                }
                if c.messages_a != c.messages_b {
                    sink.file(topic_diff(
                        "<message_count>",
                        c.messages_a.to_string(),
                        c.messages_b.to_string(),
                    ));
                }
            }
            let paired = both && c.schema_a == c.schema_b;
            topics.insert(
                topic,
                TopicState {
                    comparison: c,
                    both,
                    paired,
                    kept: 0,
                    seen: [0, 0],
                    waiting: VecDeque::new(),
                    waiting_side: 0,
                    extra: None,
                },
            );
        }
        Ok(Plan {
            options,
            sink,
            topics,
            max_err: 0.0,
        })
    }

    /// The topics whose messages are read.
    fn streamed(&self) -> Vec<&str> {
        self.topics
            .iter()
            .filter(|(_, t)| t.both)
            .map(|(n, _)| n.as_str())
            .collect()
    }

    /// Reads both sides' messages in step (the side behind in log time first), pairing the
    /// i-th message of a topic in A with the i-th in B.
    fn run<R1: Read + Seek, R2: Read + Seek>(
        &mut self,
        sa: &Side<'_>,
        ma: &mut Messages<'_, R1>,
        sb: &Side<'_>,
        mb: &mut Messages<'_, R2>,
    ) -> Result<(), ReplayError> {
        let mut time = [0u64; 2];
        let mut done = [false, false];
        while !(done[0] && done[1]) {
            let side = if done[1] || (!done[0] && time[0] <= time[1]) {
                0
            } else {
                1
            };
            let m = if side == 0 { ma.next() } else { mb.next() };
            let Some(m) = m else {
                done[side] = true;
                continue;
            };
            let m = m?;
            time[side] = m.log_time;
            let (own, other) = if side == 0 { (sa, sb) } else { (sb, sa) };
            self.message(side, own, other, &m);
        }
        Ok(())
    }

    fn message(&mut self, side: usize, own: &Side<'_>, other: &Side<'_>, m: &MessageRef<'_>) {
        let Some(topic) = own.topic_of.get(&m.channel_id) else {
            return;
        };
        let Some(t) = self.topics.get_mut(*topic) else {
            return;
        };
        if !t.both {
            return;
        }
        let index = t.seen[side];
        t.seen[side] += 1;
        let counts = [t.comparison.messages_a, t.comparison.messages_b];
        let n = counts[0].min(counts[1]);
        if index >= n {
            // Beyond the other side's count: unmatched; the first one is named.
            if index == n && t.extra.is_none() {
                t.extra = Some((side, m.log_time));
            }
            return;
        }
        if !t.paired {
            return;
        }
        if t.waiting.is_empty() || t.waiting_side == side {
            t.waiting_side = side;
            t.waiting.push_back(Waiting {
                log_time: m.log_time,
                channel_id: m.channel_id,
                data: m.data.to_vec(),
            });
            return;
        }
        let Some(w) = t.waiting.pop_front() else {
            return;
        };
        let waiting = MessageRef {
            channel_id: w.channel_id,
            sequence: 0,
            log_time: w.log_time,
            publish_time: 0,
            data: &w.data,
        };
        let (x, y, sx, sy) = if side == 0 {
            (m, &waiting, own, other)
        } else {
            (&waiting, m, other, own)
        };
        let mut found = Vec::new();
        t.comparison.compared += 1;
        compare_message(
            sx,
            x,
            sy,
            y,
            self.options.tolerance,
            &mut found,
            &mut self.max_err,
        );
        if !found.is_empty() {
            t.comparison.differing += 1;
            for (path, va, vb) in found {
                self.sink.count += 1;
                if t.kept < self.sink.max {
                    t.kept += 1;
                    self.sink.messages.push(Difference {
                        kind: DifferenceKind::Message,
                        topic: (*topic).to_owned(),
                        log_time_nanos: Some(x.log_time),
                        path,
                        a: va,
                        b: vb,
                    });
                }
            }
        }
    }

    fn finish(
        mut self,
        a_path: &Path,
        sa: &Side<'_>,
        b_path: &Path,
        sb: &Side<'_>,
        options: &CompareOptions,
    ) -> CompareReport {
        let mut report = CompareReport {
            a: a_path.to_path_buf(),
            b: b_path.to_path_buf(),
            tolerance: options.tolerance,
            topic_filter: options.topics.as_ref().map(|t| t.iter().cloned().collect()),
            topics: BTreeMap::new(),
            metadata_compared: 0,
            metadata_differing: 0,
            attachments_compared: 0,
            attachments_differing: 0,
            max_float_error: 0.0,
            difference_count: 0,
            differences: Vec::new(),
        };
        for (topic, t) in std::mem::take(&mut self.topics) {
            // The first message one side has and the other has not (the count difference says
            // how many).
            if let Some((side, log_time)) = t.extra {
                let n = t.comparison.messages_a.min(t.comparison.messages_b);
                let (a, b) = if side == 0 {
                    (format!("message {n}"), ABSENT.to_owned())
                } else {
                    (ABSENT.to_owned(), format!("message {n}"))
                };
                self.sink.count += 1;
                if t.kept < self.sink.max {
                    self.sink.messages.push(Difference {
                        kind: DifferenceKind::Message,
                        topic: topic.clone(),
                        log_time_nanos: Some(log_time),
                        path: "<message>".into(),
                        a,
                        b,
                    });
                }
            }
            report.topics.insert(topic, t.comparison);
        }
        if options.topics.is_none() {
            let (n, d) = compare_metadata(sa.metadata, sb.metadata, &mut self.sink);
            report.metadata_compared = n;
            report.metadata_differing = d;
            let (n, d) = compare_attachments(sa.attachments, sb.attachments, &mut self.sink);
            report.attachments_compared = n;
            report.attachments_differing = d;
        }
        // Whole-file differences first, then messages by log time (stable: topic, field order).
        let Sink {
            count,
            mut file_level,
            mut messages,
            ..
        } = self.sink;
        file_level.sort_by_key(|d| d.kind);
        messages.sort_by(|x, y| {
            x.log_time_nanos
                .unwrap_or(0)
                .cmp(&y.log_time_nanos.unwrap_or(0))
                .then_with(|| x.topic.cmp(&y.topic))
        });
        let mut differences = file_level;
        differences.extend(messages);
        differences.truncate(options.max_differences);
        report.differences = differences;
        report.difference_count = count;
        report.max_float_error = self.max_err;
        report
    }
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

/// What one side's payload is, for comparison.
enum Content<'a> {
    Decoded(graspcue_log::msgs::Decoded),
    /// Unknown schema: compared as bytes.
    Raw(&'a [u8]),
    /// Known schema, payload does not decode.
    Error(String),
}

fn content<'a>(side: &Side<'_>, m: &MessageRef<'a>) -> Content<'a> {
    match side.decode(m) {
        Ok(d) => Content::Decoded(d),
        Err(LogError::UnknownSchema { .. }) => Content::Raw(m.data),
        Err(e) => Content::Error(e.to_string()),
    }
}

fn bytes_text(b: &[u8]) -> String {
    format!("bytes(len={},crc32={:08x})", b.len(), crc32fast::hash(b))
}

/// Compares one message pair; pushes `(path, a, b)` for each difference.
fn compare_message(
    la: &Side<'_>,
    a: &MessageRef<'_>,
    lb: &Side<'_>,
    b: &MessageRef<'_>,
    tolerance: f64,
    out: &mut Vec<(String, String, String)>,
    max_err: &mut f64,
) {
    if a.log_time != b.log_time {
        out.push((
            "<log_time>".into(),
            format!("{} s", format_time(a.log_time)),
            format!("{} s", format_time(b.log_time)),
        ));
    }
    if a.data == b.data {
        return;
    }
    match (content(la, a), content(lb, b)) {
        (Content::Decoded(x), Content::Decoded(y)) => {
            compare_fields(&x, &y, tolerance, out, max_err)
        }
        (Content::Raw(x), Content::Raw(y)) => {
            out.push(("<payload>".into(), bytes_text(x), bytes_text(y)));
        }
        (x, y) => {
            let show = |c: &Content<'_>, m: &MessageRef<'_>| match c {
                Content::Decoded(_) => format!("decodes ({})", bytes_text(m.data)),
                Content::Raw(r) => bytes_text(r),
                Content::Error(e) => format!("decode error: {e}"),
            };
            out.push(("<payload>".into(), show(&x, a), show(&y, b)));
        }
    }
}

fn compare_fields(
    x: &graspcue_log::msgs::Decoded,
    y: &graspcue_log::msgs::Decoded,
    tolerance: f64,
    out: &mut Vec<(String, String, String)>,
    max_err: &mut f64,
) {
    let fa = field_list(x);
    let fb = field_list(y);
    let aligned = fa.len() == fb.len() && fa.iter().zip(&fb).all(|(p, q)| p.0 == q.0);
    if aligned {
        for ((path, va), (_, vb)) in fa.iter().zip(&fb) {
            if !values_equal(*va, *vb, tolerance, max_err) {
                out.push((
                    path.clone(),
                    value_text(*va, Some(*vb)),
                    value_text(*vb, Some(*va)),
                ));
            }
        }
        return;
    }
    // Arrays of different lengths: compare the common paths; the length entries say why the
    // others are missing, so they are listed only when no length differs.
    let index_b: HashMap<&str, FieldValue<'_>> = fb.iter().map(|(p, v)| (p.as_str(), *v)).collect();
    let index_a: HashMap<&str, FieldValue<'_>> = fa.iter().map(|(p, v)| (p.as_str(), *v)).collect();
    let mut any_len = false;
    let mut only: Vec<(String, String, String)> = Vec::new();
    for (path, va) in &fa {
        match index_b.get(path.as_str()) {
            Some(vb) => {
                if !values_equal(*va, *vb, tolerance, max_err) {
                    any_len |= matches!(va, FieldValue::Len(_));
                    out.push((
                        path.clone(),
                        value_text(*va, Some(*vb)),
                        value_text(*vb, Some(*va)),
                    ));
                }
            }
            None => only.push((path.clone(), value_text(*va, None), ABSENT.into())),
        }
    }
    for (path, vb) in &fb {
        if !index_a.contains_key(path.as_str()) {
            only.push((path.clone(), ABSENT.into(), value_text(*vb, None)));
        }
    }
    if !any_len {
        out.extend(only);
    }
}

fn as_float(v: FieldValue<'_>) -> Option<f64> {
    match v {
        FieldValue::F32(x) => Some(f64::from(x)),
        FieldValue::F64(x) => Some(x),
        _ => None,
    }
}

fn values_equal(a: FieldValue<'_>, b: FieldValue<'_>, tolerance: f64, max_err: &mut f64) -> bool {
    if let (Some(x), Some(y)) = (as_float(a), as_float(b)) {
        if x == y || (x.is_nan() && y.is_nan()) {
            return true;
        }
        let d = (x - y).abs();
        let d = if d.is_nan() { f64::INFINITY } else { d };
        *max_err = max_err.max(d);
        return d <= tolerance;
    }
    match (a, b) {
        (FieldValue::Bool(x), FieldValue::Bool(y)) => x == y,
        (FieldValue::Int(x), FieldValue::Int(y)) => x == y,
        (FieldValue::UInt(x), FieldValue::UInt(y)) => x == y,
        (FieldValue::Str(x), FieldValue::Str(y)) => x == y,
        (FieldValue::Bytes(x), FieldValue::Bytes(y)) => x == y,
        (FieldValue::Len(x), FieldValue::Len(y)) => x == y,
        _ => false,
    }
}

/// A value as shown in a difference: floats at full precision (shortest round-trip form),
/// long strings as an excerpt around their first difference from `other`.
fn value_text(v: FieldValue<'_>, other: Option<FieldValue<'_>>) -> String {
    match v {
        FieldValue::F32(x) => format!("{x:?}"),
        FieldValue::F64(x) => format!("{x:?}"),
        FieldValue::Str(s) => {
            let other = match other {
                Some(FieldValue::Str(o)) => Some(o),
                _ => None,
            };
            string_text(s, other)
        }
        FieldValue::Bytes(b) => bytes_text(b),
        FieldValue::Len(n) => format!("len {n}"),
        other => other.to_string(),
    }
}

/// A string quoted, or for a long one an excerpt around its first difference from `other`
/// with its length in characters.
pub(crate) fn string_text(s: &str, other: Option<&str>) -> String {
    let n = s.chars().count();
    if n <= MAX_SHOWN_CHARS {
        return format!("{s:?}");
    }
    let at = other
        .map(|o| {
            s.chars()
                .zip(o.chars())
                .position(|(p, q)| p != q)
                .unwrap_or_else(|| n.min(o.chars().count()))
        })
        .unwrap_or(0);
    let start = at.saturating_sub(20);
    let excerpt: String = s.chars().skip(start).take(60).collect();
    format!(
        "{}{:?}{} ({n} chars, first difference at char {at})",
        if start > 0 { "…" } else { "" },
        excerpt,
        if start + 60 < n { "…" } else { "" },
    )
}

fn group_by_name<'a, T>(
    items: &'a [T],
    name: impl Fn(&T) -> &str,
) -> BTreeMap<&'a str, Vec<&'a T>> {
    let mut m: BTreeMap<&str, Vec<&T>> = BTreeMap::new();
    for it in items {
        m.entry(name(it)).or_default().push(it);
    }
    m
}

fn compare_metadata(a: &[MetadataRecord], b: &[MetadataRecord], sink: &mut Sink) -> (u64, u64) {
    let ga = group_by_name(a, |m| m.name.as_str());
    let gb = group_by_name(b, |m| m.name.as_str());
    let names: BTreeSet<&str> = ga.keys().chain(gb.keys()).copied().collect();
    let (mut compared, mut differing) = (0u64, 0u64);
    let diff = |path: String, a: String, b: String| Difference {
        kind: DifferenceKind::Metadata,
        topic: String::new(),
        log_time_nanos: None,
        path,
        a,
        b,
    };
    for name in names {
        let ra = ga.get(name).map(Vec::as_slice).unwrap_or(&[]);
        let rb = gb.get(name).map(Vec::as_slice).unwrap_or(&[]);
        if ra.len() != rb.len() {
            sink.file(diff(
                format!("{name}.<records>"),
                ra.len().to_string(),
                rb.len().to_string(),
            ));
        }
        for (x, y) in ra.iter().zip(rb) {
            compared += 1;
            let keys: BTreeSet<&String> = x.entries.keys().chain(y.entries.keys()).collect();
            let mut differs = false;
            for k in keys {
                let (va, vb) = (x.entries.get(k), y.entries.get(k));
                if va != vb {
                    differs = true;
                    let show = |v: Option<&String>, o: Option<&String>| match v {
                        Some(v) => string_text(v, o.map(String::as_str)),
                        None => ABSENT.to_owned(),
                    };
                    sink.file(diff(format!("{name}.{k}"), show(va, vb), show(vb, va)));
                }
            }
            if differs {
                differing += 1;
            }
        }
    }
    (compared, differing)
}

fn compare_attachments(
    a: &[AttachmentRecord],
    b: &[AttachmentRecord],
    sink: &mut Sink,
) -> (u64, u64) {
    let ga = group_by_name(a, |m| m.name.as_str());
    let gb = group_by_name(b, |m| m.name.as_str());
    let names: BTreeSet<&str> = ga.keys().chain(gb.keys()).copied().collect();
    let (mut compared, mut differing) = (0u64, 0u64);
    let diff = |path: String, a: String, b: String| Difference {
        kind: DifferenceKind::Attachment,
        topic: String::new(),
        log_time_nanos: None,
        path,
        a,
        b,
    };
    for name in names {
        let ra = ga.get(name).map(Vec::as_slice).unwrap_or(&[]);
        let rb = gb.get(name).map(Vec::as_slice).unwrap_or(&[]);
        if ra.len() != rb.len() {
            sink.file(diff(
                format!("{name}.<count>"),
                ra.len().to_string(),
                rb.len().to_string(),
            ));
        }
        for (x, y) in ra.iter().zip(rb) {
            compared += 1;
            let mut differs = false;
            if x.media_type != y.media_type {
                differs = true;
                sink.file(diff(
                    format!("{name}.media_type"),
                    format!("{:?}", x.media_type),
                    format!("{:?}", y.media_type),
                ));
            }
            if x.data != y.data {
                differs = true;
                let at = x
                    .data
                    .iter()
                    .zip(&y.data)
                    .position(|(p, q)| p != q)
                    .unwrap_or_else(|| x.data.len().min(y.data.len()));
                sink.file(diff(
                    format!("{name}.data"),
                    format!("{} (first difference at byte {at})", bytes_text(&x.data)),
                    bytes_text(&y.data),
                ));
            }
            if differs {
                differing += 1;
            }
        }
    }
    (compared, differing)
}

#[cfg(test)]
mod tests {
    use super::*;
    use graspcue_log::mcap_read::{read_bytes, ChannelInfo, MetadataRecord, SchemaInfo};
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
