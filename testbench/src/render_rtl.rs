//! The RTL as a machine for the rendering kernel: the model's TinyRISC drives the rust-hdl
//! `ReconfigurableModule` through its command bus (docs/architecture.md §4.1), the run
//! reported in the model engine's format. [`RtlDriver`] is the loop `morpho run --engine rtl`
//! and `morpho render --engine rtl|both` share; [`RtlEngine`] and [`BothEngine`] plug it
//! into `kernels::render_with` (docs/kernels.md §7). `--engine both` gives the RTL one cycle
//! more than the model took (a hanging RTL stops there) and compares the end states.
//!
//! The module's counters are derived from what the RTL shows each cycle: commands, status,
//! the cells' context registers, awake bits and flags, and the Z-buffer's latched requests and
//! commits. Two model counters have no RTL observable and stay 0: 16-bit overflow events and
//! Z-port conflicts (arbitration happens before a request is latched).

use crate::drive::{self, Driver, Fault};
use hdl::harness::{RtlError, RtlModule};
use kernels::engine::{
    add_risc_counters, EngineOutput, EngineSetup, KernelEngine, ModelEngine, Poll,
};
use kernels::KernelError;
use model::image::MemoryImage;
use model::isa::{Context, Instr, RcOp};
use model::sim::state::{CellState, Command, Status, ZCycle};
use model::sim::{
    Config, Machine, Memory, ModuleStats, RiscCounters, RiscError, RunReport, TinyRisc,
};
use std::path::Path;

/// Cycles between two polls of [`RtlDriver::run`]: a quarter second of RTL, so progress
/// moves and Ctrl-C answers promptly.
pub const RTL_POLL_CYCLES: u64 = 1024;

/// How a [`RtlDriver::run`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunEnd {
    Halted,
    CycleLimit,
    /// The poll hook said stop.
    Interrupted,
}

/// The model's TinyRISC and external memory around the RTL module.
pub struct RtlDriver {
    rtl: RtlModule,
    drv: Driver,
    cfg: Config,
    stats: ModuleStats,
    /// TinyRISC counters of the runs before the last [`RtlDriver::restart`].
    risc_sum: RiscCounters,
    /// The last [`RtlDriver::run`] was stopped by its poll hook.
    interrupted: bool,
}

impl RtlDriver {
    /// Loads `image` into a fresh memory of `cfg.mem_words` and a reset RTL module with
    /// `cfg`'s Z-buffer and frame buffer; streams the §6 VCD to `vcd`.
    pub fn new(image: &MemoryImage, cfg: &Config, vcd: Option<&Path>) -> Result<Self, String> {
        let mut rtl = RtlModule::new(drive::rtl_config(cfg)?).map_err(rtl_err)?;
        if let Some(p) = vcd {
            rtl.trace_to(p).map_err(rtl_err)?;
        }
        let drv = Driver::new(image, cfg.mem_words)
            .map_err(|e| format!("{e} (--mem-words sets the size)"))?;
        Ok(RtlDriver {
            rtl,
            drv,
            cfg: *cfg,
            stats: ModuleStats::default(),
            risc_sum: RiscCounters::default(),
            interrupted: false,
        })
    }

    pub fn memory_mut(&mut self) -> &mut Memory {
        &mut self.drv.mem
    }

    pub fn memory(&self) -> &Memory {
        &self.drv.mem
    }

    pub fn risc(&self) -> &TinyRisc {
        &self.drv.risc
    }

    pub fn rtl(&self) -> &RtlModule {
        &self.rtl
    }

    /// What `--engine both` compares at the end of a kernel run.
    pub fn end_state(&self) -> EndState<'_> {
        EndState {
            pc: self.drv.risc.pc,
            regs: *self.drv.risc.regs(),
            memory: &self.drv.mem,
            module: self.rtl.design(),
        }
    }

    /// The RTL module, e.g. for a test to arm a fault before the run.
    pub fn rtl_mut(&mut self) -> &mut RtlModule {
        &mut self.rtl
    }

    /// Cycles run since reset (over all restarts).
    pub fn cycles(&self) -> u64 {
        self.drv.cycle()
    }

    /// Restarts the TinyRISC at the image's entry; the module (Z-buffer included), the
    /// memory and the cycle count carry on.
    pub fn restart(&mut self) {
        let old = self.drv.restart();
        add_risc_counters(&mut self.risc_sum, old.stats());
    }

    /// Runs until halt, `cfg.max_cycles` cycles in total, or `poll(cycles)` (called every
    /// [`RTL_POLL_CYCLES`] cycles) returning false.
    pub fn run(&mut self, poll: &mut dyn FnMut(u64) -> bool) -> Result<RunEnd, String> {
        self.run_to(self.cfg.max_cycles, poll)
    }

    /// [`RtlDriver::run`] with its own limit of `max_cycles` cycles in total.
    pub fn run_to(
        &mut self,
        max_cycles: u64,
        poll: &mut dyn FnMut(u64) -> bool,
    ) -> Result<RunEnd, String> {
        self.interrupted = false;
        while self.drv.running(max_cycles) {
            self.cycle_once()?;
            let cycle = self.drv.cycle();
            if cycle.is_multiple_of(RTL_POLL_CYCLES) && !poll(cycle) {
                self.interrupted = true;
                return Ok(RunEnd::Interrupted);
            }
        }
        Ok(if self.drv.risc.halted() {
            RunEnd::Halted
        } else {
            RunEnd::CycleLimit
        })
    }

    fn cycle_once(&mut self) -> Result<(), String> {
        let cycle = self.drv.cycle();
        // The cells as they start the cycle (the TinyRISC's issue does not touch them).
        let cells = self.rtl.cells();
        let beat = self.drv.step(&mut self.rtl).map_err(|f| match f {
            Fault::Risc(e) => risc_error(e, cycle),
            Fault::Module(e) => rtl_err(e),
            Fault::Memory { addr, write } => format!(
                "cycle {cycle}, pc {:#x}: {} at address {addr:#x} outside memory ({} words)",
                self.drv.risc.dma_pc(),
                if write { "DMA write" } else { "DMA read" },
                self.drv.mem.len()
            ),
        })?;
        let z = self.rtl.zcycle();
        count_cycle(
            &mut self.stats,
            &cells,
            &beat.cmd,
            &beat.status,
            &z,
            &self.cfg,
        );
        self.stats.cycles = self.drv.cycle();
        Ok(())
    }

    /// Closes the VCD (idempotent) and reports the run so far in the model's format.
    pub fn finish(&mut self) -> Result<RunReport, String> {
        self.rtl.finish().map_err(rtl_err)?;
        let mut risc = self.risc_sum;
        add_risc_counters(&mut risc, self.drv.risc.stats());
        Ok(self
            .drv
            .report(self.interrupted, self.cfg.max_cycles, risc, self.stats))
    }
}

/// Load `image`, run it on the RTL for at most `cfg.max_cycles` cycles (`morpho run
/// --engine rtl`).
pub fn run_image_rtl(
    image: &MemoryImage,
    cfg: &Config,
    vcd: Option<&Path>,
) -> Result<RunReport, String> {
    run_image_rtl_until(image, cfg, vcd, &mut |_| true)
}

/// [`run_image_rtl`] calling `keep_going(cycles run)` every [`RTL_POLL_CYCLES`] cycles;
/// when it returns false the run stops at that cycle boundary ([`Outcome::Interrupted`](model::sim::Outcome::Interrupted))
/// and the VCD is closed with the state there.
pub fn run_image_rtl_until(
    image: &MemoryImage,
    cfg: &Config,
    vcd: Option<&Path>,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<RunReport, String> {
    let mut d = RtlDriver::new(image, cfg, vcd)?;
    d.run(keep_going)?;
    d.finish()
}

fn rtl_err(e: RtlError) -> String {
    format!("RTL: {e}")
}

fn risc_error(e: RiscError, cycle: u64) -> String {
    format!("cycle {cycle}: {e:?}")
}

/// The model's module counters for one RTL cycle: the cells as they started it, its command
/// and status, what its Z-buffer did (shared by the module-only and the all-RTL engines).
pub(crate) fn count_cycle(
    s: &mut ModuleStats,
    cells: &[CellState; 64],
    cmd: &Command,
    status: &Status,
    z: &ZCycle,
    cfg: &Config,
) {
    count_cells(cells, s);
    count_command(cmd, s);
    s.dma.busy_cycles += status.dma_busy as u64;
    count_z(z, cfg, s);
}

/// Classify every cell by the context it executes this cycle, as the model counts.
fn count_cells(cells: &[CellState; 64], s: &mut ModuleStats) {
    for c in cells {
        let ctx = Context::decode(c.ctx).unwrap_or(Context::KEEPP);
        if !c.awake {
            s.cells.sleeping += 1;
            if ctx.op == RcOp::Ptarg && ctx.imm() == Some(c.tag as i16) {
                s.cells.woken += 1;
            }
            continue;
        }
        match ctx.op {
            RcOp::Keepp => s.cells.idle += 1,
            RcOp::Ptarg => s.cells.executed += 1,
            RcOp::Pbran => {
                s.cells.executed += 1;
                if ctx.cond.holds(c.z, c.n) {
                    s.cells.slept += 1;
                }
            }
            _ if ctx.cond.holds(c.z, c.n) => s.cells.executed += 1,
            _ => s.cells.predicated_off += 1,
        }
    }
}

fn count_command(cmd: &Command, s: &mut ModuleStats) {
    if !cmd.valid {
        return;
    }
    match Instr::decode(cmd.instr) {
        Ok(Instr::Cbcast { .. }) => s.broadcasts += 1,
        Ok(Instr::Sbcb { .. } | Instr::Dbcb { .. }) => {
            s.broadcasts += 1;
            s.fb_broadcasts += 1;
        }
        Ok(Instr::Wfb { .. } | Instr::Wfbi { .. }) => s.fb_line_writes += 1,
        Ok(Instr::Ldctx { count, .. }) if count > 0 => {
            s.dma.transfers += 1;
            s.dma.ldctx_words += count as u64;
        }
        Ok(Instr::Ldfb { words, .. }) if words > 0 => {
            s.dma.transfers += 1;
            s.dma.ldfb_words += words as u64;
        }
        Ok(Instr::Stfb { words, .. }) if words > 0 => {
            s.dma.transfers += 1;
            s.dma.stfb_words += words as u64;
        }
        Ok(Instr::Zclr { .. }) => s.z.clears += 1,
        _ => {}
    }
}

/// Requests latched this cycle are committed (or not) at its end.
fn count_z(z: &ZCycle, cfg: &Config, s: &mut ModuleStats) {
    for p in 0..2 {
        if let Some(r) = z.req[p] {
            s.z.requests[p] += 1;
            let (x, y) = (r.x as i16 as i64, r.y as i16 as i64);
            if x < 0 || y < 0 || x >= cfg.z_width as i64 || y >= cfg.z_height as i64 {
                s.z.clipped[p] += 1;
            } else if z.writes[p].is_some() {
                s.z.writes[p] += 1;
            } else {
                s.z.rejects[p] += 1;
            }
        }
    }
}

/// The kernel on the RTL.
pub struct RtlEngine {
    d: RtlDriver,
    data_base: u32,
    max_cycles: u64,
    started: bool,
}

impl RtlEngine {
    pub fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        let d = RtlDriver::new(&setup.kernel.image, &setup.cfg, setup.vcd.as_deref())
            .map_err(KernelError::Engine)?;
        Ok(RtlEngine {
            d,
            data_base: setup.kernel.data_base,
            max_cycles: setup.cfg.max_cycles,
            started: false,
        })
    }

    pub fn driver(&self) -> &RtlDriver {
        &self.d
    }

    pub fn driver_mut(&mut self) -> &mut RtlDriver {
        &mut self.d
    }

    /// [`KernelEngine::run_chunk`] stopping at `max_cycles` cycles in total.
    pub fn run_chunk_to(
        &mut self,
        data: &[u32],
        max_cycles: u64,
        poll: &mut Poll,
    ) -> Result<u64, KernelError> {
        if self.started {
            self.d.restart();
        }
        self.started = true;
        load_chunk(self.d.memory_mut(), self.data_base, data)?;
        let end = self.d.run_to(max_cycles, &mut |c| poll("rtl", c));
        chunk_result(end, self.d.cycles()).inspect_err(|_| {
            // Leave a valid, closed VCD behind on every exit path.
            let _ = self.d.finish();
        })
    }
}

/// Writes a chunk's data words at `base` (both RTL engines), or says they do not fit.
pub(crate) fn load_chunk(mem: &mut Memory, base: u32, data: &[u32]) -> Result<(), KernelError> {
    let fits = (0u32..)
        .zip(data)
        .all(|(k, w)| base.checked_add(k).is_some_and(|a| mem.set(a, *w)));
    if fits {
        return Ok(());
    }
    Err(KernelError::Unsupported(format!(
        "chunk of {} words at {base:#x} does not fit the memory ({} words)",
        data.len(),
        mem.len()
    )))
}

/// How a chunk's RTL run ended, as the engines report it: its cycles if it halted.
pub(crate) fn chunk_result(end: Result<RunEnd, String>, cycles: u64) -> Result<u64, KernelError> {
    Err(match end {
        Ok(RunEnd::Halted) => return Ok(cycles),
        Ok(RunEnd::CycleLimit) => KernelError::CycleLimit(cycles),
        Ok(RunEnd::Interrupted) => KernelError::Interrupted(cycles),
        Err(e) => KernelError::Engine(e),
    })
}

impl KernelEngine for RtlEngine {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        self.run_chunk_to(data, self.max_cycles, poll)
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        let run = self.d.finish().map_err(KernelError::Engine)?;
        let (depth, colour) = self.d.rtl().zbuffer().into_iter().unzip();
        Ok(EngineOutput {
            run,
            depth,
            colour,
            profile: Vec::new(),
        })
    }
}

/// The state `--engine both` compares at the end of a kernel run: the TinyRISC's pc and
/// registers, the memory, and the module (its context memory and frame buffer).
pub struct EndState<'a> {
    pub pc: u32,
    pub regs: [u32; 16],
    pub memory: &'a Memory,
    pub module: &'a hdl::reconfigurable_module::ReconfigurableModule,
}

/// An RTL engine `--engine both` runs beside the model: the module under the model's
/// TinyRISC ([`RtlEngine`]) or the all-RTL system ([`crate::render_system::SystemEngine`]).
pub trait RtlSide: KernelEngine + Sized {
    fn new(setup: &EngineSetup) -> Result<Self, KernelError>;
    /// [`KernelEngine::run_chunk`] stopping at `max_cycles` cycles in total.
    fn run_chunk_to(
        &mut self,
        data: &[u32],
        max_cycles: u64,
        poll: &mut Poll,
    ) -> Result<u64, KernelError>;
    fn end_state(&self) -> EndState<'_>;
}

impl RtlSide for RtlEngine {
    fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        RtlEngine::new(setup)
    }
    fn run_chunk_to(
        &mut self,
        data: &[u32],
        max_cycles: u64,
        poll: &mut Poll,
    ) -> Result<u64, KernelError> {
        RtlEngine::run_chunk_to(self, data, max_cycles, poll)
    }
    fn end_state(&self) -> EndState<'_> {
        self.d.end_state()
    }
}

/// The model and the RTL on the same chunks; fails unless every chunk ends in both at the
/// same cycle with the same end state ([`compare_end_state`]) and the Z-buffers' depths and
/// colours are identical. The RTL runs at most one cycle more than the model took, so a
/// hanging RTL is reported, not waited for. The result is the model's (with its counters).
pub struct BothEngine<R: RtlSide = RtlEngine> {
    model: ModelEngine,
    rtl: R,
    width: u32,
    /// Chunks run (for the messages).
    chunks: usize,
}

impl<R: RtlSide> BothEngine<R> {
    /// `model_vcd`/`rtl_vcd` replace `setup.vcd` for each engine.
    pub fn new(
        setup: &EngineSetup,
        model_vcd: Option<std::path::PathBuf>,
        rtl_vcd: Option<std::path::PathBuf>,
    ) -> Result<Self, KernelError> {
        let one = |vcd| EngineSetup {
            cfg: setup.cfg,
            kernel: setup.kernel.clone(),
            vcd,
            profile: setup.profile,
        };
        Ok(BothEngine {
            model: ModelEngine::new(&one(model_vcd))?,
            rtl: R::new(&one(rtl_vcd))?,
            width: setup.cfg.z_width,
            chunks: 0,
        })
    }

    /// The RTL side (a test arms a fault in its module).
    pub fn rtl_mut(&mut self) -> &mut R {
        &mut self.rtl
    }

    /// "in kernel run K" when the render has more than one.
    fn chunk_note(&self) -> String {
        match self.chunks {
            0 | 1 => String::new(),
            k => format!(" (kernel run {k})"),
        }
    }
}

impl<R: RtlSide> KernelEngine for BothEngine<R> {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        self.chunks += 1;
        let at = self.chunk_note();
        let m = match self.model.run_chunk(data, poll) {
            Err(KernelError::CycleLimit(c)) => {
                return Err(KernelError::NotHalted(format!(
                    "the model did not halt within {c} cycles{at} (raise --max-cycles); the \
                     RTL was not run"
                )))
            }
            r => r?,
        };
        // One cycle more than the model took: a hanging RTL stops there.
        let r = match self.rtl.run_chunk_to(data, m + 1, poll) {
            Err(KernelError::CycleLimit(c)) => {
                return Err(KernelError::Mismatch(format!(
                    "the RTL did not halt{at}: the model halted after {m} cycles, the RTL \
                     was still running after {c} (pc {:#x})",
                    self.rtl.end_state().pc
                )))
            }
            Err(KernelError::Engine(e)) => return Err(KernelError::Engine(format!("RTL: {e}"))),
            r => r?,
        };
        if m != r {
            return Err(KernelError::Mismatch(format!(
                "cycle count{at}: model halted after {m} cycles, RTL after {r}"
            )));
        }
        compare_end_state(self.model.machine(), &self.rtl.end_state())
            .map_err(|e| KernelError::Mismatch(format!("after {m} cycles{at}: {e}")))?;
        Ok(m)
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        let m = self.model.finish()?;
        let r = self.rtl.finish()?;
        if m.run.cycles != r.run.cycles {
            return Err(KernelError::Mismatch(format!(
                "cycle count: model {} cycles, RTL {}",
                m.run.cycles, r.run.cycles
            )));
        }
        compare_zbuffers(&m, &r, self.width).map_err(KernelError::Mismatch)?;
        Ok(m)
    }
}

/// The first difference between the model's and the RTL's state at the end of a kernel run,
/// each engine's own: the TinyRISC's pc and registers, the external memory, the context
/// memory and the frame buffer, as a message naming it and both values.
pub fn compare_end_state(m: &Machine, r: &EndState) -> Result<(), String> {
    let mr = m.risc();
    if mr.pc != r.pc {
        return Err(format!("TinyRISC pc: model {:#x}, RTL {:#x}", mr.pc, r.pc));
    }
    if let Some(i) = (0..16).find(|&i| mr.regs()[i] != r.regs[i]) {
        let (a, b) = (mr.regs()[i], r.regs[i]);
        return Err(format!("TinyRISC register r{i}: model {a:#x}, RTL {b:#x}"));
    }
    let (mw, rw) = (m.memory().words(), r.memory.words());
    if let Some(i) = (0..mw.len().max(rw.len())).find(|&i| mw.get(i) != rw.get(i)) {
        let show = |w: Option<&u32>| w.map_or("none".into(), |v| format!("{v:#010x}"));
        return Err(format!(
            "memory word {i:#x}: model {}, RTL {}",
            show(mw.get(i)),
            show(rw.get(i))
        ));
    }
    let (module, rtl) = (m.module(), r.module);
    let cm = module.cm();
    let cm_words = (0..2).flat_map(|b| (0..8).flat_map(move |s| (0..64).map(move |c| (b, s, c))));
    for (block, set, ctx) in cm_words.filter(|k| k.2 < cm.depth()) {
        let (a, b) = (cm.word(block, set, ctx), rtl.cm.peek(block, set, ctx));
        if a != b {
            return Err(format!(
                "context memory cm[{block}][{set}][{ctx}]: model {a:#010x}, RTL {b:#010x}"
            ));
        }
    }
    for (set, bank) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        for (e, a) in module.fb().bank(set, bank).iter().enumerate() {
            let b = rtl.fb.peek(set, bank, e);
            if *a != b {
                return Err(format!(
                    "frame buffer fb[{set}][{bank}][{e}]: model {a:#06x}, RTL {b:#06x}"
                ));
            }
        }
    }
    Ok(())
}

/// The first Z-buffer entry (row-major, `width` wide) whose depth or colour differs, as
/// a message naming the pixel and both values.
pub fn compare_zbuffers(m: &EngineOutput, r: &EngineOutput, width: u32) -> Result<(), String> {
    let first = (0..m.depth.len().max(r.depth.len()))
        .find(|&i| m.depth.get(i) != r.depth.get(i) || m.colour.get(i) != r.colour.get(i));
    let Some(i) = first else {
        return Ok(());
    };
    let w = width.max(1) as usize;
    let show = |o: &EngineOutput| match (o.depth.get(i), o.colour.get(i)) {
        (Some(d), Some(c)) => format!("depth {d}, colour {c:#08x}"),
        _ => "no entry".to_string(),
    };
    Err(format!(
        "first differing pixel ({}, {}) (Z-buffer entry {i}): model {}, RTL {}",
        i % w,
        i / w,
        show(m),
        show(r)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::sim::{Counters, Outcome};

    #[test]
    fn zbuffer_mismatch_names_the_first_pixel() {
        let out = |depth: Vec<u16>, colour: Vec<u32>| EngineOutput {
            run: RunReport {
                outcome: Outcome::Halted,
                cycles: 1,
                max_cycles: 1,
                pc: 0,
                regs: [0; 16],
                counters: Counters::default(),
            },
            depth,
            colour,
            profile: Vec::new(),
        };
        let a = out(vec![0, 5, 7, 9], vec![0, 1, 2, 3]);
        assert_eq!(compare_zbuffers(&a, &a, 2), Ok(()));
        let b = out(vec![0, 5, 8, 9], vec![0, 1, 2, 4]);
        assert_eq!(
            compare_zbuffers(&a, &b, 2).unwrap_err(),
            "first differing pixel (0, 1) (Z-buffer entry 2): model depth 7, colour 0x000002, \
             RTL depth 8, colour 0x000002"
        );
        let c = out(vec![0, 5, 7, 9], vec![0, 1, 2, 4]);
        assert!(compare_zbuffers(&a, &c, 2)
            .unwrap_err()
            .contains("pixel (1, 1)"));
    }

    #[test]
    fn restart_keeps_cycles_and_sums_counters() {
        // `halt` at 0: one cycle per run.
        let image = MemoryImage {
            segments: vec![model::image::Segment {
                addr: 0,
                words: vec![Instr::Halt.encode()],
            }],
            ..Default::default()
        };
        let cfg = Config {
            z_width: 4,
            z_height: 4,
            ..Config::default()
        };
        let mut d = RtlDriver::new(&image, &cfg, None).unwrap();
        assert_eq!(d.run(&mut |_| true).unwrap(), RunEnd::Halted);
        let once = d.cycles();
        d.restart();
        assert_eq!(d.run(&mut |_| true).unwrap(), RunEnd::Halted);
        let r = d.finish().unwrap();
        assert_eq!(r.cycles, 2 * once);
        assert_eq!(r.counters.risc.instructions, 2);
    }

    #[test]
    fn end_state_mismatch_names_the_first_register_or_word() {
        // `addi r3, r0, 7; halt`: both engines end with r3 = 7.
        let words = vec![
            Instr::AluI {
                op: model::isa::risc::Opc::Add,
                rt: 3,
                rs: 0,
                imm: 7,
            }
            .encode(),
            Instr::Halt.encode(),
        ];
        let image = MemoryImage {
            segments: vec![model::image::Segment { addr: 0, words }],
            ..Default::default()
        };
        let cfg = Config {
            z_width: 4,
            z_height: 4,
            mem_words: 1024,
            ..Config::default()
        };
        let mut m = Machine::with_image(&cfg, &image).unwrap();
        m.run(100).unwrap();
        let mut d = RtlDriver::new(&image, &cfg, None).unwrap();
        assert_eq!(d.run(&mut |_| true).unwrap(), RunEnd::Halted);
        assert_eq!(m.risc().reg(3), 7);
        assert_eq!(compare_end_state(&m, &d.end_state()), Ok(()));
        m.risc_mut().set_reg(5, 9);
        assert_eq!(
            compare_end_state(&m, &d.end_state()).unwrap_err(),
            "TinyRISC register r5: model 0x9, RTL 0x0"
        );
        m.risc_mut().set_reg(5, 0);
        m.memory_mut().set(0x21, 0xabc);
        d.memory_mut().set(0x30, 1);
        assert_eq!(
            compare_end_state(&m, &d.end_state()).unwrap_err(),
            "memory word 0x21: model 0x00000abc, RTL 0x00000000"
        );
    }
}
