//! Bounded-memory buffered input with position tracking.
//!
//! Both readers (PLY and `.tri`) stream through this type: it owns a fixed
//! 64 KiB buffer, knows the absolute byte offset and the current line/column
//! of every byte, and offers the three access patterns the formats need —
//! header lines, whitespace separated tokens on one line, and fixed-size
//! binary values. No method allocates more than a caller-given maximum, so a
//! forged file cannot make the reader grow without bound.

use crate::error::{ErrorKind, Location, SceneError};
use std::io::{self, Read, Seek, SeekFrom};
use std::sync::Arc;

const BUF_SIZE: usize = 64 * 1024;

/// Where a token or value started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Pos {
    pub offset: u64,
    pub line: u64,
    pub column: u64,
}

impl Pos {
    pub fn line_loc(self) -> Location {
        Location::Line {
            line: self.line,
            column: self.column,
        }
    }
    pub fn byte_loc(self) -> Location {
        Location::Byte {
            offset: self.offset,
        }
    }
}

/// A saved position, to return to with [`Input::restore`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mark {
    offset: u64,
    line: u64,
    line_start: u64,
}

pub(crate) struct Input<R> {
    inner: R,
    buf: Box<[u8]>,
    pos: usize,
    end: usize,
    /// File offset of `buf[0]`.
    base: u64,
    eof: bool,
    /// 1-based line of the next byte.
    line: u64,
    /// Offset of the first byte of the current line.
    line_start: u64,
    pub name: Arc<str>,
}

#[inline]
pub(crate) fn is_inline_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

impl<R: Read> Input<R> {
    pub fn new(inner: R, name: Arc<str>) -> Self {
        Input {
            inner,
            buf: vec![0u8; BUF_SIZE].into_boxed_slice(),
            pos: 0,
            end: 0,
            base: 0,
            eof: false,
            line: 1,
            line_start: 0,
            name,
        }
    }

    #[inline]
    pub fn offset(&self) -> u64 {
        self.base + self.pos as u64
    }

    #[inline]
    pub fn here(&self) -> Pos {
        let offset = self.offset();
        Pos {
            offset,
            line: self.line,
            column: offset - self.line_start + 1,
        }
    }

    pub fn err(&self, loc: Location, kind: ErrorKind) -> SceneError {
        SceneError::new(self.name.clone(), loc, kind)
    }

    /// Makes at least one byte available; `Ok(false)` at end of input.
    #[inline]
    fn fill(&mut self) -> Result<bool, SceneError> {
        if self.pos < self.end {
            return Ok(true);
        }
        if self.eof {
            return Ok(false);
        }
        self.base += self.end as u64;
        self.pos = 0;
        self.end = 0;
        loop {
            match self.inner.read(&mut self.buf) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(false);
                }
                Ok(n) => {
                    self.end = n.min(self.buf.len());
                    return Ok(true);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    let loc = Location::Byte {
                        offset: self.offset(),
                    };
                    return Err(self.err(loc, ErrorKind::Io(e)));
                }
            }
        }
    }

    /// The next byte without consuming it.
    #[inline]
    pub fn peek(&mut self) -> Result<Option<u8>, SceneError> {
        if self.fill()? {
            Ok(Some(self.buf[self.pos]))
        } else {
            Ok(None)
        }
    }

    /// Consumes the byte last returned by [`peek`](Self::peek).
    #[inline]
    fn bump(&mut self) {
        if self.pos < self.end {
            if self.buf[self.pos] == b'\n' {
                self.line += 1;
                self.line_start = self.offset() + 1;
            }
            self.pos += 1;
        }
    }

    /// Whether the input is exhausted.
    pub fn at_eof(&mut self) -> Result<bool, SceneError> {
        Ok(self.peek()?.is_none())
    }

    /// Reads one line (without `\n` and a trailing `\r`) into `out`.
    /// Returns `Ok(false)` if the input ended before any byte; a line longer
    /// than `max` bytes is an error.
    pub fn read_line(&mut self, out: &mut Vec<u8>, max: usize) -> Result<bool, SceneError> {
        out.clear();
        let start = self.here();
        let mut any = false;
        while let Some(b) = self.peek()? {
            any = true;
            self.bump();
            if b == b'\n' {
                break;
            }
            if out.len() >= max {
                return Err(self.err(
                    start.line_loc(),
                    ErrorKind::BadHeader(format!("line longer than {max} bytes")),
                ));
            }
            out.push(b);
        }
        if out.last() == Some(&b'\r') {
            out.pop();
        }
        Ok(any)
    }

    /// Skips all whitespace including newlines.
    pub fn skip_blank(&mut self) -> Result<(), SceneError> {
        while let Some(b) = self.peek()? {
            if is_inline_space(b) || b == b'\n' {
                self.bump();
            } else {
                break;
            }
        }
        Ok(())
    }

    /// Skips spaces and tabs (not newlines); returns the next byte, if any.
    pub fn skip_inline_space(&mut self) -> Result<Option<u8>, SceneError> {
        while let Some(b) = self.peek()? {
            if is_inline_space(b) {
                self.bump();
            } else {
                return Ok(Some(b));
            }
        }
        Ok(None)
    }

    /// Reads a run of non-whitespace bytes into `out` (at most `max`; longer
    /// tokens are an error). The caller has skipped leading space.
    pub fn read_token(&mut self, out: &mut Vec<u8>, max: usize) -> Result<Pos, SceneError> {
        out.clear();
        let start = self.here();
        while let Some(b) = self.peek()? {
            if is_inline_space(b) || b == b'\n' {
                break;
            }
            if out.len() >= max {
                return Err(self.err(
                    start.line_loc(),
                    ErrorKind::Syntax(format!("token longer than {max} bytes")),
                ));
            }
            out.push(b);
            self.bump();
        }
        Ok(start)
    }

    /// Reads exactly `N` bytes; `Ok(None)` if the input ends first.
    #[inline]
    pub fn read_array<const N: usize>(&mut self) -> Result<Option<[u8; N]>, SceneError> {
        let mut out = [0u8; N];
        if self.end - self.pos >= N {
            out.copy_from_slice(&self.buf[self.pos..self.pos + N]);
            self.pos += N;
            return Ok(Some(out));
        }
        for slot in out.iter_mut() {
            if !self.fill()? {
                return Ok(None);
            }
            *slot = self.buf[self.pos];
            self.pos += 1;
        }
        Ok(Some(out))
    }

    /// Consumes the rest of the input, returning whether every remaining byte
    /// satisfies `ok`, and the offset of the first byte that does not.
    pub fn rest_all(&mut self, ok: impl Fn(u8) -> bool) -> Result<Option<Pos>, SceneError> {
        while let Some(b) = self.peek()? {
            if !ok(b) {
                return Ok(Some(self.here()));
            }
            self.bump();
        }
        Ok(None)
    }

    pub fn mark(&self) -> Mark {
        Mark {
            offset: self.offset(),
            line: self.line,
            line_start: self.line_start,
        }
    }
}

impl<R: Read + Seek> Input<R> {
    /// Returns to a position saved with [`mark`](Self::mark).
    pub fn restore(&mut self, m: Mark) -> Result<(), SceneError> {
        if m.offset >= self.base && m.offset <= self.base + self.end as u64 {
            // Still buffered: no system call needed.
            self.pos = (m.offset - self.base) as usize;
        } else {
            self.inner.seek(SeekFrom::Start(m.offset)).map_err(|e| {
                SceneError::new(
                    self.name.clone(),
                    Location::Byte { offset: m.offset },
                    ErrorKind::Io(e),
                )
            })?;
            self.base = m.offset;
            self.pos = 0;
            self.end = 0;
            self.eof = false;
        }
        self.line = m.line;
        self.line_start = m.line_start;
        Ok(())
    }
}
