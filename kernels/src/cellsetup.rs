//! The per-piece edge setup the cells run at every batch start (docs/kernels.md §3.1): from
//! the triangle's three vertices in input order and the piece's first row, each cell sorts them by y and computes
//! both edge walkers of its piece, `D`, `q = ⌊ΔX/D⌋`, `rr = ΔX mod D`, `k` and `b0`
//! (the record fields of [`crate::piece::Piece`]), and writes them into the FB entries the
//! row step reads. The host sends the vertices instead of these ten values.
//!
//! One description ([`program`]) gives both the contexts and the order they run in: the
//! generator ([`crate::gen`]) emits it as contexts and TinyRISC broadcasts, and [`run`]
//! executes the same context texts through the model's ALU ([`crate::emu::Cell`]) for the
//! host, which sends a batch in this *cell mode* only if every piece's replica gives the
//! host's own values with no 16-bit overflow ([`crate::piece::Piece::cell_ok`]).

use crate::emu::Cell;
use crate::piece::slot;
use model::asm::context::parse_context;
use model::sim::rc_cell::Dec;
use std::sync::OnceLock;

/// Where a setup context lives in the row block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    /// Resident with the kernel (after the pixel loop and its fix-ups): the loads and the
    /// sort, which run while the DMA loads the rest, and the tail, which runs while the
    /// DMA loads the pixel loop back.
    Resident,
    /// In the setup image, loaded over the pixel loop's contexts 0..31 at each batch start.
    Reloaded,
}

#[derive(Clone, Debug)]
pub struct Ctx {
    pub name: &'static str,
    pub text: String,
    pub region: Region,
}

/// The raw inputs, by index: vertex y then vertex x (grid units, input order). Input k is
/// in FB bank 0, slot `INPUTS[k]`, **row-major** (entry `64·slot + 8·row + col`, for
/// row-line broadcasts): slots of values the cells compute, which the host does not send.
/// The half a piece belongs to is not an input: the cells derive it from the piece's first
/// row (the first half's rows have centres above the middle vertex).
pub const INPUTS: [usize; 6] = [
    slot::RRL_DL,
    slot::KL_DR,
    slot::QL_B0L,
    slot::RRR_B0R,
    slot::KR_YPRE,
    slot::QR_JEND,
];

/// What the cells write, as `(slot, bank)`: the long edge in the `…l` fields, the short
/// edge in the `…r` fields.
#[derive(Clone, Copy, Debug)]
pub struct EdgeSlots {
    pub rr: (usize, u32),
    pub q: (usize, u32),
    pub k: (usize, u32),
    pub b0: (usize, u32),
    pub d: (usize, u32),
}

pub const LONG: EdgeSlots = EdgeSlots {
    rr: (slot::RRL_DL, 0),
    q: (slot::QL_B0L, 0),
    k: (slot::KL_DR, 0),
    b0: (slot::QL_B0L, 1),
    d: (slot::RRL_DL, 1),
};
pub const SHORT: EdgeSlots = EdgeSlots {
    rr: (slot::RRR_B0R, 0),
    q: (slot::QR_JEND, 0),
    k: (slot::KR_YPRE, 0),
    b0: (slot::RRR_B0R, 1),
    d: (slot::KL_DR, 1),
};

/// One step of the setup, in program order.
#[derive(Clone, Copy, Debug)]
pub enum Step {
    /// Context `ctx` with input `k` on bus A (8 row-line broadcasts).
    Load { ctx: usize, input: usize },
    /// The column context `S_YP` (r14 ← y_pre) over the record's y_pre (8 column-line
    /// broadcasts).
    LoadYPre,
    /// Context `ctx` in every cell.
    Op(usize),
    /// 16 DIVST steps (the row step's column context `DIV`: `DIVST out r5`).
    Div,
    /// Context `ctx`, then its OUT to FB `(slot, bank)` (8 column-line `wfbi`).
    Write { ctx: usize, to: (usize, u32) },
}

/// The setup for sub-pixel bits `s` (1..=4, docs/kernels.md §2).
#[derive(Clone, Debug)]
pub struct Program {
    pub ctxs: Vec<Ctx>,
    pub steps: Vec<Step>,
    /// Index of each context within its region.
    pub index: Vec<usize>,
    /// Decoded contexts, for [`run`], and the two column contexts it uses.
    dec: Vec<Dec>,
    ypre: Dec,
    div: Dec,
}

impl Program {
    pub fn count(&self, r: Region) -> usize {
        self.ctxs.iter().filter(|c| c.region == r).count()
    }
    /// Row-block context number: resident ones after `resident_base`, reloaded ones from 0.
    pub fn ctx_number(&self, k: usize, resident_base: usize) -> usize {
        match self.ctxs[k].region {
            Region::Resident => resident_base + self.index[k],
            Region::Reloaded => self.index[k],
        }
    }
}

struct Builder {
    ctxs: Vec<Ctx>,
    steps: Vec<Step>,
}

impl Builder {
    fn ctx(&mut self, name: &'static str, text: impl Into<String>, region: Region) -> usize {
        let text = text.into();
        if let Some(k) = self.ctxs.iter().position(|c| c.name == name) {
            assert_eq!(self.ctxs[k].text, text, "setup context {name}");
            return k;
        }
        self.ctxs.push(Ctx { name, text, region });
        self.ctxs.len() - 1
    }
    fn op(&mut self, name: &'static str, text: impl Into<String>, region: Region) {
        let k = self.ctx(name, text, region);
        self.steps.push(Step::Op(k));
    }
    fn write(&mut self, name: &'static str, text: &str, region: Region, to: (usize, u32)) {
        let ctx = self.ctx(name, text, region);
        self.steps.push(Step::Write { ctx, to });
    }
}

/// Registers: r0..r2 vertex y and r8..r10 vertex x (sorted), r4 ΔX, r5 D, r9/r1 the
/// endpoint P (x/y), r12 = 0x8000, r13 = C = 2^(15−S), r14 = Yc1, r3, r6, r7, r11, r15
/// scratch.
fn build(s: u32) -> Program {
    use Region::*;
    let mut b = Builder {
        ctxs: Vec::new(),
        steps: Vec::new(),
    };
    let half = 1u32 << (s - 1);
    // Inputs (resident: they run while the DMA loads the setup image).
    let loads: [(&'static str, &str); 6] = [
        ("LY0", "BYPAS r0 FBA nout"),
        ("LY1", "BYPAS r1 FBA nout"),
        ("LY2", "BYPAS r2 FBA nout"),
        ("LX0", "BYPAS r8 FBA nout"),
        ("LX1", "BYPAS r9 FBA nout"),
        ("LX2", "BYPAS r10 FBA nout"),
    ];
    for (input, (name, text)) in loads.iter().enumerate() {
        let ctx = b.ctx(name, *text, Resident);
        b.steps.push(Step::Load { ctx, input });
    }
    // Stable sort by y (swap when strictly greater): the compare-swap network (0,1), (1,2),
    // (0,1), x travelling with y.
    const SORT: [[&str; 7]; 2] = [
        ["C01", "X01a", "X01b", "X01c", "W01a", "W01b", "W01c"],
        ["C12", "X12a", "X12b", "X12c", "W12a", "W12b", "W12c"],
    ];
    for (i, j) in [(0usize, 1usize), (1, 2), (0, 1)] {
        let n = &SORT[i];
        b.op(n[0], format!("CMPAB r{i} r{j}"), Resident);
        // XOR swap: ri ^= rj, rj ^= ri, ri ^= rj (all on the compare's flags).
        for (k, p) in [i, j, i].into_iter().enumerate() {
            b.op(n[1 + k], format!("XORAB r{p} r{i} r{j} nout ?GT"), Resident);
        }
        for (k, p) in [i, j, i].into_iter().enumerate() {
            b.op(
                n[4 + k],
                format!("XORAB r{} r{} r{} nout ?GT", 8 + p, 8 + i, 8 + j),
                Resident,
            );
        }
    }
    b.steps.push(Step::LoadYPre);
    // Constants.
    b.op("K8a", "BYPSB r12 #-2048 nout", Reloaded);
    b.op("K8b", "SHLAB r12 r12 #4 nout", Reloaded);
    b.op("KCa", "BYPSB r13 #1 nout", Reloaded);
    b.op("KCb", format!("SHLAB r13 r13 #{} nout", 15 - s), Reloaded);
    b.op("YC1", "INCMT r14 r14 nout", Reloaded);
    b.op("YC2", format!("SHLAB r14 r14 #{s} nout"), Reloaded);
    b.op("YC3", format!("ADDAB r14 r14 #{half} nout"), Reloaded);
    // Short edge: first half v0 → v1, second half v1 → v2; P = v1 either way.
    b.op("SP1", "SUBAB r4 r9 r8 nout", Reloaded);
    b.op("SP2", "SUBAB r5 r1 r0 nout", Reloaded);
    b.op("HALF", "CMPAB r14 r1", Resident); // GE: Yc1 ≥ y1, the second half
    b.op("SP3", "SUBAB r4 r10 r9 nout ?GE", Reloaded);
    b.op("SP4", "SUBAB r5 r2 r1 nout ?GE", Reloaded);
    edge(&mut b, s, half, SHORT);
    // Long edge v0 → v2, P = v0.
    b.op("LP1", "SUBAB r4 r10 r8 nout", Reloaded);
    b.op("LP2", "SUBAB r5 r2 r0 nout", Reloaded);
    b.op("LP3", "BYPAS r9 r8 nout", Reloaded);
    b.op("LP4", "BYPAS r1 r0 nout", Reloaded);
    edge(&mut b, s, half, LONG);
    let mut index = Vec::new();
    let mut next = [0usize; 2];
    for c in &b.ctxs {
        let r = usize::from(c.region == Reloaded);
        index.push(next[r]);
        next[r] += 1;
    }
    let dec = b.ctxs.iter().map(|c| decode(c.name, &c.text)).collect();
    Program {
        ctxs: b.ctxs,
        steps: b.steps,
        index,
        dec,
        ypre: decode("S_YP", YPRE_TEXT),
        div: decode("DIV", DIV_TEXT),
    }
}

/// A context text of the generator's own (a bad one is a bug here, not user input).
fn decode(name: &str, text: &str) -> Dec {
    let ctx = parse_context(text).unwrap_or_else(|e| panic!("setup context {name}: {e}"));
    Dec::from_context(&ctx)
}

/// One edge from (r4 ΔX, r5 D, P = (r9, r1)): its five values to `to`.
fn edge(b: &mut Builder, s: u32, half: u32, to: EdgeSlots) {
    use Region::*;
    // q, rr: D·2^15 + ΔX = (2^15 + q)·D + rr.
    b.op("Q1", "MULAB out r5 #16", Reloaded);
    b.op("Q2", "MACAB out r12 r12 <<11", Reloaded); // r12's low 12 bits are 0: ×0
    b.op("Q3", "MACAB out r4 #1", Reloaded);
    b.steps.push(Step::Div);
    b.op("Q4", "XORAB r15 OUT r12 nout", Reloaded); // q = quotient − 2^15
    b.op("Q5", "MACAB out r12 r12 >>8", Resident);
    b.write("Q6", "MACAB r3 r12 r12 >>8", Reloaded, to.rr); // rr = OUT[31:16]
    b.write("WQ", "BYPAS out r15", Reloaded, to.q);
    // T = D·2^15 − M = ((16·D + U·Dh + V·ΔXh)·2^11 + ½·one·D + U·Dl + V·ΔXl), U = −XP,
    // V = YP − Yc1, D = Dh·2^11 + Dl, ΔX = ΔXh·2^11 + ΔXl.
    b.op("R1", "SHRAB r6 r5 #11 nout", Reloaded);
    b.op("R2", "ANDAB r7 r5 #2047 nout", Reloaded);
    b.op("R3", "SRAAB r11 r4 #11 nout", Reloaded);
    b.op("R4", "ANDAB r4 r4 #2047 nout", Reloaded);
    b.op("R5", "NEGAA r9 r9 nout", Reloaded);
    b.op("R6", "SUBAB r1 r1 r14 nout", Reloaded);
    b.op("Q1", "MULAB out r5 #16", Reloaded);
    b.op("P2", "MACAB out r9 r6", Reloaded);
    b.op("P3", "MACAB out r1 r11 <<11", Reloaded);
    b.op("P4", format!("MACAB out r5 #{half}"), Reloaded);
    b.op("P5", "MACAB out r9 r7", Reloaded);
    b.op("P6", format!("MACAB out r1 r4 >>{s}"), Reloaded);
    b.steps.push(Step::Div); // (C − b1)·D + E0
    b.op("P7", "SUBBA r6 OUT r13 nout", Resident); // b1
    b.op("Q5", "MACAB out r12 r12 >>8", Resident);
    b.op("Q5", "MACAB out r12 r12 >>8", Resident); // OUT = E0
    b.op("K1", "SUBBA r7 OUT r5 nout", Resident); // D − E0
    b.op("K2", "SUBAB r7 r7 r3 nout", Resident); // − rr
    b.write("K3", "DECMT out r7", Resident, to.k);
    b.write("B0", "SUBAB out r6 r15", Resident, to.b0);
    b.write("WD", "BYPAS out r5", Resident, to.d);
}

/// The setup program for sub-pixel bits `s` (1..=4), built once.
///
/// The arithmetic, per edge from endpoint P (any endpoint: `XP·D + (Yc − YP)·ΔX` is the
/// same for both), with Yc1 the first row's centre:
///
/// - `q, rr`: DIVST of `D·2^15 + ΔX` by D gives `2^15 + q` and `rr`.
/// - `b1 = ⌈M/(one·D)⌉`, `E0`, with `M = XP·D + (Yc1 − YP)·ΔX − ½·one·D`: the cells form
///   `T = D·2^15 − M` from 16 × 12 products (D and ΔX split at bit 11), shift it right by
///   S (a floor: `⌊−M/one⌋ = −b1·D + E0`), and DIVST by D gives `C − b1` and `E0` with
///   `C = 2^(15−S)`.
/// - `k = D − 1 − E0 − rr`, `b0 = b1 − q`.
///
/// The two edges are the long one (v0 → v2) and the half's short one (v0 → v1 or v1 → v2),
/// not left and right: the row step takes the min and max of the two bounds, so the cells
/// need no orientation test.
pub fn program(s: u32) -> &'static Program {
    static P: [OnceLock<Program>; 4] = [
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
    ];
    let s = s.clamp(1, 4);
    P[s as usize - 1].get_or_init(|| build(s))
}

/// What one cell's setup writes, and its 16-bit overflow events.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Written {
    /// `[slot][bank]`, for the slots the setup writes (others 0).
    pub fb: [[i16; 2]; slot::COUNT],
    pub overflows: u64,
}

/// Run one cell's setup on its inputs ([`INPUTS`] order: y then x) and the record's `y_pre`, through
/// the model's ALU: exactly what the cell computes.
pub fn run(p: &Program, inputs: [i16; 6], y_pre: i16) -> Written {
    let mut c = Cell::default();
    let mut w = Written::default();
    for st in &p.steps {
        match *st {
            Step::Load { ctx, input } => c.exec_dec(&p.dec[ctx], inputs[input] as u16),
            Step::LoadYPre => c.exec_dec(&p.ypre, y_pre as u16),
            Step::Op(k) => c.exec_dec(&p.dec[k], 0),
            Step::Div => {
                for _ in 0..16 {
                    c.exec_dec(&p.div, 0);
                }
            }
            Step::Write { ctx, to } => {
                c.exec_dec(&p.dec[ctx], 0);
                w.fb[to.0][to.1 as usize] = c.out as u16 as i16;
            }
        }
    }
    w.overflows = c.overflows;
    w
}

/// The column context that loads y_pre (also in the generated column block).
pub const YPRE_TEXT: &str = "BYPSB r14 FBB nout";
/// The row step's DIVST context (column block `DIV`).
pub const DIV_TEXT: &str = "DIVST out r5";
