//! `morpho render`: a scene through the rendering kernel (docs/kernels.md §7).

use super::{write_output, CliError};
use kernels::gen::Refill;
use kernels::{Engine as KEngine, KernelError, RenderOptions, Strategy};
use scene::{Projection, Shading};
use std::path::PathBuf;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// The kernel on the behavioural model
    Model,
    /// The kernel on the RTL (model TinyRISC driving hdl's RtlModule): not available yet
    Rtl,
    /// Both, in lockstep: not available yet
    Both,
    /// The scene crate's f64 reference renderer only
    Reference,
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
    #[arg(long, value_name = "WxH", value_parser = super::run::parse_size)]
    size: Option<(u32, u32)>,

    /// Projection: front|side|plan, cavalier[:VIEW], cabinet[:VIEW], perspective[:FOV[:VIEW]]
    #[arg(long, default_value = "front")]
    projection: String,

    /// Shading: gouraud or flat (the kernel interpolates per-vertex colours)
    #[arg(long, default_value = "gouraud")]
    shading: String,

    /// Write the image as PNG
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,

    /// Also write the reference image as PNG
    #[arg(long, value_name = "FILE")]
    reference_png: Option<PathBuf>,

    /// Stream a VCD of the model run (docs/architecture.md §6 names; large)
    #[arg(long, value_name = "FILE")]
    vcd: Option<PathBuf>,

    /// Write the report as JSON to FILE (`-` for stdout instead of the text summary)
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

    /// When finished cells get their next row: `sync` (the source's scheme: all cells
    /// finish their span, then all advance) or `async:K` (refill once 1/2^K of the active
    /// cells have finished, parking the others)
    #[arg(long, default_value = "sync", value_parser = parse_refill)]
    refill: Refill,

    /// Stop the model after this many cycles
    #[arg(long, value_name = "N", default_value_t = 4_000_000_000)]
    max_cycles: u64,

    /// Write the generated kernel sources (kernel.s, kernel.ctx) into DIR
    #[arg(long, value_name = "DIR")]
    dump_kernel: Option<PathBuf>,

    /// Run the general kernel, not the one specialised to the scene (docs/kernels.md §10)
    #[arg(long)]
    full_kernel: bool,

    /// Sub-pixel bits S (default: the largest safe for the size; 4 up to 2047 px)
    #[arg(long, value_name = "S")]
    subpixel_bits: Option<u32>,

    /// Interpolation fraction bits F (1..=10)
    #[arg(long, value_name = "F", default_value_t = kernels::format::F)]
    frac_bits: u32,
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
        other => CliError::input(other.to_string()),
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    let projection =
        Projection::parse(&args.projection).map_err(|e| CliError::Usage(e.to_string()))?;
    let shading = Shading::parse(&args.shading).ok_or_else(|| {
        CliError::Usage(format!(
            "unknown shading '{}' (gouraud, flat)",
            args.shading
        ))
    })?;
    if let Some(dir) = &args.dump_kernel {
        let k = kernels::gen::build(
            None,
            &kernels::gen::KernelParams {
                unroll: args.unroll,
                refill: args.refill,
                ..Default::default()
            },
        )
        .map_err(|e| CliError::Internal(e.to_string()))?;
        write_output(Some(&dir.join("kernel.s")), k.program.as_bytes())?;
        write_output(Some(&dir.join("kernel.ctx")), k.contexts.as_bytes())?;
    }
    let opts = RenderOptions {
        engine: match args.engine {
            Engine::Model => KEngine::Model,
            Engine::Rtl => KEngine::Rtl,
            Engine::Both => KEngine::Both,
            Engine::Reference => KEngine::Reference,
        },
        strategy: match args.strategy {
            StrategyArg::One => Strategy::S1,
            StrategyArg::Two => Strategy::S2,
        },
        size: args.size,
        projection,
        shading,
        vcd: args.vcd.clone(),
        max_cycles: args.max_cycles,
        unroll: args.unroll,
        refill: args.refill,
        clocks_mhz: args.clock_mhz.clone(),
        compare: !args.no_compare,
        profile: args.profile,
        sort: !args.no_sort,
        full_kernel: args.full_kernel,
        subpixel_bits: args.subpixel_bits,
        setup: kernels::SetupOptions {
            frac_bits: args.frac_bits,
            ..Default::default()
        },
        ..RenderOptions::default()
    };
    kernels::format::check_frac_bits(args.frac_bits).map_err(CliError::Usage)?;
    // Output folders first, so a long render is not lost to a missing directory.
    for p in [&args.png, &args.reference_png, &args.vcd]
        .into_iter()
        .flatten()
    {
        super::create_parent(p)?;
    }
    let out = kernels::render(&args.scene, &opts).map_err(kernel_error)?;
    if let Some(p) = &args.png {
        out.framebuffer
            .write_png(p)
            .map_err(|e| CliError::input(e.to_string()))?;
    }
    if let (Some(p), Some(r)) = (&args.reference_png, &out.reference) {
        r.write_png(p).map_err(|e| CliError::input(e.to_string()))?;
    }
    let json = || {
        serde_json::to_string_pretty(&out.report)
            .map(|s| s + "\n")
            .map_err(|e| CliError::Internal(format!("JSON: {e}")))
    };
    match args.json.as_deref() {
        Some(p) if p.as_os_str() == "-" => write_output(None, json()?.as_bytes()),
        Some(p) => {
            write_output(Some(p), json()?.as_bytes())?;
            write_output(None, out.report.summary().as_bytes())
        }
        None => write_output(None, out.report.summary().as_bytes()),
    }
}
