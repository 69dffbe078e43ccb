//! A bit-exact software replica of what one cell computes for one piece: the same op
//! sequence as the generated contexts ([`crate::gen`]), executed through the model's own
//! cell semantics ([`model::sim::rc_cell`]). It is the fast oracle of the tests (coverage and colours of every piece
//! without simulating the array) and documents the kernel's arithmetic in plain code.

use crate::format::F;
use crate::piece::{Piece, CHANNELS};
use model::isa::{RcOp, Shift};
use model::sim::rc_cell::{Buses, Dec, WriteBack};

/// One cell's registers, OUT and flags, and its overflow counter.
#[derive(Clone, Debug, Default)]
pub struct Cell {
    pub r: [u16; 16],
    pub out: u32,
    pub z: bool,
    pub n: bool,
    /// Register writes whose result left the signed 16-bit range (docs/isa.md §1).
    pub overflows: u64,
}

/// Operand: a register or a literal (an FB bus value or a constant).
#[derive(Clone, Copy, Debug)]
pub enum Op {
    R(u8),
    V(i16),
    Out,
}

/// Destination: register (with or without OUT), or OUT only.
#[derive(Clone, Copy, Debug)]
pub enum Dst {
    /// `rN`: register, OUT and flags.
    Wr(u8),
    /// `rN … nout`: register only.
    Nout(u8),
    /// `out`: OUT and flags only.
    OutOnly,
}

impl Cell {
    fn val(&self, o: Op) -> u16 {
        match o {
            Op::R(k) => self.r[k as usize & 15],
            Op::V(v) => v as u16,
            Op::Out => self.out as u16,
        }
    }

    /// Execute one op on operand values: `R = alu(a, b)`, the output shifter (`sh` > 0
    /// left, < 0 right), then the writes of docs/isa.md §1.
    pub fn exec(&mut self, op: RcOp, d: Dst, a: Op, b: Op, sh: i8) {
        let (wr, wo, rd) = match d {
            Dst::Wr(k) => (true, true, k),
            Dst::Nout(k) => (true, false, k),
            Dst::OutOnly => (false, true, 0),
        };
        let shift = match sh {
            0 => Shift::None,
            1.. => Shift::Left(sh as u8),
            _ => Shift::Right(sh.unsigned_abs()),
        };
        let ctx = Dec {
            op: Some(op),
            rd,
            wr,
            wo,
            shift,
            ..Dec::KEEPP
        };
        self.apply(ctx.evaluate(self.val(a), self.val(b), self.out));
    }

    /// The writes of one context (docs/isa.md §1), counting 16-bit overflows.
    fn apply(&mut self, w: WriteBack) {
        if let Some((rd, v)) = w.reg {
            self.r[rd as usize & 15] = v;
        }
        self.overflows += w.overflow16 as u64;
        if let Some(s) = w.out {
            self.out = s;
        }
        if let Some((z, n)) = w.flags {
            self.z = z;
            self.n = n;
        }
    }

    /// Execute a decoded context (predicated on the flags) with `fb` on the FB buses: what a
    /// cell does with a broadcast context. Only the sources a kernel's setup uses: registers,
    /// FBA/FBB, OUT and constants (neighbours read 0).
    pub fn exec_dec(&mut self, d: &Dec, fb: u16) {
        if !d.holds(self.z, self.n) {
            return;
        }
        let buses = Buses {
            fba: fb,
            fbb: fb,
            ..Buses::default()
        };
        let a = d.operand_a(&self.r, self.out, &buses);
        let b = d.operand_b(&self.r, self.out, &buses);
        self.apply(d.evaluate(a, b, self.out));
    }

    /// CMPAB: flags only.
    pub fn cmp(&mut self, a: Op, b: Op) {
        self.exec(RcOp::Cmpab, Dst::OutOnly, a, b, 0);
    }

    pub fn lt(&self) -> bool {
        self.n
    }
    pub fn gt(&self) -> bool {
        !self.z && !self.n
    }
    pub fn ge(&self) -> bool {
        !self.n
    }
}

/// A fragment as the cell sends it to the Z-buffer (ZSTOR r0: x, y, z, R, G, B).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fragment {
    pub x: i16,
    pub y: i16,
    pub z: u16,
    /// Biased colour word, as the Z-buffer stores it.
    pub colour: u32,
}

/// Run a piece through the cell arithmetic; `emit` receives the fragments in the order the
/// cell sends them. Returns the cell (for its overflow count).
pub fn run_piece(p: &Piece, mut emit: impl FnMut(Fragment)) -> Cell {
    use Dst::*;
    use Op::*;
    use RcOp::*;
    let mut c = Cell::default();
    // Batch init (FB → registers).
    c.exec(Bypas, Nout(1), V(p.y_pre), V(0), 0);
    c.exec(Bypas, Nout(7), V(p.step), V(0), 0);
    for k in 0..CHANNELS {
        c.exec(Bypas, Nout(8 + k as u8), V(p.m[k]), V(0), 0);
    }
    let f = F as i8;
    loop {
        // y++; trapezoid done?
        c.exec(Incmt, Nout(1), R(1), V(0), 0);
        c.cmp(R(1), V(p.jend));
        if c.ge() {
            return c;
        }
        // Edges in closed form: n = y − y_pre; b = b0 + q·n + ⌊(rr·n + k)/D⌋ (DIVST ×16).
        c.exec(Subab, Nout(6), R(1), V(p.y_pre), 0);
        for (dst, d, rr, k, q, b0) in [
            (2u8, p.dl, p.rrl, p.kl, p.ql, p.b0l),
            (0u8, p.dr, p.rrr, p.kr, p.qr, p.b0r),
        ] {
            c.exec(Bypsb, Nout(5), V(0), V(d), 0);
            c.exec(Mulab, OutOnly, V(rr), R(6), 0);
            c.exec(Macab, OutOnly, V(k), V(1), 0);
            for _ in 0..16 {
                c.exec(Divst, OutOnly, V(0), R(5), 0);
            }
            c.exec(Mulab, Nout(dst), V(q), R(6), 0);
            c.exec(Addab, Nout(dst), R(dst), Out, 0);
            c.exec(Addab, Nout(dst), R(dst), V(b0), 0);
        }
        // The long and the short edge: left = min, right = max.
        c.exec(Minab, Nout(3), R(2), R(0), 0);
        c.exec(Maxab, Nout(0), R(2), R(0), 0);
        // Span [x0, x_last] clipped to the window; kk0 = (x0 − x_last)·step ≤ 0.
        c.exec(Maxab, Nout(2), R(3), V(p.xlo), 0);
        c.exec(Minab, Nout(0), R(0), V(p.xhi), 0);
        c.exec(Decmt, Nout(0), R(0), V(0), 0);
        c.exec(Subab, Wr(6), R(2), R(0), 0);
        if c.gt() {
            continue; // empty row: PBRANGT L1
        }
        c.exec(Mulab, Nout(6), R(6), R(7), 0);
        c.exec(Subab, Nout(5), R(0), V(p.xref), 0);
        c.exec(Mulab, Nout(5), R(5), R(7), 0);
        c.exec(Subab, Nout(4), R(1), V(p.yref), 0);
        c.exec(Mulab, Nout(4), R(4), R(7), 0);
        // Row bases at x_last: floor((B0·2^F + m·xrk + my·jj) / 2^F).
        for k in 0..CHANNELS {
            c.exec(Bypas, OutOnly, V(p.b0hi[k]), V(0), f);
            if k > 0 {
                c.exec(Macab, OutOnly, V(p.b0lo[k]), V(1), 0);
            }
            c.exec(Macab, OutOnly, R(8 + k as u8), R(5), 0);
            c.exec(Macab, Nout(12 + k as u8), V(p.my[k]), R(4), -f);
        }
        c.exec(Bypas, Nout(0), R(2), V(0), 0);
        values(&mut c, f);
        // Pixel loop: send, x++, kk += step, stop past the end, recompute the values.
        loop {
            let colour =
                ((c.r[3] as u32 >> 8) << 16) | ((c.r[4] as u32 >> 8) << 8) | (c.r[5] as u32 >> 8);
            emit(Fragment {
                x: c.r[0] as i16,
                y: c.r[1] as i16,
                z: c.r[2],
                colour,
            });
            c.exec(Incmt, Nout(0), R(0), V(0), 0);
            c.exec(Addab, Wr(6), R(6), R(7), 0);
            if c.gt() {
                break;
            }
            values(&mut c, f);
        }
    }
}

/// z, R, G, B = floor((base·2^F + m·kk) / 2^F).
fn values(c: &mut Cell, f: i8) {
    for k in 0..CHANNELS as u8 {
        c.exec(RcOp::Bypas, Dst::OutOnly, Op::R(12 + k), Op::V(0), f);
        c.exec(RcOp::Macab, Dst::Nout(2 + k), Op::R(8 + k), Op::R(6), -f);
    }
}
