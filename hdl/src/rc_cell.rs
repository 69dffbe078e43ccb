//! `RcCell`: one reconfigurable cell of the 8 x 8 array (docs/architecture.md §4.3,
//! docs/isa.md §1): the context latched at the end of cycle t executes in t+1 on the state
//! at the start of t+1; an asleep cell ignores everything but `PTARG L` with `L == tag`.
//! Arithmetic is on 32-bit `Bits` (rust-hdl's `Signed` is slow), every intermediate in a
//! local of its exact width so Verilog computes what the Rust simulation computes, and every
//! output port is written once per evaluation (hdl/README.md, "Verilog export").
//! The flip-flop holds `asleep` (reset value 0), since the reset state is awake.

use crate::bits_ext::{Sl1, Sl2, Sl4, Sl8, Sr1, Sr2, Sr4, Sr8};
use crate::decode::{ASrc, BSrc, CondCode, ContextDecoder, RcOpCode};
use rust_hdl::prelude::*;

/// The values of a cell's flip-flops ([`RcCell::state`]).
#[derive(Clone, Copy, Default, PartialEq)]
pub(crate) struct CellSnapshot {
    regs: [Bits<16>; 16],
    out: Bits<32>,
    ctx: Bits<32>,
    fba: Bits<16>,
    fbb: Bits<16>,
    tag: Bits<4>,
    flags: [bool; 4],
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
    pub zcolour: Signal<Out, Bits<24>>,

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

    // ---- structure ----------------------------------------------------------------------
    /// This cell's row and column (its position in a column / row broadcast line), tied
    /// to constants by the array. Inputs rather than constants keep all 64 cells one
    /// Verilog module.
    pub row: Signal<In, Bits<3>>,
    pub col: Signal<In, Bits<3>>,
    pub dec: ContextDecoder,

    // ---- combinational locals -----------------------------------------------------------
    a: Signal<Local, Bits<16>>,
    b: Signal<Local, Bits<16>>,
    /// sext(a), sext(b), sext(b[11:0]) (isa.md: `sa`, `sb`, `b12`).
    sa: Signal<Local, Bits<32>>,
    sb: Signal<Local, Bits<32>>,
    b12: Signal<Local, Bits<32>>,
    /// sa - sb: SUB, ABSD, MIN/MAX (its sign is sa < sb: no overflow on 17-bit values), CMP.
    diff: Signal<Local, Bits<32>>,
    /// Signed 16 x 12 product from the magnitudes |a|, |b12|.
    mul_a: Signal<Local, Bits<16>>,
    mul_b: Signal<Local, Bits<16>>,
    prod: Signal<Local, Bits<32>>,
    /// DIVST: t[32:16] and the divisor, both 17 bits.
    div_hi: Signal<Local, Bits<17>>,
    div_b: Signal<Local, Bits<17>>,
    div_lo: Signal<Local, Bits<16>>,
    div_bit: Signal<Local, Bits<32>>,
    /// ALU result R and shifter output S.
    r: Signal<Local, Bits<32>>,
    s: Signal<Local, Bits<32>>,
    /// Shifter stages: the value being shifted, a stage temporary, R is shifted >>> < 0.
    sh: Signal<Local, Bits<32>>,
    sh_t: Signal<Local, Bits<32>>,
    sh_neg: Signal<Local, Bit>,
    /// Predicate holds on the flags.
    holds: Signal<Local, Bit>,
    /// The op runs (awake, ordinary op, predicate holds).
    run: Signal<Local, Bit>,
    /// Position in the current line (column for a row broadcast, row for a column one).
    pos: Signal<Local, Bits<3>>,
    /// ZSTOR: base register + 1 .. + 5 (mod 16).
    zr1: Signal<Local, Bits<4>>,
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
    /// A cell; (`row`, `col`) only set the initial values of the position inputs (the array
    /// drives them), so a cell tested alone knows where it is.
    pub fn new(row: usize, col: usize) -> Self {
        let mut c = Self {
            clock: Default::default(),
            ctx_in: Default::default(),
            fba_in: Default::default(),
            fbb_in: Default::default(),
            dir_in: Default::default(),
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
            zcolour: Default::default(),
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
            row: Default::default(),
            col: Default::default(),
            dec: Default::default(),
            a: Default::default(),
            b: Default::default(),
            sa: Default::default(),
            sb: Default::default(),
            b12: Default::default(),
            diff: Default::default(),
            mul_a: Default::default(),
            mul_b: Default::default(),
            prod: Default::default(),
            div_hi: Default::default(),
            div_b: Default::default(),
            div_lo: Default::default(),
            div_bit: Default::default(),
            r: Default::default(),
            s: Default::default(),
            sh: Default::default(),
            sh_t: Default::default(),
            sh_neg: Default::default(),
            holds: Default::default(),
            run: Default::default(),
            pos: Default::default(),
            zr1: Default::default(),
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
            self.dec.word.next = self.ctx.q.val() ^ mask;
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
        if f.has(Fault::FlagNFromBit15) && self.run.val() & self.dec.wo.val() {
            self.flag_n.d.next = self.s.val().get_bit(15);
        }
        if f.has(Fault::WakeTagThreeBits)
            && (self.dec.op.val() == RcOpCode::Ptarg)
            && self.asleep.q.val()
            && (self.tag.q.val().get_bits::<3>(0) == self.dec.imm12.val().get_bits::<3>(0))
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
            tag: self.tag.q.val(),
            flags: [
                self.flag_z.q.val(),
                self.flag_n.q.val(),
                self.asleep.q.val(),
                self.dir.q.val(),
            ],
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
            d.imm12.changed,
            d.shift_left.changed,
            d.shift_amount.changed,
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
        dff_setup!(self, clock, out_reg, flag_z, flag_n, asleep, tag, ctx, fba, fbb, dir);

        // Next cycle's context, buses and direction: latched every cycle (the array zeroes
        // them for cells that are not targeted).
        self.ctx.d.next = self.ctx_in.val();
        self.fba.d.next = self.fba_in.val();
        self.fbb.d.next = self.fbb_in.val();
        self.dir.d.next = self.dir_in.val();
        self.dec.word.next = self.ctx.q.val();
        self.out.next = self.out_reg.q.val();
        self.out16.next = bit_cast::<16, 32>(self.out_reg.q.val());
        self.awake.next = !self.asleep.q.val();

        // ---- operand A ----
        self.a.next = 0.into();
        match self.dec.a_src.val() {
            ASrc::Reg => {
                for i in 0..16 {
                    if self.dec.a_reg.val().index() == i {
                        self.a.next = self.regs[i].q.val();
                    }
                }
            }
            ASrc::North => self.a.next = self.north.val(),
            ASrc::South => self.a.next = self.south.val(),
            ASrc::East => self.a.next = self.east.val(),
            ASrc::West => self.a.next = self.west.val(),
            ASrc::QRow => match self.dec.a_k.val().index() {
                0 => self.a.next = self.qr0.val(),
                1 => self.a.next = self.qr1.val(),
                2 => self.a.next = self.qr2.val(),
                _ => self.a.next = self.qr3.val(),
            },
            ASrc::QCol => match self.dec.a_k.val().index() {
                0 => self.a.next = self.qc0.val(),
                1 => self.a.next = self.qc1.val(),
                2 => self.a.next = self.qc2.val(),
                _ => self.a.next = self.qc3.val(),
            },
            ASrc::XRow => self.a.next = self.xr.val(),
            ASrc::XCol => self.a.next = self.xc.val(),
            ASrc::FbA => self.a.next = self.fba.q.val(),
            ASrc::Out => self.a.next = bit_cast::<16, 32>(self.out_reg.q.val()),
        }

        // ---- operand B: the sign-extended constant (I = 1) or mux B ----
        self.b.next = 0.into();
        if self.dec.imm_sel.val() {
            self.b.next = (bit_cast::<16, 12>(self.dec.imm12.val()) ^ 0x800) - 0x800;
        } else {
            match self.dec.b_src.val() {
                BSrc::Reg => {
                    for i in 0..16 {
                        if self.dec.b_reg.val().index() == i {
                            self.b.next = self.regs[i].q.val();
                        }
                    }
                }
                BSrc::North => self.b.next = self.north.val(),
                BSrc::South => self.b.next = self.south.val(),
                BSrc::East => self.b.next = self.east.val(),
                BSrc::West => self.b.next = self.west.val(),
                BSrc::FbA => self.b.next = self.fba.q.val(),
                BSrc::FbB => self.b.next = self.fbb.q.val(),
                BSrc::Out => self.b.next = bit_cast::<16, 32>(self.out_reg.q.val()),
                BSrc::Reserved => self.b.next = 0.into(),
            }
        }

        // Sign extensions by (x ^ msb) - msb, which is exact in any expression width.
        self.sa.next = (bit_cast::<32, 16>(self.a.val()) ^ 0x8000) - 0x8000;
        self.sb.next = (bit_cast::<32, 16>(self.b.val()) ^ 0x8000) - 0x8000;
        self.b12.next = (bit_cast::<32, 12>(bit_cast::<12, 16>(self.b.val())) ^ 0x800) - 0x800;
        self.diff.next = self.sa.val() - self.sb.val();

        // ---- 16 x 12 signed multiply: |a| * |b12| on the unsigned 16 x 16 multiplier,
        // negated when the signs differ (|-32768| = 0x8000 still fits 16 unsigned bits).
        self.mul_a.next = self.a.val();
        if self.a.val().get_bit(15) {
            self.mul_a.next = 0 - self.a.val();
        }
        self.mul_b.next = bit_cast::<16, 32>(self.b12.val());
        if self.b12.val().get_bit(31) {
            self.mul_b.next = 0 - bit_cast::<16, 32>(self.b12.val());
        }
        self.prod.next = self.mul_a.val() * self.mul_b.val();
        if self.a.val().get_bit(15) ^ self.b12.val().get_bit(31) {
            self.prod.next = 0 - self.prod.val();
        }
        self.div_hi.next = 0.into();
        self.div_b.next = 0.into();
        self.div_lo.next = 0.into();
        self.div_bit.next = 0.into();

        // ---- ALU: R ----
        self.r.next = 0.into();
        match self.dec.op.val() {
            RcOpCode::Bypas => self.r.next = self.sa.val(),
            RcOpCode::Bypsb => self.r.next = self.sb.val(),
            RcOpCode::Incmt => self.r.next = self.sa.val() + 1,
            RcOpCode::Decmt => self.r.next = self.sa.val() - 1,
            RcOpCode::Addab => self.r.next = self.sa.val() + self.sb.val(),
            RcOpCode::Subab => self.r.next = self.diff.val(),
            RcOpCode::Subba => self.r.next = self.sb.val() - self.sa.val(),
            RcOpCode::Andab => self.r.next = self.sa.val() & self.sb.val(),
            RcOpCode::Orrab => self.r.next = self.sa.val() | self.sb.val(),
            RcOpCode::Xorab => self.r.next = self.sa.val() ^ self.sb.val(),
            RcOpCode::Notaa => self.r.next = !self.sa.val(),
            RcOpCode::Shlab => self.r.next = self.sa.val() << self.b.val().get_bits::<4>(0),
            RcOpCode::Shrab => {
                self.r.next = bit_cast::<32, 16>(self.a.val()) >> self.b.val().get_bits::<4>(0)
            }
            RcOpCode::Sraab => {
                // Arithmetic shift: invert negatives around a logical shift.
                if self.a.val().get_bit(15) {
                    self.r.next = !((!self.sa.val()) >> self.b.val().get_bits::<4>(0));
                } else {
                    self.r.next = self.sa.val() >> self.b.val().get_bits::<4>(0);
                }
            }
            RcOpCode::Mulab => self.r.next = self.prod.val(),
            RcOpCode::Macab => self.r.next = self.out_reg.q.val() + self.prod.val(),
            RcOpCode::Absaa => {
                self.r.next = self.sa.val();
                if self.a.val().get_bit(15) {
                    self.r.next = 0 - self.sa.val();
                }
            }
            RcOpCode::Absdf => {
                self.r.next = self.diff.val();
                if self.diff.val().get_bit(31) {
                    self.r.next = 0 - self.diff.val();
                }
            }
            RcOpCode::Minab => {
                self.r.next = self.sb.val();
                if self.diff.val().get_bit(31) {
                    self.r.next = self.sa.val();
                }
            }
            RcOpCode::Maxab => {
                self.r.next = self.sa.val();
                if self.diff.val().get_bit(31) {
                    self.r.next = self.sb.val();
                }
            }
            RcOpCode::Cmpab => self.r.next = self.diff.val(),
            RcOpCode::Negaa => self.r.next = 0 - self.sa.val(),
            RcOpCode::Divst => {
                // t = OUT * 2 (33 bits); subtract zext(b) from t[32:16] = OUT[31:15] if it fits.
                self.div_hi.next = self.out_reg.q.val().get_bits::<17>(15);
                self.div_b.next = bit_cast::<17, 16>(self.b.val());
                if self.div_hi.val() >= self.div_b.val() {
                    self.div_hi.next = self.div_hi.val() - self.div_b.val();
                    self.div_bit.next = 1.into();
                }
                self.div_lo.next = bit_cast::<16, 32>(self.out_reg.q.val() << 1);
                self.r.next = (bit_cast::<32, 17>(self.div_hi.val()) << 16)
                    | bit_cast::<32, 16>(self.div_lo.val())
                    | self.div_bit.val();
            }
            _ => {}
        }

        // ---- output shifter: none with a constant B; else << n or >>> n ----
        // Four stages (1, 2, 4, 8) built from part-selects, which simulate fast (see
        // bits_ext); the arithmetic right shift inverts a negative R around a logical one.
        self.s.next = self.r.val();
        self.sh.next = self.r.val();
        self.sh_t.next = 0.into();
        self.sh_neg.next = !self.dec.shift_left.val() & self.r.val().get_bit(31);
        if !self.dec.imm_sel.val() & (self.dec.shift_amount.val() != 0) {
            if self.sh_neg.val() {
                self.sh.next = !self.r.val();
            }
            if self.dec.shift_amount.val().get_bit(0) {
                if self.dec.shift_left.val() {
                    self.sh_t.next = 0.into();
                    self.sh_t
                        .next
                        .set_value_sl1(bit_cast::<31, 32>(self.sh.val()));
                    self.sh.next = self.sh_t.val();
                } else {
                    self.sh.next = bit_cast::<32, 31>(self.sh.val().get_value_sr1());
                }
            }
            if self.dec.shift_amount.val().get_bit(1) {
                if self.dec.shift_left.val() {
                    self.sh_t.next = 0.into();
                    self.sh_t
                        .next
                        .set_value_sl2(bit_cast::<30, 32>(self.sh.val()));
                    self.sh.next = self.sh_t.val();
                } else {
                    self.sh.next = bit_cast::<32, 30>(self.sh.val().get_value_sr2());
                }
            }
            if self.dec.shift_amount.val().get_bit(2) {
                if self.dec.shift_left.val() {
                    self.sh_t.next = 0.into();
                    self.sh_t
                        .next
                        .set_value_sl4(bit_cast::<28, 32>(self.sh.val()));
                    self.sh.next = self.sh_t.val();
                } else {
                    self.sh.next = bit_cast::<32, 28>(self.sh.val().get_value_sr4());
                }
            }
            if self.dec.shift_amount.val().get_bit(3) {
                if self.dec.shift_left.val() {
                    self.sh_t.next = 0.into();
                    self.sh_t
                        .next
                        .set_value_sl8(bit_cast::<24, 32>(self.sh.val()));
                    self.sh.next = self.sh_t.val();
                } else {
                    self.sh.next = bit_cast::<32, 24>(self.sh.val().get_value_sr8());
                }
            }
            self.s.next = self.sh.val();
            if self.sh_neg.val() {
                self.s.next = !self.sh.val();
            }
        }

        // ---- predicate on the flags at the start of the cycle ----
        self.holds.next = true;
        match self.dec.cond.val() {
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
        self.zr1.next = self.dec.rd.val() + 1;
        self.zr2.next = self.dec.rd.val() + 2;
        self.zr3.next = self.dec.rd.val() + 3;
        self.zr4.next = self.dec.rd.val() + 4;
        self.zr5.next = self.dec.rd.val() + 5;
        self.zc_r.next = 0.into();
        self.zc_g.next = 0.into();
        self.zc_b.next = 0.into();
        match self.dec.op.val() {
            RcOpCode::Keepp => {}
            RcOpCode::Invalid => {}
            RcOpCode::Pbran => {
                if !self.asleep.q.val() & self.holds.val() {
                    self.asleep.d.next = true;
                    self.tag.d.next = bit_cast::<4, 12>(self.dec.imm12.val());
                }
            }
            RcOpCode::Ptarg => {
                if self.asleep.q.val()
                    & (self.tag.q.val() == bit_cast::<4, 12>(self.dec.imm12.val()))
                {
                    self.asleep.d.next = false;
                }
            }
            RcOpCode::Zstor => {
                if !self.asleep.q.val()
                    & self.holds.val()
                    & self.dec.imm12.val().get_bit(self.pos.val().index())
                {
                    self.zq.next = true;
                }
                // (x, y, z, colour) = r[rb], r[rb+1], r[rb+2], {r[rb+3..rb+5][15:8]}.
                for i in 0..16 {
                    if self.dec.rd.val().index() == i {
                        self.zq_x.next = self.regs[i].q.val();
                    }
                    if self.zr1.val().index() == i {
                        self.zq_y.next = self.regs[i].q.val();
                    }
                    if self.zr2.val().index() == i {
                        self.zq_z.next = self.regs[i].q.val();
                    }
                    if self.zr3.val().index() == i {
                        self.zc_r.next = self.regs[i].q.val().get_bits::<8>(8);
                    }
                    if self.zr4.val().index() == i {
                        self.zc_g.next = self.regs[i].q.val().get_bits::<8>(8);
                    }
                    if self.zr5.val().index() == i {
                        self.zc_b.next = self.regs[i].q.val().get_bits::<8>(8);
                    }
                }
                self.zq_colour.next = (bit_cast::<24, 8>(self.zc_r.val()) << 16)
                    | (bit_cast::<24, 8>(self.zc_g.val()) << 8)
                    | bit_cast::<24, 8>(self.zc_b.val());
            }
            RcOpCode::Cmpab => {
                // Compare to flags only.
                if !self.asleep.q.val() & self.holds.val() {
                    self.flag_z.d.next = self.diff.val() == 0;
                    self.flag_n.d.next = self.diff.val().get_bit(31);
                }
            }
            _ => {
                // Ordinary ALU ops: predicated writes of r[rd] and OUT/flags.
                self.run.next = !self.asleep.q.val() & self.holds.val();
            }
        }
        if self.run.val() & self.dec.wo.val() {
            self.out_reg.d.next = self.s.val();
            self.flag_z.d.next = self.s.val() == 0;
            self.flag_n.d.next = self.s.val().get_bit(31);
        }
        for i in 0..16 {
            if self.run.val() & self.dec.wr.val() & (self.dec.rd.val().index() == i) {
                self.regs[i].d.next = bit_cast::<16, 32>(self.s.val());
            }
        }

        // Outputs are written once per evaluation (see the module docs).
        self.zreq.next = self.zq.val();
        self.zx.next = self.zq_x.val();
        self.zy.next = self.zq_y.val();
        self.zz.next = self.zq_z.val();
        self.zcolour.next = self.zq_colour.val();
    }
}
