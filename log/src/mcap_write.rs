//! The MCAP writer of graspcue logs (profile `ros2`, schemas `ros2msg`, messages `cdr`).
//!
//! [`LogWriter`] wraps the `mcap` crate's writer:
//! - chunked, compressed (zstd by default; lz4 or none), chunk size configurable; chunks are
//!   compressed as they fill and streamed straight into a `BufWriter<File>`, so memory stays
//!   bounded by the chunk index of the current chunk and the compressor's window, whatever the
//!   number of messages ([`LogWriter::bytes_written`] shows the file growing);
//! - message indexes after each chunk, and on finish the summary section (schemas, channels,
//!   chunk / attachment / metadata indexes, statistics, summary offsets), all CRCs computed;
//! - every channel carries the `offered_qos_profiles` metadata rosbag2 writes (transient-local
//!   for latched topics, see [`crate::topics`]);
//! - log time and publish time are the **sim time** given by the caller, never the wall clock;
//! - dropping an unfinished writer finishes the file (best effort), so a recorder that unwinds
//!   (Ctrl-C handled by the caller, an error, a panic) leaves a valid file; a recorder that dies
//!   outright leaves every chunk completed so far readable by [`crate::mcap_read`]. Call
//!   [`LogWriter::flush`] to close the current chunk at checkpoints.
//!
//! zstd runs single-threaded, so files are byte-identical from run to run.
//!
//! With [`WriterOptions::background`] (the default) the `mcap` writer, its zstd and the file
//! run on a thread of their own: the caller encodes each message's CDR payload and queues it
//! in batches ([`BACKGROUND_BATCH_BYTES`], at most [`BACKGROUND_QUEUE_BATCHES`] in flight), the
//! thread writes them in the order given. The file is byte for byte the one written inline;
//! registering a channel, [`LogWriter::flush`] and [`LogWriter::finish`] wait for the thread,
//! and an error on the thread is returned by the next call that queues, flushes or finishes.
//!
//! A [`WriteTap`] ([`LogWriter::create_with_tap`]) sees every message and metadata record as it
//! is written (the recorder's live Rerun stream); it only observes, the file is the same with
//! or without one.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

use mcap::records::{MessageHeader, Metadata};

use crate::error::{LogError, Result};
use crate::msgs::{Decoded, RosMessage};
use crate::topics::{offered_qos_profiles, Durability, Topic};

/// MCAP profile of graspcue logs.
pub const PROFILE: &str = "ros2";
/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "cdr";
/// Channel metadata key of the QoS profiles.
pub const QOS_METADATA_KEY: &str = "offered_qos_profiles";
/// Name of the run metadata record (seed, policy, tool version, ...).
pub const METADATA_RUN: &str = "graspcue";
/// Name of the scenario metadata record (`name`, `text`).
pub const METADATA_SCENARIO: &str = "scenario";
/// Media type of an attached scenario file.
pub const SCENARIO_MEDIA_TYPE: &str = "application/toml";
/// Capacity of the `BufWriter` in front of the file.
pub const FILE_BUFFER_BYTES: usize = 256 * 1024;

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// No compression.
    None,
    /// LZ4 frames.
    Lz4,
    /// Zstandard (default).
    #[default]
    Zstd,
}

impl Compression {
    /// The MCAP name (`""`, `lz4`, `zstd`).
    pub fn mcap_name(self) -> &'static str {
        match self {
            Compression::None => "",
            Compression::Lz4 => "lz4",
            Compression::Zstd => "zstd",
        }
    }
}

/// Options of [`LogWriter`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriterOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Target uncompressed chunk size, bytes (a chunk is closed once it exceeds this).
    pub chunk_size: u64,
    /// The header's `library` field.
    pub library: String,
    /// zstd level (1 by default: about twice the speed of level 3 for a ratio within 1 % on
    /// trial logs; 0 means zstd's own default, 3).
    pub compression_level: u32,
    /// Write (chunking, compression, file) on a thread of the writer's own (module docs); the
    /// file is the same either way.
    pub background: bool,
}

/// Payload bytes a background writer collects before handing a batch to its thread.
pub const BACKGROUND_BATCH_BYTES: usize = 64 * 1024;
/// Batches a background writer has in flight at most (the caller waits beyond that).
pub const BACKGROUND_QUEUE_BATCHES: usize = 4;

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            compression: Compression::Zstd,
            chunk_size: 1024 * 1024,
            library: format!(
                "graspcue-log {}; {}",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ),
            compression_level: 1,
            background: true,
        }
    }
}

impl WriterOptions {
    /// Default options with another compression.
    pub fn with_compression(compression: Compression) -> Self {
        WriterOptions {
            compression,
            ..Self::default()
        }
    }
}

/// Run metadata, written as the metadata record `graspcue`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RunMetadata {
    /// RNG seed of the run.
    pub seed: u64,
    /// Policy id (`P1` ... `P9`), empty when not a trial.
    pub policy: String,
    /// Version of the tool that wrote the file.
    pub tool_version: String,
    /// Further entries (task, repetition, command, ...).
    pub extra: BTreeMap<String, String>,
}

impl RunMetadata {
    /// The key/value map of the record: `seed`, `policy`, `tool_version`, then `extra`.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        m.insert("seed".into(), self.seed.to_string());
        m.insert("policy".into(), self.policy.clone());
        m.insert("tool_version".into(), self.tool_version.clone());
        m
    }
}

/// What a finished file holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WriteSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages written.
    pub message_count: u64,
    /// Chunks written.
    pub chunk_count: u32,
    /// Channels.
    pub channel_count: u32,
    /// Schemas.
    pub schema_count: u16,
    /// Attachments.
    pub attachment_count: u32,
    /// Metadata records.
    pub metadata_count: u32,
    /// Size of the file, bytes.
    pub file_bytes: u64,
}

/// `BufWriter<File>` that counts the bytes handed to it (the file's length once flushed).
struct CountingFile {
    inner: BufWriter<File>,
    pos: u64,
    len: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.len.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingFile {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        Ok(self.pos)
    }
    fn stream_position(&mut self) -> std::io::Result<u64> {
        Ok(self.pos)
    }
}

/// Where a [`LogWriter`]'s records go: the `mcap` writer itself, or its thread.
enum Sink {
    Inline(Box<mcap::Writer<CountingFile>>),
    Background(Background),
}

/// A failure of a [`Sink`] operation.
enum SinkError {
    /// The `mcap` writer failed on this call.
    Mcap(mcap::McapError),
    /// The writer thread failed at `action` (a record queued earlier).
    Background {
        action: String,
        source: mcap::McapError,
    },
    /// The writer thread ended without saying why (it panicked).
    ThreadLost,
}

impl From<mcap::McapError> for SinkError {
    fn from(e: mcap::McapError) -> Self {
        SinkError::Mcap(e)
    }
}

/// The file's size once finished, or why its last bytes could not be flushed.
type Finished = (mcap::Summary, std::io::Result<u64>);

impl Sink {
    fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> std::result::Result<u16, SinkError> {
        match self {
            Sink::Inline(w) => Ok(w.add_schema(name, encoding, data)?),
            Sink::Background(b) => b.id(Command::Schema {
                name: name.to_owned(),
                encoding: encoding.to_owned(),
                data: data.to_vec(),
            }),
        }
    }

    fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> std::result::Result<u16, SinkError> {
        match self {
            Sink::Inline(w) => Ok(w.add_channel(schema_id, topic, encoding, metadata)?),
            Sink::Background(b) => b.id(Command::Channel {
                schema_id,
                topic: topic.to_owned(),
                encoding: encoding.to_owned(),
                metadata: metadata.clone(),
            }),
        }
    }

    fn write_message(
        &mut self,
        header: &MessageHeader,
        data: &[u8],
    ) -> std::result::Result<(), SinkError> {
        match self {
            Sink::Inline(w) => Ok(w.write_to_known_channel(header, data)?),
            Sink::Background(b) => b.message(header, data),
        }
    }

    fn write_metadata(&mut self, md: Metadata) -> std::result::Result<(), SinkError> {
        match self {
            Sink::Inline(w) => Ok(w.write_metadata(&md)?),
            Sink::Background(b) => b.queue(Command::Metadata(md)),
        }
    }

    /// The attachment's bytes are copied only for the writer thread.
    fn attach(&mut self, att: mcap::Attachment<'_>) -> std::result::Result<(), SinkError> {
        match self {
            Sink::Inline(w) => Ok(w.attach(&att)?),
            Sink::Background(b) => b.queue(Command::Attach(mcap::Attachment {
                data: std::borrow::Cow::Owned(att.data.into_owned()),
                ..att
            })),
        }
    }

    fn flush(&mut self) -> std::result::Result<(), SinkError> {
        match self {
            Sink::Inline(w) => Ok(w.flush()?),
            Sink::Background(b) => b.request(Command::Flush).map(|_| ()),
        }
    }

    /// The summary section and footer, then the file flushed.
    fn finish(self) -> std::result::Result<Finished, SinkError> {
        match self {
            Sink::Inline(w) => Ok(finish_writer(*w)?),
            Sink::Background(b) => b.finish(),
        }
    }
}

/// How an error names a message write: by its channel's topic, or by the channel id when the
/// channel is unknown (a raw write on an id never added).
fn message_action(topic: Option<&str>, channel_id: u16) -> String {
    match topic {
        Some(topic) => format!("write message on {topic}"),
        None => format!("write message on channel {channel_id}"),
    }
}

/// The summary section and footer written, the file flushed: the one way either sink ends.
fn finish_writer(mut w: mcap::Writer<CountingFile>) -> mcap::McapResult<Finished> {
    let summary = w.finish()?;
    let mut file = w.into_inner();
    Ok((summary, file.flush().map(|()| file.pos)))
}

/// What the caller asks of the writer thread, in file order.
enum Command {
    Schema {
        name: String,
        encoding: String,
        data: Vec<u8>,
    },
    Channel {
        schema_id: u16,
        topic: String,
        encoding: String,
        metadata: BTreeMap<String, String>,
    },
    Messages(Batch),
    Metadata(Metadata),
    Attach(mcap::Attachment<'static>),
    Flush,
    Finish,
}

/// What the writer thread answers: one reply per `Schema`, `Channel`, `Flush` and `Finish`, in
/// order, and `Failed` as soon as a record fails (then `Closed` to every later request).
enum Reply {
    Id(u16),
    Flushed,
    Finished(Finished),
    Failed {
        action: String,
        source: mcap::McapError,
    },
    Closed,
}

/// Messages queued for the writer thread: their headers and payloads, one byte buffer.
#[derive(Default)]
struct Batch {
    headers: Vec<(MessageHeader, usize, usize)>,
    bytes: Vec<u8>,
}

/// The caller's end of a writer thread (module docs).
struct Background {
    commands: Option<SyncSender<Command>>,
    replies: Receiver<Reply>,
    /// Batches the thread has written, emptied, for reuse (no allocation per batch).
    recycled: Receiver<Batch>,
    batch: Batch,
    thread: Option<JoinHandle<()>>,
}

impl Background {
    fn spawn(writer: mcap::Writer<CountingFile>) -> std::io::Result<Self> {
        let (commands, inbox) = mpsc::sync_channel(BACKGROUND_QUEUE_BATCHES);
        let (answer, replies) = mpsc::channel();
        let (recycle, recycled) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("graspcue-log-writer".into())
            .spawn(move || write_on_thread(writer, inbox, answer, recycle))?;
        Ok(Background {
            commands: Some(commands),
            replies,
            recycled,
            batch: Batch::default(),
            thread: Some(thread),
        })
    }

    /// A failure the thread reported since the last call.
    fn check(&mut self) -> std::result::Result<(), SinkError> {
        match self.replies.try_recv() {
            Ok(Reply::Failed { action, source }) => Err(SinkError::Background { action, source }),
            _ => Ok(()),
        }
    }

    fn send(&mut self, command: Command) -> std::result::Result<(), SinkError> {
        let sent = match &self.commands {
            Some(tx) => tx.send(command).is_ok(),
            None => false,
        };
        if sent {
            return Ok(());
        }
        // The thread has gone: it says why, unless it panicked.
        self.check()?;
        Err(SinkError::ThreadLost)
    }

    fn send_batch(&mut self) -> std::result::Result<(), SinkError> {
        if self.batch.headers.is_empty() {
            return Ok(());
        }
        let next = self.recycled.try_recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, next);
        self.send(Command::Messages(full))
    }

    fn message(
        &mut self,
        header: &MessageHeader,
        data: &[u8],
    ) -> std::result::Result<(), SinkError> {
        self.check()?;
        let start = self.batch.bytes.len();
        self.batch.bytes.extend_from_slice(data);
        self.batch
            .headers
            .push((*header, start, self.batch.bytes.len()));
        if self.batch.bytes.len() >= BACKGROUND_BATCH_BYTES {
            self.send_batch()?;
        }
        Ok(())
    }

    fn queue(&mut self, command: Command) -> std::result::Result<(), SinkError> {
        self.check()?;
        self.send_batch()?;
        self.send(command)
    }

    fn request(&mut self, command: Command) -> std::result::Result<Reply, SinkError> {
        self.queue(command)?;
        match self.replies.recv() {
            Ok(Reply::Failed { action, source }) => Err(SinkError::Background { action, source }),
            Ok(reply) => Ok(reply),
            Err(_) => Err(SinkError::ThreadLost),
        }
    }

    fn id(&mut self, command: Command) -> std::result::Result<u16, SinkError> {
        match self.request(command)? {
            Reply::Id(id) => Ok(id),
            _ => Err(SinkError::ThreadLost),
        }
    }

    fn finish(mut self) -> std::result::Result<Finished, SinkError> {
        let queued = self.send_batch().and_then(|()| self.send(Command::Finish));
        let mut failure = queued.err();
        let mut finished = None;
        // Every reply up to the last: a failure queued earlier comes first.
        while let Ok(reply) = self.replies.recv() {
            match reply {
                Reply::Finished(f) => {
                    finished = Some(f);
                    break;
                }
                Reply::Failed { action, source } => {
                    failure.get_or_insert(SinkError::Background { action, source });
                }
                _ => {}
            }
        }
        self.commands = None;
        let panicked = self.thread.take().is_some_and(|t| t.join().is_err());
        match (failure, finished) {
            (Some(e), _) => Err(e),
            (None, Some(f)) if !panicked => Ok(f),
            _ => Err(SinkError::ThreadLost),
        }
    }
}

impl Drop for Background {
    /// Unfinished (the caller unwinds): the thread finishes the file once the queue closes.
    fn drop(&mut self) {
        self.commands = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The writer thread: every command in order; after a failure, none is written, requests are
/// answered `Closed`, and `Finish` (or the queue closing) still finishes the file if it can.
fn write_on_thread(
    mut w: mcap::Writer<CountingFile>,
    inbox: Receiver<Command>,
    answer: mpsc::Sender<Reply>,
    recycle: mpsc::Sender<Batch>,
) {
    let mut failed = false;
    // Each channel's topic, to name it in an error (the messages carry only the channel id).
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let fail = |failed: &mut bool, action: String, source: mcap::McapError| {
        *failed = true;
        let _ = answer.send(Reply::Failed { action, source });
    };
    for command in inbox {
        match command {
            Command::Finish => {
                let _ = answer.send(match finish_writer(w) {
                    Ok(f) => Reply::Finished(f),
                    Err(source) if !failed => Reply::Failed {
                        action: "finish".into(),
                        source,
                    },
                    Err(_) => Reply::Closed,
                });
                return;
            }
            Command::Schema { .. } | Command::Channel { .. } | Command::Flush if failed => {
                let _ = answer.send(Reply::Closed);
            }
            _ if failed => {}
            Command::Schema {
                name,
                encoding,
                data,
            } => match w.add_schema(&name, &encoding, &data) {
                Ok(id) => drop(answer.send(Reply::Id(id))),
                Err(e) => fail(&mut failed, format!("add schema {name}"), e),
            },
            Command::Channel {
                schema_id,
                topic,
                encoding,
                metadata,
            } => match w.add_channel(schema_id, &topic, &encoding, &metadata) {
                Ok(id) => {
                    topics.insert(id, topic);
                    drop(answer.send(Reply::Id(id)))
                }
                Err(e) => fail(&mut failed, format!("add channel {topic}"), e),
            },
            Command::Messages(mut batch) => {
                for (header, start, end) in &batch.headers {
                    if let Err(e) = w.write_to_known_channel(header, &batch.bytes[*start..*end]) {
                        let action = message_action(
                            topics.get(&header.channel_id).map(String::as_str),
                            header.channel_id,
                        );
                        fail(&mut failed, action, e);
                        break;
                    }
                }
                batch.headers.clear();
                batch.bytes.clear();
                let _ = recycle.send(batch);
            }
            Command::Metadata(md) => {
                if let Err(e) = w.write_metadata(&md) {
                    fail(&mut failed, format!("write metadata {}", md.name), e);
                }
            }
            Command::Attach(att) => {
                if let Err(e) = w.attach(&att) {
                    fail(&mut failed, format!("attach {}", att.name), e);
                }
            }
            Command::Flush => match w.flush() {
                Ok(()) => drop(answer.send(Reply::Flushed)),
                Err(e) => fail(&mut failed, "flush".into(), e),
            },
        }
    }
    // The queue closed unfinished (the caller dropped its writer): finish, best effort.
    let _ = finish_writer(w);
}

/// A raw channel description (for copying channels of another file, e.g. in recovery).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawChannel {
    /// Topic.
    pub topic: String,
    /// Schema name (`pkg/msg/Type`), empty for no schema.
    pub schema_name: String,
    /// Schema encoding (`ros2msg`).
    pub schema_encoding: String,
    /// Schema data (the definition text).
    pub schema_data: Vec<u8>,
    /// Message encoding (`cdr`).
    pub message_encoding: String,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
}

struct ChannelEntry {
    id: u16,
    type_name: &'static str,
}

/// Sees what a [`LogWriter`] writes, as it writes it: every message (its topic, log time and
/// CDR payload) and every metadata record, after each was written (with
/// [`WriterOptions::background`], once queued for the writer thread), on the caller's thread.
pub trait WriteTap: Send {
    /// A message was written.
    fn message(&mut self, topic: &str, log_time_nanos: u64, data: &[u8]);
    /// A metadata record was written.
    fn metadata(&mut self, _name: &str, _entries: &BTreeMap<String, String>) {}
}

/// Streaming writer of a graspcue MCAP log. See the module documentation.
pub struct LogWriter {
    path: PathBuf,
    inner: Option<Sink>,
    failed: bool,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, ChannelEntry>,
    sequences: HashMap<u16, u32>,
    file_len: Arc<AtomicU64>,
    message_bytes: u64,
    message_count: u64,
    tap: Option<Box<dyn WriteTap>>,
    topics_by_id: HashMap<u16, String>,
    /// The CDR payload buffer, reused from message to message (no allocation per message).
    encode_buf: Vec<u8>,
}

impl std::fmt::Debug for LogWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogWriter")
            .field("path", &self.path)
            .field("messages", &self.message_count)
            .field("bytes_written", &self.bytes_written())
            .finish()
    }
}

impl LogWriter {
    /// Creates (truncates) `path` and writes the MCAP header.
    pub fn create(path: impl AsRef<Path>, options: &WriterOptions) -> Result<Self> {
        Self::create_with_tap(path, options, None)
    }

    /// [`LogWriter::create`] with a tap that sees every message and metadata record written.
    pub fn create_with_tap(
        path: impl AsRef<Path>,
        options: &WriterOptions,
        tap: Option<Box<dyn WriteTap>>,
    ) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|e| LogError::io(&path, "create", e))?;
        let file_len = Arc::new(AtomicU64::new(0));
        let sink = CountingFile {
            inner: BufWriter::with_capacity(FILE_BUFFER_BYTES, file),
            pos: 0,
            len: Arc::clone(&file_len),
        };
        let compression = match options.compression {
            Compression::None => None,
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::Zstd => Some(mcap::Compression::Zstd),
        };
        let writer = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(options.library.clone())
            .compression(compression)
            .compression_level(options.compression_level)
            .chunk_size(Some(options.chunk_size.max(1)))
            .use_chunks(true)
            .compression_threads(0)
            .create(sink)
            .map_err(|e| LogError::Mcap {
                path: path.clone(),
                action: "write header".into(),
                source: e,
            })?;
        let sink = if options.background {
            Sink::Background(
                Background::spawn(writer)
                    .map_err(|e| LogError::io(&path, "start the writer thread", e))?,
            )
        } else {
            Sink::Inline(Box::new(writer))
        };
        Ok(LogWriter {
            path,
            inner: Some(sink),
            failed: false,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequences: HashMap::new(),
            file_len,
            message_bytes: 0,
            message_count: 0,
            tap,
            topics_by_id: HashMap::new(),
            encode_buf: Vec::new(),
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes handed to the file so far (at most [`FILE_BUFFER_BYTES`] of them may still sit in
    /// the `BufWriter`). Grows as chunks fill: the writer does not hold messages back.
    pub fn bytes_written(&self) -> u64 {
        self.file_len.load(Ordering::Relaxed)
    }

    /// Total CDR payload bytes of the messages written so far.
    pub fn message_bytes(&self) -> u64 {
        self.message_bytes
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.message_count
    }

    fn writer(&mut self) -> Result<&mut Sink> {
        if self.failed {
            return Err(LogError::WriterClosed {
                path: self.path.clone(),
                state: "failed",
            });
        }
        match self.inner.as_mut() {
            Some(w) => Ok(w),
            None => Err(LogError::WriterClosed {
                path: self.path.clone(),
                state: "finished",
            }),
        }
    }

    /// The error of a failed write; the writer takes no more writes. An error on the
    /// background thread carries the action that failed there (a message queued earlier).
    fn sink_err(&mut self, action: String, e: SinkError) -> LogError {
        self.failed = true;
        match e {
            SinkError::Mcap(source) => LogError::Mcap {
                path: self.path.clone(),
                action,
                source,
            },
            SinkError::Background { action, source } => LogError::Mcap {
                path: self.path.clone(),
                action: format!("{action} (on the writer thread)"),
                source,
            },
            SinkError::ThreadLost => LogError::WriterClosed {
                path: self.path.clone(),
                state: "lost its writer thread",
            },
        }
    }

    fn channel<M: RosMessage>(&mut self, topic: &Topic<M>) -> Result<u16> {
        self.typed_channel(
            topic.name(),
            M::TYPE_NAME,
            M::DEFINITION,
            topic.durability(),
        )
    }

    fn typed_channel(
        &mut self,
        topic: &str,
        type_name: &'static str,
        definition: &'static str,
        durability: Durability,
    ) -> Result<u16> {
        if let Some(c) = self.channels.get(topic) {
            if c.type_name != type_name {
                return Err(LogError::TopicTypeMismatch {
                    path: self.path.clone(),
                    topic: topic.to_owned(),
                    registered: c.type_name.to_owned(),
                    attempted: type_name.to_owned(),
                });
            }
            return Ok(c.id);
        }
        let schema_id = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let r =
                    self.writer()?
                        .add_schema(type_name, SCHEMA_ENCODING, definition.as_bytes());
                let id = r.map_err(|e| self.sink_err(format!("add schema {type_name}"), e))?;
                self.schemas.insert(type_name, id);
                id
            }
        };
        let mut metadata = BTreeMap::new();
        metadata.insert(
            QOS_METADATA_KEY.to_owned(),
            offered_qos_profiles(durability),
        );
        let r = self
            .writer()?
            .add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata);
        let id = r.map_err(|e| self.sink_err(format!("add channel {topic}"), e))?;
        self.channels
            .insert(topic.to_owned(), ChannelEntry { id, type_name });
        self.topics_by_id.insert(id, topic.to_owned());
        Ok(id)
    }

    /// Writes a message of any known type (a [`Decoded`]) on `topic` with the given durability,
    /// e.g. when copying or filtering a log. Log and publish time are sim time, ns.
    pub fn write_decoded(
        &mut self,
        topic: &str,
        durability: Durability,
        log_time_nanos: u64,
        publish_time_nanos: u64,
        msg: &Decoded,
    ) -> Result<()> {
        let channel_id =
            self.typed_channel(topic, msg.type_name(), msg.definition(), durability)?;
        let data = msg.encode().map_err(|e| LogError::Cdr {
            type_name: msg.type_name().to_owned(),
            topic: Some(topic.to_owned()),
            source: e,
        })?;
        self.write_raw(channel_id, log_time_nanos, publish_time_nanos, &data)
    }

    /// Writes `msg` on `topic` at sim time `sim_time_nanos` (log time = publish time).
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &Topic<M>,
        sim_time_nanos: u64,
        msg: &M,
    ) -> Result<()> {
        self.write_with_times(topic, sim_time_nanos, sim_time_nanos, msg)
    }

    /// Writes `msg` on `topic` with distinct log and publish times (both sim time, ns).
    pub fn write_with_times<M: RosMessage>(
        &mut self,
        topic: &Topic<M>,
        log_time_nanos: u64,
        publish_time_nanos: u64,
        msg: &M,
    ) -> Result<()> {
        let channel_id = self.channel(topic)?;
        let mut data = std::mem::take(&mut self.encode_buf);
        msg.encode_into(&mut data).map_err(|e| LogError::Cdr {
            type_name: M::TYPE_NAME.to_owned(),
            topic: Some(topic.name().to_owned()),
            source: e,
        })?;
        let sequence = self.next_sequence(channel_id);
        let written = self.write_message(
            channel_id,
            sequence,
            log_time_nanos,
            publish_time_nanos,
            &data,
        );
        self.encode_buf = data;
        written
    }

    /// Registers a channel described raw (schema and metadata as given) and returns its id for
    /// [`LogWriter::write_raw`]. Identical channels share an id.
    pub fn add_raw_channel(&mut self, channel: &RawChannel) -> Result<u16> {
        let schema_id = if channel.schema_name.is_empty() && channel.schema_data.is_empty() {
            0
        } else {
            let r = self.writer()?.add_schema(
                &channel.schema_name,
                &channel.schema_encoding,
                &channel.schema_data,
            );
            r.map_err(|e| self.sink_err(format!("add schema {}", channel.schema_name), e))?
        };
        let r = self.writer()?.add_channel(
            schema_id,
            &channel.topic,
            &channel.message_encoding,
            &channel.metadata,
        );
        let id = r.map_err(|e| self.sink_err(format!("add channel {}", channel.topic), e))?;
        self.topics_by_id.insert(id, channel.topic.clone());
        Ok(id)
    }

    /// Writes an already encoded payload on a channel id returned by this writer; sequence
    /// numbers count per channel from 0.
    pub fn write_raw(
        &mut self,
        channel_id: u16,
        log_time_nanos: u64,
        publish_time_nanos: u64,
        data: &[u8],
    ) -> Result<()> {
        let sequence = self.next_sequence(channel_id);
        self.write_raw_sequenced(
            channel_id,
            sequence,
            log_time_nanos,
            publish_time_nanos,
            data,
        )
    }

    /// The channel's next sequence number (from 0).
    fn next_sequence(&mut self, channel_id: u16) -> u32 {
        let seq = self.sequences.entry(channel_id).or_insert(0);
        let sequence = *seq;
        *seq = seq.wrapping_add(1);
        sequence
    }

    /// Like [`LogWriter::write_raw`] with an explicit sequence number (e.g. the original one
    /// when copying a file).
    pub fn write_raw_sequenced(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time_nanos: u64,
        publish_time_nanos: u64,
        data: &[u8],
    ) -> Result<()> {
        self.write_message(
            channel_id,
            sequence,
            log_time_nanos,
            publish_time_nanos,
            data,
        )
    }

    /// One message; an error names it by its channel's topic.
    fn write_message(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_time_nanos: u64,
        publish_time_nanos: u64,
        data: &[u8],
    ) -> Result<()> {
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: log_time_nanos,
            publish_time: publish_time_nanos,
        };
        let r = self.writer()?.write_message(&header, data);
        if let Err(e) = r {
            let topic = self.topics_by_id.get(&channel_id).map(String::as_str);
            let action = message_action(topic, channel_id);
            return Err(self.sink_err(action, e));
        }
        self.message_bytes += data.len() as u64;
        self.message_count += 1;
        if let Some(tap) = self.tap.as_mut() {
            let topic = self
                .topics_by_id
                .get(&channel_id)
                .map_or("", String::as_str);
            tap.message(topic, log_time_nanos, data);
        }
        Ok(())
    }

    /// Writes a metadata record `name` with `entries`.
    pub fn write_metadata(&mut self, name: &str, entries: &BTreeMap<String, String>) -> Result<()> {
        let md = Metadata {
            name: name.to_owned(),
            metadata: entries.clone(),
        };
        let r = self.writer()?.write_metadata(md);
        r.map_err(|e| self.sink_err(format!("write metadata {name}"), e))?;
        if let Some(tap) = self.tap.as_mut() {
            tap.metadata(name, entries);
        }
        Ok(())
    }

    /// Writes the run metadata record `graspcue`.
    pub fn write_run_metadata(&mut self, run: &RunMetadata) -> Result<()> {
        self.write_metadata(METADATA_RUN, &run.to_map())
    }

    /// Writes the metadata record `scenario` with keys `name` and `text`.
    pub fn write_scenario_metadata(&mut self, name: &str, text: &str) -> Result<()> {
        let mut m = BTreeMap::new();
        m.insert("name".to_owned(), name.to_owned());
        m.insert("text".to_owned(), text.to_owned());
        self.write_metadata(METADATA_SCENARIO, &m)
    }

    /// Attaches a file. `log_time_nanos` is sim time; the attachment's create time is the same
    /// (no wall clock in graspcue logs).
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        log_time_nanos: u64,
        data: &[u8],
    ) -> Result<()> {
        self.attach_with_times(name, media_type, log_time_nanos, log_time_nanos, data)
    }

    /// Attaches a file with explicit log and create times (ns).
    pub fn attach_with_times(
        &mut self,
        name: &str,
        media_type: &str,
        log_time_nanos: u64,
        create_time_nanos: u64,
        data: &[u8],
    ) -> Result<()> {
        let att = mcap::Attachment {
            log_time: log_time_nanos,
            create_time: create_time_nanos,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: std::borrow::Cow::Borrowed(data),
        };
        let r = self.writer()?.attach(att);
        r.map_err(|e| self.sink_err(format!("attach {name}"), e))
    }

    /// Attaches the scenario file (`application/toml`) under `file_name`.
    pub fn attach_scenario(&mut self, file_name: &str, text: &str) -> Result<()> {
        self.attach(file_name, SCENARIO_MEDIA_TYPE, 0, text.as_bytes())
    }

    /// Closes the current chunk and flushes the file, so everything written so far survives a
    /// crash.
    pub fn flush(&mut self) -> Result<()> {
        let r = self.writer()?.flush();
        r.map_err(|e| self.sink_err("flush".into(), e))
    }

    /// Writes the summary section and footer and closes the file.
    pub fn finish(mut self) -> Result<WriteSummary> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<WriteSummary> {
        if self.failed {
            // Still try to leave a readable file behind.
            if let Some(w) = self.inner.take() {
                let _ = w.finish();
            }
            return Err(LogError::WriterClosed {
                path: self.path.clone(),
                state: "failed",
            });
        }
        let w = self.inner.take().ok_or_else(|| LogError::WriterClosed {
            path: self.path.clone(),
            state: "finished",
        })?;
        let (summary, sink) = match w.finish() {
            Ok(done) => done,
            Err(e) => return Err(self.sink_err("finish".into(), e)),
        };
        let sink = sink.map_err(|e| LogError::io(&self.path, "flush", e))?;
        let stats = summary.stats.unwrap_or_default();
        Ok(WriteSummary {
            path: self.path.clone(),
            message_count: stats.message_count,
            chunk_count: stats.chunk_count,
            channel_count: stats.channel_count,
            schema_count: stats.schema_count,
            attachment_count: stats.attachment_count,
            metadata_count: stats.metadata_count,
            file_bytes: sink,
        })
    }
}

impl Drop for LogWriter {
    /// Finishes the file if [`LogWriter::finish`] was not called (errors are ignored).
    fn drop(&mut self) {
        if self.inner.is_some() {
            let _ = self.finish_inner();
        }
    }
}

/// `Durability` of a topic name according to the topic table (volatile when unknown).
pub fn durability_of(topic: &str) -> Durability {
    crate::topics::topic_info(topic)
        .map(|t| t.durability)
        .unwrap_or(Durability::Volatile)
}

/// The `offered_qos_profiles` metadata map of a topic name according to the topic table.
pub fn channel_metadata_for(topic: &str) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(
        QOS_METADATA_KEY.to_owned(),
        offered_qos_profiles(durability_of(topic)),
    );
    m
}
