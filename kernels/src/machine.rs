//! The machine stage: the one builder of the kernel and its machine configuration, and the
//! run over a scene's chunks of batches (docs/kernels.md §7). A scene of one chunk gets the
//! kernel specialised to its pieces; a chunked one the general re-entrant kernel, built at
//! the first chunk, before the later pieces are known (docs/kernels.md §10).

use crate::batch::BatchOptions;
use crate::engine::{EngineFactory, EngineOutput, EngineSetup, ModelEngine};
use crate::error::KernelError;
use crate::format;
use crate::gen::{self, KernelSource, HEADER_WORDS};
use crate::pack::{self, Batch, Packer, Strategy};
use crate::setup::{setup_triangle, SetupOptions};
use crate::specialise::{Analysis, Specialisation};
use model::sim::{Config, Machine, Outcome};
use scene::render::ScreenTriangle;
use std::path::PathBuf;

/// How the kernel is generated.
#[derive(Clone, Copy, Debug)]
pub struct KernelOptions {
    /// Span-loop unrolling: iterations between awake checks (1 or 2; 2 saves ~3 of 38
    /// cycles per iteration and costs up to one extra iteration per row).
    pub unroll: u32,
    /// Iterations between awake checks in batches with long spans (0: always `unroll`;
    /// default 4, docs/kernels.md §5).
    pub unroll_long: u32,
    /// When finished cells get their next row.
    pub refill: gen::Refill,
    /// Word address of the scene data (default: after the kernel image).
    pub data_base: Option<u32>,
    /// Run the general kernel even where the scene analysis (`kernels::specialise`) would
    /// switch parts off (`--full-kernel`).
    pub full_kernel: bool,
    /// Allow kernel variants known to be incorrect (for measurements only).
    pub allow_experimental: bool,
    /// Generate the kernel for a machine with `ztie` (`gen::KernelParams::order_keys`).
    pub order_keys: bool,
}

impl Default for KernelOptions {
    fn default() -> Self {
        KernelOptions {
            unroll: 2,
            unroll_long: 4,
            refill: gen::Refill::Sync,
            data_base: None,
            full_kernel: false,
            allow_experimental: false,
            order_keys: false,
        }
    }
}

/// How the machine runs it.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// VCD of the model run (architecture.md §6 names).
    pub vcd: Option<PathBuf>,
    pub max_cycles: u64,
    /// Attribute cycles to program regions (labels) by sampling the pc every cycle.
    pub profile: bool,
    /// RTL engines: the simulation's evaluation shortcuts (`Config::rtl_eval_shortcuts`).
    pub rtl_eval_shortcuts: bool,
    /// The machine variant (docs/architecture.md §7); the source's machine by default.
    pub arch: model::arch::Arch,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            vcd: None,
            max_cycles: 4_000_000_000,
            profile: false,
            rtl_eval_shortcuts: true,
            arch: model::arch::Arch::BASE,
        }
    }
}

/// Builds the kernel for sub-pixel bits `bits`: the general one (re-entrant when
/// `chunked`), specialised to `analysis` unless chunked or `full_kernel`; with the
/// specialisation's report.
pub fn build_kernel(
    k: &KernelOptions,
    setup: &SetupOptions,
    bits: u32,
    chunked: bool,
    analysis: Option<&Analysis>,
) -> Result<(KernelSource, Specialisation), KernelError> {
    let general = gen::KernelParams {
        data_base: 0,
        unroll: k.unroll,
        unroll_long: k.unroll_long,
        refill: k.refill,
        frac_bits: setup.frac_bits,
        subpixel_bits: bits,
        reentrant: chunked,
        cell_planes: setup.cell_planes,
        order_keys: k.order_keys,
        ..gen::KernelParams::default()
    };
    let params = match analysis {
        Some(a) if !k.full_kernel && !chunked => a.params(&general),
        _ => general,
    };
    let build = |p| gen::build(k.data_base, p).map_err(|e| KernelError::Asm(e.to_string()));
    let kernel = build(&params)?;
    let g = if params == general {
        kernel.clone()
    } else {
        build(&general)?
    };
    let specialisation = Specialisation {
        specialised: !params.is_general(),
        interpolate: params.interpolate,
        features: match analysis {
            Some(a) if !params.is_general() => a.features(),
            _ => Vec::new(),
        },
        general_contexts: g.contexts_used,
        general_program_words: g.image.segments.first().map_or(0, |s| s.words.len() as u32),
    };
    Ok((kernel, specialisation))
}

/// The machine for `kernel`: a `w`×`h` Z-buffer and memory for runs of at most
/// `max_batches` batches.
pub fn engine_setup(
    kernel: KernelSource,
    (w, h): (u32, u32),
    max_batches: usize,
    run: &RunOptions,
) -> Result<EngineSetup, KernelError> {
    let data_end =
        kernel.data_base as u64 + (HEADER_WORDS + max_batches as u32 * gen::BATCH_WORDS) as u64;
    if data_end > 1 << 28 {
        return Err(KernelError::Unsupported(format!(
            "scene data needs {data_end} words of external memory (the model has at most 256 Mi)"
        )));
    }
    let cfg = Config {
        z_width: w,
        z_height: h,
        mem_words: (data_end as usize).next_power_of_two().max(1 << 20),
        max_cycles: run.max_cycles,
        fb_depth: gen::FB_DEPTH,
        rtl_eval_shortcuts: run.rtl_eval_shortcuts,
        arch: run.arch,
        ..Config::default()
    };
    Ok(EngineSetup {
        cfg,
        kernel,
        vcd: run.vcd.clone(),
        profile: run.profile,
    })
}

/// What the machine stage needs besides its engine.
#[derive(Clone, Debug)]
pub struct MachinePlan<'a> {
    pub kernel: &'a KernelOptions,
    pub run: &'a RunOptions,
    pub setup: SetupOptions,
    pub batch: BatchOptions,
    pub background: [u8; 3],
    pub size: (u32, u32),
    /// Sub-pixel bits S (the in-cell setup computes in grid units).
    pub bits: u32,
}

/// The progress hook of a render: engine name, cycles so far, triangles read so far;
/// `false` stops the render.
pub type RenderPoll<'a> = dyn FnMut(&str, u64, u64) -> bool + 'a;

/// The machine run's result over all chunks.
pub struct MachineOutput {
    pub engine: EngineOutput,
    pub kernel: KernelSource,
    pub specialisation: Specialisation,
    pub chunks: u64,
    pub batches: u64,
    /// Batches whose edges the host set up.
    pub host_batches: u64,
    /// Batches whose attribute planes the cells set up (docs/kernels.md §3.3).
    pub planes_batches: u64,
}

/// The engine once started, and what it has run.
struct Started {
    engine: Box<dyn crate::engine::KernelEngine>,
    kernel: KernelSource,
    specialisation: Specialisation,
    chunks: u64,
    batches: u64,
    host_batches: u64,
    planes_batches: u64,
}

impl Started {
    /// The engine's Z-buffer and counters, with the kernel that ran.
    fn output(mut self) -> Result<MachineOutput, KernelError> {
        Ok(MachineOutput {
            engine: self.engine.finish()?,
            kernel: self.kernel,
            specialisation: self.specialisation,
            chunks: self.chunks,
            batches: self.batches,
            host_batches: self.host_batches,
            planes_batches: self.planes_batches,
        })
    }
}

/// The machine run: chunks of batches in, one engine run each; the engine is built at
/// the first chunk.
pub struct Runner<'a, 'f> {
    plan: MachinePlan<'a>,
    factory: &'a mut EngineFactory<'f>,
    poll: &'a mut RenderPoll<'f>,
    /// Triangles read so far (for the progress hook).
    pub triangles: u64,
    started: Option<Started>,
}

impl<'a, 'f> Runner<'a, 'f> {
    pub fn new(
        plan: MachinePlan<'a>,
        factory: &'a mut EngineFactory<'f>,
        poll: &'a mut RenderPoll<'f>,
    ) -> Self {
        Runner {
            plan,
            factory,
            poll,
            triangles: 0,
            started: None,
        }
    }

    /// Batches per engine run: the last call can overshoot `chunk_batches` (the packer's
    /// open batches) and is split. Batches are independent (every piece is complete in
    /// its FB record), so any split point is fine.
    fn step(&self) -> usize {
        self.plan.batch.chunk_batches.max(2) + 64
    }

    /// Runs a full chunk (more follow).
    pub fn run(&mut self, batches: &[Box<Batch>]) -> Result<(), KernelError> {
        let mut s = match self.started.take() {
            Some(s) => s,
            None => self.start(self.step(), true, None)?,
        };
        let r = self.run_on(&mut s, batches);
        self.started = Some(s);
        r
    }

    /// Runs the last batches (the whole scene if no chunk ran: the kernel is specialised
    /// to `analysis` if they fit one run) and reads the machine out.
    pub fn finish(
        &mut self,
        last: Vec<Box<Batch>>,
        analysis: &Analysis,
    ) -> Result<MachineOutput, KernelError> {
        let mut s = match self.started.take() {
            Some(s) => s,
            None => {
                let step = self.step();
                self.start(last.len().min(step), last.len() > step, Some(analysis))?
            }
        };
        if !last.is_empty() || s.chunks == 0 {
            if let Err(e) = self.run_on(&mut s, &last) {
                self.started = Some(s); // for `partial`
                return Err(e);
            }
        }
        drop(last);
        s.output()
    }

    /// After a run stopped (the cycle limit): the machine read out as it stands, its
    /// Z-buffer holding what the kernel drew so far; `None` if no engine was started.
    pub fn partial(&mut self) -> Option<Result<MachineOutput, KernelError>> {
        self.started.take().map(Started::output)
    }

    /// Builds the kernel and the engine for runs of at most `max_batches` batches.
    fn start(
        &mut self,
        max_batches: usize,
        chunked: bool,
        analysis: Option<&Analysis>,
    ) -> Result<Started, KernelError> {
        let p = &self.plan;
        let (kernel, specialisation) = build_kernel(p.kernel, &p.setup, p.bits, chunked, analysis)?;
        let setup = engine_setup(kernel, p.size, max_batches, p.run)?;
        let engine = (self.factory)(&setup)?;
        Ok(Started {
            engine,
            kernel: setup.kernel,
            specialisation,
            chunks: 0,
            batches: 0,
            host_batches: 0,
            planes_batches: 0,
        })
    }

    /// One engine run per `step` batches; an empty scene is one run on no batches (the
    /// kernel still clears the Z-buffer to the background).
    fn run_on(&mut self, s: &mut Started, batches: &[Box<Batch>]) -> Result<(), KernelError> {
        let (clear, step) = (format::clear_word(self.plan.background), self.step());
        let (host_setup, cell_planes) = (self.plan.batch.host_setup, self.plan.setup.cell_planes);
        let triangles = self.triangles;
        let poll = &mut *self.poll;
        let empty = batches.is_empty().then_some(batches);
        for part in batches.chunks(step).chain(empty) {
            let (mut data, host, planes) = pack::data_words(part, clear, host_setup, cell_planes);
            s.host_batches += host;
            s.planes_batches += planes;
            data[2] = (s.chunks > 0) as u32;
            s.engine
                .run_chunk(&data, &mut |name: &str, c: u64| poll(name, c, triangles))?;
            s.chunks += 1;
            s.batches += part.len() as u64;
        }
        Ok(())
    }
}

/// The kernel on the model for already prepared screen triangles, in the given order (no
/// shape sort, no reference): the machine loaded with the general kernel and its data, not
/// yet run, the kernel source (for its labels) and the batches. For tests and bench.
pub fn machine_for_triangles(
    tris: &[ScreenTriangle],
    width: u32,
    height: u32,
    strategy: Strategy,
    setup: &SetupOptions,
    host_setup: bool,
) -> Result<(Machine, KernelSource, Vec<Box<Batch>>), KernelError> {
    let mut packer = Packer::new(strategy);
    for st in tris {
        packer.add(&setup_triangle(st, width, height, setup)?);
    }
    let (batches, _) = packer.finish();
    let bits = tris.first().map_or(4, |t| t.fixed.bits);
    let (kernel, _) = build_kernel(&KernelOptions::default(), setup, bits, false, None)?;
    let run = RunOptions {
        max_cycles: Config::default().max_cycles,
        ..RunOptions::default()
    };
    let es = engine_setup(kernel, (width, height), batches.len(), &run)?;
    let (data, _, _) = pack::data_words(
        &batches,
        format::clear_word([0, 0, 0]),
        host_setup,
        setup.cell_planes,
    );
    let mut engine = ModelEngine::new(&es)?;
    engine.load(&data)?;
    Ok((engine.into_machine(), es.kernel, batches))
}

/// [`machine_for_triangles`], run to the end: the Z-buffer's depths and colours.
pub fn render_triangles(
    tris: &[ScreenTriangle],
    width: u32,
    height: u32,
    strategy: Strategy,
    host_setup: bool,
) -> Result<(Vec<u16>, Vec<u32>), KernelError> {
    let (mut m, _, _) = machine_for_triangles(
        tris,
        width,
        height,
        strategy,
        &SetupOptions::default(),
        host_setup,
    )?;
    let run = m.run(200_000_000)?;
    if run.outcome == Outcome::CycleLimit {
        return Err(KernelError::CycleLimit(run.cycles));
    }
    let zb = m.module().zbuf();
    Ok((zb.depths().to_vec(), zb.colours().to_vec()))
}
