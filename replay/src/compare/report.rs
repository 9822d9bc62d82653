//! The report of a comparison: what differs (whole-file differences, then messages by log
//! time), per-topic counts, as text and as stable JSON.

use graspcue_log::dump::format_time;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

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
