//! `morpho fuzz-equiv`: random valid programs (testbench/src/randprog.rs, randrisc.rs) run in
//! lockstep on the model and the RTL (the module lockstep, and the system lockstep for
//! --focus risc and every fourth case of the others); the first divergence (an engine's panic or run-time error counts as
//! one) is shrunk to a minimal program, written to DIR as `.s` + `.ctx` with VCDs of both
//! engines, and the command exits 1.

use super::CliError;
use hdl::harness::RtlModule;
use hdl::system_harness::RtlSystem;
use std::path::PathBuf;
use testbench::lockstep::RtlSetup;
use testbench::progress::{install_interrupt_handler, interrupted, Progress};
use testbench::randprog::{campaign_with, CampaignOptions, Engines, Focus, Setups};
use testbench::system_lockstep::SystemSetup;

/// Lockstep fuzzing of the RTL against the model with random programs.
///
/// Each case is a random program: contexts with every op, source, shift, predicate and
/// sleep/wake, and a TinyRISC body of broadcasts in all modes, DMA transfers, FB writes,
/// read-backs, Z-buffer writes and bounded loops; half of them (all with --focus
/// zbuffer) Z-buffer-heavy. With --focus risc, TinyRISC sequences among them (ALU ops with
/// every hazard, branches taken and not, jal/jr, lw/sw around DMA, load-use) run under the
/// system lockstep, the model's machine against the all-RTL system (TinyRISC pc,
/// registers, issue and stalls compared every cycle); every fourth case of the other
/// focuses runs there too (--engines). Prints the counts and the coverage at the end: Z writes,
/// same-pixel pairs, forwarding hits, ties, FB-interlock stalls, and the context ops and
/// mux sources never executed.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho fuzz-equiv --cases 1000 --seed 7
  morpho fuzz-equiv --cases 100 --focus zbuffer
  morpho fuzz-equiv --cases 100 --focus risc
  morpho fuzz-equiv --cases 50 --max-cycles 5000 --out build/fuzz")]
pub struct Args {
    /// Number of random programs
    #[arg(long, value_name = "N", default_value_t = 200,
          value_parser = clap::value_parser!(u32).range(1..))]
    cases: u32,

    /// Seed of the generator (same seed, same programs)
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,

    /// Cycle limit per program
    #[arg(long, value_name = "C", default_value_t = 20_000)]
    max_cycles: u64,

    /// Which programs: mixed (half Z-buffer-heavy), zbuffer (all) or risc (TinyRISC
    /// sequences, on the system lockstep)
    #[arg(long, value_enum, default_value = "mixed")]
    focus: FocusArg,

    /// Which lockstep: module (the model's TinyRISC drives both modules), system (the
    /// model's machine against the all-RTL system) or mixed (every fourth case on the
    /// system); default: system for --focus risc, else mixed
    #[arg(long, value_enum)]
    engines: Option<EnginesArg>,

    /// Folder for the minimal failing program and its waves
    #[arg(long, value_name = "DIR", default_value = "waves")]
    out: PathBuf,

    /// RTL engines: turn off the RTL simulation's exact evaluation shortcuts (slower; checks
    /// that they change nothing)
    #[arg(long)]
    no_eval_shortcuts: bool,

    /// Check only the cases i (from 0) with i % N == K−1, of the same programs as the
    /// unsharded run; merge the shards' --json with `morpho merge`
    #[arg(long, value_name = "K/N", value_parser = super::merge::parse_shard)]
    shard: Option<super::merge::Shard>,

    /// Write the counts, coverage and any failure as JSON to FILE (`-`: stdout, the text
    /// then on stderr); with --shard, in the envelope `morpho merge` reads
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,

    /// Machine variant: base (the source's machine) or extensions joined by + (fastclear, ztie);
    /// docs/architecture.md §7
    #[arg(long, value_name = "VARIANT", default_value = "base", value_parser = super::parse_arch)]
    arch: model::arch::Arch,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum FocusArg {
    Mixed,
    Zbuffer,
    Risc,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum EnginesArg {
    Module,
    System,
    Mixed,
}

pub fn run(args: Args) -> Result<(), CliError> {
    install_interrupt_handler();
    let opts = CampaignOptions {
        cases: args.cases,
        seed: args.seed,
        max_cycles: args.max_cycles,
        out: args.out.clone(),
        focus: match args.focus {
            FocusArg::Mixed => Focus::Mixed,
            FocusArg::Zbuffer => Focus::Zbuffer,
            FocusArg::Risc => Focus::Risc,
        },
        engines: match (args.engines, args.focus) {
            (Some(EnginesArg::Module), _) => Engines::Module,
            (Some(EnginesArg::System), _) | (None, FocusArg::Risc) => Engines::System,
            (Some(EnginesArg::Mixed), _) | (None, _) => Engines::SystemEvery(4),
        },
        shard: args.shard.map(|s| s.split()),
        arch: args.arch,
        ..CampaignOptions::default()
    };
    let bar = Progress::new(args.cases as u64, "programs", "fuzz-equiv");
    let setup: Option<RtlSetup> = args
        .no_eval_shortcuts
        .then(|| std::sync::Arc::new(|r: &mut RtlModule| r.set_eval_shortcuts(false)) as _);
    let system_setup: Option<SystemSetup> = args
        .no_eval_shortcuts
        .then(|| std::sync::Arc::new(|r: &mut RtlSystem| r.set_eval_shortcuts(false)) as _);
    let setups = Setups {
        module: setup.as_ref(),
        system: system_setup.as_ref(),
    };
    let c = campaign_with(
        &opts,
        setups,
        &|p, cycles| {
            bar.set_position(p.min(args.cases as u64));
            bar.set_message(format!("{cycles} cycles"));
        },
        &interrupted,
    );
    bar.finish();
    let divergences = c.failure.is_some() as u32;
    let text = format!(
        "fuzz-equiv: {} programs, {} lockstep cycles, {divergences} divergences (seed {}{}){}\n\
         coverage: {}\n",
        c.programs,
        c.cycles,
        args.seed,
        match args.arch.is_base() {
            true => String::new(),
            false => format!(", arch {}", args.arch),
        },
        if c.stopped { ", interrupted" } else { "" },
        c.coverage
    );
    if let Some(p) = &args.json {
        let result = report_json(&args, &c);
        let v = match args.shard {
            Some(sh) => super::merge::envelope("fuzz-equiv", sh, &[], result),
            None => result,
        };
        let j = serde_json::to_string_pretty(&v).map_err(|e| CliError::Internal(e.to_string()))?;
        super::write_output(Some(p), (j + "\n").as_bytes())?;
    }
    super::write_summary(args.json.as_deref().is_some_and(super::is_stdout), &text)?;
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

/// The campaign as JSON: counts, the coverage counters, the failures' reports.
fn report_json(args: &Args, c: &testbench::randprog::Campaign) -> serde_json::Value {
    let v = &c.coverage;
    serde_json::json!({
        "seed": args.seed,
        "arch": args.arch.to_string(),
        "programs": c.programs,
        "cycles": c.cycles,
        "divergences": c.failure.is_some() as u32,
        "stopped": c.stopped,
        "coverage": {
            "broadcasts": v.broadcasts, "fb_broadcasts": v.fb_broadcasts,
            "fb_line_writes": v.fb_line_writes, "executed": v.executed,
            "predicated_off": v.predicated_off, "slept": v.slept, "woken": v.woken,
            "dma_words": v.dma_words, "z_writes": v.z_writes, "z_rejects": v.z_rejects,
            "z_clears": v.z_clears, "z_same_pixel": v.z_same_pixel,
            "z_forward_hits": v.z_forward_hits, "z_ties": v.z_ties,
            "fb_interlock_stalls": v.fb_interlock_stalls,
            "ops": v.ops.to_vec(), "a_sources": v.a_sources.to_vec(),
            "b_sources": v.b_sources.to_vec(),
        },
        "failures": c.failure.iter().map(|f| f.report.clone()).collect::<Vec<_>>(),
    })
}
