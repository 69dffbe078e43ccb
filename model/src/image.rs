//! Memory images: what the assemblers produce and the machine loads.
//! Formats (hex text and binary) are specified in docs/isa.md §3.

/// A contiguous run of 32-bit words at a word address.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Segment {
    pub addr: u32,
    pub words: Vec<u32>,
}

/// A sparse memory image with an entry point.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct MemoryImage {
    pub entry: u32,
    pub segments: Vec<Segment>,
}

impl MemoryImage {
    /// Every (address, word) pair, in segment order.
    pub fn words(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.segments.iter().flat_map(|s| {
            s.words
                .iter()
                .enumerate()
                .map(move |(i, w)| (s.addr.wrapping_add(i as u32), *w))
        })
    }

    /// One past the highest address used (0 for an empty image).
    pub fn end(&self) -> u64 {
        self.segments
            .iter()
            .map(|s| s.addr as u64 + s.words.len() as u64)
            .max()
            .unwrap_or(0)
    }
}

/// Why an image could not be read. Hex errors give the 1-based line and column (in
/// characters), binary errors the byte offset, so a corrupt file can be inspected where it
/// breaks; [`ImageError::in_file`] formats them as `FILE:LINE:COL: …` / `FILE: byte N: …`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ImageError {
    #[error("{line}:{column}: {message}")]
    Hex {
        line: usize,
        column: usize,
        message: String,
    },
    #[error("byte {offset}: {message}")]
    Binary { offset: usize, message: String },
    /// An image built in memory (not read from a file) with overlapping segments.
    #[error("{0}")]
    Overlap(String),
    #[error("{path}: {message}")]
    Io { path: String, message: String },
}

impl ImageError {
    /// The message prefixed with `file` the way compilers do: `FILE:LINE:COL: message` for
    /// hex text, `FILE: byte N: message` for binary images.
    pub fn in_file(&self, file: &str) -> String {
        match self {
            ImageError::Hex { .. } => format!("{file}:{self}"),
            ImageError::Io { .. } => self.to_string(),
            _ => format!("{file}: {self}"),
        }
    }
}

/// The two on-disk forms of an image (docs/isa.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// `$readmemh`-compatible text: `@ADDR` lines and one 8-digit word per line.
    Hex,
    /// `MPHO`, version, entry, segments; little-endian.
    Bin,
}

impl ImageFormat {
    /// From a file name's extension: `.hex`, `.mem`, `.txt` → hex; `.bin` → binary.
    pub fn from_path(path: &std::path::Path) -> Option<ImageFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "hex" | "mem" | "txt" => Some(ImageFormat::Hex),
            "bin" => Some(ImageFormat::Bin),
            _ => None,
        }
    }

    /// A binary image starts with the magic; anything else is read as hex text.
    pub fn sniff(bytes: &[u8]) -> ImageFormat {
        if bytes.starts_with(&MemoryImage::BIN_MAGIC) {
            ImageFormat::Bin
        } else {
            ImageFormat::Hex
        }
    }
}

fn hex_err(line: usize, column: usize, message: impl Into<String>) -> ImageError {
    ImageError::Hex {
        line,
        column,
        message: message.into(),
    }
}

/// 1-based column (in characters) of `part`, a subslice of `line`.
fn column_of(line: &str, part: &str) -> usize {
    let off = (part.as_ptr() as usize).saturating_sub(line.as_ptr() as usize);
    line.get(..off).map_or(1, |p| p.chars().count() + 1)
}

/// A hex number of 1..=8 digits (`_` separators allowed, as `$readmemh` does).
fn parse_hex_u32(s: &str) -> Option<u32> {
    let digits: String = s.chars().filter(|c| *c != '_').collect();
    if digits.is_empty() || digits.len() > 8 || s.starts_with('_') {
        return None;
    }
    u32::from_str_radix(&digits, 16).ok()
}

impl MemoryImage {
    pub const BIN_MAGIC: [u8; 4] = *b"MPHO";
    pub const BIN_VERSION: u32 = 1;

    /// The word at `addr`, if some segment holds it.
    pub fn get(&self, addr: u32) -> Option<u32> {
        self.segments.iter().find_map(|s| {
            let off = addr.checked_sub(s.addr)? as usize;
            s.words.get(off).copied()
        })
    }

    /// Total number of words.
    pub fn word_count(&self) -> usize {
        self.segments.iter().map(|s| s.words.len()).sum()
    }

    /// Segments must not run past the address space or share an address: a loader would
    /// otherwise silently keep one of two words.
    pub fn check_overlaps(&self) -> Result<(), ImageError> {
        match self.find_overlap() {
            Some((_, msg)) => Err(ImageError::Overlap(msg)),
            None => Ok(()),
        }
    }

    /// The first bad segment (index into `segments`, the later one of an overlapping pair)
    /// and why, so readers can point at where it starts in the file.
    fn find_overlap(&self) -> Option<(usize, String)> {
        let mut spans: Vec<(u64, u64, usize)> = Vec::new();
        for (i, s) in self.segments.iter().enumerate() {
            let end = s.addr as u64 + s.words.len() as u64;
            if end > 1 << 32 {
                return Some((
                    i,
                    format!(
                        "segment at {:#x} ({} words) runs past address 0xffffffff",
                        s.addr,
                        s.words.len()
                    ),
                ));
            }
            if !s.words.is_empty() {
                spans.push((s.addr as u64, end, i));
            }
        }
        spans.sort();
        for w in spans.windows(2) {
            if w[0].1 > w[1].0 {
                return Some((
                    w[0].2.max(w[1].2),
                    format!(
                        "segments {:#x}..{:#x} and {:#x}..{:#x} overlap (a word defined twice)",
                        w[0].0, w[0].1, w[1].0, w[1].1
                    ),
                ));
            }
        }
        None
    }

    /// Hex text with the entry line only.
    pub fn to_hex(&self) -> String {
        self.to_hex_with_comments(&[])
    }

    /// Hex text; `comments` become `// …` lines after the entry line (the assembler records
    /// the context layout there, see [`MemoryImage::hex_comments`]).
    pub fn to_hex_with_comments(&self, comments: &[String]) -> String {
        use std::fmt::Write as _;
        let mut s = format!("// entry {:#x}\n", self.entry);
        for c in comments {
            for line in c.lines() {
                let _ = writeln!(s, "// {line}");
            }
        }
        for seg in &self.segments {
            if seg.words.is_empty() {
                continue;
            }
            let _ = writeln!(s, "@{:08x}", seg.addr);
            for w in &seg.words {
                let _ = writeln!(s, "{w:08x}");
            }
        }
        s
    }

    /// The text of every comment-only line except the entry line, in order.
    pub fn hex_comments(text: &str) -> Vec<String> {
        text.lines()
            .enumerate()
            .filter_map(|(i, l)| {
                let c = l.trim().strip_prefix("//")?.trim();
                (!(i == 0 && c.starts_with("entry"))).then(|| c.to_string())
            })
            .collect()
    }

    /// Read hex text: `@ADDR` sets the address and starts a segment, words are 1..8 hex
    /// digits separated by white space, `//` starts a comment, and the first line may be
    /// `// entry 0xADDR`.
    pub fn from_hex(text: &str) -> Result<MemoryImage, ImageError> {
        let mut img = MemoryImage::default();
        // Where each segment starts (line, column), to point at the later of two overlapping.
        let mut starts: Vec<(usize, usize)> = Vec::new();
        let mut addr: u64 = 0;
        let mut fresh = true;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let (code, comment) = match raw.find("//") {
                Some(k) => (&raw[..k], Some(raw[k + 2..].trim())),
                None => (raw, None),
            };
            if i == 0 {
                if let Some(e) = comment.and_then(|c| c.strip_prefix("entry")) {
                    let e = e.trim();
                    let v = e
                        .strip_prefix("0x")
                        .or_else(|| e.strip_prefix("0X"))
                        .and_then(parse_hex_u32)
                        .ok_or_else(|| {
                            hex_err(
                                line,
                                column_of(raw, e),
                                format!(
                                    "expected '// entry 0xADDR' (up to 8 hex digits), found '{e}'"
                                ),
                            )
                        })?;
                    img.entry = v;
                }
            }
            for tok in code.split_whitespace() {
                let col = column_of(raw, tok);
                if let Some(a) = tok.strip_prefix('@') {
                    let v = parse_hex_u32(a).ok_or_else(|| {
                        hex_err(
                            line,
                            col,
                            format!("expected '@' and a hex address of 1..8 digits, found '{tok}'"),
                        )
                    })?;
                    addr = v as u64;
                    // Every `@` starts a segment, so write → read keeps segment boundaries.
                    fresh = true;
                    continue;
                }
                let w = parse_hex_u32(tok).ok_or_else(|| {
                    hex_err(
                        line,
                        col,
                        format!("expected a hex word of 1..8 digits, found '{tok}'"),
                    )
                })?;
                if addr > u32::MAX as u64 {
                    return Err(hex_err(
                        line,
                        col,
                        format!("word '{tok}' past address 0xffffffff (the last word address)"),
                    ));
                }
                match img.segments.last_mut() {
                    Some(s) if !fresh && s.addr as u64 + s.words.len() as u64 == addr => {
                        s.words.push(w)
                    }
                    _ => {
                        img.segments.push(Segment {
                            addr: addr as u32,
                            words: vec![w],
                        });
                        starts.push((line, col));
                    }
                }
                addr += 1;
                fresh = false;
            }
        }
        if let Some((k, msg)) = img.find_overlap() {
            let (line, column) = starts.get(k).copied().unwrap_or((1, 1));
            return Err(hex_err(line, column, msg));
        }
        Ok(img)
    }

    /// The binary form: magic `MPHO`, u32 version 1, u32 entry, u32 segment count, then per
    /// segment u32 address, u32 length and the words; all little-endian.
    pub fn to_bin(&self) -> Vec<u8> {
        let segs: Vec<&Segment> = self
            .segments
            .iter()
            .filter(|s| !s.words.is_empty())
            .collect();
        let mut b = Vec::with_capacity(16 + self.word_count() * 4 + segs.len() * 8);
        b.extend_from_slice(&Self::BIN_MAGIC);
        for v in [Self::BIN_VERSION, self.entry, segs.len() as u32] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for s in segs {
            b.extend_from_slice(&s.addr.to_le_bytes());
            b.extend_from_slice(&(s.words.len() as u32).to_le_bytes());
            for w in &s.words {
                b.extend_from_slice(&w.to_le_bytes());
            }
        }
        b
    }

    pub fn from_bin(bytes: &[u8]) -> Result<MemoryImage, ImageError> {
        let err = |offset: usize, message: String| ImageError::Binary { offset, message };
        let u32_at = |off: usize, what: &str| -> Result<u32, ImageError> {
            bytes
                .get(off..off + 4)
                .and_then(|b| b.try_into().ok())
                .map(u32::from_le_bytes)
                .ok_or_else(|| {
                    err(
                        off,
                        format!(
                            "truncated: expected the {what}, the file has {} bytes",
                            bytes.len()
                        ),
                    )
                })
        };
        if bytes.len() < 4 || bytes[..4] != Self::BIN_MAGIC {
            return Err(err(
                0,
                "not a morpho binary image: expected the magic 'MPHO'".into(),
            ));
        }
        let version = u32_at(4, "version")?;
        if version != Self::BIN_VERSION {
            return Err(err(
                4,
                format!("unsupported version {version} (expected 1)"),
            ));
        }
        let entry = u32_at(8, "entry point")?;
        let count = u32_at(12, "segment count")?;
        let mut off = 16usize;
        let mut segments = Vec::new();
        let mut headers = Vec::new();
        for k in 0..count {
            headers.push(off);
            let addr = u32_at(off, &format!("address of segment {k}"))?;
            let len = u32_at(off + 4, &format!("length of segment {k}"))? as usize;
            let data = off + 8;
            let bytes_needed = len.checked_mul(4).and_then(|n| n.checked_add(data));
            let Some(end) = bytes_needed.filter(|e| *e <= bytes.len()) else {
                return Err(err(
                    data,
                    format!(
                        "truncated: segment {k} at {addr:#x} declares {len} words, the file has {} bytes",
                        bytes.len()
                    ),
                ));
            };
            let words = bytes[data..end]
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            segments.push(Segment { addr, words });
            off = end;
        }
        if off != bytes.len() {
            return Err(err(
                off,
                format!(
                    "{} trailing bytes after the last segment",
                    bytes.len() - off
                ),
            ));
        }
        let img = MemoryImage { entry, segments };
        if let Some((k, message)) = img.find_overlap() {
            let offset = headers.get(k).copied().unwrap_or(16);
            return Err(err(offset, message));
        }
        Ok(img)
    }

    /// Read either form, telling them apart by the magic.
    pub fn from_bytes(bytes: &[u8]) -> Result<MemoryImage, ImageError> {
        match ImageFormat::sniff(bytes) {
            ImageFormat::Bin => Self::from_bin(bytes),
            ImageFormat::Hex => match std::str::from_utf8(bytes) {
                Ok(t) => Self::from_hex(t),
                Err(e) => Err(ImageError::Binary {
                    offset: e.valid_up_to(),
                    message: "neither a binary image (no 'MPHO' magic) nor UTF-8 hex text".into(),
                }),
            },
        }
    }

    pub fn load(path: &std::path::Path) -> Result<MemoryImage, ImageError> {
        let bytes = std::fs::read(path).map_err(|e| ImageError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_bytes(&bytes)
    }

    pub fn encode(&self, format: ImageFormat) -> Vec<u8> {
        match format {
            ImageFormat::Hex => self.to_hex().into_bytes(),
            ImageFormat::Bin => self.to_bin(),
        }
    }

    pub fn save(&self, path: &std::path::Path, format: ImageFormat) -> Result<(), ImageError> {
        std::fs::write(path, self.encode(format)).map_err(|e| ImageError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> MemoryImage {
        MemoryImage {
            entry: 2,
            segments: vec![
                Segment {
                    addr: 0,
                    words: vec![1, 0xdeadbeef, 3],
                },
                Segment {
                    addr: 0x64,
                    words: vec![0, 0xffffffff],
                },
            ],
        }
    }

    #[test]
    fn hex_round_trip() {
        let img = sample();
        let text = img.to_hex_with_comments(&["contexts row 0x64 2".into()]);
        assert!(text.starts_with("// entry 0x2\n// contexts row 0x64 2\n@00000000\n00000001\n"));
        assert_eq!(MemoryImage::from_hex(&text), Ok(img));
        assert_eq!(
            MemoryImage::hex_comments(&text),
            vec!["contexts row 0x64 2".to_string()]
        );
    }

    #[test]
    fn bin_round_trip() {
        let img = sample();
        let b = img.to_bin();
        assert_eq!(&b[..4], b"MPHO");
        assert_eq!(MemoryImage::from_bytes(&b), Ok(img));
    }

    #[test]
    fn errors_are_values() {
        assert!(matches!(
            MemoryImage::from_hex("@0\nxyz\n"),
            Err(ImageError::Hex { line: 2, .. })
        ));
        assert!(matches!(
            MemoryImage::from_hex("@0\n1\n@0\n2\n"),
            Err(ImageError::Hex { line: 4, .. })
        ));
        let mut b = sample().to_bin();
        b.truncate(b.len() - 1);
        assert!(matches!(
            MemoryImage::from_bin(&b),
            Err(ImageError::Binary { .. })
        ));
        let mut b = sample().to_bin();
        b[20..24].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            MemoryImage::from_bin(&b),
            Err(ImageError::Binary { .. })
        ));
    }
}
