//! `TinyRisc`: the control processor (docs/isa.md §2) with the issue timing of
//! docs/architecture.md §4.1, cycle for cycle with `model::sim::TinyRisc`. It is built as its
//! issue stage: in each cycle it looks at the registered state (bubble, second cycle, zclr,
//! load-use) and the module's start-of-cycle status, and either stalls or issues the
//! instruction at pc, which the external memory serves combinationally (`imem_*`), as it
//! serves `lw` (`dmem_*`) and the DMA. Decoding is generated from `model::isa`
//! ([`RiscDecoder`]); a MorphoSys op puts its word and register operands on the command bus
//! in its first issue cycle. An illegal word stops it (`trap`); memory bounds are the
//! memory's business (the simulation harness reports them as the model does).

use crate::decode::{MopCode, OpcCode, RiscDecoder};
use rust_hdl::prelude::*;

/// Why no instruction issues in a cycle (`None`: one issues, or the processor has halted).
/// The causes of `model::sim::StallCounters`, in its order of precedence.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum StallCause {
    None,
    Branch,
    LoadUse,
    TwoCycle,
    DmaBusy,
    FbInterlock,
    ArrayDrain,
    Zclr,
    HaltDrain,
}

impl StallCause {
    pub const ALL: [StallCause; 9] = [
        StallCause::None,
        StallCause::Branch,
        StallCause::LoadUse,
        StallCause::TwoCycle,
        StallCause::DmaBusy,
        StallCause::FbInterlock,
        StallCause::ArrayDrain,
        StallCause::Zclr,
        StallCause::HaltDrain,
    ];
    /// The cause of a `stall_cause` code.
    pub fn from_code(c: u64) -> StallCause {
        StallCause::ALL
            .get(c as usize)
            .copied()
            .unwrap_or(StallCause::None)
    }
}

#[derive(LogicBlock, Default)]
pub struct TinyRisc {
    pub clock: Signal<In, Clock>,

    // ---- external memory: instruction fetch and lw/sw (combinational reads) ----
    pub imem_addr: Signal<Out, Bits<32>>,
    pub imem_rdata: Signal<In, Bits<32>>,
    pub dmem_addr: Signal<Out, Bits<32>>,
    /// A `lw` issues: `dmem_rdata` = mem[dmem_addr] at the start of the cycle.
    pub dmem_re: Signal<Out, Bit>,
    /// A `sw` issues (the memory's bounds check looks at this one).
    pub store: Signal<Out, Bit>,
    /// The `sw` writes at the end of the cycle: not when the DMA writes the same word (§4.6).
    pub dmem_we: Signal<Out, Bit>,
    pub dmem_wdata: Signal<Out, Bits<32>>,
    pub dmem_rdata: Signal<In, Bits<32>>,

    // ---- the module's status at the start of the cycle (§4.1) and its DMA port ----
    pub dma_busy: Signal<In, Bit>,
    pub dma_set: Signal<In, Bit>,
    pub dma_is_fb: Signal<In, Bit>,
    pub array_busy: Signal<In, Bit>,
    pub zclr_busy: Signal<In, Bit>,
    pub rd_data: Signal<In, Bits<32>>,
    pub dma_mem_we: Signal<In, Bit>,
    pub dma_mem_addr: Signal<In, Bits<32>>,

    // ---- command bus (§4.1) ----
    pub cmd_valid: Signal<Out, Bit>,
    pub cmd_instr: Signal<Out, Bits<32>>,
    pub cmd_rs: Signal<Out, Bits<32>>,
    pub cmd_rt: Signal<Out, Bits<32>>,

    // ---- issue state, per cycle ----
    /// The instruction at pc is looked at this cycle (fetched, checked, maybe stalled).
    pub fetch: Signal<Out, Bit>,
    /// ... and it is not a legal instruction.
    pub illegal: Signal<Out, Bit>,
    /// An instruction issues this cycle.
    pub issued: Signal<Out, Bit>,
    /// Why no instruction issues: the [`StallCause`] as its position in that enum.
    pub stall_cause: Signal<Out, Bits<4>>,
    /// The `halted` and `trap` registers.
    pub is_halted: Signal<Out, Bit>,
    pub is_trapped: Signal<Out, Bit>,

    // ---- blocks and registers ----
    pub dec: RiscDecoder,
    pub pc: DFF<Bits<32>>,
    /// r0 ..= r15; r0 is never written.
    pub regs: [DFF<Bits<32>>; 16],
    pub halted: DFF<Bit>,
    /// Stopped on an illegal instruction.
    pub trap: DFF<Bit>,
    /// The bubble after a taken branch or jump.
    pub bubble: DFF<Bit>,
    /// Destination of the `lw` issued last cycle (`lw_valid`: there was one, not to r0).
    pub lw_valid: DFF<Bit>,
    pub lw_rd: DFF<Bits<4>>,
    /// Second cycle of a two-cycle op; `second_wr`: zrdz/zrdc write `second_rd` from rd_data.
    pub second: DFF<Bit>,
    pub second_wr: DFF<Bit>,
    pub second_rd: DFF<Bits<4>>,
    /// A zclr issued: the TinyRISC waits while the module says `zclr_busy`.
    pub zclr_wait: DFF<Bit>,
    /// The write of `rd_data` into the register file, in a block of its own.
    pub rdw: RdWrite,

    // ---- locals ----
    ra_idx: Signal<Local, Bits<4>>,
    rb_idx: Signal<Local, Bits<4>>,
    ra_use: Signal<Local, Bit>,
    rb_use: Signal<Local, Bit>,
    a_val: Signal<Local, Bits<32>>,
    b_val: Signal<Local, Bits<32>>,
    imm_s: Signal<Local, Bits<32>>,
    imm_z: Signal<Local, Bits<32>>,
    alu_b: Signal<Local, Bits<32>>,
    shamt: Signal<Local, Bits<5>>,
    a_lt: Signal<Local, Bit>,
    a_lo: Signal<Local, Bits<16>>,
    a_hi: Signal<Local, Bits<16>>,
    b_lo: Signal<Local, Bits<16>>,
    b_hi: Signal<Local, Bits<16>>,
    mul_ll: Signal<Local, Bits<32>>,
    mul_cross: Signal<Local, Bits<32>>,
    alu_out: Signal<Local, Bits<32>>,
    mem_addr: Signal<Local, Bits<32>>,
    pc_plus1: Signal<Local, Bits<32>>,
    // instruction classes
    is_dma_op: Signal<Local, Bit>,
    is_fb_op: Signal<Local, Bit>,
    is_drain_op: Signal<Local, Bit>,
    is_halt: Signal<Local, Bit>,
    // this cycle
    looks: Signal<Local, Bit>,
    /// The [`StallCause`] code (a plain code: an enum's Verilog localparams would be
    /// declared, unused, in every parent).
    cause: Signal<Local, Bits<4>>,
    go: Signal<Local, Bit>,
    taken: Signal<Local, Bit>,
    target: Signal<Local, Bits<32>>,
    wr_en: Signal<Local, Bit>,
    wr_idx: Signal<Local, Bits<4>>,
    wr_val: Signal<Local, Bits<32>>,
    /// rcrisc / rcawk issue, or a zrdz / zrdc's second cycle: `rd_data` into `rd_idx`.
    rd_en: Signal<Local, Bit>,
    rd_idx: Signal<Local, Bits<4>>,
    c_valid: Signal<Local, Bit>,
    c_instr: Signal<Local, Bits<32>>,
    c_rs: Signal<Local, Bits<32>>,
    c_rt: Signal<Local, Bits<32>>,
    ld: Signal<Local, Bit>,
    st: Signal<Local, Bit>,
    /// Simulation only: armed test faults (crate::fault).
    #[cfg(feature = "fault-injection")]
    pub(crate) _faults: crate::fault::FaultSet,
}

impl Logic for TinyRisc {
    fn update(&mut self) {
        self.logic();
        #[cfg(feature = "fault-injection")]
        self.apply_faults();
    }
    fn connect(&mut self) {
        TinyRisc::connect(self);
    }
    fn hdl(&self) -> Verilog {
        TinyRisc::hdl(self)
    }
}

impl TinyRisc {
    #[hdl_gen]
    fn logic(&mut self) {
        dff_setup!(
            self, clock, pc, halted, trap, bubble, lw_valid, lw_rd, second, second_wr, second_rd,
            zclr_wait
        );
        for i in 0..16 {
            self.regs[i].clock.next = self.clock.val();
            self.rdw.q[i].next = self.regs[i].q.val();
        }
        self.rdw.rd_data.next = self.rd_data.val();
        self.dec.word.next = self.imem_rdata.val();

        // ---- register operands: which registers the instruction reads ----
        self.ra_idx.next = self.dec.rs.val();
        self.rb_idx.next = self.dec.rt.val();
        self.ra_use.next = false;
        self.rb_use.next = false;
        if self.dec.morpho.val() {
            match self.dec.mop.val() {
                MopCode::Ldctx => {
                    self.ra_idx.next = self.dec.m_reg.val();
                    self.ra_use.next = true;
                }
                MopCode::Zclr => {
                    self.ra_idx.next = self.dec.m_reg.val();
                    self.ra_use.next = true;
                }
                MopCode::Ldfb => {
                    self.ra_idx.next = self.dec.m_reg.val();
                    self.rb_idx.next = self.dec.dma_rfb.val();
                    self.ra_use.next = true;
                    self.rb_use.next = true;
                }
                MopCode::Stfb => {
                    self.ra_idx.next = self.dec.m_reg.val();
                    self.rb_idx.next = self.dec.dma_rfb.val();
                    self.ra_use.next = true;
                    self.rb_use.next = true;
                }
                MopCode::Wfb => {
                    self.rb_idx.next = self.dec.bc_areg.val();
                    self.rb_use.next = true;
                }
                MopCode::Zrdz => {
                    self.rb_idx.next = self.dec.m_reg2.val();
                    self.rb_use.next = true;
                }
                MopCode::Zrdc => {
                    self.rb_idx.next = self.dec.m_reg2.val();
                    self.rb_use.next = true;
                }
                _ => {}
            }
        } else {
            match self.dec.opc.val() {
                OpcCode::Lui => {}
                OpcCode::J => {}
                OpcCode::Jal => {}
                OpcCode::Halt => {}
                OpcCode::Invalid => {}
                OpcCode::Lw => self.ra_use.next = true,
                OpcCode::Jr => self.ra_use.next = true,
                _ => {
                    // ALU ops (R form reads rt too), sw and branches.
                    self.ra_use.next = true;
                    self.rb_use.next = !self.dec.iform.val()
                        | (self.dec.opc.val() == OpcCode::Sw)
                        | (self.dec.opc.val() == OpcCode::Beq)
                        | (self.dec.opc.val() == OpcCode::Bne)
                        | (self.dec.opc.val() == OpcCode::Blt)
                        | (self.dec.opc.val() == OpcCode::Bge);
                }
            }
        }
        self.a_val.next = 0.into();
        self.b_val.next = 0.into();
        for i in 0..16 {
            if self.ra_idx.val().index() == i {
                self.a_val.next = self.regs[i].q.val();
            }
            if self.rb_idx.val().index() == i {
                self.b_val.next = self.regs[i].q.val();
            }
        }

        // ---- immediates and the ALU ----
        self.imm_z.next = bit_cast::<32, 16>(self.dec.imm16.val());
        self.imm_s.next = self.imm_z.val();
        if self.dec.imm16.val().get_bit(15) {
            // imm - 0x10000 (a bit_cast exports as a mask of the target width: no narrowing).
            self.imm_s.next = self.imm_z.val() - 0x10000;
        }
        // The second operand: rt, or the immediate of an I-form ALU op (branches compare rt).
        self.alu_b.next = self.b_val.val();
        if self.dec.iform.val() & !self.rb_use.val() {
            self.alu_b.next = self.imm_s.val();
            if (self.dec.opc.val() == OpcCode::And)
                | (self.dec.opc.val() == OpcCode::Or)
                | (self.dec.opc.val() == OpcCode::Xor)
            {
                self.alu_b.next = self.imm_z.val();
            }
        }
        self.shamt.next = bit_cast::<5, 32>(self.alu_b.val());
        // Signed a < b (slt with alu_b, blt/bge with b).
        self.a_lt.next = (self.a_val.val().get_bit(31) & !self.alu_b.val().get_bit(31))
            | ((self.a_val.val().get_bit(31) == self.alu_b.val().get_bit(31))
                & (self.a_val.val() < self.alu_b.val()));
        self.a_lo.next = bit_cast::<16, 32>(self.a_val.val());
        self.a_hi.next = bit_cast::<16, 32>(self.a_val.val() >> 16);
        self.b_lo.next = bit_cast::<16, 32>(self.alu_b.val());
        self.b_hi.next = bit_cast::<16, 32>(self.alu_b.val() >> 16);
        self.mul_ll.next = self.a_lo.val() * self.b_lo.val();
        self.mul_cross.next =
            (self.a_lo.val() * self.b_hi.val()) + (self.a_hi.val() * self.b_lo.val());
        match self.dec.opc.val() {
            OpcCode::Add => self.alu_out.next = self.a_val.val() + self.alu_b.val(),
            OpcCode::Sub => self.alu_out.next = self.a_val.val() - self.alu_b.val(),
            OpcCode::And => self.alu_out.next = self.a_val.val() & self.alu_b.val(),
            OpcCode::Or => self.alu_out.next = self.a_val.val() | self.alu_b.val(),
            OpcCode::Xor => self.alu_out.next = self.a_val.val() ^ self.alu_b.val(),
            OpcCode::Nor => self.alu_out.next = !(self.a_val.val() | self.alu_b.val()),
            OpcCode::Sll => self.alu_out.next = self.a_val.val() << self.shamt.val(),
            OpcCode::Srl => self.alu_out.next = self.a_val.val() >> self.shamt.val(),
            OpcCode::Sra => {
                if self.a_val.val().get_bit(31) {
                    self.alu_out.next = !((!self.a_val.val()) >> self.shamt.val());
                } else {
                    self.alu_out.next = self.a_val.val() >> self.shamt.val();
                }
            }
            OpcCode::Slt => {
                if self.a_lt.val() {
                    self.alu_out.next = 1.into();
                } else {
                    self.alu_out.next = 0.into();
                }
            }
            OpcCode::Sltu => {
                if self.a_val.val() < self.alu_b.val() {
                    self.alu_out.next = 1.into();
                } else {
                    self.alu_out.next = 0.into();
                }
            }
            OpcCode::Mul => self.alu_out.next = self.mul_ll.val() + (self.mul_cross.val() << 16),
            OpcCode::Lui => self.alu_out.next = self.imm_z.val() << 16,
            _ => self.alu_out.next = 0.into(),
        }
        self.mem_addr.next = self.a_val.val() + self.imm_s.val();
        self.pc_plus1.next = self.pc.q.val() + 1;

        // ---- instruction classes for the stall rules ----
        self.is_dma_op.next = false;
        self.is_fb_op.next = false;
        self.is_drain_op.next = false;
        if self.dec.morpho.val() {
            match self.dec.mop.val() {
                MopCode::Ldctx => self.is_dma_op.next = true,
                MopCode::Ldfb => self.is_dma_op.next = true,
                MopCode::Stfb => self.is_dma_op.next = true,
                MopCode::Dwait => self.is_dma_op.next = true,
                MopCode::Sbcb => self.is_fb_op.next = true,
                MopCode::Dbcb => self.is_fb_op.next = true,
                MopCode::Wfb => {
                    self.is_fb_op.next = true;
                    self.is_drain_op.next = true;
                }
                MopCode::Wfbi => {
                    self.is_fb_op.next = true;
                    self.is_drain_op.next = true;
                }
                MopCode::Rcrisc => self.is_drain_op.next = true,
                MopCode::Rcawk => self.is_drain_op.next = true,
                MopCode::Zrdz => self.is_drain_op.next = true,
                MopCode::Zrdc => self.is_drain_op.next = true,
                MopCode::Zclr => self.is_drain_op.next = true,
                MopCode::Cbcast => {}
                MopCode::Invalid => {}
            }
        }
        self.is_halt.next = !self.dec.morpho.val() & (self.dec.opc.val() == OpcCode::Halt);

        // ---- stall or issue (§4.1, in the model's order) ----
        self.looks.next = false;
        self.cause.next = 0.into(); // None
        if self.halted.q.val() {
        } else if self.bubble.q.val() {
            self.cause.next = 1.into(); // Branch
        } else if self.second.q.val() {
            self.cause.next = 3.into(); // TwoCycle
        } else if self.zclr_wait.q.val() & self.zclr_busy.val() {
            self.cause.next = 7.into(); // Zclr
        } else {
            self.looks.next = true;
            if self.lw_valid.q.val()
                & ((self.ra_use.val() & (self.ra_idx.val() == self.lw_rd.q.val()))
                    | (self.rb_use.val() & (self.rb_idx.val() == self.lw_rd.q.val())))
            {
                self.cause.next = 2.into(); // LoadUse
            } else if self.is_dma_op.val() & self.dma_busy.val() {
                self.cause.next = 4.into(); // DmaBusy
            } else if self.is_fb_op.val()
                & self.dma_busy.val()
                & self.dma_is_fb.val()
                & (self.dma_set.val() == self.dec.bc_fbset.val())
            {
                self.cause.next = 5.into(); // FbInterlock
            } else if self.is_drain_op.val() & self.array_busy.val() {
                self.cause.next = 6.into(); // ArrayDrain
            } else if self.is_halt.val() & (self.array_busy.val() | self.dma_busy.val()) {
                self.cause.next = 8.into(); // HaltDrain
            }
        }
        self.go.next = self.looks.val() & self.dec.legal.val() & (self.cause.val() == 0);

        // ---- what an issuing instruction does ----
        self.taken.next = false;
        self.target.next = self.pc_plus1.val() + self.imm_s.val();
        self.wr_en.next = false;
        self.wr_idx.next = self.dec.rt.val();
        self.wr_val.next = self.alu_out.val();
        self.rd_en.next = false;
        self.rd_idx.next = self.dec.m_reg.val();
        self.c_valid.next = false;
        self.c_rs.next = 0.into();
        self.c_rt.next = 0.into();
        self.ld.next = false;
        self.st.next = false;
        if self.dec.morpho.val() {
            self.c_valid.next = self.go.val();
            match self.dec.mop.val() {
                MopCode::Ldctx => self.c_rs.next = self.a_val.val(),
                MopCode::Zclr => self.c_rs.next = self.a_val.val(),
                MopCode::Ldfb => {
                    self.c_rs.next = self.a_val.val();
                    self.c_rt.next = self.b_val.val();
                }
                MopCode::Stfb => {
                    self.c_rs.next = self.a_val.val();
                    self.c_rt.next = self.b_val.val();
                }
                MopCode::Wfb => self.c_rt.next = self.b_val.val(),
                MopCode::Zrdz => self.c_rt.next = self.b_val.val(),
                MopCode::Zrdc => self.c_rt.next = self.b_val.val(),
                MopCode::Rcrisc => self.rd_en.next = self.go.val(),
                MopCode::Rcawk => self.rd_en.next = self.go.val(),
                _ => {}
            }
        } else {
            match self.dec.opc.val() {
                OpcCode::Lw => {
                    self.ld.next = self.go.val();
                    self.wr_en.next = self.go.val();
                    self.wr_val.next = self.dmem_rdata.val();
                }
                OpcCode::Sw => self.st.next = self.go.val(),
                OpcCode::Beq => self.taken.next = self.a_val.val() == self.b_val.val(),
                OpcCode::Bne => self.taken.next = self.a_val.val() != self.b_val.val(),
                OpcCode::Blt => self.taken.next = self.a_lt.val(),
                OpcCode::Bge => self.taken.next = !self.a_lt.val(),
                OpcCode::J => {
                    self.taken.next = true;
                    self.target.next = self.imm_z.val();
                }
                OpcCode::Jal => {
                    self.taken.next = true;
                    self.target.next = self.imm_z.val();
                    self.wr_en.next = self.go.val();
                    self.wr_val.next = self.pc_plus1.val();
                }
                OpcCode::Jr => {
                    self.taken.next = true;
                    self.target.next = self.a_val.val();
                }
                OpcCode::Halt => {}
                OpcCode::Invalid => {}
                _ => {
                    // ALU ops and lui: R form writes rd, I form rt.
                    self.wr_en.next = self.go.val();
                    if !self.dec.iform.val() {
                        self.wr_idx.next = self.dec.rd.val();
                    }
                }
            }
        }

        // No command: all four signals 0.
        self.c_instr.next = self.imem_rdata.val();
        if !self.c_valid.val() {
            self.c_instr.next = 0.into();
            self.c_rs.next = 0.into();
            self.c_rt.next = 0.into();
        }

        // ---- next state ----
        if self.looks.val() {
            self.lw_valid.d.next = false;
            self.zclr_wait.d.next = false;
        }
        if self.bubble.q.val() {
            self.bubble.d.next = false;
        }
        if self.second.q.val() {
            self.second.d.next = false;
            self.wr_en.next = false;
            self.rd_en.next = self.second_wr.q.val();
            self.rd_idx.next = self.second_rd.q.val();
        }
        if self.looks.val() & !self.dec.legal.val() {
            self.halted.d.next = true;
            self.trap.d.next = true;
        }
        if self.go.val() {
            self.pc.d.next = self.pc_plus1.val();
            if self.taken.val() {
                self.pc.d.next = self.target.val();
                self.bubble.d.next = true;
            }
            if self.is_halt.val() {
                self.pc.d.next = self.pc.q.val();
                self.halted.d.next = true;
            }
            if self.ld.val() & (self.dec.rt.val() != 0) {
                self.lw_valid.d.next = true;
                self.lw_rd.d.next = self.dec.rt.val();
            }
            if self.dec.morpho.val() {
                match self.dec.mop.val() {
                    MopCode::Sbcb => self.second.d.next = true,
                    MopCode::Dbcb => self.second.d.next = true,
                    MopCode::Wfb => self.second.d.next = true,
                    MopCode::Wfbi => self.second.d.next = true,
                    MopCode::Zrdz => self.second.d.next = true,
                    MopCode::Zrdc => self.second.d.next = true,
                    MopCode::Zclr => self.zclr_wait.d.next = true,
                    _ => {}
                }
                self.second_wr.d.next =
                    (self.dec.mop.val() == MopCode::Zrdz) | (self.dec.mop.val() == MopCode::Zrdc);
                self.second_rd.d.next = self.dec.m_reg.val();
            }
        }
        self.rdw.wr_en.next = self.wr_en.val();
        self.rdw.wr_idx.next = self.wr_idx.val();
        self.rdw.wr_val.next = self.wr_val.val();
        self.rdw.rd_en.next = self.rd_en.val();
        self.rdw.rd_idx.next = self.rd_idx.val();
        for i in 0..16 {
            self.regs[i].d.next = self.rdw.d_out[i].val();
        }

        // ---- outputs, each assigned once ----
        self.imem_addr.next = self.pc.q.val();
        self.dmem_addr.next = self.mem_addr.val();
        self.dmem_re.next = self.ld.val();
        self.store.next = self.st.val();
        self.dmem_we.next = self.st.val()
            & !(self.dma_mem_we.val() & (self.dma_mem_addr.val() == self.mem_addr.val()));
        self.dmem_wdata.next = self.b_val.val();
        self.cmd_valid.next = self.c_valid.val();
        self.cmd_instr.next = self.c_instr.val();
        self.cmd_rs.next = self.c_rs.val();
        self.cmd_rt.next = self.c_rt.val();
        self.fetch.next = self.looks.val();
        self.illegal.next = self.looks.val() & !self.dec.legal.val();
        self.issued.next = self.go.val();
        self.stall_cause.next = self.cause.val();
        self.is_halted.next = self.halted.q.val();
        self.is_trapped.next = self.trap.q.val();
    }
}

#[cfg(feature = "fault-injection")]
impl TinyRisc {
    /// The armed [`crate::fault::Fault`]s, after `logic`: what the buggy line would drive.
    fn apply_faults(&mut self) {
        use crate::fault::Fault;
        let issued_core = self.go.val() & !self.dec.morpho.val();
        if self._faults.has(Fault::BeqInverted)
            && issued_core
            && (self.dec.opc.val() == OpcCode::Beq)
        {
            // `taken = a == b` written `a != b`.
            let taken = self.a_val.val() != self.b_val.val();
            self.pc.d.next = if taken {
                self.target.val()
            } else {
                self.pc_plus1.val()
            };
            self.bubble.d.next = taken;
        }
        if self._faults.has(Fault::LoadUseDropped) {
            // The load-use register's set (`lw_valid <= 1` after a lw) left out.
            self.lw_valid.d.next = false;
        }
        if self._faults.has(Fault::R0Written) && self.wr_en.val() && (self.wr_idx.val() == 0) {
            // The register file's write loop from 0 instead of 1.
            self.regs[0].d.next = self.wr_val.val();
        }
        if self._faults.has(Fault::R0Written) && self.rd_en.val() && (self.rd_idx.val() == 0) {
            self.regs[0].d.next = self.rd_data.val();
        }
    }
}

/// The register file's write port: `d_out` is the registers `q` with one of them (not r0)
/// replaced, by the module's `rd_data` at `rd_idx` when `rd_en` (rcrisc, rcawk, a zrdz /
/// zrdc's second cycle), else by `wr_val` at `wr_idx` when `wr_en` (the two never come in
/// one cycle). A block of its own so that no statement of the TinyRISC's block reads
/// `rd_data`, which the module computes from the command the TinyRISC drives: in one block,
/// Verilator would see a loop (UNOPTFLAT) that no signal closes. One value choice, then one
/// compare-and-write per register, as a single write port costs.
#[derive(LogicBlock, Default)]
pub struct RdWrite {
    pub rd_data: Signal<In, Bits<32>>,
    pub rd_en: Signal<In, Bit>,
    pub rd_idx: Signal<In, Bits<4>>,
    pub wr_en: Signal<In, Bit>,
    pub wr_idx: Signal<In, Bits<4>>,
    pub wr_val: Signal<In, Bits<32>>,
    pub q: [Signal<In, Bits<32>>; 16],
    pub d_out: [Signal<Out, Bits<32>>; 16],
    en: Signal<Local, Bit>,
    idx: Signal<Local, Bits<4>>,
    val: Signal<Local, Bits<32>>,
}

impl Logic for RdWrite {
    #[hdl_gen]
    fn update(&mut self) {
        self.en.next = self.wr_en.val();
        self.idx.next = self.wr_idx.val();
        self.val.next = self.wr_val.val();
        if self.rd_en.val() {
            self.en.next = true;
            self.idx.next = self.rd_idx.val();
            self.val.next = self.rd_data.val();
        }
        for i in 0..16 {
            self.d_out[i].next = self.q[i].val();
        }
        for i in 1..16 {
            if self.en.val() & (self.idx.val().index() == i) {
                self.d_out[i].next = self.val.val();
            }
        }
    }
}
