//! Canonical text dump of a log, for snapshot tests and log comparison.
//!
//! One line per item, deterministic for a given file:
//!
//! ```text
//! # graspcue-log dump v1
//! profile "ros2"
//! channel /cue type=graspcue_msgs/msg/Cue encoding=cdr offered_qos_profiles="- history: 1\n..."
//! metadata graspcue policy="P7" seed="42" tool_version="0.1.0"
//! attachment scenario.toml media_type="application/toml" log_time=0.000000000 create_time=0.000000000 size=812 crc32=1c0ffee5
//! /cue 1.250000000 header.stamp.sec=1 header.stamp.nanosec=250000000 header.frame_id="world" policy="P7" cue_raw.len=6 cue_raw[0]=0.000000 ...
//! ! /cue 1.251000000 decode error: graspcue_msgs/msg/Cue on topic /cue: field zone at byte 212: ...
//! damage chunk at offset 4242: CRC mismatch (stored 1234abcd, computed 00ff00ff); 31 messages lost
//! ```
//!
//! - Channels are sorted by topic, then id; metadata by name, then content (keys are sorted);
//!   attachments by name, then log time.
//! - Messages follow in log-time order (ties in file order): topic, log time in seconds with 9
//!   decimals, then every leaf field `path=value` in definition order ([`crate::fields`]).
//!   Floats have 6 decimals (`-0.000000` is written `0.000000`), strings are quoted with Rust
//!   escapes, byte blobs are `bytes(len=N,crc32=xxxxxxxx)`, each array has a `path.len` entry.
//! - A message that does not decode is a `!` line with the error; a message of an unknown
//!   schema is a `?` line with its size and CRC.
//! - `damage` lines (the [`DamageReport`]) close the dump.
//!
//! The header's `library` string is left out (it names the writing tool's version).

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::error::{LogError, Result};
use crate::fields::Fields;
use crate::mcap_read::{
    read_bytes, read_file, read_from, AttachmentRecord, ChannelInfo, DamageReport, LogContents,
    LogReader, MetadataRecord, SchemaInfo,
};
use crate::msgs::Decoded;

/// Something a log can be read from: a path, bytes in memory, a reader ([`FromReader`]), or
/// already read contents.
pub trait LogSource: Sized {
    /// Reads the log whole (damage goes in the contents' report; errors are I/O errors only).
    fn load(self) -> Result<LogContents>;

    /// Writes its dump to `out`; a file is streamed (memory bounded by a chunk, not the file).
    fn dump_into(self, out: &mut dyn Write) -> Result<DamageReport> {
        let contents = self.load()?;
        dump_contents(&contents, out)?;
        Ok(contents.damage)
    }
}

impl LogSource for &Path {
    fn load(self) -> Result<LogContents> {
        read_file(self)
    }
    fn dump_into(self, out: &mut dyn Write) -> Result<DamageReport> {
        let mut r = LogReader::open(self)?;
        dump_reader(&mut r, out)?;
        Ok(r.index().damage.clone())
    }
}
impl LogSource for &PathBuf {
    fn load(self) -> Result<LogContents> {
        read_file(self)
    }
    fn dump_into(self, out: &mut dyn Write) -> Result<DamageReport> {
        self.as_path().dump_into(out)
    }
}
impl LogSource for PathBuf {
    fn load(self) -> Result<LogContents> {
        read_file(self)
    }
    fn dump_into(self, out: &mut dyn Write) -> Result<DamageReport> {
        self.as_path().dump_into(out)
    }
}
impl LogSource for &str {
    /// A path.
    fn load(self) -> Result<LogContents> {
        read_file(self)
    }
    fn dump_into(self, out: &mut dyn Write) -> Result<DamageReport> {
        Path::new(self).dump_into(out)
    }
}
impl LogSource for &[u8] {
    fn load(self) -> Result<LogContents> {
        Ok(read_bytes(self))
    }
    fn dump_into(self, out: &mut dyn Write) -> Result<DamageReport> {
        let mut r = LogReader::with_path(Cursor::new(self), Path::new("<memory>"))?;
        dump_reader(&mut r, out)?;
        Ok(r.index().damage.clone())
    }
}
impl LogSource for &Vec<u8> {
    fn load(self) -> Result<LogContents> {
        Ok(read_bytes(self))
    }
    fn dump_into(self, out: &mut dyn Write) -> Result<DamageReport> {
        self.as_slice().dump_into(out)
    }
}
impl LogSource for LogContents {
    fn load(self) -> Result<LogContents> {
        Ok(self)
    }
}

/// A log read from any `Read` (e.g. stdin).
pub struct FromReader<R>(pub R);

impl<R: std::io::Read> LogSource for FromReader<R> {
    fn load(self) -> Result<LogContents> {
        read_from(self.0)
    }
}

/// Writes the canonical dump of `source` to `out` and returns the damage report.
pub fn dump(source: impl LogSource, out: &mut impl Write) -> Result<DamageReport> {
    source.dump_into(out)
}

/// The canonical dump as a `String`, with the damage report.
pub fn dump_to_string(source: impl LogSource) -> Result<(String, DamageReport)> {
    let mut buf = Vec::new();
    let report = dump(source, &mut buf)?;
    Ok((String::from_utf8_lossy(&buf).into_owned(), report))
}

/// Sim time in ns as seconds with 9 decimals.
pub fn format_time(nanos: u64) -> String {
    format!("{}.{:09}", nanos / 1_000_000_000, nanos % 1_000_000_000)
}

fn kv_map(m: &std::collections::BTreeMap<String, String>) -> String {
    let mut s = String::new();
    for (k, v) in m {
        s.push(' ');
        s.push_str(k);
        s.push('=');
        s.push_str(&format!("{v:?}"));
    }
    s
}

/// The dump line of a decoded value: its fields as ` path=value` pairs.
pub fn fields_text<T: Fields + ?Sized>(value: &T) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let mut path = String::new();
    value.visit(&mut path, &mut |p, v| {
        let _ = write!(s, " {p}={v}");
    });
    s
}

fn io_err(source: std::io::Error) -> LogError {
    LogError::Stream {
        action: "write dump",
        source,
    }
}

/// The lines before the messages: profile, channels, metadata, attachments.
fn write_head(
    out: &mut dyn Write,
    profile: &Option<String>,
    schemas: &BTreeMap<u16, SchemaInfo>,
    channels: &BTreeMap<u16, ChannelInfo>,
    metadata: &[MetadataRecord],
    attachments: &[AttachmentRecord],
) -> Result<()> {
    writeln!(out, "# graspcue-log dump v1").map_err(io_err)?;
    if let Some(p) = profile {
        writeln!(out, "profile {p:?}").map_err(io_err)?;
    }
    let mut channels: Vec<_> = channels.values().collect();
    channels.sort_by(|a, b| a.topic.cmp(&b.topic).then(a.id.cmp(&b.id)));
    for c in channels {
        let ty = schemas
            .get(&c.schema_id)
            .map(|s| s.name.as_str())
            .unwrap_or("");
        writeln!(
            out,
            "channel {} type={} encoding={}{}",
            c.topic,
            ty,
            c.message_encoding,
            kv_map(&c.metadata)
        )
        .map_err(io_err)?;
    }
    let mut metadata: Vec<String> = metadata
        .iter()
        .map(|m| format!("metadata {}{}", m.name, kv_map(&m.entries)))
        .collect();
    metadata.sort();
    for m in metadata {
        writeln!(out, "{m}").map_err(io_err)?;
    }
    let mut attachments: Vec<_> = attachments.iter().collect();
    attachments.sort_by(|a, b| {
        a.name
            .cmp(&b.name)
            .then(a.log_time.cmp(&b.log_time))
            .then(a.data.cmp(&b.data))
    });
    for a in attachments {
        writeln!(
            out,
            "attachment {} media_type={:?} log_time={} create_time={} size={} crc32={:08x}",
            a.name,
            a.media_type,
            format_time(a.log_time),
            format_time(a.create_time),
            a.data.len(),
            crc32fast::hash(&a.data)
        )
        .map_err(io_err)?;
    }
    Ok(())
}

/// One message line.
fn write_message(
    out: &mut dyn Write,
    topic: &str,
    log_time: u64,
    decoded: Result<Decoded>,
    data: &[u8],
) -> Result<()> {
    let t = format_time(log_time);
    match decoded {
        Ok(d) => writeln!(out, "{topic} {t}{}", fields_text(&d)).map_err(io_err)?,
        Err(LogError::UnknownSchema { schema_name, .. }) => writeln!(
            out,
            "? {topic} {t} unknown schema {schema_name:?} size={} crc32={:08x}",
            data.len(),
            crc32fast::hash(data)
        )
        .map_err(io_err)?,
        Err(e) => writeln!(out, "! {topic} {t} decode error: {e}").map_err(io_err)?,
    }
    Ok(())
}

fn write_damage(out: &mut dyn Write, damage: &DamageReport) -> Result<()> {
    for d in &damage.items {
        writeln!(out, "damage {d}").map_err(io_err)?;
    }
    Ok(())
}

/// Writes the canonical dump of already read contents.
pub fn dump_contents(contents: &LogContents, out: &mut dyn Write) -> Result<()> {
    write_head(
        out,
        &contents.profile,
        &contents.schemas,
        &contents.channels,
        &contents.metadata,
        &contents.attachments,
    )?;
    for m in &contents.messages {
        write_message(
            out,
            contents.topic_of(m),
            m.log_time,
            contents.decode(m),
            &m.data,
        )?;
    }
    write_damage(out, &contents.damage)
}

/// Writes the canonical dump of a log being read, streaming its messages (the same text as
/// [`dump_contents`] of the same file read whole).
pub fn dump_reader<R: Read + Seek>(reader: &mut LogReader<R>, out: &mut dyn Write) -> Result<()> {
    let mut stream = reader.messages();
    let index = stream.index();
    write_head(
        out,
        &index.profile,
        &index.schemas,
        &index.channels,
        &index.metadata,
        &index.attachments,
    )?;
    while let Some(m) = stream.next_message() {
        let m = m?;
        write_message(
            out,
            index.topic(m.channel_id),
            m.log_time,
            index.decode(&m),
            m.data,
        )?;
    }
    write_damage(out, &index.damage)
}
