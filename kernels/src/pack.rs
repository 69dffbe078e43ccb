//! Pieces → batches of 64 cells → external-memory words (docs/kernels.md §3, §6).
//!
//! - **Strategy 2** (one whole triangle per cell, 64 in flight): cell k of a group of 64
//!   renders triangle k; the group runs as two batches, first halves then second halves,
//!   so a cell keeps its triangle for both.
//! - **Strategy 1** (half a triangle per cell, 32 in flight): triangle k of a group of 32
//!   takes the pair of cells (row k/4, columns 2(k%4) and 2(k%4)+1); the even column
//!   renders the first half, the odd column the second, in the same batch, and the pair
//!   sends its two pixels in the same Z-buffer slot (positions 2p, 2p+1: ports 0 and 1).
//!
//! A half cut into several pieces (large or steep triangles, see [`crate::setup`]) takes
//! several cells (S2) or pairs (S1).

use crate::gen::{BATCH_WORDS, HEADER_WORDS};
use crate::setup::{slot, Half, Piece};

/// The two strategies of the source (SOURCE.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Strategy {
    /// Half a triangle per cell, 32 triangles in flight.
    #[serde(rename = "1")]
    S1,
    /// One whole triangle per cell, 64 triangles in flight.
    #[serde(rename = "2")]
    S2,
}

impl Strategy {
    pub fn number(self) -> u32 {
        match self {
            Strategy::S1 => 1,
            Strategy::S2 => 2,
        }
    }
}

/// 64 cells' pieces, indexed `8·row + col`.
pub type Batch = [Piece; 64];

/// Builds batches as triangles arrive.
pub struct Packer {
    strategy: Strategy,
    /// S2: the open group's first- and second-half batches and the next free cell.
    /// S1: the open batch and the next free pair.
    first: Box<Batch>,
    second: Box<Batch>,
    next: usize,
    pub batches: Vec<Box<Batch>>,
    pub pieces: u64,
}

impl Packer {
    pub fn new(strategy: Strategy) -> Self {
        Packer {
            strategy,
            first: Box::new([Piece::idle(); 64]),
            second: Box::new([Piece::idle(); 64]),
            next: 0,
            batches: Vec::new(),
            pieces: 0,
        }
    }

    fn capacity(&self) -> usize {
        match self.strategy {
            Strategy::S2 => 64,
            Strategy::S1 => 32,
        }
    }

    fn flush(&mut self) {
        if self.next == 0 {
            return;
        }
        let first = std::mem::replace(&mut self.first, Box::new([Piece::idle(); 64]));
        let second = std::mem::replace(&mut self.second, Box::new([Piece::idle(); 64]));
        self.batches.push(first);
        if self.strategy == Strategy::S2 {
            self.batches.push(second);
        }
        self.next = 0;
    }

    /// Add one triangle's pieces.
    pub fn add(&mut self, pieces: &[(Half, Piece)]) {
        let firsts: Vec<Piece> = pieces
            .iter()
            .filter(|p| p.0 == Half::First)
            .map(|p| p.1)
            .collect();
        let seconds: Vec<Piece> = pieces
            .iter()
            .filter(|p| p.0 == Half::Second)
            .map(|p| p.1)
            .collect();
        let n = firsts.len().max(seconds.len());
        self.pieces += pieces.len() as u64;
        for k in 0..n {
            if self.next == self.capacity() {
                self.flush();
            }
            let (a, b) = (firsts.get(k).copied(), seconds.get(k).copied());
            match self.strategy {
                Strategy::S2 => {
                    let cell = self.next;
                    if let Some(a) = a {
                        self.first[cell] = a;
                    }
                    if let Some(b) = b {
                        self.second[cell] = b;
                    }
                }
                Strategy::S1 => {
                    let (row, pair) = (self.next / 4, self.next % 4);
                    if let Some(a) = a {
                        self.first[8 * row + 2 * pair] = a;
                    }
                    if let Some(b) = b {
                        self.first[8 * row + 2 * pair + 1] = b;
                    }
                }
            }
            self.next += 1;
        }
    }

    pub fn finish(mut self) -> (Vec<Box<Batch>>, u64) {
        self.flush();
        (self.batches, self.pieces)
    }
}

/// A batch's two FB banks as memory words: entry `64·slot + 8·col + row` of bank b is
/// half `e % 2` (low first) of word `b·512 + e / 2`.
pub fn batch_words(b: &Batch, out: &mut Vec<u32>) {
    let start = out.len();
    out.resize(start + BATCH_WORDS as usize, 0);
    let words = &mut out[start..];
    for (cell, p) in b.iter().enumerate() {
        let (row, col) = (cell / 8, cell % 8);
        let mut slots = p.slots();
        // D_l, D_r are not sent: the cells derive them from their sort (docs/kernels.md §3.1).
        slots[slot::RRL_DL][1] = 0;
        slots[slot::KL_DR][1] = 0;
        for (k, pair) in slots.iter().enumerate() {
            let e = 64 * k + 8 * col + row;
            for bank in 0..2 {
                let w = &mut words[bank * 512 + e / 2];
                let v = pair[bank] as u16 as u32;
                if e % 2 == 0 {
                    *w = (*w & 0xffff_0000) | v;
                } else {
                    *w = (*w & 0xffff) | v << 16;
                }
            }
        }
    }
    // The in-cell sort's input (docs/kernels.md §3.1): bank 0 entries 1024 + 64·k + 8·row
    // + col (row-major, for row-line broadcasts), k = 0..2 the vertex y in input order,
    // k = 3 the flags, after the two banks.
    for (cell, p) in b.iter().enumerate() {
        let vals = [p.vy[0], p.vy[1], p.vy[2], p.vflags];
        for (k, v) in vals.iter().enumerate() {
            let e = 64 * k + cell;
            let w = &mut words[1024 + e / 2];
            let v = *v as u16 as u32;
            if e % 2 == 0 {
                *w = (*w & 0xffff_0000) | v;
            } else {
                *w = (*w & 0xffff) | v << 16;
            }
        }
    }
    debug_assert_eq!(slot::COUNT * 64, 1024);
}

/// Header + batches, to be placed at the kernel's data base.
pub fn data_words(batches: &[Box<Batch>], clear_word: u32) -> Vec<u32> {
    let mut v = Vec::with_capacity(HEADER_WORDS as usize + batches.len() * BATCH_WORDS as usize);
    v.extend_from_slice(&[batches.len() as u32, clear_word, 0, 0]);
    for b in batches {
        batch_words(b, &mut v);
    }
    v
}
