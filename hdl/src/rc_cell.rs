//! `RcCell`: one reconfigurable cell of the 8 x 8 array (docs/architecture.md §4.3,
//! docs/isa.md §1): the context latched at the end of cycle t executes in t+1 on the state
//! at the start of t+1; an asleep cell ignores everything but `PTARG L` with `L == tag`.
//! Arithmetic is on 32-bit `Bits` (rust-hdl's `Signed` is slow), every intermediate in a
//! local of its exact width so Verilog computes what the Rust simulation computes, and every
//! output port is written once per evaluation (hdl/README.md, "Verilog export").
//! The flip-flop holds `asleep` (reset value 0), since the reset state is awake.

use crate::bits_ext::{Hi16, Sr1, Sr2, Sr4, Sr8};
use crate::decode::{ASrc, BSrc, CondCode, ContextDecoder, ContextFields, RcOpCode};
use rust_hdl::prelude::*;

/// What the latched op does to the state (decoded from `op` as the context is latched).
#[derive(Copy, Clone, Debug, PartialEq, Eq, LogicState)]
pub enum OpKind {
    /// KEEPP and unassigned codes.
    Nop,
    /// Ordinary ops: predicated writes of r[rd] / OUT and the flags.
    Alu,
    Cmp,
    Pbran,
    Ptarg,
    Zstor,
}

/// Which result is R (decoded from `op` as the context is latched): the adder, the reverse
/// subtractor, |.| of either (ABS, ABSD), A or B (BYPAS, BYPSB, MIN, MAX), the logic ops,
/// the shifts, the multiplier (MUL, MAC), the DIVST step.
#[derive(Copy, Clone, Debug, PartialEq, Eq, LogicState)]
pub enum RSel {
    Add,
    Rsb,
    Abs,
    Pick,
    And,
    Or,
    Xor,
    Not,
    Shl,
    Shr,
    Sra,
    Mul,
    Div,
}

/// A field of the packed selection word [`RcCell::sel`] (27 bits, those of the flip-flops it
/// replaces): `get_value_F` / `set_value_F` are a shift-and-mask in simulation and a
/// part-select (`sel[lsb +: w]`) in Verilog, like the part-selects of `bits_ext`; `w` is the
/// field type's width (an enum's is that of its declaration index).
macro_rules! packed_field {
    ($tr:ident: $get:ident, $set:ident, $width:ident, $offset:ident -> $ty:ty, at $lsb:literal,
     from |$x:ident| $from:expr, to |$v:ident| $to:expr) => {
        trait $tr {
            fn $get(&self) -> $ty;
            fn $set(&mut self, v: $ty);
            fn $width(&self) -> usize;
            fn $offset(&self) -> u32;
        }
        impl $tr for Bits<27> {
            #[inline(always)]
            fn $get(&self) -> $ty {
                let $x = (self.index() as u64 >> $lsb) & ((1u64 << <$ty as Synth>::BITS) - 1);
                $from
            }
            #[inline(always)]
            fn $set(&mut self, $v: $ty) {
                let mask: u64 = ((1u64 << <$ty as Synth>::BITS) - 1) << $lsb;
                *self = ((self.index() as u64 & !mask) | (($to) << $lsb)).into();
            }
            fn $width(&self) -> usize {
                <$ty as Synth>::BITS
            }
            fn $offset(&self) -> u32 {
                $lsb
            }
        }
    };
}

/// An enum from its declaration index (`None` past the last variant: never written).
fn variant<T: Copy>(all: &[T], code: u64) -> Option<T> {
    all.get(code as usize).copied()
}

use ASrc as A;
use BSrc as B;
use CondCode as C;
packed_field!(SelASrc: get_value_a_src, set_value_a_src, get_my_width_a_src, get_my_offset_a_src
    -> ASrc, at 0,
    from |x| variant(&[A::Reg, A::North, A::South, A::East, A::West, A::QRow, A::QCol, A::XRow,
        A::XCol, A::FbA, A::Out], x).unwrap_or(A::Reg),
    to |v| v as u64);
packed_field!(SelAIdx: get_value_a_idx, set_value_a_idx, get_my_width_a_idx, get_my_offset_a_idx
    -> Bits<4>, at 4, from |x| x.into(), to |v| v.index() as u64);
packed_field!(SelBSrc: get_value_b_src, set_value_b_src, get_my_width_b_src, get_my_offset_b_src
    -> BSrc, at 8,
    from |x| variant(&[B::Reg, B::North, B::South, B::East, B::West, B::FbA, B::FbB, B::Out,
        B::Reserved], x).unwrap_or(B::Reserved),
    to |v| v as u64);
packed_field!(SelBIdx: get_value_b_idx, set_value_b_idx, get_my_width_b_idx, get_my_offset_b_idx
    -> Bits<4>, at 12, from |x| x.into(), to |v| v.index() as u64);
packed_field!(SelBImm: get_value_b_imm, set_value_b_imm, get_my_width_b_imm, get_my_offset_b_imm
    -> bool, at 16, from |x| x != 0, to |v| v as u64);
packed_field!(SelCond: get_value_cc, set_value_cc, get_my_width_cc, get_my_offset_cc
    -> CondCode, at 17,
    from |x| variant(&[C::Al, C::Eq, C::Ne, C::Lt, C::Ge, C::Gt, C::Le, C::Nv], x)
        .unwrap_or(C::Nv),
    to |v| v as u64);
packed_field!(SelKind: get_value_kind, set_value_kind, get_my_width_kind, get_my_offset_kind
    -> OpKind, at 20,
    from |x| {
        use OpKind::*;
        variant(&[Nop, Alu, Cmp, Pbran, Ptarg, Zstor], x).unwrap_or(Nop)
    },
    to |v| v as u64);
packed_field!(SelRSel: get_value_rsel, set_value_rsel, get_my_width_rsel, get_my_offset_rsel
    -> RSel, at 23,
    from |x| {
        use RSel::*;
        variant(&[Add, Rsb, Abs, Pick, And, Or, Xor, Not, Shl, Shr, Sra, Mul, Div], x)
            .unwrap_or(Add)
    },
    to |v| v as u64);

/// The values of a cell's flip-flops ([`RcCell::state`]).
#[derive(Clone, Copy, Default, PartialEq)]
pub(crate) struct CellSnapshot {
    regs: [Bits<16>; 16],
    out: Bits<32>,
    ctx: Bits<32>,
    fba: Bits<16>,
    fbb: Bits<16>,
    key: Bits<16>,
    tag: Bits<4>,
    flags: [bool; 4],
    /// The control flip-flops.
    sel: Bits<27>,
    ctl: Bits<32>,
}

#[derive(LogicBlock)]
pub struct RcCell {
    pub clock: Signal<In, Clock>,

    // ---- broadcast inputs, latched at the end of every cycle -------------------------
    /// Context for the next cycle (0 = KEEPP when this cell is not targeted).
    pub ctx_in: Signal<In, Bits<32>>,
    /// Frame-buffer bus A / B values for the next cycle (0 when not driven).
    pub fba_in: Signal<In, Bits<16>>,
    pub fbb_in: Signal<In, Bits<16>>,
    /// Broadcast direction (0 row, 1 column; 0 when not targeted).
    pub dir_in: Signal<In, Bit>,

    // ---- interconnect: OUT[15:0] of other cells (geometry in RcArray) ----------------
    pub north: Signal<In, Bits<16>>,
    pub south: Signal<In, Bits<16>>,
    pub east: Signal<In, Bits<16>>,
    pub west: Signal<In, Bits<16>>,
    pub qr0: Signal<In, Bits<16>>,
    pub qr1: Signal<In, Bits<16>>,
    pub qr2: Signal<In, Bits<16>>,
    pub qr3: Signal<In, Bits<16>>,
    pub qc0: Signal<In, Bits<16>>,
    pub qc1: Signal<In, Bits<16>>,
    pub qc2: Signal<In, Bits<16>>,
    pub qc3: Signal<In, Bits<16>>,
    pub xr: Signal<In, Bits<16>>,
    pub xc: Signal<In, Bits<16>>,

    // ---- outputs -----------------------------------------------------------------------
    /// The output register OUT, and OUT[15:0] (what other cells read).
    pub out: Signal<Out, Bits<32>>,
    pub out16: Signal<Out, Bits<16>>,
    pub awake: Signal<Out, Bit>,
    /// A ZSTOR request formed this cycle, for port `zport` (position parity).
    pub zreq: Signal<Out, Bit>,
    pub zport: Signal<Out, Bit>,
    pub zx: Signal<Out, Bits<16>>,
    pub zy: Signal<Out, Bits<16>>,
    pub zz: Signal<Out, Bits<16>>,
    /// The request's colour, and above it the order key (`ztie`; 0 without it):
    /// `{key, colour}`, as the array's arbitration tree carries them.
    pub zck: Signal<Out, Bits<40>>,

    // ---- architectural state -----------------------------------------------------------
    pub regs: [DFF<Bits<16>>; 16],
    pub out_reg: DFF<Bits<32>>,
    pub flag_z: DFF<Bit>,
    pub flag_n: DFF<Bit>,
    pub asleep: DFF<Bit>,
    pub tag: DFF<Bits<4>>,
    pub ctx: DFF<Bits<32>>,
    pub fba: DFF<Bits<16>>,
    pub fbb: DFF<Bits<16>>,
    pub dir: DFF<Bit>,
    /// `ztie`: the order key register (never written without the extension).
    pub key: DFF<Bits<16>>,
    /// The machine has `ztie` (docs/architecture.md §7): `ZSTOR rb #0` loads `key` from FBB.
    /// A constant of the cell, not an input, so that a cell synthesised on its own (as the
    /// array's 64 instances are) drops the key logic on a machine without the extension.
    ztie: Constant<Bit>,

    // ---- the context decoded as it is latched (control flip-flops) --------------------
    // Two words rather than a flip-flop per field: rust-hdl updates every block in every
    // settle pass, so each block costs simulation time (Verilog: the same bits).
    /// Selections (fields by `packed_field!` below): [3:0] mux A source kind, [7:4] its
    /// index (register, or quadrant position k), [11:8] mux B source kind, [15:12] its
    /// register index, [16] B is the constant (I = 1), [19:17] condition, [22:20] what the
    /// op does, [26:23] which result R is. Enums as their declaration index.
    sel: DFF<Bits<27>>,
    /// Datapath controls, bit by bit: 0 Y = B (else 0), 1 invert Y, 2 carry-in, 3 X = OUT[31:15]
    /// and Y = zext(B) (DIVST), 4 reverse subtractor from B (else from 0), 5 pick A, 6 pick
    /// A when A < B (toggles bit 5), 7 MAC (OUT into the product sum), 8 WR, 9 WO, 11 shift
    /// left, 15..12 output shift amount (0: none, also when I = 1); 31..16 the
    /// sign-extended 12-bit constant.
    ctl: DFF<Bits<32>>,

    // ---- structure ----------------------------------------------------------------------
    /// This cell's row and column (its position in a column / row broadcast line), tied
    /// to constants by the array. Inputs rather than constants keep all 64 cells one
    /// Verilog module.
    pub row: Signal<In, Bits<3>>,
    pub col: Signal<In, Bits<3>>,
    pub dec: ContextDecoder,

    // ---- combinational locals -----------------------------------------------------------
    /// `ctl`'s next value: its write-back and shifter part, and its per-op part.
    ctl_d: Signal<Local, Bits<32>>,
    ctl_op: Signal<Local, Bits<32>>,
    /// `sel`'s next value and its fields (decoded from the incoming context).
    sel_d: Signal<Local, Bits<27>>,
    d_a_src: Signal<Local, ASrc>,
    d_a_idx: Signal<Local, Bits<4>>,
    d_b_src: Signal<Local, BSrc>,
    d_b_idx: Signal<Local, Bits<4>>,
    d_b_imm: Signal<Local, Bit>,
    d_kind: Signal<Local, OpKind>,
    d_rsel: Signal<Local, RSel>,
    d_bconst: Signal<Local, Bits<16>>,
    /// The latched selections (fields of `sel`) and the constant (`ctl` [31:16]).
    a_src: Signal<Local, ASrc>,
    a_idx: Signal<Local, Bits<4>>,
    b_src: Signal<Local, BSrc>,
    b_idx: Signal<Local, Bits<4>>,
    b_imm: Signal<Local, Bit>,
    bconst: Signal<Local, Bits<16>>,
    cond: Signal<Local, CondCode>,
    kind: Signal<Local, OpKind>,
    rsel: Signal<Local, RSel>,
    /// The latched context's `rd` and `imm12`.
    rd: Signal<Local, Bits<4>>,
    imm: Signal<Local, Bits<12>>,
    /// Register-file read ports (A, B, ZSTOR z and colour) and the quadrant inputs at k.
    ra: Signal<Local, Bits<16>>,
    rb: Signal<Local, Bits<16>>,
    rz: Signal<Local, Bits<16>>,
    qa: Signal<Local, Bits<16>>,
    qb: Signal<Local, Bits<16>>,
    a: Signal<Local, Bits<16>>,
    b: Signal<Local, Bits<16>>,
    /// sext(a), sext(b) to 18 bits, and sext(a) to 32 bits (SHL).
    sa18: Signal<Local, Bits<18>>,
    sb18: Signal<Local, Bits<18>>,
    sa: Signal<Local, Bits<32>>,
    /// !a and !n18 at their own widths (see the sign extensions in `logic`).
    a_inv: Signal<Local, Bits<16>>,
    n18_inv: Signal<Local, Bits<18>>,
    /// The adder: sum = ax + ay + cin; the reverse subtractor rsb = ry - sa; sum < 0.
    ax: Signal<Local, Bits<18>>,
    ay: Signal<Local, Bits<18>>,
    cin: Signal<Local, Bits<18>>,
    sum: Signal<Local, Bits<18>>,
    ry: Signal<Local, Bits<18>>,
    rsb: Signal<Local, Bits<18>>,
    lt: Signal<Local, Bit>,
    /// Multiplier: A[14:0], B[10:0], their product, the Baugh-Wooley rows, MAC's OUT, the result.
    ua: Signal<Local, Bits<16>>,
    ub: Signal<Local, Bits<16>>,
    prod: Signal<Local, Bits<32>>,
    corr_a: Signal<Local, Bits<32>>,
    corr_b: Signal<Local, Bits<32>>,
    corr_k: Signal<Local, Bits<32>>,
    acc: Signal<Local, Bits<32>>,
    mul: Signal<Local, Bits<32>>,
    /// Right shifter (SHR, SRA): inverted around a logical shift for a negative SRA.
    sr_neg: Signal<Local, Bit>,
    sr_in: Signal<Local, Bits<16>>,
    sr: Signal<Local, Bits<16>>,
    /// Pick A (else B): BYPAS, BYPSB, MIN, MAX.
    pick_a: Signal<Local, Bit>,
    /// 16-bit results, the adder's result, and every narrow result as 18 signed bits.
    l16: Signal<Local, Bits<16>>,
    alu18: Signal<Local, Bits<18>>,
    n18: Signal<Local, Bits<18>>,
    /// DIVST: OUT[31:15], after the conditional subtraction, and the result.
    hi: Signal<Local, Bits<17>>,
    hi_n: Signal<Local, Bits<17>>,
    div_r: Signal<Local, Bits<32>>,
    /// ALU result R and shifter output S.
    r: Signal<Local, Bits<32>>,
    s: Signal<Local, Bits<32>>,
    /// Output shifter: direction and amount, the value being shifted, a stage temporary,
    /// R is shifted >>> < 0.
    sh_left: Signal<Local, Bit>,
    sh_amt: Signal<Local, Bits<4>>,
    sh: Signal<Local, Bits<32>>,
    sh_t: Signal<Local, Bits<32>>,
    sh_neg: Signal<Local, Bit>,
    /// Predicate holds on the flags.
    holds: Signal<Local, Bit>,
    /// The op runs (awake, ordinary op, predicate holds).
    run: Signal<Local, Bit>,
    /// Position in the current line (column for a row broadcast, row for a column one).
    pos: Signal<Local, Bits<3>>,
    /// ZSTOR: base register + 2 .. + 5 (mod 16) and the colour bytes.
    zr2: Signal<Local, Bits<4>>,
    zr3: Signal<Local, Bits<4>>,
    zr4: Signal<Local, Bits<4>>,
    zr5: Signal<Local, Bits<4>>,
    zc_r: Signal<Local, Bits<8>>,
    zc_g: Signal<Local, Bits<8>>,
    zc_b: Signal<Local, Bits<8>>,
    /// The ZSTOR request before it goes to the outputs.
    zq: Signal<Local, Bit>,
    zq_x: Signal<Local, Bits<16>>,
    zq_y: Signal<Local, Bits<16>>,
    zq_z: Signal<Local, Bits<16>>,
    zq_colour: Signal<Local, Bits<24>>,
    zq_key: Signal<Local, Bits<16>>,

    /// Simulation only: `logic` has run at least once.
    _evaluated: bool,
    /// Simulation only: the evaluation shortcuts of `Logic for RcCell` are on (the default;
    /// [`RcCell::set_eval_shortcuts`]).
    _shortcut: bool,
    /// Simulation only (no Verilog): XOR mask applied to the context word the decoder sees,
    /// 0 unless a fault-injection test arms it ([`RcCell::inject_decode_fault`]).
    _fault_mask: u32,
    /// Simulation only: armed test faults ([`crate::fault`]).
    #[cfg(feature = "fault-injection")]
    _faults: crate::fault::FaultSet,
}

impl RcCell {
    /// Gives the cell the `ztie` extension (before the design is connected).
    pub fn set_ztie(&mut self, on: bool) {
        self.ztie = Constant::new(on);
    }

    /// A cell; (`row`, `col`) only set the initial values of the position inputs (the array
    /// drives them), so a cell tested alone knows where it is.
    pub fn new(row: usize, col: usize) -> Self {
        let mut c = Self {
            clock: Default::default(),
            ctx_in: Default::default(),
            fba_in: Default::default(),
            fbb_in: Default::default(),
            dir_in: Default::default(),
            ztie: Constant::new(false),
            north: Default::default(),
            south: Default::default(),
            east: Default::default(),
            west: Default::default(),
            qr0: Default::default(),
            qr1: Default::default(),
            qr2: Default::default(),
            qr3: Default::default(),
            qc0: Default::default(),
            qc1: Default::default(),
            qc2: Default::default(),
            qc3: Default::default(),
            xr: Default::default(),
            xc: Default::default(),
            out: Default::default(),
            out16: Default::default(),
            awake: Default::default(),
            zreq: Default::default(),
            zport: Default::default(),
            zx: Default::default(),
            zy: Default::default(),
            zz: Default::default(),
            zck: Default::default(),
            regs: Default::default(),
            out_reg: Default::default(),
            flag_z: Default::default(),
            flag_n: Default::default(),
            asleep: Default::default(),
            tag: Default::default(),
            ctx: Default::default(),
            fba: Default::default(),
            fbb: Default::default(),
            dir: Default::default(),
            key: Default::default(),
            sel: Default::default(),
            ctl: Default::default(),
            row: Default::default(),
            col: Default::default(),
            dec: Default::default(),
            ctl_d: Default::default(),
            ctl_op: Default::default(),
            sel_d: Default::default(),
            d_a_src: Default::default(),
            d_a_idx: Default::default(),
            d_b_src: Default::default(),
            d_b_idx: Default::default(),
            d_b_imm: Default::default(),
            d_kind: Default::default(),
            d_rsel: Default::default(),
            d_bconst: Default::default(),
            a_src: Default::default(),
            a_idx: Default::default(),
            b_src: Default::default(),
            b_idx: Default::default(),
            b_imm: Default::default(),
            bconst: Default::default(),
            cond: Default::default(),
            kind: Default::default(),
            rsel: Default::default(),
            rd: Default::default(),
            imm: Default::default(),
            ra: Default::default(),
            rb: Default::default(),
            rz: Default::default(),
            qa: Default::default(),
            qb: Default::default(),
            a: Default::default(),
            b: Default::default(),
            sa18: Default::default(),
            sb18: Default::default(),
            sa: Default::default(),
            a_inv: Default::default(),
            n18_inv: Default::default(),
            ax: Default::default(),
            ay: Default::default(),
            cin: Default::default(),
            sum: Default::default(),
            ry: Default::default(),
            rsb: Default::default(),
            lt: Default::default(),
            ua: Default::default(),
            ub: Default::default(),
            prod: Default::default(),
            corr_a: Default::default(),
            corr_b: Default::default(),
            corr_k: Default::default(),
            acc: Default::default(),
            mul: Default::default(),
            sr_neg: Default::default(),
            sr_in: Default::default(),
            sr: Default::default(),
            pick_a: Default::default(),
            l16: Default::default(),
            alu18: Default::default(),
            n18: Default::default(),
            hi: Default::default(),
            hi_n: Default::default(),
            div_r: Default::default(),
            r: Default::default(),
            s: Default::default(),
            sh_left: Default::default(),
            sh_amt: Default::default(),
            sh: Default::default(),
            sh_t: Default::default(),
            sh_neg: Default::default(),
            holds: Default::default(),
            run: Default::default(),
            pos: Default::default(),
            zr2: Default::default(),
            zr3: Default::default(),
            zr4: Default::default(),
            zr5: Default::default(),
            zc_r: Default::default(),
            zc_g: Default::default(),
            zc_b: Default::default(),
            zq: Default::default(),
            zq_x: Default::default(),
            zq_y: Default::default(),
            zq_z: Default::default(),
            zq_colour: Default::default(),
            zq_key: Default::default(),
            _evaluated: false,
            _shortcut: true,
            _fault_mask: 0,
            #[cfg(feature = "fault-injection")]
            _faults: Default::default(),
        };
        c.row.next = (row as u64 & 7).into();
        c.col.next = (col as u64 & 7).into();
        c
    }
}

impl Default for RcCell {
    fn default() -> Self {
        Self::new(0, 0)
    }
}

impl Logic for RcCell {
    /// Simulation shortcut, exact: the logic is a function of the signals tested in
    /// [`RcCell::inputs_changed`], so when none changed since the last evaluation its
    /// outputs would be rewritten with the same values. Skipping it cuts simulation time
    /// (most settle iterations of a cycle change nothing in most cells). The Verilog is that
    /// of [`RcCell::logic`].
    ///
    /// The clock alone only reaches the flip-flops' clock inputs: when it is all that
    /// changed, only those are rewritten.
    fn update(&mut self) {
        let shortcut = self._shortcut;
        if self._evaluated && shortcut && !self.inputs_changed() {
            if self.clock.changed {
                self.clock_tree();
            }
            return;
        }
        self._evaluated = true;
        self.logic();
        if shortcut {
            self.commit_clock_tree();
        }
        if self._fault_mask != 0 {
            // Rust-side only: the exported Verilog is that of `logic`, without the fault.
            let mask: Bits<32> = (self._fault_mask as u64).into();
            self.dec.word.next = self.ctx_in.val() ^ mask;
        }
        #[cfg(feature = "fault-injection")]
        self.apply_faults();
    }
    fn connect(&mut self) {
        RcCell::connect(self);
    }
    fn hdl(&self) -> Verilog {
        RcCell::hdl(self)
    }
}

impl RcCell {
    /// Turns this cell's evaluation shortcuts on or off (simulation only: they never change
    /// a value, and tests turn them off to check that).
    pub fn set_eval_shortcuts(&mut self, on: bool) {
        self._shortcut = on;
        self._evaluated = false;
    }

    /// Are this cell's evaluation shortcuts on?
    pub fn eval_shortcuts(&self) -> bool {
        self._shortcut
    }

    /// Test-only fault: the decoder sees the context word XOR `mask` from now on (e.g.
    /// `1 << 22` flips mux A's select: r0 <-> r1, N <-> S, ...); 0 disarms it. Simulation
    /// only: the Verilog export never contains it.
    #[cfg(feature = "fault-injection")]
    pub fn inject_decode_fault(&mut self, mask: u32) {
        self._fault_mask = mask;
        // Re-evaluate even if no input changes.
        self._evaluated = false;
    }

    /// Test-only: arm a [`crate::fault::Fault`] of this block (see `apply_faults`).
    #[cfg(feature = "fault-injection")]
    pub(crate) fn arm_fault(&mut self, f: crate::fault::Fault) {
        self._faults.insert(f);
        self._evaluated = false;
    }

    /// The armed [`crate::fault::Fault`]s, after `logic`: what the buggy line would drive.
    /// GT-as-GE and the mux B swap rewrite the decoder's view of the context word.
    #[cfg(feature = "fault-injection")]
    fn apply_faults(&mut self) {
        use crate::fault::Fault;
        use model::isa::context::{COND, IMM_SEL, MUX_B};
        use model::isa::{Cond, SrcB};
        let f = self._faults;
        if f.is_empty() {
            return;
        }
        let mut w = self.dec.word.next.to_u32();
        if f.has(Fault::PredGtAsGe) && COND.get(w) == Cond::Gt as u32 {
            w = COND.put(w, Cond::Ge as u32);
        }
        if f.has(Fault::MuxBNorthSouth) && IMM_SEL.get(w) == 0 {
            match SrcB::from_code(MUX_B.get(w)) {
                Some(SrcB::North) => w = MUX_B.put(w, SrcB::South.code()),
                Some(SrcB::South) => w = MUX_B.put(w, SrcB::North.code()),
                _ => {}
            }
        }
        self.dec.word.next = (w as u64).into();
        if f.has(Fault::FlagNFromBit15) && self.run.val() & self.ctl.q.val().get_bit(9) {
            self.flag_n.d.next = self.s.val().get_bit(15);
        }
        if f.has(Fault::WakeTagThreeBits)
            && (self.kind.val() == OpKind::Ptarg)
            && self.asleep.q.val()
            && (self.tag.q.val().get_bits::<3>(0) == self.imm.val().get_bits::<3>(0))
        {
            self.asleep.d.next = false;
        }
    }

    /// Does an input carry a value the cell has not taken yet (`next` differs from `val`),
    /// or must `logic` run regardless (first evaluation, a fault just armed)? The inputs
    /// from other cells' OUT (N, S, E, W, QR, QC, XR, XC) are looked at only with
    /// `neighbours`: they can only be pending after some cell's OUT changed.
    /// [`crate::rc_array::Cells`] skips a cell for which this is false and in which the
    /// last update changed nothing: updating it again would change nothing.
    #[inline]
    pub(crate) fn inputs_pending(&self, neighbours: bool) -> bool {
        fn p<T: Synth>(s: &Signal<In, T>) -> bool {
            s.next != s.val()
        }
        !self._evaluated
            || p(&self.clock)
            || self.clock.changed
            || p(&self.ctx_in)
            || p(&self.fba_in)
            || p(&self.fbb_in)
            || p(&self.dir_in)
            || p(&self.row)
            || p(&self.col)
            || (neighbours
                && (p(&self.north)
                    || p(&self.south)
                    || p(&self.east)
                    || p(&self.west)
                    || p(&self.qr0)
                    || p(&self.qr1)
                    || p(&self.qr2)
                    || p(&self.qr3)
                    || p(&self.qc0)
                    || p(&self.qc1)
                    || p(&self.qc2)
                    || p(&self.qc3)
                    || p(&self.xr)
                    || p(&self.xc)))
    }

    /// `f` on every flip-flop's clock input.
    fn dff_clocks(&mut self, mut f: impl FnMut(&mut Signal<In, Clock>)) {
        for r in self.regs.iter_mut() {
            f(&mut r.clock);
        }
        f(&mut self.out_reg.clock);
        f(&mut self.flag_z.clock);
        f(&mut self.flag_n.clock);
        f(&mut self.asleep.clock);
        f(&mut self.tag.clock);
        f(&mut self.ctx.clock);
        f(&mut self.fba.clock);
        f(&mut self.fbb.clock);
        f(&mut self.dir.clock);
        f(&mut self.key.clock);
        f(&mut self.sel.clock);
        f(&mut self.ctl.clock);
    }

    /// What `logic` does with the clock (every flip-flop's clock input follows it), with
    /// the commit of [`RcCell::commit_clock_tree`].
    fn clock_tree(&mut self) {
        let k = self.clock.val();
        self.dff_clocks(|c| {
            c.next = k;
            c.update_all();
        });
    }

    /// The flip-flops' clock inputs take the value just written to them now rather than in
    /// their own update after this one: the edge reaches them in the iteration the cell's
    /// clock changes, as if the clock tree had no delta delay.
    fn commit_clock_tree(&mut self) {
        self.dff_clocks(|c| c.update_all());
    }

    /// Every flip-flop's output (what `q.val()` reads), for [`crate::rc_array::Cells`].
    pub(crate) fn state(&self) -> CellSnapshot {
        CellSnapshot {
            regs: std::array::from_fn(|i| self.regs[i].q.val()),
            out: self.out_reg.q.val(),
            ctx: self.ctx.q.val(),
            fba: self.fba.q.val(),
            fbb: self.fbb.q.val(),
            key: self.key.q.val(),
            tag: self.tag.q.val(),
            flags: [
                self.flag_z.q.val(),
                self.flag_n.q.val(),
                self.asleep.q.val(),
                self.dir.q.val(),
            ],
            sel: self.sel.q.val(),
            ctl: self.ctl.q.val(),
        }
    }

    /// Did anything the logic reads, other than the clock, change in the last settle
    /// iteration?
    fn inputs_changed(&self) -> bool {
        let ins = [
            self.row.changed,
            self.col.changed,
            self.ctx_in.changed,
            self.fba_in.changed,
            self.fbb_in.changed,
            self.dir_in.changed,
            self.north.changed,
            self.south.changed,
            self.east.changed,
            self.west.changed,
            self.qr0.changed,
            self.qr1.changed,
            self.qr2.changed,
            self.qr3.changed,
            self.qc0.changed,
            self.qc1.changed,
            self.qc2.changed,
            self.qc3.changed,
            self.xr.changed,
            self.xc.changed,
        ];
        let state = [
            self.out_reg.q.changed,
            self.flag_z.q.changed,
            self.flag_n.q.changed,
            self.asleep.q.changed,
            self.tag.q.changed,
            self.ctx.q.changed,
            self.fba.q.changed,
            self.fbb.q.changed,
            self.dir.q.changed,
            self.key.q.changed,
            self.sel.q.changed,
            self.ctl.q.changed,
        ];
        let d = &self.dec;
        let dec = [
            d.op.changed,
            d.a_src.changed,
            d.a_reg.changed,
            d.a_k.changed,
            d.b_src.changed,
            d.b_reg.changed,
            d.cond.changed,
            d.rd.changed,
            d.wr.changed,
            d.wo.changed,
            d.imm_sel.changed,
            d.shift_left.changed,
            d.shift_amount.changed,
            d.imm12.changed,
        ];
        ins.iter().chain(&state).chain(&dec).any(|c| *c) || self.regs.iter().any(|r| r.q.changed)
    }

    #[hdl_gen]
    fn logic(&mut self) {
        // Every flip-flop holds unless written below.
        for i in 0..16 {
            self.regs[i].clock.next = self.clock.val();
            self.regs[i].d.next = self.regs[i].q.val();
        }
        dff_setup!(
            self, clock, out_reg, flag_z, flag_n, asleep, tag, ctx, fba, fbb, dir, key, sel, ctl
        );

        // Next cycle's context, buses and direction: latched every cycle (the array zeroes
        // them for cells that are not targeted).
        self.ctx.d.next = self.ctx_in.val();
        self.fba.d.next = self.fba_in.val();
        self.fbb.d.next = self.fbb_in.val();
        self.dir.d.next = self.dir_in.val();
        self.out.next = self.out_reg.q.val();
        self.out16.next = bit_cast::<16, 32>(self.out_reg.q.val());
        self.awake.next = !self.asleep.q.val();

        // ==== decode: the incoming context, into the control flip-flops ====
        self.dec.word.next = self.ctx_in.val();
        self.d_a_src.next = self.dec.a_src.val();
        self.d_a_idx.next = self.dec.a_reg.val() | bit_cast::<4, 2>(self.dec.a_k.val());
        self.d_b_src.next = self.dec.b_src.val();
        self.d_b_idx.next = self.dec.b_reg.val();
        self.d_b_imm.next = self.dec.imm_sel.val();
        self.d_kind.next = OpKind::Alu;
        self.d_rsel.next = RSel::Add;
        // ctl: see `RcCell::ctl`. The constant, write-back and output-shifter bits first.
        self.d_bconst.next = bit_cast::<16, 12>(self.dec.imm12.val());
        if self.dec.imm12.val().get_bit(11) {
            self.d_bconst.next = bit_cast::<16, 12>(self.dec.imm12.val()) | 0xf000;
        }
        self.ctl_d.next = bit_cast::<32, 16>(self.d_bconst.val()) << 16;
        if self.dec.wr.val() {
            self.ctl_d.next = self.ctl_d.val() | 0x100;
        }
        if self.dec.wo.val() {
            self.ctl_d.next = self.ctl_d.val() | 0x200;
        }
        // The output shift: none (amount 0) with a constant B, whose bits overlap the fields.
        if !self.dec.imm_sel.val() & (self.dec.shift_amount.val() != 0) {
            if self.dec.shift_left.val() {
                self.ctl_d.next = self.ctl_d.val() | 0x800;
            }
            self.ctl_d.next =
                self.ctl_d.val() | (bit_cast::<32, 4>(self.dec.shift_amount.val()) << 12);
        }
        // Per op: the result mux, and the adder's operands (X = A or the DIVST remainder;
        // Y = 0 or B, maybe inverted; carry-in), the reverse subtractor's B, the pick.
        self.ctl_op.next = 0.into();
        match self.dec.op.val() {
            RcOpCode::Keepp => self.d_kind.next = OpKind::Nop,
            RcOpCode::Invalid => self.d_kind.next = OpKind::Nop,
            RcOpCode::Pbran => self.d_kind.next = OpKind::Pbran,
            RcOpCode::Ptarg => self.d_kind.next = OpKind::Ptarg,
            RcOpCode::Zstor => {
                // x and y are read through the operand muxes: r[rd], r[rd + 1].
                self.d_kind.next = OpKind::Zstor;
                self.d_a_src.next = ASrc::Reg;
                self.d_a_idx.next = self.dec.rd.val();
                self.d_b_src.next = BSrc::Reg;
                self.d_b_idx.next = self.dec.rd.val() + 1;
                self.d_b_imm.next = false;
            }
            RcOpCode::Cmpab => {
                self.d_kind.next = OpKind::Cmp;
                self.ctl_op.next = 0x07.into();
            }
            RcOpCode::Bypas => {
                self.d_rsel.next = RSel::Pick;
                self.ctl_op.next = 0x20.into();
            }
            RcOpCode::Bypsb => self.d_rsel.next = RSel::Pick,
            RcOpCode::Incmt => self.ctl_op.next = 0x04.into(),
            RcOpCode::Decmt => self.ctl_op.next = 0x02.into(),
            RcOpCode::Addab => self.ctl_op.next = 0x01.into(),
            RcOpCode::Subab => self.ctl_op.next = 0x07.into(),
            RcOpCode::Subba => {
                self.d_rsel.next = RSel::Rsb;
                self.ctl_op.next = 0x10.into();
            }
            RcOpCode::Negaa => self.d_rsel.next = RSel::Rsb,
            RcOpCode::Absaa => self.d_rsel.next = RSel::Abs,
            RcOpCode::Absdf => {
                self.d_rsel.next = RSel::Abs;
                self.ctl_op.next = 0x17.into();
            }
            RcOpCode::Minab => {
                self.d_rsel.next = RSel::Pick;
                self.ctl_op.next = 0x47.into();
            }
            RcOpCode::Maxab => {
                self.d_rsel.next = RSel::Pick;
                self.ctl_op.next = 0x67.into();
            }
            RcOpCode::Andab => self.d_rsel.next = RSel::And,
            RcOpCode::Orrab => self.d_rsel.next = RSel::Or,
            RcOpCode::Xorab => self.d_rsel.next = RSel::Xor,
            RcOpCode::Notaa => self.d_rsel.next = RSel::Not,
            RcOpCode::Shlab => self.d_rsel.next = RSel::Shl,
            RcOpCode::Shrab => self.d_rsel.next = RSel::Shr,
            RcOpCode::Sraab => self.d_rsel.next = RSel::Sra,
            RcOpCode::Mulab => self.d_rsel.next = RSel::Mul,
            RcOpCode::Macab => {
                self.d_rsel.next = RSel::Mul;
                self.ctl_op.next = 0x80.into();
            }
            RcOpCode::Divst => {
                self.d_rsel.next = RSel::Div;
                self.ctl_op.next = 0x0f.into();
            }
        }
        self.ctl.d.next = self.ctl_d.val() | self.ctl_op.val();
        self.sel_d.next = 0.into();
        self.sel_d.next.set_value_a_src(self.d_a_src.val());
        self.sel_d.next.set_value_a_idx(self.d_a_idx.val());
        self.sel_d.next.set_value_b_src(self.d_b_src.val());
        self.sel_d.next.set_value_b_idx(self.d_b_idx.val());
        self.sel_d.next.set_value_b_imm(self.d_b_imm.val());
        self.sel_d.next.set_value_cc(self.dec.cond.val());
        self.sel_d.next.set_value_kind(self.d_kind.val());
        self.sel_d.next.set_value_rsel(self.d_rsel.val());
        self.sel.d.next = self.sel_d.val();

        // ==== execute: the latched context on the state at the start of the cycle ====
        self.a_src.next = self.sel.q.val().get_value_a_src();
        self.a_idx.next = self.sel.q.val().get_value_a_idx();
        self.b_src.next = self.sel.q.val().get_value_b_src();
        self.b_idx.next = self.sel.q.val().get_value_b_idx();
        self.b_imm.next = self.sel.q.val().get_value_b_imm();
        self.cond.next = self.sel.q.val().get_value_cc();
        self.kind.next = self.sel.q.val().get_value_kind();
        self.rsel.next = self.sel.q.val().get_value_rsel();
        self.bconst.next = self.ctl.q.val().get_value_hi16();
        self.rd.next = self.ctx.q.val().get_value_rd();
        self.imm.next = self.ctx.q.val().get_value_imm12();
        // Register-file read ports: operands A and B (ZSTOR's x, y), ZSTOR's z and colour.
        self.zr2.next = self.rd.val() + 2;
        self.zr3.next = self.rd.val() + 3;
        self.zr4.next = self.rd.val() + 4;
        self.zr5.next = self.rd.val() + 5;
        match self.a_idx.val().index() {
            0 => self.ra.next = self.regs[0].q.val(),
            1 => self.ra.next = self.regs[1].q.val(),
            2 => self.ra.next = self.regs[2].q.val(),
            3 => self.ra.next = self.regs[3].q.val(),
            4 => self.ra.next = self.regs[4].q.val(),
            5 => self.ra.next = self.regs[5].q.val(),
            6 => self.ra.next = self.regs[6].q.val(),
            7 => self.ra.next = self.regs[7].q.val(),
            8 => self.ra.next = self.regs[8].q.val(),
            9 => self.ra.next = self.regs[9].q.val(),
            10 => self.ra.next = self.regs[10].q.val(),
            11 => self.ra.next = self.regs[11].q.val(),
            12 => self.ra.next = self.regs[12].q.val(),
            13 => self.ra.next = self.regs[13].q.val(),
            14 => self.ra.next = self.regs[14].q.val(),
            _ => self.ra.next = self.regs[15].q.val(),
        }
        match self.b_idx.val().index() {
            0 => self.rb.next = self.regs[0].q.val(),
            1 => self.rb.next = self.regs[1].q.val(),
            2 => self.rb.next = self.regs[2].q.val(),
            3 => self.rb.next = self.regs[3].q.val(),
            4 => self.rb.next = self.regs[4].q.val(),
            5 => self.rb.next = self.regs[5].q.val(),
            6 => self.rb.next = self.regs[6].q.val(),
            7 => self.rb.next = self.regs[7].q.val(),
            8 => self.rb.next = self.regs[8].q.val(),
            9 => self.rb.next = self.regs[9].q.val(),
            10 => self.rb.next = self.regs[10].q.val(),
            11 => self.rb.next = self.regs[11].q.val(),
            12 => self.rb.next = self.regs[12].q.val(),
            13 => self.rb.next = self.regs[13].q.val(),
            14 => self.rb.next = self.regs[14].q.val(),
            _ => self.rb.next = self.regs[15].q.val(),
        }
        match self.zr2.val().index() {
            0 => self.rz.next = self.regs[0].q.val(),
            1 => self.rz.next = self.regs[1].q.val(),
            2 => self.rz.next = self.regs[2].q.val(),
            3 => self.rz.next = self.regs[3].q.val(),
            4 => self.rz.next = self.regs[4].q.val(),
            5 => self.rz.next = self.regs[5].q.val(),
            6 => self.rz.next = self.regs[6].q.val(),
            7 => self.rz.next = self.regs[7].q.val(),
            8 => self.rz.next = self.regs[8].q.val(),
            9 => self.rz.next = self.regs[9].q.val(),
            10 => self.rz.next = self.regs[10].q.val(),
            11 => self.rz.next = self.regs[11].q.val(),
            12 => self.rz.next = self.regs[12].q.val(),
            13 => self.rz.next = self.regs[13].q.val(),
            14 => self.rz.next = self.regs[14].q.val(),
            _ => self.rz.next = self.regs[15].q.val(),
        }
        match self.zr3.val().index() {
            0 => self.zc_r.next = bit_cast::<8, 16>(self.regs[0].q.val() >> 8),
            1 => self.zc_r.next = bit_cast::<8, 16>(self.regs[1].q.val() >> 8),
            2 => self.zc_r.next = bit_cast::<8, 16>(self.regs[2].q.val() >> 8),
            3 => self.zc_r.next = bit_cast::<8, 16>(self.regs[3].q.val() >> 8),
            4 => self.zc_r.next = bit_cast::<8, 16>(self.regs[4].q.val() >> 8),
            5 => self.zc_r.next = bit_cast::<8, 16>(self.regs[5].q.val() >> 8),
            6 => self.zc_r.next = bit_cast::<8, 16>(self.regs[6].q.val() >> 8),
            7 => self.zc_r.next = bit_cast::<8, 16>(self.regs[7].q.val() >> 8),
            8 => self.zc_r.next = bit_cast::<8, 16>(self.regs[8].q.val() >> 8),
            9 => self.zc_r.next = bit_cast::<8, 16>(self.regs[9].q.val() >> 8),
            10 => self.zc_r.next = bit_cast::<8, 16>(self.regs[10].q.val() >> 8),
            11 => self.zc_r.next = bit_cast::<8, 16>(self.regs[11].q.val() >> 8),
            12 => self.zc_r.next = bit_cast::<8, 16>(self.regs[12].q.val() >> 8),
            13 => self.zc_r.next = bit_cast::<8, 16>(self.regs[13].q.val() >> 8),
            14 => self.zc_r.next = bit_cast::<8, 16>(self.regs[14].q.val() >> 8),
            _ => self.zc_r.next = bit_cast::<8, 16>(self.regs[15].q.val() >> 8),
        }
        match self.zr4.val().index() {
            0 => self.zc_g.next = bit_cast::<8, 16>(self.regs[0].q.val() >> 8),
            1 => self.zc_g.next = bit_cast::<8, 16>(self.regs[1].q.val() >> 8),
            2 => self.zc_g.next = bit_cast::<8, 16>(self.regs[2].q.val() >> 8),
            3 => self.zc_g.next = bit_cast::<8, 16>(self.regs[3].q.val() >> 8),
            4 => self.zc_g.next = bit_cast::<8, 16>(self.regs[4].q.val() >> 8),
            5 => self.zc_g.next = bit_cast::<8, 16>(self.regs[5].q.val() >> 8),
            6 => self.zc_g.next = bit_cast::<8, 16>(self.regs[6].q.val() >> 8),
            7 => self.zc_g.next = bit_cast::<8, 16>(self.regs[7].q.val() >> 8),
            8 => self.zc_g.next = bit_cast::<8, 16>(self.regs[8].q.val() >> 8),
            9 => self.zc_g.next = bit_cast::<8, 16>(self.regs[9].q.val() >> 8),
            10 => self.zc_g.next = bit_cast::<8, 16>(self.regs[10].q.val() >> 8),
            11 => self.zc_g.next = bit_cast::<8, 16>(self.regs[11].q.val() >> 8),
            12 => self.zc_g.next = bit_cast::<8, 16>(self.regs[12].q.val() >> 8),
            13 => self.zc_g.next = bit_cast::<8, 16>(self.regs[13].q.val() >> 8),
            14 => self.zc_g.next = bit_cast::<8, 16>(self.regs[14].q.val() >> 8),
            _ => self.zc_g.next = bit_cast::<8, 16>(self.regs[15].q.val() >> 8),
        }
        match self.zr5.val().index() {
            0 => self.zc_b.next = bit_cast::<8, 16>(self.regs[0].q.val() >> 8),
            1 => self.zc_b.next = bit_cast::<8, 16>(self.regs[1].q.val() >> 8),
            2 => self.zc_b.next = bit_cast::<8, 16>(self.regs[2].q.val() >> 8),
            3 => self.zc_b.next = bit_cast::<8, 16>(self.regs[3].q.val() >> 8),
            4 => self.zc_b.next = bit_cast::<8, 16>(self.regs[4].q.val() >> 8),
            5 => self.zc_b.next = bit_cast::<8, 16>(self.regs[5].q.val() >> 8),
            6 => self.zc_b.next = bit_cast::<8, 16>(self.regs[6].q.val() >> 8),
            7 => self.zc_b.next = bit_cast::<8, 16>(self.regs[7].q.val() >> 8),
            8 => self.zc_b.next = bit_cast::<8, 16>(self.regs[8].q.val() >> 8),
            9 => self.zc_b.next = bit_cast::<8, 16>(self.regs[9].q.val() >> 8),
            10 => self.zc_b.next = bit_cast::<8, 16>(self.regs[10].q.val() >> 8),
            11 => self.zc_b.next = bit_cast::<8, 16>(self.regs[11].q.val() >> 8),
            12 => self.zc_b.next = bit_cast::<8, 16>(self.regs[12].q.val() >> 8),
            13 => self.zc_b.next = bit_cast::<8, 16>(self.regs[13].q.val() >> 8),
            14 => self.zc_b.next = bit_cast::<8, 16>(self.regs[14].q.val() >> 8),
            _ => self.zc_b.next = bit_cast::<8, 16>(self.regs[15].q.val() >> 8),
        }
        match self.a_idx.val().index() {
            0 => self.qa.next = self.qr0.val(),
            1 => self.qa.next = self.qr1.val(),
            2 => self.qa.next = self.qr2.val(),
            _ => self.qa.next = self.qr3.val(),
        }
        match self.a_idx.val().index() {
            0 => self.qb.next = self.qc0.val(),
            1 => self.qb.next = self.qc1.val(),
            2 => self.qb.next = self.qc2.val(),
            _ => self.qb.next = self.qc3.val(),
        }

        // ---- operand A (the default covers the enum's unused codes: no latch) ----
        self.a.next = self.ra.val();
        match self.a_src.val() {
            ASrc::Reg => self.a.next = self.ra.val(),
            ASrc::North => self.a.next = self.north.val(),
            ASrc::South => self.a.next = self.south.val(),
            ASrc::East => self.a.next = self.east.val(),
            ASrc::West => self.a.next = self.west.val(),
            ASrc::QRow => self.a.next = self.qa.val(),
            ASrc::QCol => self.a.next = self.qb.val(),
            ASrc::XRow => self.a.next = self.xr.val(),
            ASrc::XCol => self.a.next = self.xc.val(),
            ASrc::FbA => self.a.next = self.fba.q.val(),
            ASrc::Out => self.a.next = bit_cast::<16, 32>(self.out_reg.q.val()),
        }

        // ---- operand B: mux B, or the sign-extended constant (I = 1) ----
        self.b.next = 0.into();
        match self.b_src.val() {
            BSrc::Reg => self.b.next = self.rb.val(),
            BSrc::North => self.b.next = self.north.val(),
            BSrc::South => self.b.next = self.south.val(),
            BSrc::East => self.b.next = self.east.val(),
            BSrc::West => self.b.next = self.west.val(),
            BSrc::FbA => self.b.next = self.fba.q.val(),
            BSrc::FbB => self.b.next = self.fbb.q.val(),
            BSrc::Out => self.b.next = bit_cast::<16, 32>(self.out_reg.q.val()),
            BSrc::Reserved => self.b.next = 0.into(),
        }
        if self.b_imm.val() {
            self.b.next = self.bconst.val();
        }
        // 18-bit sign extensions (every adder result fits 18 signed bits).
        self.sa18.next = bit_cast::<18, 16>(self.a.val());
        if self.a.val().get_bit(15) {
            self.sa18.next = self.sa18.val() | 0x30000;
        }
        self.sb18.next = bit_cast::<18, 16>(self.b.val());
        if self.b.val().get_bit(15) {
            self.sb18.next = self.sb18.val() | 0x30000;
        }

        // ---- the adder X + Y + cin, and the reverse subtractor (B or 0) - A ----
        self.hi.next = bit_cast::<17, 32>(self.out_reg.q.val() >> 15);
        self.ax.next = self.sa18.val();
        self.ay.next = 0.into();
        if self.ctl.q.val().get_bit(0) {
            self.ay.next = self.sb18.val();
        }
        if self.ctl.q.val().get_bit(3) {
            // DIVST: OUT[31:15] - zext(B).
            self.ax.next = bit_cast::<18, 17>(self.hi.val());
            self.ay.next = bit_cast::<18, 16>(self.b.val());
        }
        if self.ctl.q.val().get_bit(1) {
            self.ay.next = !self.ay.val();
        }
        self.cin.next = 0.into();
        if self.ctl.q.val().get_bit(2) {
            self.cin.next = 1.into();
        }
        self.sum.next = self.ax.val() + self.ay.val() + self.cin.val();
        self.ry.next = 0.into();
        if self.ctl.q.val().get_bit(4) {
            self.ry.next = self.sb18.val();
        }
        self.rsb.next = self.ry.val() - self.sa18.val();
        // sa < sb when the adder subtracts (MIN, MAX, ABSD); ABS adds 0, so it is a < 0.
        self.lt.next = self.sum.val().get_bit(17);

        // ---- 16 x 12 signed multiply, Baugh-Wooley on the unsigned 15 x 11 one (operands as
        // bit patterns): with ua = A[14:0], ub = B[10:0],
        // sa * sb12 = ua * ub + a15 b11 << 26 + !(a15 ub) << 15 + !(b11 ua) << 11 - K, the
        // complements on 11 and 15 bits and K = 0x07ff7800 (their all-ones sum), with MAC's
        // OUT in the same sum: one adder tree of narrow non-negative rows, no negations.
        self.ua.next = self.a.val() & 0x7fff;
        self.ub.next = self.b.val() & 0x7ff;
        self.prod.next = self.ua.val() * self.ub.val();
        self.corr_a.next = 0x3ff_8000.into();
        if self.a.val().get_bit(15) {
            self.corr_a.next = bit_cast::<32, 16>(self.ub.val() ^ 0x7ff) << 15;
        }
        self.corr_b.next = 0x3ff_f800.into();
        if self.b.val().get_bit(11) {
            self.corr_b.next = bit_cast::<32, 16>(self.ua.val() ^ 0x7fff) << 11;
        }
        self.corr_k.next = 0.into();
        if self.a.val().get_bit(15) & self.b.val().get_bit(11) {
            self.corr_k.next = 0x400_0000.into();
        }
        self.acc.next = 0.into();
        if self.ctl.q.val().get_bit(7) {
            self.acc.next = self.out_reg.q.val();
        }
        self.mul.next = self.acc.val()
            + self.prod.val()
            + self.corr_a.val()
            + self.corr_b.val()
            + self.corr_k.val()
            - 0x07ff_7800;

        // ---- ALU: R. 16-bit results, then sign-extended 18-bit ones, then the wide ones.
        self.sr_neg.next = (self.rsel.val() == RSel::Sra) & self.a.val().get_bit(15);
        self.sr_in.next = self.a.val();
        if self.sr_neg.val() {
            self.sr_in.next = !self.a.val();
        }
        self.sr.next = self.sr_in.val() >> bit_cast::<4, 16>(self.b.val());
        if self.sr_neg.val() {
            self.sr.next = !self.sr.val();
        }
        self.pick_a.next =
            self.ctl.q.val().get_bit(5) ^ (self.ctl.q.val().get_bit(6) & self.lt.val());
        self.l16.next = 0.into();
        match self.rsel.val() {
            RSel::Pick => {
                self.l16.next = self.b.val();
                if self.pick_a.val() {
                    self.l16.next = self.a.val();
                }
            }
            RSel::And => self.l16.next = self.a.val() & self.b.val(),
            RSel::Or => self.l16.next = self.a.val() | self.b.val(),
            RSel::Xor => self.l16.next = self.a.val() ^ self.b.val(),
            RSel::Not => self.l16.next = !self.a.val(),
            RSel::Shr => self.l16.next = self.sr.val(),
            RSel::Sra => self.l16.next = self.sr.val(),
            _ => {}
        }
        self.alu18.next = self.sum.val();
        if (self.rsel.val() == RSel::Rsb) | ((self.rsel.val() == RSel::Abs) & self.lt.val()) {
            self.alu18.next = self.rsb.val();
        }
        self.n18.next = bit_cast::<18, 16>(self.l16.val());
        if self.l16.val().get_bit(15) & (self.rsel.val() != RSel::Shr) {
            self.n18.next = self.n18.val() | 0x30000;
        }
        match self.rsel.val() {
            RSel::Add => self.n18.next = self.alu18.val(),
            RSel::Rsb => self.n18.next = self.alu18.val(),
            RSel::Abs => self.n18.next = self.alu18.val(),
            _ => {}
        }
        // DIVST: subtract if it fits (no borrow), shift the quotient bit in.
        self.hi_n.next = self.hi.val();
        if !self.sum.val().get_bit(17) {
            self.hi_n.next = bit_cast::<17, 18>(self.sum.val());
        }
        self.div_r.next = (bit_cast::<32, 17>(self.hi_n.val()) << 16)
            | bit_cast::<32, 16>(bit_cast::<16, 32>(self.out_reg.q.val() << 1));
        if !self.sum.val().get_bit(17) {
            self.div_r.next = self.div_r.val() | 1;
        }
        // (Sign extensions as ones above the inverted value: no 32-bit literal.) The
        // inverted value goes through a signal of its own width: inline, Verilog would
        // widen the operand to 32 bits before `~` and the extension would be zeros.
        self.n18_inv.next = !self.n18.val();
        self.r.next = bit_cast::<32, 18>(self.n18.val());
        if self.n18.val().get_bit(17) {
            self.r.next = !bit_cast::<32, 18>(self.n18_inv.val());
        }
        self.a_inv.next = !self.a.val();
        self.sa.next = bit_cast::<32, 16>(self.a.val());
        if self.a.val().get_bit(15) {
            self.sa.next = !bit_cast::<32, 16>(self.a_inv.val());
        }
        match self.rsel.val() {
            RSel::Shl => self.r.next = self.sa.val() << bit_cast::<4, 16>(self.b.val()),
            RSel::Mul => self.r.next = self.mul.val(),
            RSel::Div => self.r.next = self.div_r.val(),
            _ => {}
        }

        // ---- output shifter: S = R << n or R >>> n (n = 0: none) ----
        // A left shift is a right shift of R bit-reversed (the reversals are wiring, and one
        // shifter serves both directions); the arithmetic right shift inverts a negative R
        // around a logical one. Four stages (1, 2, 4, 8) built from part-selects, which
        // simulate fast (see bits_ext); the reversals only run for a left shift.
        self.sh_left.next = self.ctl.q.val().get_bit(11);
        self.sh_amt.next = bit_cast::<4, 32>(self.ctl.q.val() >> 12);
        self.sh_neg.next = !self.sh_left.val() & self.r.val().get_bit(31);
        self.sh.next = self.r.val();
        if self.sh_neg.val() {
            self.sh.next = !self.r.val();
        }
        self.sh_t.next = 0.into();
        if self.sh_left.val() {
            for i in 0..32 {
                self.sh_t.next = self
                    .sh_t
                    .val()
                    .replace_bit(i, self.sh.val().get_bit(31 - i));
            }
            self.sh.next = self.sh_t.val();
        }
        if self.sh_amt.val().get_bit(0) {
            self.sh.next = bit_cast::<32, 31>(self.sh.val().get_value_sr1());
        }
        if self.sh_amt.val().get_bit(1) {
            self.sh.next = bit_cast::<32, 30>(self.sh.val().get_value_sr2());
        }
        if self.sh_amt.val().get_bit(2) {
            self.sh.next = bit_cast::<32, 28>(self.sh.val().get_value_sr4());
        }
        if self.sh_amt.val().get_bit(3) {
            self.sh.next = bit_cast::<32, 24>(self.sh.val().get_value_sr8());
        }
        if self.sh_left.val() {
            for i in 0..32 {
                self.sh_t.next = self
                    .sh_t
                    .val()
                    .replace_bit(i, self.sh.val().get_bit(31 - i));
            }
            self.sh.next = self.sh_t.val();
        }
        self.s.next = self.sh.val();
        if self.sh_neg.val() {
            self.s.next = !self.sh.val();
        }

        // ---- predicate on the flags at the start of the cycle ----
        self.holds.next = true;
        match self.cond.val() {
            CondCode::Al => self.holds.next = true,
            CondCode::Eq => self.holds.next = self.flag_z.q.val(),
            CondCode::Ne => self.holds.next = !self.flag_z.q.val(),
            CondCode::Lt => self.holds.next = self.flag_n.q.val(),
            CondCode::Ge => self.holds.next = !self.flag_n.q.val(),
            CondCode::Gt => self.holds.next = !self.flag_z.q.val() & !self.flag_n.q.val(),
            CondCode::Le => self.holds.next = self.flag_z.q.val() | self.flag_n.q.val(),
            CondCode::Nv => self.holds.next = false,
        }

        // ---- effects ----
        self.run.next = false;
        self.zq.next = false;
        self.pos.next = self.col.val();
        if self.dir.q.val() {
            self.pos.next = self.row.val();
        }
        self.zport.next = self.pos.val().get_bit(0);
        self.zq_x.next = 0.into();
        self.zq_y.next = 0.into();
        self.zq_z.next = 0.into();
        self.zq_colour.next = 0.into();
        self.zq_key.next = self.key.q.val();
        match self.kind.val() {
            OpKind::Nop => {}
            OpKind::Pbran => {
                if !self.asleep.q.val() & self.holds.val() {
                    self.asleep.d.next = true;
                    self.tag.d.next = bit_cast::<4, 12>(self.imm.val());
                }
            }
            OpKind::Ptarg => {
                if self.asleep.q.val() & (self.tag.q.val() == bit_cast::<4, 12>(self.imm.val())) {
                    self.asleep.d.next = false;
                }
            }
            OpKind::Zstor => {
                if !self.asleep.q.val()
                    & self.holds.val()
                    & self.imm.val().get_bit(self.pos.val().index())
                {
                    self.zq.next = true;
                }
                // (x, y, z, colour) = r[rb], r[rb+1], r[rb+2], {r[rb+3..rb+5][15:8]}.
                self.zq_x.next = self.a.val();
                self.zq_y.next = self.b.val();
                self.zq_z.next = self.rz.val();
                self.zq_colour.next = (bit_cast::<24, 8>(self.zc_r.val()) << 16)
                    | (bit_cast::<24, 8>(self.zc_g.val()) << 8)
                    | bit_cast::<24, 8>(self.zc_b.val());
                // ztie: a ZSTOR with no position (mask 0) loads the order key from FBB.
                if !self.asleep.q.val()
                    & self.holds.val()
                    & self.ztie.val()
                    & (bit_cast::<8, 12>(self.imm.val()) == 0)
                {
                    self.key.d.next = self.fbb.q.val();
                }
            }
            OpKind::Cmp => {
                // Compare to flags only: A - B from the adder.
                if !self.asleep.q.val() & self.holds.val() {
                    self.flag_z.d.next = self.sum.val() == 0;
                    self.flag_n.d.next = self.sum.val().get_bit(17);
                }
            }
            OpKind::Alu => {
                // Ordinary ALU ops: predicated writes of r[rd] and OUT/flags.
                self.run.next = !self.asleep.q.val() & self.holds.val();
            }
        }
        if self.run.val() & self.ctl.q.val().get_bit(9) {
            self.out_reg.d.next = self.s.val();
            self.flag_z.d.next = self.s.val() == 0;
            self.flag_n.d.next = self.s.val().get_bit(31);
        }
        for i in 0..16 {
            if self.run.val() & self.ctl.q.val().get_bit(8) & (self.rd.val().index() == i) {
                self.regs[i].d.next = bit_cast::<16, 32>(self.s.val());
            }
        }

        // Outputs are written once per evaluation (see the module docs).
        self.zreq.next = self.zq.val();
        self.zx.next = self.zq_x.val();
        self.zy.next = self.zq_y.val();
        self.zz.next = self.zq_z.val();
        self.zck.next = (bit_cast::<40, 16>(self.zq_key.val()) << 24)
            | bit_cast::<40, 24>(self.zq_colour.val());
    }
}
