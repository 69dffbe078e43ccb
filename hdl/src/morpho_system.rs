//! `MorphoSystem`: the whole MorphoSys of docs/architecture.md §1, [`TinyRisc`] driving
//! [`ReconfigurableModule`] over the command bus, with the external memory as ports: the
//! memory is outside the design (a synthesis user attaches theirs; the simulation harness
//! serves a model `Memory`). Three ports, all reads combinational and from the memory as at
//! the start of the cycle, all writes at its end (§4.6):
//! - `imem_*`: instruction fetch at pc;
//! - `dmem_*`: `lw` / `sw` (`dmem_we` is already 0 when the DMA writes the same word, so
//!   the DMA's write wins whatever order the memory applies them in);
//! - `mem_*`: the DMA's port, as on the module.

use crate::reconfigurable_module::ReconfigurableModule;
use crate::tiny_risc::TinyRisc;
use crate::RtlConfig;
use rust_hdl::prelude::*;

#[derive(LogicBlock)]
pub struct MorphoSystem {
    pub clock: Signal<In, Clock>,
    // ---- instruction fetch ----
    pub imem_addr: Signal<Out, Bits<32>>,
    /// The instruction at `imem_addr` is read this cycle (else the word is not used).
    pub imem_re: Signal<Out, Bit>,
    pub imem_rdata: Signal<In, Bits<32>>,
    // ---- lw / sw ----
    pub dmem_addr: Signal<Out, Bits<32>>,
    pub dmem_re: Signal<Out, Bit>,
    pub dmem_we: Signal<Out, Bit>,
    pub dmem_wdata: Signal<Out, Bits<32>>,
    pub dmem_rdata: Signal<In, Bits<32>>,
    /// A `sw` issues (`dmem_we` before the DMA-wins rule: what a bounds check looks at).
    pub dmem_store: Signal<Out, Bit>,
    // ---- DMA ----
    pub mem_addr: Signal<Out, Bits<32>>,
    pub mem_re: Signal<Out, Bit>,
    pub mem_we: Signal<Out, Bit>,
    pub mem_wdata: Signal<Out, Bits<32>>,
    pub mem_rdata: Signal<In, Bits<32>>,
    // ---- run state ----
    /// `halt` issued (or an illegal instruction stopped the processor: `trap`).
    pub halted: Signal<Out, Bit>,
    pub trap: Signal<Out, Bit>,
    /// The word at pc is not a legal instruction (the processor stops at the edge).
    pub illegal: Signal<Out, Bit>,
    /// Per cycle: an instruction issues, or why not (`tiny_risc::StallCause` code).
    pub issued: Signal<Out, Bit>,
    pub stall_cause: Signal<Out, Bits<4>>,

    pub risc: TinyRisc,
    /// The reconfigurable module (`module` is a Verilog keyword).
    pub rm: ReconfigurableModule,
}

impl MorphoSystem {
    /// The system for a configuration (see [`RtlConfig::validate`]).
    pub fn new(cfg: &RtlConfig) -> Self {
        MorphoSystem {
            clock: Default::default(),
            imem_addr: Default::default(),
            imem_rdata: Default::default(),
            dmem_addr: Default::default(),
            dmem_re: Default::default(),
            dmem_we: Default::default(),
            dmem_wdata: Default::default(),
            dmem_rdata: Default::default(),
            mem_addr: Default::default(),
            mem_re: Default::default(),
            mem_we: Default::default(),
            mem_wdata: Default::default(),
            mem_rdata: Default::default(),
            halted: Default::default(),
            trap: Default::default(),
            illegal: Default::default(),
            issued: Default::default(),
            stall_cause: Default::default(),
            imem_re: Default::default(),
            dmem_store: Default::default(),
            risc: Default::default(),
            rm: ReconfigurableModule::new(cfg),
        }
    }
}

impl Default for MorphoSystem {
    fn default() -> Self {
        Self::new(&RtlConfig::default())
    }
}

impl Logic for MorphoSystem {
    #[hdl_gen]
    fn update(&mut self) {
        self.risc.clock.next = self.clock.val();
        self.rm.clock.next = self.clock.val();
        // TinyRISC <-> external memory
        self.imem_addr.next = self.risc.imem_addr.val();
        self.risc.imem_rdata.next = self.imem_rdata.val();
        self.dmem_addr.next = self.risc.dmem_addr.val();
        self.dmem_re.next = self.risc.dmem_re.val();
        self.dmem_we.next = self.risc.dmem_we.val();
        self.dmem_wdata.next = self.risc.dmem_wdata.val();
        self.risc.dmem_rdata.next = self.dmem_rdata.val();
        // TinyRISC -> module: the command bus
        self.rm.cmd_valid.next = self.risc.cmd_valid.val();
        self.rm.cmd_instr.next = self.risc.cmd_instr.val();
        self.rm.cmd_rs.next = self.risc.cmd_rs.val();
        self.rm.cmd_rt.next = self.risc.cmd_rt.val();
        // module -> TinyRISC: status and the DMA's write (for the sw/DMA write order)
        self.risc.dma_busy.next = self.rm.dma_busy.val();
        self.risc.dma_set.next = self.rm.dma_set.val();
        self.risc.dma_is_fb.next = self.rm.dma_is_fb.val();
        self.risc.array_busy.next = self.rm.array_busy.val();
        self.risc.zclr_busy.next = self.rm.zclr_busy.val();
        self.risc.rd_data.next = self.rm.rd_data.val();
        self.risc.dma_mem_we.next = self.rm.mem_we.val();
        self.risc.dma_mem_addr.next = self.rm.mem_addr.val();
        // module <-> external memory (DMA)
        self.mem_addr.next = self.rm.mem_addr.val();
        self.mem_re.next = self.rm.mem_re.val();
        self.mem_we.next = self.rm.mem_we.val();
        self.mem_wdata.next = self.rm.mem_wdata.val();
        self.rm.mem_rdata.next = self.mem_rdata.val();
        self.halted.next = self.risc.is_halted.val();
        self.trap.next = self.risc.is_trapped.val();
        self.illegal.next = self.risc.illegal.val();
        self.issued.next = self.risc.issued.val();
        self.stall_cause.next = self.risc.stall_cause.val();
        self.imem_re.next = self.risc.fetch.val();
        self.dmem_store.next = self.risc.store.val();
    }
}
