//! `info`: what a log holds, for any MCAP file (ours or another recorder's, e.g. rosbag2).
//!
//! Header profile and library, duration (first to last log time), message count, the topics
//! sorted by name with schema name, message encoding, count and mean rate (count / duration),
//! the metadata records (names and entries; long values shortened, with their length), the
//! attachments (name, media type, size), the chunk count of the summary statistics and the
//! chunks' compressions, and the reader's damage report. Nothing here needs graspcue metadata.

use crate::ReplayError;
use graspcue_log::dump::format_time;
use graspcue_log::mcap_read::{op, LogIndex, LogReader, MAGIC};
use graspcue_log::LogError;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Metadata values longer than this (in characters) are shortened.
pub const MAX_VALUE_CHARS: usize = 80;

/// Characters of a shortened value that are kept.
const SHORTENED_CHARS: usize = 60;

/// One topic.
#[derive(Clone, Debug, PartialEq)]
pub struct TopicInfo {
    pub topic: String,
    /// Schema name (several, comma-separated, when the topic has several channels; empty for
    /// a schemaless channel).
    pub schema_name: String,
    /// Message encoding, e.g. `cdr`.
    pub message_encoding: String,
    pub message_count: u64,
    /// `message_count / duration`; `None` when the log spans no time.
    pub rate_hz: Option<f64>,
}

/// One metadata entry as shown.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MetadataValue {
    /// The value, or its first characters followed by `…` when it is longer than
    /// [`MAX_VALUE_CHARS`].
    pub value: String,
    /// Length of the whole value, characters.
    pub chars: usize,
    pub shortened: bool,
}

/// One metadata record.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MetadataInfo {
    pub name: String,
    pub entries: BTreeMap<String, MetadataValue>,
}

/// One attachment.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AttachmentInfo {
    pub name: String,
    pub media_type: String,
    pub size_bytes: u64,
}

/// What a log holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Info {
    pub path: PathBuf,
    pub profile: Option<String>,
    pub library: Option<String>,
    /// First and last log time, ns (`None` without messages).
    pub start_nanos: Option<u64>,
    pub end_nanos: Option<u64>,
    /// Last minus first log time, s (0 without messages).
    pub duration_secs: f64,
    pub message_count: u64,
    /// Sorted by topic name.
    pub topics: Vec<TopicInfo>,
    /// Sorted by name (records of the same name in file order).
    pub metadata: Vec<MetadataInfo>,
    /// Sorted by name.
    pub attachments: Vec<AttachmentInfo>,
    /// Chunk count of the summary statistics, when the summary survived.
    pub chunk_count: Option<u64>,
    /// Chunks whose records the reader recovered.
    pub chunks_read: u64,
    /// Chunks per compression (`none` for uncompressed), for the chunks of the data section up
    /// to the first damaged record.
    pub compression: BTreeMap<String, u64>,
    /// The reader's damage report, one item per entry (empty for an intact file).
    pub damage: Vec<String>,
}

/// Reads `path` and describes it. Fails only when the file cannot be read. Only the scan of the
/// file runs (no message is read twice): memory is bounded by one chunk, not the file.
pub fn info(path: &Path) -> Result<Info, ReplayError> {
    let reader = LogReader::open(path)?;
    let compression = std::fs::File::open(path)
        .and_then(chunk_compressions_of)
        .map_err(|e| LogError::io(path, "read", e))?;
    Ok(info_of_index(path, reader.index(), &compression))
}

/// Describes a scanned log; `compression` as from [`chunk_compressions`].
pub fn info_of_index(path: &Path, log: &LogIndex, compression: &BTreeMap<String, u64>) -> Info {
    let (start_nanos, end_nanos) = (log.message_start_time, log.message_end_time);
    let duration_secs = match (start_nanos, end_nanos) {
        (Some(s), Some(e)) => (e - s) as f64 * 1e-9,
        _ => 0.0,
    };
    let counts = &log.channel_message_counts;
    struct Acc<'a> {
        schemas: BTreeSet<&'a str>,
        encodings: BTreeSet<&'a str>,
        count: u64,
    }
    let mut by_topic: BTreeMap<&str, Acc<'_>> = BTreeMap::new();
    for c in log.channels.values() {
        let acc = by_topic.entry(c.topic.as_str()).or_insert_with(|| Acc {
            schemas: BTreeSet::new(),
            encodings: BTreeSet::new(),
            count: 0,
        });
        acc.schemas.insert(
            log.schemas
                .get(&c.schema_id)
                .map(|s| s.name.as_str())
                .unwrap_or(""),
        );
        acc.encodings.insert(c.message_encoding.as_str());
        acc.count += counts.get(&c.id).copied().unwrap_or(0);
    }
    let join = |s: &BTreeSet<&str>| s.iter().copied().collect::<Vec<_>>().join(",");
    let topics = by_topic
        .into_iter()
        .map(|(topic, a)| TopicInfo {
            topic: topic.to_owned(),
            schema_name: join(&a.schemas),
            message_encoding: join(&a.encodings),
            message_count: a.count,
            rate_hz: (duration_secs > 0.0).then(|| a.count as f64 / duration_secs),
        })
        .collect();
    let mut metadata: Vec<MetadataInfo> = log
        .metadata
        .iter()
        .map(|m| MetadataInfo {
            name: m.name.clone(),
            entries: m
                .entries
                .iter()
                .map(|(k, v)| (k.clone(), shorten(v)))
                .collect(),
        })
        .collect();
    metadata.sort_by(|a, b| a.name.cmp(&b.name));
    let mut attachments: Vec<AttachmentInfo> = log
        .attachments
        .iter()
        .map(|a| AttachmentInfo {
            name: a.name.clone(),
            media_type: a.media_type.clone(),
            size_bytes: a.data.len() as u64,
        })
        .collect();
    attachments.sort_by(|a, b| a.name.cmp(&b.name));
    Info {
        path: path.to_path_buf(),
        profile: log.profile.clone(),
        library: log.library.clone(),
        start_nanos,
        end_nanos,
        duration_secs,
        message_count: log.message_count,
        topics,
        metadata,
        attachments,
        chunk_count: log.statistics.as_ref().map(|s| u64::from(s.chunk_count)),
        chunks_read: log.chunks_ok,
        compression: compression.clone(),
        damage: log.damage.items.iter().map(|d| d.to_string()).collect(),
    }
}

fn shorten(v: &str) -> MetadataValue {
    let chars = v.chars().count();
    if chars <= MAX_VALUE_CHARS {
        return MetadataValue {
            value: v.to_owned(),
            chars,
            shortened: false,
        };
    }
    let mut value: String = v.chars().take(SHORTENED_CHARS).collect();
    value.push('…');
    MetadataValue {
        value,
        chars,
        shortened: true,
    }
}

/// Chunks per compression name (`none` for uncompressed) of the chunk records at the top level
/// of the data section, walking records from the start magic until a record that does not fit
/// the file or the footer. (The robust reader keeps records, not chunk headers.)
pub fn chunk_compressions(data: &[u8]) -> BTreeMap<String, u64> {
    chunk_compressions_of(std::io::Cursor::new(data)).unwrap_or_default()
}

/// [`chunk_compressions`] of a file, reading only record headers (seeking past bodies).
pub fn chunk_compressions_of(mut r: impl Read + Seek) -> std::io::Result<BTreeMap<String, u64>> {
    let mut out = BTreeMap::new();
    let len = r.seek(SeekFrom::End(0))?;
    let mut magic = [0u8; 8];
    if len < MAGIC.len() as u64 {
        return Ok(out);
    }
    r.seek(SeekFrom::Start(0))?;
    r.read_exact(&mut magic)?;
    if magic != *MAGIC {
        return Ok(out);
    }
    let mut pos = MAGIC.len() as u64;
    while pos + 9 <= len {
        let mut h = [0u8; 9];
        r.seek(SeekFrom::Start(pos))?;
        r.read_exact(&mut h)?;
        let opcode = h[0];
        let mut l = [0u8; 8];
        l.copy_from_slice(&h[1..9]);
        let rlen = u64::from_le_bytes(l);
        let left = len - pos - 9;
        if rlen > left || opcode == op::FOOTER {
            break;
        }
        if opcode == op::CHUNK {
            // message_start_time u64, message_end_time u64, uncompressed_size u64,
            // uncompressed_crc u32, then compression as u32 length + UTF-8.
            let mut head = vec![0u8; rlen.min(32 + 256) as usize];
            r.read_exact(&mut head)?;
            let body = &head[..];
            let name = body.get(28..32).and_then(|n| {
                let n = u32::from_le_bytes([n[0], n[1], n[2], n[3]]) as usize;
                body.get(32..32usize.checked_add(n)?)
                    .and_then(|s| std::str::from_utf8(s).ok())
            });
            if let Some(name) = name {
                let name = if name.is_empty() { "none" } else { name };
                *out.entry(name.to_owned()).or_insert(0) += 1;
            }
        }
        pos += 9 + rlen;
    }
    Ok(out)
}

impl TopicInfo {
    fn rate_text(&self) -> String {
        self.rate_hz
            .map(|r| format!("{r:.1}"))
            .unwrap_or_else(|| "-".into())
    }
}

fn opt_text(s: &Option<String>) -> String {
    s.as_ref()
        .map(|s| format!("{s:?}"))
        .unwrap_or_else(|| "(unknown)".into())
}

impl Info {
    /// Aligned text: a summary block, the topic table, metadata, attachments, damage.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "file         {}", self.path.display());
        let _ = writeln!(s, "profile      {}", opt_text(&self.profile));
        let _ = writeln!(s, "library      {}", opt_text(&self.library));
        match (self.start_nanos, self.end_nanos) {
            (Some(a), Some(b)) => {
                let _ = writeln!(
                    s,
                    "duration     {:.3} s (log time {} s to {} s)",
                    self.duration_secs,
                    format_time(a),
                    format_time(b)
                );
            }
            _ => {
                let _ = writeln!(s, "duration     0 s (no messages)");
            }
        }
        let _ = writeln!(
            s,
            "messages     {} on {} topics",
            self.message_count,
            self.topics.len()
        );
        let compression = if self.compression.is_empty() {
            "compression unknown".to_owned()
        } else {
            self.compression
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = match self.chunk_count {
            Some(n) => writeln!(
                s,
                "chunks       {n} ({} read; {compression})",
                self.chunks_read
            ),
            None => writeln!(
                s,
                "chunks       {} read (no summary statistics; {compression})",
                self.chunks_read
            ),
        };
        if self.damage.is_empty() {
            let _ = writeln!(s, "damage       none");
        } else {
            let _ = writeln!(s, "damage       {} items", self.damage.len());
            for d in &self.damage {
                let _ = writeln!(s, "  {d}");
            }
        }
        s.push('\n');
        let w_topic = col_width("topic", self.topics.iter().map(|t| t.topic.as_str()));
        let w_schema = col_width("schema", self.topics.iter().map(|t| t.schema_name.as_str()));
        let w_enc = col_width(
            "encoding",
            self.topics.iter().map(|t| t.message_encoding.as_str()),
        );
        let _ = writeln!(
            s,
            "{:<w_topic$}  {:<w_schema$}  {:<w_enc$}  {:>9}  {:>9}",
            "topic", "schema", "encoding", "messages", "rate_hz"
        );
        for t in &self.topics {
            let _ = writeln!(
                s,
                "{:<w_topic$}  {:<w_schema$}  {:<w_enc$}  {:>9}  {:>9}",
                t.topic,
                t.schema_name,
                t.message_encoding,
                t.message_count,
                t.rate_text()
            );
        }
        s.push('\n');
        if self.metadata.is_empty() {
            let _ = writeln!(s, "metadata     none");
        } else {
            let _ = writeln!(s, "metadata");
            let w_name = col_width("", self.metadata.iter().map(|m| m.name.as_str()));
            for m in &self.metadata {
                let mut line = format!("  {:<w_name$}", m.name);
                for (k, v) in &m.entries {
                    let _ = write!(line, " {k}={:?}", v.value);
                    if v.shortened {
                        let _ = write!(line, " ({} chars)", v.chars);
                    }
                }
                let _ = writeln!(s, "{}", line.trim_end());
            }
        }
        if self.attachments.is_empty() {
            let _ = writeln!(s, "attachments  none");
        } else {
            let _ = writeln!(s, "attachments");
            let w_name = col_width("", self.attachments.iter().map(|a| a.name.as_str()));
            let w_type = col_width("", self.attachments.iter().map(|a| a.media_type.as_str()));
            for a in &self.attachments {
                let _ = writeln!(
                    s,
                    "  {:<w_name$}  {:<w_type$}  {} bytes",
                    a.name, a.media_type, a.size_bytes
                );
            }
        }
        s
    }

    /// Stable JSON (topics and metadata entries keyed by name, in sorted order).
    pub fn to_json(&self) -> serde_json::Value {
        let topics: serde_json::Map<String, serde_json::Value> = self
            .topics
            .iter()
            .map(|t| {
                (
                    t.topic.clone(),
                    serde_json::json!({
                        "schema_name": t.schema_name,
                        "message_encoding": t.message_encoding,
                        "message_count": t.message_count,
                        "rate_hz": t.rate_hz,
                    }),
                )
            })
            .collect();
        let metadata: Vec<serde_json::Value> = self
            .metadata
            .iter()
            .map(|m| {
                let entries: serde_json::Map<String, serde_json::Value> = m
                    .entries
                    .iter()
                    .map(|(k, v)| {
                        (
                            k.clone(),
                            serde_json::json!({
                                "value": v.value,
                                "chars": v.chars,
                                "shortened": v.shortened,
                            }),
                        )
                    })
                    .collect();
                serde_json::json!({ "name": m.name, "entries": entries })
            })
            .collect();
        let attachments: Vec<serde_json::Value> = self
            .attachments
            .iter()
            .map(|a| {
                serde_json::json!({
                    "name": a.name,
                    "media_type": a.media_type,
                    "size_bytes": a.size_bytes,
                })
            })
            .collect();
        serde_json::json!({
            "file": self.path.display().to_string(),
            "profile": self.profile,
            "library": self.library,
            "start_nanos": self.start_nanos,
            "end_nanos": self.end_nanos,
            "duration_secs": self.duration_secs,
            "message_count": self.message_count,
            "topics": topics,
            "metadata": metadata,
            "attachments": attachments,
            "chunk_count": self.chunk_count,
            "chunks_read": self.chunks_read,
            "compression": self.compression,
            "damage": self.damage,
        })
    }
}

fn col_width<'a>(header: &str, values: impl Iterator<Item = &'a str>) -> usize {
    values
        .map(|v| v.chars().count())
        .chain(std::iter::once(header.chars().count()))
        .max()
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use graspcue_log::mcap_write::{LogWriter, RawChannel, WriterOptions};
    use graspcue_log::msgs::{JointState, RosMessage};

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("graspcue-info-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn counts_rates_and_compression_of_a_small_log() {
        let path = temp("small.mcap");
        let mut w = LogWriter::create(&path, &WriterOptions::default()).unwrap();
        let id = w
            .add_raw_channel(&RawChannel {
                topic: "/joint_states".into(),
                schema_name: JointState::TYPE_NAME.into(),
                schema_encoding: "ros2msg".into(),
                schema_data: JointState::DEFINITION.as_bytes().to_vec(),
                message_encoding: "cdr".into(),
                metadata: BTreeMap::new(),
            })
            .unwrap();
        let data = JointState::default().encode().unwrap();
        for k in 0..11u64 {
            w.write_raw(id, 1_000_000_000 + k * 100_000_000, 0, &data)
                .unwrap();
        }
        w.write_metadata(
            "note",
            &[("long".to_owned(), "z".repeat(100))].into_iter().collect(),
        )
        .unwrap();
        w.finish().unwrap();
        let i = info(&path).unwrap();
        assert_eq!(i.message_count, 11);
        assert!((i.duration_secs - 1.0).abs() < 1e-12);
        assert_eq!(i.topics.len(), 1);
        assert_eq!(i.topics[0].message_count, 11);
        assert!((i.topics[0].rate_hz.unwrap() - 11.0).abs() < 1e-9);
        assert_eq!(i.chunk_count, Some(1));
        assert_eq!(i.compression.get("zstd"), Some(&1));
        let v = &i.metadata[0].entries["long"];
        assert!(v.shortened && v.chars == 100 && v.value.chars().count() == 61);
        assert!(i.damage.is_empty());
        let text = i.to_text();
        assert!(text.contains("(100 chars)"), "{text}");
        assert_eq!(i.to_json()["topics"]["/joint_states"]["message_count"], 11);
        // A truncated copy: still described, with its damage.
        let bytes = std::fs::read(&path).unwrap();
        let cut = temp("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let d = info(&cut).unwrap();
        assert!(!d.damage.is_empty());
        assert!(info(&temp("missing.mcap")).is_err());
    }

    #[test]
    fn compressions_of_garbage_are_empty() {
        assert!(chunk_compressions(b"").is_empty());
        assert!(
            chunk_compressions(b"\x89MCAP0\r\n\x06\xff\xff\xff\xff\xff\xff\xff\xff").is_empty()
        );
    }
}
