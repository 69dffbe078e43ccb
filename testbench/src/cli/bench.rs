//! `morpho bench`: simulator throughput measured in one run.

use super::{write_output, CliError};
use model::sim::bench_mac;
use std::path::PathBuf;
use testbench::bench_engines::{run_bench, BenchOptions, EngineKind, FrameKind};

/// What to benchmark besides the frames.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Only the behavioural model on a busy synthetic kernel: all 64 cells run MAC loops
    /// while the TinyRISC issues a broadcast every cycle.
    Model,
    /// Only the render kernel's fill rate on the model: fragments/cycle on fill-bound
    /// frames against the 1.6 target, tiled and untiled, both strategies (--size)
    Fill,
}

/// Measure simulated cycles per second of host time (use a release build).
///
/// Without a target: the render kernel on small frames on every engine — the behavioural
/// model (whole frame), the rust-hdl RTL (stepped), and the exported Verilog under
/// Verilator (-fno-gate) and Icarus. The slow engines run the frame's first --cycles cycles,
/// replaying the command beats and memory reads recorded from the model, and are checked
/// against the model every cycle. Prints per frame: cycles, wall time, cycles/s, the model's
/// speed-up over each engine, the targets (model >= 20x Verilator, >= 500x RTL, >= 20 M
/// cycles/s), and the reference renderer's Mpixel/s. Verilator's C++ build is timed apart.
/// `--engines ...,verilator-frame` adds the whole frame on the exported system (TinyRISC
/// included) through `render --engine verilator`'s harness, checked against the model's
/// cycles and final memory (its build, cached, is reported apart).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  cargo run --release -p testbench --bin morpho -- bench
  cargo run --release -p testbench --bin morpho -- bench --engines model,rtl --cycles 20000 --json
  cargo run --release -p testbench --bin morpho -- bench --engines model,rtl-system,verilator-frame --frames ball
  cargo run --release -p testbench --bin morpho -- bench model --cycles 5000000
  cargo run --release -p testbench --bin morpho -- bench fill --size 2300x2300")]
pub struct Args {
    /// `model`: only the synthetic MAC kernel on the model (no frames)
    #[arg(value_enum)]
    target: Option<Target>,

    /// Simulated cycles: of the MAC kernel, or that the RTL, Verilator and Icarus run per
    /// frame [default: 2000000 for `model`, 4000 for frames]
    #[arg(long, value_name = "N")]
    cycles: Option<u64>,

    /// Frames to simulate (64x64 each)
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [FrameKind::Ball, FrameKind::Fill])]
    frames: Vec<FrameKind>,

    /// Engines to run
    #[arg(long, value_enum, value_delimiter = ',',
          default_values_t = [EngineKind::Model, EngineKind::Rtl, EngineKind::RtlSystem, EngineKind::Verilator, EngineKind::Icarus])]
    engines: Vec<EngineKind>,

    /// Repeat the model (and the reference renderer) for at least this long, best run counts
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    min_seconds: f64,

    /// Keep the Verilog, testbench, stimulus and simulator builds in DIR
    #[arg(long, value_name = "DIR")]
    work_dir: Option<PathBuf>,

    /// Frame size for `fill`
    #[arg(long, value_name = "WxH", default_value = "2300x2300", value_parser = super::run::parse_size)]
    size: (u32, u32),

    /// Print the result as JSON
    #[arg(long)]
    json: bool,

    /// RTL engines: turn off the RTL simulation's exact evaluation shortcuts (slower; checks
    /// that they change nothing)
    #[arg(long)]
    no_eval_shortcuts: bool,
}

fn to_json<T: serde::Serialize>(r: &T) -> Result<String, CliError> {
    Ok(
        serde_json::to_string_pretty(r).map_err(|e| CliError::Internal(format!("JSON: {e}")))?
            + "\n",
    )
}

pub fn run(args: Args) -> Result<(), CliError> {
    if args.cycles == Some(0) {
        return Err(CliError::Usage("--cycles must be at least 1".into()));
    }
    if !(args.min_seconds >= 0.0 && args.min_seconds <= 3600.0) {
        return Err(CliError::Usage(
            "--min-seconds must be within 0..=3600".into(),
        ));
    }
    match args.target {
        Some(Target::Model) => {
            let r = bench_mac(args.cycles.unwrap_or(2_000_000));
            let text = if args.json {
                to_json(&r)?
            } else {
                format!(
                    "model, MAC kernel: {} cycles in {:.3} s = {:.2} M array-cycles/s \
                     ({} broadcasts, {} cell-contexts{})\n",
                    r.cycles,
                    r.seconds,
                    r.cycles_per_second / 1e6,
                    r.broadcasts,
                    r.cell_contexts,
                    if cfg!(debug_assertions) {
                        "; debug build: use --release for real figures"
                    } else {
                        ""
                    }
                )
            };
            write_output(None, text.as_bytes())
        }
        Some(Target::Fill) => {
            let o = kernels::studies::stats::FillOptions {
                size: args.size,
                ..Default::default()
            };
            kernels::render::check_viewport(o.size.0, o.size.1)
                .map_err(|e| CliError::Usage(e.to_string()))?;
            let frames = kernels::studies::stats::FILL_FRAMES.len()
                + kernels::studies::stats::FILL_CONTEXT_FRAMES.len();
            let p = testbench::progress::Progress::new(
                (frames * o.strategies.len()) as u64,
                "frames",
                "fill rate",
            );
            let rows = kernels::studies::stats::run_fill(&o, |r| {
                p.inc(1);
                p.set_message(format!(
                    "{} S{}: {:.3} fragments/cycle",
                    r.scene,
                    r.strategy.number(),
                    r.fragments_per_cycle_no_clear
                ))
            })
            .map_err(|e| CliError::Internal(e.to_string()))?;
            p.finish();
            let text = if args.json {
                to_json(&rows)?
            } else {
                kernels::studies::stats::fill_table(&rows, &o)
            };
            write_output(None, text.as_bytes())
        }
        None => {
            if args.frames.is_empty() || args.engines.is_empty() {
                return Err(CliError::Usage(
                    "--frames and --engines need at least one".into(),
                ));
            }
            testbench::progress::install_interrupt_handler();
            let mut frames = args.frames.clone();
            frames.dedup();
            let opts = BenchOptions {
                frames,
                engines: args.engines.clone(),
                cycles: args.cycles.unwrap_or(4000),
                min_model_seconds: args.min_seconds,
                work_dir: args.work_dir.clone(),
                rtl_eval_shortcuts: !args.no_eval_shortcuts,
            };
            // Everything that fails here is a simulator or tool failure (the inputs are built in).
            let r = run_bench(&opts).map_err(CliError::Internal)?;
            let text = if args.json { to_json(&r)? } else { r.table() };
            write_output(None, text.as_bytes())
        }
    }
}
