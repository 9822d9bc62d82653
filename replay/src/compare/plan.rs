//! The comparison of two logs: each side's topics, schemas and counts, the whole-file
//! differences (damage, topics, schemas, counts; metadata and attachments at the end), and the
//! messages of both sides read in step, the i-th message of a topic in A paired with the i-th in
//! B (a message is kept only until its pair arrives).

use super::fields::compare_message;
use super::records::{compare_attachments, compare_metadata};
use super::{CompareOptions, CompareReport, Difference, DifferenceKind, TopicComparison, ABSENT};
use crate::ReplayError;
use graspcue_log::mcap_read::{
    decode_message, AttachmentRecord, ChannelInfo, DamageReport, LogContents, LogIndex, LogMessage,
    MessageRef, MessageStream, MetadataRecord, SchemaInfo,
};
use graspcue_log::msgs::Decoded;
use graspcue_log::LogError;
use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::io::{Read, Seek};
use std::path::Path;

/// What one side is, besides its messages.
pub(super) struct Side<'a> {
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

    pub(super) fn of_contents(log: &'a LogContents, per_channel: &BTreeMap<u16, u64>) -> Self {
        Side::new(
            &log.schemas,
            &log.channels,
            &log.metadata,
            &log.attachments,
            &log.damage,
            per_channel,
        )
    }

    pub(super) fn of_index(index: &'a LogIndex) -> Self {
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

    pub(super) fn decode(&self, m: &MessageRef<'_>) -> Result<Decoded, LogError> {
        decode_message(self.schemas, self.channels, m)
    }
}

/// One side's messages in log-time order: read whole, or streamed.
pub(super) enum Messages<'a, R> {
    Contents(std::slice::Iter<'a, LogMessage>),
    Stream(MessageStream<'a, R>),
}

impl<R: Read + Seek> Messages<'_, R> {
    pub(super) fn next(&mut self) -> Option<Result<MessageRef<'_>, LogError>> {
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
pub(super) struct Sink {
    max: usize,
    count: u64,
    file_level: Vec<Difference>,
    messages: Vec<Difference>,
}

impl Sink {
    /// Whole-file differences are few (one per topic, metadata entry, attachment): all kept
    /// until the report is put in order.
    pub(super) fn file(&mut self, d: Difference) {
        self.count += 1;
        self.file_level.push(d);
    }
}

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
pub(super) struct Plan<'o> {
    options: &'o CompareOptions,
    sink: Sink,
    topics: BTreeMap<String, TopicState>,
    max_err: f64,
}

impl<'o> Plan<'o> {
    pub(super) fn new(
        sa: &Side<'_>,
        sb: &Side<'_>,
        options: &'o CompareOptions,
    ) -> Result<Self, ReplayError> {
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
    pub(super) fn streamed(&self) -> Vec<&str> {
        self.topics
            .iter()
            .filter(|(_, t)| t.both)
            .map(|(n, _)| n.as_str())
            .collect()
    }

    /// Reads both sides' messages in step (the side behind in log time first), pairing the
    /// i-th message of a topic in A with the i-th in B.
    pub(super) fn run<R1: Read + Seek, R2: Read + Seek>(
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

    pub(super) fn finish(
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
