//! The render kernel under per-cycle lockstep (`morpho render --engine lockstep`): each
//! chunk runs in one [`Lockstep`] (every block compared every cycle), the TinyRISC restarted
//! between chunks as the other engines do. A divergence ends the render with its full report
//! and, with [`WaveOptions`], VCDs of both engines around it (the chunks are replayed).

use crate::lockstep::{
    write_chunked_divergence_waves, Chunks, Divergence, Lockstep, LockstepError, RtlSetup, Verdict,
    WaveOptions,
};
use kernels::engine::{add_risc_counters, EngineOutput, EngineSetup, KernelEngine, Poll};
use kernels::KernelError;
use model::image::MemoryImage;
use model::sim::{Config, Outcome, RiscCounters};

/// The kernel on the model and the RTL in lockstep; the result is the model's.
pub struct LockstepEngine {
    ls: Lockstep,
    image: MemoryImage,
    cfg: Config,
    setup: Option<RtlSetup>,
    waves: Option<WaveOptions>,
    /// Every chunk run so far (for the replay of a divergence).
    chunks: Chunks,
    /// TinyRISC counters of the chunks before the last restart.
    risc_sum: RiscCounters,
}

impl LockstepEngine {
    /// `rtl_setup` runs on the RTL after reset (a test arms a fault); `waves` says where a
    /// divergence's VCDs go (none: no VCDs).
    pub fn new(
        setup: &EngineSetup,
        rtl_setup: Option<RtlSetup>,
        waves: Option<WaveOptions>,
    ) -> Result<Self, KernelError> {
        let image = setup.kernel.image.clone();
        let ls = Lockstep::new(&image, &setup.cfg, rtl_setup.as_ref()).map_err(engine_error)?;
        Ok(LockstepEngine {
            ls,
            image,
            cfg: setup.cfg,
            setup: rtl_setup,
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
            let (img, setup) = (&self.image, self.setup.as_ref());
            match write_chunked_divergence_waves(img, &self.cfg, setup, &self.chunks, d.cycle, o) {
                Ok(w) => d.waves = w,
                Err(e) => return KernelError::Diverged(format!("{d}(VCDs not written: {e})")),
            }
        }
        KernelError::Diverged(d.to_string().trim_end().to_string())
    }
}

/// How a kernel run under lockstep (module or system) ended, for [`KernelEngine::run`]:
/// `Ok(Ok(cycles))` at the halt, `Ok(Err(d))` a divergence to report, `Err(e)` a stop at the
/// cycle limit or Ctrl-C, or an engine failure (`engine_error` names the lockstep).
pub(crate) fn run_end(
    v: Result<Verdict, LockstepError>,
    cycles: u64,
    engine_error: fn(LockstepError) -> KernelError,
) -> Result<Result<u64, Box<Divergence>>, KernelError> {
    match v {
        Ok(Verdict::Diverged(d)) => Ok(Err(d)),
        Ok(Verdict::Agree(r)) => match r.outcome {
            Outcome::Halted => Ok(Ok(cycles)),
            Outcome::Interrupted => Err(KernelError::Interrupted(cycles)),
            _ => Err(KernelError::CycleLimit(cycles)),
        },
        Err(e) => Err(engine_error(e)),
    }
}

fn engine_error(e: LockstepError) -> KernelError {
    match e {
        LockstepError::Input(m) => KernelError::Engine(format!("lockstep: {m}")),
        e => KernelError::Engine(format!("lockstep: {e}")),
    }
}

impl KernelEngine for LockstepEngine {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        if !self.chunks.data.is_empty() {
            let old = self.ls.restart();
            add_risc_counters(&mut self.risc_sum, old.stats());
        }
        self.chunks.data.push(data.to_vec());
        let i = self.chunks.data.len() - 1;
        if !self.chunks.load(i, self.ls.memory_mut()) {
            return Err(KernelError::Unsupported(format!(
                "chunk of {} words at {:#x} does not fit the memory ({} words)",
                data.len(),
                self.chunks.base,
                self.ls.memory().len()
            )));
        }
        let max = self.cfg.max_cycles;
        let v = self.ls.run_until(max, &mut |c| poll("lockstep", c));
        match run_end(v, self.ls.cycle(), engine_error) {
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
        let zb = self.ls.model().zbuf();
        Ok(EngineOutput {
            run,
            depth: zb.depths().to_vec(),
            colour: zb.colours().to_vec(),
            profile: Vec::new(),
        })
    }
}
