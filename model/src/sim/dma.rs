//! `Dma`: the DMA controller (docs/architecture.md §4.6). One transfer at a time between
//! external memory and the context memory (`ldctx`) or the frame buffer (`ldfb`, `stfb`),
//! one word (CM) or one 16-bit entry (FB) per cycle, started in the issue cycle `t` and
//! busy in cycles `t+1+k`.

use super::context_memory::ContextMemory;
use super::frame_buffer::FrameBuffer;
use super::memory::MemPort;
use super::state::{Command, DmaKind, DmaState, Status};
use crate::isa::risc::{CTX_BLOCK, CTX_COUNT, CTX_FIRST, CTX_SET, DMA_BANK, DMA_FBSET, DMA_WORDS};
use crate::isa::Mop;

/// DMA words moved, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DmaCounters {
    pub transfers: u64,
    pub busy_cycles: u64,
    /// Context words written to the CM.
    pub ldctx_words: u64,
    /// 32-bit memory words moved into the FB (two entries each).
    pub ldfb_words: u64,
    /// 32-bit memory words written from the FB.
    pub stfb_words: u64,
}

/// An access outside external memory (a run-time error in that cycle).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryFault {
    pub addr: u32,
    pub write: bool,
}

/// The DMA controller's registers: the architectural [`DmaState`] and the transfer's own.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dma {
    pub(super) st: DmaState,
    /// Cycle index within the transfer (the `k` of §4.6).
    k: u32,
    base: u32,
    block: u8,
    set: u8,
    ctx: u8,
    bank: u8,
    rfb: u32,
    /// stfb: the even entry read in the previous cycle.
    low: u16,
}

impl Dma {
    /// The architectural state (architecture.md §5).
    pub fn state(&self) -> DmaState {
        self.st
    }

    /// Start the transfer of `ldctx`, `ldfb` or `stfb` command `cmd` (the DMA is idle).
    pub(super) fn start(&mut self, m: Mop, cmd: &Command, c: &mut DmaCounters) {
        let w = cmd.instr;
        let (kind, total) = match m {
            Mop::Ldctx => (DmaKind::Ldctx, CTX_COUNT.get(w)),
            Mop::Ldfb => (DmaKind::Ldfb, 2 * DMA_WORDS.get(w)),
            _ => (DmaKind::Stfb, 2 * DMA_WORDS.get(w) + 1),
        };
        // A count of 0 makes no transfer.
        if (kind != DmaKind::Stfb && total == 0) || (kind == DmaKind::Stfb && total == 1) {
            return;
        }
        let is_fb = kind != DmaKind::Ldctx;
        *self = Dma {
            st: DmaState {
                busy: true,
                kind,
                fb_set: if is_fb { DMA_FBSET.get(w) as u8 } else { 0 },
                remaining: total,
            },
            k: 0,
            base: cmd.rs,
            block: CTX_BLOCK.get(w) as u8,
            set: CTX_SET.get(w) as u8,
            ctx: CTX_FIRST.get(w) as u8,
            bank: DMA_BANK.get(w) as u8,
            rfb: cmd.rt,
            low: 0,
        };
        c.transfers += 1;
    }

    /// One busy cycle `t+1+k` (architecture.md §4.6): its memory access on `st`'s memory
    /// port outputs, its CM or FB write.
    pub(super) fn step<M: MemPort + ?Sized>(
        &mut self,
        st: &mut Status,
        mem: &mut M,
        cm: &mut ContextMemory,
        fb: &mut FrameBuffer,
        c: &mut DmaCounters,
    ) -> Result<(), MemoryFault> {
        let k = self.k;
        let read = |mem: &mut M, addr: u32, st: &mut Status| {
            st.mem_addr = addr;
            mem.read(addr).ok_or(MemoryFault { addr, write: false })
        };
        match self.st.kind {
            DmaKind::Ldctx => {
                let v = read(mem, self.base.wrapping_add(k), st)?;
                let sk = self.set as usize + k as usize;
                cm.write(self.block as usize, sk % 8, self.ctx as usize + sk / 8, v);
                c.ldctx_words += 1;
            }
            DmaKind::Ldfb => {
                let v = read(mem, self.base.wrapping_add(k / 2), st)?;
                let e = if k.is_multiple_of(2) {
                    v as u16
                } else {
                    (v >> 16) as u16
                };
                fb.set(
                    self.st.fb_set as usize,
                    self.bank as usize,
                    self.rfb as u64 + k as u64,
                    e,
                );
                c.ldfb_words += (k % 2) as u64;
            }
            DmaKind::Stfb => {
                // Entries are read in cycles t+1 .. t+2w; word m is written at the end of
                // t+2+2m; the last busy cycle t+1+2w only retires (read-latency cycle).
                if self.st.remaining > 1 {
                    let e = fb.get(
                        self.st.fb_set as usize,
                        self.bank as usize,
                        self.rfb as u64 + k as u64,
                    );
                    if k.is_multiple_of(2) {
                        self.low = e;
                    } else {
                        let addr = self.base.wrapping_add(k / 2);
                        let v = (e as u32) << 16 | self.low as u32;
                        st.mem_addr = addr;
                        st.mem_we = true;
                        st.mem_wdata = v;
                        if !mem.write(addr, v) {
                            return Err(MemoryFault { addr, write: true });
                        }
                        c.stfb_words += 1;
                    }
                }
            }
        }
        c.busy_cycles += 1;
        self.k += 1;
        self.st.remaining -= 1;
        if self.st.remaining == 0 {
            // Idle: all DMA state reads 0 (kind = 0, fb_set = 0).
            *self = Dma::default();
        }
        Ok(())
    }
}
