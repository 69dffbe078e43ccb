//! The machines that run the kernel: the [`KernelEngine`] interface the machine run stage
//! ([`crate::machine`]) drives chunk by chunk, and its behavioural-model implementation
//! (the RTL's is in the testbench crate).

use crate::error::KernelError;
use crate::gen;
use model::sim::{Config, Machine, RiscCounters, RunReport};
use serde::Serialize;
use std::path::PathBuf;

/// Which engine renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// The kernel on the behavioural model.
    Model,
    /// The kernel on the all-RTL system (RTL TinyRISC driving the RTL module).
    Rtl,
    /// The kernel on the RTL module driven by the model's TinyRISC (faster than `Rtl`).
    #[serde(rename = "rtl-module")]
    RtlModule,
    /// The model and the all-RTL system run apart, compared at each kernel run's end
    /// (cycles, TinyRISC registers, memory, context memory, frame buffer, Z-buffer).
    Both,
    /// The model's machine and the all-RTL system in per-cycle lockstep, every block
    /// (TinyRISC included) compared every cycle.
    Lockstep,
    /// The model's module and the RTL module, both driven by the model's TinyRISC, in
    /// per-cycle lockstep (faster than `Lockstep`; the TinyRISC is not cross-checked).
    #[serde(rename = "lockstep-module")]
    LockstepModule,
    /// The kernel on the exported Verilog of the whole system, Verilated.
    Verilator,
    /// The model and the Verilated system run apart, compared as `Both`.
    #[serde(rename = "both-verilator")]
    BothVerilator,
    /// The kernel on the exported Verilog of the whole system under Icarus (small frames).
    Icarus,
    /// The model and the system under Icarus run apart, compared as `Both`.
    #[serde(rename = "both-icarus")]
    BothIcarus,
    /// The scene crate's f64 renderer only.
    Reference,
}

/// Cycles between two calls of an engine's poll hook (progress, Ctrl-C).
pub const POLL_CYCLES: u64 = 1 << 14;

/// What an engine is given to run the kernel: the machine configuration (Z-buffer size,
/// frame-buffer depth, memory words), the kernel image (program and contexts; the scene
/// data is passed per chunk) and the run options.
pub struct EngineSetup {
    pub cfg: Config,
    pub kernel: gen::KernelSource,
    /// VCD of the whole run (all chunks), architecture.md §6 names.
    pub vcd: Option<PathBuf>,
    /// Attribute cycles to program labels (the model only).
    pub profile: bool,
}

/// An engine's result over all chunks.
pub struct EngineOutput {
    /// Cycles and counters summed over the chunks (outcome of the last).
    pub run: RunReport,
    /// The Z-buffer, row-major: depths (kernel units) and colours (biased, as stored).
    pub depth: Vec<u16>,
    pub colour: Vec<u32>,
    /// Cycles per program region (with `profile`).
    pub profile: Vec<(String, u64)>,
}

/// The poll hook an engine calls every [`POLL_CYCLES`] cycles (the model; the slower RTL
/// more often) with its name and the
/// cycles run so far (all chunks); `false` asks it to stop ([`KernelError::Interrupted`]).
pub type Poll<'a> = dyn FnMut(&str, u64) -> bool + 'a;

/// A machine that runs the kernel: the model here, the RTL in the testbench crate.
pub trait KernelEngine {
    /// Runs the kernel once, to its halt, on `data` (header and batches) written at the
    /// kernel's data base; the Z-buffer and the cycle count carry over from the previous
    /// chunk. Stops with [`KernelError::Interrupted`] (waves closed) when `poll` says so.
    /// Returns the cycles run so far, or [`KernelError::CycleLimit`] at the cycle limit.
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError>;
    /// Closes the waves and returns the summed counters and the Z-buffer.
    fn finish(&mut self) -> Result<EngineOutput, KernelError>;
}

/// Builds the engine once the first chunk is known.
pub type EngineFactory<'a> =
    dyn FnMut(&EngineSetup) -> Result<Box<dyn KernelEngine>, KernelError> + 'a;

/// Adds one chunk's TinyRISC counters (the TinyRISC restarts per chunk).
pub fn add_risc_counters(sum: &mut RiscCounters, c: &RiscCounters) {
    let RiscCounters {
        instructions,
        morpho_instructions,
        taken_branches,
        loads,
        stores,
        stalls,
    } = c;
    sum.instructions += instructions;
    sum.morpho_instructions += morpho_instructions;
    sum.taken_branches += taken_branches;
    sum.loads += loads;
    sum.stores += stores;
    // Destructured whole, so a new counter cannot be left out of the sum.
    let model::sim::StallCounters {
        branch,
        load_use,
        two_cycle,
        dma_busy,
        fb_interlock,
        array_drain,
        zclr,
        halt_drain,
    } = stalls;
    let s = &mut sum.stalls;
    s.branch += branch;
    s.load_use += load_use;
    s.two_cycle += two_cycle;
    s.dma_busy += dma_busy;
    s.fb_interlock += fb_interlock;
    s.array_drain += array_drain;
    s.zclr += zclr;
    s.halt_drain += halt_drain;
}

/// Program labels by address and the cycles counted at each.
type Profile = (Vec<(u32, String)>, Vec<u64>);

/// The kernel on the behavioural model.
pub struct ModelEngine {
    m: Machine,
    entry: u32,
    data_base: u32,
    max_cycles: u64,
    /// TinyRISC counters of the finished chunks.
    risc: RiscCounters,
    /// With profiling: labels by address and cycles per label.
    labels: Option<Profile>,
}

impl ModelEngine {
    pub fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        let mut m = Machine::with_image(&setup.cfg, &setup.kernel.image)?;
        if let Some(p) = &setup.vcd {
            if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                let _ = std::fs::create_dir_all(dir);
            }
            m.open_vcd(p)?;
        }
        let labels = setup.profile.then(|| {
            let mut labels: Vec<(u32, String)> = setup
                .kernel
                .labels
                .iter()
                .filter(|(_, n)| !n.starts_with('_'))
                .cloned()
                .collect();
            labels.sort();
            let n = labels.len();
            (labels, vec![0u64; n])
        });
        Ok(ModelEngine {
            m,
            entry: setup.kernel.image.entry,
            data_base: setup.kernel.data_base,
            max_cycles: setup.cfg.max_cycles,
            risc: RiscCounters::default(),
            labels,
        })
    }

    /// Writes a chunk's data (header and batches) at the kernel's data base.
    pub fn load(&mut self, data: &[u32]) -> Result<(), KernelError> {
        let mem = self.m.memory_mut();
        for (i, w) in data.iter().enumerate() {
            if !mem.set(self.data_base + i as u32, *w) {
                return Err(KernelError::Unsupported(format!(
                    "chunk of {} words at {:#x} does not fit the memory ({} words)",
                    data.len(),
                    self.data_base,
                    mem.len()
                )));
            }
        }
        Ok(())
    }

    /// The machine, loaded and not yet run (for tests and `morpho bench`).
    pub fn into_machine(self) -> Machine {
        self.m
    }

    /// The machine as it stands (`--engine both` compares its end state with the RTL's).
    pub fn machine(&self) -> &Machine {
        &self.m
    }

    fn steps(&mut self, poll: &mut Poll) -> Result<(), KernelError> {
        while !self.m.halted() && self.m.cycle() < self.max_cycles {
            let stop = (self.m.cycle() + POLL_CYCLES).min(self.max_cycles);
            match &mut self.labels {
                None => self.m.advance(stop)?,
                Some((labels, counts)) => {
                    // Attribute each cycle to the label at or below the pc.
                    while self.m.cycle() < stop && !self.m.halted() {
                        let pc = self.m.risc().pc;
                        let i = labels.partition_point(|(a, _)| *a <= pc);
                        if i > 0 {
                            counts[i - 1] += 1;
                        }
                        self.m.step()?;
                    }
                }
            }
            if !poll("model", self.m.cycle()) {
                return Err(KernelError::Interrupted(self.m.cycle()));
            }
        }
        Ok(())
    }
}

impl KernelEngine for ModelEngine {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        if self.m.cycle() > 0 {
            // Re-enter the program; module state (Z-buffer included) and cycles carry on.
            add_risc_counters(&mut self.risc, self.m.risc().stats());
            self.m.risc_mut().reset(self.entry);
        }
        self.load(data)?;
        let mut r = self.steps(poll);
        if r.is_ok() && !self.m.halted() {
            r = Err(KernelError::CycleLimit(self.m.cycle()));
        }
        if r.is_err() {
            // Leave a valid, closed VCD behind on every exit path.
            let _ = self.m.finish_vcd();
        }
        r.map(|()| self.m.cycle())
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        self.m.finish_vcd()?;
        let mut run = self.m.report(self.max_cycles);
        add_risc_counters(&mut run.counters.risc, &self.risc);
        let mut profile = Vec::new();
        if let Some((labels, counts)) = &self.labels {
            let mut by_name: std::collections::BTreeMap<String, u64> = Default::default();
            for ((_, n), c) in labels.iter().zip(counts) {
                // Fold the per-set copies (`row_0`, `row_1`) and generated labels together.
                let base = n
                    .trim_end_matches(|ch: char| ch.is_ascii_digit())
                    .trim_end_matches('_');
                *by_name.entry(base.to_string()).or_default() += c;
            }
            profile = by_name.into_iter().filter(|(_, c)| *c > 0).collect();
        }
        let zb = self.m.module().zbuf();
        Ok(EngineOutput {
            run,
            depth: zb.depths().to_vec(),
            colour: zb.colours().to_vec(),
            profile,
        })
    }
}
