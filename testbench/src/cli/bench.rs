//! `morpho bench`: simulator throughput measured in one run.

use super::{write_output, CliError};
use model::sim::bench_mac;

/// What to benchmark.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The behavioural model on a busy synthetic kernel: all 64 cells run MAC loops while
    /// the TinyRISC issues a broadcast every cycle.
    Model,
}

/// Measure simulated array-cycles per second of host time (use a release build).
#[derive(clap::Args, Debug)]
#[command(after_help = "Example:
  cargo run --release -p testbench --bin morpho -- bench model --cycles 5000000")]
pub struct Args {
    /// What to benchmark
    #[arg(value_enum, default_value_t = Target::Model)]
    target: Target,

    /// Simulated cycles to run
    #[arg(long, value_name = "N", default_value_t = 2_000_000)]
    cycles: u64,

    /// Print the result as JSON
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    if args.cycles == 0 {
        return Err(CliError::Usage("--cycles must be at least 1".into()));
    }
    match args.target {
        Target::Model => {
            let r = bench_mac(args.cycles);
            let text = if args.json {
                serde_json::to_string_pretty(&r)
                    .map_err(|e| CliError::Internal(format!("JSON: {e}")))?
                    + "\n"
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
    }
}
