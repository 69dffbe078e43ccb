//! `morpho run`: run a memory image to `halt` (or to the cycle limit) and print a summary.

use super::{create_parent, write_output, CliError};
use model::image::MemoryImage;
use model::sim::{run_image_until, Config, ModuleConfig, Outcome, SimError};
use std::path::PathBuf;
use testbench::progress::{install_interrupt_handler, interrupted, Progress};

/// The engine that runs the image.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// The behavioural model (fast; the executable spec).
    Model,
    /// The all-RTL system: hdl's TinyRISC driving hdl's reconfigurable module, the model
    /// takes no part (slow: thousands of cycles per second).
    Rtl,
    /// hdl's reconfigurable module driven by the model's TinyRISC (faster than rtl).
    RtlModule,
    /// The model and the all-RTL system in lockstep: the TinyRISC's pc, registers, issue and
    /// stalls and all of the module's architectural state compared after every cycle; the
    /// first divergence, or an engine's panic or run-time error, stops the run (exit 1) and
    /// writes VCDs of both engines into waves/.
    Lockstep,
    /// As lockstep, but the RTL module alone, driven by the model's TinyRISC (faster; the
    /// TinyRISC is not cross-checked).
    LockstepModule,
    /// The exported Verilog of the whole system, Verilated into our C++ harness (cached in
    /// target/verilator-cache; the first build takes minutes); module counters not computed.
    Verilator,
}

/// Run a memory image (hex or binary, as written by `morpho asm`) on an engine.
///
/// Prints the cycle count, the final TinyRISC registers and counters: contexts executed,
/// DMA words, Z-buffer writes and rejects, idle and sleeping cell-cycles. A program that does
/// not halt within --max-cycles stops there with a message and exit status 1. A progress bar
/// (cycles of --max-cycles) shows on a terminal; Ctrl-C stops at a cycle boundary, closes the
/// VCD (it ends with the state there), prints the report and exits with status 130.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho run build/sample.hex
  morpho run build/k.hex --max-cycles 1000000 --vcd waves/run.vcd --json")]
pub struct Args {
    /// Memory image file (hex text or binary)
    #[arg(value_name = "IMAGE")]
    image: PathBuf,

    /// Engine to run on
    #[arg(long, value_enum, default_value_t = Engine::Model)]
    engine: Engine,

    /// Stop after this many cycles if the program has not halted
    #[arg(long, value_name = "N", default_value_t = 100_000_000)]
    max_cycles: u64,

    /// Stream a VCD waveform of the architectural signals (docs/architecture.md §6)
    #[arg(long, value_name = "FILE")]
    vcd: Option<PathBuf>,

    /// Print the report as JSON instead of text
    #[arg(long)]
    json: bool,

    /// Lockstep: cycles before a divergence to include in its VCDs (waves/NAME.*.vcd)
    #[arg(long, value_name = "N", default_value_t = 200)]
    vcd_window: u64,

    /// Z-buffer size WxH
    #[arg(long, value_name = "WxH", default_value = "64x64", value_parser = parse_size)]
    zbuffer: (u32, u32),

    /// External memory size in 32-bit words
    #[arg(long, value_name = "WORDS", default_value_t = 1 << 20)]
    mem_words: usize,

    /// RTL engines: turn off the RTL simulation's exact evaluation shortcuts (slower; checks
    /// that they change nothing)
    #[arg(long)]
    no_eval_shortcuts: bool,

    /// Machine variant: base (the source's machine) or extensions joined by + (fastclear, ztie);
    /// docs/architecture.md §7
    #[arg(long, value_name = "VARIANT", default_value = "base", value_parser = super::parse_arch)]
    arch: model::arch::Arch,
}

/// `WxH`, each side within the Z-buffer's limit (the model's [`ModuleConfig::z_side_error`]).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = super::split_pair(s, "WxH (e.g. 64x64)")?;
    let num = |t: &str| {
        let v = t
            .trim()
            .parse::<u32>()
            .map_err(|_| format!("expected WxH with whole numbers (e.g. 64x64), found '{s}'"))?;
        match ModuleConfig::z_side_error(v) {
            Some(e) => Err(format!("{s}: {e}")),
            None => Ok(v),
        }
    };
    Ok((num(w)?, num(h)?))
}

fn run_lockstep(
    args: &Args,
    image: &MemoryImage,
    cfg: &Config,
    path: &str,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<model::sim::RunReport, CliError> {
    use testbench::lockstep::{run_lockstep_until, LockstepError, Verdict, WaveOptions};
    use testbench::system_lockstep::run_system_lockstep_until;
    if args.vcd.is_some() {
        return Err(CliError::Usage(
            "--vcd is for the model, rtl and rtl-module engines; lockstep writes waves/ on a \
             divergence (see --vcd-window)"
                .into(),
        ));
    }
    let name = args
        .image
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "lockstep".into());
    let waves = WaveOptions {
        dir: PathBuf::from("waves"),
        name,
        window: args.vcd_window,
    };
    let verdict = match args.engine {
        Engine::LockstepModule => run_lockstep_until(image, cfg, None, Some(&waves), keep_going),
        _ => run_system_lockstep_until(image, cfg, Some(&waves), keep_going),
    };
    match verdict {
        Ok(Verdict::Agree(r)) => Ok(r),
        Ok(Verdict::Diverged(d)) => Err(CliError::input(format!("{path}: {d}"))),
        Err(LockstepError::Input(e)) => Err(CliError::input(format!("{path}: {e}"))),
        Err(e) => Err(CliError::Internal(format!("{path}: {e}"))),
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    let path = args.image.display().to_string();
    let image = MemoryImage::load(&args.image).map_err(|e| CliError::input(e.in_file(&path)))?;
    let cfg = Config {
        z_width: args.zbuffer.0,
        z_height: args.zbuffer.1,
        mem_words: args.mem_words,
        max_cycles: args.max_cycles,
        rtl_eval_shortcuts: !args.no_eval_shortcuts,
        arch: args.arch,
        ..Config::default()
    };
    cfg.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    if let Some(p) = &args.vcd {
        create_parent(p)?;
    }
    install_interrupt_handler();
    let bar = Progress::new(args.max_cycles, "cycles", "run");
    let mut keep_going = |cycles: u64| {
        bar.set_position(cycles);
        !interrupted()
    };
    let report = match args.engine {
        Engine::Model => run_image_until(&image, &cfg, args.vcd.as_deref(), &mut keep_going)
            .map_err(|e| match e {
                SimError::ImageOutOfRange { .. } => {
                    CliError::input(format!("{path}: {e} (--mem-words sets the size)"))
                }
                _ => CliError::input(format!("{path}: {e}")),
            })?,
        Engine::Rtl => testbench::render_system::run_image_system_until(
            &image,
            &cfg,
            args.vcd.as_deref(),
            &mut keep_going,
        )
        .map_err(|e| CliError::input(format!("{path}: {e}")))?,
        Engine::RtlModule => testbench::render_rtl::run_image_rtl_until(
            &image,
            &cfg,
            args.vcd.as_deref(),
            &mut keep_going,
        )
        .map_err(|e| CliError::input(format!("{path}: {e}")))?,
        Engine::Lockstep | Engine::LockstepModule => {
            run_lockstep(&args, &image, &cfg, &path, &mut keep_going)?
        }
        Engine::Verilator => {
            if args.vcd.is_some() {
                return Err(CliError::Usage(
                    "--vcd is not available with --engine verilator".into(),
                ));
            }
            testbench::verilator_engine::run_image_verilator_until(&image, &cfg, &mut keep_going)
                .map_err(|e| match e {
                    kernels::KernelError::Tool(m) => CliError::Usage(m),
                    e => CliError::input(format!("{path}: {e}")),
                })?
        }
    };
    bar.finish();
    let text = if args.json {
        serde_json::to_string_pretty(&report)
            .map_err(|e| CliError::Internal(format!("JSON: {e}")))?
            + "\n"
    } else {
        format!("{report}\n")
    };
    write_output(None, text.as_bytes())?;
    if report.outcome == Outcome::Interrupted {
        let vcd = match &args.vcd {
            Some(p) => format!("; {} is complete up to that cycle", p.display()),
            None => String::new(),
        };
        return Err(CliError::Interrupted(format!(
            "{path}: interrupted by Ctrl-C at cycle {}{vcd}",
            report.cycles
        )));
    }
    if report.outcome == Outcome::CycleLimit {
        return Err(CliError::input(format!(
            "{path}: no halt within {} cycles (raise --max-cycles if the program is meant to run longer)",
            args.max_cycles
        )));
    }
    Ok(())
}
