//! System lockstep: the model's whole machine (`model::sim::Machine`: TinyRISC, module,
//! memory) against the all-RTL system (`hdl::system_harness::RtlSystem`: the RTL TinyRISC
//! drives the RTL module), each with its own copy of the memory, compared after every cycle.
//!
//! Per cycle, in this order: the run's errors (both engines must stop in the same cycle with
//! the same error), the TinyRISC (`state::RISC`: pc and registers; `state::STALL`: whether
//! an instruction issued; the stall counters, by cause), the command beat
//! (`state::COMMAND`), everything [`crate::lockstep`] compares on the module, and the
//! memory words either engine wrote; the whole memory when the program halts.
//!
//! An engine that panics or stops with an error the other does not give in a cycle is a
//! finding, reported as a divergence is ([`EngineFailure`]); the same program fault in both
//! (same cycle, pc and message) is bad input.

use crate::catch::catch;
use crate::lockstep::{
    compare_extent, compare_module, replay_waves, table_diff, Block, Chunks, Diff, Divergence,
    EngineFailure, HistoryEntry, LockstepError, Replay, Verdict, WaveOptions, FULL_EVERY,
    POLL_CYCLES,
};
use hdl::system_harness::{RtlSystem, SystemError};
use model::image::MemoryImage;
use model::sim::state::{self, Command};
use model::sim::{Config, Machine, Outcome, RiscCounters, RunReport, SimError};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};

const HISTORY: usize = 16;

/// Prepares the RTL system after reset (e.g. a test arms a fault); re-applied when the run
/// is replayed for waveforms.
pub type SystemSetup = std::sync::Arc<dyn Fn(&mut RtlSystem) + Send + Sync>;

pub struct SystemLockstep {
    cfg: Config,
    model: Machine,
    rtl: RtlSystem,
    history: VecDeque<HistoryEntry>,
    last_cmd: Command,
    /// The image's entry (where a restart puts both TinyRISCs).
    entry: u32,
    /// The last [`SystemLockstep::run_until`] was stopped by its poll hook.
    interrupted: bool,
    /// An engine failed ([`EngineFailure`]): its state is not to be trusted any more.
    failed: bool,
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
        Self::with_setup(image, cfg, None)
    }

    /// [`SystemLockstep::new`], `setup` run on the RTL system after reset (a test arms a
    /// fault).
    pub fn with_setup(
        image: &MemoryImage,
        cfg: &Config,
        setup: Option<&SystemSetup>,
    ) -> Result<SystemLockstep, LockstepError> {
        let input = |e: String| LockstepError::Input(e);
        let rcfg = crate::drive::rtl_config(cfg).map_err(input)?;
        let model = Machine::with_image(cfg, image).map_err(|e| input(e.to_string()))?;
        let mut rtl = RtlSystem::new(rcfg, image, cfg.mem_words).map_err(input)?;
        if let Some(f) = setup {
            f(&mut rtl);
        }
        Ok(SystemLockstep {
            cfg: *cfg,
            model,
            rtl,
            history: VecDeque::with_capacity(HISTORY + 1),
            last_cmd: Command::default(),
            entry: image.entry,
            interrupted: false,
            failed: false,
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

    /// One cycle on both engines, compared when `compare`. Does nothing once the program
    /// has halted. A run error both engines give alike is `Err(Input)` (the model's message);
    /// an engine's panic or lone error is a [`Block::Engine`] divergence (with or without
    /// `compare`), after which the engines are not to be stepped again.
    pub fn step(&mut self, compare: bool) -> Result<Option<Divergence>, LockstepError> {
        if self.model.halted() {
            return Ok(None);
        }
        let (cycle, pc) = (self.model.cycle(), self.model.risc().pc);
        let dma_before = (self.model.module().dma(), self.rtl.design().rm.dma_state());
        let pre_zclr = self.model.module().status().zclr_busy;
        let me = catch(|| self.model.step());
        let re = catch(|| self.rtl.step());
        if let Some(f) = Self::engine_failure(me, re)? {
            return Ok(Some(self.failure(cycle, pc, f)));
        }
        let cmd = self.model.last_command();
        self.history.push_back(HistoryEntry { cycle, pc, cmd });
        if self.history.len() > HISTORY {
            self.history.pop_front();
        }
        let mut diff = None;
        if compare {
            let full = cycle % FULL_EVERY == FULL_EVERY - 1 || self.model.halted();
            let dma_active = dma_before.0.busy || dma_before.1.busy;
            let (cm, fb, zfull) = compare_extent(full, dma_active, pre_zclr, &self.last_cmd, &cmd);
            diff = self.compare(cm, fb, zfull);
        }
        self.last_cmd = cmd;
        Ok(diff.map(|d| Divergence::found(d, cycle, pc, &self.history)))
    }

    /// The cycle's outcome on both engines: `Ok(None)` if both finished it, the program's
    /// fault both gave alike as `Err(Input)`, else the engine that panicked or failed alone.
    fn engine_failure(
        me: Result<Result<bool, SimError>, String>,
        re: Result<Result<bool, SystemError>, String>,
    ) -> Result<Option<EngineFailure>, LockstepError> {
        let fail = |engine, panicked, message| {
            Ok(Some(EngineFailure {
                engine,
                panicked,
                message,
            }))
        };
        match (me, re) {
            (Err(p), _) => fail("model", true, p),
            (_, Err(p)) => fail("RTL", true, p),
            (Ok(Ok(_)), Ok(Ok(_))) => Ok(None),
            (Ok(Err(a)), Ok(Err(SystemError::Sim(b)))) if a == b => {
                Err(LockstepError::Input(a.to_string()))
            }
            (Ok(m), Ok(Err(e))) => {
                let model = m
                    .err()
                    .map_or("ran the cycle".into(), |e| format!("gave: {e}"));
                fail("RTL", false, format!("{e} (the model {model})"))
            }
            (Ok(Err(e)), Ok(Ok(_))) => fail("model", false, format!("{e} (the RTL ran the cycle)")),
        }
    }

    /// The report of an engine's failure in `cycle`.
    fn failure(&mut self, cycle: u64, pc: u32, e: EngineFailure) -> Divergence {
        self.failed = true;
        Divergence {
            cycle,
            pc,
            block: Block::Engine,
            cell: None,
            signal: e.engine.to_string(),
            model: 0,
            rtl: 0,
            history: self.history.iter().copied().collect(),
            waves: vec![],
            failure: Some(e),
        }
    }

    /// Stream VCDs of both engines (§6 names, TinyRISC included) from the current cycle on.
    pub fn trace_to(&mut self, model_vcd: &Path, rtl_vcd: &Path) -> Result<(), LockstepError> {
        self.model
            .open_vcd(model_vcd)
            .map_err(|e| LockstepError::Vcd(e.to_string()))?;
        self.rtl.trace_to(rtl_vcd)?;
        Ok(())
    }

    /// Final samples and flush of the VCDs (after an engine's failure: as far as they go).
    pub fn finish(&mut self) -> Result<(), LockstepError> {
        let (model, rtl) = (&mut self.model, &mut self.rtl);
        let mut close = || -> Result<(), LockstepError> {
            model
                .finish_vcd()
                .map_err(|e| LockstepError::Vcd(e.to_string()))?;
            rtl.finish()?;
            Ok(())
        };
        if self.failed {
            let _ = catch(close);
            return Ok(());
        }
        close()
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
        self.run_until(max_cycles, &mut |_| true)
    }

    /// [`SystemLockstep::run`] calling `keep_going(cycles run)` every [`POLL_CYCLES`]
    /// cycles; when it returns false the run stops at that cycle boundary and the report
    /// says [`Outcome::Interrupted`].
    pub fn run_until(
        &mut self,
        max_cycles: u64,
        keep_going: &mut dyn FnMut(u64) -> bool,
    ) -> Result<Verdict, LockstepError> {
        self.interrupted = false;
        while !self.model.halted() && self.model.cycle() < max_cycles {
            if let Some(d) = self.step(true)? {
                return Ok(Verdict::Diverged(Box::new(d)));
            }
            let cycle = self.model.cycle();
            if cycle.is_multiple_of(POLL_CYCLES) && !keep_going(cycle) {
                self.interrupted = true;
                break;
            }
        }
        Ok(Verdict::Agree(self.report(max_cycles)))
    }

    /// The model's report of the run so far (interrupted if the poll hook stopped it).
    pub fn report(&self, max_cycles: u64) -> RunReport {
        let mut r = self.model.report(max_cycles);
        if self.interrupted && !self.model.halted() {
            r.outcome = Outcome::Interrupted;
        }
        r
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }
}

impl Replay for SystemLockstep {
    fn cycle(&self) -> u64 {
        SystemLockstep::cycle(self)
    }
    fn halted(&self) -> bool {
        SystemLockstep::halted(self)
    }
    fn restart_chunk(&mut self) -> Result<(), LockstepError> {
        self.restart(self.entry).map(|_| ())
    }
    fn load_chunk(&mut self, chunks: &Chunks, i: usize) -> bool {
        let words = chunks.data.get(i).map(|d| &d[..]).unwrap_or(&[]);
        self.load(chunks.base, words)
    }
    fn trace_to(&mut self, model_vcd: &Path, rtl_vcd: &Path) -> Result<(), LockstepError> {
        SystemLockstep::trace_to(self, model_vcd, rtl_vcd)
    }
    fn replay_step(&mut self) -> Result<bool, LockstepError> {
        Ok(self.step(false)?.is_some())
    }
    fn finish(&mut self) -> Result<(), LockstepError> {
        SystemLockstep::finish(self)
    }
}

/// Replays `image` in system lockstep over `chunks` and writes VCDs of both engines around
/// the divergence in `cycle` ([`replay_waves`]). Returns the paths.
pub fn write_system_divergence_waves(
    image: &MemoryImage,
    cfg: &Config,
    setup: Option<&SystemSetup>,
    chunks: &Chunks,
    cycle: u64,
    opts: &WaveOptions,
) -> Result<Vec<PathBuf>, LockstepError> {
    let mut ls = SystemLockstep::with_setup(image, cfg, setup)?;
    replay_waves(&mut ls, chunks, cycle, opts)
}

/// Run `image` on both systems in lockstep for at most `cfg.max_cycles` cycles.
pub fn run_system_lockstep(image: &MemoryImage, cfg: &Config) -> Result<Verdict, LockstepError> {
    run_system_lockstep_until(image, cfg, None, &mut |_| true)
}

/// [`run_system_lockstep`] with the poll hook of [`SystemLockstep::run_until`] (`morpho run
/// --engine lockstep`: progress and Ctrl-C); on a divergence, writes waves (when `waves` is
/// given) and attaches their paths to it.
pub fn run_system_lockstep_until(
    image: &MemoryImage,
    cfg: &Config,
    waves: Option<&WaveOptions>,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<Verdict, LockstepError> {
    let mut ls = SystemLockstep::new(image, cfg)?;
    let v = ls.run_until(cfg.max_cycles, keep_going);
    ls.finish()?;
    match v? {
        Verdict::Diverged(mut d) => {
            if let Some(o) = waves {
                let chunks = Chunks::default();
                d.waves = write_system_divergence_waves(image, cfg, None, &chunks, d.cycle, o)?;
            }
            Ok(Verdict::Diverged(d))
        }
        a => Ok(a),
    }
}
