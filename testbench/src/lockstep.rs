//! Lockstep: the model's TinyRISC drives the model's `Module` and the RTL's
//! `ReconfigurableModule` with the same command beats, and all architectural state
//! (docs/architecture.md §5) is compared after every cycle.
//!
//! Both engines see the external memory as it was at the start of the cycle: the RTL's port
//! is served first from the shared memory without applying its write (the write is only
//! recorded), then the model runs on the memory and applies its own; the two accesses are
//! compared through the status outputs (`mem_addr`, `mem_we`, `mem_wdata`).
//!
//! Per cycle: the status outputs of the cycle, the start-of-next-cycle status, every cell's
//! `CellState`, the DMA state, the Z-buffer requests and committed writes, and the Z-buffer
//! entries either engine wrote. CM and FB are compared in full in cycles that can write
//! them (DMA busy, wfb/wfbi commit, zclr), and everything in full every [`FULL_EVERY`]
//! cycles and at the end. Each state is compared whole; the first difference, a
//! [`Divergence`], is named by the state's table in `model::sim::state`. An engine that
//! panics or fails with a run-time error in a cycle is a finding too, reported the same way
//! ([`EngineFailure`]).

use crate::catch::catch;
use crate::drive::{self, Driven, Driver, Fault, Port};
use hdl::harness::{RtlError, RtlModule};
use hdl::reconfigurable_module::ReconfigurableModule;
use model::image::MemoryImage;
use model::isa::{Instr, Mop};
use model::sim::state::{self, Command, Signal, Status, ZCycle};
use model::sim::wave::Wave;
use model::sim::{Config, Memory, Module, ModuleError, RiscError, RunReport, TinyRisc};
use std::collections::VecDeque;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Full comparison of CM, FB and Z-buffer at least this often (cycles).
pub const FULL_EVERY: u64 = 64;
/// Cycles between two polls of [`Lockstep::run_until`] (as the RTL engine's, under a second
/// of lockstep), so progress moves and Ctrl-C answers promptly.
pub const POLL_CYCLES: u64 = crate::render_rtl::RTL_POLL_CYCLES;
/// Commands kept for the divergence report.
const HISTORY: usize = 16;

/// Prepares the RTL after reset (e.g. a test arms a fault); re-applied when the run is
/// replayed for waveforms.
pub type RtlSetup = Arc<dyn Fn(&mut RtlModule) + Send + Sync>;

/// The block a divergence is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    /// Module outputs (§4.1), including the DMA memory port.
    Status,
    Cell,
    Dma,
    /// Z-buffer requests latched for commit and writes committed (`morpho.zbuf`).
    Zbuf,
    /// Context memory contents.
    Cm,
    /// Frame-buffer contents.
    Fb,
    /// Z-buffer contents.
    Zmem,
    /// No state compared: an engine panicked or failed ([`Divergence::failure`]).
    Engine,
    /// The TinyRISC (system lockstep): pc, registers, issue, stall counters, run errors.
    Risc,
    /// The command bus (system lockstep).
    Cmd,
    /// External memory (system lockstep).
    Mem,
}

impl fmt::Display for Block {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Block::Status => "status",
            Block::Cell => "cell",
            Block::Dma => "dma",
            Block::Zbuf => "zbuf",
            Block::Cm => "cm",
            Block::Fb => "fb",
            Block::Zmem => "zbuf-contents",
            Block::Engine => "engine",
            Block::Risc => "risc",
            Block::Cmd => "cmd",
            Block::Mem => "memory",
        })
    }
}

/// One cycle of the command history.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HistoryEntry {
    pub cycle: u64,
    /// TinyRISC pc at the start of the cycle.
    pub pc: u32,
    pub cmd: Command,
}

/// The first difference between the engines.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Divergence {
    /// The cycle during which the engines diverged: its outputs, or the state at its end
    /// (= the start of cycle + 1), differ.
    pub cycle: u64,
    /// TinyRISC pc at the start of that cycle.
    pub pc: u32,
    pub block: Block,
    /// (row, col) for [`Block::Cell`].
    pub cell: Option<(u8, u8)>,
    /// The docs/architecture.md §6 name (`r3`, `out`, `remaining`, `w0_addr`, ...), or the
    /// memory entry (`cm[block][set][ctx]`, `fb[set][bank][entry]`, `depth[addr]`).
    pub signal: String,
    pub model: u64,
    pub rtl: u64,
    /// The last commands up to and including the diverging cycle.
    pub history: Vec<HistoryEntry>,
    /// VCDs written for the divergence (model, RTL), if any.
    pub waves: Vec<PathBuf>,
    /// For [`Block::Engine`]: the engine that panicked or failed in the cycle.
    pub failure: Option<EngineFailure>,
}

/// An engine that panicked or returned a run-time error in a cycle instead of finishing it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EngineFailure {
    /// `model`, `RTL`, or `TinyRISC` (the model's, which drives both).
    pub engine: &'static str,
    pub panicked: bool,
    /// The panic's message and location, or the error.
    pub message: String,
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(e) = &self.failure {
            let how = if e.panicked {
                "panicked"
            } else {
                "stopped with an error"
            };
            writeln!(
                f,
                "lockstep: the {} {how} in cycle {} (pc {:#x}): {}",
                e.engine, self.cycle, self.pc, e.message
            )?;
        } else {
            write!(
                f,
                "lockstep divergence in cycle {} (pc {:#x}): {}",
                self.cycle, self.pc, self.block
            )?;
            if let Some((r, c)) = self.cell {
                write!(f, " rc_{r}_{c}")?;
            }
            writeln!(
                f,
                " signal {}: model {:#x}, RTL {:#x}",
                self.signal, self.model, self.rtl
            )?;
        }
        writeln!(f, "recent commands:")?;
        for h in &self.history {
            let text = if h.cmd.valid {
                Instr::decode(h.cmd.instr)
                    .map(|i| i.to_string())
                    .unwrap_or_else(|e| format!("{:#010x} ({e})", h.cmd.instr))
            } else {
                "-".to_string()
            };
            writeln!(
                f,
                "  cycle {:>6} pc {:#06x}  {text}{}",
                h.cycle,
                h.pc,
                if h.cmd.valid && (h.cmd.rs | h.cmd.rt) != 0 {
                    format!("  (rs {:#x}, rt {:#x})", h.cmd.rs, h.cmd.rt)
                } else {
                    String::new()
                }
            )?;
        }
        for w in &self.waves {
            writeln!(f, "wave: {}", w.display())?;
        }
        Ok(())
    }
}

/// What stops a lockstep run other than a divergence: bad input or a simulator failure.
#[derive(Debug, thiserror::Error)]
pub enum LockstepError {
    /// The program is invalid for the model (memory out of range, invalid word, ...).
    #[error("{0}")]
    Input(String),
    #[error("RTL: {0}")]
    Rtl(#[from] RtlError),
    #[error("VCD: {0}")]
    Vcd(String),
}

/// Result of a run.
#[derive(Clone, Debug)]
pub enum Verdict {
    /// No divergence; the report is the model's (as `morpho run --engine model`).
    Agree(RunReport),
    Diverged(Box<Divergence>),
}

/// Both engines on one command beat: the RTL first, its read served from the
/// start-of-cycle memory and its write compared, not made; then the model on the memory.
struct Both<'a> {
    model: &'a mut Module,
    rtl: &'a mut RtlModule,
    /// The RTL's outputs in the cycle.
    rtl_status: Status,
    /// The cycle's command (for the report of a failure).
    cmd: Option<Command>,
}

enum BothError {
    /// An engine panicked or failed: a finding.
    Failed(EngineFailure),
    /// The RTL's VCD could not be written.
    Vcd(RtlError),
}

fn failed(engine: &'static str, panicked: bool, message: String) -> BothError {
    BothError::Failed(EngineFailure {
        engine,
        panicked,
        message,
    })
}

impl Driven for Both<'_> {
    type Error = BothError;
    fn pre_status(&self) -> Status {
        self.model.status()
    }
    fn drive(&mut self, cmd: &Command, port: &mut Port) -> Result<Status, BothError> {
        self.cmd = Some(*cmd);
        let (mem, rtl) = (port.memory(), &mut *self.rtl);
        let r = catch(|| {
            rtl.cycle(cmd, &mut |addr, we, _| {
                if we {
                    0
                } else {
                    mem.get(addr).unwrap_or(0)
                }
            })
        });
        self.rtl_status = match r {
            Ok(Ok(s)) => s,
            Ok(Err(e @ RtlError::Vcd(_))) => return Err(BothError::Vcd(e)),
            Ok(Err(e)) => return Err(failed("RTL", false, e.to_string())),
            Err(p) => return Err(failed("RTL", true, p)),
        };
        let model = &mut *self.model;
        match catch(|| model.cycle(cmd, port)) {
            Ok(Ok(s)) => Ok(s),
            Ok(Err(e)) => Err(failed("model", false, module_error(e))),
            Err(p) => Err(failed("model", true, p)),
        }
    }
}

/// The two engines and the shared memory.
pub struct Lockstep {
    cfg: Config,
    /// The TinyRISC, the shared memory and the cycle count.
    drv: Driver,
    model: Module,
    rtl: RtlModule,
    history: VecDeque<HistoryEntry>,
    /// Last cycle's command (a wfb/wfbi commits in its second cycle).
    last_cmd: Command,
    wave: Option<Wave>,
    same_pixel: u64,
    /// The last [`Lockstep::run_until`] was stopped by its poll hook.
    interrupted: bool,
    /// An engine failed ([`EngineFailure`]): its state is not to be trusted any more.
    failed: bool,
}

pub(crate) fn mop(cmd: &Command) -> Option<Mop> {
    if cmd.valid && cmd.instr >> 31 == 1 {
        Mop::from_code(model::isa::risc::MOP.get(cmd.instr))
    } else {
        None
    }
}

/// Which memories a cycle compares in full, as (CM, FB, Z-buffer): the CM while a DMA was
/// busy, the FB then and around a wfb/wfbi (`last` or `cmd`), the Z-buffer around a zclr;
/// all of them when `full`.
pub(crate) fn compare_extent(
    full: bool,
    dma_active: bool,
    zclr_busy: bool,
    last: &Command,
    cmd: &Command,
) -> (bool, bool, bool) {
    let wfb = |c: &Command| matches!(mop(c), Some(Mop::Wfb | Mop::Wfbi));
    let cm = full || dma_active;
    let fb = cm || wfb(last) || wfb(cmd);
    let zfull = full || zclr_busy || matches!(mop(cmd), Some(Mop::Zclr));
    (cm, fb, zfull)
}

impl Divergence {
    /// The divergence of `diff` in `cycle`, with the recent commands.
    pub(crate) fn found(diff: Diff, cycle: u64, pc: u32, history: &VecDeque<HistoryEntry>) -> Self {
        let (block, cell, signal, model, rtl) = diff;
        Divergence {
            cycle,
            pc,
            block,
            cell,
            signal,
            model,
            rtl,
            history: history.iter().copied().collect(),
            waves: vec![],
            failure: None,
        }
    }
}

impl Lockstep {
    /// Both engines in reset with `image` loaded; `setup` runs on the RTL after reset.
    pub fn new(
        image: &MemoryImage,
        cfg: &Config,
        setup: Option<&RtlSetup>,
    ) -> Result<Lockstep, LockstepError> {
        cfg.validate()
            .map_err(|e| LockstepError::Input(e.to_string()))?;
        let mut rtl = RtlModule::new(drive::rtl_config(cfg).map_err(LockstepError::Input)?)?;
        if let Some(s) = setup {
            s(&mut rtl);
        }
        let drv = Driver::new(image, cfg.mem_words).map_err(LockstepError::Input)?;
        Ok(Lockstep {
            cfg: *cfg,
            drv,
            model: Module::new(&cfg.module()),
            rtl,
            history: VecDeque::with_capacity(HISTORY + 1),
            last_cmd: Command::default(),
            wave: None,
            same_pixel: 0,
            interrupted: false,
            failed: false,
        })
    }

    pub fn cycle(&self) -> u64 {
        self.drv.cycle()
    }
    pub fn config(&self) -> &Config {
        &self.cfg
    }
    /// Cycles in which both Z ports held a request for the same pixel (§4.7: port 1 is
    /// tested against port 0's result), a case the generators aim for.
    pub fn same_pixel_pairs(&self) -> u64 {
        self.same_pixel
    }
    pub fn halted(&self) -> bool {
        self.drv.risc.halted()
    }
    pub fn model(&self) -> &Module {
        &self.model
    }
    pub fn rtl(&self) -> &RtlModule {
        &self.rtl
    }
    pub fn risc(&self) -> &TinyRisc {
        &self.drv.risc
    }
    pub fn memory(&self) -> &Memory {
        &self.drv.mem
    }
    /// The shared memory, e.g. to write a kernel chunk's data before a [`Lockstep::restart`].
    pub fn memory_mut(&mut self) -> &mut Memory {
        &mut self.drv.mem
    }

    /// Restarts the TinyRISC at the image's entry (the next kernel chunk); both modules, the
    /// memory, the cycle count and the command history carry on. Returns the old TinyRISC
    /// (its counters).
    pub fn restart(&mut self) -> TinyRisc {
        self.drv.restart()
    }

    /// The model's report of the run so far (the format of `morpho run --engine model`).
    pub fn report(&self, max_cycles: u64) -> RunReport {
        self.drv.report(
            self.interrupted,
            max_cycles,
            *self.drv.risc.stats(),
            *self.model.stats(),
        )
    }

    /// Stream VCDs of both engines from the current cycle on.
    pub fn trace_to(&mut self, model_vcd: &Path, rtl_vcd: &Path) -> Result<(), LockstepError> {
        let f = std::fs::File::create(model_vcd)
            .map_err(|e| LockstepError::Vcd(format!("{}: {e}", model_vcd.display())))?;
        let w = Wave::new(Box::new(std::io::BufWriter::new(f)))
            .map_err(|e| LockstepError::Vcd(e.to_string()))?;
        self.wave = Some(w);
        self.rtl.trace_to(rtl_vcd)?;
        Ok(())
    }

    /// Stream the model's VCD (only) from the current cycle on into `w` (`morpho studio`'s
    /// array view keeps it in memory).
    pub fn trace_model_into(&mut self, w: Box<dyn std::io::Write>) -> Result<(), LockstepError> {
        self.wave = Some(Wave::new(w).map_err(|e| LockstepError::Vcd(e.to_string()))?);
        Ok(())
    }

    /// The command of the last cycle run (none before the first).
    pub fn last_command(&self) -> Command {
        self.last_cmd
    }

    /// Final samples and flush of the VCDs (after an engine's failure: as far as they go).
    pub fn finish(&mut self) -> Result<(), LockstepError> {
        if self.failed {
            let _ = catch(|| self.close_waves());
            return Ok(());
        }
        self.close_waves()
    }

    fn close_waves(&mut self) -> Result<(), LockstepError> {
        if let Some(mut w) = self.wave.take() {
            w.finish(self.drv.cycle(), &self.drv.risc, &self.model)
                .map_err(|e| LockstepError::Vcd(e.to_string()))?;
        }
        self.rtl.finish()?;
        Ok(())
    }

    fn input_error(&self, what: String) -> LockstepError {
        LockstepError::Input(format!(
            "cycle {}, pc {:#x}: {what}",
            self.drv.cycle(),
            self.drv.risc.pc
        ))
    }

    /// Run one cycle on both engines. With `compare`, returns the first difference; an
    /// engine's panic or run-time error is returned as a [`Block::Engine`] divergence (with
    /// or without `compare`), after which the engines are not to be stepped again.
    /// Does nothing once the program has halted.
    pub fn step(&mut self, compare: bool) -> Result<Option<Divergence>, LockstepError> {
        if self.drv.risc.halted() {
            return Ok(None);
        }
        let (cycle, pc) = (self.drv.cycle(), self.drv.risc.pc);
        if let Some(w) = self.wave.as_mut() {
            w.sample_state(cycle, &self.drv.risc, &self.model)
                .map_err(|e| LockstepError::Vcd(e.to_string()))?;
        }
        let dma_before = (self.model.dma(), self.rtl.dma());
        let mut both = Both {
            model: &mut self.model,
            rtl: &mut self.rtl,
            rtl_status: Status::default(),
            cmd: None,
        };
        let drv = &mut self.drv;
        let stepped = catch(|| drv.step(&mut both));
        let cmd = both.cmd;
        let beat = match stepped {
            Ok(Ok(b)) => b,
            Ok(Err(f)) => return self.fault(cycle, pc, cmd, f),
            Err(p) => {
                let e = EngineFailure {
                    engine: "TinyRISC",
                    panicked: true,
                    message: p,
                };
                return Ok(Some(self.failure(cycle, pc, cmd, e)));
            }
        };
        let (cmd, pre, mst, rst) = (beat.cmd, beat.pre, beat.status, both.rtl_status);
        self.history.push_back(HistoryEntry { cycle, pc, cmd });
        if self.history.len() > HISTORY {
            self.history.pop_front();
        }
        if let Some(w) = self.wave.as_mut() {
            w.sample_cycle(&cmd, !beat.issued, &mst, &self.model.last_zcycle())
                .map_err(|e| LockstepError::Vcd(e.to_string()))?;
        }

        if let [Some(a), Some(b)] = self.model.last_zcycle().req {
            self.same_pixel += ((a.x, a.y) == (b.x, b.y)) as u64;
        }
        let mut div = None;
        if compare {
            let full = cycle % FULL_EVERY == FULL_EVERY - 1 || self.drv.risc.halted();
            let dma_active = dma_before.0.busy || dma_before.1.busy;
            let (cm, fb, zfull) =
                compare_extent(full, dma_active, pre.zclr_busy, &self.last_cmd, &cmd);
            div = self.compare(&mst, &rst, cm, fb, zfull);
        }
        self.last_cmd = cmd;
        Ok(div.map(|d| Divergence::found(d, cycle, pc, &self.history)))
    }

    /// A cycle that did not complete: an engine's failure is a finding, a TinyRISC fault (the
    /// program's) bad input.
    fn fault(
        &mut self,
        cycle: u64,
        pc: u32,
        cmd: Option<Command>,
        f: Fault<BothError>,
    ) -> Result<Option<Divergence>, LockstepError> {
        match f {
            Fault::Module(BothError::Failed(e)) => Ok(Some(self.failure(cycle, pc, cmd, e))),
            Fault::Module(BothError::Vcd(e)) => Err(e.into()),
            Fault::Risc(e) => Err(self.input_error(risc_error(e))),
            Fault::Memory { addr, write } => Err(self.input_error(format!(
                "{} at address {addr:#x} outside memory",
                if write { "DMA write" } else { "DMA read" }
            ))),
        }
    }

    /// The report of an engine's failure in `cycle` (with its command, if issued).
    fn failure(
        &mut self,
        cycle: u64,
        pc: u32,
        cmd: Option<Command>,
        e: EngineFailure,
    ) -> Divergence {
        self.failed = true;
        let mut history: Vec<HistoryEntry> = self.history.iter().copied().collect();
        if let Some(cmd) = cmd {
            history.push(HistoryEntry { cycle, pc, cmd });
        }
        Divergence {
            cycle,
            pc,
            block: Block::Engine,
            cell: None,
            signal: e.engine.to_string(),
            model: 0,
            rtl: 0,
            history,
            waves: vec![],
            failure: Some(e),
        }
    }

    /// Compare after a cycle ([`compare_module`]).
    fn compare(&self, ms: &Status, rs: &Status, cm: bool, fb: bool, zfull: bool) -> Option<Diff> {
        let rtl = (self.rtl.design(), self.rtl.zcycle());
        compare_module(&self.model, rtl, (ms, rs), cm, fb, zfull)
    }

    /// Run until halt, `max_cycles` or the first divergence.
    pub fn run(&mut self, max_cycles: u64) -> Result<Verdict, LockstepError> {
        self.run_until(max_cycles, &mut |_| true)
    }

    /// [`Lockstep::run`] calling `keep_going(cycles run)` every [`POLL_CYCLES`] cycles; when
    /// it returns false the run stops at that cycle boundary and the report says
    /// [`Outcome::Interrupted`](model::sim::Outcome::Interrupted).
    pub fn run_until(
        &mut self,
        max_cycles: u64,
        keep_going: &mut dyn FnMut(u64) -> bool,
    ) -> Result<Verdict, LockstepError> {
        self.interrupted = false;
        while self.drv.running(max_cycles) {
            if let Some(d) = self.step(true)? {
                return Ok(Verdict::Diverged(Box::new(d)));
            }
            let cycle = self.drv.cycle();
            if cycle.is_multiple_of(POLL_CYCLES) && !keep_going(cycle) {
                self.interrupted = true;
                break;
            }
        }
        Ok(Verdict::Agree(self.report(max_cycles)))
    }
}

/// Compare a model module with an RTL module (and what its Z-buffer did, `rtl.1`) after a
/// cycle whose outputs were `st` (model, RTL): the first difference, in a fixed order
/// (status, cells, DMA, Z, memories). Each state is compared whole; its table names the
/// signal. `cm`, `fb`, `zfull`: compare those memories in full.
pub(crate) fn compare_module(
    model: &Module,
    rtl: (&ReconfigurableModule, ZCycle),
    (ms, rs): (&Status, &Status),
    cm: bool,
    fb: bool,
    zfull: bool,
) -> Option<Diff> {
    let (rm, rz) = rtl;
    let d = |b: Block, s: &str, m: u64, r: u64| Some((b, None, s.to_string(), m, r));
    if ms != rs {
        return Some(table_diff(Block::Status, None, state::STATUS, ms, rs));
    }
    // The registered outputs at the start of the next cycle (the stall rules read them).
    let (mn, rn) = (model.status(), rm.status_outputs());
    if let Some((n, m, r)) = state::first_diff(state::REGISTERED_OUTPUTS, &mn, &rn) {
        return d(Block::Status, n, m, r);
    }
    for i in 0..64 {
        let (m, r) = (model.cell(i), rm.cell_state(i));
        if m != r {
            let at = Some(((i / 8) as u8, (i % 8) as u8));
            return Some(table_diff(Block::Cell, at, state::CELL, &m, &r));
        }
    }
    let (md, rd) = (model.dma(), rm.dma_state());
    if md != rd {
        return Some(table_diff(Block::Dma, None, state::DMA, &md, &rd));
    }
    let mz = model.last_zcycle();
    if mz != rz {
        return Some(table_diff(Block::Zbuf, None, state::ZCYCLE, &mz, &rz));
    }
    let (ms, rs) = (model.z_state(), rm.z_state());
    if ms != rs {
        return Some(table_diff(Block::Zbuf, None, state::ZSTATE, &ms, &rs));
    }
    let z = model.zbuf();
    let zentry = |a: usize| -> Option<Diff> {
        let (rd, rc) = rm.zbuf.peek(a);
        let (md, mc) = (z.depths()[a], z.colours()[a]);
        if md != rd {
            return d(Block::Zmem, &format!("depth[{a}]"), md as u64, rd as u64);
        }
        if mc != rc {
            return d(Block::Zmem, &format!("colour[{a}]"), mc as u64, rc as u64);
        }
        None
    };
    if zfull {
        for a in 0..z.len() {
            if let Some(x) = zentry(a) {
                return Some(x);
            }
        }
    } else {
        for w in mz.writes.iter().chain(&rz.writes).flatten() {
            if (w.addr as usize) < z.len() {
                if let Some(x) = zentry(w.addr as usize) {
                    return Some(x);
                }
            }
        }
    }
    if cm {
        let c = model.cm();
        for block in 0..2 {
            for set in 0..8 {
                for ctx in 0..c.depth() {
                    let (m, r) = (c.word(block, set, ctx), rm.cm.peek(block, set, ctx));
                    if m != r {
                        return d(
                            Block::Cm,
                            &format!("cm[{block}][{set}][{ctx}]"),
                            m as u64,
                            r as u64,
                        );
                    }
                }
            }
        }
    }
    if fb {
        let f = model.fb();
        for set in 0..2 {
            for bank in 0..2 {
                for (e, m) in f.bank(set, bank).iter().enumerate() {
                    let r = rm.fb.peek(set, bank, e);
                    if *m != r {
                        return d(
                            Block::Fb,
                            &format!("fb[{set}][{bank}][{e}]"),
                            *m as u64,
                            r as u64,
                        );
                    }
                }
            }
        }
    }
    None
}

/// A difference: (block, cell, signal, model value, RTL value).
pub(crate) type Diff = (Block, Option<(u8, u8)>, String, u64, u64);

/// The difference between two unequal states, named by the first signal of `table` that
/// differs (`?` if none does: a field without a row).
pub(crate) fn table_diff<S>(
    block: Block,
    cell: Option<(u8, u8)>,
    table: &[Signal<S>],
    m: &S,
    r: &S,
) -> Diff {
    let (name, mv, rv) = state::first_diff(table, m, r).unwrap_or(("?", 0, 0));
    (block, cell, name.to_string(), mv, rv)
}

fn risc_error(e: RiscError) -> String {
    match e {
        RiscError::Fetch { pc } => format!("fetch at address {pc:#x} outside memory"),
        RiscError::Load { pc, addr } => {
            format!("pc {pc:#x}: lw at address {addr:#x} outside memory")
        }
        RiscError::Store { pc, addr } => {
            format!("pc {pc:#x}: sw at address {addr:#x} outside memory")
        }
        RiscError::Decode { pc, word, reason } => {
            format!("pc {pc:#x}: invalid instruction word {word:#010x}: {reason}")
        }
    }
}

fn module_error(e: ModuleError) -> String {
    match e {
        ModuleError::Memory { addr, write, .. } => format!(
            "{} at address {addr:#x} outside memory",
            if write { "DMA write" } else { "DMA read" }
        ),
        ModuleError::InvalidContext {
            row,
            col,
            word,
            reason,
            ..
        } => format!("cell ({row},{col}) executes invalid context word {word:#010x}: {reason}"),
        ModuleError::InvalidCommand { word, .. } => {
            format!("command word {word:#010x} is not a MorphoSys instruction")
        }
    }
}

/// Where to write the waves of a divergence and how wide a window.
#[derive(Clone, Debug)]
pub struct WaveOptions {
    pub dir: PathBuf,
    /// Base file name: `NAME.model.vcd`, `NAME.rtl.vcd`.
    pub name: String,
    /// Cycles before the divergence to include.
    pub window: u64,
}

/// Replay the run deterministically from reset and write VCDs of both engines for cycles
/// `max(0, c − window) ..= c + 1` around the divergence at cycle `c`. Returns the paths.
pub fn write_divergence_waves(
    image: &MemoryImage,
    cfg: &Config,
    setup: Option<&RtlSetup>,
    cycle: u64,
    opts: &WaveOptions,
) -> Result<Vec<PathBuf>, LockstepError> {
    write_chunked_divergence_waves(image, cfg, setup, &Chunks::default(), cycle, opts)
}

/// The data of a chunked run (the render kernel): before run `i`, `data[i]` is written at
/// `base`, and every run after the first restarts the TinyRISC ([`Lockstep::restart`]).
/// No data: one run of the image as loaded.
#[derive(Clone, Debug, Default)]
pub struct Chunks {
    pub base: u32,
    pub data: Vec<Vec<u32>>,
}

impl Chunks {
    /// Writes run `i`'s data into `mem`; false if it does not fit.
    pub fn load(&self, i: usize, mem: &mut Memory) -> bool {
        let words = self.data.get(i).map(|d| &d[..]).unwrap_or(&[]);
        (0u32..)
            .zip(words)
            .all(|(k, w)| mem.set(self.base.wrapping_add(k), *w))
    }
}

/// A lockstep pair that can be replayed from reset for a divergence's VCDs ([`Lockstep`],
/// [`crate::system_lockstep::SystemLockstep`]).
pub trait Replay {
    fn cycle(&self) -> u64;
    fn halted(&self) -> bool;
    /// The next chunk: a fresh TinyRISC at the image's entry.
    fn restart_chunk(&mut self) -> Result<(), LockstepError>;
    /// Writes chunk `i`'s data into the memory (or memories); false if it does not fit.
    fn load_chunk(&mut self, chunks: &Chunks, i: usize) -> bool;
    fn trace_to(&mut self, model_vcd: &Path, rtl_vcd: &Path) -> Result<(), LockstepError>;
    /// One cycle, not compared; true if an engine failed in it (the replay stops there).
    fn replay_step(&mut self) -> Result<bool, LockstepError>;
    fn finish(&mut self) -> Result<(), LockstepError>;
}

impl Replay for Lockstep {
    fn cycle(&self) -> u64 {
        Lockstep::cycle(self)
    }
    fn halted(&self) -> bool {
        Lockstep::halted(self)
    }
    fn restart_chunk(&mut self) -> Result<(), LockstepError> {
        self.restart();
        Ok(())
    }
    fn load_chunk(&mut self, chunks: &Chunks, i: usize) -> bool {
        chunks.load(i, self.memory_mut())
    }
    fn trace_to(&mut self, model_vcd: &Path, rtl_vcd: &Path) -> Result<(), LockstepError> {
        Lockstep::trace_to(self, model_vcd, rtl_vcd)
    }
    fn replay_step(&mut self) -> Result<bool, LockstepError> {
        Ok(self.step(false)?.is_some())
    }
    fn finish(&mut self) -> Result<(), LockstepError> {
        Lockstep::finish(self)
    }
}

/// [`write_divergence_waves`] for a run in `chunks`, replayed chunk by chunk.
pub fn write_chunked_divergence_waves(
    image: &MemoryImage,
    cfg: &Config,
    setup: Option<&RtlSetup>,
    chunks: &Chunks,
    cycle: u64,
    opts: &WaveOptions,
) -> Result<Vec<PathBuf>, LockstepError> {
    let mut ls = Lockstep::new(image, cfg, setup)?;
    replay_waves(&mut ls, chunks, cycle, opts)
}

/// Replays `ls` (fresh from reset) over `chunks` and writes VCDs of both engines for the
/// cycles `max(0, cycle − window) ..= cycle + 1`. Returns the paths.
pub fn replay_waves(
    ls: &mut impl Replay,
    chunks: &Chunks,
    cycle: u64,
    opts: &WaveOptions,
) -> Result<Vec<PathBuf>, LockstepError> {
    std::fs::create_dir_all(&opts.dir)
        .map_err(|e| LockstepError::Vcd(format!("{}: {e}", opts.dir.display())))?;
    let mp = opts.dir.join(format!("{}.model.vcd", opts.name));
    let rp = opts.dir.join(format!("{}.rtl.vcd", opts.name));
    let (start, end) = (cycle.saturating_sub(opts.window), cycle + 2);
    let mut tracing = false;
    'chunks: for i in 0..chunks.data.len().max(1) {
        if i > 0 {
            ls.restart_chunk()?;
        }
        if !ls.load_chunk(chunks, i) {
            return Err(LockstepError::Input(format!(
                "chunk {i} does not fit the memory"
            )));
        }
        while ls.cycle() < end && !ls.halted() {
            if !tracing && ls.cycle() >= start {
                ls.trace_to(&mp, &rp)?;
                tracing = true;
            }
            if ls.replay_step()? {
                // An engine's failure, reproduced: the waves end with it.
                break 'chunks;
            }
        }
        if ls.cycle() >= end {
            break;
        }
    }
    if !tracing {
        ls.trace_to(&mp, &rp)?;
    }
    ls.finish()?;
    Ok(vec![mp, rp])
}

/// Run `image` in lockstep; on a divergence, write waves (when `waves` is given) and attach
/// their paths to the divergence.
pub fn run_lockstep(
    image: &MemoryImage,
    cfg: &Config,
    setup: Option<&RtlSetup>,
    waves: Option<&WaveOptions>,
) -> Result<Verdict, LockstepError> {
    run_lockstep_until(image, cfg, setup, waves, &mut |_| true)
}

/// [`run_lockstep`] with the poll hook of [`Lockstep::run_until`] (`morpho run --engine
/// lockstep`: progress and Ctrl-C).
pub fn run_lockstep_until(
    image: &MemoryImage,
    cfg: &Config,
    setup: Option<&RtlSetup>,
    waves: Option<&WaveOptions>,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<Verdict, LockstepError> {
    let mut ls = Lockstep::new(image, cfg, setup)?;
    let v = ls.run_until(cfg.max_cycles, keep_going)?;
    ls.finish()?;
    match v {
        Verdict::Diverged(mut d) => {
            if let Some(o) = waves {
                d.waves = write_divergence_waves(image, cfg, setup, d.cycle, o)?;
            }
            Ok(Verdict::Diverged(d))
        }
        a => Ok(a),
    }
}
