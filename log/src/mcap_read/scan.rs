//! The scan: one pass over the file, record by record, with our own top-level framing,
//! resynchronisation, CRC checks and damage report; record bodies are parsed by
//! [`super::records`] (the `mcap` crate's parsers). It keeps everything but the messages: for
//! those it keeps where they are (a [`Unit`] per chunk or run of top-level message records)
//! and, per channel, how many and over which log times, so a later pass can stream them in
//! log-time order.

use std::collections::BTreeMap;
use std::io::{self, Read, Seek};

use mcap::records::{self as mr, op};

use super::records::{
    self as rec, chunk_data_offset, chunk_header, count_messages, decompress, decompress_prefix,
    next_inner, opcode_name, Parsed, CHUNK_FIXED_LEN, MAX_COMPRESSION_NAME,
};
use super::source::{Src, READ_AHEAD};
use super::{ChannelInfo, DamageKind, DamageReport, LogIndex, Salvage, SchemaInfo, MAGIC};

/// A run of top-level message records is split into units of at most this many bytes.
const PLAIN_UNIT_BYTES: u64 = 1024 * 1024;
/// How far from the end of the file the data end record is looked for when the footer does not
/// frame the summary.
const DATA_END_SEARCH_BYTES: u64 = 64 * 1024 * 1024;
/// Chunks up to this size (compressed) are read into the window whole.
const PREFETCH_BYTES: u64 = 64 * 1024 * 1024;

/// Per channel: messages, earliest and latest log time.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChanStat {
    pub(crate) id: u16,
    pub(crate) count: u64,
    pub(crate) min_time: u64,
    pub(crate) max_time: u64,
}

/// Where a unit's records are.
#[derive(Debug, Clone)]
pub(crate) enum UnitKind {
    /// A chunk whose records were checked: `data_len` compressed bytes at `data_off`, which
    /// decompress to `uncompressed_size` bytes with CRC `crc` (0: none).
    Chunk {
        data_off: u64,
        data_len: u64,
        compression: String,
        uncompressed_size: u64,
        crc: u32,
    },
    /// A chunk cut short by the end of the file: what decodes of the bytes from `data_off` on.
    Prefix { data_off: u64, compression: String },
    /// Top-level message records in `[start, end)`.
    Plain { start: u64, end: u64 },
}

/// Messages of one chunk (or run of top-level message records), in file order.
#[derive(Debug, Clone)]
pub(crate) struct Unit {
    pub(crate) kind: UnitKind,
    /// The unit's records that were kept end here (an offset in the decompressed records; the
    /// rest, after a malformed record, was lost).
    pub(crate) records_end: u64,
    /// Message records (every channel, known or not).
    pub(crate) messages: u64,
    /// Per channel, sorted by id.
    pub(crate) channels: Vec<ChanStat>,
    /// A chunk's records as the scan decompressed and checked them, kept (up to
    /// [`SCAN_KEEP_BYTES`] for the whole file) for the first stream to read instead of
    /// decompressing the chunk a second time.
    pub(crate) records: Option<Vec<u8>>,
}

/// Decompressed chunk bytes the scan keeps for the first stream, at most, per file: a 20 s
/// trial log holds about 10 MB, and the reader of a long log stays in bounded memory
/// (`tests/large_log.rs`: under 80 MB peak on a 345 MB log).
pub(crate) const SCAN_KEEP_BYTES: usize = 16 * 1024 * 1024;

impl Unit {
    fn new(kind: UnitKind) -> Unit {
        Unit {
            kind,
            records_end: 0,
            messages: 0,
            channels: Vec::new(),
            records: None,
        }
    }

    fn add(&mut self, header: &mr::MessageHeader) {
        self.messages += 1;
        let t = header.log_time;
        match self
            .channels
            .iter_mut()
            .rev()
            .find(|c| c.id == header.channel_id)
        {
            Some(c) => {
                c.count += 1;
                c.min_time = c.min_time.min(t);
                c.max_time = c.max_time.max(t);
            }
            None => self.channels.push(ChanStat {
                id: header.channel_id,
                count: 1,
                min_time: t,
                max_time: t,
            }),
        }
    }

    fn seal(mut self) -> Unit {
        self.channels.sort_by_key(|c| c.id);
        self
    }
}

/// The outcome of the scan.
pub(crate) struct Scanned {
    pub(crate) index: LogIndex,
    pub(crate) units: Vec<Unit>,
}

enum Step {
    /// The record was consumed; continue after it.
    Next,
    /// The record is not valid here; resynchronise.
    Bad(String),
    /// Continue at this offset.
    Goto(u64),
}

/// A chunk that runs past the end of the file, to salvage when nothing follows it.
struct CutChunk {
    pos: u64,
    data_off: u64,
    compression: String,
    uncompressed_size: u64,
}

struct Scanner<'s, R> {
    src: &'s mut Src<R>,
    out: LogIndex,
    units: Vec<Unit>,
    /// The unit of top-level message records being extended, if the last record was one.
    plain: Option<Unit>,
    /// First top-level message record and how many there are.
    unchunked_first: Option<u64>,
    unchunked: u64,
    /// Whether the file has chunk structure (chunk, message index or chunk index records, even
    /// damaged ones): then top-level message records can only come from damage.
    chunked: bool,
    /// Index in `damage.items` of the last lost chunk, to add the counts of the message index
    /// records that follow it.
    lost_chunk: Option<usize>,
    cut_chunk: Option<CutChunk>,
    seen_header: bool,
    seen_data_end: bool,
    seen_footer: bool,
    seen_summary: bool,
    end_magic_ok: bool,
    /// Where the summary section starts when its schema and channel records cannot be trusted.
    untrusted_summary_from: Option<u64>,
    /// CRC of the bytes `[0, crc_upto)`.
    crc: crc32fast::Hasher,
    crc_upto: u64,
    /// Scratch: a record body, a decompressed chunk.
    body: Vec<u8>,
    chunk_buf: Vec<u8>,
    /// Bytes kept in `Unit::records` so far.
    kept_bytes: usize,
}

/// Scans the file. Fails only on I/O errors.
pub(crate) fn scan<R: Read + Seek>(src: &mut Src<R>) -> io::Result<Scanned> {
    let untrusted = untrusted_summary(src)?;
    Scanner {
        src,
        out: LogIndex::default(),
        units: Vec::new(),
        plain: None,
        unchunked_first: None,
        unchunked: 0,
        chunked: false,
        lost_chunk: None,
        cut_chunk: None,
        seen_header: false,
        seen_data_end: false,
        seen_footer: false,
        seen_summary: false,
        end_magic_ok: false,
        untrusted_summary_from: untrusted,
        crc: crc32fast::Hasher::new(),
        crc_upto: 0,
        body: Vec::new(),
        chunk_buf: Vec::new(),
        kept_bytes: 0,
    }
    .run()
}

fn u64_at(b: &[u8]) -> u64 {
    let mut a = [0u8; 8];
    a[..b.len().min(8)].copy_from_slice(&b[..b.len().min(8)]);
    u64::from_le_bytes(a)
}

/// The opcode and declared length of the record at `pos`, if 9 bytes are there.
fn record_at<R: Read + Seek>(src: &mut Src<R>, pos: u64) -> io::Result<Option<(u8, u64)>> {
    let h = src.get(pos, 9)?;
    Ok((h.len() == 9).then(|| (h[0], u64_at(&h[1..9]))))
}

/// CRC of the bytes `[start, end)`.
fn crc_of<R: Read + Seek>(src: &mut Src<R>, start: u64, end: u64) -> io::Result<u32> {
    let mut h = crc32fast::Hasher::new();
    let mut at = start;
    while at < end {
        let b = src.get(at, ((end - at) as usize).min(READ_AHEAD))?;
        if b.is_empty() {
            break;
        }
        h.update(b);
        at += b.len() as u64;
    }
    Ok(h.finalize())
}

/// Offset of the last data end record header (`0F`, length 4) within the last
/// [`DATA_END_SEARCH_BYTES`] of the file.
fn last_data_end<R: Read + Seek>(src: &mut Src<R>) -> io::Result<Option<u64>> {
    const PATTERN: [u8; 9] = [op::DATA_END, 4, 0, 0, 0, 0, 0, 0, 0];
    let len = src.len();
    let floor = len.saturating_sub(DATA_END_SEARCH_BYTES);
    let mut end = len;
    while end > floor {
        let start = end.saturating_sub(READ_AHEAD as u64).max(floor);
        // Overlap by 8 bytes so a pattern across two blocks is found.
        let b = src.get(start, (end - start + 8).min(len - start) as usize)?;
        if let Some(p) = b.windows(9).rposition(|w| w == PATTERN) {
            return Ok(Some(start + p as u64));
        }
        end = start;
    }
    Ok(None)
}

/// Where the summary section starts when its schema and channel records cannot be trusted
/// (`None`: they can, or there is no summary). The summary has no per-record CRC, only the
/// footer's CRC over the whole section, so its records are used only when that CRC holds:
/// - the summary is found right after the data section's `DataEnd` record (the footer's own
///   offset is used when it frames the summary, i.e. its records chain exactly to the footer;
///   bytes inserted or cut earlier shift the footer's offsets but not the summary's content);
/// - a file cut before its footer, or a footer whose CRC does not match, gets no trust; a
///   footer with CRC 0 (a writer that does not compute it) keeps the old behaviour.
fn untrusted_summary<R: Read + Seek>(src: &mut Src<R>) -> io::Result<Option<u64>> {
    let len = src.len();
    let after_data_end = |src: &mut Src<R>| -> io::Result<Option<u64>> {
        Ok(last_data_end(src)?.map(|p| p + 9 + 4))
    };
    let footer = match len.checked_sub(8 + 29) {
        Some(f) if src.get(f, 9)? == [op::FOOTER, 20, 0, 0, 0, 0, 0, 0, 0] => f,
        // No footer: the summary (if any of it is here) cannot be checked.
        _ => return after_data_end(src),
    };
    let stored = u64_at(src.get(footer + 25, 4)?) as u32;
    if stored == 0 {
        return Ok(None);
    }
    let chains = |src: &mut Src<R>, start: u64| -> io::Result<bool> {
        let mut at = start;
        while at + 9 <= footer {
            let l = u64_at(&src.get(at + 1, 8)?[..]);
            match at.checked_add(9).and_then(|a| a.checked_add(l)) {
                Some(next) => at = next,
                None => return Ok(false),
            }
        }
        Ok(at == footer)
    };
    let stated = u64_at(src.get(footer + 9, 8)?);
    let start = if stated > 0 && stated <= footer && chains(src, stated)? {
        Some(stated)
    } else {
        match after_data_end(src)? {
            Some(s) if s > 0 && s <= footer && chains(src, s)? => Some(s),
            _ => None,
        }
    };
    Ok(match start {
        Some(s) if crc_of(src, s, footer + 9 + 16)? == stored => None,
        Some(s) => Some(s),
        None => Some(after_data_end(src)?.unwrap_or(stated.min(footer))),
    })
}

impl<R: Read + Seek> Scanner<'_, R> {
    fn len(&self) -> u64 {
        self.src.len()
    }

    /// Feeds the data-section CRC up to `to`.
    fn crc_to(&mut self, to: u64) -> io::Result<()> {
        let to = to.min(self.len());
        while self.crc_upto < to {
            let n = ((to - self.crc_upto) as usize).min(READ_AHEAD);
            let b = self.src.get(self.crc_upto, n)?;
            if b.is_empty() {
                break;
            }
            self.crc.update(b);
            self.crc_upto += b.len() as u64;
        }
        Ok(())
    }

    fn close_plain(&mut self) {
        if let Some(u) = self.plain.take() {
            self.units.push(u.seal());
        }
    }

    fn run(mut self) -> io::Result<Scanned> {
        let len = self.len();
        let mut pos;
        if self.src.get(0, 8)? == MAGIC {
            pos = 8;
        } else {
            self.out.damage.push(0, DamageKind::BadStartMagic, None);
            // Perhaps only the magic is damaged: look for the header right after it, else
            // resynchronise from the start.
            pos = if matches!(record_at(self.src, 8)?, Some((op::HEADER, _))) {
                8
            } else {
                match self.resync(0)? {
                    Some(p) => {
                        self.out
                            .damage
                            .push(0, DamageKind::Garbage { skipped: p }, None);
                        p
                    }
                    None => len,
                }
            };
        }

        while pos < len {
            self.crc_to(pos)?;
            let left = len - pos;
            if left <= 8 && self.src.get(pos, 8)? == &MAGIC[..left as usize] {
                // The end magic (or what is left of it).
                self.end_magic_ok = left == 8;
                break;
            }
            let Some((opcode, rlen)) = record_at(self.src, pos)? else {
                // Fewer than 9 bytes that are no magic: a cut record header.
                let opcode = self.src.byte(pos)?.unwrap_or(0);
                self.close_plain();
                self.out.damage.push(
                    pos,
                    DamageKind::Truncated {
                        opcode,
                        file_end: len,
                        declared_len: 0,
                        salvaged: None,
                    },
                    None,
                );
                break;
            };
            let avail = left - 9;
            let known = (op::HEADER..=op::DATA_END).contains(&opcode) || opcode >= 0x80;
            if opcode != op::MESSAGE {
                self.close_plain();
            }
            let step = if opcode == op::CHUNK {
                self.chunked = true;
                self.chunk(pos, rlen)?
            } else if !known {
                Step::Bad(format!("unknown opcode 0x{opcode:02x}"))
            } else if rlen > avail {
                Step::Bad(format!(
                    "declared length {rlen} runs past the end of the file ({avail} bytes left)"
                ))
            } else {
                let mut body = std::mem::take(&mut self.body);
                body.clear();
                body.extend_from_slice(self.src.get(pos + 9, rlen as usize)?);
                let step = self.record(pos, opcode, &body)?;
                self.body = body;
                step
            };
            match step {
                Step::Next => pos += 9 + rlen,
                Step::Goto(next) => pos = next,
                Step::Bad(problem) => {
                    self.close_plain();
                    self.lost_chunk = None;
                    let next = self.resync(pos + 1)?;
                    let skipped = next.unwrap_or(len) - pos;
                    let cut = self.cut_chunk.take().filter(|c| c.pos == pos);
                    let kind = if !known {
                        DamageKind::Garbage { skipped }
                    } else if next.is_none() && (rlen > avail || opcode == op::CHUNK) {
                        // The file ends inside this record; what decodes of a chunk cut short
                        // is kept.
                        let salvaged = match cut {
                            Some(c) => Some(self.salvage(&c)?),
                            None => None,
                        };
                        DamageKind::Truncated {
                            opcode,
                            file_end: len,
                            declared_len: rlen,
                            salvaged,
                        }
                    } else {
                        DamageKind::BadRecord {
                            opcode,
                            problem,
                            skipped,
                        }
                    };
                    self.out.damage.push(pos, kind, None);
                    match next {
                        Some(n) => pos = n,
                        None => break,
                    }
                }
            }
        }
        self.close_plain();
        self.finish()
    }

    /// Handles one top-level record (not a chunk).
    fn record(&mut self, pos: u64, opcode: u8, body: &[u8]) -> io::Result<Step> {
        if opcode != op::MESSAGE_INDEX {
            self.lost_chunk = None;
        }
        if matches!(opcode, op::MESSAGE_INDEX | op::CHUNK_INDEX) {
            self.chunked = true;
        }
        if self.seen_data_end && opcode != op::FOOTER {
            self.seen_summary = true;
        }
        let parsed = match rec::parse(opcode, body) {
            Ok(p) => p,
            Err(e) => return Ok(Step::Bad(e)),
        };
        match parsed {
            Parsed::Header { profile, library } => {
                if !self.seen_header {
                    self.out.profile = Some(profile);
                    self.out.library = Some(library);
                }
                self.seen_header = true;
            }
            Parsed::Schema(s) => {
                if !self.untrusted_summary_from.is_some_and(|u| pos >= u) {
                    self.add_schema(pos, s);
                }
            }
            Parsed::Channel(c) => {
                if !self.untrusted_summary_from.is_some_and(|u| pos >= u) {
                    self.add_channel(pos, c);
                }
            }
            Parsed::Message { header, .. } => {
                let end = pos + 9 + body.len() as u64;
                self.unchunked_first.get_or_insert(pos);
                self.unchunked += 1;
                let extend = matches!(
                    &self.plain,
                    Some(Unit { kind: UnitKind::Plain { start, end: e }, .. })
                        if *e == pos && end - *start <= PLAIN_UNIT_BYTES
                );
                if !extend {
                    self.close_plain();
                }
                let u = self.plain.get_or_insert_with(|| {
                    Unit::new(UnitKind::Plain {
                        start: pos,
                        end: pos,
                    })
                });
                if let UnitKind::Plain { start, end: e } = &mut u.kind {
                    *e = end;
                    u.records_end = end - *start;
                }
                u.add(&header);
            }
            Parsed::MessageIndex(n) => {
                if let Some(i) = self.lost_chunk {
                    let d = &mut self.out.damage.items[i];
                    d.messages_lost = Some(d.messages_lost.unwrap_or(0) + n);
                }
            }
            Parsed::Attachment(Ok(a)) => self.out.attachments.push(a),
            Parsed::Attachment(Err(name)) => {
                self.out
                    .damage
                    .push(pos, DamageKind::AttachmentCrcMismatch { name }, None);
            }
            Parsed::Metadata(m) => self.out.metadata.push(m),
            Parsed::Statistics(s) => {
                if self.out.statistics.is_none() {
                    self.out.statistics = Some(s);
                }
            }
            Parsed::DataEnd(stored) => {
                if !self.seen_data_end && stored != 0 {
                    self.crc_to(pos)?;
                    let computed = self.crc.clone().finalize();
                    if computed != stored {
                        self.out.damage.push(
                            pos,
                            DamageKind::DataSectionCrcMismatch { stored, computed },
                            None,
                        );
                    }
                }
                self.seen_data_end = true;
            }
            Parsed::Footer(f) => {
                self.seen_footer = true;
                // CRC of the summary section through the footer's summary_offset_start.
                let end = pos + 9 + 16;
                let (start, stored) = (f.summary_start, f.summary_crc);
                if stored != 0 && start > 0 && start <= pos {
                    let computed = crc_of(self.src, start, end)?;
                    if computed != stored {
                        self.out.damage.push(
                            pos,
                            DamageKind::SummaryCrcMismatch { stored, computed },
                            None,
                        );
                    }
                }
            }
            Parsed::Index | Parsed::Private => {}
        }
        Ok(Step::Next)
    }

    fn add_schema(&mut self, pos: u64, s: SchemaInfo) {
        match self.out.schemas.get(&s.id) {
            None => {
                self.out.schemas.insert(s.id, s);
            }
            Some(old) if *old == s => {}
            Some(_) => {
                self.out.damage.push(
                    pos,
                    DamageKind::ConflictingRecord {
                        what: format!("schema {} ({})", s.id, s.name),
                    },
                    None,
                );
            }
        }
    }

    fn add_channel(&mut self, pos: u64, c: ChannelInfo) {
        match self.out.channels.get(&c.id) {
            None => {
                self.out.channels.insert(c.id, c);
            }
            Some(old) if *old == c => {}
            Some(_) => {
                self.out.damage.push(
                    pos,
                    DamageKind::ConflictingRecord {
                        what: format!("channel {} ({})", c.id, c.topic),
                    },
                    None,
                );
            }
        }
    }

    /// The chunk header at `pos` (its fields up to the compressed records), or the problem.
    fn chunk_header_at(&mut self, pos: u64) -> io::Result<Result<mr::ChunkHeader, String>> {
        let head = self
            .src
            .get(pos + 9, CHUNK_FIXED_LEN + MAX_COMPRESSION_NAME)?;
        Ok(chunk_header(head))
    }

    /// Decompresses `data_len` bytes at `data_off` as `h` says into `chunk_buf` and checks the
    /// CRC; on failure, the damage and, when countable, the number of messages lost.
    fn check_extent(
        &mut self,
        data_off: u64,
        data_len: u64,
        h: &mr::ChunkHeader,
    ) -> io::Result<Result<(), (DamageKind, Option<u64>)>> {
        let mut buf = std::mem::take(&mut self.chunk_buf);
        let r = check_chunk(
            self.src,
            data_off,
            data_len,
            &h.compression,
            h.uncompressed_size,
            h.uncompressed_crc,
            &mut buf,
        )?;
        self.chunk_buf = buf;
        Ok(r)
    }

    /// Handles a chunk record at `pos` whose record header declares `rlen` body bytes. The
    /// chunk's own fields give its extent too; when the two disagree and the content checks
    /// out with either, the chunk is kept and scanning goes on at its end.
    fn chunk(&mut self, pos: u64, rlen: u64) -> io::Result<Step> {
        let rest = self.len() - (pos + 9);
        let header = match self.chunk_header_at(pos)? {
            Ok(h) => h,
            Err(e) => return Ok(Step::Bad(e)),
        };
        let data_rel = chunk_data_offset(&header);
        let data_off = pos + 9 + data_rel;
        let own_len = data_rel.checked_add(header.compressed_size);
        let declared_ok = rlen <= rest;
        // The extent the record length gives, when it differs from the chunk's own.
        let by_rlen =
            (declared_ok && rlen >= data_rel && Some(rlen) != own_len).then(|| rlen - data_rel);
        let Some(own_len) = own_len.filter(|l| *l <= rest) else {
            // The compressed records run past the end of the file: the file was cut inside
            // this chunk (or its size field is damaged and the record length is right).
            if let Some(len) = by_rlen {
                if self.check_extent(data_off, len, &header)?.is_ok() {
                    self.note_disagreement(
                        pos,
                        format!(
                            "the chunk's compressed size {} disagrees with its record length {rlen}; chunk kept",
                            header.compressed_size
                        ),
                    );
                    self.absorb_checked(pos, data_off, len, &header);
                    return Ok(Step::Goto(pos + 9 + rlen));
                }
            }
            self.cut_chunk = Some(CutChunk {
                pos,
                data_off,
                compression: header.compression.clone(),
                uncompressed_size: header.uncompressed_size,
            });
            return Ok(Step::Bad(format!(
                "chunk records: length {} exceeds the {} bytes left in the file",
                header.compressed_size,
                rest.saturating_sub(data_rel)
            )));
        };
        if own_len <= PREFETCH_BYTES {
            // The whole record in the window: one read, and the data-section CRC finds it too.
            self.src.get(pos, (9 + own_len) as usize)?;
        }
        let content = self.check_extent(data_off, header.compressed_size, &header)?;
        if own_len != rlen {
            if content.is_ok() {
                self.note_disagreement(
                    pos,
                    format!(
                        "record length {rlen} disagrees with the chunk's own size {own_len}; chunk kept"
                    ),
                );
                self.absorb_checked(pos, data_off, header.compressed_size, &header);
                return Ok(Step::Goto(pos + 9 + own_len));
            }
            if let Some(len) = by_rlen {
                if self.check_extent(data_off, len, &header)?.is_ok() {
                    self.note_disagreement(
                        pos,
                        format!(
                            "the chunk's compressed size {} disagrees with its record length {rlen}; chunk kept",
                            header.compressed_size
                        ),
                    );
                    self.absorb_checked(pos, data_off, len, &header);
                    return Ok(Step::Goto(pos + 9 + rlen));
                }
            }
            return Ok(Step::Bad(if !declared_ok {
                format!("declared length {rlen} runs past the end of the file ({rest} bytes left)")
            } else {
                format!("record length {rlen} disagrees with the chunk's own size {own_len}")
            }));
        }
        match content {
            Ok(()) => self.absorb_checked(pos, data_off, header.compressed_size, &header),
            Err((kind, lost)) => {
                let i = self.out.damage.push(pos, kind, lost);
                // The message index records after the chunk count its messages; use them when
                // the chunk's own records could not be counted.
                self.lost_chunk = if lost.is_none() { Some(i) } else { None };
            }
        }
        Ok(Step::Next)
    }

    fn note_disagreement(&mut self, pos: u64, problem: String) {
        self.out.damage.push(
            pos,
            DamageKind::BadRecord {
                opcode: op::CHUNK,
                problem,
                skipped: 0,
            },
            None,
        );
    }

    /// Adds the records of a checked chunk (decompressed in `chunk_buf`).
    fn absorb_checked(&mut self, pos: u64, data_off: u64, data_len: u64, h: &mr::ChunkHeader) {
        let unit = Unit::new(UnitKind::Chunk {
            data_off,
            data_len,
            compression: h.compression.clone(),
            uncompressed_size: h.uncompressed_size,
            crc: h.uncompressed_crc,
        });
        let buf = std::mem::take(&mut self.chunk_buf);
        let (mut unit, failure) = self.absorb(pos, unit, &buf, buf.len());
        self.chunk_buf = buf;
        match failure {
            Some(kind) => {
                self.out.damage.push(pos, kind, None);
            }
            None => self.out.chunks_ok += 1,
        }
        if unit.messages > 0 {
            if self.kept_bytes + self.chunk_buf.len() <= SCAN_KEEP_BYTES {
                self.kept_bytes += self.chunk_buf.len();
                unit.records = Some(std::mem::take(&mut self.chunk_buf));
            }
            self.units.push(unit.seal());
        }
    }

    /// Walks the first `limit` bytes of the records of a chunk, adding its schemas and channels
    /// and counting its messages into `unit`; returns the problem of the first record that is
    /// not valid (its records from there on are not kept). A record cut by `limit` is the end.
    fn absorb(
        &mut self,
        pos: u64,
        mut unit: Unit,
        records: &[u8],
        limit: usize,
    ) -> (Unit, Option<DamageKind>) {
        let records = &records[..limit];
        let mut p = 0usize;
        let mut failure = None;
        while let Some(r) = next_inner(records, p) {
            let inner_offset = p as u64;
            let bad = |opcode: u8, problem: String| DamageKind::BadRecordInChunk {
                inner_offset,
                opcode,
                problem,
            };
            let (opcode, body, end) = match r {
                Ok(x) => x,
                Err((opcode, problem)) => {
                    failure = Some(bad(opcode, problem));
                    break;
                }
            };
            let r = match opcode {
                op::SCHEMA | op::CHANNEL | op::MESSAGE => match rec::parse(opcode, body) {
                    Ok(Parsed::Schema(s)) => {
                        self.add_schema(pos, s);
                        Ok(())
                    }
                    Ok(Parsed::Channel(c)) => {
                        self.add_channel(pos, c);
                        Ok(())
                    }
                    Ok(Parsed::Message { header, .. }) => {
                        unit.add(&header);
                        Ok(())
                    }
                    Ok(_) => Ok(()),
                    Err(e) => Err(e),
                },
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
            p = end;
        }
        unit.records_end = p as u64;
        (unit, failure)
    }

    /// What decodes of a chunk cut short: every complete record of the longest prefix the
    /// decompressor gives (a chunk's records are in write order, so a recorder killed while
    /// writing a chunk loses only the records it had not yet handed to the compressor, or that
    /// the compressor had not yet written out).
    fn salvage(&mut self, c: &CutChunk) -> io::Result<Salvage> {
        let limit = if c.uncompressed_size == u64::MAX {
            u64::MAX
        } else {
            c.uncompressed_size
        };
        let mut buf = std::mem::take(&mut self.chunk_buf);
        let len = self.len();
        let decoded = decompress_prefix(
            &c.compression,
            self.src.range(c.data_off, len),
            limit,
            &mut buf,
        )
        .is_ok();
        let mut out = Salvage {
            messages: 0,
            decoded_bytes: buf.len() as u64,
        };
        if decoded {
            // Complete records only: stop at the first record the prefix cuts.
            let mut end = 0usize;
            while let Some(Ok((_, _, e))) = next_inner(&buf, end) {
                end = e;
            }
            let unit = Unit::new(UnitKind::Prefix {
                data_off: c.data_off,
                compression: c.compression.clone(),
            });
            let (unit, _) = self.absorb(c.pos, unit, &buf, end);
            out.messages = unit.messages;
            if unit.messages > 0 {
                self.units.push(unit.seal());
            }
        }
        self.chunk_buf = buf;
        Ok(out)
    }

    /// The next offset after `from` where a plausible top-level record starts: a record type
    /// that cannot appear inside a chunk (so an uncompressed chunk's inner records are never
    /// mistaken for top-level ones), whose body parses exactly (a chunk must also decompress and
    /// match its CRC), and which is followed by the end of the file, the end magic, or another
    /// record header with a known opcode.
    fn resync(&mut self, from: u64) -> io::Result<Option<u64>> {
        let len = self.len();
        let mut q = from;
        while q + 9 <= len {
            if let Some((opcode, rlen)) = record_at(self.src, q)? {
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
                ) && rlen <= len - q - 9
                    && self.plausible(q, opcode, rlen)?
                {
                    return Ok(Some(q));
                }
            }
            q += 1;
        }
        Ok(None)
    }

    fn plausible(&mut self, q: u64, opcode: u8, rlen: u64) -> io::Result<bool> {
        let next = q + 9 + rlen;
        let len = self.len();
        let next_opcode = self.src.byte(next)?;
        let ok = match opcode {
            op::CHUNK => match self.chunk_header_at(q)? {
                Ok(h) => {
                    let data_rel = chunk_data_offset(&h);
                    data_rel.checked_add(h.compressed_size) == Some(rlen)
                        && match self.check_extent(q + 9 + data_rel, h.compressed_size, &h)? {
                            Ok(()) => {
                                h.uncompressed_crc != 0 || count_messages(&self.chunk_buf).is_some()
                            }
                            Err(_) => false,
                        }
                }
                Err(_) => false,
            },
            _ => {
                let body = self.src.get(q + 9, rlen as usize)?;
                match opcode {
                    op::MESSAGE_INDEX => {
                        body.len() >= 6 + 16
                            && 6 + u64_at(&body[2..6]) as usize == body.len()
                            && matches!(rec::parse(opcode, body), Ok(Parsed::MessageIndex(_)))
                            && self
                                .out
                                .channels
                                .contains_key(&u16::from_le_bytes([body[0], body[1]]))
                    }
                    op::ATTACHMENT => {
                        body.len() >= 4
                            && body[body.len() - 4..] != [0, 0, 0, 0]
                            && matches!(rec::parse(opcode, body), Ok(Parsed::Attachment(Ok(_))))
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
                    op::FOOTER => {
                        body.len() == 20 && len - next == 8 && self.src.get(next, 8)? == MAGIC
                    }
                    _ => rec::parse(opcode, body).is_ok(),
                }
            }
        };
        if !ok {
            return Ok(false);
        }
        if next == len {
            return Ok(true);
        }
        if len - next <= 8 && self.src.get(next, 8)? == &MAGIC[..(len - next) as usize] {
            return Ok(true);
        }
        Ok(match next_opcode {
            Some(nop) => (op::HEADER..=op::DATA_END).contains(&nop),
            None => true,
        })
    }

    fn finish(mut self) -> io::Result<Scanned> {
        let len = self.len();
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
            if let Some(first) = self.unchunked_first {
                self.out.damage.push(
                    first,
                    DamageKind::UnchunkedMessagesIgnored {
                        count: self.unchunked,
                    },
                    None,
                );
            }
            self.units
                .retain(|u| !matches!(u.kind, UnitKind::Plain { .. }));
        }
        // Messages on unknown channels are dropped.
        let mut unknown: BTreeMap<u16, u64> = BTreeMap::new();
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let (mut start, mut end): (Option<u64>, Option<u64>) = (None, None);
        for u in &self.units {
            for c in &u.channels {
                if self.out.channels.contains_key(&c.id) {
                    *counts.entry(c.id).or_insert(0) += c.count;
                    start = Some(start.map_or(c.min_time, |s| s.min(c.min_time)));
                    end = Some(end.map_or(c.max_time, |e| e.max(c.max_time)));
                } else {
                    *unknown.entry(c.id).or_insert(0) += c.count;
                }
            }
        }
        for (channel_id, n) in unknown {
            self.out
                .damage
                .push(len, DamageKind::UnknownChannel { channel_id }, Some(n));
        }
        let recovered: u64 = counts.values().sum();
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
        self.out.message_count = recovered;
        self.out.channel_message_counts = counts;
        self.out.message_start_time = start;
        self.out.message_end_time = end;
        Ok(Scanned {
            index: self.out,
            units: self.units,
        })
    }
}

/// Decompresses a chunk's `data_len` bytes at `data_off` into `out` and checks its CRC; on
/// failure, the damage and, when countable, the number of messages lost.
pub(crate) fn check_chunk<R: Read + Seek>(
    src: &mut Src<R>,
    data_off: u64,
    data_len: u64,
    compression: &str,
    uncompressed_size: u64,
    crc: u32,
    out: &mut Vec<u8>,
) -> io::Result<Result<(), (DamageKind, Option<u64>)>> {
    let end = data_off.saturating_add(data_len);
    // The whole compressed chunk in the window at once (one read; the scan's CRC of the data
    // section then finds it there too), unless it is huge.
    if data_len <= PREFETCH_BYTES {
        let input = src.get(data_off, data_len as usize)?;
        // zstd straight from the window into `out` (no stream buffer between them) when the
        // chunk decodes to exactly its declared size; anything else takes the streaming path
        // below, which reports what is wrong.
        if compression == "zstd"
            && input.len() as u64 == data_len
            && uncompressed_size <= BULK_ZSTD_MAX_BYTES
        {
            out.clear();
            out.reserve(uncompressed_size as usize);
            if let Ok(n) = zstd::bulk::decompress_to_buffer(input, &mut *out) {
                if n as u64 == uncompressed_size {
                    return Ok(check_crc(out, crc));
                }
            }
        }
    }
    if let Err(k) = decompress(
        compression,
        src.range(data_off, end),
        data_len,
        uncompressed_size,
        out,
    ) {
        return Ok(Err((k, None)));
    }
    Ok(check_crc(out, crc))
}

/// Largest declared chunk size decompressed in one call (a larger one streams).
const BULK_ZSTD_MAX_BYTES: u64 = 64 * 1024 * 1024;

/// A decompressed chunk's records against its `uncompressed_crc` (0: not stored).
fn check_crc(out: &[u8], crc: u32) -> Result<(), (DamageKind, Option<u64>)> {
    if crc != 0 {
        let computed = crc32fast::hash(out);
        if computed != crc {
            return Err((
                DamageKind::ChunkCrcMismatch {
                    stored: crc,
                    computed,
                },
                count_messages(out),
            ));
        }
    }
    Ok(())
}

impl DamageReport {
    pub(crate) fn push(
        &mut self,
        offset: u64,
        kind: DamageKind,
        messages_lost: Option<u64>,
    ) -> usize {
        self.items.push(super::Damage {
            offset,
            kind,
            messages_lost,
        });
        self.items.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    /// `check_chunk` on `data` (the whole "file") declared to decompress to `declared` bytes.
    fn check(data: &[u8], compression: &str, declared: u64, crc: u32) -> (Vec<u8>, String) {
        let mut src = Src::new(Cursor::new(data.to_vec())).unwrap();
        let mut out = Vec::new();
        let r = check_chunk(
            &mut src,
            0,
            data.len() as u64,
            compression,
            declared,
            crc,
            &mut out,
        )
        .unwrap();
        (out, format!("{r:?}"))
    }

    /// The one-call zstd path and the streaming path agree on every outcome: the records, a
    /// CRC mismatch, a size that is not the declared one (either way), and a corrupt frame.
    #[test]
    fn zstd_in_one_call_reports_what_the_stream_reports() {
        let records: Vec<u8> = (0..20_000u32)
            .flat_map(|i| (i * 7919).to_le_bytes())
            .collect();
        let z = zstd::bulk::compress(&records, 3).unwrap();
        let crc = crc32fast::hash(&records);
        let n = records.len() as u64;
        let (out, r) = check(&z, "zstd", n, crc);
        assert_eq!(r, "Ok(())");
        assert_eq!(out, records);
        let (_, r) = check(&z, "zstd", n, crc ^ 1);
        assert!(r.contains("ChunkCrcMismatch"), "{r}");
        for declared in [n - 1, n + 1, n / 2, 2 * n] {
            let (_, r) = check(&z, "zstd", declared, crc);
            let actual = if declared < n { declared + 1 } else { n };
            assert_eq!(
                r,
                format!(
                    "Err((ChunkSizeMismatch {{ declared: {declared}, actual: {actual} }}, None))"
                ),
                "declared {declared}"
            );
        }
        let mut bad = z.clone();
        let mid = bad.len() / 2;
        bad[mid..mid + 16].fill(0xff);
        let (_, r) = check(&bad, "zstd", n, crc);
        assert!(
            r.contains("ChunkDecompression") || r.contains("ChunkCrcMismatch"),
            "{r}"
        );
        // The same damage through the streaming path alone (`decompress`) gives the same kind.
        let mut streamed = Vec::new();
        let direct = decompress("zstd", &bad[..], bad.len() as u64, n, &mut streamed);
        let kind = if r.contains("ChunkDecompression") {
            "ChunkDecompression"
        } else {
            "Ok"
        };
        assert!(format!("{direct:?}").starts_with(kind), "{direct:?} vs {r}");
    }
}
