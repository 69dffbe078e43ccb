//! The module's cycle shortcuts, each with exactly the effect of [`Module::cycle`]'s
//! general path (`cycle_general`, every case as docs/architecture.md §4 reads):
//!
//! - **Quiet cycles.** Nothing in flight but broadcasts and perhaps a DMA transfer (no Z
//!   request, clear or read-back, no wfb) and the command a broadcast or none: most of the
//!   cycle has nothing to do. Checked by model/tests/sim_fastpath.rs and
//!   testbench/tests/bench_fastpath.rs, which turn the shortcuts off with
//!   `Module::set_reference_path`.
//! - **Idle stretches.** No context in the cells or the broadcast pipeline and no command:
//!   only the DMA and a Z clear move, so [`Module::run_idle`] runs them without the rest of
//!   the cycle (a clear with no DMA in one step). Checked by model/tests/sim_idle_skip.rs,
//!   which stops runs at random cycles inside the stretches.

use super::{Module, ModuleError, NO_MOP};
use crate::isa::risc::MOP;
use crate::isa::Mop;
use crate::sim::memory::MemPort;
use crate::sim::rc_array::{ZArb, CELLS};
use crate::sim::state::{Command, Hold, Status, ZCycle};

impl Module {
    /// Nothing in flight but perhaps the DMA and a Z clear: no context in the cells or the
    /// broadcast pipeline, no Z request, read-back or FB write pending (and the fast paths
    /// on). A cycle with no command then only moves the DMA and the clear on.
    pub fn idle(&self) -> bool {
        !self.array.loaded
            && !self.stage_valid
            && self.zreq[0].is_none()
            && self.zreq[1].is_none()
            && self.wfb.is_none()
            && self.zrd.is_none()
            && !self.array.reference()
    }

    /// Up to `max` cycles with no command from an [`Module::idle`] state, for as long as
    /// `hold` holds on the start-of-cycle status: exactly what that many [`Module::cycle`]s
    /// with an invalid command do, without the per-cycle work that has nothing to do (a
    /// clear with no DMA goes in one step). Returns the cycles run and, if a cycle failed
    /// (a DMA access out of memory), its error: that cycle then counts as in
    /// [`Module::cycle`] (begun, not finished).
    pub fn run_idle<M: MemPort + ?Sized>(
        &mut self,
        max: u64,
        hold: Hold,
        mem: &mut M,
    ) -> (u64, Result<(), ModuleError>) {
        debug_assert!(self.idle());
        let mut n = 0u64;
        let res = loop {
            if n == max {
                break Ok(());
            }
            let mut st = self.status();
            if !hold.holds(&st) {
                break Ok(());
            }
            if !self.dma.st.busy && self.z.clearing() {
                // Only the clear moves: all its cycles (or up to `max`) at once.
                let k = self.z.clear_cycles_left().min(max - n);
                self.z.clear_step(k);
                self.last_status = st;
                n += k;
                self.cycle += k;
                continue;
            }
            self.z.clear_step(1);
            if self.dma.st.busy {
                if let Err(e) = self.dma_step(&mut st, mem) {
                    break Err(e);
                }
            }
            self.last_status = st;
            n += 1;
            self.cycle += 1;
        };
        // Every cycle begun: the cells ran KEEPP or slept (the failed one too).
        let begun = n + res.is_err() as u64;
        let aw = self.array.awake_count() as u64;
        self.stats.cells.idle += begun * aw;
        self.stats.cells.sleeping += begun * (CELLS as u64 - aw);
        if n > 0 {
            self.last_z = ZCycle::default();
        }
        self.stats.cycles += n;
        (n, res)
    }

    /// Whether cycle `cmd` is a quiet one (see the header).
    #[inline(always)]
    pub(super) fn is_quiet(&self, cmd: &Command) -> bool {
        let broadcast_or_none = !cmd.valid
            || (cmd.instr >> 31 == 1 && {
                let m = MOP.get(cmd.instr);
                m == Mop::Cbcast as u32 || m == Mop::Sbcb as u32 || m == Mop::Dbcb as u32
            });
        broadcast_or_none
            && !self.z.clearing()
            && self.zrd.is_none()
            && self.wfb.is_none()
            && self.zreq[0].is_none()
            && self.zreq[1].is_none()
    }

    /// [`Module::cycle`] for a quiet cycle.
    #[inline(always)]
    pub(super) fn cycle_quiet<M: MemPort + ?Sized>(
        &mut self,
        cmd: &Command,
        mem: &mut M,
    ) -> Result<Status, ModuleError> {
        let mut st = self.status();
        let w = cmd.instr;
        let mop = if cmd.valid { MOP.get(w) } else { NO_MOP };
        let (now_valid, direct) = self.broadcast_reads(mop, w);
        let mut zarb = ZArb::default();
        self.execute_array(&mut zarb)?;
        if self.dma.st.busy {
            self.dma_step(&mut st, mem)?;
        }
        self.latch_contexts(now_valid, direct, w);
        self.latch_zreq(&zarb);
        // No request was pending, so the Z-buffer did nothing.
        self.last_z = ZCycle::default();
        self.last_status = st;
        self.cycle += 1;
        self.stats.cycles += 1;
        Ok(st)
    }
}
