//! Byte access to the file being read: a window over any `Read + Seek`, so the reader holds a
//! bounded part of the file (the window, and one chunk's bytes at a time) whatever its size.

use std::io::{self, BufRead, Read, Seek, SeekFrom};

/// Bytes read ahead of a request (sequential scanning reads the file in pieces of this size).
pub(crate) const READ_AHEAD: usize = 256 * 1024;

/// A window over `inner`, whose length is fixed when it is opened.
pub(crate) struct Src<R> {
    inner: R,
    len: u64,
    /// File offset of `buf[0]`.
    start: u64,
    buf: Vec<u8>,
    /// Where `inner`'s cursor is (`None`: unknown).
    cursor: Option<u64>,
}

impl<R: Read + Seek> Src<R> {
    pub(crate) fn new(mut inner: R) -> io::Result<Self> {
        let len = inner.seek(SeekFrom::End(0))?;
        Ok(Src {
            inner,
            len,
            start: 0,
            buf: Vec::new(),
            cursor: Some(len),
        })
    }

    /// Length of the file.
    pub(crate) fn len(&self) -> u64 {
        self.len
    }

    /// The `n` bytes at `off`, or fewer when the file ends first (none at or past its end).
    pub(crate) fn get(&mut self, off: u64, n: usize) -> io::Result<&[u8]> {
        if off >= self.len {
            return Ok(&[]);
        }
        let n = (n as u64).min(self.len - off) as usize;
        let end = off + n as u64;
        let have_end = self.start + self.buf.len() as u64;
        if off < self.start || end > have_end {
            self.fill(off, n)?;
        }
        let at = (off - self.start) as usize;
        Ok(&self.buf[at..at + n])
    }

    /// One byte at `off`, if the file has it.
    pub(crate) fn byte(&mut self, off: u64) -> io::Result<Option<u8>> {
        Ok(self.get(off, 1)?.first().copied())
    }

    /// Makes the window start at `off` and hold at least `n` bytes (`off + n <= len`), keeping
    /// what it already holds of that range.
    fn fill(&mut self, off: u64, n: usize) -> io::Result<()> {
        let want = n.max(READ_AHEAD).min((self.len - off) as usize);
        let have_end = self.start + self.buf.len() as u64;
        let keep = if off >= self.start && off < have_end {
            let from = (off - self.start) as usize;
            self.buf.copy_within(from.., 0);
            self.buf.len() - from
        } else {
            0
        };
        self.buf.truncate(keep);
        // A window that grew for one large request shrinks back when it is refilled.
        if self.buf.capacity() > 4 * READ_AHEAD && want <= READ_AHEAD {
            self.buf.shrink_to(READ_AHEAD);
        }
        self.start = off;
        let read_from = off + keep as u64;
        if self.cursor != Some(read_from) {
            self.inner.seek(SeekFrom::Start(read_from))?;
        }
        self.cursor = None;
        let missing = want - keep;
        self.buf.resize(want, 0);
        self.inner.read_exact(&mut self.buf[keep..keep + missing])?;
        self.cursor = Some(read_from + missing as u64);
        Ok(())
    }

    /// A reader of the bytes `[start, end)` (clamped to the file).
    pub(crate) fn range(&mut self, start: u64, end: u64) -> RangeReader<'_, R> {
        let end = end.min(self.len);
        RangeReader {
            src: self,
            pos: start.min(end),
            end,
        }
    }
}

/// `Read` / `BufRead` over a byte range of a [`Src`], served from its window.
pub(crate) struct RangeReader<'s, R> {
    src: &'s mut Src<R>,
    pos: u64,
    end: u64,
}

impl<R: Read + Seek> Read for RangeReader<'_, R> {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        let n = {
            let b = self.fill_buf()?;
            let n = b.len().min(out.len());
            out[..n].copy_from_slice(&b[..n]);
            n
        };
        self.consume(n);
        Ok(n)
    }
}

impl<R: Read + Seek> BufRead for RangeReader<'_, R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        let n = ((self.end - self.pos) as usize).min(READ_AHEAD);
        self.src.get(self.pos, n)
    }
    fn consume(&mut self, amt: usize) {
        self.pos = (self.pos + amt as u64).min(self.end);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn window_serves_any_range() {
        let data: Vec<u8> = (0..2_000_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let mut s = Src::new(Cursor::new(&data[..])).unwrap();
        assert_eq!(s.len(), data.len() as u64);
        for (off, n) in [
            (0u64, 9usize),
            (5, 100),
            (300_000, 600_000),
            (100, 10),
            (1_999_990, 50),
            (2_000_000, 4),
        ] {
            let got = s.get(off, n).unwrap().to_vec();
            let lo = (off as usize).min(data.len());
            let hi = (lo + n).min(data.len());
            assert_eq!(got, &data[lo..hi], "{off} {n}");
        }
        let mut all = Vec::new();
        s.range(10, 1_500_000).read_to_end(&mut all).unwrap();
        assert_eq!(all, &data[10..1_500_000]);
    }
}
