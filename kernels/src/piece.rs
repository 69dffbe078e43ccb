//! A piece, the trapezoid one cell renders, and its frame-buffer slots (docs/kernels.md §3):
//! the record the host setup ([`crate::setup`]) writes and the in-cell setups, the cell
//! replica ([`crate::emu`]), the generator and the packer read. Its own module, so that
//! they all import it without importing the setup.

/// Attribute channels, in register order: depth, red, green, blue.
pub const CHANNELS: usize = 4;

/// One cell's work: a trapezoid piece, every field a 16-bit integer (docs/kernels.md §3).
///
/// Edges are *stateless*: at row `y` (n = y − y_pre ≥ 1 rows into the piece) a bound is
/// `b = b0 + q·n + ⌊(rr·n + k)/D⌋`, one DIVST division per edge and row, so the row step
/// only reads the frame buffer (no write-back: cells that are not stepped keep their
/// state, which the asynchronous refill needs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Piece {
    /// Edge 1, the triangle's long edge (v0 → v2): denominator D = ΔY (grid units),
    /// rr = ΔX mod D, q = ⌊ΔX/ΔY⌋ (pixels per row), and the offsets k = D − 1 − E0 − rr and
    /// b0 = b(first row) − q, where E0 is the walker's error term at the first row. (The
    /// `l`/`r` names and slots predate the long/short order: the row step takes the min and
    /// max of the two bounds, so which edge is on the left does not matter.)
    pub dl: i16,
    pub rrl: i16,
    pub kl: i16,
    pub ql: i16,
    pub b0l: i16,
    /// Edge 2, the half's short edge (v0 → v1 or v1 → v2), same fields.
    pub dr: i16,
    pub rrr: i16,
    pub kr: i16,
    pub qr: i16,
    pub b0r: i16,
    /// Row before the first row, and one past the last row.
    pub y_pre: i16,
    pub jend: i16,
    /// x window [xlo, xhi) the spans are clipped to (⊆ [0, W)).
    pub xlo: i16,
    pub xhi: i16,
    /// Reference pixel of the attribute planes.
    pub xref: i16,
    pub yref: i16,
    /// 2^e: scaled coordinates are pixel offsets times `step`.
    pub step: i16,
    /// Mantissas of ∂/∂x and ∂/∂y per channel: ≈ gradient · 2^(F−e).
    pub m: [i16; CHANNELS],
    pub my: [i16; CHANNELS],
    /// Value at the reference pixel with F extra fraction bits (plus a rounding offset):
    /// `hi·2^F + lo`. Depth has no `lo` (one unit of depth error is invisible).
    pub b0hi: [i16; CHANNELS],
    pub b0lo: [i16; CHANNELS],
    /// *Raw input of the in-cell setup* (docs/kernels.md §3.1): the triangle's vertex x, y
    /// (grid units, 1/2^S pixel) in input order, unsorted.
    pub vx: [i16; 3],
    pub vy: [i16; 3],
    /// The cells compute exactly this piece's edge fields from `vx`, `vy` and `y_pre`, with
    /// no 16-bit overflow ([`crate::cellsetup::run`]): its batch may go in cell mode. False
    /// when a vertex lies beyond the 16-bit grid or an intermediate would not fit; such a
    /// batch is sent in host mode.
    pub cell_ok: bool,
    /// *Raw input of the in-cell plane setup* (docs/kernels.md §3.3,
    /// [`crate::cellplanes::input_at`]): per channel the vertex value c0 and the
    /// differences d1, d2 (colours halved when a difference would not fit 16 bits), then the
    /// hint word.
    pub pin: [i16; 13],
    /// The cells' planes from `pin` ([`crate::cellplanes`]) are valid (within
    /// [`crate::setup::CELL_PLANES_TOLERANCE`] of the host's): its batch may let the cells set them up.
    pub planes_ok: bool,
    /// What the cells compute from `pin`: `m`, `my`, `b0hi`, `b0lo` per channel, when
    /// `planes_ok` ([`Piece::with_cell_planes`]). A batch whose planes the host sends
    /// carries the host's own, more exact values.
    pub cell_planes: [[i16; CHANNELS]; 4],
    /// On a machine with `ztie` (docs/architecture.md §7): the triangle's submission order
    /// (saturating at [`ORDER_MAX`]). The record then carries `order·16 + log2(step)` in
    /// step's slot, which the cells' FB bus B latch holds during the spans, so it goes with
    /// every ZSTOR as the fragment's order key (docs/kernels.md §12).
    pub order: Option<u16>,
}

/// The largest submission order a piece's key holds (12 bits: the key word is
/// `order·16 + log2(step)`); later triangles share it.
pub const ORDER_MAX: u16 = 0x0fff;

/// Slots of the per-cell table in a frame-buffer set: slot k holds `(bank 0, bank 1)`
/// entries for the 64 cells at entries `64·k + 8·col + row`. Values a context uses as its
/// A operand must be in bank 0 (mux A has FBA but no FBB): the multiplicands rr, k, q,
/// my, lo, and the x-mantissas loaded with `BYPAS`.
pub mod slot {
    pub const RRL_DL: usize = 0;
    pub const KL_DR: usize = 1;
    pub const QL_B0L: usize = 2;
    pub const RRR_B0R: usize = 3;
    pub const KR_YPRE: usize = 4;
    pub const QR_JEND: usize = 5;
    /// `my[c] | …` for c = 0..4: slots 6..9.
    pub const MYZ_XLO: usize = 6;
    pub const MYR_XHI: usize = 7;
    pub const MYG_XREF: usize = 8;
    pub const MYB_YREF: usize = 9;
    /// `lo[c] | hi[c]` for c = 1..4: slots 10..12.
    pub const LOR_HIR: usize = 10;
    pub const LOG_HIG: usize = 11;
    pub const LOB_HIB: usize = 12;
    pub const MZ_HIZ: usize = 13;
    pub const MR_STEP: usize = 14;
    pub const MG_MB: usize = 15;
    /// Slots per batch: 16 × 64 entries = 1024, one full bank of the default frame buffer.
    pub const COUNT: usize = 16;
    /// Slot of `my[c]` (bank 0).
    pub const fn my(c: usize) -> usize {
        MYZ_XLO + c
    }
    /// Slot of `b0lo[c]` (bank 0) and `b0hi[c]` (bank 1), c = 1..4.
    pub const fn lohi(c: usize) -> usize {
        LOR_HIR + c - 1
    }
}

impl Piece {
    /// The piece's frame-buffer slots, `(bank 0, bank 1)` per slot, in [`slot`] order.
    pub fn slots(&self) -> [[i16; 2]; slot::COUNT] {
        let (m, my, hi, lo) = (self.m, self.my, self.b0hi, self.b0lo);
        [
            [self.rrl, self.dl],
            [self.kl, self.dr],
            [self.ql, self.b0l],
            [self.rrr, self.b0r],
            [self.kr, self.y_pre],
            [self.qr, self.jend],
            [my[0], self.xlo],
            [my[1], self.xhi],
            [my[2], self.xref],
            [my[3], self.yref],
            [lo[1], hi[1]],
            [lo[2], hi[2]],
            [lo[3], hi[3]],
            [m[0], hi[0]],
            [m[1], self.step_entry()],
            [m[2], m[3]],
        ]
    }

    /// Bank 1 of step's slot: `step`, or with an order key `order·16 + log2(step)`
    /// (the kernel's batch start recovers step as `1 << (entry & 15)`).
    pub fn step_entry(&self) -> i16 {
        match self.order {
            None => self.step,
            Some(o) => {
                ((o.min(ORDER_MAX) << 4) | (self.step as u16).trailing_zeros() as u16) as i16
            }
        }
    }

    /// A piece that covers nothing (an idle cell): it finishes at its first row step.
    pub fn idle() -> Piece {
        Piece {
            step: 1,
            dl: 1,
            dr: 1,
            cell_ok: true,
            planes_ok: true,
            ..Piece::default()
        }
    }

    /// The piece as the cells set it up when its batch lets them compute the planes: the
    /// attribute fields replaced by [`Piece::cell_planes`] (`self` unless `planes_ok`).
    pub fn with_cell_planes(&self) -> Piece {
        let mut p = *self;
        if p.planes_ok {
            [p.m, p.my, p.b0hi, p.b0lo] = p.cell_planes;
        }
        p
    }

    /// The in-cell setup's inputs, in [`crate::cellsetup::INPUTS`] order.
    pub fn cell_inputs(&self) -> [i16; 6] {
        let (x, y) = (self.vx, self.vy);
        [y[0], y[1], y[2], x[0], x[1], x[2]]
    }

    /// Row count.
    pub fn rows(&self) -> i64 {
        (self.jend as i64 - self.y_pre as i64 - 1).max(0)
    }

    /// The left and right pixel bounds at row `y_pre + n` (n ≥ 1), as the cells compute
    /// them: the min and max of the two edges' bounds.
    pub fn bounds(&self, n: i64) -> (i64, i64) {
        let b = |b0: i16, q: i16, rr: i16, k: i16, d: i16| {
            let (b0, q, rr, k, d) = (b0 as i64, q as i64, rr as i64, k as i64, d.max(1) as i64);
            b0 + q * n + (rr * n + k).div_euclid(d)
        };
        let (e1, e2) = (
            b(self.b0l, self.ql, self.rrl, self.kl, self.dl),
            b(self.b0r, self.qr, self.rrr, self.kr, self.dr),
        );
        (e1.min(e2), e1.max(e2))
    }

    /// Whether the x window clips any of the piece's spans, i.e. whether the row step must
    /// clamp them to `[xlo, xhi)`: some row's left bound is left of `xlo` or its right bound
    /// right of `xhi`. Each edge's bound is monotone in the row (a straight edge), so the
    /// first and last rows decide. A batch none of whose pieces needs it skips the clamp
    /// (docs/kernels.md §4).
    pub fn needs_window(&self) -> bool {
        let rows = self.rows();
        if rows == 0 {
            return false;
        }
        let ((l1, r1), (l2, r2)) = (self.bounds(1), self.bounds(rows));
        l1.min(l2) < self.xlo as i64 || r1.max(r2) > self.xhi as i64
    }

    /// The widest of the piece's spans in pixels (in its window; the first or the last row:
    /// the width of a trapezoid is linear in the row). 0 for a piece with no rows.
    pub fn span_width(&self) -> i64 {
        let rows = self.rows();
        if rows == 0 {
            return 0;
        }
        [1, rows]
            .into_iter()
            .map(|n| {
                let (l, r) = self.bounds(n);
                (r.min(self.xhi as i64) - l.max(self.xlo as i64)).max(0)
            })
            .max()
            .unwrap_or(0)
    }
}

/// Which half of its triangle a piece belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Half {
    /// Rows between v0 and v1 (the top of the triangle on screen).
    First,
    /// Rows between v1 and v2.
    Second,
}
