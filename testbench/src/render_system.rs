//! The kernel and `morpho run` on the all-RTL system (RTL TinyRISC + RTL module,
//! [`RtlSystem`]; the model takes no part): [`SystemRunner`] runs an image and reports it in
//! the model's format, [`SystemEngine`] plugs it into `kernels::render_with` (`--engine rtl`,
//! and the RTL side of `--engine both`). [`SystemLockstepEngine`] runs each chunk on the
//! model's machine and the all-RTL system in [`SystemLockstep`], every cycle compared, both
//! TinyRISCs restarted between chunks as the other engines do; its result is the model's.

use crate::lockstep::{Chunks, Divergence, LockstepError, WaveOptions};
use crate::render_rtl::{
    chunk_result, count_cycle, load_chunk, EndState, RtlSide, RunEnd, RTL_POLL_CYCLES,
};
use crate::system_lockstep::{write_system_divergence_waves, SystemLockstep};
use hdl::system_harness::{RtlSystem, SystemError};
use kernels::engine::{add_risc_counters, EngineOutput, EngineSetup, KernelEngine, Poll};
use kernels::KernelError;
use model::image::MemoryImage;
use model::sim::{Config, Counters, ModuleStats, Outcome, RiscCounters, RunReport};
use std::path::Path;

/// The all-RTL system with the model's counters counted from its outputs.
pub struct SystemRunner {
    sys: RtlSystem,
    cfg: Config,
    entry: u32,
    stats: ModuleStats,
    /// TinyRISC counters of the runs before the last [`SystemRunner::restart`].
    risc_sum: RiscCounters,
    interrupted: bool,
}

/// A system error as the model words it (the program's faults are the model's `SimError`).
fn system_error(e: SystemError) -> String {
    match e {
        SystemError::Sim(e) => e.to_string(),
        SystemError::Rtl(e) => format!("RTL: {e}"),
    }
}

impl SystemRunner {
    /// `image` loaded into a memory of `cfg.mem_words`, the system in reset at its entry;
    /// streams the §6 VCD (TinyRISC included) to `vcd`.
    pub fn new(image: &MemoryImage, cfg: &Config, vcd: Option<&Path>) -> Result<Self, String> {
        let rcfg = crate::drive::rtl_config(cfg)?;
        let mut sys = RtlSystem::new(rcfg, image, cfg.mem_words).map_err(|e| {
            match Self::image_too_big(image, cfg) {
                true => format!("{e} (--mem-words sets the size)"),
                false => e,
            }
        })?;
        if let Some(p) = vcd {
            sys.trace_to(p).map_err(|e| format!("RTL: {e}"))?;
        }
        Ok(SystemRunner {
            sys,
            cfg: *cfg,
            entry: image.entry,
            stats: ModuleStats::default(),
            risc_sum: RiscCounters::default(),
            interrupted: false,
        })
    }

    fn image_too_big(image: &MemoryImage, cfg: &Config) -> bool {
        model::sim::Memory::new(cfg.mem_words).load(image).is_err()
    }

    pub fn system(&self) -> &RtlSystem {
        &self.sys
    }
    pub fn system_mut(&mut self) -> &mut RtlSystem {
        &mut self.sys
    }
    pub fn cycles(&self) -> u64 {
        self.sys.cycles()
    }

    /// A fresh TinyRISC at the image's entry; the module, memory and cycle count carry on.
    pub fn restart(&mut self) -> Result<(), String> {
        let old = self
            .sys
            .restart(self.entry)
            .map_err(|e| format!("RTL: {e}"))?;
        add_risc_counters(&mut self.risc_sum, &old);
        Ok(())
    }

    /// Runs until halt, `max_cycles` cycles in total, or `poll(cycles)` (every
    /// [`RTL_POLL_CYCLES`] cycles) returning false. A program fault is the model's message.
    pub fn run_to(
        &mut self,
        max_cycles: u64,
        poll: &mut dyn FnMut(u64) -> bool,
    ) -> Result<RunEnd, String> {
        self.interrupted = false;
        while !self.sys.halted() && self.sys.cycles() < max_cycles {
            let cells = std::array::from_fn(|i| self.sys.design().rm.cell_state(i));
            self.sys.step().map_err(system_error)?;
            let last = *self.sys.last();
            let z = self.sys.zcycle();
            count_cycle(
                &mut self.stats,
                &cells,
                &last.cmd,
                &last.status,
                &z,
                &self.cfg,
            );
            self.stats.cycles = self.sys.cycles();
            let c = self.sys.cycles();
            if c.is_multiple_of(RTL_POLL_CYCLES) && !poll(c) {
                self.interrupted = true;
                return Ok(RunEnd::Interrupted);
            }
        }
        Ok(match self.sys.halted() {
            true => RunEnd::Halted,
            false => RunEnd::CycleLimit,
        })
    }

    /// Closes the VCD (idempotent) and reports the run so far in the model's format.
    pub fn finish(&mut self) -> Result<RunReport, String> {
        self.sys.finish().map_err(|e| format!("RTL: {e}"))?;
        let mut risc = self.risc_sum;
        add_risc_counters(&mut risc, self.sys.stats());
        let outcome = if self.sys.halted() {
            Outcome::Halted
        } else if self.interrupted {
            Outcome::Interrupted
        } else {
            Outcome::CycleLimit
        };
        Ok(RunReport {
            outcome,
            cycles: self.sys.cycles(),
            max_cycles: self.cfg.max_cycles,
            pc: self.sys.pc(),
            regs: self.sys.regs(),
            counters: Counters {
                risc,
                module: self.stats,
            },
        })
    }

    /// What `--engine both` compares at the end of a kernel run.
    pub fn end_state(&self) -> EndState<'_> {
        EndState {
            pc: self.sys.pc(),
            regs: self.sys.regs(),
            memory: self.sys.memory(),
            module: &self.sys.design().rm,
        }
    }
}

/// `morpho run --engine rtl`: `image` on the all-RTL system for at most `cfg.max_cycles`
/// cycles, `keep_going(cycles)` polled every [`RTL_POLL_CYCLES`] (false: stop there,
/// [`Outcome::Interrupted`], the VCD closed with the state there).
pub fn run_image_system_until(
    image: &MemoryImage,
    cfg: &Config,
    vcd: Option<&Path>,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<RunReport, String> {
    let mut r = SystemRunner::new(image, cfg, vcd)?;
    let end = r.run_to(cfg.max_cycles, keep_going);
    let report = r.finish();
    end?;
    report
}

/// The kernel on the all-RTL system.
pub struct SystemEngine {
    r: SystemRunner,
    data_base: u32,
    max_cycles: u64,
    started: bool,
}

impl SystemEngine {
    pub fn runner(&self) -> &SystemRunner {
        &self.r
    }
    pub fn runner_mut(&mut self) -> &mut SystemRunner {
        &mut self.r
    }
}

impl RtlSide for SystemEngine {
    fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        let r = SystemRunner::new(&setup.kernel.image, &setup.cfg, setup.vcd.as_deref())
            .map_err(KernelError::Engine)?;
        Ok(SystemEngine {
            r,
            data_base: setup.kernel.data_base,
            max_cycles: setup.cfg.max_cycles,
            started: false,
        })
    }

    fn run_chunk_to(
        &mut self,
        data: &[u32],
        max_cycles: u64,
        poll: &mut Poll,
    ) -> Result<u64, KernelError> {
        if self.started {
            self.r.restart().map_err(KernelError::Engine)?;
        }
        self.started = true;
        load_chunk(self.r.sys.memory_mut(), self.data_base, data)?;
        let end = self.r.run_to(max_cycles, &mut |c| poll("rtl", c));
        chunk_result(end, self.r.cycles()).inspect_err(|_| {
            // Leave a valid, closed VCD behind on every exit path.
            let _ = self.r.finish();
        })
    }

    fn end_state(&self) -> EndState<'_> {
        self.r.end_state()
    }
}

impl KernelEngine for SystemEngine {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        self.run_chunk_to(data, self.max_cycles, poll)
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        let run = self.r.finish().map_err(KernelError::Engine)?;
        let zb = &self.r.sys.design().rm.zbuf;
        let n = (self.r.cfg.z_width * self.r.cfg.z_height) as usize;
        let (depth, colour) = (0..n).map(|a| zb.peek(a)).unzip();
        Ok(EngineOutput {
            run,
            depth,
            colour,
            profile: Vec::new(),
        })
    }
}

pub struct SystemLockstepEngine {
    ls: SystemLockstep,
    image: MemoryImage,
    cfg: Config,
    waves: Option<WaveOptions>,
    /// Every chunk run so far (for the replay of a divergence).
    chunks: Chunks,
    /// TinyRISC counters of the chunks before the last restart.
    risc_sum: RiscCounters,
}

fn engine_error(e: LockstepError) -> KernelError {
    KernelError::Engine(format!("system lockstep: {e}"))
}

impl SystemLockstepEngine {
    pub fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        Self::with_waves(setup, None)
    }

    /// `waves` says where a divergence's VCDs go (none: no VCDs).
    pub fn with_waves(
        setup: &EngineSetup,
        waves: Option<WaveOptions>,
    ) -> Result<Self, KernelError> {
        let image = setup.kernel.image.clone();
        Ok(SystemLockstepEngine {
            ls: SystemLockstep::new(&image, &setup.cfg).map_err(engine_error)?,
            image,
            cfg: setup.cfg,
            waves,
            chunks: Chunks {
                base: setup.kernel.data_base,
                data: Vec::new(),
            },
            risc_sum: RiscCounters::default(),
        })
    }

    /// The divergence as a render error, with its VCDs when asked for.
    fn diverged(&mut self, mut d: Box<Divergence>) -> KernelError {
        let _ = self.ls.finish();
        if let Some(o) = &self.waves {
            let (img, cfg) = (&self.image, &self.cfg);
            match write_system_divergence_waves(img, cfg, None, &self.chunks, d.cycle, o) {
                Ok(w) => d.waves = w,
                Err(e) => return KernelError::Diverged(format!("{d}(VCDs not written: {e})")),
            }
        }
        KernelError::Diverged(d.to_string().trim_end().to_string())
    }
}

impl KernelEngine for SystemLockstepEngine {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        if !self.chunks.data.is_empty() {
            let old = self.ls.restart(self.image.entry).map_err(engine_error)?;
            add_risc_counters(&mut self.risc_sum, &old);
        }
        self.chunks.data.push(data.to_vec());
        if !self.ls.load(self.chunks.base, data) {
            return Err(KernelError::Unsupported(format!(
                "chunk of {} words at {:#x} does not fit the memory",
                data.len(),
                self.chunks.base
            )));
        }
        let v = self
            .ls
            .run_until(self.cfg.max_cycles, &mut |c| poll("system lockstep", c));
        match crate::render_lockstep::run_end(v, self.ls.cycle(), engine_error) {
            Ok(Ok(cycles)) => Ok(cycles),
            Ok(Err(d)) => Err(self.diverged(d)),
            Err(e) => {
                let _ = self.ls.finish();
                Err(e)
            }
        }
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        self.ls.finish().map_err(engine_error)?;
        let mut run = self.ls.report(self.cfg.max_cycles);
        add_risc_counters(&mut run.counters.risc, &self.risc_sum);
        let zb = self.ls.model().module().zbuf();
        Ok(EngineOutput {
            run,
            depth: zb.depths().to_vec(),
            colour: zb.colours().to_vec(),
            profile: Vec::new(),
        })
    }
}
