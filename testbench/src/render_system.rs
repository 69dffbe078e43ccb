//! The render kernel under system lockstep: each chunk runs on the model's machine and the
//! all-RTL system (RTL TinyRISC + RTL module) in [`SystemLockstep`], every cycle compared,
//! both TinyRISCs restarted between chunks as the other engines do. The result is the
//! model's.

use crate::lockstep::{LockstepError, Verdict};
use crate::system_lockstep::SystemLockstep;
use kernels::engine::{add_risc_counters, EngineOutput, EngineSetup, KernelEngine, Poll};
use kernels::KernelError;
use model::sim::{Config, RiscCounters};

/// Cycles between two polls (about a second of system lockstep or less).
const POLL_CYCLES: u64 = 4096;

pub struct SystemLockstepEngine {
    ls: SystemLockstep,
    cfg: Config,
    entry: u32,
    data_base: u32,
    chunks: usize,
    /// TinyRISC counters of the chunks before the last restart.
    risc_sum: RiscCounters,
}

fn engine_error(e: LockstepError) -> KernelError {
    KernelError::Engine(format!("system lockstep: {e}"))
}

impl SystemLockstepEngine {
    pub fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        let image = &setup.kernel.image;
        Ok(SystemLockstepEngine {
            ls: SystemLockstep::new(image, &setup.cfg).map_err(engine_error)?,
            cfg: setup.cfg,
            entry: image.entry,
            data_base: setup.kernel.data_base,
            chunks: 0,
            risc_sum: RiscCounters::default(),
        })
    }
}

impl KernelEngine for SystemLockstepEngine {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        if self.chunks > 0 {
            let old = self.ls.restart(self.entry).map_err(engine_error)?;
            add_risc_counters(&mut self.risc_sum, &old);
        }
        self.chunks += 1;
        if !self.ls.load(self.data_base, data) {
            return Err(KernelError::Unsupported(format!(
                "chunk of {} words at {:#x} does not fit the memory",
                data.len(),
                self.data_base
            )));
        }
        let max = self.cfg.max_cycles;
        while !self.ls.halted() && self.ls.cycle() < max {
            let stop = (self.ls.cycle() + POLL_CYCLES).min(max);
            match self.ls.run(stop).map_err(engine_error)? {
                Verdict::Diverged(d) => {
                    return Err(KernelError::Diverged(d.to_string().trim_end().into()))
                }
                Verdict::Agree(_) => {}
            }
            if !self.ls.halted() && !poll("system lockstep", self.ls.cycle()) {
                return Err(KernelError::Interrupted(self.ls.cycle()));
            }
        }
        match self.ls.halted() {
            true => Ok(self.ls.cycle()),
            false => Err(KernelError::CycleLimit(self.ls.cycle())),
        }
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        let m = self.ls.model();
        let mut run = m.report(self.cfg.max_cycles);
        add_risc_counters(&mut run.counters.risc, &self.risc_sum);
        let zb = m.module().zbuf();
        Ok(EngineOutput {
            run,
            depth: zb.depths().to_vec(),
            colour: zb.colours().to_vec(),
            profile: Vec::new(),
        })
    }
}
