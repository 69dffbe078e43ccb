//! `morpho stats`: the source's results (SOURCE.md §6) next to the kernel's, on icospheres
//! of matched triangle counts and on any meshes given.

use super::{parse_strategies, write_output, CliError};
use kernels::studies::stats::{run_stats, table, StatsOptions};

/// The source's results table next to the kernel's (fps, triangles/s, fragments/cycle).
///
/// Compare the kernel with the source's table: fps and triangles/s at --clock-mhz, plus
/// fragments/cycle and cycles/triangle, for strategies 1 and 2.
///
/// Icosphere level 2 is the source's ball (320 triangles); level 6 (81,920) stands for the
/// bunny/horse class, level 8 (1,310,720) for the happy buddha / thorax class. Each level
/// and strategy is one model run; at 2300x2300 level 6 takes seconds, level 8 about 20 s.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho stats
  morpho stats --size 1024x1024 --levels 2,4,6 --json stats.json
  morpho stats --levels 2,6,8          # the 1.09 M-triangle class too
  morpho stats bunny.ply horse.ply     # real meshes, matched to the source's rows by name")]
pub struct Args {
    /// Meshes to measure too (PLY, .tri or builtin:…): each is compared with the source
    /// mesh its file name names (bunny.ply, happy_buddha.tri, …), else with the source
    /// meshes of its triangle-count class. Without --levels, only these are measured
    #[arg(value_name = "MESH")]
    meshes: Vec<String>,

    /// Image size WxH
    #[arg(long, value_name = "WxH", default_value = "2300x2300", value_parser = super::run::parse_size)]
    size: (u32, u32),

    /// Clock for fps and triangles/s
    #[arg(long, value_name = "MHZ", default_value_t = 450.0)]
    clock_mhz: f64,

    /// Icosphere levels to measure (20·4^N triangles) [default: 2,6 when no MESH is given]
    #[arg(long, value_name = "N,…", value_delimiter = ',')]
    levels: Option<Vec<u32>>,

    /// Strategies to measure
    #[arg(long, value_name = "1,2", value_delimiter = ',', default_value = "1,2")]
    strategies: Vec<u32>,

    /// Keep the scene's triangle order (default: sort by shape)
    #[arg(long)]
    no_sort: bool,

    /// Let the cells set up the attribute planes too (docs/kernels.md §3.3)
    #[arg(long)]
    cell_planes: bool,

    /// Machine variant: base (the source's machine) or extensions joined by + (fastclear, ztie);
    /// docs/architecture.md §7
    #[arg(long, value_name = "VARIANT", default_value = "base", value_parser = super::parse_arch)]
    arch: model::arch::Arch,

    #[command(flatten)]
    scene_opts: super::scene_opts::SceneOpts,

    /// Measure only the cases i (scene × strategy in order, from 0) with i % N == K−1;
    /// merge the shards' --json with `morpho merge`
    #[arg(long, value_name = "K/N", value_parser = super::merge::parse_shard)]
    shard: Option<super::merge::Shard>,

    /// Write the rows as JSON to FILE (`-`: stdout, the table then on stderr)
    #[arg(long, value_name = "FILE")]
    json: Option<std::path::PathBuf>,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let levels = match &args.levels {
        Some(l) => l.clone(),
        None if args.meshes.is_empty() => vec![2, 6],
        None => Vec::new(),
    };
    if let Some(l) = levels.iter().find(|&&l| l > 8) {
        return Err(CliError::Usage(format!("icosphere level {l}: at most 8")));
    }
    let strategies = parse_strategies(&args.strategies)?;
    let mut front = kernels::render::FrontOptions::default();
    args.scene_opts.apply(&mut front)?;
    let opts = StatsOptions {
        front,
        shard: args.shard.map(|s| s.split()),
        size: args.size,
        clock_mhz: args.clock_mhz,
        levels,
        meshes: args.meshes.clone(),
        strategies,
        sort: !args.no_sort,
        cell_planes: args.cell_planes,
        arch: args.arch,
        ..StatsOptions::default()
    };
    let rows = run_stats(&opts, |r| {
        eprintln!(
            "  {} strategy {}: {} cycles, {:.3} fragments/cycle ({:.1} s)",
            r.scene,
            r.strategy.number(),
            r.cycles,
            r.fragments_per_cycle,
            r.seconds
        )
    })
    .map_err(|e| CliError::input(e.to_string()))?;
    if let Some(p) = &args.json {
        let rows_json =
            serde_json::to_value(&rows).map_err(|e| CliError::Internal(e.to_string()))?;
        let v = match args.shard {
            Some(sh) => {
                let total = (opts.levels.len() + opts.meshes.len()) * opts.strategies.len();
                let cases: Vec<usize> = (0..total).filter(|&i| sh.takes(i)).collect();
                super::merge::envelope("stats", sh, &[("", &cases)], rows_json)
            }
            None => rows_json,
        };
        let j = serde_json::to_string_pretty(&v).map_err(|e| CliError::Internal(e.to_string()))?;
        write_output(Some(p), (j + "\n").as_bytes())?;
    }
    let stdout_taken = args.json.as_deref().is_some_and(super::is_stdout);
    super::write_summary(stdout_taken, &table(&rows, &opts))
}
