//! The attribute-plane setup the cells run at a batch start when the kernel is built with
//! `cell_planes` (docs/kernels.md §3.3): from each piece's triangle vertices, its vertex
//! values and one hint word, every cell computes its piece's mantissas `m`, `my` and row
//! bases `hi`, `lo` for depth and the three colours, and writes them where the row step
//! reads them. It runs before the edge setup ([`crate::cellsetup`]), which then reloads the
//! vertices.
//!
//! As for the edges, one description ([`program`]) gives the contexts, the order they run
//! in and the context images they come in; the generator ([`crate::gen`]) emits it, and
//! [`run`] executes the same context texts through the model's ALU for the host, which
//! keeps in each piece record exactly what the cells will write.

use crate::cellsetup::Ctx;
use crate::emu::Cell;
use crate::piece::slot;
use model::asm::context::parse_context;
use model::sim::rc_cell::Dec;
use std::sync::OnceLock;

/// Contexts per image: an image loads over the pixel loop's row contexts 0..31.
pub const IMAGE_CTX: usize = 32;

/// Where the hint word is sent: bank 1 of slot 10 (row-major, like every input here).
pub const HINT_AT: (usize, u32) = (slot::LOR_HIR, 1);

/// FB place of channel `c`'s x-mantissa (bank 0 slots 13..15, then bank 1 slot 15).
pub const fn m_at(c: usize) -> (usize, u32) {
    match c {
        0 => (slot::MZ_HIZ, 0),
        1 => (slot::MR_STEP, 0),
        2 => (slot::MG_MB, 0),
        _ => (slot::MG_MB, 1),
    }
}
/// FB place of channel `c`'s y-mantissa.
pub const fn my_at(c: usize) -> (usize, u32) {
    (slot::my(c), 0)
}
/// FB place of channel `c`'s base `hi` (depth: bank 1 of slot 13).
pub const fn hi_at(c: usize) -> (usize, u32) {
    if c == 0 {
        (slot::MZ_HIZ, 1)
    } else {
        (slot::lohi(c), 1)
    }
}
/// FB place of colour `c`'s base `lo`.
pub const fn lo_at(c: usize) -> (usize, u32) {
    (slot::lohi(c), 0)
}

/// The inputs, by index `3·c + k` (channel c: k = 0 the vertex value c0, 1 and 2 the
/// differences d1, d2), then the hint at 12. Each sits in a slot its own channel writes
/// later, so that nothing is overwritten before it is read: c0 in the slot of the base
/// (written once the base is computed), d1 and d2 in those of the channel's own mantissas
/// (written after both are computed), the hint in a colour's `hi`.
pub fn input_at(i: usize) -> (usize, u32) {
    if i == 12 {
        return HINT_AT;
    }
    let (c, k) = (i / 3, i % 3);
    match k {
        0 if c == 0 => hi_at(0),
        0 => lo_at(c),
        1 => m_at(c),
        _ => my_at(c),
    }
}

/// One step of the plane setup, in program order.
#[derive(Clone, Copy, Debug)]
pub enum Step {
    /// Load context image `k` over row contexts 0..31 (the cells wait for it before the
    /// next step that uses one of its contexts).
    Image(usize),
    /// One of the edge setup's resident input loads (`cellsetup::Step::Load`, input k:
    /// y0..y2 → r0..r2, x0..x2 → r8..r10).
    EdgeLoad(usize),
    /// Context `ctx` with FB `at` on its bus, one datum per cell (row-line broadcasts,
    /// row-major inputs).
    Load {
        ctx: usize,
        at: (usize, u32),
    },
    /// The column context `S_YP` (r14 ← FBB) over bank 1 of `slot` (column-major: the
    /// record's xref, yref).
    LoadCol(usize),
    Op(usize),
    /// 16 DIVST steps (column context `DIV`: `DIVST out r5`).
    Div,
    /// Context `ctx`, then its OUT to FB `to` (8 column-line `wfbi`).
    Write {
        ctx: usize,
        to: (usize, u32),
    },
}

/// The plane setup for sub-pixel bits S and interpolation bits F.
#[derive(Clone, Debug)]
pub struct Program {
    /// Contexts, each in one image (`image[k]`), numbered `index[k]` within it.
    pub ctxs: Vec<Ctx>,
    pub image: Vec<usize>,
    pub index: Vec<usize>,
    pub steps: Vec<Step>,
    dec: Vec<Dec>,
    edge_load: [Dec; 6],
    ypre: Dec,
    div: Dec,
}

impl Program {
    pub fn images(&self) -> usize {
        self.image.iter().max().map_or(0, |m| m + 1)
    }
    /// Contexts of image `k`, in number order.
    pub fn image_ctxs(&self, k: usize) -> Vec<usize> {
        let mut v: Vec<usize> = (0..self.ctxs.len())
            .filter(|&i| self.image[i] == k)
            .collect();
        v.sort_by_key(|&i| self.index[i]);
        v
    }
}

struct Builder {
    ctxs: Vec<Ctx>,
    image: Vec<usize>,
    index: Vec<usize>,
    steps: Vec<Step>,
    cur: usize,
    /// Set inside a loop whose contexts must all be in one image.
    sealed: bool,
}

impl Builder {
    fn count(&self, k: usize) -> usize {
        self.image.iter().filter(|&&i| i == k).count()
    }
    fn new_image(&mut self) {
        if !self.steps.is_empty() {
            self.cur += 1;
        }
        self.steps.push(Step::Image(self.cur));
    }
    /// Start a new image unless `room` more contexts fit the current one.
    fn room(&mut self, room: usize) {
        if self.count(self.cur) + room > IMAGE_CTX {
            self.new_image();
        }
    }
    fn ctx(&mut self, name: &'static str, text: impl Into<String>) -> usize {
        let text = text.into();
        if let Some(k) =
            (0..self.ctxs.len()).find(|&k| self.ctxs[k].name == name && self.image[k] == self.cur)
        {
            assert_eq!(self.ctxs[k].text, text, "plane context {name}");
            return k;
        }
        if self.count(self.cur) == IMAGE_CTX {
            assert!(
                !self.sealed,
                "plane setup: a loop's contexts do not fit one image"
            );
            self.new_image();
        }
        self.index.push(self.count(self.cur));
        self.image.push(self.cur);
        self.ctxs.push(Ctx {
            name,
            text,
            region: crate::cellsetup::Region::Reloaded,
        });
        self.ctxs.len() - 1
    }
    fn op(&mut self, name: &'static str, text: impl Into<String>) {
        let k = self.ctx(name, text);
        self.steps.push(Step::Op(k));
    }
    fn load(&mut self, name: &'static str, text: &str, at: (usize, u32)) {
        let ctx = self.ctx(name, text);
        self.steps.push(Step::Load { ctx, at });
    }
    fn write(&mut self, name: &'static str, text: impl Into<String>, to: (usize, u32)) {
        let ctx = self.ctx(name, text);
        self.steps.push(Step::Write { ctx, to });
    }
    /// OUT <<= r14 (0..15; r14 is consumed): bit by bit from the top, each a compare with 8,
    /// a predicated subtract and shift, and a doubling of r14 (no step leaves 16 bits).
    fn chain(&mut self) {
        const N: [&str; 4] = ["CH8", "CH4", "CH2", "CH1"];
        for (k, sh) in [8, 4, 2, 1].into_iter().enumerate() {
            self.op("CH_T", "CMPAB r14 #8");
            self.op("CH_D", "SUBAB r14 r14 #8 nout ?GE");
            self.op(N[k], format!("MACAB out r12 r12 <<{sh} ?GE"));
            if k < 3 {
                self.op("CH_S", "SHLAB r14 r14 #1 nout");
            }
        }
    }
    /// OUT = a1·B1 + a2·B2 for 16-bit a's and B's split at bit 11 into (h, l) registers.
    fn cross(&mut self, names: [&'static str; 4], a: [u8; 2], bh: [u8; 2], bl: [u8; 2]) {
        self.op(names[0], format!("MULAB out r{} r{}", a[0], bh[0]));
        self.op(names[1], format!("MACAB out r{} r{}", a[1], bh[1]));
        self.op("SH11", "MACAB out r12 r12 <<11");
        self.op(names[2], format!("MACAB out r{} r{}", a[0], bl[0]));
        self.op(names[3], format!("MACAB out r{} r{}", a[1], bl[1]));
    }
}

/// Registers after the geometry: r9 e1x, r2 e2y, r11 −e1y, r13 −e2x, r5 D, r15 the hint,
/// r12 = 0x8000 (zero in the multiplier's 12-bit B operand: `MACAB out r12 r12 <<k` shifts
/// OUT), r3/r4 λ1 and r6/r7 λ2 split at bit 11 (the mantissa phase reuses r3 for ⌊D/2⌋),
/// r14 scratch; r0, r1, r8, r10 per channel.
fn build(s: u32, f: u32) -> Program {
    let mut b = Builder {
        ctxs: Vec::new(),
        image: Vec::new(),
        index: Vec::new(),
        steps: Vec::new(),
        cur: 0,
        sealed: false,
    };
    let half = 1u32 << (s - 1);
    b.new_image();
    // Vertices (the edge setup's resident loads: they run while the image loads).
    for k in 0..6 {
        b.steps.push(Step::EdgeLoad(k));
    }
    b.load("LH", "BYPSB r15 FBB nout", HINT_AT);
    b.op("K8a", "BYPSB r12 #-2048 nout");
    b.op("K8b", "SHLAB r12 r12 #4 nout");
    b.op("E1", "SUBAB r9 r9 r8 nout"); // e1x
    b.op("E2", "SUBAB r11 r0 r1 nout"); // −e1y
    b.op("E3", "SUBAB r3 r10 r8 nout"); // e2x
    b.op("E4", "SUBAB r4 r2 r0 nout"); // e2y
    b.op("E5", "SUBAB r2 r2 r0 nout"); // e2y (kept)
    b.op("E6", "SUBAB r13 r8 r10 nout"); // −e2x
                                         // u, w = P − v0, P = the reference pixel's centre in grid units.
    for (sl, name, text) in [
        (slot::MYG_XREF, "PU", "SUBAB r6 r14 r8 nout"),
        (slot::MYB_YREF, "PW", "SUBAB r7 r14 r0 nout"),
    ] {
        b.steps.push(Step::LoadCol(sl));
        b.op("P1", format!("SHLAB r14 r14 #{s} nout"));
        b.op("P2", format!("ADDAB r14 r14 #{half} nout"));
        b.op(name, text);
    }
    // Split r3, r4 at bit 11: r1/r0 = r3 high/low, r10/r8 = r4 high/low.
    let split = |b: &mut Builder| {
        b.op("SP1", "ANDAB r0 r3 #2047 nout");
        b.op("SP2", "SRAAB r1 r3 #11 nout");
        b.op("SP3", "ANDAB r8 r4 #2047 nout");
        b.op("SP4", "SRAAB r10 r4 #11 nout");
    };
    // e1 × (r3, r4) = e1x·r4 − e1y·r3.
    let cross_e1 =
        |b: &mut Builder| b.cross(["C2a", "C2b", "C2c", "C2d"], [9, 11], [10, 1], [8, 0]);
    // The chain by 15 − sA (bits 3..0 of the hint).
    let by_area = |b: &mut Builder| {
        b.op("VL", "ANDAB r14 r15 #15 nout");
        b.chain();
    };
    let divide = |b: &mut Builder| {
        b.op("RD1", "SHRAB r14 r5 #1 nout");
        b.op("RD2", "MACAB out r14 #1");
        b.steps.push(Step::Div);
    };
    // A2 = e1 × e2 with (r3, r4) = e2; D = (A2·2^(15−sA)) >> 15.
    split(&mut b);
    cross_e1(&mut b);
    by_area(&mut b);
    b.op("DN", "MACAB r5 r12 r12 >>15 nout");
    // λ1 = (u, w) × e2 / A2 = (e2y·u − e2x·w)/A2.
    b.op("MU", "BYPAS r3 r6 nout");
    b.op("MW", "BYPAS r4 r7 nout");
    split(&mut b);
    b.cross(["C1a", "C1b", "C1c", "C1d"], [2, 13], [1, 10], [0, 8]);
    by_area(&mut b);
    divide(&mut b);
    b.op("L1H", "SHRAB r3 OUT #11 nout");
    b.op("L1L", "ANDAB r4 OUT #2047 nout");
    // λ2 = e1 × (u, w) / A2 (the splits of u, w are still in r0, r1, r8, r10).
    cross_e1(&mut b);
    by_area(&mut b);
    divide(&mut b);
    b.op("L2H", "SHRAB r6 OUT #11 nout");
    b.op("L2L", "ANDAB r7 OUT #2047 nout");

    // Bases: T = c0·2^15 + λ1·d1 + λ2·d2 + δ'' (δ'' = H·2^11 + L); depth hi = T >> 15
    // (δ'' = 1.5·2^15: round(t + 1), the + 1 offsetting the row step's two floors);
    // halved colours hi·2^F + lo = T >> (14 − F) with δ'' = (½ + 2^−F·½)·2^14, whole ones
    // twice δ'' and one more shift.
    b.room(20);
    b.sealed = true;
    let load = |b: &mut Builder, i: usize| {
        let at = input_at(i);
        const A: [(&str, &str); 3] = [
            ("LC0A", "BYPAS r0 FBA nout"),
            ("LD1A", "BYPAS r1 FBA nout"),
            ("LD2A", "BYPAS r8 FBA nout"),
        ];
        const B: [(&str, &str); 3] = [
            ("LC0B", "BYPSB r0 FBB nout"),
            ("LD1B", "BYPSB r1 FBB nout"),
            ("LD2B", "BYPSB r8 FBB nout"),
        ];
        let (name, text) = if at.1 == 0 { A[i % 3] } else { B[i % 3] };
        b.load(name, text, at);
    };
    // δ'' for halved colours; twice it for whole ones (hint bit 4: T is then twice as
    // large, and so are the shifts by one more).
    let colour_delta = (1u32 << 13) + (1u32 << (13 - f));
    let whole = |b: &mut Builder| {
        b.op("FC", "CMPAB r14 #0");
    };
    for c in 0..4 {
        for k in 0..3 {
            load(&mut b, 3 * c + k);
        }
        b.op("BA", "MULAB out r0 #16");
        b.op("BONE", "BYPSB r0 #1 nout");
        let (h, l) = if c == 0 {
            (24, 0)
        } else {
            (colour_delta >> 11, colour_delta & 2047)
        };
        if c > 0 {
            b.op("FT", "ANDAB r14 r15 #16 nout"); // NE: whole colours
        }
        if h != 0 {
            b.op(
                if c == 0 { "BHZ" } else { "BHC" },
                format!("MACAB out r0 #{h}"),
            );
            if c > 0 {
                whole(&mut b);
                b.op("BHC2", format!("MACAB out r0 #{h} ?NE"));
            }
        }
        b.op("B1", "MACAB out r1 r3");
        b.op("B2", "MACAB out r8 r6");
        b.op("SH11", "MACAB out r12 r12 <<11");
        b.op("B3", "MACAB out r1 r4");
        b.op("B4", "MACAB out r8 r7");
        if c == 0 {
            b.write("WHZ", "MACAB out r12 r12 >>15", hi_at(0));
        } else {
            if l != 0 {
                b.op("BLC", format!("MACAB out r0 #{l}"));
                whole(&mut b);
                b.op("BLC2", format!("MACAB out r0 #{l} ?NE"));
            }
            b.op("BHP", format!("MACAB out r12 r12 >>{}", 14 - f));
            whole(&mut b);
            b.op("BH1", "MACAB out r12 r12 >>1 ?NE");
            b.op("BHI", format!("MACAB r10 r12 r12 >>{f} nout"));
            b.write(
                "WLO",
                format!("ANDAB out OUT #{}", (1u32 << f) - 1),
                lo_at(c),
            );
            b.write("WHI", "BYPAS out r10", hi_at(c));
        }
    }
    b.sealed = false;

    // Mantissas: OUT = N·2^v + D·2^15 + ⌊D/2⌋, 16 DIVST steps: 2^15 + m.
    b.new_image();
    b.sealed = true;
    b.op("MD", "SHRAB r3 r5 #1 nout");
    for c in 0..4 {
        load(&mut b, 3 * c + 1);
        load(&mut b, 3 * c + 2);
        b.op("MS1", "ANDAB r0 r1 #2047 nout");
        b.op("MS2", "SRAAB r1 r1 #11 nout");
        b.op("MS3", "ANDAB r10 r8 #2047 nout");
        b.op("MS4", "SRAAB r8 r8 #11 nout");
        for (names, a, bh, bl, to) in [
            // x: e2y·d1 − e1y·d2
            (
                ["NXa", "NXb", "NXc", "NXd"],
                [2, 11],
                [1, 8],
                [0, 10],
                m_at(c),
            ),
            // y: e1x·d2 − e2x·d1
            (
                ["NYa", "NYb", "NYc", "NYd"],
                [9, 13],
                [8, 1],
                [10, 0],
                my_at(c),
            ),
        ] {
            b.cross(names, a, bh, bl);
            if c == 0 {
                b.op("VZ", "SHRAB r14 r15 #12 nout");
            } else {
                b.op("VC1", "SHRAB r14 r15 #8 nout");
                b.op("VC2", "ANDAB r14 r14 #15 nout");
            }
            b.chain();
            for _ in 0..16 {
                b.op("BI1", "MACAB out r5 #2047");
            }
            b.op("BI2", "MACAB out r5 #16");
            b.op("RND", "MACAB out r3 #1");
            b.steps.push(Step::Div);
            b.write("WM", "XORAB out OUT r12", to);
        }
    }
    b.sealed = false;

    let dec = b.ctxs.iter().map(|c| decode(c.name, &c.text)).collect();
    const EDGE_LOADS: [&str; 6] = [
        "BYPAS r0 FBA nout",
        "BYPAS r1 FBA nout",
        "BYPAS r2 FBA nout",
        "BYPAS r8 FBA nout",
        "BYPAS r9 FBA nout",
        "BYPAS r10 FBA nout",
    ];
    Program {
        ctxs: b.ctxs,
        image: b.image,
        index: b.index,
        steps: b.steps,
        dec,
        edge_load: EDGE_LOADS.map(|t| decode("edge load", t)),
        ypre: decode("S_YP", crate::cellsetup::YPRE_TEXT),
        div: decode("DIV", crate::cellsetup::DIV_TEXT),
    }
}

fn decode(name: &str, text: &str) -> Dec {
    let ctx = parse_context(text).unwrap_or_else(|e| panic!("plane context {name}: {e}"));
    Dec::from_context(&ctx)
}

/// The plane setup for sub-pixel bits `s` (1..=4) and fraction bits `f` (1..=10), built once.
///
/// The arithmetic (A2 > 0: the host orders the vertices so, by swapping v1 and v2, which changes no
/// pixel, docs/kernels.md §3.3). With e1 = v1 − v0, e2 = v2 − v0 (grid units), the
/// reference pixel's centre P and u, w = P − v0:
///
/// - `A2 = e1 × e2`, normalised: `D = ⌊A2/2^sA⌋ < 2^15`, computed as
///   `(A2·2^(15−sA)) >> 15`. Every product is exact in the 32-bit OUT: the multiplier's B
///   operand is 12 bits, so each B factor is split at bit 11 (two MACs and a `<<11`).
/// - Barycentric weights of P, 2^15 fixed point: `λ1 = ⌊((u,w) × e2·2^(15−sA) + ⌊D/2⌋)/D⌋`,
///   `λ2` the same with `e1 × (u,w)`; 16 DIVST steps each.
/// - Per channel, from the vertex value c0 and the differences d1, d2 (colours halved when
///   a difference would not fit 16 bits): the base `T = c0·2^15 + λ1·d1 + λ2·d2` plus a
///   fixed rounding offset, shifted to `hi` (and `hi·2^F + lo` for colours).
/// - The mantissas `m = round(N·2^v/D)` for `N = d1·e2y − d2·e1y` (x) and
///   `d2·e1x − d1·e2x` (y), with v = S + F − e − sA (+1 for halved colours): OUT =
///   `N·2^v + D·2^15 + ⌊D/2⌋`, and 16 DIVST steps give `2^15 + m`.
///
/// Variable shifts of OUT are a chain of four predicated constant shifts by 8, 4, 2, 1,
/// whose amount is a nibble of the hint word, tested bit by bit.
pub fn program(s: u32, f: u32) -> &'static Program {
    static P: OnceLock<Vec<OnceLock<Program>>> = OnceLock::new();
    let all = P.get_or_init(|| (0..40).map(|_| OnceLock::new()).collect());
    let (s, f) = (s.clamp(1, 4), f.clamp(1, 10));
    all[((s - 1) * 10 + f - 1) as usize].get_or_init(|| build(s, f))
}

/// Run one cell's plane setup on its FB view `fb` (`[slot][bank]`, what the host sends:
/// the inputs at [`input_at`], xref and yref in their record slots) and its vertices
/// (`cellsetup::INPUTS` order: y then x), through the model's ALU. Returns the FB view
/// after the writes and the 16-bit overflow events.
pub fn run(
    p: &Program,
    mut fb: [[i16; 2]; slot::COUNT],
    vertices: [i16; 6],
) -> ([[i16; 2]; slot::COUNT], u64) {
    let mut c = Cell::default();
    let at = |fb: &[[i16; 2]; slot::COUNT], (sl, bank): (usize, u32)| fb[sl][bank as usize] as u16;
    for st in &p.steps {
        match *st {
            Step::Image(_) => {}
            Step::EdgeLoad(k) => c.exec_dec(&p.edge_load[k], vertices[k] as u16),
            Step::Load { ctx, at: a } => c.exec_dec(&p.dec[ctx], at(&fb, a)),
            Step::LoadCol(sl) => c.exec_dec(&p.ypre, at(&fb, (sl, 1))),
            Step::Op(k) => c.exec_dec(&p.dec[k], 0),
            Step::Div => {
                for _ in 0..16 {
                    c.exec_dec(&p.div, 0);
                }
            }
            Step::Write { ctx, to } => {
                c.exec_dec(&p.dec[ctx], 0);
                fb[to.0][to.1 as usize] = c.out as u16 as i16;
            }
        }
    }
    (fb, c.overflows)
}

/// The hint word: bits 15..12 the depth mantissas' shift v = S + F − e − sA, bits 11..8
/// the colours' (v + 1 when `halved`), bit 4 set for whole (not halved) colours, bits 3..0
/// 15 − sA, where sA normalises A2 (> 0) to 15 bits. `None` when a shift is out of range
/// (pieces of very large triangles: their batch keeps the host's planes).
pub fn hint(a2: i128, s: u32, f: u32, e: u32, halved: bool) -> Option<i16> {
    if a2 <= 0 {
        return None;
    }
    let bits = 128 - a2.leading_zeros();
    let sa = bits.saturating_sub(15);
    let v = (s + f).checked_sub(e + sa)?;
    let vc = v + u32::from(halved);
    if sa > 15 || vc > 15 {
        return None;
    }
    Some(((v << 12) | (vc << 8) | (u32::from(!halved) << 4) | (15 - sa)) as u16 as i16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_fit_and_loops_do_not_reload() {
        for s in 1..=4 {
            for f in 1..=10 {
                let p = program(s, f);
                assert!(p.images() <= 4, "S {s} F {f}: {} images", p.images());
                if (s, f) == (4, 10) {
                    let n: Vec<usize> = (0..p.images()).map(|k| p.image_ctxs(k).len()).collect();
                    eprintln!("S 4 F 10: contexts per image {n:?}");
                }
                for k in 0..p.images() {
                    assert!(p.image_ctxs(k).len() <= IMAGE_CTX);
                }
            }
        }
    }

    #[test]
    fn inputs_are_read_before_their_slots_are_written() {
        let p = program(4, 10);
        let mut written = std::collections::HashSet::new();
        for st in &p.steps {
            match *st {
                Step::Load { at, .. } => {
                    assert!(!written.contains(&at), "{at:?} read after written")
                }
                Step::Write { to, .. } => {
                    written.insert(to);
                }
                _ => {}
            }
        }
        for i in 0..13 {
            assert!(
                written.contains(&input_at(i)),
                "input {i} never overwritten"
            );
        }
    }
}
