//! `ContextMemory`: 2 blocks (row = 0, column = 1) x 8 sets x 64 contexts x 32 bits
//! (docs/architecture.md §4.4).
//!
//! Each set is its own memory with one read port, so a broadcast to all 8 lines reads the
//! 8 sets of one block in the same cycle; `words[l]` is `CM[read_block][l][read_ctx]`. The
//! read is combinational from the address and the cells register the word at the end of
//! the cycle: their context registers are the read port's output register, which gives the
//! "read in the issue cycle, latched at its end" timing of §4.2. Each block has one write
//! port, driven by the DMA; a read of the entry being written returns the old word.

use crate::ram::AsyncRam;
use rust_hdl::prelude::*;

/// Contexts per set: every value of the broadcast's `ctx` field.
pub const CONTEXTS: usize = 1 << model::isa::risc::BC_CTX.width;

#[derive(LogicBlock)]
pub struct ContextMemory {
    pub clock: Signal<In, Clock>,
    /// Read: block and context index; one word per line (set).
    pub read_block: Signal<In, Bit>,
    pub read_ctx: Signal<In, Bits<6>>,
    pub words: [Signal<Out, Bits<32>>; 8],
    /// Write (DMA): one word per cycle.
    pub write_enable: Signal<In, Bit>,
    pub write_block: Signal<In, Bit>,
    pub write_set: Signal<In, Bits<3>>,
    pub write_ctx: Signal<In, Bits<6>>,
    pub write_data: Signal<In, Bits<32>>,
    /// Set memories of the row block and of the column block.
    pub row_sets: Vec<AsyncRam<Bits<32>, 6>>,
    pub col_sets: Vec<AsyncRam<Bits<32>, 6>>,
    /// Simulation only: armed test faults (crate::fault).
    #[cfg(feature = "fault-injection")]
    pub(crate) _faults: crate::fault::FaultSet,
}

impl Default for ContextMemory {
    fn default() -> Self {
        Self {
            clock: Default::default(),
            read_block: Default::default(),
            read_ctx: Default::default(),
            words: Default::default(),
            write_enable: Default::default(),
            write_block: Default::default(),
            write_set: Default::default(),
            write_ctx: Default::default(),
            write_data: Default::default(),
            row_sets: (0..8).map(|_| AsyncRam::new(CONTEXTS)).collect(),
            col_sets: (0..8).map(|_| AsyncRam::new(CONTEXTS)).collect(),
            #[cfg(feature = "fault-injection")]
            _faults: Default::default(),
        }
    }
}

impl ContextMemory {
    /// Back-door read of `CM[block][set][ctx]`.
    pub fn peek(&self, block: usize, set: usize, ctx: usize) -> u32 {
        let sets = if block == 0 {
            &self.row_sets
        } else {
            &self.col_sets
        };
        sets.get(set).map_or(0, |m| m.peek(ctx).to_u32())
    }
}

impl Logic for ContextMemory {
    fn update(&mut self) {
        self.logic();
        #[cfg(feature = "fault-injection")]
        self.apply_faults();
    }
    fn connect(&mut self) {
        ContextMemory::connect(self);
    }
    fn hdl(&self) -> Verilog {
        ContextMemory::hdl(self)
    }
}

impl ContextMemory {
    #[hdl_gen]
    fn logic(&mut self) {
        for l in 0..8 {
            self.row_sets[l].clock.next = self.clock.val();
            self.row_sets[l].read_address.next = self.read_ctx.val();
            self.row_sets[l].write_address.next = self.write_ctx.val();
            self.row_sets[l].write_data.next = self.write_data.val();
            self.row_sets[l].write_enable.next = self.write_enable.val()
                & !self.write_block.val()
                & (self.write_set.val().index() == l);
            self.col_sets[l].clock.next = self.clock.val();
            self.col_sets[l].read_address.next = self.read_ctx.val();
            self.col_sets[l].write_address.next = self.write_ctx.val();
            self.col_sets[l].write_data.next = self.write_data.val();
            self.col_sets[l].write_enable.next = self.write_enable.val()
                & self.write_block.val()
                & (self.write_set.val().index() == l);
            if self.read_block.val() {
                self.words[l].next = self.col_sets[l].read_data.val();
            } else {
                self.words[l].next = self.row_sets[l].read_data.val();
            }
        }
    }
}

#[cfg(feature = "fault-injection")]
impl ContextMemory {
    /// The armed [`crate::fault::Fault`]s, after `logic`: what the buggy line would drive.
    fn apply_faults(&mut self) {
        if self._faults.has(crate::fault::Fault::CmReadCtxPlusOne) {
            for l in 0..8 {
                self.row_sets[l].read_address.next = self.read_ctx.val() + 1;
                self.col_sets[l].read_address.next = self.read_ctx.val() + 1;
            }
        }
    }
}
