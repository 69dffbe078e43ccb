//! `morpho accuracy`: the kernel's error against the f64 reference set against its run
//! time, over strategy × sub-pixel bits × fraction bits × shading (docs/kernels.md §11).

use super::{parse_strategies, write_output, CliError};
use kernels::studies::accuracy::{run_shard as run_grid, Grid};
use kernels::{KernelError, RenderOptions};
use scene::Shading;
use std::path::PathBuf;

/// The kernel's error against the f64 reference set against its cycles, Pareto front.
///
/// Error against run time: for each configuration (strategy 1/2 × S = finest, −1, −2 ×
/// F = 10, 7, 4 × Gouraud/flat), the PSNR, max abs error per channel, % pixels differing,
/// depth error (max / mean, depth units), coverage mismatches against the f64 reference
/// at the finest safe S and the same shading; simulated cycles and model wall time; and
/// the Pareto front of (cycles, PSNR). Also the specialised kernel's contexts and cycles
/// against the general kernel's, per scene.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho accuracy builtin:icosphere:2
  morpho accuracy builtin:icosphere:2 builtin:cube --size 128x128 --svg build/accuracy.svg --json build/accuracy.json
  morpho accuracy builtin:triangle --frac-bits 10,8,6,4,2 --strategies 2")]
pub struct Args {
    /// Scene specs (builtin:NAME or a .ply/.tri file)
    #[arg(required = true, value_name = "SCENE")]
    scenes: Vec<String>,

    /// Image size WxH (default 256x256; the grid renders each scene 2·3·3·2 = 36 times)
    #[arg(long, value_name = "WxH", default_value = "256x256", value_parser = super::run::parse_size)]
    size: (u32, u32),

    /// Strategies
    #[arg(long, value_name = "1,2", value_delimiter = ',', default_value = "1,2")]
    strategies: Vec<u32>,

    /// Sub-pixel bits below the finest safe S (0 = finest)
    #[arg(
        long,
        value_name = "D,…",
        value_delimiter = ',',
        default_value = "0,1,2"
    )]
    subpixel_drops: Vec<u32>,

    /// Interpolation fraction bits F (1..=10)
    #[arg(
        long,
        value_name = "F,…",
        value_delimiter = ',',
        default_value = "10,7,4"
    )]
    frac_bits: Vec<u32>,

    /// Shading modes (gouraud, flat)
    #[arg(
        long,
        value_name = "MODE,…",
        value_delimiter = ',',
        default_value = "gouraud,flat"
    )]
    shading: Vec<String>,

    /// Who sets up the attribute planes (host, cells: docs/kernels.md §3.3)
    #[arg(
        long,
        value_name = "WHO,…",
        value_delimiter = ',',
        default_value = "host"
    )]
    planes: Vec<String>,

    #[command(flatten)]
    scene_opts: super::scene_opts::SceneOpts,

    /// Run only the cases i (each configuration, then each specialisation measurement,
    /// scene by scene, from 0) with i % N == K−1; merge the shards' --json with `morpho
    /// merge` (which also marks the Pareto front over all of them)
    #[arg(long, value_name = "K/N", value_parser = super::merge::parse_shard)]
    shard: Option<super::merge::Shard>,

    /// Write the rows as JSON to FILE (`-`: stdout, the table then on stderr)
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,

    /// Write the error-vs-cycles plot (Pareto front marked) as SVG to FILE (`-`: stdout)
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
}

fn kernel_error(e: KernelError) -> CliError {
    match e {
        KernelError::Asm(m) => CliError::Internal(m),
        KernelError::Sim(e) => CliError::Internal(format!("simulation: {e}")),
        other => CliError::input(other.to_string()),
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    let strategies = parse_strategies(&args.strategies)?;
    let shadings = args
        .shading
        .iter()
        .map(|s| match Shading::parse(s) {
            Some(Shading::Phong) | None => Err(CliError::Usage(format!(
                "shading '{s}': gouraud or flat (Phong is reference-only)"
            ))),
            Some(sh) => Ok(sh),
        })
        .collect::<Result<Vec<_>, _>>()?;
    for &f in &args.frac_bits {
        kernels::format::check_frac_bits(f).map_err(CliError::Usage)?;
    }
    let planes = args
        .planes
        .iter()
        .map(|p| match p.as_str() {
            "host" => Ok(false),
            "cells" => Ok(true),
            _ => Err(CliError::Usage(format!("planes '{p}': host or cells"))),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let grid = Grid {
        strategies,
        subpixel_drops: args.subpixel_drops.clone(),
        frac_bits: args.frac_bits.clone(),
        shadings,
        planes,
    };
    super::check_stdout_outputs(&[
        ("--json", args.json.as_deref()),
        ("--svg", args.svg.as_deref()),
    ])?;
    let mut base = RenderOptions::default();
    args.scene_opts.apply(&mut base.front)?;
    base.front.size = Some(args.size);
    let total = args.scenes.len()
        * grid.strategies.len()
        * grid.subpixel_drops.len()
        * grid.frac_bits.len()
        * grid.shadings.len()
        * grid.planes.len();
    let bar = testbench::progress::Progress::new(total as u64, "configurations", "accuracy");
    let shard = args.shard.map(|s| s.split());
    let report = run_grid(&args.scenes, &base, &grid, shard, |done, _| {
        bar.set_position(done as u64);
    })
    .map_err(kernel_error)?;
    bar.finish();
    if let Some(p) = &args.json {
        let rep = serde_json::to_value(&report).map_err(|e| CliError::Internal(e.to_string()))?;
        let v = match args.shard {
            Some(sh) => super::merge::envelope(
                "accuracy",
                sh,
                &[
                    ("rows", &report.row_cases),
                    ("specialisation", &report.specialisation_cases),
                ],
                rep,
            ),
            None => rep,
        };
        let j = serde_json::to_string_pretty(&v).map_err(|e| CliError::Internal(e.to_string()))?;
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
