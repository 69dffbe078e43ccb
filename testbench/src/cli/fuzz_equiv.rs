//! `morpho fuzz-equiv`: random valid programs (testbench/src/randprog.rs) run in lockstep on
//! the model and the RTL; the first divergence (an engine's panic or run-time error counts as
//! one) is shrunk to a minimal program, written to DIR as `.s` + `.ctx` with VCDs of both
//! engines, and the command exits 1.

use super::CliError;
use hdl::harness::RtlModule;
use std::path::PathBuf;
use testbench::lockstep::RtlSetup;
use testbench::progress::{install_interrupt_handler, interrupted, Progress};
use testbench::randprog::{campaign, CampaignOptions, Focus};

/// Lockstep fuzzing of the RTL against the model with random programs.
///
/// Each case is a random program: contexts with every op, source, shift, predicate and
/// sleep/wake, and a TinyRISC body of broadcasts in all modes, DMA transfers, FB writes,
/// read-backs, Z-buffer writes and bounded loops; a third of them (all with --focus
/// zbuffer) Z-buffer-heavy. Prints the counts and the coverage at the end: Z writes,
/// same-pixel pairs, forwarding hits, ties, FB-interlock stalls, and the context ops and
/// mux sources never executed.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho fuzz-equiv --cases 1000 --seed 7
  morpho fuzz-equiv --cases 100 --focus zbuffer
  morpho fuzz-equiv --cases 50 --max-cycles 5000 --out build/fuzz")]
pub struct Args {
    /// Number of random programs
    #[arg(long, value_name = "N", default_value_t = 200)]
    cases: u32,

    /// Seed of the generator (same seed, same programs)
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,

    /// Cycle limit per program
    #[arg(long, value_name = "C", default_value_t = 20_000)]
    max_cycles: u64,

    /// Which programs: mixed (a third Z-buffer-heavy) or zbuffer (all)
    #[arg(long, value_enum, default_value = "mixed")]
    focus: FocusArg,

    /// Folder for the minimal failing program and its waves
    #[arg(long, value_name = "DIR", default_value = "waves")]
    out: PathBuf,

    /// RTL engines: turn off the RTL simulation's exact evaluation shortcuts (slower; checks
    /// that they change nothing)
    #[arg(long)]
    no_eval_shortcuts: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum FocusArg {
    Mixed,
    Zbuffer,
}

pub fn run(args: Args) -> Result<(), CliError> {
    if args.cases == 0 {
        return Err(CliError::Usage("--cases must be at least 1".into()));
    }
    install_interrupt_handler();
    let opts = CampaignOptions {
        cases: args.cases,
        seed: args.seed,
        max_cycles: args.max_cycles,
        out: args.out.clone(),
        focus: match args.focus {
            FocusArg::Mixed => Focus::Mixed,
            FocusArg::Zbuffer => Focus::Zbuffer,
        },
        ..CampaignOptions::default()
    };
    let bar = Progress::new(args.cases as u64, "programs", "fuzz-equiv");
    let setup: Option<RtlSetup> = args
        .no_eval_shortcuts
        .then(|| std::sync::Arc::new(|r: &mut RtlModule| r.set_eval_shortcuts(false)) as _);
    let c = campaign(
        &opts,
        setup.as_ref(),
        &|p, cycles| {
            bar.set_position(p.min(args.cases as u64));
            bar.set_message(format!("{cycles} cycles"));
        },
        &interrupted,
    );
    bar.finish();
    let divergences = c.failure.is_some() as u32;
    println!(
        "fuzz-equiv: {} programs, {} lockstep cycles, {divergences} divergences (seed {}){}",
        c.programs,
        c.cycles,
        args.seed,
        if c.stopped { ", interrupted" } else { "" }
    );
    println!("coverage: {}", c.coverage);
    match c.failure {
        None => Ok(()),
        Some(f) => {
            let mut msg = format!("minimal failing program:\n{}", f.report);
            if let Some(p) = f.file {
                msg.push_str(&format!("program: {} (+ .ctx)", p.display()));
            }
            Err(CliError::input(msg))
        }
    }
}
