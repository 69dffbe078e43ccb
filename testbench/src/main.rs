//! `morpho`: the project's command-line tool.
//!
//! Each subcommand is a module under `cli/` exposing `Args` (clap) and `run(Args)`; adding
//! one is a `pub mod` line in `cli/mod.rs` and one line in the `commands!` list below.
//! Exit codes: 0 ok, 1 bad input, 2 bad usage, 3 internal error or failing external tool.

mod cli;

cli::commands! {
    Asm => asm,
    Disasm => disasm,
    ExportVerilog => export_verilog,
    Run => run,
    Bench => bench,
    Convert => convert,
    Info => info,
    Render => render,
    Stats => stats,
    Explore => explore,
    FuzzEquiv => fuzz_equiv,
    Accuracy => accuracy,
    Stiff => stiff,
    WaveDiff => wave_diff,
    Merge => merge,
    Synth => synth,
    Studio => studio,
}

fn main() -> std::process::ExitCode {
    cli::main::<Cli>()
}
