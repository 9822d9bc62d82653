//! Robust MCAP reader: everything that survived, plus a report of what did not.
//!
//! [`read_file`] / [`read_bytes`] scan the file record by record with their own parser of the
//! MCAP record format (opcode `u8`, length `u64` LE, body), without relying on the summary
//! section. Each chunk is decompressed (none, lz4, zstd) and its `uncompressed_crc` checked;
//! the records of every complete, CRC-valid chunk and every valid unchunked record are kept.
//! When a record is damaged (CRC mismatch, bad length, garbage bytes, truncation) the scanner
//! notes it in the [`DamageReport`] and resynchronises on the next plausible top-level record,
//! so damage in the middle of a file loses only the damaged part. The summary section, when
//! present, supplies channels whose data-section copy was lost, the expected message count
//! (a shortfall is reported) and its own CRC is checked, as are the data-section CRC and
//! attachment CRCs. Nothing here panics or returns an error on bad input; only failing to read
//! the file at all is an error.
//!
//! The file is read into memory whole (logs of a trial are tens of MB); the writer, not the
//! reader, is the part that must run in constant memory.
//!
//! Messages are returned in log-time order (stable: ties keep file order). [`LogContents`]
//! decodes them to [`Decoded`] by schema name, one result per message, and [`recover`] rewrites
//! what survived as a valid file.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::io::Read;
use std::path::Path;

use crate::error::{LogError, Result};
use crate::mcap_write::{LogWriter, RawChannel, WriterOptions, SCHEMA_ENCODING};
use crate::msgs::{definition_of, Decoded, RosMessage};
use crate::topics::Topic;

/// The MCAP magic bytes (start and end of a file).
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// MCAP record opcodes.
pub mod op {
    /// Header.
    pub const HEADER: u8 = 0x01;
    /// Footer.
    pub const FOOTER: u8 = 0x02;
    /// Schema.
    pub const SCHEMA: u8 = 0x03;
    /// Channel.
    pub const CHANNEL: u8 = 0x04;
    /// Message.
    pub const MESSAGE: u8 = 0x05;
    /// Chunk.
    pub const CHUNK: u8 = 0x06;
    /// Message index.
    pub const MESSAGE_INDEX: u8 = 0x07;
    /// Chunk index.
    pub const CHUNK_INDEX: u8 = 0x08;
    /// Attachment.
    pub const ATTACHMENT: u8 = 0x09;
    /// Attachment index.
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    /// Statistics.
    pub const STATISTICS: u8 = 0x0B;
    /// Metadata.
    pub const METADATA: u8 = 0x0C;
    /// Metadata index.
    pub const METADATA_INDEX: u8 = 0x0D;
    /// Summary offset.
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    /// Data end.
    pub const DATA_END: u8 = 0x0F;
}

fn opcode_name(op: u8) -> &'static str {
    match op {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        0x80..=0xff => "private record",
        _ => "unknown record",
    }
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
            DamageKind::Truncated { opcode, file_end, declared_len } => {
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

    fn push(&mut self, offset: u64, kind: DamageKind, messages_lost: Option<u64>) -> usize {
        self.items.push(Damage {
            offset,
            kind,
            messages_lost,
        });
        self.items.len() - 1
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

impl LogContents {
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

    /// Messages on `topic`, in log-time order.
    pub fn messages_on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a LogMessage> + 'a {
        let ids: Vec<u16> = self
            .channels
            .values()
            .filter(|c| c.topic == topic)
            .map(|c| c.id)
            .collect();
        self.messages
            .iter()
            .filter(move |m| ids.contains(&m.channel_id))
    }

    /// The first metadata record named `name`.
    pub fn metadata_named(&self, name: &str) -> Option<&MetadataRecord> {
        self.metadata.iter().find(|m| m.name == name)
    }

    /// Decodes one message by its schema name.
    pub fn decode(&self, m: &LogMessage) -> Result<Decoded> {
        let topic = self.topic_of(m).to_owned();
        let channel = self.channel_of(m);
        let schema = self.schema_of(m);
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
        match Decoded::decode(&schema.name, &m.data) {
            None => Err(unknown()),
            Some(Ok(d)) => Ok(d),
            Some(Err(e)) => Err(LogError::Cdr {
                type_name: schema.name.clone(),
                topic: Some(topic),
                source: e,
            }),
        }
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
            .map(|m| {
                let r = M::decode(&m.data).map_err(|e| LogError::Cdr {
                    type_name: M::TYPE_NAME.to_owned(),
                    topic: Some(topic.name().to_owned()),
                    source: e,
                });
                (m.log_time, r)
            })
            .collect()
    }

    /// Channels whose schema text differs from this crate's definition of the same type name
    /// (a log written by another version); their messages are still decoded by name.
    pub fn schema_mismatches(&self) -> Vec<&SchemaInfo> {
        self.schemas
            .values()
            .filter(|s| definition_of(&s.name).is_some_and(|d| d.as_bytes() != s.data.as_slice()))
            .collect()
    }
}

/// Reads a file. Fails only if the file cannot be read; damage goes in
/// [`LogContents::damage`].
pub fn read_file(path: impl AsRef<Path>) -> Result<LogContents> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| LogError::io(path, "read", e))?;
    Ok(read_bytes(&bytes))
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
    Scanner::new(data).run()
}

/// Rewrites the damaged file `input` as a valid MCAP file `output` with every schema, channel,
/// message, metadata record and attachment that survived, and returns what was lost. Fails only
/// on I/O errors (reading `input`, writing `output`).
pub fn recover(input: impl AsRef<Path>, output: impl AsRef<Path>) -> Result<DamageReport> {
    let contents = read_file(input)?;
    write_contents(&contents, output, &WriterOptions::default())?;
    Ok(contents.damage)
}

/// Writes `contents` (e.g. what [`read_file`] recovered) as a new valid file: metadata and
/// attachments first, then the messages in log-time order with their original sequence numbers.
pub fn write_contents(
    contents: &LogContents,
    output: impl AsRef<Path>,
    options: &WriterOptions,
) -> Result<crate::mcap_write::WriteSummary> {
    let mut options = options.clone();
    if let Some(lib) = &contents.library {
        options.library = format!(
            "{lib}; rewritten by graspcue-log {}",
            env!("CARGO_PKG_VERSION")
        );
    }
    let mut w = LogWriter::create(output, &options)?;
    for md in &contents.metadata {
        w.write_metadata(&md.name, &md.entries)?;
    }
    for a in &contents.attachments {
        w.attach_with_times(&a.name, &a.media_type, a.log_time, a.create_time, &a.data)?;
    }
    let mut ids: HashMap<u16, u16> = HashMap::new();
    for m in &contents.messages {
        let id = match ids.get(&m.channel_id) {
            Some(&id) => id,
            None => {
                let Some(c) = contents.channels.get(&m.channel_id) else {
                    continue;
                };
                let schema = contents.schemas.get(&c.schema_id);
                let raw = RawChannel {
                    topic: c.topic.clone(),
                    schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                    schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                    schema_data: schema.map(|s| s.data.clone()).unwrap_or_default(),
                    message_encoding: c.message_encoding.clone(),
                    metadata: c.metadata.clone(),
                };
                let id = w.add_raw_channel(&raw)?;
                ids.insert(m.channel_id, id);
                id
            }
        };
        w.write_raw_sequenced(id, m.sequence, m.log_time, m.publish_time, &m.data)?;
    }
    // Channels without surviving messages are kept too.
    for c in contents.channels.values() {
        if let std::collections::hash_map::Entry::Vacant(e) = ids.entry(c.id) {
            let schema = contents.schemas.get(&c.schema_id);
            let raw = RawChannel {
                topic: c.topic.clone(),
                schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                schema_data: schema.map(|s| s.data.clone()).unwrap_or_default(),
                message_encoding: c.message_encoding.clone(),
                metadata: c.metadata.clone(),
            };
            e.insert(w.add_raw_channel(&raw)?);
        }
    }
    w.finish()
}

// ---------------------------------------------------------------------------------------------
// Record body parsing.

/// Little-endian cursor over a record body; every read is bounds-checked.
struct Body<'a> {
    b: &'a [u8],
    p: usize,
}

type ParseResult<T> = std::result::Result<T, String>;

impl<'a> Body<'a> {
    fn new(b: &'a [u8]) -> Self {
        Body { b, p: 0 }
    }
    fn left(&self) -> usize {
        self.b.len() - self.p
    }
    fn take(&mut self, n: usize, what: &str) -> ParseResult<&'a [u8]> {
        if self.left() < n {
            return Err(format!(
                "{what}: needs {n} bytes, {} left in the record",
                self.left()
            ));
        }
        let s = &self.b[self.p..self.p + n];
        self.p += n;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> ParseResult<u8> {
        Ok(self.take(1, what)?[0])
    }
    fn u16(&mut self, what: &str) -> ParseResult<u16> {
        let s = self.take(2, what)?;
        Ok(u16::from_le_bytes([s[0], s[1]]))
    }
    fn u32(&mut self, what: &str) -> ParseResult<u32> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self, what: &str) -> ParseResult<u64> {
        let s = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(u64::from_le_bytes(a))
    }
    fn len_u32(&mut self, what: &str) -> ParseResult<usize> {
        let n = self.u32(what)? as usize;
        if n > self.left() {
            return Err(format!(
                "{what}: length {n} exceeds the {} bytes left in the record",
                self.left()
            ));
        }
        Ok(n)
    }
    fn len_u64(&mut self, what: &str) -> ParseResult<usize> {
        let n = self.u64(what)?;
        if n > self.left() as u64 {
            return Err(format!(
                "{what}: length {n} exceeds the {} bytes left in the record",
                self.left()
            ));
        }
        Ok(n as usize)
    }
    fn string(&mut self, what: &str) -> ParseResult<String> {
        let n = self.len_u32(what)?;
        let s = self.take(n, what)?;
        std::str::from_utf8(s)
            .map(str::to_owned)
            .map_err(|_| format!("{what}: not UTF-8"))
    }
    fn bytes_u32(&mut self, what: &str) -> ParseResult<&'a [u8]> {
        let n = self.len_u32(what)?;
        self.take(n, what)
    }
    fn bytes_u64(&mut self, what: &str) -> ParseResult<&'a [u8]> {
        let n = self.len_u64(what)?;
        self.take(n, what)
    }
    fn string_map(&mut self, what: &str) -> ParseResult<BTreeMap<String, String>> {
        let n = self.len_u32(what)?;
        let mut inner = Body::new(self.take(n, what)?);
        let mut m = BTreeMap::new();
        while inner.left() > 0 {
            let k = inner.string(what)?;
            let v = inner.string(what)?;
            m.insert(k, v);
        }
        Ok(m)
    }
    fn int_map(&mut self, what: &str) -> ParseResult<BTreeMap<u16, u64>> {
        let n = self.len_u32(what)?;
        if n % 10 != 0 {
            return Err(format!(
                "{what}: map of {n} bytes is not a whole number of entries"
            ));
        }
        let mut inner = Body::new(self.take(n, what)?);
        let mut m = BTreeMap::new();
        while inner.left() > 0 {
            let k = inner.u16(what)?;
            let v = inner.u64(what)?;
            m.insert(k, v);
        }
        Ok(m)
    }
    /// Fails when bytes are left after the last field (a record whose declared length is
    /// larger than its content: its length is damaged).
    fn done(&self, what: &str) -> ParseResult<()> {
        if self.left() != 0 {
            return Err(format!(
                "{what}: {} bytes after the last field",
                self.left()
            ));
        }
        Ok(())
    }
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.p..];
        self.p = self.b.len();
        s
    }
}

struct ChunkHeader<'a> {
    uncompressed_size: u64,
    uncompressed_crc: u32,
    compression: String,
    records: &'a [u8],
}

fn parse_chunk(body: &[u8]) -> ParseResult<ChunkHeader<'_>> {
    let mut b = Body::new(body);
    let _start = b.u64("chunk message_start_time")?;
    let _end = b.u64("chunk message_end_time")?;
    let uncompressed_size = b.u64("chunk uncompressed_size")?;
    let uncompressed_crc = b.u32("chunk uncompressed_crc")?;
    let compression = b.string("chunk compression")?;
    let records = b.bytes_u64("chunk records")?;
    Ok(ChunkHeader {
        uncompressed_size,
        uncompressed_crc,
        compression,
        records,
    })
}

fn parse_schema(body: &[u8]) -> ParseResult<SchemaInfo> {
    let mut b = Body::new(body);
    let id = b.u16("schema id")?;
    let name = b.string("schema name")?;
    let encoding = b.string("schema encoding")?;
    let data = b.bytes_u32("schema data")?.to_vec();
    b.done("schema")?;
    if id == 0 {
        return Err("schema id 0 is reserved".into());
    }
    Ok(SchemaInfo {
        id,
        name,
        encoding,
        data,
    })
}

fn parse_channel(body: &[u8]) -> ParseResult<ChannelInfo> {
    let mut b = Body::new(body);
    let c = ChannelInfo {
        id: b.u16("channel id")?,
        schema_id: b.u16("channel schema_id")?,
        topic: b.string("channel topic")?,
        message_encoding: b.string("channel message_encoding")?,
        metadata: b.string_map("channel metadata")?,
    };
    b.done("channel")?;
    Ok(c)
}

fn parse_message(body: &[u8]) -> ParseResult<LogMessage> {
    let mut b = Body::new(body);
    Ok(LogMessage {
        channel_id: b.u16("message channel_id")?,
        sequence: b.u32("message sequence")?,
        log_time: b.u64("message log_time")?,
        publish_time: b.u64("message publish_time")?,
        data: b.rest().to_vec(),
    })
}

fn parse_metadata(body: &[u8]) -> ParseResult<MetadataRecord> {
    let mut b = Body::new(body);
    let m = MetadataRecord {
        name: b.string("metadata name")?,
        entries: b.string_map("metadata entries")?,
    };
    b.done("metadata")?;
    Ok(m)
}

/// Parses an attachment; `Ok(Err(record))` when only the CRC is wrong.
fn parse_attachment(
    body: &[u8],
) -> ParseResult<std::result::Result<AttachmentRecord, AttachmentRecord>> {
    let mut b = Body::new(body);
    let log_time = b.u64("attachment log_time")?;
    let create_time = b.u64("attachment create_time")?;
    let name = b.string("attachment name")?;
    let media_type = b.string("attachment media_type")?;
    let data = b.bytes_u64("attachment data")?;
    let crc_end = b.p;
    let crc = b.u32("attachment crc")?;
    b.done("attachment")?;
    let rec = AttachmentRecord {
        name,
        media_type,
        log_time,
        create_time,
        data: data.to_vec(),
    };
    if crc != 0 && crc32fast::hash(&body[..crc_end]) != crc {
        return Ok(Err(rec));
    }
    Ok(Ok(rec))
}

fn parse_statistics(body: &[u8]) -> ParseResult<Statistics> {
    let mut b = Body::new(body);
    let s = Statistics {
        message_count: b.u64("statistics message_count")?,
        schema_count: b.u16("statistics schema_count")?,
        channel_count: b.u32("statistics channel_count")?,
        attachment_count: b.u32("statistics attachment_count")?,
        metadata_count: b.u32("statistics metadata_count")?,
        chunk_count: b.u32("statistics chunk_count")?,
        message_start_time: b.u64("statistics message_start_time")?,
        message_end_time: b.u64("statistics message_end_time")?,
        channel_message_counts: b.int_map("statistics channel_message_counts")?,
    };
    b.done("statistics")?;
    Ok(s)
}

/// Number of entries of a message index record.
fn parse_message_index(body: &[u8]) -> ParseResult<u64> {
    let mut b = Body::new(body);
    let _channel = b.u16("message index channel_id")?;
    let n = b.len_u32("message index records")?;
    if n % 16 != 0 {
        return Err(format!(
            "message index of {n} bytes is not a whole number of entries"
        ));
    }
    b.take(n, "message index records")?;
    b.done("message index")?;
    Ok((n / 16) as u64)
}

/// Strict structural check of the other summary / index records (used to accept them and as
/// resynchronisation points).
fn check_other(op: u8, body: &[u8], exact: bool) -> ParseResult<()> {
    let mut b = Body::new(body);
    match op {
        op::HEADER => {
            b.string("header profile")?;
            b.string("header library")?;
        }
        op::FOOTER => {
            b.u64("footer summary_start")?;
            b.u64("footer summary_offset_start")?;
            b.u32("footer summary_crc")?;
        }
        op::CHUNK_INDEX => {
            b.u64("chunk index message_start_time")?;
            b.u64("chunk index message_end_time")?;
            b.u64("chunk index chunk_start_offset")?;
            b.u64("chunk index chunk_length")?;
            let n = b.len_u32("chunk index message_index_offsets")?;
            if n % 10 != 0 {
                return Err("chunk index offsets map is not a whole number of entries".into());
            }
            b.take(n, "chunk index message_index_offsets")?;
            b.u64("chunk index message_index_length")?;
            b.string("chunk index compression")?;
            b.u64("chunk index compressed_size")?;
            b.u64("chunk index uncompressed_size")?;
        }
        op::ATTACHMENT_INDEX => {
            for f in ["offset", "length", "log_time", "create_time", "data_size"] {
                b.u64(f)?;
            }
            b.string("attachment index name")?;
            b.string("attachment index media_type")?;
        }
        op::METADATA_INDEX => {
            b.u64("metadata index offset")?;
            b.u64("metadata index length")?;
            b.string("metadata index name")?;
        }
        op::SUMMARY_OFFSET => {
            let g = b.u8("summary offset group_opcode")?;
            if !(op::HEADER..=op::DATA_END).contains(&g) {
                return Err(format!("summary offset names opcode 0x{g:02x}"));
            }
            b.u64("summary offset group_start")?;
            b.u64("summary offset group_length")?;
        }
        op::DATA_END => {
            b.u32("data end data_section_crc")?;
        }
        _ => {}
    }
    if exact {
        b.done(opcode_name(op))?;
    }
    Ok(())
}

fn decompress(
    compression: &str,
    data: &[u8],
    declared: u64,
) -> std::result::Result<Vec<u8>, DamageKind> {
    // Never trust the declared size for the allocation; read at most one byte more than it.
    let limit = declared.saturating_add(1);
    let cap = (declared.min(64 * 1024 * 1024)) as usize;
    let mut out = Vec::with_capacity(cap.min(data.len().saturating_mul(8).max(4096)));
    let res = match compression {
        "" => {
            out.extend_from_slice(data);
            Ok(())
        }
        "zstd" => match zstd::stream::read::Decoder::with_buffer(data) {
            Ok(d) => d.take(limit).read_to_end(&mut out).map(|_| ()),
            Err(e) => Err(e),
        },
        "lz4" => match lz4::Decoder::new(data) {
            Ok(d) => d.take(limit).read_to_end(&mut out).map(|_| ()),
            Err(e) => Err(e),
        },
        other => return Err(DamageKind::UnsupportedCompression(other.to_owned())),
    };
    if let Err(e) = res {
        return Err(DamageKind::ChunkDecompression {
            compression: compression.to_owned(),
            problem: e.to_string(),
        });
    }
    if out.len() as u64 != declared {
        return Err(DamageKind::ChunkSizeMismatch {
            declared,
            actual: out.len() as u64,
        });
    }
    Ok(out)
}

/// Bytes of a chunk body besides the compression name and the records: start and end time,
/// uncompressed size (u64 each), CRC (u32), compression length (u32), records length (u64).
const CHUNK_FIXED_LEN: usize = 8 + 8 + 8 + 4 + 4 + 8;

/// Decompresses a chunk and checks its CRC; on failure, the damage and, when countable, the
/// number of messages lost.
fn check_chunk(h: &ChunkHeader<'_>) -> std::result::Result<Vec<u8>, (DamageKind, Option<u64>)> {
    let records =
        decompress(&h.compression, h.records, h.uncompressed_size).map_err(|k| (k, None))?;
    if h.uncompressed_crc != 0 {
        let computed = crc32fast::hash(&records);
        if computed != h.uncompressed_crc {
            return Err((
                DamageKind::ChunkCrcMismatch {
                    stored: h.uncompressed_crc,
                    computed,
                },
                count_messages(&records),
            ));
        }
    }
    Ok(records)
}

// ---------------------------------------------------------------------------------------------
// The scanner.

struct Scanner<'a> {
    data: &'a [u8],
    out: LogContents,
    /// Messages of chunks, in file order (sorted at the end).
    messages: Vec<LogMessage>,
    /// Top-level (unchunked) messages with their offsets.
    unchunked: Vec<(usize, LogMessage)>,
    /// Whether the file has chunk structure (chunk, message index or chunk index records, even
    /// damaged ones): then top-level message records can only come from damage.
    chunked: bool,
    /// Index in `damage.items` of the last lost chunk, to add the counts of the message index
    /// records that follow it.
    lost_chunk: Option<usize>,
    seen_header: bool,
    seen_data_end: bool,
    seen_footer: bool,
    seen_summary: bool,
    end_magic_ok: bool,
    /// Where the summary section starts when the footer's summary CRC does not match it: its
    /// schema and channel records are then not trusted (a flipped byte there would rename a
    /// topic), and messages are attributed only through the chunks' own (CRC-checked) records.
    untrusted_summary_from: Option<usize>,
}

/// Where the summary section starts when its schema and channel records cannot be trusted
/// (`None`: they can, or there is no summary). The summary has no per-record CRC, only the
/// footer's CRC over the whole section, so its records are used only when that CRC holds:
/// - the summary is found right after the data section's `DataEnd` record (the footer's own
///   offset is used when it frames the summary, i.e. its records chain exactly to the footer;
///   bytes inserted or cut earlier shift the footer's offsets but not the summary's content);
/// - a file cut before its footer, or a footer whose CRC does not match, gets no trust; a
///   footer with CRC 0 (a writer that does not compute it) keeps the old behaviour.
fn untrusted_summary(data: &[u8]) -> Option<usize> {
    const DATA_END: [u8; 9] = [op::DATA_END, 4, 0, 0, 0, 0, 0, 0, 0];
    let after_data_end = data
        .windows(9)
        .rposition(|w| w == DATA_END)
        .map(|p| p + 9 + 4);
    let word = |at: usize, n: usize| -> u64 {
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(&data[at..at + n]);
        u64::from_le_bytes(a)
    };
    let footer = data
        .len()
        .checked_sub(8 + 29)
        .filter(|f| data.get(*f..*f + 9) == Some(&[op::FOOTER, 20, 0, 0, 0, 0, 0, 0, 0][..]));
    let Some(footer) = footer else {
        // No footer: the summary (if any of it is here) cannot be checked.
        return after_data_end;
    };
    let stored = word(footer + 25, 4) as u32;
    if stored == 0 {
        return None;
    }
    let chains = |start: usize| {
        let mut at = start;
        while at + 9 <= footer {
            at += 9 + word(at + 1, 8) as usize;
        }
        at == footer
    };
    let stated = word(footer + 9, 8) as usize;
    let start = [Some(stated), after_data_end]
        .into_iter()
        .flatten()
        .find(|s| *s > 0 && *s <= footer && chains(*s));
    match start {
        Some(s) if crc32fast::hash(&data[s..footer + 9 + 16]) == stored => None,
        Some(s) => Some(s),
        None => after_data_end.or(Some(stated.min(footer))),
    }
}

enum Step {
    /// The record was consumed; continue after it.
    Next,
    /// The record is not valid here; resynchronise.
    Bad(String),
    /// Continue at this offset.
    Goto(usize),
}

impl<'a> Scanner<'a> {
    fn new(data: &'a [u8]) -> Self {
        Scanner {
            data,
            out: LogContents::default(),
            messages: Vec::new(),
            unchunked: Vec::new(),
            chunked: false,
            lost_chunk: None,
            seen_header: false,
            seen_data_end: false,
            seen_footer: false,
            seen_summary: false,
            end_magic_ok: false,
            untrusted_summary_from: untrusted_summary(data),
        }
    }

    fn len(&self) -> usize {
        self.data.len()
    }

    fn record_at(&self, pos: usize) -> Option<(u8, u64)> {
        let h = self.data.get(pos..pos.checked_add(9)?)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(&h[1..9]);
        Some((h[0], u64::from_le_bytes(a)))
    }

    fn run(mut self) -> LogContents {
        let len = self.len();
        let mut pos;
        if self.data.get(..8) == Some(&MAGIC[..]) {
            pos = 8;
        } else {
            self.out.damage.push(0, DamageKind::BadStartMagic, None);
            // Perhaps only the magic is damaged: look for the header right after it, else
            // resynchronise from the start.
            pos = if matches!(self.record_at(8), Some((op::HEADER, _))) {
                8
            } else {
                match self.resync(0) {
                    Some(p) => {
                        self.out
                            .damage
                            .push(0, DamageKind::Garbage { skipped: p as u64 }, None);
                        p
                    }
                    None => len,
                }
            };
        }

        while pos < len {
            let left = len - pos;
            if left <= 8 && self.data[pos..] == MAGIC[..left] {
                // The end magic (or what is left of it).
                self.end_magic_ok = left == 8;
                break;
            }
            let Some((opcode, rlen)) = self.record_at(pos) else {
                // Fewer than 9 bytes that are no magic: a cut record header.
                self.out.damage.push(
                    pos as u64,
                    DamageKind::Truncated {
                        opcode: self.data[pos],
                        file_end: len as u64,
                        declared_len: 0,
                    },
                    None,
                );
                break;
            };
            let avail = (left - 9) as u64;
            let known = (op::HEADER..=op::DATA_END).contains(&opcode) || opcode >= 0x80;
            let step = if opcode == op::CHUNK {
                self.chunked = true;
                self.chunk(pos, rlen)
            } else if !known {
                Step::Bad(format!("unknown opcode 0x{opcode:02x}"))
            } else if rlen > avail {
                Step::Bad(format!(
                    "declared length {rlen} runs past the end of the file ({avail} bytes left)"
                ))
            } else {
                let body = &self.data[pos + 9..pos + 9 + rlen as usize];
                self.record(pos, opcode, body)
            };
            match step {
                Step::Next => pos += 9 + rlen as usize,
                Step::Goto(next) => pos = next,
                Step::Bad(problem) => {
                    self.lost_chunk = None;
                    let next = self.resync(pos + 1);
                    let skipped = (next.unwrap_or(len) - pos) as u64;
                    let kind = if !known {
                        DamageKind::Garbage { skipped }
                    } else if next.is_none() && (rlen > avail || opcode == op::CHUNK) {
                        DamageKind::Truncated {
                            opcode,
                            file_end: len as u64,
                            declared_len: rlen,
                        }
                    } else {
                        DamageKind::BadRecord {
                            opcode,
                            problem,
                            skipped,
                        }
                    };
                    self.out.damage.push(pos as u64, kind, None);
                    match next {
                        Some(n) => pos = n,
                        None => break,
                    }
                }
            }
        }
        self.finish()
    }

    /// Handles one top-level record.
    fn record(&mut self, pos: usize, opcode: u8, body: &[u8]) -> Step {
        if opcode != op::MESSAGE_INDEX {
            self.lost_chunk = None;
        }
        if matches!(opcode, op::MESSAGE_INDEX | op::CHUNK_INDEX) {
            self.chunked = true;
        }
        if self.seen_data_end && opcode != op::FOOTER {
            self.seen_summary = true;
        }
        match opcode {
            op::HEADER => {
                let mut b = Body::new(body);
                match (
                    b.string("header profile"),
                    b.string("header library"),
                    b.done("header"),
                ) {
                    (Ok(p), Ok(l), Ok(())) => {
                        if !self.seen_header {
                            self.out.profile = Some(p);
                            self.out.library = Some(l);
                        }
                        self.seen_header = true;
                        Step::Next
                    }
                    (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => Step::Bad(e),
                }
            }
            op::SCHEMA => match parse_schema(body) {
                Ok(s) => {
                    self.add_schema(pos, s);
                    Step::Next
                }
                Err(e) => Step::Bad(e),
            },
            op::CHANNEL => match parse_channel(body) {
                Ok(c) => {
                    self.add_channel(pos, c);
                    Step::Next
                }
                Err(e) => Step::Bad(e),
            },
            op::MESSAGE => match parse_message(body) {
                Ok(m) => {
                    self.unchunked.push((pos, m));
                    Step::Next
                }
                Err(e) => Step::Bad(e),
            },
            op::MESSAGE_INDEX => match parse_message_index(body) {
                Ok(n) => {
                    if let Some(i) = self.lost_chunk {
                        let d = &mut self.out.damage.items[i];
                        d.messages_lost = Some(d.messages_lost.unwrap_or(0) + n);
                    }
                    Step::Next
                }
                Err(e) => Step::Bad(e),
            },
            op::ATTACHMENT => match parse_attachment(body) {
                Ok(Ok(a)) => {
                    self.out.attachments.push(a);
                    Step::Next
                }
                Ok(Err(a)) => {
                    self.out.damage.push(
                        pos as u64,
                        DamageKind::AttachmentCrcMismatch { name: a.name },
                        None,
                    );
                    Step::Next
                }
                Err(e) => Step::Bad(e),
            },
            op::METADATA => match parse_metadata(body) {
                Ok(m) => {
                    self.out.metadata.push(m);
                    Step::Next
                }
                Err(e) => Step::Bad(e),
            },
            op::STATISTICS => match parse_statistics(body) {
                Ok(s) => {
                    if self.out.statistics.is_none() {
                        self.out.statistics = Some(s);
                    }
                    Step::Next
                }
                Err(e) => Step::Bad(e),
            },
            op::DATA_END => {
                let mut b = Body::new(body);
                match b
                    .u32("data end data_section_crc")
                    .and_then(|c| b.done("data end").map(|_| c))
                {
                    Ok(stored) => {
                        if !self.seen_data_end && stored != 0 {
                            let computed = crc32fast::hash(&self.data[..pos]);
                            if computed != stored {
                                self.out.damage.push(
                                    pos as u64,
                                    DamageKind::DataSectionCrcMismatch { stored, computed },
                                    None,
                                );
                            }
                        }
                        self.seen_data_end = true;
                        Step::Next
                    }
                    Err(e) => Step::Bad(e),
                }
            }
            op::FOOTER => {
                let mut b = Body::new(body);
                let parsed = (|| -> ParseResult<(u64, u32)> {
                    let start = b.u64("footer summary_start")?;
                    b.u64("footer summary_offset_start")?;
                    let crc = b.u32("footer summary_crc")?;
                    b.done("footer")?;
                    Ok((start, crc))
                })();
                match parsed {
                    Ok((start, stored)) => {
                        self.seen_footer = true;
                        // CRC of the summary section through the footer's summary_offset_start.
                        let end = pos + 9 + 16;
                        if stored != 0 && start > 0 && (start as usize) <= pos {
                            let computed = crc32fast::hash(&self.data[start as usize..end]);
                            if computed != stored {
                                self.out.damage.push(
                                    pos as u64,
                                    DamageKind::SummaryCrcMismatch { stored, computed },
                                    None,
                                );
                            }
                        }
                        Step::Next
                    }
                    Err(e) => Step::Bad(e),
                }
            }
            op::CHUNK_INDEX | op::ATTACHMENT_INDEX | op::METADATA_INDEX | op::SUMMARY_OFFSET => {
                match check_other(opcode, body, true) {
                    Ok(()) => Step::Next,
                    Err(e) => Step::Bad(e),
                }
            }
            0x80..=0xff => Step::Next,
            _ => Step::Bad(format!("unknown opcode 0x{opcode:02x}")),
        }
    }

    fn add_schema(&mut self, pos: usize, s: SchemaInfo) {
        if self.untrusted_summary_from.is_some_and(|u| pos >= u) {
            return;
        }
        match self.out.schemas.get(&s.id) {
            None => {
                self.out.schemas.insert(s.id, s);
            }
            Some(old) if *old == s => {}
            Some(_) => {
                self.out.damage.push(
                    pos as u64,
                    DamageKind::ConflictingRecord {
                        what: format!("schema {} ({})", s.id, s.name),
                    },
                    None,
                );
            }
        }
    }

    fn add_channel(&mut self, pos: usize, c: ChannelInfo) {
        if self.untrusted_summary_from.is_some_and(|u| pos >= u) {
            return;
        }
        match self.out.channels.get(&c.id) {
            None => {
                self.out.channels.insert(c.id, c);
            }
            Some(old) if *old == c => {}
            Some(_) => {
                self.out.damage.push(
                    pos as u64,
                    DamageKind::ConflictingRecord {
                        what: format!("channel {} ({})", c.id, c.topic),
                    },
                    None,
                );
            }
        }
    }

    /// Handles a chunk record at `pos` whose record header declares `rlen` body bytes. The
    /// chunk's own fields give its extent too; when the two disagree and the content checks
    /// out, the chunk is kept and scanning goes on at its own end.
    fn chunk(&mut self, pos: usize, rlen: u64) -> Step {
        let rest = &self.data[pos + 9..];
        let header = match parse_chunk(rest) {
            Ok(h) => h,
            Err(e) => return Step::Bad(e),
        };
        let own_len = (CHUNK_FIXED_LEN + header.compression.len() + header.records.len()) as u64;
        let declared_ok = rlen <= rest.len() as u64;
        let content = check_chunk(&header);
        if own_len != rlen {
            match content {
                Ok(records) => {
                    self.out.damage.push(
                        pos as u64,
                        DamageKind::BadRecord {
                            opcode: op::CHUNK,
                            problem: format!(
                                "record length {rlen} disagrees with the chunk's own size {own_len}; chunk kept"
                            ),
                            skipped: 0,
                        },
                        None,
                    );
                    self.absorb_chunk(pos, &records);
                    return Step::Goto(pos + 9 + own_len as usize);
                }
                Err(_) if !declared_ok => {
                    return Step::Bad(format!(
                        "declared length {rlen} runs past the end of the file ({} bytes left)",
                        rest.len()
                    ))
                }
                Err(_) => {
                    return Step::Bad(format!(
                        "record length {rlen} disagrees with the chunk's own size {own_len}"
                    ))
                }
            }
        }
        match content {
            Ok(records) => self.absorb_chunk(pos, &records),
            Err((kind, lost)) => {
                let i = self.out.damage.push(pos as u64, kind, lost);
                // The message index records after the chunk count its messages; use them when
                // the chunk's own records could not be counted.
                self.lost_chunk = if lost.is_none() { Some(i) } else { None };
            }
        }
        Step::Next
    }

    /// Adds the records of a checked chunk.
    fn absorb_chunk(&mut self, pos: usize, records: &[u8]) {
        let mut p = 0usize;
        let mut failure: Option<DamageKind> = None;
        while p < records.len() {
            let inner_off = p as u64;
            let bad = |opcode: u8, problem: String| DamageKind::BadRecordInChunk {
                inner_offset: inner_off,
                opcode,
                problem,
            };
            let Some(h) = records.get(p..p + 9) else {
                failure = Some(bad(records[p], "record header cut at the chunk end".into()));
                break;
            };
            let opcode = h[0];
            let mut a = [0u8; 8];
            a.copy_from_slice(&h[1..9]);
            let rlen = u64::from_le_bytes(a);
            if rlen > (records.len() - p - 9) as u64 {
                failure = Some(bad(
                    opcode,
                    format!("length {rlen} runs past the chunk end"),
                ));
                break;
            }
            let b = &records[p + 9..p + 9 + rlen as usize];
            let r = match opcode {
                op::SCHEMA => parse_schema(b).map(|s| self.add_schema(pos, s)),
                op::CHANNEL => parse_channel(b).map(|c| self.add_channel(pos, c)),
                op::MESSAGE => parse_message(b).map(|m| self.messages.push(m)),
                0x80..=0xff => Ok(()),
                other => Err(format!(
                    "{} record not allowed in a chunk",
                    opcode_name(other)
                )),
            };
            if let Err(e) = r {
                failure = Some(bad(opcode, e));
                break;
            }
            p += 9 + rlen as usize;
        }
        match failure {
            Some(kind) => {
                self.out.damage.push(pos as u64, kind, None);
            }
            None => self.out.chunks_ok += 1,
        }
    }

    /// The next offset after `from` where a plausible top-level record starts: a record type
    /// that cannot appear inside a chunk (so an uncompressed chunk's inner records are never
    /// mistaken for top-level ones), whose body parses exactly (a chunk must also decompress and
    /// match its CRC), and which is followed by the end of the file, the end magic, or another
    /// record header with a known opcode.
    fn resync(&self, from: usize) -> Option<usize> {
        let len = self.len();
        let mut q = from;
        while q + 9 <= len {
            if let Some((opcode, rlen)) = self.record_at(q) {
                if matches!(
                    opcode,
                    op::CHUNK
                        | op::MESSAGE_INDEX
                        | op::CHUNK_INDEX
                        | op::ATTACHMENT
                        | op::ATTACHMENT_INDEX
                        | op::STATISTICS
                        | op::METADATA
                        | op::METADATA_INDEX
                        | op::SUMMARY_OFFSET
                        | op::DATA_END
                        | op::FOOTER
                ) && rlen <= (len - q - 9) as u64
                    && self.plausible(q, opcode, rlen)
                {
                    return Some(q);
                }
            }
            q += 1;
        }
        None
    }

    fn plausible(&self, q: usize, opcode: u8, rlen: u64) -> bool {
        let body = &self.data[q + 9..q + 9 + rlen as usize];
        let next = q + 9 + rlen as usize;
        let len = self.len();
        let next_opcode = self.data.get(next).copied();
        let ok = match opcode {
            op::CHUNK => match parse_chunk(body) {
                Ok(h) => {
                    CHUNK_FIXED_LEN + h.compression.len() + h.records.len() == body.len()
                        && match check_chunk(&h) {
                            Ok(r) => h.uncompressed_crc != 0 || count_messages(&r).is_some(),
                            Err(_) => false,
                        }
                }
                Err(_) => false,
            },
            op::MESSAGE_INDEX => {
                body.len() >= 6 + 16
                    && parse_message_index(body).is_ok()
                    && 6 + u32::from_le_bytes([body[2], body[3], body[4], body[5]]) as usize
                        == body.len()
                    && self
                        .out
                        .channels
                        .contains_key(&u16::from_le_bytes([body[0], body[1]]))
            }
            op::ATTACHMENT => {
                body.len() >= 4
                    && body[body.len() - 4..] != [0, 0, 0, 0]
                    && matches!(parse_attachment(body), Ok(Ok(_)))
            }
            op::METADATA => {
                let mut b = Body::new(body);
                b.string("name").is_ok() && b.string_map("entries").is_ok() && b.left() == 0
            }
            op::STATISTICS => {
                let mut b = Body::new(body);
                b.take(42, "fixed").is_ok() && b.int_map("counts").is_ok() && b.left() == 0
            }
            // A data end is followed by the summary or the footer.
            op::DATA_END => {
                body.len() == 4
                    && matches!(
                        next_opcode,
                        Some(
                            op::SCHEMA
                                | op::CHANNEL
                                | op::CHUNK_INDEX
                                | op::ATTACHMENT_INDEX
                                | op::STATISTICS
                                | op::METADATA_INDEX
                                | op::SUMMARY_OFFSET
                                | op::FOOTER
                        )
                    )
            }
            // A footer is followed by the end magic.
            op::FOOTER => body.len() == 20 && len - next == 8 && self.data[next..] == MAGIC[..],
            _ => check_other(opcode, body, true).is_ok(),
        };
        if !ok {
            return false;
        }
        if next == len || (len - next <= 8 && self.data[next..] == MAGIC[..len - next]) {
            return true;
        }
        match next_opcode {
            Some(nop) => (op::HEADER..=op::DATA_END).contains(&nop),
            None => true,
        }
    }

    fn finish(mut self) -> LogContents {
        let len = self.len() as u64;
        if !self.seen_header {
            self.out
                .damage
                .push(8.min(len), DamageKind::MissingHeader, None);
        }
        if !self.seen_data_end {
            self.out.damage.push(len, DamageKind::MissingDataEnd, None);
        }
        if !self.seen_summary && !self.seen_footer {
            self.out.damage.push(len, DamageKind::MissingSummary, None);
        }
        if !self.seen_footer {
            self.out.damage.push(len, DamageKind::MissingFooter, None);
        } else if !self.end_magic_ok {
            self.out.damage.push(len, DamageKind::BadEndMagic, None);
        }
        // Top-level message records: valid in an unchunked file; in a chunked file (every
        // common writer, ours included, puts all messages in chunks) they can only be damaged
        // records that happen to parse, so they are dropped.
        if self.chunked {
            if let Some(&(first, _)) = self.unchunked.first() {
                self.out.damage.push(
                    first as u64,
                    DamageKind::UnchunkedMessagesIgnored {
                        count: self.unchunked.len() as u64,
                    },
                    None,
                );
            }
        } else {
            let mut top: Vec<LogMessage> = self.unchunked.drain(..).map(|(_, m)| m).collect();
            self.messages.append(&mut top);
        }
        // Drop messages on unknown channels.
        let mut unknown: BTreeMap<u16, u64> = BTreeMap::new();
        let channels = &self.out.channels;
        self.messages.retain(|m| {
            if channels.contains_key(&m.channel_id) {
                true
            } else {
                *unknown.entry(m.channel_id).or_insert(0) += 1;
                false
            }
        });
        for (channel_id, n) in unknown {
            self.out
                .damage
                .push(len, DamageKind::UnknownChannel { channel_id }, Some(n));
        }
        let recovered = self.messages.len() as u64;
        if let Some(stats) = &self.out.statistics {
            if stats.message_count > recovered {
                self.out.damage.push(
                    len,
                    DamageKind::MessagesMissing {
                        expected: stats.message_count,
                        recovered,
                    },
                    None,
                );
            }
        }
        self.messages.sort_by_key(|m| m.log_time);
        self.out.messages = self.messages;
        self.out
    }
}

/// Counts the message records of a decompressed chunk whose CRC failed, if its record
/// structure is still intact.
fn count_messages(records: &[u8]) -> Option<u64> {
    let mut p = 0usize;
    let mut n = 0u64;
    while p < records.len() {
        let h = records.get(p..p + 9)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(&h[1..9]);
        let rlen = u64::from_le_bytes(a);
        if rlen > (records.len() - p - 9) as u64 {
            return None;
        }
        match h[0] {
            op::MESSAGE => n += 1,
            op::SCHEMA | op::CHANNEL | 0x80..=0xff => {}
            _ => return None,
        }
        p += 9 + rlen as usize;
    }
    Some(n)
}
