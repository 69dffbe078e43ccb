//! `morpho explore`: machine variants × scenes, performance against hardware cost
//! (kernels::studies::explore for the measurements, hdl::cost for the cost).

use super::{parse_strategies, write_output, CliError};
use kernels::studies::explore::{run_explore, Cost, ExploreOptions};
use model::arch::Arch;
use std::path::PathBuf;

/// Machine variants against their hardware cost: cycles, fps, /bound, cost, Pareto front.
///
/// Each variant (--arch: base, an extension such as fastclear, + combinations, or all)
/// renders each scene on the model, measured as `morpho stats` measures: cycles, fps and
/// triangles/s at --clock-mhz, fragments/cycle (without the clear), cycles over the frame's
/// bound (clear + fragments/2, or the DMA's 18 cycles per triangle), the kernel's contexts
/// and program words; and the variant's hardware cost, flip-flops and RAM bits of the
/// all-RTL system for that configuration (hdl::cost: flip-flops counted in the built
/// design, RAM bits from the memories' sizes). The Pareto front of (cycles, flip-flops +
/// RAM bits) is marked per scene (`*`, and in the SVG).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho explore builtin:icosphere:2
  morpho explore builtin:icosphere:2 builtin:icosphere:6 --arch all --size 2300x2300
  morpho explore builtin:cube --size 64x64 --json build/explore.json --svg build/explore.svg")]
pub struct Args {
    /// Scene specs (builtin:NAME or a .ply/.tri file)
    #[arg(required = true, value_name = "SCENE")]
    scenes: Vec<String>,

    /// Machine variants: all, or variants separated by commas (base,fastclear; a variant
    /// with several extensions joins them by +)
    #[arg(long, value_name = "LIST", default_value = "all", value_parser = parse_list)]
    arch: ArchList,

    /// Image size WxH
    #[arg(long, value_name = "WxH", default_value = "2300x2300", value_parser = super::run::parse_size)]
    size: (u32, u32),

    /// Clock for fps and triangles/s
    #[arg(long, value_name = "MHZ", default_value_t = 450.0)]
    clock_mhz: f64,

    /// Strategy (1 or 2)
    #[arg(long, value_name = "1|2", default_value_t = 2)]
    strategy: u32,

    #[command(flatten)]
    scene_opts: super::scene_opts::SceneOpts,

    /// Write the rows as JSON to FILE (`-`: stdout, the table then on stderr)
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,

    /// Write the cycles-against-cost plot (Pareto front marked) as SVG to FILE (`-`: stdout)
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
}

/// `--arch LIST` ([`super::parse_arch_list`]).
#[derive(Clone, Debug)]
struct ArchList(Vec<Arch>);

fn parse_list(s: &str) -> Result<ArchList, String> {
    super::parse_arch_list(s).map(ArchList)
}

/// The hardware cost of `arch` at `size` (frame-buffer depth of the kernel's machine).
fn cost(arch: &Arch, size: (u32, u32)) -> Result<Cost, String> {
    let cfg = hdl::RtlConfig {
        zbuf_width: size.0 as usize,
        zbuf_height: size.1 as usize,
        fb_depth: kernels::gen::FB_DEPTH,
        arch: *arch,
        ..Default::default()
    };
    let c = hdl::cost::hardware_cost(&cfg).map_err(|e| e.to_string())?;
    Ok(Cost {
        flip_flops: c.flip_flops,
        ram_bits: c.ram_bits,
    })
}

pub fn run(args: Args) -> Result<(), CliError> {
    let strategy = parse_strategies(&[args.strategy])?[0];
    super::check_stdout_outputs(&[
        ("--json", args.json.as_deref()),
        ("--svg", args.svg.as_deref()),
    ])?;
    let mut front = kernels::render::FrontOptions::default();
    args.scene_opts.apply(&mut front)?;
    let opts = ExploreOptions {
        scenes: args.scenes.clone(),
        archs: args.arch.0.clone(),
        size: args.size,
        clock_mhz: args.clock_mhz,
        strategy,
        front,
    };
    let size = args.size;
    let report = run_explore(&opts, &|a| cost(a, size), |r| {
        eprintln!(
            "  {} {}: {} cycles, {:.2} x bound ({:.1} s)",
            r.arch, r.scene, r.cycles, r.cycles_over_bound, r.seconds
        )
    })
    .map_err(|e| CliError::input(e.to_string()))?;
    if let Some(p) = &args.json {
        let j =
            serde_json::to_string_pretty(&report).map_err(|e| CliError::Internal(e.to_string()))?;
        write_output(Some(p), (j + "\n").as_bytes())?;
    }
    if let Some(p) = &args.svg {
        write_output(Some(p), report.svg().as_bytes())?;
    }
    let stdout_taken = [&args.json, &args.svg]
        .into_iter()
        .any(|p| p.as_deref().is_some_and(super::is_stdout));
    super::write_summary(stdout_taken, &report.table())
}
