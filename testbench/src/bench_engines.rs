//! `morpho bench`: the same frame of the render kernel simulated on every engine — the
//! behavioural model, the rust-hdl RTL (stepped), and the exported Verilog under Verilator
//! and Icarus — and the reference renderer's throughput, measured in one run.
//!
//! The model runs the whole frame. The three hardware engines are far slower, so they run
//! the first `cycles` cycles of the same frame, replaying a stimulus recorded from the model
//! run: per cycle the command-bus beat and the memory read data the module gets (the RTL
//! gets no TinyRISC of its own). Every hardware engine's per-cycle status outputs and memory
//! reads are checked against the model's on the way, so the figures are for the same work.
//! `verilator-frame` runs the whole frame on the exported system (TinyRISC included)
//! through the render engine's C++ harness (`crate::verilator_engine`), its cycle count and
//! final memory checked against the model's; its build is timed apart.

use crate::drive::{self, Beat};
use crate::threeway;
use eda::Testbench;
use hdl::harness::RtlModule;
use kernels::setup::SetupOptions;
use kernels::Strategy;
use model::image::{MemoryImage, Segment};
use model::sim::{state, Config, Module};
use scene::render::{RenderOptions as SceneOptions, RenderStats, Renderer};
use scene::RenderSettings;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Image size of both bench frames (small, so that the slow engines cover a useful part).
pub const FRAME_SIZE: (u32, u32) = (64, 64);

/// The targets of issue 10 (reported, never asserted in tests).
pub const TARGET_VS_VERILATOR: f64 = 20.0;
pub const TARGET_VS_RTL: f64 = 500.0;
pub const TARGET_MODEL_CYCLES_PER_S: f64 = 20e6;

/// A bench frame.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameKind {
    /// The built-in ball (icosphere level 2, 320 faces), front view
    Ball,
    /// Fill-bound: two large overlapping triangles (builtin:overlap) covering most pixels
    Fill,
}

impl FrameKind {
    pub fn scene(self) -> &'static str {
        match self {
            FrameKind::Ball => "builtin:icosphere:2",
            FrameKind::Fill => "builtin:overlap",
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Ball => "ball",
            FrameKind::Fill => "fill",
        }
    }
}

/// A simulation engine.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// The behavioural model (the whole frame)
    Model,
    /// The rust-hdl RTL module, stepped with rust_hdl simulate (the stimulus replayed)
    Rtl,
    /// The all-RTL system (rust-hdl TinyRISC + module) running the frame's image itself
    #[value(name = "rtl-system")]
    #[serde(rename = "rtl-system")]
    RtlSystem,
    /// The exported Verilog under Verilator (-fno-gate)
    Verilator,
    /// The exported Verilog under Icarus (iverilog + vvp)
    Icarus,
    /// The exported system's Verilog on the whole frame, Verilated into the render
    /// harness (`render --engine verilator`; its build timed apart)
    #[value(name = "verilator-frame")]
    #[serde(rename = "verilator-frame")]
    VerilatorFrame,
}

impl EngineKind {
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::Model => "model",
            EngineKind::Rtl => "rtl",
            EngineKind::RtlSystem => "rtl-system",
            EngineKind::Verilator => "verilator",
            EngineKind::Icarus => "icarus",
            EngineKind::VerilatorFrame => "verilator-frame",
        }
    }
}

/// A frame ready to simulate: the kernel image with its scene data and the machine
/// configuration.
pub struct Frame {
    pub kind: FrameKind,
    pub width: u32,
    pub height: u32,
    pub triangles: u64,
    pub image: MemoryImage,
    pub cfg: Config,
}

/// The frame's scene through the render front end and the machine builder of
/// `kernels::render` (front view, Gouraud, strategy 2), in the source's triangle order (no
/// shape sort).
pub fn build_frame(kind: FrameKind) -> Result<Frame, String> {
    let (w, h) = FRAME_SIZE;
    let spec = kind.scene();
    let err = |e: &dyn std::fmt::Display| format!("{spec}: {e}");
    let settings = RenderSettings {
        size: Some((w, h)),
        ..RenderSettings::default()
    };
    let mut front = settings.open(spec).map_err(|e| err(&e))?;
    let sopts = SceneOptions {
        subpixel_bits: kernels::format::subpixel_bits(w, h),
        ..SceneOptions::default()
    };
    let renderer = Renderer::new(&front.camera, &front.lighting, sopts).map_err(|e| err(&e))?;
    let mut screen = Vec::new();
    renderer
        .prepare_source(&mut front.stream, &mut RenderStats::default(), |_, st| {
            screen.extend_from_slice(st);
            Ok::<(), scene::SceneError>(())
        })
        .map_err(|e| err(&e))?;
    let (m, _, _) = kernels::machine::machine_for_triangles(
        &screen,
        w,
        h,
        Strategy::S2,
        &SetupOptions::default(),
        false,
    )
    .map_err(|e| err(&e))?;
    // The loaded memory as an image (up to its last non-zero word), to start fresh runs.
    let words = m.memory().words();
    let end = words.iter().rposition(|&x| x != 0).map_or(0, |i| i + 1);
    let image = MemoryImage {
        entry: m.risc().pc,
        segments: vec![Segment {
            addr: 0,
            words: words[..end].to_vec(),
        }],
    };
    Ok(Frame {
        kind,
        width: w,
        height: h,
        triangles: screen.len() as u64,
        image,
        cfg: *m.config(),
    })
}

/// One engine on one frame.
#[derive(Clone, Debug, Serialize)]
pub struct EngineResult {
    pub engine: EngineKind,
    /// "frame" (the whole frame) or "window" (the first `cycles` cycles).
    pub span: &'static str,
    pub cycles: u64,
    /// Host wall time of the simulation (best run for the model; for Verilator and
    /// Icarus the simulator process, including its start-up).
    pub seconds: f64,
    pub cycles_per_second: f64,
    /// The model's frame cycles/s divided by this engine's.
    pub model_ratio: f64,
    /// Verilator's C++ build or Icarus' compile (once, shared by the frames).
    pub compile_seconds: Option<f64>,
    /// Simulator start-up (a run of 0 cycles), included in `seconds`.
    pub startup_seconds: Option<f64>,
    /// verilator-frame: the harness came from the build cache (`compile_seconds` is then
    /// the export and cache lookup).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub build_cached: Option<bool>,
    /// Runs timed (model: the best is reported).
    pub runs: u32,
}

/// Everything measured on one frame.
#[derive(Clone, Debug, Serialize)]
pub struct FrameResult {
    pub frame: FrameKind,
    pub scene: &'static str,
    pub width: u32,
    pub height: u32,
    pub triangles: u64,
    /// Cycles of the whole frame (model).
    pub frame_cycles: u64,
    /// Cycles the hardware engines ran (the first ones of the frame).
    pub window_cycles: u64,
    pub engines: Vec<EngineResult>,
    /// model ÷ Verilator and model ÷ RTL (frame cycles/s over window cycles/s).
    pub model_over_verilator: Option<f64>,
    pub model_over_rtl: Option<f64>,
    /// model ÷ the all-RTL system, and the RTL module ÷ the all-RTL system.
    pub model_over_rtl_system: Option<f64>,
    pub rtl_over_rtl_system: Option<f64>,
    /// model ÷ the exported system on the whole frame (verilator-frame).
    pub model_over_verilator_frame: Option<f64>,
    /// The reference renderer (scene crate, f64) on the same frame.
    pub reference_mpixels_per_second: f64,
    pub reference_fragments: u64,
}

/// The report of `morpho bench`.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub machine: String,
    pub build: &'static str,
    pub frames: Vec<FrameResult>,
    pub targets: Targets,
}

#[derive(Clone, Debug, Serialize)]
pub struct Targets {
    pub model_over_verilator_min: f64,
    pub model_over_rtl_min: f64,
    pub model_cycles_per_second_min: f64,
    /// Per target: met on every frame measured (None: not measured).
    pub model_over_verilator_met: Option<bool>,
    pub model_over_rtl_met: Option<bool>,
    pub model_cycles_per_second_met: Option<bool>,
}

/// Options of [`run_bench`].
#[derive(Clone, Debug)]
pub struct BenchOptions {
    pub frames: Vec<FrameKind>,
    pub engines: Vec<EngineKind>,
    /// Cycles the hardware engines run.
    pub cycles: u64,
    /// Minimum host time the model (and the reference) is timed for, repeating the frame.
    pub min_model_seconds: f64,
    /// Scratch directory for the Verilog runs (`None`: a fresh one under the temp dir).
    pub work_dir: Option<PathBuf>,
    /// The RTL's evaluation shortcuts (`--no-eval-shortcuts` turns them off).
    pub rtl_eval_shortcuts: bool,
}

/// What the hardware engines replay: per cycle the command beat and memory read data, and
/// what the model's module showed (to check the engines against).
pub struct Stimulus {
    /// The model's cycles (command, outputs, memory read).
    pub beats: Vec<Beat>,
    /// The module's inputs per cycle (`threeway::INPUTS`: the command, `mem_rdata`).
    pub vectors: Vec<Vec<u128>>,
}

impl Stimulus {
    /// Cycles recorded.
    pub fn len(&self) -> usize {
        self.beats.len()
    }
    pub fn is_empty(&self) -> bool {
        self.beats.is_empty()
    }
}

/// Run the frame's first `cycles` cycles on the model (TinyRISC + module, as
/// `Machine::step`) and record the stimulus.
pub fn record_stimulus(frame: &Frame, cycles: u64) -> Result<Stimulus, String> {
    let mut module = Module::new(&frame.cfg.module());
    let (beats, _) = threeway::record_beats(&frame.image, frame.cfg.mem_words, &mut module, cycles)
        .map_err(|e| format!("model, {e}"))?;
    Ok(Stimulus {
        vectors: threeway::stimulus_vectors(&beats),
        beats,
    })
}

/// Checks an engine's outputs in cycle `c` against the model's: `got(k)` is the value of
/// the `k`-th of [`state::STATUS_OUTPUTS`] (the status fields every engine must show as the
/// model does), `read` the address the DMA read.
fn check_cycle(
    engine: &str,
    c: usize,
    got: impl Fn(usize) -> u64,
    read: Option<u32>,
    stim: &Stimulus,
) -> Result<(), String> {
    let want = &stim.beats[c].status;
    for (k, s) in state::STATUS_OUTPUTS.iter().enumerate() {
        if got(k) != s.value(want) {
            return Err(format!(
                "{engine} disagrees with the model at cycle {c}: {} = {:#x}, model {:#x}",
                s.name,
                got(k),
                s.value(want)
            ));
        }
    }
    let model_read = stim.beats[c].read.map(|r| r.0);
    if read != model_read {
        return Err(format!(
            "{engine} disagrees with the model at cycle {c}: memory read {read:x?}, model {model_read:x?}"
        ));
    }
    Ok(())
}

/// Calls `once` at least 3 times and until `min_seconds` have passed (fewer on Ctrl-C,
/// never none); the number of calls. The first error ends it.
fn repeat_timed(
    min_seconds: f64,
    mut once: impl FnMut() -> Result<(), String>,
) -> Result<u32, String> {
    let mut runs = 0u32;
    let t_all = Instant::now();
    while runs < 3 || t_all.elapsed().as_secs_f64() < min_seconds {
        once()?;
        runs += 1;
        if crate::progress::interrupted() {
            break;
        }
    }
    Ok(runs)
}

/// The model on the first `cycles` cycles of the frame, repeated (see [`repeat_timed`]):
/// cycles run, the fastest run's seconds and the number of runs. With `must_halt`, a run
/// that does not halt is an error.
fn time_model(
    frame: &Frame,
    cycles: u64,
    must_halt: bool,
    min_seconds: f64,
) -> Result<(u64, f64, u32), String> {
    let (mut best, mut ran) = (f64::INFINITY, 0);
    let runs = repeat_timed(min_seconds, || {
        let mut m = model::sim::Machine::with_image(&frame.cfg, &frame.image)
            .map_err(|e| format!("model: {e}"))?;
        let t0 = Instant::now();
        let r = m.run(cycles).map_err(|e| format!("model: {e}"))?;
        best = best.min(t0.elapsed().as_secs_f64());
        if must_halt && !r.halted() {
            return Err(format!(
                "model: the frame did not halt in {} cycles",
                r.cycles
            ));
        }
        ran = r.cycles;
        Ok(())
    })?;
    Ok((ran, best, runs))
}

/// The model on the whole frame, repeated until `min_seconds` have passed (at least 3
/// runs): the fastest run.
pub fn time_model_frame(frame: &Frame, min_seconds: f64) -> Result<(u64, f64, u32), String> {
    time_model(frame, frame.cfg.max_cycles, true, min_seconds)
}

/// The model on the first `cycles` cycles of the frame (the hardware engines' window).
pub fn time_model_window(
    frame: &Frame,
    cycles: u64,
    min_seconds: f64,
) -> Result<(u64, f64, u32), String> {
    time_model(frame, cycles, false, min_seconds)
}

/// The RTL on the stimulus (memory reads served from it, checked every cycle).
pub fn time_rtl(
    frame: &Frame,
    stim: &Stimulus,
    progress: &crate::progress::Progress,
) -> Result<(u64, f64), String> {
    let cfg = drive::rtl_config(&frame.cfg)?;
    let mut rtl = RtlModule::new(cfg).map_err(|e| format!("RTL: {e}"))?;
    let t0 = Instant::now();
    for (c, beat) in stim.beats.iter().enumerate() {
        let mut read = None;
        let st = rtl
            .cycle(&beat.cmd, &mut |addr, we, _| {
                if we {
                    0
                } else {
                    read = Some(addr);
                    beat.rdata()
                }
            })
            .map_err(|e| format!("RTL, cycle {c}: {e}"))?;
        let got = |k: usize| state::STATUS_OUTPUTS[k].value(&st);
        check_cycle("RTL", c, got, read, stim)?;
        if c % 256 == 255 {
            progress.inc(256);
            if crate::progress::interrupted() {
                return Err("interrupted".into());
            }
        }
    }
    progress.inc(stim.len() as u64 % 256);
    Ok((stim.len() as u64, t0.elapsed().as_secs_f64()))
}

/// The all-RTL system on the frame's first `stim.len()` cycles from reset (its own TinyRISC
/// fetching from its own memory), its command, status and DMA read checked against the
/// model's every cycle.
pub fn time_rtl_system(
    frame: &Frame,
    stim: &Stimulus,
    progress: &crate::progress::Progress,
) -> Result<(u64, f64), String> {
    let cfg = drive::rtl_config(&frame.cfg)?;
    let mut sys = hdl::system_harness::RtlSystem::new(cfg, &frame.image, frame.cfg.mem_words)
        .map_err(|e| format!("RTL system: {e}"))?;
    let t0 = Instant::now();
    for (c, beat) in stim.beats.iter().enumerate() {
        sys.step()
            .map_err(|e| format!("RTL system, cycle {c}: {e}"))?;
        let last = sys.last();
        if last.cmd != beat.cmd {
            return Err(format!(
                "RTL system disagrees with the model at cycle {c}: command {:x?}, model {:x?}",
                last.cmd, beat.cmd
            ));
        }
        let got = |k: usize| state::STATUS_OUTPUTS[k].value(&last.status);
        check_cycle("RTL system", c, got, last.read, stim)?;
        if c % 256 == 255 {
            progress.inc(256);
            if crate::progress::interrupted() {
                return Err("interrupted".into());
            }
        }
    }
    progress.inc(stim.len() as u64 % 256);
    Ok((stim.len() as u64, t0.elapsed().as_secs_f64()))
}

// ---------------------------------------------------------------- Verilog engines -------

/// Outputs the testbench prints every cycle: the model's status fields
/// (`state::STATUS_OUTPUTS`), then the memory port (`threeway::OUTPUTS` but `mem_wdata`).
const TB_OUTPUTS: &[(&str, usize)] = threeway::OUTPUTS.split_last().unwrap().1;

/// Replays `stim.hex`, the cycle count given at run time (one build serves every frame and
/// the 0-cycle start-up run), printing [`TB_OUTPUTS`] before the rising edge (as the RTL
/// harness reads its status), no VCD.
fn bench_testbench() -> Testbench {
    threeway::testbench_of(TB_OUTPUTS, false)
        .sampled_before_edge()
        .with_cycles_at_run_time()
        .with_padded_hex()
}

/// Check the simulator's per-cycle outputs ([`TB_OUTPUTS`]) against the model.
fn check_verilog_output(
    engine: &str,
    outputs: &[Vec<u128>],
    stim: &Stimulus,
) -> Result<(), String> {
    let field = |name: &str| TB_OUTPUTS.iter().position(|o| o.0 == name).unwrap_or(0);
    let (addr, re, we) = (field("mem_addr"), field("mem_re"), field("mem_we"));
    for (c, v) in outputs.iter().enumerate() {
        let v: Vec<u32> = v.iter().map(|&x| x as u32).collect();
        let read = (v[re] != 0 && v[we] == 0).then_some(v[addr]);
        check_cycle(engine, c, |k| v[k] as u64, read, stim)?;
    }
    Ok(())
}

/// A compiled Verilog simulator for the frames' configuration.
pub struct VerilogSim {
    pub engine: EngineKind,
    pub compile_seconds: f64,
    build: eda::SimBuild,
}

/// Export the Verilog for `frame`'s configuration and compile it with the testbench for up
/// to `max_cycles` cycles, in `dir`.
pub fn compile_verilog(
    engine: EngineKind,
    frame: &Frame,
    max_cycles: usize,
    dir: &Path,
) -> Result<VerilogSim, String> {
    let dut = threeway::write_export(dir, &drive::rtl_config(&frame.cfg)?)?;
    let tb = bench_testbench();
    let build = match engine {
        EngineKind::Icarus => eda::build_icarus(&[&dut], &tb, max_cycles, dir),
        EngineKind::Verilator => threeway::build_verilator(&dut, &tb, max_cycles, dir, &[]),
        _ => return Err(format!("{} is not a Verilog simulator", engine.name())),
    }
    .map_err(|e| format!("{}: {e}", engine.name()))?;
    Ok(VerilogSim {
        engine,
        compile_seconds: build.build_time.as_secs_f64(),
        build,
    })
}

impl VerilogSim {
    /// Replay `stim` in `dir` (which receives stim.hex): cycles run, seconds (simulator
    /// process), start-up seconds (a 0-cycle run).
    pub fn time(&self, stim: &Stimulus, dir: &Path) -> Result<(u64, f64, f64), String> {
        let name = self.engine.name();
        let err = |e: eda::EdaError| format!("{name}: {e}");
        let startup = self.build.run(&[], dir).map_err(err)?.run_time;
        let r = self.build.run(&stim.vectors, dir).map_err(err)?;
        check_verilog_output(name, &r.outputs, stim)?;
        Ok((
            stim.len() as u64,
            r.run_time.as_secs_f64(),
            startup.as_secs_f64(),
        ))
    }
}

/// The render engine's Verilator harness for `frame`'s configuration (from the cache when
/// built before).
fn build_harness(frame: &Frame) -> Result<crate::verilator_engine::VerilatorBuild, String> {
    use crate::verilator_engine::{build, flags};
    build(&drive::rtl_config(&frame.cfg)?, &flags()).map_err(|e| format!("verilator-frame: {e}"))
}

/// The whole frame on the harness: cycles and the harness's simulation seconds (the
/// pipe's commands and the final memory dump not included). The run must halt after
/// `model_cycles` cycles with the model's final memory (the frame's stores included).
pub fn time_verilator_frame(
    frame: &Frame,
    harness: &crate::verilator_engine::VerilatorBuild,
    model_cycles: u64,
) -> Result<(u64, f64), String> {
    use crate::verilator_engine::{SimEnd, VerilatorSim};
    let err = |e: String| format!("verilator-frame: {e}");
    let mut sim = VerilatorSim::start(harness, &frame.image, frame.cfg.mem_words).map_err(err)?;
    match sim.run(frame.cfg.max_cycles).map_err(err)? {
        SimEnd::Halted(c) if c == model_cycles => {}
        SimEnd::Halted(c) => {
            return Err(err(format!(
                "halted after {c} cycles, the model after {model_cycles}"
            )))
        }
        SimEnd::Limit(c) => return Err(err(format!("no halt within {c} cycles"))),
        SimEnd::Fault(m) => return Err(err(m)),
    }
    let secs = sim.run_time.as_secs_f64();
    let got = sim.memory().map_err(err)?;
    let mut m = model::sim::Machine::with_image(&frame.cfg, &frame.image)
        .map_err(|e| format!("model: {e}"))?;
    m.run(frame.cfg.max_cycles)
        .map_err(|e| format!("model: {e}"))?;
    let want = m.memory().words();
    if let Some(a) = (0..want.len()).find(|&a| got.words()[a] != want[a]) {
        return Err(err(format!(
            "memory word {a:#x} is {:#010x}, the model's {:#010x}",
            got.words()[a],
            want[a]
        )));
    }
    Ok((model_cycles, secs))
}

// ---------------------------------------------------------------- the whole bench -------

/// The reference renderer on the frame's scene, repeated for at least `min_seconds`:
/// fragments (covered pixels) per second of its render time, and fragments per frame.
pub fn time_reference(kind: FrameKind, min_seconds: f64) -> Result<(f64, u64), String> {
    let settings = RenderSettings {
        size: Some(FRAME_SIZE),
        options: SceneOptions {
            subpixel_bits: kernels::format::subpixel_bits(FRAME_SIZE.0, FRAME_SIZE.1),
            ..SceneOptions::default()
        },
        ..RenderSettings::default()
    };
    let (mut frags, mut secs, mut per_frame) = (0u64, 0f64, 0u64);
    repeat_timed(min_seconds, || {
        let out =
            scene::render_scene(kind.scene(), &settings).map_err(|e| format!("reference: {e}"))?;
        frags += out.stats.fragments;
        secs += out.stats.render_seconds;
        per_frame = out.stats.fragments;
        Ok(())
    })?;
    Ok((frags as f64 / secs.max(1e-9) / 1e6, per_frame))
}

/// Run the bench.
pub fn run_bench(o: &BenchOptions) -> Result<BenchReport, String> {
    let frames: Vec<Frame> = o
        .frames
        .iter()
        .map(|&k| {
            let mut f = build_frame(k)?;
            f.cfg.rtl_eval_shortcuts = o.rtl_eval_shortcuts;
            Ok::<_, String>(f)
        })
        .collect::<Result<_, _>>()?;
    let has = |e| o.engines.contains(&e);
    let hw_cycles: u64 = frames.len() as u64 * o.cycles;
    let progress = crate::progress::Progress::new(
        hw_cycles
            * o.engines
                .iter()
                .filter(|&&e| matches!(e, EngineKind::Rtl | EngineKind::RtlSystem))
                .count() as u64,
        "RTL cycles",
        "bench",
    );
    let stims: Vec<Stimulus> = frames
        .iter()
        .map(|f| record_stimulus(f, o.cycles))
        .collect::<Result<_, _>>()?;
    let work = match &o.work_dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("morpho-bench-{}", std::process::id())),
    };
    // One simulator build per Verilog engine serves every frame (same configuration).
    let same_cfg = frames.windows(2).all(|w| {
        (w[0].width, w[0].height, w[0].cfg.fb_depth) == (w[1].width, w[1].height, w[1].cfg.fb_depth)
    });
    if !same_cfg {
        return Err("bench frames must share one configuration".into());
    }
    let max_stim = stims.iter().map(|s| s.len()).max().unwrap_or(0);
    let mut sims = Vec::new();
    for e in [EngineKind::Verilator, EngineKind::Icarus] {
        if has(e) {
            if let Some(f) = frames.first() {
                progress.set_message(format!("compiling for {}", e.name()));
                sims.push(compile_verilog(e, f, max_stim, &work.join(e.name()))?);
            }
        }
    }
    let harness = match frames.first() {
        Some(f) if has(EngineKind::VerilatorFrame) => {
            progress.set_message("building the Verilator harness".to_string());
            Some(build_harness(f)?)
        }
        _ => None,
    };
    let mut results = Vec::new();
    for (f, stim) in frames.iter().zip(&stims) {
        let name = f.kind.name();
        let mut engines = Vec::new();
        progress.set_message(format!("{name}: model"));
        let (frame_cycles, secs, runs) = time_model_frame(f, o.min_model_seconds)?;
        let model_cps = frame_cycles as f64 / secs.max(1e-12);
        let row = |engine, span, cycles: u64, seconds: f64, runs| EngineResult {
            engine,
            span,
            cycles,
            seconds,
            cycles_per_second: cycles as f64 / seconds.max(1e-12),
            model_ratio: model_cps / (cycles as f64 / seconds.max(1e-12)),
            compile_seconds: None,
            startup_seconds: None,
            build_cached: None,
            runs,
        };
        if has(EngineKind::Model) {
            engines.push(row(EngineKind::Model, "frame", frame_cycles, secs, runs));
            let (c, s, r) = time_model_window(f, stim.len() as u64, o.min_model_seconds / 4.0)?;
            engines.push(row(EngineKind::Model, "window", c, s, r));
        }
        if has(EngineKind::Rtl) {
            progress.set_message(format!("{name}: rtl"));
            let (c, s) = time_rtl(f, stim, &progress)?;
            engines.push(row(EngineKind::Rtl, "window", c, s, 1));
        }
        if has(EngineKind::RtlSystem) {
            progress.set_message(format!("{name}: rtl-system"));
            let (c, s) = time_rtl_system(f, stim, &progress)?;
            engines.push(row(EngineKind::RtlSystem, "window", c, s, 1));
        }
        for sim in &sims {
            progress.set_message(format!("{name}: {}", sim.engine.name()));
            let (c, s, startup) = sim.time(stim, &work.join(sim.engine.name()).join(name))?;
            let mut r = row(sim.engine, "window", c, s, 1);
            r.compile_seconds = Some(sim.compile_seconds);
            r.startup_seconds = Some(startup);
            engines.push(r);
        }
        if let Some(h) = &harness {
            progress.set_message(format!("{name}: verilator-frame"));
            let (c, s) = time_verilator_frame(f, h, frame_cycles)?;
            let mut r = row(EngineKind::VerilatorFrame, "frame", c, s, 1);
            r.compile_seconds = Some(h.build_time.as_secs_f64());
            r.build_cached = Some(!h.compiled);
            engines.push(r);
        }
        progress.set_message(format!("{name}: reference"));
        let (mpix, frags) = time_reference(f.kind, o.min_model_seconds / 4.0)?;
        let ratio = |e| {
            engines
                .iter()
                .find(|r: &&EngineResult| r.engine == e)
                .map(|r| r.model_ratio)
        };
        results.push(FrameResult {
            frame: f.kind,
            scene: f.kind.scene(),
            width: f.width,
            height: f.height,
            triangles: f.triangles,
            frame_cycles,
            window_cycles: stim.len() as u64,
            model_over_verilator: ratio(EngineKind::Verilator),
            model_over_rtl: ratio(EngineKind::Rtl),
            model_over_rtl_system: ratio(EngineKind::RtlSystem),
            rtl_over_rtl_system: ratio(EngineKind::RtlSystem)
                .zip(ratio(EngineKind::Rtl))
                .map(|(sys, rtl)| sys / rtl),
            model_over_verilator_frame: ratio(EngineKind::VerilatorFrame),
            engines,
            reference_mpixels_per_second: mpix,
            reference_fragments: frags,
        });
    }
    progress.finish();
    if o.work_dir.is_none() {
        let _ = std::fs::remove_dir_all(&work);
    }
    let all = |v: Vec<Option<bool>>| -> Option<bool> {
        let v: Vec<bool> = v.into_iter().flatten().collect();
        (!v.is_empty()).then(|| v.iter().all(|&b| b))
    };
    let targets = Targets {
        model_over_verilator_min: TARGET_VS_VERILATOR,
        model_over_rtl_min: TARGET_VS_RTL,
        model_cycles_per_second_min: TARGET_MODEL_CYCLES_PER_S,
        model_over_verilator_met: all(results
            .iter()
            .map(|r| r.model_over_verilator.map(|x| x >= TARGET_VS_VERILATOR))
            .collect()),
        model_over_rtl_met: all(results
            .iter()
            .map(|r| r.model_over_rtl.map(|x| x >= TARGET_VS_RTL))
            .collect()),
        model_cycles_per_second_met: all(results
            .iter()
            .map(|r| {
                r.engines
                    .iter()
                    .find(|e| e.engine == EngineKind::Model && e.span == "frame")
                    .map(|e| e.cycles_per_second >= TARGET_MODEL_CYCLES_PER_S)
            })
            .collect()),
    };
    Ok(BenchReport {
        machine: machine_description(),
        build: if cfg!(debug_assertions) {
            "debug (use --release for real figures)"
        } else {
            "release"
        },
        frames: results,
        targets,
    })
}

/// CPU model and core count of the host.
pub fn machine_description() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores")
}

fn si(x: f64) -> String {
    if x >= 1e6 {
        format!("{:.2} M", x / 1e6)
    } else if x >= 1e3 {
        format!("{:.2} k", x / 1e3)
    } else {
        format!("{x:.1} ")
    }
}

fn mark(met: Option<bool>) -> &'static str {
    match met {
        Some(true) => "met",
        Some(false) => "MISSED",
        None => "not measured",
    }
}

impl BenchReport {
    /// The tables `morpho bench` prints.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "machine: {}; build: {}", self.machine, self.build);
        for f in &self.frames {
            let _ = writeln!(
                s,
                "\nframe {}: {} at {}x{}, {} triangles, {} cycles; hardware engines on its first {} cycles",
                f.frame.name(),
                f.scene,
                f.width,
                f.height,
                f.triangles,
                f.frame_cycles,
                f.window_cycles
            );
            let _ = writeln!(
                s,
                "{:<15} {:<7} {:>9} {:>10} {:>12} {:>12} {:>10}",
                "engine", "span", "cycles", "wall s", "cycles/s", "model/this", "compile s"
            );
            for e in &f.engines {
                let _ = writeln!(
                    s,
                    "{:<15} {:<7} {:>9} {:>10.4} {:>12} {:>11.1}x {:>10}",
                    e.engine.name(),
                    e.span,
                    e.cycles,
                    e.seconds,
                    si(e.cycles_per_second),
                    e.model_ratio,
                    e.compile_seconds
                        .map_or(String::new(), |c| match e.build_cached {
                            Some(true) => format!("{c:.1} (cached)"),
                            _ => format!("{c:.1}"),
                        })
                );
            }
            if let Some(r) = f.model_over_verilator {
                let _ = writeln!(
                    s,
                    "model/Verilator = {r:.1}x (target >= {TARGET_VS_VERILATOR}x: {})",
                    mark(Some(r >= TARGET_VS_VERILATOR))
                );
            }
            if let Some(r) = f.model_over_verilator_frame {
                let _ = writeln!(
                    s,
                    "model/Verilator on the whole frame (exported system, render harness) = {r:.1}x"
                );
            }
            if let Some(r) = f.model_over_rtl {
                let _ = writeln!(
                    s,
                    "model/RTL = {r:.0}x (target >= {TARGET_VS_RTL}x: {})",
                    mark(Some(r >= TARGET_VS_RTL))
                );
            }
            if let Some(r) = f.model_over_rtl_system {
                let _ = write!(s, "model/RTL system = {r:.0}x");
                if let Some(q) = f.rtl_over_rtl_system {
                    let _ = write!(s, "; the RTL module driven by the model's TinyRISC is {q:.2}x the all-RTL system");
                }
                let _ = writeln!(s);
            }
            if let Some(m) = f
                .engines
                .iter()
                .find(|e| e.engine == EngineKind::Model && e.span == "frame")
            {
                let _ = writeln!(
                    s,
                    "model: {}cycles/s (target >= {}cycles/s: {})",
                    si(m.cycles_per_second),
                    si(TARGET_MODEL_CYCLES_PER_S),
                    mark(Some(m.cycles_per_second >= TARGET_MODEL_CYCLES_PER_S))
                );
            }
            let _ = writeln!(
                s,
                "reference renderer: {:.1} Mpixel/s ({} fragments per frame)",
                f.reference_mpixels_per_second, f.reference_fragments
            );
        }
        let t = &self.targets;
        let _ = writeln!(
            s,
            "\ntargets: model/Verilator >= {}x {}; model/RTL >= {}x {}; model >= {}cycles/s {}",
            t.model_over_verilator_min,
            mark(t.model_over_verilator_met),
            t.model_over_rtl_min,
            mark(t.model_over_rtl_met),
            si(t.model_cycles_per_second_min),
            mark(t.model_cycles_per_second_met)
        );
        s
    }
}

/// Minimum time a bench measurement is repeated for by default.
pub const DEFAULT_MIN_SECONDS: Duration = Duration::from_secs(1);

#[cfg(test)]
mod tests {
    use super::*;

    /// The replayed stimulus is the model's beats, one 33-digit line per cycle: valid,
    /// instr, rs, rt, mem_rdata (leading zeros kept).
    #[test]
    fn stimulus_hex_is_one_fixed_width_line_per_model_cycle() {
        let frame = build_frame(FrameKind::Fill).unwrap();
        let stim = record_stimulus(&frame, 300).unwrap();
        assert_eq!(stim.len(), 300);
        let hex = bench_testbench().stimulus_hex(&stim.vectors).unwrap();
        let want: String = stim
            .beats
            .iter()
            .map(|b| {
                let c = &b.cmd;
                format!(
                    "{:x}{:08x}{:08x}{:08x}{:08x}\n",
                    c.valid as u8,
                    c.instr,
                    c.rs,
                    c.rt,
                    b.rdata()
                )
            })
            .collect();
        assert_eq!(hex, want);
        assert!(stim.beats.iter().any(|b| !b.cmd.valid), "idle beats");
        assert!(stim.beats.iter().any(|b| b.read.is_some()), "DMA reads");
    }
}
