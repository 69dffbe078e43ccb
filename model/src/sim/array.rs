//! The 8 × 8 RC array: cell state, context registers, interconnect and the ops of
//! docs/isa.md §1, timed as architecture.md §4.2–§4.3.
//!
//! Speed by design: state is kept as flat arrays (structure of arrays), contexts are
//! pre-decoded into [`Dec`] once when written to the context memory, and since every
//! broadcast sends one context per line, execution dispatches once per line and runs the
//! line's 8 cells in a tight loop. Nothing is allocated per cycle.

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
    fn holds(&self, z: bool, n: bool) -> bool {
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
        }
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
            tag: [0; CELLS],
            fba: [0; CELLS],
            fbb: [0; CELLS],
            line_raw: [0; 8],
            line_dec: [Dec::KEEPP; 8],
            line_hit: [false; 8],
            dir: false,
            loaded: false,
            fb_any: false,
        }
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
                if l.fb_any || self.fb_any {
                    self.fba = l.fba;
                    self.fbb = l.fbb;
                }
                self.fb_any = l.fb_any;
            }
            None => {
                if self.loaded {
                    self.loaded = false;
                    self.dir = false;
                    self.line_hit = [false; 8];
                    self.line_raw = [0; 8];
                    self.line_dec = [Dec::KEEPP; 8];
                }
                if self.fb_any {
                    self.fba = [0; CELLS];
                    self.fbb = [0; CELLS];
                    self.fb_any = false;
                }
            }
        }
    }

    /// Execute the context registers for one cycle (architecture.md §4.3). Reads the state at
    /// the start of the cycle, updates it in place; Z requests go to `zarb`.
    #[allow(clippy::needless_range_loop)]
    pub fn execute(&mut self, cnt: &mut CellCounters, zarb: &mut ZArb) -> Result<(), BadContext> {
        if !self.loaded {
            let aw = self.awake_count() as u64;
            cnt.idle += aw;
            cnt.sleeping += CELLS as u64 - aw;
            return Ok(());
        }
        // Other cells' OUT[15:0] at the start of the cycle.
        let mut outs = [0u16; CELLS];
        for (o, v) in outs.iter_mut().zip(self.out.iter()) {
            *o = *v as u16;
        }
        let dir = self.dir as usize;
        // Distinct ordinary contexts of this cycle, each run once over all 64 lanes with a
        // lane mask (the common case is one context, or a few, for 8 lines).
        let mut groups: [(Dec, u8); 8] = [(Dec::KEEPP, 0); 8];
        let mut ng = 0;
        for l in 0..8 {
            let d = self.line_dec[l];
            let cells = &LINE_CELLS[dir][l];
            if d.op == KEEPP {
                let aw: u64 = cells.iter().map(|&i| self.awake[i as usize] as u64).sum();
                cnt.idle += aw;
                cnt.sleeping += 8 - aw;
                continue;
            }
            if d.op == OP_INVALID {
                return Err(BadContext {
                    cell: cells[0] as usize,
                    word: self.line_raw[l],
                });
            }
            if matches!(d.op, PTARG | PBRAN | ZSTOR) {
                if dir == 0 {
                    self.exec_line::<0>(l, &d, &outs, cnt, zarb);
                } else {
                    self.exec_line::<1>(l, &d, &outs, cnt, zarb);
                }
                continue;
            }
            match groups[..ng].iter_mut().find(|g| g.0 == d) {
                Some(g) => g.1 |= 1 << l,
                None => {
                    groups[ng] = (d, 1 << l);
                    ng += 1;
                }
            }
        }
        if ng > 2 {
            // Many distinct contexts: per-line lanes are cheaper than several 64-lane passes.
            for &(d, lines) in &groups[..ng] {
                for l in 0..8 {
                    if lines & (1 << l) != 0 {
                        if dir == 0 {
                            self.exec_line::<0>(l, &d, &outs, cnt, zarb);
                        } else {
                            self.exec_line::<1>(l, &d, &outs, cnt, zarb);
                        }
                    }
                }
            }
        } else {
            for &(d, lines) in &groups[..ng] {
                let mut mask = [0u8; CELLS];
                for (i, m) in mask.iter_mut().enumerate() {
                    let l = if dir == 0 { i / 8 } else { i % 8 };
                    *m = (lines >> l) & 1;
                }
                self.exec_masked(&d, &mask, &outs, cnt);
            }
        }
        Ok(())
    }

    /// Execute an ordinary (ALU) context on the cells of `mask`, all 64 lanes at once:
    /// fixed-size loops over contiguous arrays that the compiler vectorises.
    #[inline(never)]
    #[allow(clippy::needless_range_loop)]
    fn exec_masked(
        &mut self,
        d: &Dec,
        mask: &[u8; CELLS],
        outs: &[u16; CELLS],
        cnt: &mut CellCounters,
    ) {
        // The predicate as a boolean formula of Z, N (no per-lane variable shifts).
        let c = [
            d.cmask & 1,
            (d.cmask >> 1) & 1,
            (d.cmask >> 2) & 1,
            (d.cmask >> 3) & 1,
        ];
        let mut act = [0u8; CELLS];
        let (mut n_mask, mut n_awake, mut n_act) = (0u32, 0u32, 0u32);
        for i in 0..CELLS {
            let (z, n) = (self.z[i], self.n[i]);
            let (nz, nn) = (z ^ 1, n ^ 1);
            let holds = (nz & nn & c[0]) | (nz & n & c[1]) | (z & nn & c[2]) | (z & n & c[3]);
            let aw = mask[i] & self.awake[i];
            act[i] = aw & holds;
            n_mask += mask[i] as u32;
            n_awake += aw as u32;
            n_act += act[i] as u32;
        }
        cnt.sleeping += (n_mask - n_awake) as u64;
        cnt.executed += n_act as u64;
        cnt.predicated_off += (n_awake - n_act) as u64;
        if n_act == 0 {
            return;
        }
        let mut av = [0u16; CELLS];
        Self::gather(&mut av, d.a, false, self, outs);
        let mut bv = [0u16; CELLS];
        if d.b == B_IMM {
            bv = [d.imm; CELLS];
        } else {
            Self::gather(&mut bv, d.b, true, self, outs);
        }
        let ov = &self.out;
        let mut r = [0u32; CELLS];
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
        if d.op == CMPAB {
            for i in 0..CELLS {
                let a = act[i];
                self.z[i] = (self.z[i] & !a) | (a & (r[i] == 0) as u8);
                self.n[i] = (self.n[i] & !a) | (a & (r[i] >> 31) as u8);
            }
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
            let rd = d.rd as usize & 15;
            let mut ovf = 0u32;
            let regs = &mut self.regs[rd];
            for i in 0..CELLS {
                let m = (act[i] as u16).wrapping_neg();
                regs[i] = (regs[i] & !m) | (r[i] as u16 & m);
            }
            for i in 0..CELLS {
                let s = r[i];
                ovf += (act[i] & ((s as i32) != (s as u16 as i16 as i32)) as u8) as u32;
            }
            cnt.overflow16 += ovf as u64;
        }
        if d.wo {
            // One loop per field, blends as bit operations: these vectorise.
            let mut m32 = [0u32; CELLS];
            for i in 0..CELLS {
                m32[i] = (act[i] as u32).wrapping_neg();
            }
            for i in 0..CELLS {
                self.out[i] = (self.out[i] & !m32[i]) | (r[i] & m32[i]);
            }
            for i in 0..CELLS {
                self.z[i] = (self.z[i] & !act[i]) | (act[i] & (r[i] == 0) as u8);
            }
            for i in 0..CELLS {
                self.n[i] = (self.n[i] & !act[i]) | (act[i] & (r[i] >> 31) as u8);
            }
        }
    }

    /// Operand values of all 64 cells for mux code `code` (mux B when `is_b`).
    #[inline(always)]
    fn gather(v: &mut [u16; CELLS], code: u8, is_b: bool, a: &Array, outs: &[u16; CELLS]) {
        match (code, is_b) {
            (0..=15, _) => *v = a.regs[code as usize & 15],
            // N: (r-1, c) is cell i-8 on the torus; S: i+8.
            (16, _) => {
                v[8..].copy_from_slice(&outs[..56]);
                v[..8].copy_from_slice(&outs[56..]);
            }
            (17, _) => {
                v[..56].copy_from_slice(&outs[8..]);
                v[56..].copy_from_slice(&outs[..8]);
            }
            (18..=29, false) | (18 | 19, true) => {
                let k = code as usize - 16;
                for (i, x) in v.iter_mut().enumerate() {
                    *x = outs[NEIGHBOURS[i][k] as usize & (CELLS - 1)];
                }
            }
            (30, false) | (20, true) => *v = a.fba,
            (21, true) => *v = a.fbb,
            _ => *v = *outs, // OUT: A 31, B 22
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
            for x in r.iter_mut() {
                *x = shift(*x, d.shl, d.sh);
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
    l.hit[line] = true;
    l.raw[line] = raw;
    l.dec[line] = dec;
}
