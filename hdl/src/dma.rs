//! `Dma`: the DMA controller (docs/architecture.md §4.6, which gives each op's per-cycle
//! table). One transfer at a time, started by a `start_*` strobe and ignored while busy.
//! `stfb` presents entry k's FB address one cycle before it needs the data (the FB is a
//! synchronous RAM: entry 0 in the issue cycle, from the command; hdl/README.md, spec
//! reading 1). The memory port depends only on the DMA's registers, never on the command
//! inputs, so the harness can serve `mem_rdata` before settling the cycle; an idle DMA's
//! state is all zero.

use crate::bits_ext::Hi16;
use rust_hdl::prelude::*;

use model::sim::state::DmaKind;

/// Code of a transfer kind in `kind`: the discriminant of `model::sim::state::DmaKind`.
pub fn kind_code(k: DmaKind) -> u64 {
    k as u64
}

#[derive(LogicBlock)]
pub struct Dma {
    pub clock: Signal<In, Clock>,

    // ---- command (issue cycle) ----
    pub start_ldctx: Signal<In, Bit>,
    pub start_ldfb: Signal<In, Bit>,
    pub start_stfb: Signal<In, Bit>,
    /// `rs`: first memory word.
    pub base: Signal<In, Bits<32>>,
    /// ldctx: context words; ldfb / stfb: 32-bit words.
    pub count: Signal<In, Bits<16>>,
    pub ctx_set: Signal<In, Bits<3>>,
    pub ctx_block: Signal<In, Bit>,
    pub ctx_first: Signal<In, Bits<6>>,
    pub fb_set: Signal<In, Bit>,
    pub fb_bank: Signal<In, Bit>,
    /// `rfb`: first FB entry (taken mod depth).
    pub fb_entry: Signal<In, Bits<32>>,

    // ---- external memory ----
    pub mem_addr: Signal<Out, Bits<32>>,
    pub mem_re: Signal<Out, Bit>,
    pub mem_we: Signal<Out, Bit>,
    pub mem_wdata: Signal<Out, Bits<32>>,
    pub mem_rdata: Signal<In, Bits<32>>,

    // ---- context memory write ----
    pub cm_we: Signal<Out, Bit>,
    pub cm_block: Signal<Out, Bit>,
    pub cm_set: Signal<Out, Bits<3>>,
    pub cm_ctx: Signal<Out, Bits<6>>,
    pub cm_data: Signal<Out, Bits<32>>,

    // ---- frame-buffer port ----
    pub fb_read: Signal<Out, Bit>,
    pub fb_write: Signal<Out, Bit>,
    pub fb_sel_set: Signal<Out, Bit>,
    pub fb_sel_bank: Signal<Out, Bit>,
    pub fb_addr: Signal<Out, Bits<11>>,
    pub fb_wdata: Signal<Out, Bits<16>>,
    pub fb_rdata: Signal<In, Bits<16>>,

    // ---- status (state at the start of the cycle) ----
    pub busy: Signal<Out, Bit>,
    /// Busy with an ldfb / stfb (the FB set interlock applies).
    pub is_fb: Signal<Out, Bit>,
    pub set_out: Signal<Out, Bit>,

    // ---- state ----
    pub remaining: DFF<Bits<32>>,
    /// Transfer kind, coded as [`kind_code`] (0 when idle).
    pub kind: DFF<Bits<2>>,
    pub set: DFF<Bit>,
    bank: DFF<Bit>,
    block: DFF<Bit>,
    /// Next memory word address.
    addr: DFF<Bits<32>>,
    /// ldfb: this cycle writes the high half of the word.
    high: DFF<Bit>,
    /// ldctx: current set and context.
    cur_set: DFF<Bits<3>>,
    cur_ctx: DFF<Bits<6>>,
    /// ldfb: entry written this cycle; stfb: entry whose address is presented this cycle.
    entry: DFF<Bits<11>>,
    /// stfb: entry 2m, held until entry 2m+1 arrives.
    hold: DFF<Bits<16>>,

    entry_mask: Constant<Bits<11>>,
    k_ldctx: Constant<Bits<2>>,
    k_ldfb: Constant<Bits<2>>,
    k_stfb: Constant<Bits<2>>,
    idle: Signal<Local, Bit>,
    /// The outputs before they go out.
    o_mem_addr: Signal<Local, Bits<32>>,
    o_mem_re: Signal<Local, Bit>,
    o_mem_we: Signal<Local, Bit>,
    o_mem_wdata: Signal<Local, Bits<32>>,
    o_cm_we: Signal<Local, Bit>,
    o_cm_block: Signal<Local, Bit>,
    o_cm_set: Signal<Local, Bits<3>>,
    o_cm_ctx: Signal<Local, Bits<6>>,
    o_cm_data: Signal<Local, Bits<32>>,
    o_fb_read: Signal<Local, Bit>,
    o_fb_write: Signal<Local, Bit>,
    o_fb_sel_set: Signal<Local, Bit>,
    o_fb_sel_bank: Signal<Local, Bit>,
    o_fb_addr: Signal<Local, Bits<11>>,
    o_fb_wdata: Signal<Local, Bits<16>>,
    /// Simulation only: armed test faults (crate::fault).
    #[cfg(feature = "fault-injection")]
    pub(crate) _faults: crate::fault::FaultSet,
}

impl Dma {
    /// `fb_depth` is the frame buffer's entries per bank (a power of two).
    pub fn new(fb_depth: usize) -> Self {
        Self {
            clock: Default::default(),
            start_ldctx: Default::default(),
            start_ldfb: Default::default(),
            start_stfb: Default::default(),
            base: Default::default(),
            count: Default::default(),
            ctx_set: Default::default(),
            ctx_block: Default::default(),
            ctx_first: Default::default(),
            fb_set: Default::default(),
            fb_bank: Default::default(),
            fb_entry: Default::default(),
            mem_addr: Default::default(),
            mem_re: Default::default(),
            mem_we: Default::default(),
            mem_wdata: Default::default(),
            mem_rdata: Default::default(),
            cm_we: Default::default(),
            cm_block: Default::default(),
            cm_set: Default::default(),
            cm_ctx: Default::default(),
            cm_data: Default::default(),
            fb_read: Default::default(),
            fb_write: Default::default(),
            fb_sel_set: Default::default(),
            fb_sel_bank: Default::default(),
            fb_addr: Default::default(),
            fb_wdata: Default::default(),
            fb_rdata: Default::default(),
            busy: Default::default(),
            is_fb: Default::default(),
            set_out: Default::default(),
            remaining: Default::default(),
            kind: Default::default(),
            set: Default::default(),
            bank: Default::default(),
            block: Default::default(),
            addr: Default::default(),
            high: Default::default(),
            cur_set: Default::default(),
            cur_ctx: Default::default(),
            entry: Default::default(),
            hold: Default::default(),
            entry_mask: Constant::new(((fb_depth.max(1) - 1) as u64 & 0x7ff).into()),
            k_ldctx: Constant::new(kind_code(DmaKind::Ldctx).into()),
            k_ldfb: Constant::new(kind_code(DmaKind::Ldfb).into()),
            k_stfb: Constant::new(kind_code(DmaKind::Stfb).into()),
            idle: Default::default(),
            o_mem_addr: Default::default(),
            o_mem_re: Default::default(),
            o_mem_we: Default::default(),
            o_mem_wdata: Default::default(),
            o_cm_we: Default::default(),
            o_cm_block: Default::default(),
            o_cm_set: Default::default(),
            o_cm_ctx: Default::default(),
            o_cm_data: Default::default(),
            o_fb_read: Default::default(),
            o_fb_write: Default::default(),
            o_fb_sel_set: Default::default(),
            o_fb_sel_bank: Default::default(),
            o_fb_addr: Default::default(),
            o_fb_wdata: Default::default(),
            #[cfg(feature = "fault-injection")]
            _faults: Default::default(),
        }
    }
}

impl Default for Dma {
    fn default() -> Self {
        Self::new(1024)
    }
}

impl Logic for Dma {
    fn update(&mut self) {
        self.logic();
        #[cfg(feature = "fault-injection")]
        self.apply_faults();
    }
    fn connect(&mut self) {
        Dma::connect(self);
    }
    fn hdl(&self) -> Verilog {
        Dma::hdl(self)
    }
}

impl Dma {
    #[hdl_gen]
    fn logic(&mut self) {
        dff_setup!(
            self, clock, remaining, kind, set, bank, block, addr, high, cur_set, cur_ctx, entry,
            hold
        );
        // The status and the memory port's address and strobes depend on the registers
        // alone, and each is written apart from the start logic (no shared temporaries),
        // so Verilator schedules them in blocks of their own: the TinyRISC reads them and
        // drives the command the start logic reads, and one block for all would be a
        // loop to Verilator (UNOPTFLAT) though no signal closes one.
        self.busy.next = self.remaining.q.val() != 0;
        self.is_fb.next = (self.remaining.q.val() != 0) & (self.kind.q.val() != self.k_ldctx.val());
        self.set_out.next = self.set.q.val();
        self.o_mem_addr.next = 0.into();
        self.o_mem_re.next = false;
        self.o_mem_we.next = false;
        if self.remaining.q.val() != 0 {
            if (self.kind.q.val() == self.k_ldctx.val()) | (self.kind.q.val() == self.k_ldfb.val())
            {
                self.o_mem_addr.next = self.addr.q.val();
                self.o_mem_re.next = true;
            }
            if (self.kind.q.val() == self.k_stfb.val()) & !self.remaining.q.val().get_bit(0) {
                self.o_mem_addr.next = self.addr.q.val();
                self.o_mem_we.next = true;
            }
        }
        // The written word (from the frame buffer's read port) in a statement of its own.
        self.o_mem_wdata.next = 0.into();
        if (self.remaining.q.val() != 0)
            & (self.kind.q.val() == self.k_stfb.val())
            & !self.remaining.q.val().get_bit(0)
        {
            self.o_mem_wdata.next = (bit_cast::<32, 16>(self.fb_rdata.val()) << 16)
                | bit_cast::<32, 16>(self.hold.q.val());
        }

        self.idle.next = self.remaining.q.val() == 0;
        // Defaults: no access.
        self.o_cm_we.next = false;
        self.o_cm_block.next = self.block.q.val();
        self.o_cm_set.next = self.cur_set.q.val();
        self.o_cm_ctx.next = self.cur_ctx.q.val();
        self.o_cm_data.next = self.mem_rdata.val();
        self.o_fb_read.next = false;
        self.o_fb_write.next = false;
        self.o_fb_sel_set.next = self.set.q.val();
        self.o_fb_sel_bank.next = self.bank.q.val();
        self.o_fb_addr.next = self.entry.q.val();
        self.o_fb_wdata.next = bit_cast::<16, 32>(self.mem_rdata.val());

        if self.idle.val() {
            // ---- start a transfer (a count of 0 makes none) ----
            if self.start_ldctx.val() & (self.count.val() != 0) {
                self.remaining.d.next = bit_cast::<32, 16>(self.count.val());
                self.kind.d.next = self.k_ldctx.val();
                self.set.d.next = false;
                self.block.d.next = self.ctx_block.val();
                self.addr.d.next = self.base.val();
                self.cur_set.d.next = self.ctx_set.val();
                self.cur_ctx.d.next = self.ctx_first.val();
            }
            if self.start_ldfb.val() & (self.count.val() != 0) {
                self.remaining.d.next =
                    bit_cast::<32, 16>(self.count.val()) + bit_cast::<32, 16>(self.count.val());
                self.kind.d.next = self.k_ldfb.val();
                self.set.d.next = self.fb_set.val();
                self.bank.d.next = self.fb_bank.val();
                self.addr.d.next = self.base.val();
                self.high.d.next = false;
                self.entry.d.next = bit_cast::<11, 32>(self.fb_entry.val()) & self.entry_mask.val();
            }
            if self.start_stfb.val() & (self.count.val() != 0) {
                self.remaining.d.next =
                    bit_cast::<32, 16>(self.count.val()) + bit_cast::<32, 16>(self.count.val()) + 1;
                self.kind.d.next = self.k_stfb.val();
                self.set.d.next = self.fb_set.val();
                self.bank.d.next = self.fb_bank.val();
                self.addr.d.next = self.base.val();
                // Entry 0's address goes out now (its data is needed in cycle t+1).
                self.o_fb_read.next = true;
                self.o_fb_sel_set.next = self.fb_set.val();
                self.o_fb_sel_bank.next = self.fb_bank.val();
                self.o_fb_addr.next =
                    bit_cast::<11, 32>(self.fb_entry.val()) & self.entry_mask.val();
                self.entry.d.next = (self.o_fb_addr.val() + 1) & self.entry_mask.val();
            }
        } else {
            // ---- one busy cycle ----
            self.remaining.d.next = self.remaining.q.val() - 1;
            if self.remaining.q.val() == 1 {
                // Last cycle: back to the all-zero idle state.
                self.kind.d.next = self.k_ldctx.val();
                self.set.d.next = false;
            }
            if self.kind.q.val() == self.k_ldctx.val() {
                self.o_cm_we.next = true;
                self.addr.d.next = self.addr.q.val() + 1;
                self.cur_set.d.next = self.cur_set.q.val() + 1;
                if self.cur_set.q.val() == 7 {
                    self.cur_ctx.d.next = self.cur_ctx.q.val() + 1;
                }
            }
            if self.kind.q.val() == self.k_ldfb.val() {
                self.o_fb_write.next = true;
                if self.high.q.val() {
                    self.o_fb_wdata.next = self.mem_rdata.val().get_value_hi16();
                    self.addr.d.next = self.addr.q.val() + 1;
                }
                self.high.d.next = !self.high.q.val();
                self.entry.d.next = (self.entry.q.val() + 1) & self.entry_mask.val();
            }
            if self.kind.q.val() == self.k_stfb.val() {
                // Addresses of entries 1 .. 2w-1 while at least 3 cycles remain.
                if self.remaining.q.val() > 2 {
                    self.o_fb_read.next = true;
                    self.entry.d.next = (self.entry.q.val() + 1) & self.entry_mask.val();
                }
                if self.remaining.q.val().get_bit(0) {
                    // Odd remaining: entry 2m arrives, hold it.
                    self.hold.d.next = self.fb_rdata.val();
                } else {
                    // Even remaining: entry 2m+1 arrives, write the word.
                    self.addr.d.next = self.addr.q.val() + 1;
                }
            }
        }

        // Outputs once per evaluation (see RcCell's docs).
        self.mem_addr.next = self.o_mem_addr.val();
        self.mem_re.next = self.o_mem_re.val();
        self.mem_we.next = self.o_mem_we.val();
        self.mem_wdata.next = self.o_mem_wdata.val();
        self.cm_we.next = self.o_cm_we.val();
        self.cm_block.next = self.o_cm_block.val();
        self.cm_set.next = self.o_cm_set.val();
        self.cm_ctx.next = self.o_cm_ctx.val();
        self.cm_data.next = self.o_cm_data.val();
        self.fb_read.next = self.o_fb_read.val();
        self.fb_write.next = self.o_fb_write.val();
        self.fb_sel_set.next = self.o_fb_sel_set.val();
        self.fb_sel_bank.next = self.o_fb_sel_bank.val();
        self.fb_addr.next = self.o_fb_addr.val();
        self.fb_wdata.next = self.o_fb_wdata.val();
    }
}

#[cfg(feature = "fault-injection")]
impl Dma {
    /// The armed [`crate::fault::Fault`]s, after `logic`: what the buggy line would drive.
    fn apply_faults(&mut self) {
        use crate::fault::Fault;
        if self._faults.has(Fault::LdfbCountShort)
            && self.idle.val()
            && self.start_ldfb.val()
            && (self.count.val() != 0)
        {
            let n = bit_cast::<32, 16>(self.count.val());
            self.remaining.d.next = n + n - 1;
        }
        if self._faults.has(Fault::StfbAddrStep2)
            && !self.idle.val()
            && (self.kind.q.val() == self.k_stfb.val())
            && !self.remaining.q.val().get_bit(0)
        {
            self.addr.d.next = self.addr.q.val() + 2;
        }
    }
}
