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
use crate::piece::{slot, Half, Piece};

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
///
/// The two sides (S2: the first-half and the second-half batch of a group; S1: the even
/// and the odd columns of a batch) fill independently, each with its own cursor. A
/// triangle of one piece per half keeps the source's layout (both cursors advance
/// together: cell k renders triangle k, or pair k its two halves); a lone piece (a tile
/// of a cut triangle, or a triangle with an empty half) takes the emptier side, so no
/// cell is left idle. Nothing carries
/// over from a cell's first-half piece to its second-half piece: every piece is complete
/// in its own FB record (docs/kernels.md §3), so the pairing is only a layout.
pub struct Packer {
    strategy: Strategy,
    /// S2: the open first- and second-half batches. S1: the open batch (`first`).
    first: Box<Batch>,
    second: Box<Batch>,
    /// Next free place for a first-half / second-half piece (cell in S2, pair in S1).
    next: [usize; 2],
    pub batches: Vec<Box<Batch>>,
    pub pieces: u64,
}

impl Packer {
    pub fn new(strategy: Strategy) -> Self {
        Packer {
            strategy,
            first: Box::new([Piece::idle(); 64]),
            second: Box::new([Piece::idle(); 64]),
            next: [0, 0],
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

    /// Push the open batch of half `h` (S2), or the open batch (S1), if it holds a piece.
    fn flush(&mut self, h: usize) {
        match self.strategy {
            Strategy::S2 => {
                if self.next[h] == 0 {
                    return;
                }
                let open = if h == 0 {
                    &mut self.first
                } else {
                    &mut self.second
                };
                self.batches
                    .push(std::mem::replace(open, Box::new([Piece::idle(); 64])));
                self.next[h] = 0;
            }
            Strategy::S1 => {
                if self.next == [0, 0] {
                    return;
                }
                let b = std::mem::replace(&mut self.first, Box::new([Piece::idle(); 64]));
                self.batches.push(b);
                self.next = [0, 0];
            }
        }
    }

    fn place(&mut self, h: usize, p: Piece) {
        // S1's two sides share a batch: it is pushed when a side is full and more comes.
        if self.next[h] == self.capacity() {
            self.flush(h);
        }
        let k = self.next[h];
        match self.strategy {
            Strategy::S2 if h == 0 => self.first[k] = p,
            Strategy::S2 => self.second[k] = p,
            // Pair k: row k/4, columns 2(k%4) (first half) and 2(k%4)+1 (second half).
            Strategy::S1 => self.first[8 * (k / 4) + 2 * (k % 4) + h] = p,
        }
        self.next[h] += 1;
        // S2's sides are separate batches: each is pushed as soon as it is full.
        if self.strategy == Strategy::S2 && self.next[h] == self.capacity() {
            self.flush(h);
        }
    }

    /// Add one triangle's pieces (or one tile of a triangle).
    pub fn add(&mut self, pieces: &[(Half, Piece)]) {
        self.pieces += pieces.len() as u64;
        // A one-piece-per-half triangle takes the same place for both halves, as in the
        // source, whenever the cursors agree (always, unless earlier triangles had an
        // empty half or tiles).
        if let [(_, p)] = pieces {
            // A lone piece (a tile, or a triangle with an empty half) may take either
            // side: a cell's half flag travels with its piece, so the kernel renders it
            // anywhere. S1: the emptier side, so that the shared batch fills evenly.
            // S2: the fuller side, so that each batch holds consecutive pieces of the
            // shape order (similar spans).
            let h = match self.strategy {
                Strategy::S1 => usize::from(self.next[1] < self.next[0]),
                Strategy::S2 => usize::from(self.next[1] > self.next[0]),
            };
            self.place(h, *p);
            return;
        }
        for (h, p) in pieces {
            let h = match h {
                Half::First => 0,
                Half::Second => 1,
            };
            self.place(h, *p);
        }
    }

    pub fn finish(mut self) -> (Vec<Box<Batch>>, u64) {
        self.flush(0);
        if self.strategy == Strategy::S2 {
            self.flush(1);
        }
        (self.batches, self.pieces)
    }
}

/// Bit of a batch's word 0 set when a piece of the batch needs its x window
/// ([`crate::piece::Piece::needs_window`]); bit 0 is the [`SetupMode`].
pub const WINDOW_FLAG: u32 = 2;

/// Bit of a batch's word 0 set when a piece of the batch has a span of at least
/// [`LONG_SPAN`] pixels: the kernel then checks for finished spans every
/// `KernelParams::unroll_long` iterations instead of every `unroll` (docs/kernels.md §5).
pub const LONG_SPANS_FLAG: u32 = 4;

/// Bit of a batch's word 0 set when the cells set up the batch's attribute planes
/// (docs/kernels.md §3.3): every piece is [`Piece::planes_ok`], the batch is in cell mode
/// and the kernel was built with `cell_planes`. The plane slots then carry the inputs.
pub const PLANES_FLAG: u32 = 8;

/// Span width (pixels) from which the longer span loop pays: it saves about 1.25 cycles an
/// iteration and overshoots the row's last span by about one iteration more.
pub const LONG_SPAN: i64 = 32;

/// Which setup a batch's words carry (bit 0 of the batch's word 0, docs/kernels.md §3.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SetupMode {
    /// The cells compute the edge fields: the host sends the vertices in their place.
    Cells = 0,
    /// The host sends every field (a piece the cells cannot set up, or `--host-setup`).
    Host = 1,
}

/// The mode a batch is sent in: the cells' unless a piece needs the host.
pub fn setup_mode(b: &Batch, host_setup: bool) -> SetupMode {
    if !host_setup && b.iter().all(|p| p.cell_ok) {
        SetupMode::Cells
    } else {
        SetupMode::Host
    }
}

fn put(words: &mut [u32], bank: usize, e: usize, v: i16) {
    // Bank 1 from entry 256 on, then entries 0..255 (the DMA's order; cell mode stops there).
    let e = if bank == 0 { e } else { (e + 768) % 1024 };
    let w = &mut words[bank * 512 + e / 2];
    let v = v as u16 as u32;
    if e % 2 == 0 {
        *w = (*w & 0xffff_0000) | v;
    } else {
        *w = (*w & 0xffff) | v << 16;
    }
}

/// A batch as memory words: its setup mode (and [`WINDOW_FLAG`], [`LONG_SPANS_FLAG`]), then
/// the two FB banks: entry
/// `e = 64·slot + 8·col + row` of bank 0 is half `e % 2` (low first) of word `1 + e/2`; bank
/// 1 follows from entry 256 on, then entries 0..255 (the slots the cells write in cell
/// mode, which the DMA then skips): word `513 + ((e + 768) mod 1024)/2`.
/// In cell mode the edge slots carry the in-cell setup's inputs instead
/// ([`crate::cellsetup::INPUTS`], row-major: entry `64·slot + 8·row + col`). Returns the
/// mode.
/// With `cell_planes` (a kernel built with them), a cell-mode batch whose pieces are all
/// [`Piece::planes_ok`] sets [`PLANES_FLAG`] and carries the plane inputs
/// ([`crate::cellplanes::input_at`], row-major) in the plane slots.
pub fn batch_words(
    b: &Batch,
    host_setup: bool,
    cell_planes: bool,
    out: &mut Vec<u32>,
) -> SetupMode {
    use crate::cellsetup::INPUTS;
    let start = out.len();
    out.resize(start + BATCH_WORDS as usize, 0);
    let mode = setup_mode(b, host_setup);
    let window = b.iter().any(|p| p.needs_window());
    let long = b.iter().any(|p| p.span_width() >= LONG_SPAN);
    let planes = cell_planes && mode == SetupMode::Cells && b.iter().all(|p| p.planes_ok);
    out[start] = mode as u32
        | if window { WINDOW_FLAG } else { 0 }
        | if long { LONG_SPANS_FLAG } else { 0 }
        | if planes { PLANES_FLAG } else { 0 };
    let words = &mut out[start + 1..];
    for (cell, p) in b.iter().enumerate() {
        let (row, col) = (cell / 8, cell % 8);
        let mut slots = p.slots();
        if mode == SetupMode::Cells {
            // The cells write the edge fields over these entries.
            for e in [crate::cellsetup::LONG, crate::cellsetup::SHORT] {
                for (sl, bank) in [e.rr, e.q, e.k, e.b0, e.d] {
                    slots[sl][bank as usize] = 0;
                }
            }
        }
        for (k, pair) in slots.iter().enumerate() {
            let e = 64 * k + 8 * col + row;
            for (bank, v) in pair.iter().enumerate() {
                put(words, bank, e, *v);
            }
        }
    }
    if mode == SetupMode::Cells {
        for (cell, p) in b.iter().enumerate() {
            for (v, sl) in p.cell_inputs().iter().zip(INPUTS) {
                put(words, 0, 64 * sl + cell, *v);
            }
            if planes {
                for (i, v) in p.pin.iter().enumerate() {
                    let (sl, bank) = crate::cellplanes::input_at(i);
                    put(words, bank as usize, 64 * sl + cell, *v);
                }
            }
        }
    }
    debug_assert_eq!(slot::COUNT * 64, 1024);
    mode
}

/// Header + batches, to be placed at the kernel's data base; how many batches are in
/// host mode, and how many have their planes set up by the cells.
pub fn data_words(
    batches: &[Box<Batch>],
    clear_word: u32,
    host_setup: bool,
    cell_planes: bool,
) -> (Vec<u32>, u64, u64) {
    let mut v = Vec::with_capacity(HEADER_WORDS as usize + batches.len() * BATCH_WORDS as usize);
    v.extend_from_slice(&[batches.len() as u32, clear_word, 0, 0]);
    let (mut host, mut planes) = (0, 0);
    for b in batches {
        let at = v.len();
        host += u64::from(batch_words(b, host_setup, cell_planes, &mut v) == SetupMode::Host);
        planes += u64::from(v[at] & PLANES_FLAG != 0);
    }
    (v, host, planes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(tag: i16) -> Piece {
        Piece {
            jend: tag,
            ..Piece::idle()
        }
    }

    fn tags(b: &Batch) -> Vec<i16> {
        b.iter().map(|p| p.jend).collect()
    }

    #[test]
    fn whole_triangles_keep_the_source_layout() {
        // S2: triangle k's halves in cell k of the group's two batches.
        let mut p = Packer::new(Strategy::S2);
        for k in 0..64 {
            p.add(&[(Half::First, piece(k)), (Half::Second, piece(100 + k))]);
        }
        let (b, n) = p.finish();
        assert_eq!((b.len(), n), (2, 128));
        assert_eq!(tags(&b[0]), (0..64).collect::<Vec<_>>());
        assert_eq!(tags(&b[1]), (100..164).collect::<Vec<_>>());
        // S1: pair k = row k/4, columns 2(k%4) and 2(k%4)+1.
        let mut p = Packer::new(Strategy::S1);
        for k in 0..32 {
            p.add(&[(Half::First, piece(k)), (Half::Second, piece(100 + k))]);
        }
        let (b, _) = p.finish();
        assert_eq!(b.len(), 1);
        for k in 0..32usize {
            let (r, c) = (k / 4, 2 * (k % 4));
            assert_eq!(b[0][8 * r + c].jend, k as i16);
            assert_eq!(b[0][8 * r + c + 1].jend, 100 + k as i16);
        }
    }

    #[test]
    fn lone_pieces_leave_no_cell_idle() {
        for s in [Strategy::S1, Strategy::S2] {
            let mut p = Packer::new(s);
            // 128 tiles, all of first halves: both sides fill.
            for k in 0..128 {
                p.add(&[(Half::First, piece(1 + k))]);
            }
            let (b, n) = p.finish();
            assert_eq!((b.len(), n), (2, 128), "{s:?}");
            let mut all: Vec<i16> = b.iter().flat_map(|b| tags(b)).collect();
            assert!(
                all.iter().all(|&t| t != Piece::idle().jend),
                "{s:?}: idle cell"
            );
            all.sort();
            assert_eq!(all, (1..129).collect::<Vec<_>>(), "{s:?}");
            if s == Strategy::S2 {
                // Each batch holds 64 consecutive pieces (of the shape order).
                assert_eq!(tags(&b[0]), (1..65).collect::<Vec<_>>());
            }
        }
    }
}
