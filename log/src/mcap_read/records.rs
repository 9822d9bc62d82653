//! Record bodies, parsed with the `mcap` crate's own parsers ([`mcap::parse_record`] and the
//! [`mcap::records`] types), plus the checks a robust reader needs on top of them: a body must
//! be exactly as long as its fields (a record whose declared length is larger than its content
//! has a damaged length), length-prefixed maps must hold exactly their declared bytes, schema id
//! 0 is reserved, a summary offset names a known opcode. The `mcap` parser checks an
//! attachment's CRC; a mismatch is told apart from a malformed record so the report can name the
//! attachment.

use std::collections::BTreeMap;
use std::io::{Cursor, Read};

use binrw::BinReaderExt;
use mcap::records::{self as mr, op, Record};
use mcap::McapError;

use super::{AttachmentRecord, ChannelInfo, DamageKind, MetadataRecord, SchemaInfo, Statistics};

pub(crate) type ParseResult<T> = std::result::Result<T, String>;

/// Bytes of a chunk body before its compression name: start and end time, uncompressed size
/// (u64 each), CRC (u32), compression name length (u32).
pub(crate) const CHUNK_HEAD_LEN: usize = 8 + 8 + 8 + 4 + 4;
/// Bytes of a chunk body besides the compression name and the compressed records (the above
/// and the records' length, u64).
pub(crate) const CHUNK_FIXED_LEN: usize = CHUNK_HEAD_LEN + 8;
/// Longest compression name read from a chunk header (longer ones are damage).
pub(crate) const MAX_COMPRESSION_NAME: usize = 64;

pub(crate) fn opcode_name(op: u8) -> &'static str {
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

/// A short description of an `mcap` parse error (binrw's backtraces are left out).
fn problem(op: u8, e: &McapError) -> String {
    let what = opcode_name(op);
    match e {
        McapError::Parse(b) => match b.root_cause() {
            binrw::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
                format!("{what} record ends inside a field")
            }
            binrw::Error::Custom { pos, err } => format!("{what} record: {err} at byte {pos}"),
            binrw::Error::Io(io) => format!("{what} record: {io}"),
            _ => format!("{what} record: a field does not parse (e.g. a string is not UTF-8)"),
        },
        e => format!("{what} record: {e}"),
    }
}

fn string_len(s: &str) -> usize {
    4 + s.len()
}

fn map_len(m: &BTreeMap<String, String>) -> usize {
    m.iter().map(|(k, v)| 8 + k.len() + v.len()).sum()
}

/// The u32 length prefix at `at`, if the body has one.
fn prefix_at(body: &[u8], at: usize) -> Option<u32> {
    body.get(at..at + 4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Fails unless the fields parsed take exactly the body, and the map whose length prefix is at
/// `map_at` holds exactly `map_bytes`.
fn exact(op: u8, body: &[u8], fields: usize, map: Option<(usize, usize)>) -> ParseResult<()> {
    if let Some((at, bytes)) = map {
        if prefix_at(body, at) != Some(bytes as u32) {
            return Err(format!(
                "{} record: a map's length prefix does not match its entries",
                opcode_name(op)
            ));
        }
    }
    if fields != body.len() {
        return Err(format!(
            "{} record: {} bytes after the last field",
            opcode_name(op),
            body.len() as i64 - fields as i64
        ));
    }
    Ok(())
}

/// A parsed top-level or in-chunk record (chunks are read by [`chunk_header`]).
pub(crate) enum Parsed<'a> {
    Header {
        profile: String,
        library: String,
    },
    Footer(mr::Footer),
    Schema(SchemaInfo),
    Channel(ChannelInfo),
    Message {
        header: mr::MessageHeader,
        data: &'a [u8],
    },
    /// Number of entries.
    MessageIndex(u64),
    /// `Err(name)`: the attachment's CRC does not match.
    Attachment(std::result::Result<AttachmentRecord, String>),
    Statistics(Statistics),
    Metadata(MetadataRecord),
    DataEnd(u32),
    /// Chunk, attachment and metadata indexes, summary offsets: checked, not kept.
    Index,
    /// A private record (opcode `0x80` and up).
    Private,
}

/// Parses a record body. `op::CHUNK` is not handled here.
pub(crate) fn parse(opcode: u8, body: &[u8]) -> ParseResult<Parsed<'_>> {
    if opcode >= 0x80 {
        return Ok(Parsed::Private);
    }
    if !(op::HEADER..=op::DATA_END).contains(&opcode) || opcode == op::CHUNK {
        return Err(format!("unknown opcode 0x{opcode:02x}"));
    }
    if opcode == op::ATTACHMENT {
        return attachment(body);
    }
    let record = mcap::parse_record(opcode, body).map_err(|e| problem(opcode, &e))?;
    Ok(match record {
        Record::Header(h) => {
            exact(
                opcode,
                body,
                string_len(&h.profile) + string_len(&h.library),
                None,
            )?;
            Parsed::Header {
                profile: h.profile,
                library: h.library,
            }
        }
        Record::Footer(f) => {
            exact(opcode, body, 20, None)?;
            Parsed::Footer(f)
        }
        Record::Schema { header, data } => {
            let len = 2 + string_len(&header.name) + string_len(&header.encoding) + 4 + data.len();
            exact(opcode, body, len, None)?;
            if header.id == 0 {
                return Err("schema id 0 is reserved".into());
            }
            Parsed::Schema(SchemaInfo {
                id: header.id,
                name: header.name,
                encoding: header.encoding,
                data: data.into_owned(),
            })
        }
        Record::Channel(c) => {
            let map_at = 2 + 2 + string_len(&c.topic) + string_len(&c.message_encoding);
            let m = map_len(&c.metadata);
            exact(opcode, body, map_at + 4 + m, Some((map_at, m)))?;
            Parsed::Channel(ChannelInfo {
                id: c.id,
                schema_id: c.schema_id,
                topic: c.topic,
                message_encoding: c.message_encoding,
                metadata: c.metadata,
            })
        }
        Record::Message { header, .. } => Parsed::Message {
            header,
            data: &body[22..],
        },
        Record::MessageIndex(mi) => {
            let n = mi.records.len();
            exact(opcode, body, 2 + 4 + 16 * n, Some((2, 16 * n)))?;
            Parsed::MessageIndex(n as u64)
        }
        Record::ChunkIndex(ci) => {
            let n = ci.message_index_offsets.len();
            let len = 32 + 4 + 10 * n + 8 + string_len(&ci.compression) + 16;
            exact(opcode, body, len, Some((32, 10 * n)))?;
            Parsed::Index
        }
        Record::AttachmentIndex(ai) => {
            let len = 40 + string_len(&ai.name) + string_len(&ai.media_type);
            exact(opcode, body, len, None)?;
            Parsed::Index
        }
        Record::Statistics(s) => {
            let n = s.channel_message_counts.len();
            exact(opcode, body, 42 + 4 + 10 * n, Some((42, 10 * n)))?;
            Parsed::Statistics(Statistics {
                message_count: s.message_count,
                schema_count: s.schema_count,
                channel_count: s.channel_count,
                attachment_count: s.attachment_count,
                metadata_count: s.metadata_count,
                chunk_count: s.chunk_count,
                message_start_time: s.message_start_time,
                message_end_time: s.message_end_time,
                channel_message_counts: s.channel_message_counts,
            })
        }
        Record::Metadata(m) => {
            let map_at = string_len(&m.name);
            let n = map_len(&m.metadata);
            exact(opcode, body, map_at + 4 + n, Some((map_at, n)))?;
            Parsed::Metadata(MetadataRecord {
                name: m.name,
                entries: m.metadata,
            })
        }
        Record::MetadataIndex(mi) => {
            exact(opcode, body, 16 + string_len(&mi.name), None)?;
            Parsed::Index
        }
        Record::SummaryOffset(so) => {
            exact(opcode, body, 17, None)?;
            if !(op::HEADER..=op::DATA_END).contains(&so.group_opcode) {
                return Err(format!(
                    "summary offset names opcode 0x{:02x}",
                    so.group_opcode
                ));
            }
            Parsed::Index
        }
        Record::DataEnd(d) => {
            exact(opcode, body, 4, None)?;
            Parsed::DataEnd(d.data_section_crc)
        }
        Record::Chunk { .. } | Record::Attachment { .. } | Record::Unknown { .. } => {
            return Err(format!("unknown opcode 0x{opcode:02x}"))
        }
    })
}

/// An attachment: its header is read first (the `mcap` parser needs at least the CRC's four
/// bytes after it, and its CRC error does not name the attachment).
fn attachment(body: &[u8]) -> ParseResult<Parsed<'_>> {
    let mut c = Cursor::new(body);
    let header: mr::AttachmentHeader = c
        .read_le()
        .map_err(|e| problem(op::ATTACHMENT, &McapError::Parse(e)))?;
    let header_len = 16 + string_len(&header.name) + string_len(&header.media_type) + 8;
    if body.len() < header_len + 4 {
        return Err("attachment record ends inside a field".into());
    }
    match mcap::parse_record(op::ATTACHMENT, body) {
        Ok(Record::Attachment { header, data, .. }) => {
            exact(op::ATTACHMENT, body, header_len + data.len() + 4, None)?;
            Ok(Parsed::Attachment(Ok(AttachmentRecord {
                name: header.name,
                media_type: header.media_type,
                log_time: header.log_time,
                create_time: header.create_time,
                data: data.into_owned(),
            })))
        }
        Err(McapError::BadAttachmentCrc { .. }) => {
            // The CRC is read after `data_len` bytes of data: the record must still be exact.
            let data_len = u64::from_le_bytes(
                body[header_len - 8..header_len]
                    .try_into()
                    .unwrap_or([0xff; 8]),
            );
            if data_len.checked_add((header_len + 4) as u64) != Some(body.len() as u64) {
                return Err("attachment record: bytes after the last field".into());
            }
            Ok(Parsed::Attachment(Err(header.name)))
        }
        Err(e) => Err(problem(op::ATTACHMENT, &e)),
        Ok(_) => Err("attachment record does not parse".into()),
    }
}

/// A chunk's header fields (the `mcap` crate's [`mr::ChunkHeader`]), parsed from the first
/// bytes of its body (at most [`CHUNK_FIXED_LEN`] + [`MAX_COMPRESSION_NAME`]).
pub(crate) fn chunk_header(head: &[u8]) -> ParseResult<mr::ChunkHeader> {
    if let Some(n) = prefix_at(head, CHUNK_HEAD_LEN - 4) {
        if n as usize > MAX_COMPRESSION_NAME {
            return Err(format!(
                "chunk compression: name of {n} bytes is longer than any known"
            ));
        }
    }
    let mut c = Cursor::new(head);
    c.read_le::<mr::ChunkHeader>()
        .map_err(|e| problem(op::CHUNK, &McapError::Parse(e)))
}

/// Offset of a chunk's compressed records in its body.
pub(crate) fn chunk_data_offset(h: &mr::ChunkHeader) -> u64 {
    (CHUNK_FIXED_LEN + h.compression.len()) as u64
}

/// Decompresses `input` (a chunk's records) into `out` (cleared first); `declared` is the
/// chunk's uncompressed size: at most one byte more than it is read, and the result must have
/// exactly that size.
pub(crate) fn decompress(
    compression: &str,
    input: impl std::io::BufRead,
    input_len: u64,
    declared: u64,
    out: &mut Vec<u8>,
) -> std::result::Result<(), DamageKind> {
    out.clear();
    let limit = declared.saturating_add(1);
    let cap = declared.min(64 * 1024 * 1024) as usize;
    out.reserve(cap.min((input_len as usize).saturating_mul(8).max(4096)));
    let res = match compression {
        "" => {
            if input_len != declared {
                return Err(DamageKind::ChunkSizeMismatch {
                    declared,
                    actual: input_len,
                });
            }
            input.take(limit).read_to_end(out).map(|_| ())
        }
        "zstd" => match zstd::stream::read::Decoder::with_buffer(input) {
            Ok(d) => d.take(limit).read_to_end(out).map(|_| ()),
            Err(e) => Err(e),
        },
        "lz4" => match lz4::Decoder::new(input) {
            Ok(d) => d.take(limit).read_to_end(out).map(|_| ()),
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
    Ok(())
}

/// Decompresses as much of `input` as decodes (a chunk cut short), into `out` (cleared first),
/// reading at most `limit` bytes of output. Returns whether the decoder stopped on an error
/// (rather than at the end of its stream).
pub(crate) fn decompress_prefix(
    compression: &str,
    input: impl std::io::BufRead,
    limit: u64,
    out: &mut Vec<u8>,
) -> std::result::Result<bool, DamageKind> {
    out.clear();
    let res = match compression {
        "" => input.take(limit).read_to_end(out).map(|_| ()),
        "zstd" => match zstd::stream::read::Decoder::with_buffer(input) {
            Ok(d) => d.take(limit).read_to_end(out).map(|_| ()),
            Err(e) => Err(e),
        },
        "lz4" => match lz4::Decoder::new(input) {
            Ok(d) => d.take(limit).read_to_end(out).map(|_| ()),
            Err(e) => Err(e),
        },
        other => return Err(DamageKind::UnsupportedCompression(other.to_owned())),
    };
    Ok(res.is_err())
}

/// One record of a decompressed chunk (or of a run of top-level records): opcode, body, and the
/// offset just after it; `Err(problem)` for a record that does not fit.
#[allow(clippy::type_complexity)]
pub(crate) fn next_inner(
    records: &[u8],
    p: usize,
) -> Option<std::result::Result<(u8, &[u8], usize), (u8, String)>> {
    if p >= records.len() {
        return None;
    }
    let Some(h) = records.get(p..p + 9) else {
        return Some(Err((
            records[p],
            "record header cut at the chunk end".into(),
        )));
    };
    let opcode = h[0];
    let rlen = u64::from_le_bytes([h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]]);
    if rlen > (records.len() - p - 9) as u64 {
        return Some(Err((
            opcode,
            format!("length {rlen} runs past the chunk end"),
        )));
    }
    let end = p + 9 + rlen as usize;
    Some(Ok((opcode, &records[p + 9..end], end)))
}

/// Counts the message records of a decompressed chunk whose CRC failed, if its record
/// structure is still intact.
pub(crate) fn count_messages(records: &[u8]) -> Option<u64> {
    let mut p = 0usize;
    let mut n = 0u64;
    while let Some(r) = next_inner(records, p) {
        let (opcode, _, end) = r.ok()?;
        match opcode {
            op::MESSAGE => n += 1,
            op::SCHEMA | op::CHANNEL | 0x80..=0xff => {}
            _ => return None,
        }
        p = end;
    }
    Some(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every opcode of the MCAP specification (its "Records" section) has its name, reserved
    /// and private ranges theirs.
    #[test]
    fn every_opcode_is_named_as_the_specification_names_it() {
        let spec = [
            (0x01, "header"),
            (0x02, "footer"),
            (0x03, "schema"),
            (0x04, "channel"),
            (0x05, "message"),
            (0x06, "chunk"),
            (0x07, "message index"),
            (0x08, "chunk index"),
            (0x09, "attachment"),
            (0x0A, "attachment index"),
            (0x0B, "statistics"),
            (0x0C, "metadata"),
            (0x0D, "metadata index"),
            (0x0E, "summary offset"),
            (0x0F, "data end"),
        ];
        for (code, name) in spec {
            assert_eq!(opcode_name(code), name, "opcode {code:#04x}");
        }
        assert_eq!(opcode_name(0x00), "unknown record");
        assert_eq!(opcode_name(0x10), "unknown record");
        assert_eq!(opcode_name(0x80), "private record");
        assert_eq!(opcode_name(0xff), "private record");
    }
}
