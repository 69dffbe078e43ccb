//! The cycle-level machine: TinyRISC, RC array, context memory, frame buffer, DMA, Z-buffer.
//!
//! Structure (architecture.md §1): [`TinyRisc`] drives the command bus; [`Module`] (array, CM,
//! FB, DMA, Z-buffer — the RTL's `ReconfigurableModule`) consumes one [`Command`] per cycle
//! with an external-memory port and answers with a [`Status`]. [`Machine`] couples the two
//! with the external [`Memory`], and adds statistics, VCD output and a command trace.
//!
//! Each [`Machine::step`] is one clock cycle `t` (architecture.md §4):
//! 1. the TinyRISC looks at the module's start-of-cycle status and stalls or issues;
//! 2. the module runs the cycle with the command (or an idle beat);
//! 3. the TinyRISC takes `rd_data` and commits a `sw`.

pub mod bench;
pub mod context_memory;
pub mod dma;
#[cfg(feature = "fault-injection")]
pub mod fault;
pub mod frame_buffer;
pub mod memory;
pub mod module;
pub mod rc_array;
pub mod rc_cell;
pub mod state;
pub mod testkit;
pub mod tiny_risc;
pub mod wave;
pub mod zbuffer;

pub use bench::{bench_mac, BenchResult};
pub use context_memory::ContextMemory;
pub use dma::DmaCounters;
pub use frame_buffer::FrameBuffer;
pub use memory::{MemPort, Memory};
pub use module::{Module, ModuleConfig, ModuleError, ModuleStats};
pub use state::{CellState, Command, DmaKind, DmaState, Status, ZCycle, ZRequest, ZState, ZWrite};
pub use tiny_risc::{RiscCounters, RiscError, StallCounters, TinyRisc};
pub use zbuffer::{ZBuffer, ZCounters};

use crate::image::MemoryImage;
use crate::isa::{ContextError, InstrError};
use std::fmt;
use std::io::Write;
use std::path::Path;

/// Machine parameters (architecture.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Config {
    /// Contexts per CM set: 16 or 64.
    pub cm_depth: usize,
    /// Entries per FB bank: 8..=2048, a multiple of 8.
    pub fb_depth: usize,
    pub z_width: u32,
    pub z_height: u32,
    /// The machine's extensions ([`ModuleConfig::arch`]).
    pub arch: crate::arch::Arch,
    /// External memory size in 32-bit words: 1 Ki ..= 256 Mi.
    pub mem_words: usize,
    /// Cycle limit of [`run_image`] (and the CLI's default).
    pub max_cycles: u64,
    /// RTL runs only (the model ignores it): the rust-hdl simulation's exact evaluation
    /// shortcuts, on by default; off to check them (`--no-eval-shortcuts`).
    pub rtl_eval_shortcuts: bool,
    /// Test-only model bugs ([`fault`]), passed to [`ModuleConfig::faults`].
    #[cfg(feature = "fault-injection")]
    pub model_faults: fault::ModelFaults,
}

impl Default for Config {
    fn default() -> Self {
        let m = ModuleConfig::default();
        Config {
            cm_depth: m.cm_depth,
            fb_depth: m.fb_depth,
            z_width: m.z_width,
            z_height: m.z_height,
            arch: m.arch,
            mem_words: 1 << 20,
            max_cycles: 100_000_000,
            rtl_eval_shortcuts: true,
            #[cfg(feature = "fault-injection")]
            model_faults: Default::default(),
        }
    }
}

impl Config {
    pub fn module(&self) -> ModuleConfig {
        ModuleConfig {
            cm_depth: self.cm_depth,
            fb_depth: self.fb_depth,
            z_width: self.z_width,
            z_height: self.z_height,
            arch: self.arch,
            #[cfg(feature = "fault-injection")]
            faults: self.model_faults,
        }
    }

    pub fn validate(&self) -> Result<(), SimError> {
        self.module().validate().map_err(SimError::Config)?;
        if !(1 << 10..=1 << 28).contains(&self.mem_words) {
            return Err(SimError::Config(format!(
                "external memory of {} words is out of range: 1 Ki ..= 256 Mi words \
                 (1024..=268435456)",
                self.mem_words
            )));
        }
        Ok(())
    }
}

/// What stopped a run (besides halting). Every variant carries the cycle and the pc.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SimError {
    #[error("invalid configuration: {0}")]
    Config(String),
    #[error("image segment at {addr:#x} ({len} words) does not fit a memory of {size} words")]
    ImageOutOfRange { addr: u32, len: usize, size: usize },
    /// An access outside external memory: `what` is "fetch", "lw", "sw", "DMA read" or
    /// "DMA write"; for DMA accesses `pc` is that of the DMA instruction.
    #[error(
        "cycle {cycle}, pc {pc:#x}: {what} at address {addr:#x} outside memory ({size} words)"
    )]
    MemoryOutOfRange {
        cycle: u64,
        pc: u32,
        addr: u32,
        what: &'static str,
        size: usize,
    },
    #[error("cycle {cycle}, pc {pc:#x}: invalid instruction word {word:#010x}: {reason}")]
    InvalidInstruction {
        cycle: u64,
        pc: u32,
        word: u32,
        reason: InstrError,
    },
    #[error(
        "cycle {cycle}, pc {pc:#x}: cell ({row},{col}) executes invalid context word {word:#010x}: {reason}"
    )]
    InvalidContext {
        cycle: u64,
        pc: u32,
        row: u8,
        col: u8,
        word: u32,
        reason: ContextError,
    },
    #[error("cycle {cycle}, pc {pc:#x}: command word {word:#010x} is not a MorphoSys instruction")]
    InvalidCommand { cycle: u64, pc: u32, word: u32 },
    #[error("VCD output: {0}")]
    Vcd(String),
}

impl SimError {
    /// The cycle of a run-time error.
    pub fn cycle(&self) -> Option<u64> {
        match self {
            SimError::MemoryOutOfRange { cycle, .. }
            | SimError::InvalidInstruction { cycle, .. }
            | SimError::InvalidContext { cycle, .. }
            | SimError::InvalidCommand { cycle, .. } => Some(*cycle),
            _ => None,
        }
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The program executed `halt`.
    Halted,
    /// The cycle limit was reached before `halt`: the CLI reports it and exits non-zero.
    CycleLimit,
    /// The caller stopped the run at a cycle boundary ([`Machine::run_until`], Ctrl-C in the
    /// CLI) before `halt` or the cycle limit.
    Interrupted,
}

/// All statistics of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    pub risc: RiscCounters,
    pub module: ModuleStats,
}

/// Result of [`Machine::run`]: serialisable (`--json`) and printable (`Display`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RunReport {
    pub outcome: Outcome,
    /// Cycles run (for a halted program: the index of halt's last cycle + 1).
    pub cycles: u64,
    /// The cycle limit of the run.
    pub max_cycles: u64,
    pub pc: u32,
    /// Final TinyRISC registers r0..r15.
    pub regs: [u32; 16],
    pub counters: Counters,
}

impl RunReport {
    pub fn halted(&self) -> bool {
        self.outcome == Outcome::Halted
    }
}

impl fmt::Display for RunReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.counters.risc;
        let m = &self.counters.module;
        let c = &m.cells;
        let s = &r.stalls;
        match self.outcome {
            Outcome::Halted => writeln!(
                f,
                "halted after {} cycles at pc {:#x}",
                self.cycles, self.pc
            )?,
            Outcome::CycleLimit => writeln!(
                f,
                "cycle limit reached: {} cycles without halt, pc {:#x}",
                self.cycles, self.pc
            )?,
            Outcome::Interrupted => writeln!(
                f,
                "interrupted after {} cycles (of at most {}) at pc {:#x}",
                self.cycles, self.max_cycles, self.pc
            )?,
        }
        for row in 0..4 {
            let regs: Vec<String> = (0..4)
                .map(|k| {
                    let i = 4 * row + k;
                    format!("r{i:<2} {:#010x}", self.regs[i])
                })
                .collect();
            writeln!(f, "  {}", regs.join("  "))?;
        }
        let pct = |x: u64, of: u64| {
            if of == 0 {
                0.0
            } else {
                100.0 * x as f64 / of as f64
            }
        };
        writeln!(
            f,
            "TinyRISC: {} instructions ({} MorphoSys), IPC {:.3}, {} stall cycles",
            r.instructions,
            r.morpho_instructions,
            if self.cycles == 0 {
                0.0
            } else {
                r.instructions as f64 / self.cycles as f64
            },
            s.total()
        )?;
        writeln!(
            f,
            "  stalls: branch {}, load-use {}, two-cycle {}, dma {}, fb-interlock {}, drain {}, zclr {}, halt {}",
            s.branch, s.load_use, s.two_cycle, s.dma_busy, s.fb_interlock, s.array_drain, s.zclr, s.halt_drain
        )?;
        let cc = 64 * m.cycles;
        writeln!(
            f,
            "array: {} broadcasts ({} with FB); cell-cycles: executed {} ({:.1}%), predicated-off {}, idle {} ({:.1}%), sleeping {} ({:.1}%); 16-bit overflows {}",
            m.broadcasts,
            m.fb_broadcasts,
            c.executed,
            pct(c.executed, cc),
            c.predicated_off,
            c.idle,
            pct(c.idle, cc),
            c.sleeping,
            pct(c.sleeping, cc),
            c.overflow16
        )?;
        let d = &m.dma;
        writeln!(
            f,
            "DMA: {} transfers, {} busy cycles; words: ldctx {}, ldfb {}, stfb {}",
            d.transfers, d.busy_cycles, d.ldctx_words, d.ldfb_words, d.stfb_words
        )?;
        let z = &m.z;
        write!(
            f,
            "Z-buffer (port 0/1): requests {}/{}, writes {}/{}, rejects {}/{}, clipped {}/{}, conflicts {}/{}; clears {}",
            z.requests[0], z.requests[1], z.writes[0], z.writes[1], z.rejects[0], z.rejects[1],
            z.clipped[0], z.clipped[1], z.conflicts[0], z.conflicts[1], z.clears
        )
    }
}

/// TinyRISC architectural state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RiscState {
    pub pc: u32,
    pub regs: [u32; 16],
    pub halted: bool,
}

/// All architectural state at the start of a cycle (architecture.md §5), plus the last
/// cycle's module outputs. A full copy; see the borrow accessors of [`Machine`] and
/// [`Module`] to avoid copying the memories. [`Machine::snapshot_into`] reuses buffers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Snapshot {
    /// Cycles run: this is the state at the start of cycle `cycle`.
    pub cycle: u64,
    pub risc: Option<RiscState>,
    /// Row-major, index `8·row + col`.
    pub cells: [CellState; 64],
    /// Index `(block·8 + set)·depth + ctx`.
    pub cm: Vec<u32>,
    /// Index `(set·2 + bank)·depth + entry`.
    pub fb: Vec<u16>,
    pub z_depth: Vec<u16>,
    pub z_colour: Vec<u32>,
    /// The Z-buffer's clear registers.
    pub z_state: ZState,
    pub dma: DmaState,
    /// Z requests latched for commit in cycle `cycle`.
    pub z_pending: [Option<ZRequest>; 2],
    /// Status outputs of cycle `cycle − 1`.
    pub status: Status,
    /// Z-buffer activity of cycle `cycle − 1`.
    pub zcycle: ZCycle,
}

impl Default for Snapshot {
    fn default() -> Self {
        Snapshot {
            cycle: 0,
            risc: None,
            cells: [CellState::reset(); 64],
            cm: Vec::new(),
            fb: Vec::new(),
            z_depth: Vec::new(),
            z_colour: Vec::new(),
            z_state: ZState::default(),
            dma: DmaState::default(),
            z_pending: [None; 2],
            status: Status::default(),
            zcycle: ZCycle::default(),
        }
    }
}

/// The whole machine: TinyRISC + module + external memory.
pub struct Machine {
    cfg: Config,
    mem: Memory,
    risc: TinyRisc,
    module: Module,
    entry: u32,
    cycle: u64,
    last_cmd: Command,
    last_stall: bool,
    trace: Option<Vec<Command>>,
    wave: Option<wave::Wave>,
}

impl Machine {
    /// A machine in the reset state with empty memory.
    pub fn new(cfg: &Config) -> Result<Machine, SimError> {
        cfg.validate()?;
        Ok(Machine {
            cfg: *cfg,
            mem: Memory::new(cfg.mem_words),
            risc: TinyRisc::new(0),
            module: Module::new(&cfg.module()),
            entry: 0,
            cycle: 0,
            last_cmd: Command::default(),
            last_stall: false,
            trace: None,
            wave: None,
        })
    }

    /// A reset machine with `image` loaded.
    pub fn with_image(cfg: &Config, image: &MemoryImage) -> Result<Machine, SimError> {
        let mut m = Machine::new(cfg)?;
        // A new machine's memory is already zero: no clearing pass over it.
        m.load_over(image)?;
        Ok(m)
    }

    /// Clear memory, load the image, reset everything, pc = image entry.
    pub fn load(&mut self, image: &MemoryImage) -> Result<(), SimError> {
        self.mem.clear();
        self.load_over(image)
    }

    /// [`Machine::load`] without clearing memory first.
    fn load_over(&mut self, image: &MemoryImage) -> Result<(), SimError> {
        self.mem
            .load(image)
            .map_err(|(addr, len)| SimError::ImageOutOfRange {
                addr,
                len,
                size: self.mem.len(),
            })?;
        self.entry = image.entry;
        self.reset();
        Ok(())
    }

    /// Reset TinyRISC and module (memory is kept); pc = entry point.
    pub fn reset(&mut self) {
        self.risc.reset(self.entry);
        self.module.reset();
        self.cycle = 0;
        self.last_cmd = Command::default();
        self.last_stall = false;
        if let Some(t) = self.trace.as_mut() {
            t.clear();
        }
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }
    /// Cycles run since reset (= index of the next cycle).
    pub fn cycle(&self) -> u64 {
        self.cycle
    }
    pub fn halted(&self) -> bool {
        self.risc.halted()
    }
    pub fn risc(&self) -> &TinyRisc {
        &self.risc
    }
    pub fn risc_mut(&mut self) -> &mut TinyRisc {
        &mut self.risc
    }
    pub fn module(&self) -> &Module {
        &self.module
    }
    pub fn module_mut(&mut self) -> &mut Module {
        &mut self.module
    }
    pub fn memory(&self) -> &Memory {
        &self.mem
    }
    pub fn memory_mut(&mut self) -> &mut Memory {
        &mut self.mem
    }
    /// The command beat of the last cycle run.
    pub fn last_command(&self) -> Command {
        self.last_cmd
    }
    /// Whether the TinyRISC issued nothing in the last cycle.
    pub fn last_stall(&self) -> bool {
        self.last_stall
    }

    /// Record every cycle's command beat (for replay into the RTL or a Verilog testbench).
    pub fn record_commands(&mut self, on: bool) {
        self.trace = on.then(Vec::new);
    }
    /// The recorded commands, one per cycle from cycle 0 (or since recording was enabled).
    pub fn command_trace(&self) -> &[Command] {
        self.trace.as_deref().unwrap_or(&[])
    }
    pub fn take_command_trace(&mut self) -> Vec<Command> {
        self.trace.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Start streaming a VCD (architecture.md §6) to `path`. Call before the first step for
    /// a complete waveform; the file is finished by [`Machine::finish_vcd`] or [`Machine::run`].
    pub fn open_vcd(&mut self, path: &Path) -> Result<(), SimError> {
        let f = std::fs::File::create(path)
            .map_err(|e| SimError::Vcd(format!("{}: {e}", path.display())))?;
        self.open_vcd_writer(Box::new(std::io::BufWriter::new(f)))
    }
    /// As [`Machine::open_vcd`], to any writer.
    pub fn open_vcd_writer(&mut self, w: Box<dyn Write>) -> Result<(), SimError> {
        let wave = wave::Wave::new(w).map_err(|e| SimError::Vcd(e.to_string()))?;
        self.wave = Some(wave);
        Ok(())
    }
    /// Write the final state sample and flush the VCD (idempotent).
    pub fn finish_vcd(&mut self) -> Result<(), SimError> {
        if let Some(mut w) = self.wave.take() {
            w.finish(self.cycle, &self.risc, &self.module)
                .map_err(|e| SimError::Vcd(e.to_string()))?;
        }
        Ok(())
    }

    fn risc_error(&self, e: RiscError) -> SimError {
        let cycle = self.cycle;
        let size = self.mem.len();
        match e {
            RiscError::Fetch { pc } => SimError::MemoryOutOfRange {
                cycle,
                pc,
                addr: pc,
                what: "fetch",
                size,
            },
            RiscError::Load { pc, addr } => SimError::MemoryOutOfRange {
                cycle,
                pc,
                addr,
                what: "lw",
                size,
            },
            RiscError::Store { pc, addr } => SimError::MemoryOutOfRange {
                cycle,
                pc,
                addr,
                what: "sw",
                size,
            },
            RiscError::Decode { pc, word, reason } => SimError::InvalidInstruction {
                cycle,
                pc,
                word,
                reason,
            },
        }
    }

    fn module_error(&self, e: ModuleError) -> SimError {
        let pc = self.risc.pc;
        match e {
            ModuleError::Memory { cycle, addr, write } => SimError::MemoryOutOfRange {
                cycle,
                pc: self.risc.dma_pc(),
                addr,
                what: if write { "DMA write" } else { "DMA read" },
                size: self.mem.len(),
            },
            ModuleError::InvalidContext {
                cycle,
                row,
                col,
                word,
                reason,
            } => SimError::InvalidContext {
                cycle,
                pc,
                row,
                col,
                word,
                reason,
            },
            ModuleError::InvalidCommand { cycle, word } => {
                SimError::InvalidCommand { cycle, pc, word }
            }
        }
    }

    /// Run one clock cycle. Returns `Ok(false)` (doing nothing) once the program has halted.
    pub fn step(&mut self) -> Result<bool, SimError> {
        if self.risc.halted() {
            return Ok(false);
        }
        if let Some(w) = self.wave.as_mut() {
            if let Err(e) = w.sample_state(self.cycle, &self.risc, &self.module) {
                return Err(SimError::Vcd(e.to_string()));
            }
        }
        let pre = self.module.status();
        let issue = match self.risc.begin_cycle(&pre, &self.mem) {
            Ok(i) => i,
            Err(e) => return Err(self.risc_error(e)),
        };
        let st = match self.module.cycle(&issue.cmd, &mut self.mem) {
            Ok(s) => s,
            Err(e) => return Err(self.module_error(e)),
        };
        self.risc.end_cycle(&issue, &st, &mut self.mem);
        self.last_cmd = issue.cmd;
        self.last_stall = !issue.issued;
        if let Some(t) = self.trace.as_mut() {
            t.push(issue.cmd);
        }
        if let Some(w) = self.wave.as_mut() {
            let z = self.module.last_zcycle();
            if let Err(e) = w.sample_cycle(&issue.cmd, !issue.issued, &st, &z) {
                return Err(SimError::Vcd(e.to_string()));
            }
        }
        self.cycle += 1;
        Ok(true)
    }

    /// Run until halt or until `max_cycles` cycles have run in total. A cycle limit is an
    /// [`Outcome`], not an error. The VCD (if open) is finished on every exit path.
    pub fn run(&mut self, max_cycles: u64) -> Result<RunReport, SimError> {
        let r = self.run_inner(max_cycles);
        let fin = self.finish_vcd();
        let rep = r?;
        fin?;
        Ok(rep)
    }

    fn run_inner(&mut self, max_cycles: u64) -> Result<RunReport, SimError> {
        self.advance(max_cycles)?;
        Ok(self.report(max_cycles))
    }

    /// Run until halt or until `max_cycles` cycles have run in total, as [`Machine::step`] would
    /// one by one (idle stretches in one go, see [`Machine::run`]), leaving an open VCD open:
    /// for callers that run a machine in pieces.
    pub fn advance(&mut self, max_cycles: u64) -> Result<(), SimError> {
        while !self.risc.halted() && self.cycle < max_cycles {
            // After a stall, a stretch of cycles in which nothing moves but the DMA and the
            // Z clear may follow: run it in one go (the same state as stepping it).
            if self.last_stall && self.skip_idle(max_cycles - self.cycle)? > 0 {
                continue;
            }
            self.step()?;
        }
        Ok(())
    }

    /// If the TinyRISC is in a lasting stall ([`TinyRisc::lasting_stall`]) and the module is
    /// idle ([`Module::idle`]), run up to `max` of its cycles at once, exactly as [`Machine::step`]
    /// would one by one (not while tracing or writing a VCD, which sample every cycle).
    /// Returns the cycles run.
    fn skip_idle(&mut self, max: u64) -> Result<u64, SimError> {
        if self.trace.is_some() || self.wave.is_some() || !self.module.idle() {
            return Ok(0);
        }
        let pre = self.module.status();
        let dma = self.module.dma();
        let busy = dma.busy.then_some(dma.kind);
        let Some(hold) = self.risc.lasting_stall(&pre, busy, &self.mem) else {
            return Ok(0);
        };
        let (n, res) = self.module.run_idle(max, hold, &mut self.mem);
        // A failed cycle was begun: the TinyRISC stalled in it, as in `step`.
        self.risc.add_stall_cycles(hold, n + res.is_err() as u64);
        self.cycle += n;
        self.last_cmd = Command::default();
        res.map_err(|e| self.module_error(e))?;
        Ok(n)
    }

    /// How often [`Machine::run_until`] calls back: rare enough to cost nothing per cycle,
    /// often enough (well under a millisecond of simulation) for a prompt Ctrl-C.
    pub const POLL_CYCLES: u64 = 4096;

    /// As [`Machine::run`], calling `keep_going(cycles run)` every [`Machine::POLL_CYCLES`]
    /// cycles (progress bars, Ctrl-C). When it returns false the run stops at that cycle
    /// boundary with [`Outcome::Interrupted`]; the VCD is finished either way, so it ends
    /// with the state at the stopping cycle.
    pub fn run_until(
        &mut self,
        max_cycles: u64,
        keep_going: &mut dyn FnMut(u64) -> bool,
    ) -> Result<RunReport, SimError> {
        let r = self.run_until_inner(max_cycles, keep_going);
        let fin = self.finish_vcd();
        let rep = r?;
        fin?;
        Ok(rep)
    }

    fn run_until_inner(
        &mut self,
        max_cycles: u64,
        keep_going: &mut dyn FnMut(u64) -> bool,
    ) -> Result<RunReport, SimError> {
        while !self.risc.halted() && self.cycle < max_cycles {
            let stop = max_cycles.min(self.cycle.saturating_add(Self::POLL_CYCLES));
            self.run_inner(stop)?;
            if !self.risc.halted() && self.cycle < max_cycles && !keep_going(self.cycle) {
                let mut rep = self.report(max_cycles);
                rep.outcome = Outcome::Interrupted;
                return Ok(rep);
            }
        }
        Ok(self.report(max_cycles))
    }

    /// The report of the run so far.
    pub fn report(&self, max_cycles: u64) -> RunReport {
        RunReport {
            outcome: if self.risc.halted() {
                Outcome::Halted
            } else {
                Outcome::CycleLimit
            },
            cycles: self.cycle,
            max_cycles,
            pc: self.risc.pc,
            regs: *self.risc.regs(),
            counters: self.counters(),
        }
    }

    pub fn counters(&self) -> Counters {
        Counters {
            risc: *self.risc.stats(),
            module: *self.module.stats(),
        }
    }

    /// A full copy of the architectural state.
    pub fn snapshot(&self) -> Snapshot {
        let mut s = Snapshot::default();
        self.snapshot_into(&mut s);
        s
    }

    /// [`Machine::snapshot`] into an existing snapshot, reusing its buffers.
    pub fn snapshot_into(&self, s: &mut Snapshot) {
        let m = &self.module;
        s.cycle = self.cycle;
        s.risc = Some(RiscState {
            pc: self.risc.pc,
            regs: *self.risc.regs(),
            halted: self.risc.halted(),
        });
        s.cells = m.cells();
        s.cm.clear();
        s.cm.extend_from_slice(m.cm().words());
        s.fb.clear();
        s.fb.extend_from_slice(m.fb().entries());
        s.z_depth.clear();
        s.z_depth.extend_from_slice(m.zbuf().depths());
        s.z_colour.clear();
        s.z_colour.extend_from_slice(m.zbuf().colours());
        s.z_state = m.z_state();
        s.dma = m.dma();
        s.z_pending = m.z_pending();
        s.status = m.last_status();
        s.zcycle = m.last_zcycle();
    }
}

/// Load `image`, run it for at most `cfg.max_cycles` cycles, optionally streaming a VCD to
/// `vcd`. This is what `morpho run IMAGE --engine model` calls: a report with
/// `outcome == CycleLimit` must make the CLI exit non-zero.
pub fn run_image(
    image: &MemoryImage,
    cfg: &Config,
    vcd: Option<&Path>,
) -> Result<RunReport, SimError> {
    run_image_until(image, cfg, vcd, &mut |_| true)
}

/// [`run_image`] with a [`Machine::run_until`] callback (progress, interruption).
pub fn run_image_until(
    image: &MemoryImage,
    cfg: &Config,
    vcd: Option<&Path>,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<RunReport, SimError> {
    let mut m = Machine::with_image(cfg, image)?;
    if let Some(p) = vcd {
        m.open_vcd(p)?;
    }
    m.run_until(cfg.max_cycles, keep_going)
}

/// Write a command trace for a Verilog testbench (`$readmemh`): one line per cycle,
/// `V_IIIIIIII_SSSSSSSS_TTTTTTTT` (valid, instr, rs, rt in hex; a 97-bit word).
pub fn write_command_trace<W: Write>(cmds: &[Command], mut w: W) -> std::io::Result<()> {
    writeln!(
        w,
        "// morpho command trace: valid_instr_rs_rt, one line per cycle"
    )?;
    for c in cmds {
        writeln!(
            w,
            "{}_{:08x}_{:08x}_{:08x}",
            c.valid as u8, c.instr, c.rs, c.rt
        )?;
    }
    w.flush()
}
