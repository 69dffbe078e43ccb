//! System lockstep: the model's whole machine (`model::sim::Machine`: TinyRISC, module,
//! memory) against the all-RTL system (`hdl::system_harness::RtlSystem`: the RTL TinyRISC
//! drives the RTL module), each with its own copy of the memory, compared after every cycle.
//!
//! Per cycle, in this order: the run's errors (both engines must stop in the same cycle with
//! the same error), the TinyRISC (`state::RISC`: pc and registers; `state::STALL`: whether
//! an instruction issued; the stall counters, by cause), the command beat
//! (`state::COMMAND`), everything [`crate::lockstep`] compares on the module, and the
//! memory words either engine wrote; the whole memory when the program halts.

use crate::lockstep::Verdict;
use crate::lockstep::{
    compare_extent, compare_module, table_diff, Block, Divergence, HistoryEntry,
};
use crate::lockstep::{Diff, LockstepError, FULL_EVERY};
use hdl::system_harness::{RtlSystem, SystemError};
use model::image::MemoryImage;
use model::sim::state::{self, Command};
use model::sim::{Config, Machine, RiscCounters};
use std::collections::VecDeque;

const HISTORY: usize = 16;

pub struct SystemLockstep {
    cfg: Config,
    model: Machine,
    rtl: RtlSystem,
    history: VecDeque<HistoryEntry>,
    last_cmd: Command,
}

/// The first differing stall counter, named as in `StallCounters` (`stalls.load_use`).
fn counter_diff(m: &RiscCounters, r: &RiscCounters) -> Option<(String, u64, u64)> {
    let (a, b) = (&m.stalls, &r.stalls);
    [
        ("instructions", m.instructions, r.instructions),
        (
            "morpho_instructions",
            m.morpho_instructions,
            r.morpho_instructions,
        ),
        ("taken_branches", m.taken_branches, r.taken_branches),
        ("loads", m.loads, r.loads),
        ("stores", m.stores, r.stores),
        ("stalls.branch", a.branch, b.branch),
        ("stalls.load_use", a.load_use, b.load_use),
        ("stalls.two_cycle", a.two_cycle, b.two_cycle),
        ("stalls.dma_busy", a.dma_busy, b.dma_busy),
        ("stalls.fb_interlock", a.fb_interlock, b.fb_interlock),
        ("stalls.array_drain", a.array_drain, b.array_drain),
        ("stalls.zclr", a.zclr, b.zclr),
        ("stalls.halt_drain", a.halt_drain, b.halt_drain),
    ]
    .into_iter()
    .find(|(_, x, y)| x != y)
    .map(|(n, x, y)| (n.to_string(), x, y))
}

impl SystemLockstep {
    /// Both engines in reset with `image` loaded.
    pub fn new(image: &MemoryImage, cfg: &Config) -> Result<SystemLockstep, LockstepError> {
        let input = |e: String| LockstepError::Input(e);
        let rcfg = crate::drive::rtl_config(cfg).map_err(input)?;
        let model = Machine::with_image(cfg, image).map_err(|e| input(e.to_string()))?;
        let rtl = RtlSystem::new(rcfg, image, cfg.mem_words).map_err(input)?;
        Ok(SystemLockstep {
            cfg: *cfg,
            model,
            rtl,
            history: VecDeque::with_capacity(HISTORY + 1),
            last_cmd: Command::default(),
        })
    }

    pub fn cycle(&self) -> u64 {
        self.model.cycle()
    }
    pub fn halted(&self) -> bool {
        self.model.halted()
    }
    pub fn model(&self) -> &Machine {
        &self.model
    }
    pub fn rtl(&self) -> &RtlSystem {
        &self.rtl
    }

    /// Restarts both TinyRISCs at the image's entry (the next kernel chunk); the modules,
    /// memories and cycle count carry on. Returns the model's old counters.
    pub fn restart(&mut self, entry: u32) -> Result<RiscCounters, LockstepError> {
        let old = *self.model.risc().stats();
        self.model.risc_mut().reset(entry);
        self.rtl.restart(entry)?;
        Ok(old)
    }

    /// Writes `words` at `base` into both memories; false if they do not fit.
    pub fn load(&mut self, base: u32, words: &[u32]) -> bool {
        let mut ok = true;
        for (k, w) in (0u32..).zip(words) {
            ok &= self.model.memory_mut().set(base.wrapping_add(k), *w);
            ok &= self.rtl.memory_mut().set(base.wrapping_add(k), *w);
        }
        ok
    }

    /// One cycle on both engines, compared. Does nothing once the program has halted.
    /// A run error both engines give alike is `Err(Input)` (the model's message).
    pub fn step(&mut self) -> Result<Option<Divergence>, LockstepError> {
        if self.model.halted() {
            return Ok(None);
        }
        let (cycle, pc) = (self.model.cycle(), self.model.risc().pc);
        let dma_before = (self.model.module().dma(), self.rtl.design().rm.dma_state());
        let pre_zclr = self.model.module().status().zclr_busy;
        let (me, re) = (self.model.step(), self.rtl.step());
        let diff = match (me, re) {
            (Ok(_), Ok(_)) => None,
            (Err(a), Err(SystemError::Sim(b))) if a == b => {
                return Err(LockstepError::Input(a.to_string()))
            }
            (_, Err(SystemError::Rtl(e))) => return Err(e.into()),
            (a, b) => Some((
                Block::Risc,
                None,
                format!(
                    "error (model: {}, RTL: {})",
                    a.err().map_or("none".into(), |e| e.to_string()),
                    b.err().map_or("none".into(), |e| e.to_string())
                ),
                0,
                0,
            )),
        };
        let cmd = self.model.last_command();
        self.history.push_back(HistoryEntry { cycle, pc, cmd });
        if self.history.len() > HISTORY {
            self.history.pop_front();
        }
        let full = cycle % FULL_EVERY == FULL_EVERY - 1 || self.model.halted();
        let dma_active = dma_before.0.busy || dma_before.1.busy;
        let (cm, fb, zfull) = compare_extent(full, dma_active, pre_zclr, &self.last_cmd, &cmd);
        let diff = diff.or_else(|| self.compare(cm, fb, zfull));
        self.last_cmd = cmd;
        Ok(diff.map(|d| Divergence::found(d, cycle, pc, &self.history)))
    }

    fn compare(&self, cm: bool, fb: bool, zfull: bool) -> Option<Diff> {
        let (m, r) = (&self.model, &self.rtl);
        let risc = r.risc_state();
        if let Some((n, a, b)) = state::first_diff(state::RISC, m.risc(), &risc) {
            return Some((Block::Risc, None, n.into(), a, b));
        }
        let (ms, rs) = (m.last_stall(), !r.last().issued);
        if let Some((n, a, b)) = state::first_diff(state::STALL, &ms, &rs) {
            return Some((Block::Risc, None, n.into(), a, b));
        }
        if let Some((n, a, b)) = counter_diff(m.risc().stats(), r.stats()) {
            return Some((Block::Risc, None, n, a, b));
        }
        if m.halted() != r.halted() {
            let (a, b) = (m.halted() as u64, r.halted() as u64);
            return Some((Block::Risc, None, "halted".into(), a, b));
        }
        let (mc, rc) = (m.last_command(), r.last().cmd);
        if mc != rc {
            return Some(table_diff(Block::Cmd, None, state::COMMAND, &mc, &rc));
        }
        let ms = m.module().last_status();
        let rtl = (&r.design().rm, r.zcycle());
        if let Some(d) = compare_module(m.module(), rtl, (&ms, &r.last().status), cm, fb, zfull) {
            return Some(d);
        }
        self.compare_memory()
    }

    /// The words written this cycle (the RTL's sw and DMA write; a write the model made
    /// elsewhere shows as a TinyRISC or status difference first), all of them after halt.
    fn compare_memory(&self) -> Option<Diff> {
        let (mm, rm) = (self.model.memory(), self.rtl.memory());
        let last = self.rtl.last();
        let dma = (last.status.mem_we).then_some(last.status.mem_addr);
        let written = last.store.map(|s| s.0).into_iter().chain(dma);
        let all = 0..if self.model.halted() {
            mm.len() as u32
        } else {
            0
        };
        for a in written.chain(all) {
            let (x, y) = (mm.get(a), rm.get(a));
            if x != y {
                let v = |w: Option<u32>| w.unwrap_or(0) as u64;
                return Some((Block::Mem, None, format!("mem[{a:#x}]"), v(x), v(y)));
            }
        }
        None
    }

    /// Run until halt, `max_cycles` or the first divergence.
    pub fn run(&mut self, max_cycles: u64) -> Result<Verdict, LockstepError> {
        while !self.model.halted() && self.model.cycle() < max_cycles {
            if let Some(d) = self.step()? {
                return Ok(Verdict::Diverged(Box::new(d)));
            }
        }
        Ok(Verdict::Agree(self.model.report(max_cycles)))
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }
}

/// Run `image` on both systems in lockstep for at most `cfg.max_cycles` cycles.
pub fn run_system_lockstep(image: &MemoryImage, cfg: &Config) -> Result<Verdict, LockstepError> {
    SystemLockstep::new(image, cfg)?.run(cfg.max_cycles)
}
