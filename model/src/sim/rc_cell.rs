//! `RcCell`: what one reconfigurable cell does with one context in one cycle (docs/isa.md §1,
//! docs/architecture.md §4.3), as the spec reads: operand select (mux A, mux B), the ALU, the
//! output shifter, the flags and the write-back, and the sleep rules of PBRAN/PTARG.
//!
//! The array's reference path runs every cell through [`step`]; its fast paths
//! (`rc_array/fast.rs`) are tested against that. The kernel's host-side replicas evaluate
//! contexts through [`Dec::operand_a`], [`Dec::operand_b`] and [`Dec::evaluate`].

use super::state::{CellState, ZRequest};
use crate::isa::{Cond, Context, ContextError, OperandB, RcOp, Shift, SrcA, SrcB};

/// Interconnect links a cell reads (architecture.md §4.3): N, S, E, W, QR0..3, QC0..3, XR, XC.
pub const LINKS: usize = 14;

/// The index of an interconnect source of mux A in [`Buses::links`] (the order of [`LINKS`]),
/// `None` for a register, FBA or OUT.
#[inline(always)]
pub const fn link_a(s: SrcA) -> Option<usize> {
    match s {
        SrcA::North => Some(0),
        SrcA::South => Some(1),
        SrcA::East => Some(2),
        SrcA::West => Some(3),
        SrcA::QRow(k) => Some(4 + (k as usize & 3)),
        SrcA::QCol(k) => Some(8 + (k as usize & 3)),
        SrcA::XRow => Some(12),
        SrcA::XCol => Some(13),
        SrcA::Reg(_) | SrcA::FbA | SrcA::Out => None,
    }
}

/// [`link_a`] for mux B (whose links are N, S, E, W).
#[inline(always)]
pub const fn link_b(s: SrcB) -> Option<usize> {
    match s {
        SrcB::North => Some(0),
        SrcB::South => Some(1),
        SrcB::East => Some(2),
        SrcB::West => Some(3),
        SrcB::Reg(_) | SrcB::FbA | SrcB::FbB | SrcB::Out => None,
    }
}

/// A condition as a truth table on the flags: bit `2·Z + N` set when it holds.
pub const fn cond_mask(c: Cond) -> u8 {
    let mut m = 0u8;
    let mut k = 0;
    while k < 4 {
        if c.holds(k & 2 != 0, k & 1 != 0) {
            m |= 1 << k;
        }
        k += 1;
    }
    m
}

/// A context word decoded for execution: the ISA's [`Context`] with the condition as a truth
/// table and the constant sign-extended to 16 bits (decoded once, when the word is written
/// to the context memory).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dec {
    /// The op; `None` for a word that is not a valid context (reported when it executes).
    pub op: Option<RcOp>,
    /// Mux A (`Reg(0)` for ops that do not read A).
    pub a: SrcA,
    /// Mux B; `None` when B is the constant [`Dec::imm`].
    pub b: Option<SrcB>,
    /// The constant sign-extended to 16 bits (label for PBRAN/PTARG, mask for ZSTOR).
    pub imm: u16,
    pub rd: u8,
    pub wr: bool,
    pub wo: bool,
    /// The condition as a truth table ([`cond_mask`]).
    pub cmask: u8,
    pub shift: Shift,
}

impl Dec {
    pub const KEEPP: Dec = Dec {
        op: Some(RcOp::Keepp),
        a: SrcA::Reg(0),
        b: Some(SrcB::Reg(0)),
        imm: 0,
        rd: 0,
        wr: false,
        wo: false,
        cmask: cond_mask(Cond::Al),
        shift: Shift::None,
    };
    pub const INVALID: Dec = Dec {
        op: None,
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
        let (b, imm, shift) = match c.b {
            OperandB::Imm(k) => (None, k as u16, Shift::None),
            OperandB::Src(s, shift) => (Some(s), 0, shift),
        };
        Dec {
            op: Some(c.op),
            // Unused operands are canonical zeros anyway; keep what decode gave.
            a: if c.op.shape().uses_a() {
                c.a
            } else {
                SrcA::Reg(0)
            },
            b,
            imm,
            rd: c.rd,
            wr: c.wr,
            wo: c.wo,
            cmask: cond_mask(c.cond),
            shift,
        }
    }

    /// Whether the condition holds on flags `z`, `n`.
    #[inline(always)]
    pub fn holds(&self, z: bool, n: bool) -> bool {
        (self.cmask >> ((z as u8) << 1 | n as u8)) & 1 != 0
    }

    /// Mux A's value for a cell with registers `regs` and output `out` (docs/isa.md "Mux sources").
    pub fn operand_a(&self, regs: &[u16; 16], out: u32, buses: &Buses) -> u16 {
        match self.a {
            SrcA::Reg(r) => regs[r as usize & 15],
            SrcA::FbA => buses.fba,
            SrcA::Out => out as u16,
            s => link_a(s).map_or(0, |k| buses.links[k]),
        }
    }

    /// Mux B's value, or the constant.
    pub fn operand_b(&self, regs: &[u16; 16], out: u32, buses: &Buses) -> u16 {
        match self.b {
            None => self.imm,
            Some(SrcB::Reg(r)) => regs[r as usize & 15],
            Some(SrcB::FbA) => buses.fba,
            Some(SrcB::FbB) => buses.fbb,
            Some(SrcB::Out) => out as u16,
            Some(s) => link_b(s).map_or(0, |k| buses.links[k]),
        }
    }

    /// What the context writes given its operand values `a`, `b` and the cell's `out`
    /// (docs/isa.md §1): `R = op(a, b)`, the shifter, then `wr`/`wo`; CMPAB sets the flags
    /// from R. KEEPP, PBRAN, PTARG and ZSTOR write nothing here (see [`step`]), nor does an
    /// invalid word. Predication is the caller's ([`Dec::holds`]).
    pub fn evaluate(&self, a: u16, b: u16, out: u32) -> WriteBack {
        let none = WriteBack::default();
        let op = match self.op {
            None | Some(RcOp::Keepp | RcOp::Pbran | RcOp::Ptarg | RcOp::Zstor) => return none,
            Some(op) => op,
        };
        let r = alu(op, a, b, out);
        if op == RcOp::Cmpab {
            // Compare to flags: Z, N only, no shift.
            return WriteBack {
                flags: Some(flags(r)),
                ..none
            };
        }
        let s = shift(r, self.shift);
        WriteBack {
            reg: self.wr.then_some((self.rd & 15, s as u16)),
            overflow16: self.wr && overflows16(s),
            out: self.wo.then_some(s),
            flags: self.wo.then(|| flags(s)),
        }
    }
}

/// What a cell reads besides its own registers and OUT: the other cells' `OUT[15:0]` on its
/// interconnect links (order of [`LINKS`]) and its latched FB bus values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Buses {
    pub links: [u16; LINKS],
    pub fba: u16,
    pub fbb: u16,
    /// The machine has `ztie`: `ZSTOR rb #0` loads the order key from `fbb`.
    pub ztie: bool,
}

/// The writes of one ordinary context ([`Dec::evaluate`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriteBack {
    /// `wr`: register `rd` gets `S[15:0]`.
    pub reg: Option<(u8, u16)>,
    /// `wr` stored `S[15:0]` with `S ≠ sext(S[15:0])`: a 16-bit overflow event.
    pub overflow16: bool,
    /// `wo`: OUT gets S.
    pub out: Option<u32>,
    /// `(Z, N)`: from S with `wo`, from R for CMPAB.
    pub flags: Option<(bool, bool)>,
}

/// The 32-bit result `R` of an ALU op (docs/isa.md §1 "Operations"), before the shifter.
/// `a`, `b` are the 16-bit operands, `out` the cell's own 32-bit OUT; ops that are not
/// ALU ops (KEEPP, PBRAN, PTARG, ZSTOR) give 0.
#[inline(always)]
pub fn alu(op: RcOp, a: u16, b: u16, out: u32) -> u32 {
    use RcOp::*;
    let sa = a as i16 as i32;
    let sb = b as i16 as i32;
    // sext(b[11:0]): the multiplier is 16 × 12.
    let b12 = (((b << 4) as i16) >> 4) as i32;
    let sh = (b & 15) as u32;
    (match op {
        Bypas => sa,
        Bypsb => sb,
        Incmt => sa.wrapping_add(1),
        Decmt => sa.wrapping_sub(1),
        Addab => sa.wrapping_add(sb),
        Subab | Cmpab => sa.wrapping_sub(sb),
        Subba => sb.wrapping_sub(sa),
        Andab => sa & sb,
        Orrab => sa | sb,
        Xorab => sa ^ sb,
        Notaa => !sa,
        Shlab => ((sa as u32) << sh) as i32,
        Shrab => ((a as u32) >> sh) as i32,
        Sraab => sa >> sh,
        Mulab => sa.wrapping_mul(b12),
        Macab => (out as i32).wrapping_add(sa.wrapping_mul(b12)),
        Absaa => sa.wrapping_abs(),
        Absdf => sa.wrapping_sub(sb).wrapping_abs(),
        Minab => sa.min(sb),
        Maxab => sa.max(sb),
        Negaa => sa.wrapping_neg(),
        Divst => {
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
        Keepp | Pbran | Ptarg | Zstor => 0,
    }) as u32
}

/// The output shifter: `R << n` or `R >>> n` (arithmetic).
#[inline(always)]
pub fn shift(r: u32, s: Shift) -> u32 {
    match s {
        Shift::None => r,
        Shift::Left(n) => r << n,
        Shift::Right(n) => ((r as i32) >> n) as u32,
    }
}

/// The flags `(Z, N)` of a 32-bit value.
#[inline(always)]
pub fn flags(s: u32) -> (bool, bool) {
    (s == 0, (s >> 31) != 0)
}

/// `wr` stores S[15:0] with S ≠ sext(S[15:0]): a 16-bit overflow event (docs/isa.md §1).
#[inline(always)]
pub fn overflows16(s: u32) -> bool {
    (s as i32) != (s as u16 as i16 as i32)
}

/// The Z request of a ZSTOR with base register `base` (architecture.md §4.7): x, y, z and
/// the colour from the high bytes of R, G, B, `reg(k)` giving register `k` (mod 16), and the
/// cell's order key register `key` (0 without `ztie`).
#[inline(always)]
pub fn z_request(reg: impl Fn(usize) -> u16, base: u8, key: u16) -> ZRequest {
    let r = |k: usize| reg((base as usize + k) & 15);
    ZRequest {
        x: r(0),
        y: r(1),
        z: r(2),
        colour: ((r(3) as u32 >> 8) << 16) | ((r(4) as u32 >> 8) << 8) | (r(5) as u32 >> 8),
        key,
    }
}

/// The class of a cell-cycle (architecture.md §4.3), as the counters count it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// Asleep at the start of the cycle (a PTARG that wakes it included).
    Sleeping,
    /// Awake, KEEPP.
    Idle,
    /// Awake, the op's predicate failed.
    PredicatedOff,
    /// Awake, the context took effect (PBRAN and PTARG included).
    Executed,
}

/// What one cell-cycle did ([`step`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellCycle {
    pub class: Class,
    /// PTARG woke the cell.
    pub woken: bool,
    /// PBRAN put the cell to sleep.
    pub slept: bool,
    /// A register write overflowed 16 bits.
    pub overflow16: bool,
    /// The Z request of a ZSTOR.
    pub z: Option<ZRequest>,
}

/// One cell-cycle: cell `c` at position `pos` of its line executes `d` with `buses`
/// (architecture.md §4.3). Asleep, only PTARG on the cell's tag acts; awake, PBRAN sleeps
/// the cell when its condition holds, KEEPP and PTARG do nothing and any other op runs when
/// its predicate holds. `None` for an invalid word (the array reports it before its line runs).
pub fn step(d: &Dec, c: &mut CellState, buses: &Buses, pos: usize) -> Option<CellCycle> {
    let mut r = CellCycle {
        class: Class::Executed,
        woken: false,
        slept: false,
        overflow16: false,
        z: None,
    };
    match d.op? {
        RcOp::Ptarg if !c.awake => {
            r.class = Class::Sleeping;
            if c.tag as u16 == d.imm {
                c.awake = true;
                r.woken = true;
            }
        }
        _ if !c.awake => r.class = Class::Sleeping,
        RcOp::Keepp => r.class = Class::Idle,
        RcOp::Ptarg => {}
        RcOp::Pbran => {
            if d.holds(c.z, c.n) {
                c.awake = false;
                c.tag = d.imm as u8;
                r.slept = true;
            }
        }
        _ if !d.holds(c.z, c.n) => r.class = Class::PredicatedOff,
        RcOp::Zstor => {
            if (d.imm >> pos) & 1 != 0 {
                r.z = Some(z_request(|k| c.regs[k], d.rd, c.key));
            }
            if d.imm & 0xff == 0 && buses.ztie {
                c.key = buses.fbb;
            }
        }
        _ => {
            let a = d.operand_a(&c.regs, c.out, buses);
            let b = d.operand_b(&c.regs, c.out, buses);
            let w = d.evaluate(a, b, c.out);
            if let Some((rd, v)) = w.reg {
                c.regs[rd as usize] = v;
            }
            if let Some(o) = w.out {
                c.out = o;
            }
            if let Some((z, n)) = w.flags {
                c.z = z;
                c.n = n;
            }
            r.overflow16 = w.overflow16;
        }
    }
    Some(r)
}
