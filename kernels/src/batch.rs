//! Pieces → batches: each snapped triangle set up into pieces ([`crate::setup`]), the pieces
//! of a window of triangles sorted by shape, and packed into batches of 64 cells
//! ([`crate::pack`]); full chunks of batches go to the machine run as they fill up, so the
//! host's memory stays bounded for any scene size (docs/kernels.md §6, §7).

use crate::error::KernelError;
use crate::pack::{Batch, Packer, Strategy};
use crate::piece::{Half, Piece};
use crate::setup::{setup_triangle, SetupOptions};
use crate::specialise::Analysis;
use scene::render::ScreenTriangle;

/// Triangles sorted together (bounds host memory for huge meshes).
pub const SORT_WINDOW: usize = 16384;

/// How pieces become batches and how batches are sent.
#[derive(Clone, Copy, Debug)]
pub struct BatchOptions {
    pub strategy: Strategy,
    /// Order the triangles of each window of [`SORT_WINDOW`] by shape (rows per half, area)
    /// before packing, so that the 64 cells of a batch, which advance row by row together,
    /// have spans of similar length. Host work per triangle, O(n log n); off = the
    /// source's order (it rejected sorting as too costly for its host).
    pub sort: bool,
    /// Batches per kernel run ([`crate::render::CHUNK_BATCHES`]); a scene with more renders
    /// in chunks, the Z-buffer kept between them; at least 2.
    pub chunk_batches: usize,
    /// Send every batch with the host's edge setup (`--host-setup`), instead of letting the
    /// cells compute the edges from the vertices (docs/kernels.md §3.1). Same image.
    pub host_setup: bool,
}

/// A full chunk of batches, handed on as soon as it fills.
pub type ChunkSink<'a> = dyn FnMut(&[Box<Batch>]) -> Result<(), KernelError> + 'a;

/// The pieces of the current sort window, then the packer's batches.
pub struct Batcher {
    opts: BatchOptions,
    setup: SetupOptions,
    size: (u32, u32),
    packer: Packer,
    /// (shape key, pieces) of the current sort window.
    window: Vec<(ShapeKey, Vec<(Half, Piece)>)>,
    /// The scene's pieces so far (`kernels::specialise`).
    pub analysis: Analysis,
    /// The machine has `ztie` (docs/architecture.md §7): each piece carries its triangle's
    /// submission order ([`Piece::order`]), so depth ties go to the first submitted.
    pub order_keys: bool,
    /// Triangles added so far (the next one's submission order).
    added: u32,
}

/// What is left when the scene is read: the open batches and the piece count.
pub struct LastBatches {
    pub batches: Vec<Box<Batch>>,
    pub pieces: u64,
}

impl Batcher {
    pub fn new(opts: BatchOptions, setup: SetupOptions, size: (u32, u32)) -> Self {
        Batcher {
            opts,
            setup,
            size,
            packer: Packer::new(opts.strategy),
            window: Vec::new(),
            analysis: Analysis::default(),
            order_keys: false,
            added: 0,
        }
    }

    /// Sets up one screen triangle and queues its pieces; a full window is packed.
    pub fn add(&mut self, st: &ScreenTriangle, sink: &mut ChunkSink) -> Result<(), KernelError> {
        let mut pieces = setup_triangle(st, self.size.0, self.size.1, &self.setup)?;
        if self.order_keys {
            let order = self.added.min(crate::piece::ORDER_MAX as u32) as u16;
            for p in pieces.iter_mut() {
                p.1.order = Some(order);
            }
        }
        self.added = self.added.saturating_add(1);
        self.analysis.add(&pieces);
        let strategy = self.opts.strategy;
        let firsts = pieces.iter().filter(|p| p.0 == Half::First).count();
        if firsts <= 1 && pieces.len() - firsts <= 1 {
            self.window.push((shape_key(&pieces, strategy), pieces));
        } else {
            // A triangle cut into tiles: each tile is sorted (and so batched) with tiles of
            // its own shape, so the 64 cells, which advance row by row together, get spans
            // of equal length (docs/kernels.md §6).
            for p in pieces {
                let one = vec![p];
                self.window.push((shape_key(&one, strategy), one));
            }
        }
        if self.window.len() >= SORT_WINDOW {
            self.flush(sink)?;
        }
        Ok(())
    }

    /// Packs the window (sorted by shape unless `sort` is off); full chunks go to `sink`.
    fn flush(&mut self, sink: &mut ChunkSink) -> Result<(), KernelError> {
        if self.opts.sort {
            self.window.sort_by_key(|w| w.0);
        }
        let chunk_batches = self.opts.chunk_batches.max(2);
        for (_, p) in self.window.drain(..) {
            self.packer.add(&p);
            if self.packer.batches.len() >= chunk_batches {
                sink(&std::mem::take(&mut self.packer.batches))?;
            }
        }
        Ok(())
    }

    /// Packs the last window and closes the open batches.
    pub fn finish(mut self, sink: &mut ChunkSink) -> Result<(LastBatches, Analysis), KernelError> {
        self.flush(sink)?;
        let (batches, pieces) = self.packer.finish();
        Ok((LastBatches { batches, pieces }, self.analysis))
    }
}

/// Span widths of a piece at its first and last row.
fn piece_widths(p: &Piece) -> (i64, i64, i64) {
    let rows = p.rows();
    let width = |n: i64| {
        let (l, r) = p.bounds(n);
        (r.min(p.xhi as i64) - l.max(p.xlo as i64)).max(0)
    };
    (rows, width(1), width(rows.max(1)))
}

/// The sort key of a triangle: per half, its rows and its first and last span widths (a
/// batch lasts as many row steps as its tallest piece, and each row step as long as its
/// widest span), quantised so that near-equal shapes share a key.
/// (i32: every value comes from 16-bit piece fields, and the window holds 16 K keys.)
type ShapeKey = [i32; 6];
fn shape_key(pieces: &[(Half, Piece)], strategy: Strategy) -> ShapeKey {
    wide_shape_key(pieces, strategy).map(|v| v as i32)
}

fn wide_shape_key(pieces: &[(Half, Piece)], strategy: Strategy) -> [i64; 6] {
    let half = |h: Half| {
        pieces
            .iter()
            .filter(|p| p.0 == h)
            .map(|p| piece_widths(&p.1))
            .max()
            .unwrap_or((0, 0, 0))
    };
    // Coarse buckets: relative steps of about 12 %.
    let q = |v: i64| {
        if v < 8 {
            v
        } else {
            8 + (8.0 * (v as f64 / 8.0).log2()).round() as i64
        }
    };
    if let [(_, p)] = pieces {
        // A lone piece (a tile): exact sizes, so that the 64 consecutive tiles a batch
        // takes differ as little as possible. Either half: the packer places it anywhere.
        let (r, a, b) = piece_widths(p);
        return [r, a.max(b), a.min(b), 0, 0, 0];
    }
    let (a, b) = (half(Half::First), half(Half::Second));
    let ka = [q(a.0), q(a.1), q(a.2)];
    let kb = [q(b.0), q(b.1), q(b.2)];
    match strategy {
        // S2 runs all first halves, then all second halves: match both, first half first.
        Strategy::S2 => [ka[0], ka[1], ka[2], kb[0], kb[1], kb[2]],
        // S1 runs both halves side by side: the taller one decides.
        Strategy::S1 => {
            let (x, y) = if ka >= kb { (ka, kb) } else { (kb, ka) };
            [x[0], x[1], x[2], y[0], y[1], y[2]]
        }
    }
}
