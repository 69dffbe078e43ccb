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
