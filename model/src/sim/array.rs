//! The 8 × 8 RC array: cell state, context registers, interconnect and the ops of
//! docs/isa.md §1, timed as architecture.md §4.2–§4.3.
//!
//! Speed by design: state is kept as flat arrays (structure of arrays), contexts are
//! pre-decoded into [`Dec`] once when written to the context memory, and nothing is
//! allocated per cycle. Execution has two implementations with the same effect:
//! [`Array::exec_line`] runs one line's 8 cells (the reference, line by line as the spec
//! reads), and the fast path runs each distinct context of a cycle once over all 64 cells,
//! with the per-cell booleans as 64-bit masks (see "Fast path" below and
//! [`Array::execute`]), by a [`Plan`] of the broadcast's lines worked out when the contexts
//! were written to the context memory.

// Lane loops index several arrays in step: plain index loops read best and vectorise.
#![allow(clippy::needless_range_loop)]

use super::state::{CellState, ZRequest};
use crate::isa::{Cond, Context, ContextError, OperandB, RcOp, Shift};

pub const CELLS: usize = 64;

/// `LINE_CELLS[dir][line][pos]`: row-major cell index of position `pos` of `line` for a row
/// (`dir = 0`: line = row, pos = column) or column broadcast (`dir = 1`: line = column,
/// pos = row), architecture.md §4.2 "Targets".
pub static LINE_CELLS: [[[u8; 8]; 8]; 2] = {
    let mut t = [[[0u8; 8]; 8]; 2];
    let mut l = 0;
    while l < 8 {
        let mut p = 0;
        while p < 8 {
            t[0][l][p] = (8 * l + p) as u8;
            t[1][l][p] = (8 * p + l) as u8;
            p += 1;
        }
        l += 1;
    }
    t
};

const fn at(r: usize, c: usize) -> u8 {
    (8 * (r % 8) + (c % 8)) as u8
}

/// Source codes 16..=29 of mux A (N, S, E, W, QR0..3, QC0..3, XR, XC) resolved to the
/// row-major index of the cell read, per cell (architecture.md §4.3; the array is a torus).
/// Mux B codes 16..=19 (N, S, E, W) use the same first four entries.
pub static NEIGHBOURS: [[u8; 14]; CELLS] = {
    let mut t = [[0u8; 14]; CELLS];
    let mut i = 0;
    while i < CELLS {
        let r = i / 8;
        let c = i % 8;
        t[i][0] = at(r + 7, c); // N: (r-1, c)
        t[i][1] = at(r + 1, c); // S: (r+1, c)
        t[i][2] = at(r, c + 1); // E: (r, c+1)
        t[i][3] = at(r, c + 7); // W: (r, c-1)
        let mut k = 0;
        while k < 4 {
            t[i][4 + k] = at(r, 4 * (c / 4) + k); // QRk
            t[i][8 + k] = at(4 * (r / 4) + k, c); // QCk
            k += 1;
        }
        t[i][12] = at(r, c ^ 4); // XR
        t[i][13] = at(r ^ 4, c); // XC
        i += 1;
    }
    t
};

/// `op` of a [`Dec`] that holds a word which is not a valid context.
pub const OP_INVALID: u8 = 0xff;
/// `b` of a [`Dec`] whose B operand is the constant.
pub const B_IMM: u8 = 0xff;

/// A pre-decoded context word: what a cell needs to execute, with no bit fiddling left.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dec {
    /// `RcOp as u8`, or [`OP_INVALID`].
    pub op: u8,
    /// Mux A code (0..=31).
    pub a: u8,
    /// Mux B code (0..=22), or [`B_IMM`].
    pub b: u8,
    /// The constant sign-extended to 16 bits (label for PBRAN/PTARG, mask for ZSTOR).
    pub imm: u16,
    pub rd: u8,
    pub wr: bool,
    pub wo: bool,
    /// Condition as a truth table on the flags: bit `2·Z + N` set when the condition holds.
    pub cmask: u8,
    pub shl: bool,
    pub sh: u8,
}

const fn cond_mask(c: Cond) -> u8 {
    let mut m = 0u8;
    let mut k = 0;
    while k < 4 {
        let z = k & 2 != 0;
        let n = k & 1 != 0;
        let holds = match c {
            Cond::Al => true,
            Cond::Eq => z,
            Cond::Ne => !z,
            Cond::Lt => n,
            Cond::Ge => !n,
            Cond::Gt => !z && !n,
            Cond::Le => z || n,
            Cond::Nv => false,
        };
        if holds {
            m |= 1 << k;
        }
        k += 1;
    }
    m
}

impl Dec {
    pub const KEEPP: Dec = Dec {
        op: RcOp::Keepp as u8,
        a: 0,
        b: 0,
        imm: 0,
        rd: 0,
        wr: false,
        wo: false,
        cmask: cond_mask(Cond::Al),
        shl: false,
        sh: 0,
    };
    pub const INVALID: Dec = Dec {
        op: OP_INVALID,
        ..Dec::KEEPP
    };

    /// Decode a context word via the one ISA definition ([`Context::decode`]).
    pub fn from_word(w: u32) -> Result<Dec, ContextError> {
        Context::decode(w).map(|c| Dec::from_context(&c))
    }

    /// Decode, mapping invalid words to [`Dec::INVALID`] (reported when executed).
    pub fn from_word_or_invalid(w: u32) -> Dec {
        Dec::from_word(w).unwrap_or(Dec::INVALID)
    }

    pub fn from_context(c: &Context) -> Dec {
        let (b, imm, shl, sh) = match c.b {
            OperandB::Imm(k) => (B_IMM, k as u16, false, 0),
            OperandB::Src(s, shift) => {
                let (shl, sh) = match shift {
                    Shift::None => (false, 0),
                    Shift::Left(n) => (true, n),
                    Shift::Right(n) => (false, n),
                };
                (s.code() as u8, 0, shl, sh)
            }
        };
        let shape = c.op.shape();
        Dec {
            op: c.op as u8,
            // Unused operands are canonical zeros anyway; keep what decode gave.
            a: if shape.uses_a() { c.a.code() as u8 } else { 0 },
            b,
            imm,
            rd: c.rd,
            wr: c.wr,
            wo: c.wo,
            cmask: cond_mask(c.cond),
            shl,
            sh,
        }
    }

    #[inline(always)]
    pub fn holds(&self, z: bool, n: bool) -> bool {
        (self.cmask >> ((z as u8) << 1 | n as u8)) & 1 != 0
    }
}

// Op codes as u8 constants for matching on `Dec::op`.
const KEEPP: u8 = RcOp::Keepp as u8;
const BYPAS: u8 = RcOp::Bypas as u8;
const BYPSB: u8 = RcOp::Bypsb as u8;
const INCMT: u8 = RcOp::Incmt as u8;
const DECMT: u8 = RcOp::Decmt as u8;
const ADDAB: u8 = RcOp::Addab as u8;
const SUBAB: u8 = RcOp::Subab as u8;
const SUBBA: u8 = RcOp::Subba as u8;
const ANDAB: u8 = RcOp::Andab as u8;
const ORRAB: u8 = RcOp::Orrab as u8;
const XORAB: u8 = RcOp::Xorab as u8;
const NOTAA: u8 = RcOp::Notaa as u8;
const SHLAB: u8 = RcOp::Shlab as u8;
const SHRAB: u8 = RcOp::Shrab as u8;
const SRAAB: u8 = RcOp::Sraab as u8;
const MULAB: u8 = RcOp::Mulab as u8;
const MACAB: u8 = RcOp::Macab as u8;
const ABSAA: u8 = RcOp::Absaa as u8;
const ABSDF: u8 = RcOp::Absdf as u8;
const MINAB: u8 = RcOp::Minab as u8;
const MAXAB: u8 = RcOp::Maxab as u8;
const CMPAB: u8 = RcOp::Cmpab as u8;
const NEGAA: u8 = RcOp::Negaa as u8;
const DIVST: u8 = RcOp::Divst as u8;
const PBRAN: u8 = RcOp::Pbran as u8;
const PTARG: u8 = RcOp::Ptarg as u8;
const ZSTOR: u8 = RcOp::Zstor as u8;

/// The 32-bit result `R` of an ALU op (docs/isa.md §1 "Operations"), before the shifter.
/// `a`, `b` are the 16-bit operands, `out` the cell's own 32-bit OUT.
#[inline(always)]
pub fn alu(op: u8, a: u16, b: u16, out: u32) -> u32 {
    let sa = a as i16 as i32;
    let sb = b as i16 as i32;
    // sext(b[11:0]): the multiplier is 16 × 12.
    let b12 = (((b << 4) as i16) >> 4) as i32;
    let sh = (b & 15) as u32;
    (match op {
        BYPAS => sa,
        BYPSB => sb,
        INCMT => sa.wrapping_add(1),
        DECMT => sa.wrapping_sub(1),
        ADDAB => sa.wrapping_add(sb),
        SUBAB | CMPAB => sa.wrapping_sub(sb),
        SUBBA => sb.wrapping_sub(sa),
        ANDAB => sa & sb,
        ORRAB => sa | sb,
        XORAB => sa ^ sb,
        NOTAA => !sa,
        SHLAB => ((sa as u32) << sh) as i32,
        SHRAB => ((a as u32) >> sh) as i32,
        SRAAB => sa >> sh,
        MULAB => sa.wrapping_mul(b12),
        MACAB => (out as i32).wrapping_add(sa.wrapping_mul(b12)),
        ABSAA => sa.wrapping_abs(),
        ABSDF => sa.wrapping_sub(sb).wrapping_abs(),
        MINAB => sa.min(sb),
        MAXAB => sa.max(sb),
        NEGAA => sa.wrapping_neg(),
        DIVST => {
            // t = OUT·2 (33 bits); compare/subtract on t[32:16]; quotient bit into t[0].
            let t = (out as u64) << 1;
            let hi = t >> 16;
            let d = b as u64;
            let t = if hi >= d {
                ((hi - d) << 16) | (t & 0xffff) | 1
            } else {
                t
            };
            t as u32 as i32
        }
        _ => 0,
    }) as u32
}

/// The output shifter: `R << n` or `R >>> n` (arithmetic).
#[inline(always)]
pub fn shift(r: u32, left: bool, n: u8) -> u32 {
    if left {
        r << n
    } else {
        ((r as i32) >> n) as u32
    }
}

/// What the cells latch at the end of a cycle (architecture.md §4.2): one context per line
/// of a broadcast and the FB bus values per cell.
#[derive(Clone, Debug)]
pub struct Latch {
    /// Direction: false = row broadcast, true = column broadcast.
    pub dir: bool,
    /// Lines that the broadcast targets.
    pub hit: [bool; 8],
    pub raw: [u32; 8],
    pub dec: [Dec; 8],
    /// Per cell (row-major); 0 where no bank drives the bus.
    pub fba: [u16; CELLS],
    pub fbb: [u16; CELLS],
    /// Some FB value is non-zero (lets the no-FB path skip clearing).
    pub fb_any: bool,
    /// The [`Plan`] of `dec` when known (copied from the context memory); `None`: worked
    /// out when latched.
    pub plan: Option<Plan>,
}

impl Default for Latch {
    fn default() -> Self {
        Latch {
            dir: false,
            hit: [false; 8],
            raw: [0; 8],
            dec: [Dec::KEEPP; 8],
            fba: [0; CELLS],
            fbb: [0; CELLS],
            fb_any: false,
            plan: Some(Plan::ALL_KEEPP),
        }
    }
}

/// One context index of a block, all 8 sets: raw words and their decoded form.
#[derive(Clone, Copy, Debug)]
pub struct CtxLines {
    pub raw: [u32; 8],
    pub dec: [Dec; 8],
    /// All 8 words are the same.
    pub uniform: bool,
    pub plan: Plan,
    /// `single[l]`: the plan of a broadcast of set `l` to line `l` only ([`Plan::single`]).
    pub single: [Plan; 8],
    /// `raw`/`dec` were written since `uniform`, `plan` and `single` were worked out.
    pub stale: bool,
}

impl CtxLines {
    pub const RESET: CtxLines = CtxLines {
        raw: [0; 8],
        dec: [Dec::KEEPP; 8],
        uniform: true,
        plan: Plan::ALL_KEEPP,
        single: [Plan::ALL_KEEPP; 8],
        stale: false,
    };

    /// Work out the derived fields from `raw` / `dec`.
    pub fn refresh(&mut self) {
        self.uniform = self.raw.iter().all(|&x| x == self.raw[0]);
        self.plan = Plan::of(&self.raw, &self.dec);
        for (l, p) in self.single.iter_mut().enumerate() {
            *p = Plan::single(l, &self.dec[l]);
        }
        self.stale = false;
    }
}

/// How the 8 line contexts of a broadcast execute, worked out once when the contexts are
/// written to the context memory (a broadcast of a resident context then costs no
/// per-line classification): which lines only count (KEEPP), which take effect one by one
/// (PTARG, PBRAN, ZSTOR) and which distinct ordinary contexts run, each once over the lanes
/// of every line holding it. Lines as bit masks (bit `l` = line `l`).
// Aligned so that copies are whole words: byte-aligned, its copy out of an `Option` went
// through the stack in pieces and stalled on store forwarding (measured on the latch).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(align(8))]
pub struct Plan {
    pub keepp: u8,
    /// PTARG / PBRAN / ZSTOR lines.
    pub special: u8,
    /// Some line holds an invalid word (the per-line loop reports it in line order).
    pub invalid: bool,
    /// Some ordinary context reads OUT (a neighbour's or its own).
    pub reads_outs: bool,
    /// Distinct ordinary contexts: (first line holding it, lines holding it).
    pub groups: [(u8, u8); 8],
    pub ngroups: u8,
}

impl Plan {
    pub const ALL_KEEPP: Plan = Plan {
        keepp: 0xff,
        special: 0,
        invalid: false,
        reads_outs: false,
        groups: [(0, 0); 8],
        ngroups: 0,
    };

    /// The plan of a broadcast to line `line` only (the others hold KEEPP).
    pub fn single(line: usize, dec: &Dec) -> Plan {
        let bit = 1u8 << (line & 7);
        let mut p = Plan {
            keepp: !bit,
            ..Plan::ALL_KEEPP
        };
        match dec.op {
            KEEPP => p.keepp = 0xff,
            OP_INVALID => p.invalid = true,
            PTARG | PBRAN | ZSTOR => p.special = bit,
            _ => {
                p.reads_outs = reads_outs(dec);
                p.groups[0] = ((line & 7) as u8, bit);
                p.ngroups = 1;
            }
        }
        p
    }

    /// The plan of line contexts `dec` (raw words `raw`; equal words decode equally).
    pub fn of(raw: &[u32; 8], dec: &[Dec; 8]) -> Plan {
        let mut p = Plan {
            keepp: 0,
            ..Plan::ALL_KEEPP
        };
        for l in 0..8 {
            let bit = 1u8 << l;
            match dec[l].op {
                KEEPP => p.keepp |= bit,
                OP_INVALID => p.invalid = true,
                PTARG | PBRAN | ZSTOR => p.special |= bit,
                _ => {
                    p.reads_outs |= reads_outs(&dec[l]);
                    let n = p.ngroups as usize;
                    match p.groups[..n]
                        .iter_mut()
                        .find(|g| raw[g.0 as usize] == raw[l])
                    {
                        Some(g) => g.1 |= bit,
                        None => {
                            p.groups[n] = (l as u8, bit);
                            p.ngroups += 1;
                        }
                    }
                }
            }
        }
        p
    }
}

/// Per-cycle cell counters (architecture.md §4.3 classes of a cell-cycle).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CellCounters {
    /// Awake cell-cycles executing a non-KEEPP context that took effect (incl. PBRAN, PTARG).
    pub executed: u64,
    /// Awake cell-cycles whose op's predicate failed.
    pub predicated_off: u64,
    /// Awake cell-cycles executing KEEPP.
    pub idle: u64,
    /// Cell-cycles asleep at the start of the cycle.
    pub sleeping: u64,
    /// Sleeping cells woken by PTARG.
    pub woken: u64,
    /// Awake cells put to sleep by PBRAN.
    pub slept: u64,
    /// `wr` stored S[15:0] with S ≠ sext(S[15:0]) (docs/isa.md §1).
    pub overflow16: u64,
}

/// A Z request formed in an execute cycle, with the requesting cell.
#[derive(Clone, Copy, Debug, Default)]
pub struct ZArb {
    /// Winner per port: lowest-index cell (architecture.md §4.7).
    pub win: [Option<(u8, ZRequest)>; 2],
    /// All requests per port this cycle.
    pub count: [u32; 2],
}

/// An invalid context word reached a cell.
#[derive(Clone, Copy, Debug)]
pub struct BadContext {
    pub cell: usize,
    pub word: u32,
}

/// Array state, structure of arrays, row-major cell index `8·row + col`.
#[derive(Clone, Debug)]
pub struct Array {
    /// Register-major: `regs[k][cell]` (a row's cells are contiguous per register).
    pub regs: [[u16; CELLS]; 16],
    pub out: [u32; CELLS],
    /// Flags and the awake bit as bytes 0/1 (vectorisable lanes).
    pub z: [u8; CELLS],
    pub n: [u8; CELLS],
    pub awake: [u8; CELLS],
    /// `awake` as a mask (bit i = cell i), kept in step with it by every write.
    awake_mask: u64,
    pub tag: [u8; CELLS],
    pub fba: [u16; CELLS],
    pub fbb: [u16; CELLS],
    /// Context registers, held per line of the broadcast that loaded them (a broadcast
    /// delivers one context per line, so this is exact); untargeted lines hold KEEPP.
    pub line_raw: [u32; 8],
    pub line_dec: [Dec; 8],
    pub line_hit: [bool; 8],
    pub dir: bool,
    /// A broadcast's contexts are in the context registers (executing this cycle).
    pub loaded: bool,
    fb_any: bool,
    /// All 8 lines hold the same context (fast path 1 of [`Array::execute`]).
    uniform: bool,
    /// The plan of `line_dec` (fast path 2).
    plan: Plan,
    /// Run [`Array::execute_reference`] instead of the fast path (for cross-checks).
    reference: bool,
    /// The CPU runs the AVX2 build of the fast path (detected once, at construction).
    avx2: bool,
}

impl Default for Array {
    fn default() -> Self {
        Array::new()
    }
}

impl Array {
    pub fn new() -> Self {
        Array {
            regs: [[0; CELLS]; 16],
            out: [0; CELLS],
            z: [0; CELLS],
            n: [0; CELLS],
            awake: [1; CELLS],
            awake_mask: u64::MAX,
            tag: [0; CELLS],
            fba: [0; CELLS],
            fbb: [0; CELLS],
            line_raw: [0; 8],
            line_dec: [Dec::KEEPP; 8],
            line_hit: [false; 8],
            dir: false,
            loaded: false,
            fb_any: false,
            uniform: false,
            plan: Plan::ALL_KEEPP,
            reference: false,
            avx2: has_avx2(),
        }
    }

    /// Use the reference (line-by-line) execution instead of the 64-lane fast path. Same
    /// results, slower; for cross-checking the fast path.
    pub fn set_reference(&mut self, on: bool) {
        self.reference = on;
    }
    pub fn reference(&self) -> bool {
        self.reference
    }

    /// Line of cell `i` in the current context registers' direction.
    #[inline]
    fn line_of(&self, i: usize) -> usize {
        if self.dir {
            i % 8
        } else {
            i / 8
        }
    }

    /// One cell as the shared state type (architecture.md §5).
    pub fn cell(&self, i: usize) -> CellState {
        let l = self.line_of(i);
        let hit = self.loaded && self.line_hit[l];
        CellState {
            regs: std::array::from_fn(|k| self.regs[k][i]),
            out: self.out[i],
            z: self.z[i] != 0,
            n: self.n[i] != 0,
            awake: self.awake[i] != 0,
            tag: self.tag[i],
            ctx: if hit { self.line_raw[l] } else { 0 },
            fba: self.fba[i],
            fbb: self.fbb[i],
            dir: hit && self.dir,
        }
    }

    /// Overwrite a cell's data state (registers, OUT, flags, awake, tag). The context register
    /// and FB latches are left alone: they belong to the broadcast pipeline.
    pub fn poke(&mut self, i: usize, s: &CellState) {
        for k in 0..16 {
            self.regs[k][i] = s.regs[k];
        }
        self.out[i] = s.out;
        self.z[i] = s.z as u8;
        self.n[i] = s.n as u8;
        self.awake[i] = s.awake as u8;
        self.awake_mask = (self.awake_mask & !(1 << i)) | ((s.awake as u64) << i);
        self.tag[i] = s.tag & 15;
    }

    pub fn awake_count(&self) -> u32 {
        self.awake.iter().map(|&a| a as u32).sum()
    }

    /// End-of-cycle latch (architecture.md §4.2): the broadcast's contexts and FB values, or,
    /// when no context reaches the cells, KEEPP and zeros.
    pub fn latch(&mut self, l: Option<&Latch>) {
        match l {
            Some(l) => {
                self.loaded = true;
                self.dir = l.dir;
                self.line_hit = l.hit;
                self.line_raw = l.raw;
                self.line_dec = l.dec;
                self.uniform = l.hit == [true; 8] && l.raw.iter().all(|&w| w == l.raw[0]);
                self.plan = l.plan.unwrap_or_else(|| Plan::of(&l.raw, &l.dec));
                if l.fb_any || self.fb_any {
                    self.fba = l.fba;
                    self.fbb = l.fbb;
                }
                self.fb_any = l.fb_any;
            }
            None => {
                // Only `loaded` matters: with it clear nothing reads the line contexts
                // (execution runs KEEPP, [`Array::cell`] reports no context) and the next
                // latch overwrites them all.
                self.loaded = false;
                if self.fb_any {
                    self.fba = [0; CELLS];
                    self.fbb = [0; CELLS];
                    self.fb_any = false;
                }
            }
        }
    }

    /// End-of-cycle latch of a cbcast to all lines (no FB data): line `l` gets set `l` of
    /// the context. The same as [`Array::latch`] with the equivalent [`Latch`].
    #[inline]
    pub fn latch_lines(&mut self, dir: bool, c: &CtxLines) {
        self.loaded = true;
        self.dir = dir;
        self.line_hit = [true; 8];
        self.line_raw = c.raw;
        self.line_dec = c.dec;
        self.uniform = c.uniform;
        self.plan = c.plan;
        if self.fb_any {
            self.fba = [0; CELLS];
            self.fbb = [0; CELLS];
            self.fb_any = false;
        }
    }

    /// Execute the context registers for one cycle (architecture.md §4.3). Reads the state at
    /// the start of the cycle, updates it in place; Z requests go to `zarb`.
    ///
    /// There are two implementations with the same effect (including the counters):
    /// [`Array::execute_reference`] runs every line through [`Array::exec_line`], the spec
    /// line by line; the fast path below runs each distinct ordinary context once over all
    /// 64 lanes ([`Array::exec_lanes`]) with the per-cell booleans (awake, flags, "executes")
    /// as 64-bit masks. `tests/sim_fastpath.rs` runs random contexts, states and command
    /// streams through both (`Module::set_reference_path`).
    pub fn execute(&mut self, cnt: &mut CellCounters, zarb: &mut ZArb) -> Result<(), BadContext> {
        if !self.loaded {
            // No broadcast reached the cells: every cell runs KEEPP.
            let aw = self.awake_bits().count_ones() as u64;
            cnt.idle += aw;
            cnt.sleeping += CELLS as u64 - aw;
            return Ok(());
        }
        if self.reference {
            return self.execute_reference(cnt, zarb);
        }
        // The fast path is plain Rust compiled twice: for the baseline target and, picked at
        // run time when the CPU has it, with AVX2 (twice the vector width; same results).
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is only set when the CPU supports every feature
            // `execute_fast_avx2` is compiled for (`has_avx2`, at construction).
            return unsafe { self.execute_fast_avx2(cnt, zarb) };
        }
        self.execute_fast(cnt, zarb)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt,bmi1")]
    fn execute_fast_avx2(
        &mut self,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) -> Result<(), BadContext> {
        self.execute_fast(cnt, zarb)
    }

    /// The fast path of [`Array::execute`] (context registers loaded).
    #[inline(always)]
    fn execute_fast(&mut self, cnt: &mut CellCounters, zarb: &mut ZArb) -> Result<(), BadContext> {
        // Fast path 1: all 8 lines hold the same context (SIMD over the whole array, the
        // common case): one 64-lane pass.
        if self.uniform {
            let d = self.line_dec[0];
            match d.op {
                KEEPP => {
                    let aw = self.awake_bits().count_ones() as u64;
                    cnt.idle += aw;
                    cnt.sleeping += CELLS as u64 - aw;
                    return Ok(());
                }
                PTARG | PBRAN => {
                    let awake = self.awake_bits();
                    self.exec_branch_lanes(&d, u64::MAX, awake, cnt);
                    return Ok(());
                }
                // ZSTOR and invalid words: the general path below (per line, in line order).
                ZSTOR | OP_INVALID => {}
                _ => {
                    // The plan of a uniform broadcast: one group, this context.
                    let outs = if self.plan.reads_outs {
                        self.outs()
                    } else {
                        [0; CELLS]
                    };
                    let awake = self.awake_bits();
                    self.exec_lanes(&d, u64::MAX, awake, &outs, cnt);
                    return Ok(());
                }
            }
        }
        if self.plan.invalid {
            return self.execute_lines(cnt, zarb);
        }
        // Fast path 2 (general), by the plan worked out when the contexts were written: KEEPP
        // lines only count; PBRAN/PTARG/ZSTOR lines take effect in line order (they touch
        // only their own line's cells, so the start-of-cycle awake mask stays exact for the
        // others); each distinct ordinary context runs once over the lanes of its lines.
        let p = self.plan;
        let dir = self.dir as usize;
        let awake = self.awake_bits();
        if p.keepp != 0 {
            let lanes = lines_lanes(dir, p.keepp);
            let n = (awake & lanes).count_ones() as u64;
            cnt.idle += n;
            cnt.sleeping += lanes.count_ones() as u64 - n;
        }
        let mut special = p.special;
        while special != 0 {
            let l = special.trailing_zeros() as usize;
            special &= special - 1;
            let d = self.line_dec[l];
            let lanes = LINE_MASK[dir][l];
            if d.op == ZSTOR {
                self.exec_zstor_line(&d, dir, l, awake & lanes, cnt, zarb);
            } else {
                self.exec_branch_lanes(&d, lanes, awake & lanes, cnt);
            }
        }
        if p.ngroups == 0 {
            return Ok(());
        }
        let outs = if p.reads_outs {
            self.outs()
        } else {
            [0; CELLS]
        };
        for &(first, lines) in &p.groups[..p.ngroups as usize] {
            let lanes = lines_lanes(dir, lines);
            let aw = awake & lanes;
            if aw == 0 {
                // Every cell of these lines sleeps: sleeping cells ignore ordinary contexts.
                cnt.sleeping += lanes.count_ones() as u64;
                continue;
            }
            let d = self.line_dec[first as usize];
            if p.ngroups > 3 {
                // Many distinct contexts: per-line lanes are cheaper than several 64-lane passes.
                let mut m = lines;
                while m != 0 {
                    let l = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if awake & LINE_MASK[dir][l] == 0 {
                        cnt.sleeping += 8;
                    } else if dir == 0 {
                        self.exec_line::<0>(l, &d, &outs, cnt, zarb);
                    } else {
                        self.exec_line::<1>(l, &d, &outs, cnt, zarb);
                    }
                }
            } else {
                self.exec_lanes(&d, lanes, aw, &outs, cnt);
            }
        }
        Ok(())
    }

    /// Fast path 2 line by line (a line holds an invalid word): lines in order; PBRAN/PTARG/
    /// ZSTOR take effect as they come, an invalid line stops the cycle there; the distinct
    /// ordinary contexts are collected and each run once with a lane mask (or per line when
    /// there are many), lines whose cells all sleep only count (sleeping cells ignore
    /// everything but PTARG).
    #[inline(never)]
    fn execute_lines(&mut self, cnt: &mut CellCounters, zarb: &mut ZArb) -> Result<(), BadContext> {
        let dir = self.dir as usize;
        // Awake cells at the start of the cycle. PBRAN/PTARG change only their own line's
        // cells, so the mask stays exact for the other lines.
        let awake = self.awake_bits();
        // Ordinary contexts: (a line holding it, the lanes of every line holding it).
        let mut groups = [(0usize, 0u64); 8];
        let mut ng = 0;
        let mut asleep = 0;
        for l in 0..8 {
            let op = self.line_dec[l].op;
            let lanes = LINE_MASK[dir][l];
            let aw = awake & lanes;
            match op {
                KEEPP => {
                    let n = aw.count_ones() as u64;
                    cnt.idle += n;
                    cnt.sleeping += 8 - n;
                }
                OP_INVALID => {
                    return Err(BadContext {
                        cell: LINE_CELLS[dir][l][0] as usize,
                        word: self.line_raw[l],
                    });
                }
                PTARG | PBRAN => {
                    let d = self.line_dec[l];
                    self.exec_branch_lanes(&d, lanes, aw, cnt);
                }
                ZSTOR => {
                    let d = self.line_dec[l];
                    self.exec_zstor_line(&d, dir, l, aw, cnt, zarb);
                }
                // An ordinary context on a line that sleeps: counted with the other ordinary
                // lines, once no invalid line has stopped the cycle.
                _ if aw == 0 => asleep += 8,
                _ => {
                    // Equal words decode equally: group by the raw word.
                    let w = self.line_raw[l];
                    match groups[..ng].iter_mut().find(|g| self.line_raw[g.0] == w) {
                        Some(g) => g.1 |= lanes,
                        None => {
                            groups[ng] = (l, lanes);
                            ng += 1;
                        }
                    }
                }
            }
        }
        cnt.sleeping += asleep;
        if ng == 0 {
            return Ok(());
        }
        let outs = self.outs();
        for &(first, lanes) in &groups[..ng] {
            let d = self.line_dec[first];
            if ng > 2 {
                // Many distinct contexts: per-line lanes are cheaper than several 64-lane passes.
                for l in 0..8 {
                    if lanes & LINE_MASK[dir][l] != 0 {
                        if dir == 0 {
                            self.exec_line::<0>(l, &d, &outs, cnt, zarb);
                        } else {
                            self.exec_line::<1>(l, &d, &outs, cnt, zarb);
                        }
                    }
                }
            } else {
                self.exec_lanes(&d, lanes, awake & lanes, &outs, cnt);
            }
        }
        Ok(())
    }

    /// The reference implementation of [`Array::execute`] (for a loaded context register):
    /// each line's 8 cells through [`Array::exec_line`]. Lines are taken in order; PBRAN, PTARG
    /// and ZSTOR lines take effect as they come and an invalid line ends the cycle with an
    /// error, the ordinary lines run once all lines are checked (as in the fast path; the
    /// order only matters for the state left behind by an error, lines are disjoint).
    fn execute_reference(
        &mut self,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) -> Result<(), BadContext> {
        let outs = self.outs();
        let dir = self.dir as usize;
        let mut ordinary = [false; 8];
        for l in 0..8 {
            let d = self.line_dec[l];
            match d.op {
                KEEPP => {
                    let aw: u64 = LINE_CELLS[dir][l]
                        .iter()
                        .map(|&i| self.awake[i as usize] as u64)
                        .sum();
                    cnt.idle += aw;
                    cnt.sleeping += 8 - aw;
                }
                OP_INVALID => {
                    return Err(BadContext {
                        cell: LINE_CELLS[dir][l][0] as usize,
                        word: self.line_raw[l],
                    })
                }
                PTARG | PBRAN | ZSTOR => self.exec_line_dir(l, &d, &outs, cnt, zarb),
                _ => ordinary[l] = true,
            }
        }
        for l in 0..8 {
            if ordinary[l] {
                let d = self.line_dec[l];
                self.exec_line_dir(l, &d, &outs, cnt, zarb);
            }
        }
        Ok(())
    }

    fn exec_line_dir(
        &mut self,
        l: usize,
        d: &Dec,
        outs: &[u16; CELLS],
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) {
        if self.dir {
            self.exec_line::<1>(l, d, outs, cnt, zarb);
        } else {
            self.exec_line::<0>(l, d, outs, cnt, zarb);
        }
    }

    // ----- Fast path: 64 lanes at once -----
    //
    // Per-cell booleans become u64 masks (bit i = cell i, row-major): `lanes` are the cells
    // the context reaches, `act` those that are awake and whose predicate holds. Values stay
    // in the flat arrays; every loop below is a fixed 64-lane loop over contiguous arrays
    // that the compiler vectorises, and the common case (every lane active) writes without
    // blending.

    /// OUT[15:0] of every cell (what neighbour, quadrant, express and OUT sources read).
    #[inline(always)]
    fn outs(&self) -> [u16; CELLS] {
        let mut o = [0u16; CELLS];
        for i in 0..CELLS {
            o[i] = self.out[i] as u16;
        }
        o
    }

    #[inline(always)]
    fn awake_bits(&self) -> u64 {
        debug_assert_eq!(self.awake_mask, bits(&self.awake));
        self.awake_mask
    }

    /// Cells whose flags satisfy the condition truth table `cmask` ([`Dec::cmask`]).
    #[inline(always)]
    fn cond_bits(&self, cmask: u8) -> u64 {
        if cmask == 0xf {
            return u64::MAX;
        }
        let (z, n) = (bits(&self.z), bits(&self.n));
        let c = |k: u8| 0u64.wrapping_sub(((cmask >> k) & 1) as u64);
        (c(0) & !z & !n) | (c(1) & !z & n) | (c(2) & z & !n) | (c(3) & z & n)
    }

    /// PBRAN / PTARG on the cells of `lanes` (architecture.md §4.3): PTARG wakes the sleepers
    /// whose tag is the label, PBRAN puts the awake cells whose condition holds to sleep.
    #[inline(always)]
    /// `awake` is the awake cells of `lanes`.
    fn exec_branch_lanes(&mut self, d: &Dec, lanes: u64, awake: u64, cnt: &mut CellCounters) {
        let n_awake = awake.count_ones() as u64;
        cnt.sleeping += lanes.count_ones() as u64 - n_awake;
        cnt.executed += n_awake;
        if d.op == PTARG {
            let mut tagged = 0u64;
            if d.imm <= 0xff {
                let l = d.imm as u8;
                for i in 0..CELLS {
                    tagged |= ((self.tag[i] == l) as u64) << i;
                }
            }
            let wake = lanes & !awake & tagged;
            cnt.woken += wake.count_ones() as u64;
            for_bits(wake, |i| self.awake[i] = 1);
            self.awake_mask |= wake;
        } else {
            let sleep = awake & self.cond_bits(d.cmask);
            cnt.slept += sleep.count_ones() as u64;
            let tag = d.imm as u8;
            for_bits(sleep, |i| {
                self.awake[i] = 0;
                self.tag[i] = tag;
            });
            self.awake_mask &= !sleep;
        }
    }

    /// ZSTOR on line `l` (direction `dir`), whose awake cells are `awake`: the cells whose
    /// predicate holds and whose position is in the mask request (architecture.md §4.7).
    #[inline(always)]
    fn exec_zstor_line(
        &mut self,
        d: &Dec,
        dir: usize,
        l: usize,
        awake: u64,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) {
        let act = awake & self.cond_bits(d.cmask);
        let (n_awake, n_act) = (awake.count_ones() as u64, act.count_ones() as u64);
        cnt.sleeping += 8 - n_awake;
        cnt.executed += n_act;
        cnt.predicated_off += n_awake - n_act;
        // The line's acting cells by position, and of those the ones in the mask.
        let by_pos = if dir == 0 {
            (act >> (8 * l)) & 0xff
        } else {
            // Bit l of every byte, gathered into one byte (as in `bits`).
            ((act >> l) & 0x0101_0101_0101_0101).wrapping_mul(0x0102_0408_1020_4080) >> 56
        };
        let mut send = by_pos & d.imm as u64 & 0xff;
        while send != 0 {
            let p = send.trailing_zeros() as usize;
            send &= send - 1;
            self.zstor(LINE_CELLS[dir][l][p] as usize, p, d.rd, zarb);
        }
    }

    /// Execute an ordinary (ALU) context on the cells of `lanes`, all 64 lanes at once.
    #[inline(always)]
    /// `awake` is the awake cells of `lanes`.
    fn exec_lanes(
        &mut self,
        d: &Dec,
        lanes: u64,
        awake: u64,
        outs: &[u16; CELLS],
        cnt: &mut CellCounters,
    ) {
        let act = awake & self.cond_bits(d.cmask);
        let (n_lanes, n_awake, n_act) = (
            lanes.count_ones() as u64,
            awake.count_ones() as u64,
            act.count_ones() as u64,
        );
        cnt.sleeping += n_lanes - n_awake;
        cnt.executed += n_act;
        cnt.predicated_off += n_awake - n_act;
        if act == 0 {
            return;
        }
        let mut r = self.alu_lanes(d, outs);
        // The lane mask as bytes, once for every blended write below.
        let m = if act == u64::MAX {
            [0xff; CELLS]
        } else {
            lanes8(act)
        };
        if d.op == CMPAB {
            // Compare to flags: Z, N only, no shift (docs/isa.md).
            self.write_flags(&r, act, &m);
            return;
        }
        if d.sh != 0 {
            let n = d.sh as u32;
            if d.shl {
                for x in r.iter_mut() {
                    *x <<= n;
                }
            } else {
                for x in r.iter_mut() {
                    *x = ((*x as i32) >> n) as u32;
                }
            }
        }
        if d.wr {
            cnt.overflow16 += self.write_reg(d.rd as usize & 15, &r, act, &m) as u64;
        }
        if d.wo {
            if act == u64::MAX {
                self.out = r;
            } else {
                for i in 0..CELLS {
                    let m32 = m[i] as i8 as i32 as u32;
                    self.out[i] = (self.out[i] & !m32) | (r[i] & m32);
                }
            }
            self.write_flags(&r, act, &m);
        }
    }

    /// R of the op for every lane (lanes that do not execute are computed and discarded).
    #[inline(always)]
    fn alu_lanes(&self, d: &Dec, outs: &[u16; CELLS]) -> [u32; CELLS] {
        let av = if uses_a(d.op) {
            self.operand_a(d.a, outs)
        } else {
            [0; CELLS]
        };
        let bv = if !uses_b(d.op) {
            [0; CELLS]
        } else if d.b == B_IMM {
            [d.imm; CELLS]
        } else {
            self.operand_b(d.b, outs)
        };
        let ov = &self.out;
        let mut r = [0u32; CELLS];
        // One loop per op, each an `alu` call with a constant op.
        macro_rules! lanes {
            ($($op:ident),*) => {
                match d.op {
                    $( $op => {
                        for i in 0..CELLS {
                            r[i] = alu($op, av[i], bv[i], ov[i]);
                        }
                    } )*
                    _ => {}
                }
            };
        }
        lanes!(
            BYPAS, BYPSB, INCMT, DECMT, ADDAB, SUBAB, SUBBA, ANDAB, ORRAB, XORAB, NOTAA, SHLAB,
            SHRAB, SRAAB, MULAB, MACAB, ABSAA, ABSDF, MINAB, MAXAB, CMPAB, NEGAA, DIVST
        );
        r
    }

    /// `r[rd] ← S[15:0]` on the lanes of `act`; returns the number of 16-bit overflow events.
    #[inline(always)]
    /// `m` is `act` as byte lanes ([`lanes8`]).
    fn write_reg(&mut self, rd: usize, r: &[u32; CELLS], act: u64, m: &[u8; CELLS]) -> u32 {
        let regs = &mut self.regs[rd];
        let mut ovf = 0u32;
        if act == u64::MAX {
            for i in 0..CELLS {
                regs[i] = r[i] as u16;
                ovf += overflows16(r[i]) as u32;
            }
        } else {
            for i in 0..CELLS {
                let m16 = m[i] as i8 as i16 as u16;
                regs[i] = (regs[i] & !m16) | (r[i] as u16 & m16);
                ovf += (overflows16(r[i]) as u8 & m[i]) as u32 & 1;
            }
        }
        ovf
    }

    /// `Z ← (S == 0)`, `N ← S[31]` on the lanes of `act`.
    #[inline(always)]
    fn write_flags(&mut self, r: &[u32; CELLS], act: u64, m: &[u8; CELLS]) {
        let q = narrow_saturating(r);
        if act == u64::MAX {
            for i in 0..CELLS {
                self.z[i] = (q[i] == 0) as u8;
                self.n[i] = (q[i] < 0) as u8;
            }
        } else {
            for i in 0..CELLS {
                let a = m[i] & 1;
                self.z[i] = (self.z[i] & !a) | (a & (q[i] == 0) as u8);
                self.n[i] = (self.n[i] & !a) | (a & (q[i] < 0) as u8);
            }
        }
    }

    /// Mux A values of all 64 cells (docs/isa.md "Mux sources").
    #[inline(always)]
    fn operand_a(&self, code: u8, outs: &[u16; CELLS]) -> [u16; CELLS] {
        match code {
            0..=15 => self.regs[code as usize & 15],
            16..=29 => neighbour(code - 16, outs),
            30 => self.fba,
            _ => *outs,
        }
    }

    /// Mux B values of all 64 cells (not the constant).
    #[inline(always)]
    fn operand_b(&self, code: u8, outs: &[u16; CELLS]) -> [u16; CELLS] {
        match code {
            0..=15 => self.regs[code as usize & 15],
            16..=19 => neighbour(code - 16, outs),
            20 => self.fba,
            21 => self.fbb,
            _ => *outs,
        }
    }

    /// Execute one line's context on its 8 cells: gather the operands of all 8, dispatch the
    /// op once, compute branch-free, write back where the cell is awake and its predicate holds.
    #[inline(always)]
    fn exec_line<const DIR: usize>(
        &mut self,
        l: usize,
        d: &Dec,
        outs: &[u16; CELLS],
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) {
        // Row line l: cells 8l..8l+7 (contiguous); column line l: cells l, l+8, …
        let idx = |p: usize| {
            if DIR == 0 {
                8 * (l & 7) + p
            } else {
                8 * p + (l & 7)
            }
        };
        let mut awake = [false; 8];
        for (p, a) in awake.iter_mut().enumerate() {
            *a = self.awake[idx(p)] != 0;
        }
        let n_awake = awake.iter().filter(|&&a| a).count() as u64;
        cnt.sleeping += 8 - n_awake;
        match d.op {
            // Asleep: only PTARG on the cell's own label acts (architecture.md §4.3); awake
            // cells ignore PTARG.
            PTARG => {
                cnt.executed += n_awake;
                for (p, &a) in awake.iter().enumerate() {
                    let i = idx(p);
                    if !a && self.tag[i] as u16 == d.imm {
                        self.awake[i] = 1;
                        self.awake_mask |= 1 << i;
                        cnt.woken += 1;
                    }
                }
                return;
            }
            PBRAN => {
                cnt.executed += n_awake;
                for (p, &a) in awake.iter().enumerate() {
                    let i = idx(p);
                    if a && d.holds(self.z[i] != 0, self.n[i] != 0) {
                        self.awake[i] = 0;
                        self.awake_mask &= !(1 << i);
                        self.tag[i] = d.imm as u8;
                        cnt.slept += 1;
                    }
                }
                return;
            }
            _ => {}
        }
        let mut act = [false; 8];
        for (p, x) in act.iter_mut().enumerate() {
            let i = idx(p);
            *x = awake[p] && d.holds(self.z[i] != 0, self.n[i] != 0);
        }
        let n_act = act.iter().filter(|&&a| a).count() as u64;
        cnt.executed += n_act;
        cnt.predicated_off += n_awake - n_act;
        if n_act == 0 {
            return;
        }
        if d.op == ZSTOR {
            for (p, &a) in act.iter().enumerate() {
                if a && (d.imm >> p) & 1 != 0 {
                    self.zstor(idx(p), p, d.rd, zarb);
                }
            }
            return;
        }

        // Operands (mux A, mux B) of the 8 cells; other cells' OUT as at the cycle start.
        let mut av = [0u16; 8];
        match d.a {
            0..=15 => {
                for (p, v) in av.iter_mut().enumerate() {
                    *v = self.regs[d.a as usize & 15][idx(p)];
                }
            }
            16..=29 => {
                for (p, v) in av.iter_mut().enumerate() {
                    *v = outs[NEIGHBOURS[idx(p)][d.a as usize - 16] as usize & (CELLS - 1)];
                }
            }
            30 => {
                for (p, v) in av.iter_mut().enumerate() {
                    *v = self.fba[idx(p)];
                }
            }
            _ => {
                for (p, v) in av.iter_mut().enumerate() {
                    *v = outs[idx(p)];
                }
            }
        }
        let mut bv = [0u16; 8];
        match d.b {
            0..=15 => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = self.regs[d.b as usize & 15][idx(p)];
                }
            }
            16..=19 => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = outs[NEIGHBOURS[idx(p)][d.b as usize - 16] as usize & (CELLS - 1)];
                }
            }
            20 => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = self.fba[idx(p)];
                }
            }
            21 => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = self.fbb[idx(p)];
                }
            }
            22 => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = outs[idx(p)];
                }
            }
            _ => bv = [d.imm; 8],
        }
        let mut ov = [0u32; 8];
        for (p, v) in ov.iter_mut().enumerate() {
            *v = self.out[idx(p)];
        }

        // R for all 8 lanes, one loop per op (each an `alu` call with a constant op).
        let mut r = [0u32; 8];
        macro_rules! lanes {
            ($($op:ident),*) => {
                match d.op {
                    $( $op => {
                        for p in 0..8 {
                            r[p] = alu($op, av[p], bv[p], ov[p]);
                        }
                    } )*
                    _ => {}
                }
            };
        }
        lanes!(
            BYPAS, BYPSB, INCMT, DECMT, ADDAB, SUBAB, SUBBA, ANDAB, ORRAB, XORAB, NOTAA, SHLAB,
            SHRAB, SRAAB, MULAB, MACAB, ABSAA, ABSDF, MINAB, MAXAB, CMPAB, NEGAA, DIVST
        );
        if d.op == CMPAB {
            // Compare to flags: Z, N only, no shift (docs/isa.md).
            for (p, &a) in act.iter().enumerate() {
                if a {
                    let i = idx(p);
                    self.z[i] = (r[p] == 0) as u8;
                    self.n[i] = (r[p] >> 31) as u8;
                }
            }
            return;
        }
        if d.sh != 0 {
            // One loop per direction (the test hoisted out of the lanes).
            if d.shl {
                for x in r.iter_mut() {
                    *x = shift(*x, true, d.sh);
                }
            } else {
                for x in r.iter_mut() {
                    *x = shift(*x, false, d.sh);
                }
            }
        }
        if d.wr {
            let rd = d.rd as usize & 15;
            for (p, &a) in act.iter().enumerate() {
                let s = r[p];
                let i = idx(p);
                // Select, not branch: keeps the lane loop vectorisable.
                self.regs[rd][i] = if a { s as u16 } else { self.regs[rd][i] };
                cnt.overflow16 += (a && (s as i32) != (s as u16 as i16 as i32)) as u64;
            }
        }
        if d.wo {
            for (p, &a) in act.iter().enumerate() {
                let i = idx(p);
                let s = r[p];
                self.out[i] = if a { s } else { self.out[i] };
                self.z[i] = if a { (s == 0) as u8 } else { self.z[i] };
                self.n[i] = if a { (s >> 31) as u8 } else { self.n[i] };
            }
        }
    }

    /// A ZSTOR request from cell `i` at position `p` (architecture.md §4.7): port `p mod 2`,
    /// the lowest-index cell wins.
    fn zstor(&self, i: usize, p: usize, base: u8, zarb: &mut ZArb) {
        let reg = |k: usize| self.regs[(base as usize + k) & 15][i];
        let req = ZRequest {
            x: reg(0),
            y: reg(1),
            z: reg(2),
            colour: ((reg(3) as u32 >> 8) << 16)
                | ((reg(4) as u32 >> 8) << 8)
                | (reg(5) as u32 >> 8),
        };
        let port = p & 1;
        zarb.count[port] += 1;
        match zarb.win[port] {
            Some((w, _)) if (w as usize) < i => {}
            _ => zarb.win[port] = Some((i as u8, req)),
        }
    }
}

/// Fill a [`Latch`] line with a context (used by broadcasts).
#[inline]
pub fn set_line(l: &mut Latch, line: usize, raw: u32, dec: Dec) {
    l.plan = None;
    l.hit[line] = true;
    l.raw[line] = raw;
    l.dec[line] = dec;
}

// ----- Helpers of the 64-lane fast path -----

/// Whether the CPU runs the AVX2 build of the fast path.
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("popcnt")
            && std::arch::is_x86_feature_detected!("bmi1")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// `LINE_MASK[dir][line]`: the cells of a line as a 64-bit mask (bit = row-major index).
pub static LINE_MASK: [[u64; 8]; 2] = {
    let mut t = [[0u64; 8]; 2];
    let mut l = 0;
    while l < 8 {
        t[0][l] = 0xff << (8 * l);
        t[1][l] = 0x0101_0101_0101_0101 << l;
        l += 1;
    }
    t
};

/// The cells of a set of lines (bit `l` = line `l`) in direction `dir` as a 64-bit mask.
#[inline(always)]
fn lines_lanes(dir: usize, lines: u8) -> u64 {
    LINES_LANES[dir & 1][lines as usize]
}

/// [`lines_lanes`] for every set of lines.
static LINES_LANES: [[u64; 256]; 2] = {
    let mut t = [[0u64; 256]; 2];
    let mut m = 0;
    while m < 256 {
        t[0][m] = lines_lanes_calc(0, m as u8);
        t[1][m] = lines_lanes_calc(1, m as u8);
        m += 1;
    }
    t
};

const fn lines_lanes_calc(dir: usize, lines: u8) -> u64 {
    if dir == 0 {
        // Row lines: line l is byte l. Spread bit l to byte l, widen to 0xff.
        let x = (lines as u64).wrapping_mul(0x0101_0101_0101_0101) & 0x8040_2010_0804_0201;
        const LO7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
        let nz = ((((x & LO7) + LO7) | x) & !LO7) >> 7;
        nz.wrapping_mul(0xff)
    } else {
        // Column lines: line l is bit l of every byte.
        (lines as u64).wrapping_mul(0x0101_0101_0101_0101)
    }
}

/// Bit i set where `v[i]` is 1, for bytes that are 0 or 1 (the invariant of the flag and
/// awake arrays). Eight bytes at a time (SWAR): one multiply gathers byte j's bit 0 at bit
/// 56 + j (every partial product lands on a distinct bit, so there are no carries).
#[inline(always)]
fn bits(v: &[u8; CELLS]) -> u64 {
    debug_assert!(v.iter().all(|&x| x <= 1), "flag bytes are 0 or 1");
    // A fold from the top byte keeps this scalar (the vector forms are slower).
    v.chunks_exact(8).rev().fold(0u64, |m, chunk| {
        let w = u64::from_le_bytes(chunk.try_into().expect("8 bytes"));
        (m << 8) | (w.wrapping_mul(0x0102_0408_1020_4080) >> 56)
    })
}

/// The mask as byte lanes: 0xff where the bit is set, else 0. Eight lanes at a time: copy
/// the mask byte into every byte, keep bit j in byte j, widen non-zero bytes to 0xff.
#[inline(always)]
fn lanes8(m: u64) -> [u8; CELLS] {
    const LO7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    let mut v = [0u8; CELLS];
    for (k, chunk) in v.chunks_exact_mut(8).enumerate() {
        let b = (m >> (8 * k)) & 0xff;
        let x = b.wrapping_mul(0x0101_0101_0101_0101) & 0x8040_2010_0804_0201;
        let nz = ((((x & LO7) + LO7) | x) & !LO7) >> 7;
        chunk.copy_from_slice(&nz.wrapping_mul(0xff).to_le_bytes());
    }
    v
}

/// Call `f` with the index of every set bit, lowest first.
#[inline(always)]
fn for_bits(mut m: u64, mut f: impl FnMut(usize)) {
    while m != 0 {
        f(m.trailing_zeros() as usize);
        m &= m - 1;
    }
}

/// S narrowed to 8 bits with signed saturation (twice: 32 → 16 → 8, the vector pack
/// instructions): zero exactly when S is zero, negative exactly when S[31] is set.
#[inline(always)]
fn narrow_saturating(r: &[u32; CELLS]) -> [i8; CELLS] {
    let mut h = [0i16; CELLS];
    for i in 0..CELLS {
        h[i] = (r[i] as i32).clamp(i16::MIN as i32, i16::MAX as i32) as i16;
    }
    let mut q = [0i8; CELLS];
    for i in 0..CELLS {
        q[i] = h[i].clamp(i8::MIN as i16, i8::MAX as i16) as i8;
    }
    q
}

/// `wr` stores S[15:0] with S ≠ sext(S[15:0]): a 16-bit overflow event (docs/isa.md §1).
#[inline(always)]
fn overflows16(s: u32) -> bool {
    (s as i32) != (s as u16 as i16 as i32)
}

/// Ops that read mux A / mux B (docs/isa.md "Operations", shapes).
#[inline(always)]
fn uses_a(op: u8) -> bool {
    !matches!(op, BYPSB | DIVST)
}
#[inline(always)]
fn uses_b(op: u8) -> bool {
    !matches!(op, BYPAS | INCMT | DECMT | NOTAA | ABSAA | NEGAA)
}

/// Whether an ordinary context reads other cells' (or its own) OUT[15:0].
#[inline(always)]
fn reads_outs(d: &Dec) -> bool {
    (uses_a(d.op) && matches!(d.a, 16..=29 | 31)) || (uses_b(d.op) && matches!(d.b, 16..=19 | 22))
}

/// `v[8r + c] = src[8·row(r) + col(c)]`: an interconnect source as a row selection and a
/// within-row permutation, the same for every row and column (architecture.md §4.3). With
/// constant selections this compiles to row moves and in-register shuffles.
#[inline(always)]
fn permute(
    src: &[u16; CELLS],
    row: impl Fn(usize) -> usize,
    col: impl Fn(usize) -> usize,
) -> [u16; CELLS] {
    let mut v = [0u16; CELLS];
    for r in 0..8 {
        let s = 8 * (row(r) & 7);
        for c in 0..8 {
            v[8 * r + c] = src[s + (col(c) & 7)];
        }
    }
    v
}

/// Source `k` of [`NEIGHBOURS`] (N, S, E, W, QR0..3, QC0..3, XR, XC) for all 64 cells.
#[inline(always)]
fn neighbour(k: u8, outs: &[u16; CELLS]) -> [u16; CELLS] {
    let id = |x: usize| x;
    match k {
        0 => permute(outs, |r| r + 7, id),            // N: (r-1, c)
        1 => permute(outs, |r| r + 1, id),            // S: (r+1, c)
        2 => permute(outs, id, |c| c + 1),            // E: (r, c+1)
        3 => permute(outs, id, |c| c + 7),            // W: (r, c-1)
        4 => permute(outs, id, |c| 4 * (c / 4)),      // QR0
        5 => permute(outs, id, |c| 4 * (c / 4) + 1),  // QR1
        6 => permute(outs, id, |c| 4 * (c / 4) + 2),  // QR2
        7 => permute(outs, id, |c| 4 * (c / 4) + 3),  // QR3
        8 => permute(outs, |r| 4 * (r / 4), id),      // QC0
        9 => permute(outs, |r| 4 * (r / 4) + 1, id),  // QC1
        10 => permute(outs, |r| 4 * (r / 4) + 2, id), // QC2
        11 => permute(outs, |r| 4 * (r / 4) + 3, id), // QC3
        12 => permute(outs, id, |c| c ^ 4),           // XR
        _ => permute(outs, |r| r ^ 4, id),            // XC
    }
}
