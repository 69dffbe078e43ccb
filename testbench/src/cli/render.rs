//! `morpho render`: a scene through the rendering kernel (docs/kernels.md §7).

use super::{write_output, CliError};
use kernels::batch::BatchOptions;
use kernels::gen::Refill;
use kernels::machine::{KernelOptions, RunOptions};
use kernels::render::{FrontOptions, ReportOptions};
use kernels::{Engine as KEngine, KernelError, RenderOptions, Strategy};
use scene::Shading;
use std::path::{Path, PathBuf};
use testbench::icarus_engine::IcarusEngine;
use testbench::lockstep::WaveOptions;
use testbench::progress::{self, Progress};
use testbench::render_lockstep::LockstepEngine;
use testbench::render_rtl::{BothEngine, RtlEngine, RtlSide};
use testbench::render_system::{SystemEngine, SystemLockstepEngine};
use testbench::verilator_engine::VerilatorEngine;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// The kernel on the behavioural model
    Model,
    /// The kernel on the all-RTL system: hdl's TinyRISC driving hdl's reconfigurable module,
    /// the model takes no part (rates in docs/performance.md)
    Rtl,
    /// The kernel on hdl's reconfigurable module driven by the model's TinyRISC (faster
    /// than rtl; the TinyRISC is the model's)
    RtlModule,
    /// The model and the all-RTL system on the same data; fails unless image, Z-buffer,
    /// cycles and end state (TinyRISC registers, memory, CM, FB) match; the RTL stops one
    /// cycle after the model's halt
    Both,
    /// The model and the all-RTL system in per-cycle lockstep (the TinyRISC's pc,
    /// registers, issue and stalls and every block of the module compared every cycle, at
    /// RTL speed); the first divergence, or an engine's panic or run-time error, stops the
    /// render (exit 1) with its report and VCDs of both engines around it in waves/
    Lockstep,
    /// As lockstep, but the RTL module alone, driven by the model's TinyRISC (faster; the
    /// TinyRISC is not cross-checked)
    LockstepModule,
    /// The kernel on the exported Verilog of the whole system (`morpho export-verilog`),
    /// compiled by Verilator into our C++ harness (cached in target/verilator-cache; the
    /// first build takes minutes); the module's counters are not computed
    Verilator,
    /// The model and the Verilator build on the same data; fails unless image, Z-buffer,
    /// cycles and end state (TinyRISC registers, memory, CM, FB) match, as `both`
    BothVerilator,
    /// The kernel on the exported Verilog of the whole system under Icarus Verilog
    /// (iverilog + vvp; compiled once, cached in target/icarus-cache): the same memory
    /// image, chunks and read-back as verilator, a few hundred cycles/s, so small frames
    /// only; the module's counters are not computed
    Icarus,
    /// The model and the system under Icarus on the same data; fails unless image,
    /// Z-buffer, cycles and end state match, as `both`
    BothIcarus,
    /// The scene crate's f64 reference renderer only
    Reference,
}

impl Engine {
    /// Runs RTL.
    fn rtl(self) -> bool {
        !matches!(self, Engine::Model | Engine::Reference)
    }
    fn lockstep(self) -> bool {
        matches!(self, Engine::Lockstep | Engine::LockstepModule)
    }
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrategyArg {
    /// Half a triangle per cell, 32 in flight; a pair of cells sends together
    #[value(name = "1")]
    One,
    /// One whole triangle per cell, 64 in flight
    #[value(name = "2")]
    Two,
}

/// Render a scene with the MorphoSys kernel and compare it with the reference renderer.
///
/// The host projects, lights and snaps the triangles (scene crate), sets them up into
/// trapezoid pieces and streams them in batches of 64 cells through the frame buffer; the
/// cells walk edges and spans and send pixels to the two-port Z-buffer, which is read back
/// for --png. Prints cycles, fps and triangles/s at --clock-mhz, fragments per cycle,
/// Z-port use, cell-cycle classes, contexts used and the error against the reference.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho render builtin:icosphere:2 --size 256x256 --png ball.png
  morpho render bunny.ply --strategy 1 --size 1024x1024 --json report.json
  morpho render builtin:overlap --engine reference --png ref.png")]
pub struct Args {
    /// Scene: PLY, .tri or builtin:… (see `morpho info`)
    #[arg(value_name = "SCENE")]
    scene: String,

    #[arg(long, value_enum, default_value_t = Engine::Model)]
    engine: Engine,

    /// Kernel strategy
    #[arg(long, value_enum, default_value_t = StrategyArg::Two)]
    strategy: StrategyArg,

    /// Image size WxH (default: the scene's viewport, else 1024x1024)
    #[arg(long, value_name = "WxH", value_parser = parse_viewport)]
    size: Option<(u32, u32)>,

    /// Shading: gouraud or flat on every engine (the kernel interpolates per-vertex
    /// colours); phong (per-pixel lighting) with --engine reference only
    #[arg(long, default_value = "gouraud")]
    shading: String,

    #[command(flatten)]
    scene_opts: super::scene_opts::SceneOpts,

    /// Write the image as PNG (`-`: stdout)
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,

    /// Also write the reference image as PNG (`-`: stdout)
    #[arg(long, value_name = "FILE")]
    reference_png: Option<PathBuf>,

    /// Write the Z-buffer as a 16-bit grey PNG: round(depth·65535), nearer brighter, the
    /// cleared background black (`-`: stdout)
    #[arg(long, value_name = "FILE")]
    depth_png: Option<PathBuf>,

    /// Exit 1 when nothing is drawn (the warning is printed either way)
    #[arg(long)]
    strict: bool,

    /// Stream a VCD of the run (docs/architecture.md §6 names; large). With --engine both:
    /// two files, FILE with .model.vcd and .rtl.vcd extensions
    #[arg(long, value_name = "FILE")]
    vcd: Option<PathBuf>,

    /// Lockstep: cycles before a divergence to include in its VCDs (waves/SCENE.*.vcd)
    #[arg(long, value_name = "N", default_value_t = 200)]
    vcd_window: u64,

    /// Write the report as JSON to FILE (`-`: stdout, the text summary then on stderr)
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,

    /// Clocks for fps and triangles/s
    #[arg(
        long,
        value_name = "MHZ",
        value_delimiter = ',',
        default_value = "450,100"
    )]
    clock_mhz: Vec<f64>,

    /// Keep the scene's triangle order (default: sort each window by shape)
    #[arg(long)]
    no_sort: bool,

    /// Skip the reference render and the error report
    #[arg(long)]
    no_compare: bool,

    /// Attribute cycles to program regions (slower)
    #[arg(long)]
    profile: bool,

    /// Span-loop iterations between awake checks (1 or 2)
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=2))]
    unroll: u32,

    /// Span-loop iterations between awake checks in batches with long spans (0: as
    /// `--unroll`)
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(0..=8))]
    unroll_long: u32,

    /// When finished cells get their next row: `sync` (the source's scheme: all cells
    /// finish their span, then all advance) or `async:K` (refill once 1/2^K of the active
    /// cells have finished, parking the others)
    #[arg(long, default_value = "sync", value_parser = parse_refill)]
    refill: Refill,

    /// Stop the kernel after this many cycles (over all chunks); the image and report are
    /// then written as they stand, marked partial, and the exit status is 1
    #[arg(long, value_name = "N", default_value_t = 4_000_000_000)]
    max_cycles: u64,

    /// Batches per kernel run: larger scenes render in chunks of this many, the Z-buffer
    /// kept between them (bounded memory; each extra chunk adds a re-entry's cycles)
    #[arg(long, value_name = "N", default_value_t = kernels::render::CHUNK_BATCHES as u64,
          value_parser = clap::value_parser!(u64).range(2..=1 << 20))]
    chunk_batches: u64,

    /// Write the generated kernel sources (kernel.s, kernel.ctx, setup.ctx) into DIR
    #[arg(long, value_name = "DIR")]
    dump_kernel: Option<PathBuf>,

    /// Run the general kernel, not the one specialised to the scene (docs/kernels.md §10)
    #[arg(long)]
    full_kernel: bool,

    /// Send every batch with the host's edge setup instead of the cells' (docs/kernels.md §3.1)
    #[arg(long)]
    host_setup: bool,

    /// Let the cells also set up the attribute planes (depth and colour gradients and bases,
    /// docs/kernels.md §3.3); batches whose pieces they cannot set up keep the host's
    #[arg(long)]
    cell_planes: bool,

    /// Sub-pixel bits S (1..=16 and safe for the size; default: the largest safe, 4 up to
    /// 2047 px)
    #[arg(long, value_name = "S", value_parser = clap::value_parser!(u32).range(1..=16))]
    subpixel_bits: Option<u32>,

    /// Interpolation fraction bits F (1..=10)
    #[arg(long, value_name = "F", default_value_t = kernels::format::F,
          value_parser = clap::value_parser!(u32).range(1..=10))]
    frac_bits: u32,

    /// Tiles: triangle halves are cut into pieces of at most WIDTH pixels by about ROWS
    /// rows (taller for narrow halves), batched by shape, so that the 64 cells stay
    /// equally busy; `off` keeps halves whole (docs/kernels.md §3.2) [default: 512x4]
    #[arg(long, value_name = "WxR|off", value_parser = parse_tile)]
    tile: Option<Tile>,

    /// Array cycles of work a tile gets at least (narrow halves get taller tiles)
    #[arg(long, value_name = "CYCLES", default_value_t = kernels::SetupOptions::default().tile_work,
          value_parser = clap::value_parser!(u32).range(0..=1 << 24))]
    tile_work: u32,

    /// RTL engines: turn off the RTL simulation's exact evaluation shortcuts (slower; checks
    /// that they change nothing)
    #[arg(long)]
    no_eval_shortcuts: bool,

    /// Machine variant: base (the source's machine) or extensions joined by + (fastclear, ztie);
    /// docs/architecture.md §7
    #[arg(long, value_name = "VARIANT", default_value = "base", value_parser = super::parse_arch)]
    arch: model::arch::Arch,
}

/// `--tile`: a tile size or no tiling.
#[derive(Clone, Copy, Debug)]
enum Tile {
    Off,
    Size(u32, u32),
}

/// `WxR` of a tile, or `off`. At most 2048 (the setup's exact range); at least 16 pixels
/// wide, which bounds a triangle's pieces (all held at once while it is set up) to W·H/16
/// (a 4096² frame: 1 Mi pieces, ~80 MB), where narrower tiles would only add row steps.
fn parse_tile(s: &str) -> Result<Tile, String> {
    if s == "off" {
        return Ok(Tile::Off);
    }
    let (w, r) = super::split_pair(s, "WIDTHxROWS (e.g. 512x4) or off")?;
    let num = |t: &str, min: u32| match t.trim().parse::<u32>() {
        Ok(v) if (min..=2048).contains(&v) => Ok(v),
        _ => Err(format!(
            "tile side '{t}' must be an integer in {min}..=2048 (in '{s}')"
        )),
    };
    Ok(Tile::Size(num(w, 16)?, num(r, 1)?))
}

/// `WxH` within the hardware's viewport (the same limit the engines check).
fn parse_viewport(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = super::split_pair(s, "WxH (e.g. 256x256)")?;
    let num = |t: &str| {
        t.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{t}' is not a number (in '{s}')"))
    };
    let (w, h) = (num(w)?, num(h)?);
    kernels::render::check_viewport(w, h).map_err(|e| e.to_string())?;
    Ok((w, h))
}

fn parse_refill(s: &str) -> Result<Refill, String> {
    match s {
        "sync" => Ok(Refill::Sync),
        _ => s
            .strip_prefix("async:")
            .and_then(|k| k.parse::<u32>().ok())
            .filter(|k| (1..=6).contains(k))
            .map(Refill::Async)
            .ok_or_else(|| format!("expected sync or async:K with K in 1..=6, found '{s}'")),
    }
}

fn kernel_error(e: KernelError) -> CliError {
    match e {
        KernelError::Asm(m) => CliError::Internal(m),
        KernelError::Sim(e) => CliError::Internal(format!("simulation: {e}")),
        KernelError::Mismatch(m) => CliError::Internal(format!("model and RTL differ: {m}")),
        KernelError::Engine(m) => CliError::Internal(m),
        KernelError::Tool(m) => CliError::Usage(m),
        // As `morpho run --engine lockstep`: a divergence is a finding, exit 1.
        KernelError::Diverged(m) => CliError::input(m),
        other => CliError::input(other.to_string()),
    }
}

/// Options that only some engines take.
fn check_engine_options(args: &Args) -> Result<(), CliError> {
    if args.profile && args.engine.rtl() {
        return Err(CliError::Usage(
            "--profile attributes model cycles: use it with --engine model".into(),
        ));
    }
    if args.vcd.is_some() && args.engine.lockstep() {
        return Err(CliError::Usage(
            "--vcd is for the model, rtl, rtl-module and both engines; lockstep writes waves/ on a \
             divergence (see --vcd-window)"
                .into(),
        ));
    }
    Ok(())
}

/// Where `--engine lockstep` writes a divergence's VCDs: waves/SCENE.{model,rtl}.vcd, the
/// scene's name with anything but letters, digits, `-` and `_` made `-`.
fn divergence_waves(args: &Args) -> WaveOptions {
    let stem = Path::new(&args.scene)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    let name = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    WaveOptions {
        dir: PathBuf::from("waves"),
        name,
        window: args.vcd_window,
    }
}

/// `x.vcd` → `x.model.vcd` and `x.rtl.vcd` (for --engine both).
fn split_vcd(p: &Path) -> (PathBuf, PathBuf) {
    let stem = p
        .file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned();
    let ext = p
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "vcd".into());
    (
        p.with_file_name(format!("{stem}.model.{ext}")),
        p.with_file_name(format!("{stem}.rtl.{ext}")),
    )
}

/// Tiles, F and cell planes from the arguments.
fn setup_options(args: &Args) -> kernels::SetupOptions {
    let base = match args.tile {
        Some(Tile::Off) => kernels::SetupOptions::untiled(),
        Some(Tile::Size(w, r)) => kernels::SetupOptions {
            max_width: w,
            tile_rows: r,
            ..Default::default()
        },
        None => kernels::SetupOptions::default(),
    };
    kernels::SetupOptions {
        frac_bits: args.frac_bits,
        tile_work: args.tile_work,
        cell_planes: args.cell_planes,
        ..base
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    let shading = parse_shading(&args)?;
    let mut opts = render_options(&args, shading);
    args.scene_opts.apply(&mut opts.front)?;
    kernels::format::check_frac_bits(args.frac_bits).map_err(CliError::Usage)?;
    check_engine_options(&args)?;
    check_subpixel_bits(&args)?;
    check_outputs(&args)?;
    if let Some(dir) = &args.dump_kernel {
        dump_kernel(&args, dir)?;
    }
    // Output folders first, so a long render is not lost to a missing directory.
    for p in [&args.png, &args.reference_png, &args.depth_png, &args.vcd]
        .into_iter()
        .flatten()
    {
        super::create_parent(p)?;
    }
    let vcds = match (&args.vcd, args.engine) {
        (Some(p), Engine::Both) => {
            let (m, r) = split_vcd(p);
            vec![m, r]
        }
        (Some(p), Engine::Model | Engine::Rtl | Engine::RtlModule) => vec![p.clone()],
        _ => Vec::new(),
    };
    let waves = divergence_waves(&args);
    progress::install_interrupt_handler();
    let bar = Progress::spinner("cycles", "render");
    let engine = args.engine;
    let mut factory = |setup: &kernels::engine::EngineSetup| -> Result<Box<dyn kernels::engine::KernelEngine>, KernelError> {
        if engine.rtl() {
            bar.set_message("building the RTL");
        }
        Ok(match engine {
            Engine::Rtl => Box::new(<SystemEngine as RtlSide>::new(setup)?),
            Engine::RtlModule => Box::new(RtlEngine::new(setup)?),
            Engine::Lockstep => Box::new(SystemLockstepEngine::with_waves(setup, Some(waves.clone()))?),
            Engine::LockstepModule => Box::new(LockstepEngine::new(setup, None, Some(waves.clone()))?),
            Engine::Both => Box::new(BothEngine::<SystemEngine>::new(
                setup,
                vcds.first().cloned(),
                vcds.get(1).cloned(),
            )?),
            Engine::Verilator => Box::new(VerilatorEngine::with_readback(setup, false)?),
            Engine::BothVerilator => Box::new(BothEngine::<VerilatorEngine>::new(setup, None, None)?),
            Engine::Icarus => Box::new(IcarusEngine::with_readback(setup, false)?),
            Engine::BothIcarus => Box::new(BothEngine::<IcarusEngine>::new(setup, None, None)?),
            Engine::Model | Engine::Reference => Box::new(kernels::engine::ModelEngine::new(setup)?),
        })
    };
    let mut poll = |name: &str, cycles: u64, triangles: u64| {
        bar.set_position(cycles);
        bar.set_message(format!("{name} ({triangles} triangles read)"));
        !progress::interrupted()
    };
    let out = kernels::render::render_with(&args.scene, &opts, &mut factory, &mut poll);
    bar.finish();
    let out = match out {
        Err(KernelError::Interrupted(cycles)) => {
            let closed = if vcds.is_empty() {
                String::new()
            } else {
                let names: Vec<String> = vcds.iter().map(|p| p.display().to_string()).collect();
                format!("; VCD closed: {}", names.join(", "))
            };
            eprintln!("interrupted after {cycles} cycles{closed}");
            std::process::exit(130);
        }
        r => r.map_err(kernel_error)?,
    };
    write_results(&args, &out, &vcds)
}

/// `--shading`: the kernel engines shade per vertex (Gouraud, flat); Phong is the
/// reference's alone.
fn parse_shading(args: &Args) -> Result<Shading, CliError> {
    match Shading::parse(&args.shading) {
        Some(Shading::Phong) if args.engine != Engine::Reference => Err(CliError::Usage(
            "--shading phong: per-pixel lighting is the reference's alone (--engine \
             reference); the kernel engines shade per vertex (gouraud, flat)"
                .into(),
        )),
        Some(s) => Ok(s),
        None => Err(CliError::Usage(format!(
            "unknown shading '{}' (gouraud, flat; phong with --engine reference)",
            args.shading
        ))),
    }
}

/// `--subpixel-bits` against the safe range of the image size (the scene's viewport when
/// no --size: the scene is opened for it).
fn check_subpixel_bits(args: &Args) -> Result<(), CliError> {
    let Some(bits) = args.subpixel_bits else {
        return Ok(());
    };
    let (w, h) = match args.size {
        Some(size) => size,
        None => kernels::specialise::scene_size(&args.scene, None).map_err(kernel_error)?,
    };
    kernels::format::check_subpixel_bits(Some(bits), w, h)
        .map(|_| ())
        .map_err(|m| CliError::Usage(format!("--subpixel-bits {bits}: {m}")))
}

/// At most one output on stdout; images named .png; `--vcd` to a file.
fn check_outputs(args: &Args) -> Result<(), CliError> {
    super::check_stdout_outputs(&[
        ("--png", args.png.as_deref()),
        ("--reference-png", args.reference_png.as_deref()),
        ("--depth-png", args.depth_png.as_deref()),
        ("--json", args.json.as_deref()),
    ])?;
    for (option, p) in [
        ("--png", &args.png),
        ("--reference-png", &args.reference_png),
        ("--depth-png", &args.depth_png),
    ] {
        if let Some(p) = p {
            super::check_png_name(option, p)?;
        }
    }
    if args.vcd.as_deref().is_some_and(super::is_stdout) {
        return Err(CliError::Usage(
            "--vcd -: a VCD is streamed to a file during the run; name one".into(),
        ));
    }
    if args.reference_png.is_some() && args.no_compare && args.engine != Engine::Reference {
        return Err(CliError::Usage(
            "--reference-png needs the reference render, which --no-compare skips".into(),
        ));
    }
    Ok(())
}

/// A PNG (colour or depth) to a file or stdout.
fn write_png(
    p: &Path,
    encode: impl FnOnce(&mut Vec<u8>) -> scene::Result<()>,
) -> Result<(), CliError> {
    let mut bytes = Vec::new();
    encode(&mut bytes).map_err(|e| CliError::Internal(e.to_string()))?;
    write_output(Some(p), &bytes)
}

/// The images asked for.
fn write_images(args: &Args, out: &kernels::RenderOutput) -> Result<(), CliError> {
    if let Some(p) = &args.png {
        write_png(p, |w| out.framebuffer.encode_png(w))?;
    }
    if let (Some(p), Some(r)) = (&args.reference_png, &out.reference) {
        write_png(p, |w| r.encode_png(w))?;
    }
    if let Some(p) = &args.depth_png {
        write_png(p, |w| out.framebuffer.encode_depth_png(w))?;
    }
    Ok(())
}

/// The images, the JSON or summary, the warnings and the closing messages.
fn write_results(
    args: &Args,
    out: &kernels::RenderOutput,
    vcds: &[PathBuf],
) -> Result<(), CliError> {
    write_images(args, out)?;
    let json = || {
        serde_json::to_string_pretty(&out.report)
            .map(|s| s + "\n")
            .map_err(|e| CliError::Internal(format!("JSON: {e}")))
    };
    // Keep stdout pure data when an output took it.
    let json_stdout = [&args.json, &args.png, &args.reference_png, &args.depth_png]
        .into_iter()
        .any(|p| p.as_deref().is_some_and(super::is_stdout));
    if let Some(p) = args.json.as_deref() {
        write_output(Some(p), json()?.as_bytes())?;
    }
    if !args.json.as_deref().is_some_and(super::is_stdout) {
        super::write_summary(json_stdout, &out.report.summary())?;
    }
    for w in &out.report.warnings {
        eprintln!("warning: {w}");
    }
    let both = matches!(
        args.engine,
        Engine::Both | Engine::BothVerilator | Engine::BothIcarus
    );
    if both || args.engine.lockstep() {
        // Reaching here means the engines agreed.
        let k = out.report.kernel.as_ref().map(|k| k.cycles).unwrap_or(0);
        let msg = if let Some(sim) = match args.engine {
            Engine::BothVerilator => Some("the Verilated system"),
            Engine::BothIcarus => Some("the system under Icarus"),
            _ => None,
        } {
            format!(
                "model and {sim} agree: identical image, Z-buffer and cycle count ({k} \
                 cycles); the same TinyRISC registers, memory, context memory and frame \
                 buffer at the end of every kernel run"
            )
        } else if args.engine == Engine::Both {
            format!(
                "model and RTL agree: identical image, Z-buffer and cycle count ({k} cycles); \
                 the same TinyRISC registers, memory, context memory and frame buffer at the \
                 end of every kernel run"
            )
        } else if args.engine == Engine::Lockstep {
            format!(
                "model and all-RTL system agree in lockstep: TinyRISC and every block, every \
                 cycle ({k} cycles)"
            )
        } else {
            format!("model and RTL agree in lockstep: every block, every cycle ({k} cycles)")
        };
        // Keep stdout pure JSON with `--json -`.
        if json_stdout {
            eprintln!("{msg}");
        } else {
            write_output(None, format!("{msg}\n").as_bytes())?;
        }
    }
    if !vcds.is_empty() {
        let names: Vec<String> = vcds.iter().map(|p| p.display().to_string()).collect();
        let msg = format!("VCD written: {}", names.join(", "));
        if json_stdout {
            eprintln!("{msg}");
        } else {
            write_output(None, format!("{msg}\n").as_bytes())?;
        }
    }
    if let Some(p) = &out.report.partial {
        return Err(CliError::input(format!(
            "the kernel did not halt within {} cycles (raise --max-cycles): the image and \
             the report written are partial",
            p.cycle_limit
        )));
    }
    let nothing = out.report.warnings.iter().any(|w| w.starts_with("nothing"));
    if args.strict && nothing {
        return Err(CliError::input("--strict: nothing was drawn"));
    }
    Ok(())
}

/// `--dump-kernel DIR`: the general kernel's program and context texts.
fn dump_kernel(args: &Args, dir: &Path) -> Result<(), CliError> {
    let k = kernels::gen::build(
        None,
        &kernels::gen::KernelParams {
            unroll: args.unroll,
            unroll_long: args.unroll_long,
            refill: args.refill,
            cell_planes: args.cell_planes,
            ..Default::default()
        },
    )
    .map_err(|e| CliError::Internal(e.to_string()))?;
    write_output(Some(&dir.join("kernel.s")), k.program.as_bytes())?;
    write_output(Some(&dir.join("kernel.ctx")), k.contexts.as_bytes())?;
    write_output(Some(&dir.join("setup.ctx")), k.setup_contexts.as_bytes())?;
    for (i, text) in k.plane_contexts.iter().enumerate() {
        write_output(Some(&dir.join(format!("planes{i}.ctx"))), text.as_bytes())?;
    }
    Ok(())
}

/// The render options, stage by stage, from the arguments.
fn render_options(args: &Args, shading: Shading) -> RenderOptions {
    RenderOptions {
        engine: match args.engine {
            Engine::Model => KEngine::Model,
            Engine::Rtl => KEngine::Rtl,
            Engine::RtlModule => KEngine::RtlModule,
            Engine::Both => KEngine::Both,
            Engine::Lockstep => KEngine::Lockstep,
            Engine::LockstepModule => KEngine::LockstepModule,
            Engine::Verilator => KEngine::Verilator,
            Engine::BothVerilator => KEngine::BothVerilator,
            Engine::Icarus => KEngine::Icarus,
            Engine::BothIcarus => KEngine::BothIcarus,
            Engine::Reference => KEngine::Reference,
        },
        front: FrontOptions {
            size: args.size,
            shading,
            subpixel_bits: args.subpixel_bits,
            ..FrontOptions::default()
        },
        setup: setup_options(args),
        batch: BatchOptions {
            strategy: match args.strategy {
                StrategyArg::One => Strategy::S1,
                StrategyArg::Two => Strategy::S2,
            },
            sort: !args.no_sort,
            chunk_batches: args.chunk_batches as usize,
            host_setup: args.host_setup,
        },
        kernel: KernelOptions {
            unroll: args.unroll,
            unroll_long: args.unroll_long,
            refill: args.refill,
            full_kernel: args.full_kernel,
            ..KernelOptions::default()
        },
        run: RunOptions {
            vcd: args.vcd.clone(),
            max_cycles: args.max_cycles,
            profile: args.profile,
            rtl_eval_shortcuts: !args.no_eval_shortcuts,
            arch: args.arch,
        },
        report: ReportOptions {
            compare: !args.no_compare,
            clocks_mhz: args.clock_mhz.clone(),
            ..ReportOptions::default()
        },
    }
}
