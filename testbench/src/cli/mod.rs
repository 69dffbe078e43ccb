//! Shared plumbing of the `morpho` subcommands: the error type and its exit codes, the
//! `commands!` macro that builds the top-level parser, and small helpers for files.

pub mod accuracy;
pub mod asm;
pub mod bench;
pub mod completions;
pub mod convert;
pub mod disasm;
pub mod explore;
pub mod export_verilog;
pub mod fuzz_equiv;
pub mod info;
pub mod merge;
pub mod render;
pub mod run;
pub mod scene_opts;
pub mod stats;
pub mod stiff;
pub mod studio;
pub mod synth;
pub mod wave_diff;

use std::io::Write as _;
use std::path::Path;
use std::process::ExitCode;

/// `--arch VARIANT`: one machine variant (`base`, `fastclear`, …; docs/architecture.md §7).
pub fn parse_arch(s: &str) -> Result<model::arch::Arch, String> {
    model::arch::Arch::parse(s)
}

/// `--arch LIST`: machine variants (`base,fastclear` or `all`).
pub fn parse_arch_list(s: &str) -> Result<Vec<model::arch::Arch>, String> {
    model::arch::Arch::parse_list(s)
}

/// Why a subcommand failed; the variant decides the exit code.
#[derive(Debug)]
pub enum CliError {
    /// Bad input (assembly errors, unreadable or malformed files): exit 1. One message per
    /// line, each printed as `error: …`.
    Input(Vec<String>),
    /// A command line clap accepted but that makes no sense: exit 2 (clap's own code).
    Usage(String),
    /// A bug, or an external tool that failed: exit 3.
    #[allow(dead_code)] // used by later subcommands (export-verilog, wave-diff, …)
    Internal(String),
    /// Stopped by Ctrl-C after cleaning up (VCD closed, partial report printed): exit 130,
    /// the shell's code for SIGINT.
    Interrupted(String),
}

impl CliError {
    pub fn input(msg: impl Into<String>) -> Self {
        CliError::Input(vec![msg.into()])
    }
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 1,
            CliError::Usage(_) => 2,
            CliError::Internal(_) => 3,
            CliError::Interrupted(_) => 130,
        }
    }
}

impl From<model::asm::AsmError> for CliError {
    fn from(e: model::asm::AsmError) -> Self {
        CliError::Input(e.diagnostics.iter().map(|d| d.to_string()).collect())
    }
}

/// `morpho --version`: the crate version and the git commit it was built from.
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (git ",
    env!("MORPHO_GIT_COMMIT"),
    ")"
);

pub const EXIT_CODES_HELP: &str = "\
Exit status:
  0    success
  1    bad input: assembly errors (printed as `error: FILE:LINE:COL: message`), unreadable or
       malformed files (binary ones: `error: FILE: byte N: message`), a run that hits
       --max-cycles (render: its partial image and report are written) or faults, a
       render that draws nothing with --strict
  2    bad usage (unknown option, missing argument, value out of range, …)
  3    internal error (a bug in morpho) or a failing external tool
  130  interrupted by Ctrl-C: the run stopped at a cycle boundary, VCD closed, report
       printed (a second Ctrl-C aborts at once, also 130)";

/// Build the `Command` enum and its dispatcher from `Variant => module` lines; each module
/// provides `Args` (with a doc comment: the subcommand's help) and `run(Args)`.
macro_rules! commands {
    ($($variant:ident => $module:ident),* $(,)?) => {
        /// MorphoSys (8x8 RC array + TinyRISC) rebuilt as a cycle-level model and as RTL:
        /// render scenes with its scanline kernel, run, compare and fuzz the two engines,
        /// assemble and disassemble kernels, export Verilog.
        #[derive(clap::Parser)]
        #[command(name = "morpho", version = cli::VERSION, after_help = cli::EXIT_CODES_HELP)]
        struct Cli {
            #[command(subcommand)]
            command: Command,
        }

        #[derive(clap::Subcommand)]
        enum Command {
            $( $variant(cli::$module::Args), )*
            Completions(cli::completions::Args),
            Man(cli::completions::ManArgs),
        }

        impl cli::Dispatch for Cli {
            fn dispatch(self) -> Result<(), cli::CliError> {
                match self.command {
                    $( Command::$variant(args) => cli::$module::run(args), )*
                    Command::Completions(args) => cli::completions::run(args),
                    Command::Man(args) => cli::completions::man(args),
                }
            }
        }

        /// The whole command line, as `morpho completions` and `morpho man` describe it.
        pub fn command() -> clap::Command {
            <Cli as clap::CommandFactory>::command()
        }
    };
}
pub(crate) use commands;

/// A parsed command line that can run itself.
pub trait Dispatch {
    fn dispatch(self) -> Result<(), CliError>;
}

/// Parse, run, print errors, map to an exit code. A panic is reported as an internal error
/// (exit 3) instead of a backtrace.
pub fn main<C: clap::Parser + Dispatch>() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("error: internal error (a bug in morpho): {msg}{at}");
    }));
    // Exits 2 on usage errors, 0 for --help/--version. Negative numbers are values, so
    // that `--frac-bits -6` is told its range rather than that `-6` is an unknown flag.
    let cmd = C::command().mut_subcommands(|s| s.allow_negative_numbers(true));
    let cli = C::from_arg_matches(&cmd.get_matches()).unwrap_or_else(|e| e.exit());
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| cli.dispatch()));
    let err = match result {
        Ok(Ok(())) => return ExitCode::SUCCESS,
        Ok(Err(e)) => e,
        Err(_) => return ExitCode::from(3),
    };
    let mut stderr = std::io::stderr().lock();
    match &err {
        CliError::Input(lines) => {
            for l in lines {
                let _ = writeln!(stderr, "error: {l}");
            }
        }
        CliError::Usage(m) => {
            let _ = writeln!(stderr, "error: {m}\n\nFor more information, try '--help'.");
        }
        CliError::Internal(m) => {
            let _ = writeln!(stderr, "error: {m}");
        }
        CliError::Interrupted(m) => {
            let _ = writeln!(stderr, "{m}");
        }
    }
    ExitCode::from(err.exit_code())
}

/// Read a text file, naming it in the error; invalid UTF-8 is reported where it starts.
pub fn read_text(path: &Path) -> Result<String, CliError> {
    let bytes = std::fs::read(path)
        .map_err(|e| CliError::input(format!("{}: cannot read: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let before = &bytes[..at];
        let line = 1 + before.iter().filter(|b| **b == b'\n').count();
        let start = before
            .iter()
            .rposition(|b| *b == b'\n')
            .map_or(0, |i| i + 1);
        // Columns count characters, as the assemblers' do; the prefix is valid UTF-8.
        let col = 1 + String::from_utf8_lossy(&before[start..]).chars().count();
        CliError::input(format!(
            "{}:{line}:{col}: not UTF-8 text: invalid byte {:#04x} at byte offset {at}",
            path.display(),
            bytes[at]
        ))
    })
}

/// `-`: the output goes to stdout.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// At most one of a command's outputs may be `-` (stdout); `outputs` are (option, path).
pub fn check_stdout_outputs(outputs: &[(&str, Option<&Path>)]) -> Result<(), CliError> {
    let dashes: Vec<&str> = outputs
        .iter()
        .filter(|(_, p)| p.is_some_and(is_stdout))
        .map(|(name, _)| *name)
        .collect();
    if dashes.len() > 1 {
        return Err(CliError::Usage(format!(
            "{} all write to stdout (`-`): at most one output can",
            dashes.join(", ")
        )));
    }
    Ok(())
}

/// An image output must be named for what is written: `.png` (any case) or no extension;
/// `--png x.jpg` would be a PNG under a JPEG name.
pub fn check_png_name(option: &str, path: &Path) -> Result<(), CliError> {
    match path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
    {
        None => Ok(()),
        Some(e) if e == "png" => Ok(()),
        Some(e) => Err(CliError::Usage(format!(
            "{option} {}: writes PNG images only, but the name ends in .{e} (name it .png)",
            path.display()
        ))),
    }
}

/// Create the missing parent directories of an output file, saying so on stderr (a typo
/// in a folder name should not go unseen). Nothing to do for `-` (stdout).
pub fn create_parent(path: &Path) -> Result<(), CliError> {
    if is_stdout(path) {
        return Ok(());
    }
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) if !dir.exists() => {
            std::fs::create_dir_all(dir).map_err(|e| {
                CliError::input(format!("{}: cannot create directory: {e}", dir.display()))
            })?;
            eprintln!(
                "note: created directory {} for {}",
                dir.display(),
                path.display()
            );
            Ok(())
        }
        _ => Ok(()),
    }
}

/// Write `bytes` to `path` (creating missing parent directories) or, for `None` or `-`,
/// to stdout.
pub fn write_output(path: Option<&Path>, bytes: &[u8]) -> Result<(), CliError> {
    match path.filter(|p| !is_stdout(p)) {
        Some(p) => {
            create_parent(p)?;
            std::fs::write(p, bytes)
                .map_err(|e| CliError::input(format!("{}: cannot write: {e}", p.display())))
        }
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(bytes)
                .and_then(|_| out.flush())
                .or_else(|e| {
                    // A closed pipe (`morpho disasm x | head`) is not an error.
                    if e.kind() == std::io::ErrorKind::BrokenPipe {
                        Ok(())
                    } else {
                        Err(e)
                    }
                })
                .map_err(|e| CliError::input(format!("stdout: cannot write: {e}")))
        }
    }
}

/// The text summary of a command whose data output may have taken stdout: to stderr then,
/// so that stdout stays pure data.
pub fn write_summary(stdout_taken: bool, text: &str) -> Result<(), CliError> {
    if stdout_taken {
        eprint!("{text}");
        Ok(())
    } else {
        write_output(None, text.as_bytes())
    }
}

/// Kernel strategy numbers (`--strategies 1,2`) as strategies; anything else is a usage
/// error.
pub fn parse_strategies(numbers: &[u32]) -> Result<Vec<kernels::Strategy>, CliError> {
    numbers
        .iter()
        .map(|s| match s {
            1 => Ok(kernels::Strategy::S1),
            2 => Ok(kernels::Strategy::S2),
            _ => Err(CliError::Usage(format!("strategy {s}: 1 or 2"))),
        })
        .collect()
}

/// The two sides of `AxB` (`x` or `X`), or the error naming the expected form.
pub fn split_pair<'a>(s: &'a str, form: &str) -> Result<(&'a str, &'a str), String> {
    s.split_once(['x', 'X'])
        .ok_or_else(|| format!("expected {form}, found '{s}'"))
}

/// A word address: decimal or 0x hex.
pub fn parse_addr(s: &str) -> Result<u32, String> {
    let t = s.trim();
    let r = match t.strip_prefix("0x").or_else(|| t.strip_prefix("0X")) {
        Some(h) => u32::from_str_radix(&h.replace('_', ""), 16),
        None => t.replace('_', "").parse::<u32>(),
    };
    r.map_err(|_| {
        format!("expected a word address (decimal or 0x hex, up to 0xffffffff), found '{s}'")
    })
}
