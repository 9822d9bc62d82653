//! Robust MCAP reader: everything that survived, plus a report of what did not, in memory
//! bounded by a chunk whatever the size of the file.
//!
//! Reading is two passes over the file:
//! 1. **The scan** ([`LogReader::open`]) walks the file record by record with our own
//!    top-level framing (opcode `u8`, length `u64` LE, body), without relying on the summary
//!    section; record bodies are parsed by the `mcap` crate's own parsers
//!    ([`mcap::parse_record`], [`mcap::records`]), with checks of our own on top (exact lengths,
//!    reserved ids). Each chunk is decompressed (none, lz4, zstd) and its `uncompressed_crc`
//!    checked; the records of every complete, CRC-valid chunk and every valid unchunked record
//!    are kept. When a record is damaged (CRC mismatch, bad length, garbage bytes, truncation)
//!    the scanner notes it in the [`DamageReport`] and resynchronises on the next plausible
//!    top-level record, so damage in the middle of a file loses only the damaged part. A chunk
//!    cut short by the end of the file (a recorder killed while writing it, a partial copy)
//!    gives back every complete record of the longest prefix its compressed bytes decode to;
//!    its CRC cannot be checked, which the report says. The summary section, when present,
//!    supplies channels whose data-section copy was lost (only when its CRC holds), the
//!    expected message count (a shortfall is reported); the data-section CRC and attachment
//!    CRCs are checked. The scan keeps schemas, channels, metadata, attachments, statistics
//!    and the damage in a [`LogIndex`], and of the messages only where they are and, per
//!    channel, how many over which log times.
//! 2. **The messages** ([`LogReader::messages`], [`LogReader::messages_on`]) come in log-time
//!    order (stable: ties keep file order), read again chunk by chunk ([`MessageStream`]). Our
//!    writer's chunks follow each other in time, so one chunk is in memory at a time; another
//!    writer's chunks that overlap in time are merged, holding the overlapping chunks.
//!
//! The file is read through a window ([`std::io::Read`] + [`std::io::Seek`], not
//! memory-mapped: a mapped file's pages count as resident memory as they are touched, and a file
//! cut while mapped kills the reader with `SIGBUS`), so memory is the window plus one
//! decompressed chunk (or the chunks that overlap in time), not the file.
//!
//! Nothing here panics or reports an error on bad input; only failing to read the file at all
//! (or the file changing between the two passes) is an error.
//!
//! [`read_file`] / [`read_bytes`] read everything into a [`LogContents`] (small logs, tests);
//! [`LogContents`] decodes messages to [`Decoded`] by schema name, and [`recover`] rewrites what
//! survived as a valid file.

mod records;
mod scan;
mod source;
mod stream;

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::fs::File;
use std::io::{Cursor, Read, Seek};
use std::path::{Path, PathBuf};

use crate::error::{LogError, Result};
use crate::mcap_write::{LogWriter, RawChannel, WriterOptions, SCHEMA_ENCODING};
use crate::msgs::{definition_of, Decoded, RosMessage};
use crate::topics::Topic;

pub use mcap::records::op;
pub use stream::{MessageRef, MessageStream};

use records::opcode_name;
use scan::Unit;
use source::Src;

/// The MCAP magic bytes (start and end of a file).
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// What was recovered of a chunk cut short.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Salvage {
    /// Complete message records kept.
    pub messages: u64,
    /// Bytes the chunk's start decompressed to (complete records are kept of them).
    pub decoded_bytes: u64,
}

/// What was found wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DamageKind {
    /// The file does not start with the MCAP magic.
    BadStartMagic,
    /// No header record after the magic.
    MissingHeader,
    /// A chunk's decompressed records do not match its `uncompressed_crc`.
    ChunkCrcMismatch {
        /// CRC stored in the chunk.
        stored: u32,
        /// CRC of the decompressed records.
        computed: u32,
    },
    /// A chunk could not be decompressed.
    ChunkDecompression {
        /// The chunk's compression.
        compression: String,
        /// The decompressor's complaint.
        problem: String,
    },
    /// A chunk uses a compression this reader does not know.
    UnsupportedCompression(String),
    /// A chunk decompressed to another size than it declares.
    ChunkSizeMismatch {
        /// Declared uncompressed size.
        declared: u64,
        /// Actual size.
        actual: u64,
    },
    /// A record inside a (CRC-valid or unchecked) chunk is malformed; the chunk's later records
    /// are lost.
    BadRecordInChunk {
        /// Offset of the record inside the decompressed chunk.
        inner_offset: u64,
        /// Opcode.
        opcode: u8,
        /// Problem.
        problem: String,
    },
    /// The file ends inside a record (e.g. a chunk): the record is lost.
    Truncated {
        /// Opcode of the cut record.
        opcode: u8,
        /// Offset where the file ends.
        file_end: u64,
        /// Length the record declares (`u64::MAX` for a chunk the writer never finished).
        declared_len: u64,
        /// For a chunk whose header survived: what was recovered of its records.
        salvaged: Option<Salvage>,
    },
    /// A top-level record could not be parsed; the bytes up to the next plausible record were
    /// skipped.
    BadRecord {
        /// Opcode read.
        opcode: u8,
        /// Problem.
        problem: String,
        /// Bytes skipped.
        skipped: u64,
    },
    /// Bytes that are no record were skipped (to the next plausible record or the end).
    Garbage {
        /// Bytes skipped.
        skipped: u64,
    },
    /// An attachment's CRC does not match.
    AttachmentCrcMismatch {
        /// Attachment name.
        name: String,
    },
    /// The data section CRC (in the data end record) does not match.
    DataSectionCrcMismatch {
        /// Stored.
        stored: u32,
        /// Computed.
        computed: u32,
    },
    /// The summary section CRC (in the footer) does not match.
    SummaryCrcMismatch {
        /// Stored.
        stored: u32,
        /// Computed.
        computed: u32,
    },
    /// The data section has no data end record (the file was not finished).
    MissingDataEnd,
    /// There is no summary section.
    MissingSummary,
    /// There is no footer.
    MissingFooter,
    /// The file does not end with the MCAP magic.
    BadEndMagic,
    /// Two records with the same id disagree; the first is kept.
    ConflictingRecord {
        /// What, e.g. `channel 3`.
        what: String,
    },
    /// Messages refer to a channel id no surviving channel record defines; they are dropped.
    UnknownChannel {
        /// The channel id.
        channel_id: u16,
    },
    /// Message records outside chunks in a file that has chunks: taken for damage, dropped.
    UnchunkedMessagesIgnored {
        /// How many.
        count: u64,
    },
    /// The summary's statistics count more messages than were recovered.
    MessagesMissing {
        /// Count in the statistics.
        expected: u64,
        /// Count recovered.
        recovered: u64,
    },
}

/// One damaged place of a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset in the file of the damaged record or region (for whole-file problems, the
    /// file length or 0).
    pub offset: u64,
    /// What is wrong.
    pub kind: DamageKind,
    /// Messages known to be lost here, when countable (from the chunk's own records or the
    /// message index records that follow it).
    pub messages_lost: Option<u64>,
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = self.offset;
        match &self.kind {
            DamageKind::BadStartMagic => write!(f, "offset 0: file does not start with the MCAP magic")?,
            DamageKind::MissingHeader => write!(f, "offset {o}: no header record")?,
            DamageKind::ChunkCrcMismatch { stored, computed } => write!(
                f,
                "chunk at offset {o}: CRC mismatch (stored {stored:08x}, computed {computed:08x})"
            )?,
            DamageKind::ChunkDecompression { compression, problem } => write!(
                f,
                "chunk at offset {o}: cannot decompress {compression}: {problem}"
            )?,
            DamageKind::UnsupportedCompression(c) => {
                write!(f, "chunk at offset {o}: unsupported compression {c:?}")?
            }
            DamageKind::ChunkSizeMismatch { declared, actual } => write!(
                f,
                "chunk at offset {o}: declares {declared} uncompressed bytes, holds {actual}"
            )?,
            DamageKind::BadRecordInChunk { inner_offset, opcode, problem } => write!(
                f,
                "chunk at offset {o}: bad {} record at inner offset {inner_offset}: {problem}; rest of the chunk lost",
                opcode_name(*opcode)
            )?,
            DamageKind::Truncated {
                opcode,
                file_end,
                declared_len,
                salvaged,
            } => {
                if *opcode == op::CHUNK && *declared_len == u64::MAX {
                    write!(
                        f,
                        "file truncated at offset {file_end} inside an unfinished chunk starting at offset {o} (the writer stopped while writing it)"
                    )?
                } else {
                    write!(
                        f,
                        "file truncated at offset {file_end} inside a {} record starting at offset {o} (declared length {declared_len})",
                        opcode_name(*opcode)
                    )?
                }
                if let Some(s) = salvaged {
                    write!(
                        f,
                        "; {} complete messages recovered from the {} bytes its start decompresses to (its CRC could not be checked)",
                        s.messages, s.decoded_bytes
                    )?
                }
            }
            DamageKind::BadRecord { opcode, problem, skipped } => write!(
                f,
                "offset {o}: bad {} record (opcode 0x{opcode:02x}): {problem}; skipped {skipped} bytes",
                opcode_name(*opcode)
            )?,
            DamageKind::Garbage { skipped } => {
                write!(f, "offset {o}: {skipped} bytes that are not MCAP records skipped")?
            }
            DamageKind::AttachmentCrcMismatch { name } => {
                write!(f, "attachment {name:?} at offset {o}: CRC mismatch; attachment dropped")?
            }
            DamageKind::DataSectionCrcMismatch { stored, computed } => write!(
                f,
                "data end at offset {o}: data section CRC mismatch (stored {stored:08x}, computed {computed:08x})"
            )?,
            DamageKind::SummaryCrcMismatch { stored, computed } => write!(
                f,
                "footer at offset {o}: summary section CRC mismatch (stored {stored:08x}, computed {computed:08x})"
            )?,
            DamageKind::MissingDataEnd => {
                write!(f, "offset {o}: no data end record (file not finished)")?
            }
            DamageKind::MissingSummary => write!(f, "offset {o}: missing summary section")?,
            DamageKind::MissingFooter => write!(f, "offset {o}: missing footer")?,
            DamageKind::BadEndMagic => {
                write!(f, "offset {o}: file does not end with the MCAP magic")?
            }
            DamageKind::ConflictingRecord { what } => {
                write!(f, "offset {o}: {what} redefined differently; first kept")?
            }
            DamageKind::UnknownChannel { channel_id } => write!(
                f,
                "messages on channel id {channel_id}, whose channel record was lost, dropped"
            )?,
            DamageKind::UnchunkedMessagesIgnored { count } => write!(
                f,
                "offset {o}: {count} message records outside chunks in a chunked file taken for damage and dropped"
            )?,
            DamageKind::MessagesMissing { expected, recovered } => write!(
                f,
                "summary statistics count {expected} messages, {recovered} recovered"
            )?,
        }
        if let Some(n) = self.messages_lost {
            write!(f, "; {n} messages lost")?;
        }
        Ok(())
    }
}

/// Everything found wrong with a file; empty for an intact file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DamageReport {
    /// The damaged places, in file order (whole-file findings last).
    pub items: Vec<Damage>,
}

impl DamageReport {
    /// Whether the file is intact.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Messages known to be lost (a lower bound when some losses are uncountable).
    pub fn messages_lost(&self) -> u64 {
        let counted: u64 = self.items.iter().filter_map(|d| d.messages_lost).sum();
        let missing = self
            .items
            .iter()
            .find_map(|d| match d.kind {
                DamageKind::MessagesMissing {
                    expected,
                    recovered,
                } => Some(expected.saturating_sub(recovered)),
                _ => None,
            })
            .unwrap_or(0);
        counted.max(missing)
    }
}

impl fmt::Display for DamageReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.items.is_empty() {
            return f.write_str("no damage");
        }
        for (i, d) in self.items.iter().enumerate() {
            if i > 0 {
                f.write_str("\n")?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

/// A schema record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaInfo {
    /// Id.
    pub id: u16,
    /// Name, e.g. `graspcue_msgs/msg/Cue`.
    pub name: String,
    /// Encoding, e.g. `ros2msg`.
    pub encoding: String,
    /// Data (the definition text).
    pub data: Vec<u8>,
}

/// A channel record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Id.
    pub id: u16,
    /// Schema id (0 for none).
    pub schema_id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding, e.g. `cdr`.
    pub message_encoding: String,
    /// Metadata (e.g. `offered_qos_profiles`).
    pub metadata: BTreeMap<String, String>,
}

/// A message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogMessage {
    /// Channel id (see [`LogContents::channels`]).
    pub channel_id: u16,
    /// Sequence number.
    pub sequence: u32,
    /// Log time (sim time), ns.
    pub log_time: u64,
    /// Publish time (sim time), ns.
    pub publish_time: u64,
    /// Payload (CDR).
    pub data: Vec<u8>,
}

/// A metadata record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Name.
    pub name: String,
    /// Entries.
    pub entries: BTreeMap<String, String>,
}

/// An attachment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentRecord {
    /// Name (file name).
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Log time, ns.
    pub log_time: u64,
    /// Create time, ns.
    pub create_time: u64,
    /// Content.
    pub data: Vec<u8>,
}

/// Summary statistics, as stored in the file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Statistics {
    /// Messages.
    pub message_count: u64,
    /// Schemas.
    pub schema_count: u16,
    /// Channels.
    pub channel_count: u32,
    /// Attachments.
    pub attachment_count: u32,
    /// Metadata records.
    pub metadata_count: u32,
    /// Chunks.
    pub chunk_count: u32,
    /// Earliest log time.
    pub message_start_time: u64,
    /// Latest log time.
    pub message_end_time: u64,
    /// Messages per channel id.
    pub channel_message_counts: BTreeMap<u16, u64>,
}

/// A decoded message with its topic and times.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedMessage {
    /// Topic.
    pub topic: String,
    /// Log time (sim time), ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// The message.
    pub message: Decoded,
}

/// What a log holds, as far as it survived.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct LogContents {
    /// Header profile (`ros2`), if the header survived.
    pub profile: Option<String>,
    /// Header library, if the header survived.
    pub library: Option<String>,
    /// Schemas by id.
    pub schemas: BTreeMap<u16, SchemaInfo>,
    /// Channels by id.
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// Messages in log-time order (ties in file order).
    pub messages: Vec<LogMessage>,
    /// Metadata records in file order.
    pub metadata: Vec<MetadataRecord>,
    /// Attachments in file order.
    pub attachments: Vec<AttachmentRecord>,
    /// Summary statistics, if the summary survived.
    pub statistics: Option<Statistics>,
    /// Number of chunks whose records were recovered.
    pub chunks_ok: u64,
    /// What was lost.
    pub damage: DamageReport,
}

/// What the scan of a log found: everything but the messages themselves (see
/// [`LogReader::messages`]). The fields mean what they mean in [`LogContents`].
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct LogIndex {
    /// Header profile (`ros2`), if the header survived.
    pub profile: Option<String>,
    /// Header library, if the header survived.
    pub library: Option<String>,
    /// Schemas by id.
    pub schemas: BTreeMap<u16, SchemaInfo>,
    /// Channels by id.
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// Metadata records in file order.
    pub metadata: Vec<MetadataRecord>,
    /// Attachments in file order.
    pub attachments: Vec<AttachmentRecord>,
    /// Summary statistics, if the summary survived.
    pub statistics: Option<Statistics>,
    /// Number of chunks whose records were recovered.
    pub chunks_ok: u64,
    /// What was lost.
    pub damage: DamageReport,
    /// Messages recovered (what [`LogReader::messages`] gives).
    pub message_count: u64,
    /// Messages recovered per channel id.
    pub channel_message_counts: BTreeMap<u16, u64>,
    /// Earliest log time of the messages recovered.
    pub message_start_time: Option<u64>,
    /// Latest log time of the messages recovered.
    pub message_end_time: Option<u64>,
}

fn decode_with(
    schemas: &BTreeMap<u16, SchemaInfo>,
    channels: &BTreeMap<u16, ChannelInfo>,
    channel_id: u16,
    data: &[u8],
) -> Result<Decoded> {
    let channel = channels.get(&channel_id);
    let schema = channel.and_then(|c| schemas.get(&c.schema_id));
    let topic = channel.map(|c| c.topic.clone()).unwrap_or_default();
    let unknown = || LogError::UnknownSchema {
        topic: topic.clone(),
        schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
        schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
        message_encoding: channel
            .map(|c| c.message_encoding.clone())
            .unwrap_or_default(),
    };
    let (Some(channel), Some(schema)) = (channel, schema) else {
        return Err(unknown());
    };
    if channel.message_encoding != crate::mcap_write::MESSAGE_ENCODING
        || schema.encoding != SCHEMA_ENCODING
    {
        return Err(unknown());
    }
    match Decoded::decode(&schema.name, data) {
        None => Err(unknown()),
        Some(Ok(d)) => Ok(d),
        Some(Err(e)) => Err(LogError::Cdr {
            type_name: schema.name.clone(),
            topic: Some(topic.clone()),
            source: e,
        }),
    }
}

/// Decodes a message by its channel's schema name, with these tables (what
/// [`LogIndex::decode`] and [`LogContents::decode`] do).
pub fn decode_message(
    schemas: &BTreeMap<u16, SchemaInfo>,
    channels: &BTreeMap<u16, ChannelInfo>,
    m: &MessageRef<'_>,
) -> Result<Decoded> {
    decode_with(schemas, channels, m.channel_id, m.data)
}

fn mismatches(schemas: &BTreeMap<u16, SchemaInfo>) -> Vec<&SchemaInfo> {
    schemas
        .values()
        .filter(|s| definition_of(&s.name).is_some_and(|d| d.as_bytes() != s.data.as_slice()))
        .collect()
}

fn typed_with<M: RosMessage>(topic: &str, data: &[u8]) -> Result<M> {
    M::decode(data).map_err(|e| LogError::Cdr {
        type_name: M::TYPE_NAME.to_owned(),
        topic: Some(topic.to_owned()),
        source: e,
    })
}

impl LogIndex {
    /// The channel of a channel id.
    pub fn channel(&self, channel_id: u16) -> Option<&ChannelInfo> {
        self.channels.get(&channel_id)
    }

    /// The topic of a channel id (empty if unknown, which the reader never returns).
    pub fn topic(&self, channel_id: u16) -> &str {
        self.channel(channel_id).map_or("", |c| c.topic.as_str())
    }

    /// The schema of a channel id.
    pub fn schema(&self, channel_id: u16) -> Option<&SchemaInfo> {
        self.channel(channel_id)
            .and_then(|c| self.schemas.get(&c.schema_id))
    }

    /// The channel ids of `topic`.
    pub fn channel_ids(&self, topic: &str) -> Vec<u16> {
        self.channels
            .values()
            .filter(|c| c.topic == topic)
            .map(|c| c.id)
            .collect()
    }

    /// Messages recovered on `topic`.
    pub fn message_count_on(&self, topic: &str) -> u64 {
        self.channel_ids(topic)
            .iter()
            .filter_map(|id| self.channel_message_counts.get(id))
            .sum()
    }

    /// The first metadata record named `name`.
    pub fn metadata_named(&self, name: &str) -> Option<&MetadataRecord> {
        self.metadata.iter().find(|m| m.name == name)
    }

    /// The run and scenario metadata records, typed.
    pub fn log_meta(&self) -> crate::run_meta::LogMeta {
        crate::run_meta::LogMeta::from_records(&self.metadata)
    }

    /// Decodes one message by its schema name.
    pub fn decode(&self, m: &MessageRef<'_>) -> Result<Decoded> {
        decode_with(&self.schemas, &self.channels, m.channel_id, m.data)
    }

    /// Decodes one message as `M` (whatever its schema says), errors naming its topic.
    pub fn decode_as<M: RosMessage>(&self, m: &MessageRef<'_>) -> Result<M> {
        typed_with(self.topic(m.channel_id), m.data)
    }

    /// Schemas whose text differs from this crate's definition of the same type name.
    pub fn schema_mismatches(&self) -> Vec<&SchemaInfo> {
        mismatches(&self.schemas)
    }
}

impl LogContents {
    /// The index and the messages of a log read whole.
    pub fn from_parts(index: LogIndex, messages: Vec<LogMessage>) -> LogContents {
        LogContents {
            profile: index.profile,
            library: index.library,
            schemas: index.schemas,
            channels: index.channels,
            messages,
            metadata: index.metadata,
            attachments: index.attachments,
            statistics: index.statistics,
            chunks_ok: index.chunks_ok,
            damage: index.damage,
        }
    }

    /// The channel of a message.
    pub fn channel_of(&self, m: &LogMessage) -> Option<&ChannelInfo> {
        self.channels.get(&m.channel_id)
    }

    /// The topic of a message (empty if unknown, which the reader never returns).
    pub fn topic_of(&self, m: &LogMessage) -> &str {
        self.channel_of(m).map(|c| c.topic.as_str()).unwrap_or("")
    }

    /// The schema of a message.
    pub fn schema_of(&self, m: &LogMessage) -> Option<&SchemaInfo> {
        self.channel_of(m)
            .and_then(|c| self.schemas.get(&c.schema_id))
    }

    /// The channel ids of `topic`, ascending.
    pub fn channel_ids(&self, topic: &str) -> Vec<u16> {
        self.channels
            .values()
            .filter(|c| c.topic == topic)
            .map(|c| c.id)
            .collect()
    }

    /// Messages on `topic`, in log-time order.
    pub fn messages_on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a LogMessage> + 'a {
        let ids = self.channel_ids(topic);
        self.messages
            .iter()
            .filter(move |m| ids.contains(&m.channel_id))
    }

    /// Rewrites the first message on `topic` that `select` picks (given its count among the
    /// topic's messages, from 0, and the message decoded as `M`): `change` edits it and it is
    /// encoded back in place, its record (times, sequence) kept. Returns its log time, or
    /// `None` when no message was picked. A message of the topic that is not an `M` is an
    /// error naming the type and the topic. For making a log with a known difference (a test
    /// of verify, a tampered copy).
    pub fn rewrite_first<M: RosMessage>(
        &mut self,
        topic: &str,
        select: impl Fn(usize, &M) -> bool,
        change: impl FnOnce(&mut M),
    ) -> Result<Option<u64>> {
        let cdr = |source| LogError::Cdr {
            type_name: M::TYPE_NAME.to_owned(),
            topic: Some(topic.to_owned()),
            source,
        };
        let ids = self.channel_ids(topic);
        let mut k = 0;
        for m in self.messages.iter_mut() {
            if !ids.contains(&m.channel_id) {
                continue;
            }
            let mut msg = M::decode(&m.data).map_err(cdr)?;
            if select(k, &msg) {
                change(&mut msg);
                m.data = msg.encode().map_err(cdr)?;
                return Ok(Some(m.log_time));
            }
            k += 1;
        }
        Ok(None)
    }

    /// The first metadata record named `name`.
    pub fn metadata_named(&self, name: &str) -> Option<&MetadataRecord> {
        self.metadata.iter().find(|m| m.name == name)
    }

    /// The run and scenario metadata records, typed.
    pub fn log_meta(&self) -> crate::run_meta::LogMeta {
        crate::run_meta::LogMeta::from_records(&self.metadata)
    }

    /// Decodes one message by its schema name.
    pub fn decode(&self, m: &LogMessage) -> Result<Decoded> {
        decode_with(&self.schemas, &self.channels, m.channel_id, &m.data)
    }

    /// Decodes every message: the decoded ones in log-time order, and one error per message
    /// that could not be decoded (reported, not fatal).
    pub fn decode_all(&self) -> (Vec<DecodedMessage>, Vec<LogError>) {
        let mut ok = Vec::with_capacity(self.messages.len());
        let mut errors = Vec::new();
        for m in &self.messages {
            match self.decode(m) {
                Ok(message) => ok.push(DecodedMessage {
                    topic: self.topic_of(m).to_owned(),
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                    message,
                }),
                Err(e) => errors.push(e),
            }
        }
        (ok, errors)
    }

    /// The messages of `topic` decoded as `M`, with their log times.
    pub fn typed<M: RosMessage>(&self, topic: &Topic<M>) -> Vec<(u64, Result<M>)> {
        self.messages_on(topic.name())
            .map(|m| (m.log_time, typed_with(topic.name(), &m.data)))
            .collect()
    }

    /// Channels whose schema text differs from this crate's definition of the same type name
    /// (a log written by another version); their messages are still decoded by name.
    pub fn schema_mismatches(&self) -> Vec<&SchemaInfo> {
        mismatches(&self.schemas)
    }
}

/// A log being read: the scan done ([`LogReader::index`]), the messages to stream
/// ([`LogReader::messages`]) as often as needed.
pub struct LogReader<R> {
    src: Src<R>,
    index: LogIndex,
    units: Vec<Unit>,
    path: PathBuf,
}

impl<R> fmt::Debug for LogReader<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LogReader")
            .field("path", &self.path)
            .field("messages", &self.index.message_count)
            .finish_non_exhaustive()
    }
}

impl LogReader<File> {
    /// Opens `path` and scans it. Fails only if the file cannot be read; damage goes in
    /// [`LogIndex::damage`].
    pub fn open(path: impl AsRef<Path>) -> Result<LogReader<File>> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|e| LogError::io(path, "read", e))?;
        LogReader::with_path(file, path)
    }
}

impl<R: Read + Seek> LogReader<R> {
    /// Scans a log from any seekable reader.
    pub fn new(reader: R) -> Result<LogReader<R>> {
        LogReader::with_path(reader, Path::new("<stream>"))
    }

    /// Scans a log, naming it `path` in errors.
    pub fn with_path(reader: R, path: &Path) -> Result<LogReader<R>> {
        let io = |e| LogError::io(path, "read", e);
        let mut src = Src::new(reader).map_err(io)?;
        let scanned = scan::scan(&mut src).map_err(io)?;
        Ok(LogReader {
            src,
            index: scanned.index,
            units: scanned.units,
            path: path.to_path_buf(),
        })
    }

    /// What the scan found.
    pub fn index(&self) -> &LogIndex {
        &self.index
    }

    /// The path given when opening.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Every message recovered, in log-time order (ties in file order).
    pub fn messages(&mut self) -> MessageStream<'_, R> {
        MessageStream::new(
            &mut self.src,
            &self.index,
            &mut self.units,
            &self.path,
            None,
        )
    }

    /// The messages of these topics, in log-time order; only the chunks that hold them are
    /// read.
    pub fn messages_on(&mut self, topics: &[&str]) -> MessageStream<'_, R> {
        MessageStream::new(
            &mut self.src,
            &self.index,
            &mut self.units,
            &self.path,
            Some(topics),
        )
    }

    /// Reads every message into memory.
    pub fn into_contents(mut self) -> Result<LogContents> {
        let mut messages = Vec::with_capacity(self.index.message_count as usize);
        self.messages().for_each(|m| {
            messages.push(m.to_message());
            Ok(())
        })?;
        Ok(LogContents::from_parts(self.index, messages))
    }
}

/// Reads a file whole. Fails only if the file cannot be read; damage goes in
/// [`LogContents::damage`].
pub fn read_file(path: impl AsRef<Path>) -> Result<LogContents> {
    LogReader::open(path)?.into_contents()
}

/// Reads a whole stream (e.g. stdin) and scans it.
pub fn read_from(mut reader: impl Read) -> Result<LogContents> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|source| LogError::Stream {
            action: "read MCAP stream",
            source,
        })?;
    Ok(read_bytes(&bytes))
}

/// Scans an MCAP file held in memory. Never fails, never panics.
pub fn read_bytes(data: &[u8]) -> LogContents {
    // Reading from memory cannot fail, nor can the bytes change between the passes.
    LogReader::with_path(Cursor::new(data), Path::new("<memory>"))
        .and_then(LogReader::into_contents)
        .unwrap_or_default()
}

/// Rewrites the damaged file `input` as a valid MCAP file `output` with every schema, channel,
/// message, metadata record and attachment that survived, and returns what was lost. Fails only
/// on I/O errors (reading `input`, writing `output`). The messages are streamed: memory is
/// bounded by a chunk, not the file.
pub fn recover(input: impl AsRef<Path>, output: impl AsRef<Path>) -> Result<DamageReport> {
    let mut reader = LogReader::open(input)?;
    let index = reader.index().clone();
    let mut w = Rewriter::new(
        &index.library,
        &index.metadata,
        &index.attachments,
        output,
        &WriterOptions::default(),
    )?;
    let mut stream = reader.messages();
    while let Some(m) = stream.next_message() {
        let m = m?;
        w.message(&index.schemas, &index.channels, &m)?;
    }
    w.finish(&index.schemas, &index.channels)?;
    Ok(index.damage)
}

/// Writes `contents` (e.g. what [`read_file`] recovered) as a new valid file: metadata and
/// attachments first, then the messages in log-time order with their original sequence numbers.
pub fn write_contents(
    contents: &LogContents,
    output: impl AsRef<Path>,
    options: &WriterOptions,
) -> Result<crate::mcap_write::WriteSummary> {
    let mut w = Rewriter::new(
        &contents.library,
        &contents.metadata,
        &contents.attachments,
        output,
        options,
    )?;
    for m in &contents.messages {
        let m = MessageRef {
            channel_id: m.channel_id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: &m.data,
        };
        w.message(&contents.schemas, &contents.channels, &m)?;
    }
    w.finish(&contents.schemas, &contents.channels)
}

/// Writes what a log holds into a new file, message by message.
struct Rewriter {
    w: LogWriter,
    /// Channel ids of the input to those of the output.
    ids: HashMap<u16, u16>,
}

fn raw_channel(schemas: &BTreeMap<u16, SchemaInfo>, c: &ChannelInfo) -> RawChannel {
    let schema = schemas.get(&c.schema_id);
    RawChannel {
        topic: c.topic.clone(),
        schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
        schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
        schema_data: schema.map(|s| s.data.clone()).unwrap_or_default(),
        message_encoding: c.message_encoding.clone(),
        metadata: c.metadata.clone(),
    }
}

impl Rewriter {
    fn new(
        library: &Option<String>,
        metadata: &[MetadataRecord],
        attachments: &[AttachmentRecord],
        output: impl AsRef<Path>,
        options: &WriterOptions,
    ) -> Result<Rewriter> {
        let mut options = options.clone();
        if let Some(lib) = library {
            options.library = format!(
                "{lib}; rewritten by graspcue-log {}",
                env!("CARGO_PKG_VERSION")
            );
        }
        let mut w = LogWriter::create(output, &options)?;
        for md in metadata {
            w.write_metadata(&md.name, &md.entries)?;
        }
        for a in attachments {
            w.attach_with_times(&a.name, &a.media_type, a.log_time, a.create_time, &a.data)?;
        }
        Ok(Rewriter {
            w,
            ids: HashMap::new(),
        })
    }

    fn message(
        &mut self,
        schemas: &BTreeMap<u16, SchemaInfo>,
        channels: &BTreeMap<u16, ChannelInfo>,
        m: &MessageRef<'_>,
    ) -> Result<()> {
        let id = match self.ids.get(&m.channel_id) {
            Some(&id) => id,
            None => {
                let Some(c) = channels.get(&m.channel_id) else {
                    return Ok(());
                };
                let id = self.w.add_raw_channel(&raw_channel(schemas, c))?;
                self.ids.insert(m.channel_id, id);
                id
            }
        };
        self.w
            .write_raw_sequenced(id, m.sequence, m.log_time, m.publish_time, m.data)
    }

    /// Channels without surviving messages are kept too.
    fn finish(
        mut self,
        schemas: &BTreeMap<u16, SchemaInfo>,
        channels: &BTreeMap<u16, ChannelInfo>,
    ) -> Result<crate::mcap_write::WriteSummary> {
        for c in channels.values() {
            if let std::collections::hash_map::Entry::Vacant(e) = self.ids.entry(c.id) {
                e.insert(self.w.add_raw_channel(&raw_channel(schemas, c))?);
            }
        }
        self.w.finish()
    }
}
