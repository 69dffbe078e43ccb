//! `ContextMemory`: 2 blocks (row, column) × 8 sets × depth context words, written only by
//! the DMA (docs/architecture.md §4.4). Beside the raw words it keeps each context index's
//! 8 sets decoded ([`CtxLines`]), so that a broadcast hands the array decoded contexts.

use super::rc_array::CtxLines;
use super::rc_cell::Dec;

/// The context memory, with the decoded form of every word. Index `(block·8 + set)·depth + ctx`.
#[derive(Clone, Debug)]
pub struct ContextMemory {
    depth: usize,
    raw: Vec<u32>,
    /// The same words context-major, pre-decoded: entry `block·depth + ctx` holds what an
    /// all-lines broadcast of `ctx` sends (set `l` to line `l`), copied in one go.
    by_ctx: Vec<CtxLines>,
    /// Words decoded lately, direct-mapped by a hash of the word: a kernel reloads the
    /// same few dozen contexts over and over (and an `ldctx` writes each to 8 sets), so
    /// most writes find their decoding here. Not state: a pure function's cache.
    decoded: Box<[(u32, Dec); DEC_CACHE]>,
}

/// Entries of [`ContextMemory`]'s decode cache (a power of two).
const DEC_CACHE: usize = 256;

impl ContextMemory {
    pub(super) fn new(depth: usize) -> Self {
        ContextMemory {
            depth,
            raw: vec![0; 16 * depth],
            by_ctx: vec![CtxLines::RESET; 2 * depth],
            // Word 0 (KEEPP) is its own decoding, so the empty cache is already right.
            decoded: Box::new([(0, Dec::from_word_or_invalid(0)); DEC_CACHE]),
        }
    }
    /// [`Dec::from_word_or_invalid`], through the cache.
    #[inline]
    fn decode(&mut self, w: u32) -> Dec {
        let h = (w.wrapping_mul(0x9E37_79B1) >> 24) as usize & (DEC_CACHE - 1);
        let e = &mut self.decoded[h];
        if e.0 != w {
            *e = (w, Dec::from_word_or_invalid(w));
        }
        e.1
    }
    pub fn depth(&self) -> usize {
        self.depth
    }
    #[inline]
    pub fn index(&self, block: usize, set: usize, ctx: usize) -> usize {
        (block * 8 + set) * self.depth + ctx % self.depth
    }
    pub fn word(&self, block: usize, set: usize, ctx: usize) -> u32 {
        self.raw[self.index(block & 1, set & 7, ctx)]
    }
    /// All words, index `(block·8 + set)·depth + ctx`.
    pub fn words(&self) -> &[u32] {
        &self.raw
    }
    /// Context `ctx` (modulo the depth) of every set of a block, decoded, with its derived
    /// fields brought up to date (see [`ContextMemory::write`]).
    #[inline]
    pub fn lines(&mut self, block: usize, ctx: usize) -> &CtxLines {
        // The depth is 16 or 64 (a mask, not a division), whatever else a test may pick.
        let ctx = if self.depth.is_power_of_two() {
            ctx & (self.depth - 1)
        } else {
            ctx % self.depth
        };
        let e = &mut self.by_ctx[(block & 1) * self.depth + ctx];
        if e.stale {
            e.refresh();
        }
        e
    }
    /// Write one word, decoding it once (invalid words are kept and reported when executed).
    /// The context's broadcast plan is worked out when it is next broadcast, not here: an
    /// `ldctx` writes each context 8 times (once per set), one word per cycle.
    pub fn write(&mut self, block: usize, set: usize, ctx: usize, w: u32) {
        let i = self.index(block & 1, set & 7, ctx);
        self.raw[i] = w;
        let d = self.decode(w);
        let e = &mut self.by_ctx[(block & 1) * self.depth + ctx % self.depth];
        e.raw[set & 7] = w;
        e.dec[set & 7] = d;
        e.stale = true;
    }
    pub(super) fn reset(&mut self) {
        self.raw.fill(0);
        self.by_ctx.fill(CtxLines::RESET);
    }
}
