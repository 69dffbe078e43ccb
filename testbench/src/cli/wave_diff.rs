//! `morpho wave-diff`: compare two VCD files signal by signal.

use super::{write_output, CliError};
use std::path::PathBuf;
use testbench::wavediff::{self, DiffOptions, Glob};

/// Compare two VCD files signal by signal at every sample time.
///
/// Reads both files, renames A's scope prefixes into B's (--map), keeps the signals matching
/// --signals (B's names) minus --exclude, and compares each at every time either file changes
/// it (value at T = last change at or before T). Prints each signal's first difference,
/// signals declared in one file only, width mismatches and differing time spans. Exit status
/// 0 when clean, 1 on any difference or a malformed file (`FILE:LINE:COL (byte N): message`).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho wave-diff waves/model.vcd waves/rtl.vcd --exclude 'morpho.risc.*'
  morpho wave-diff icarus.vcd rtl-hdl.vcd --map tb.dut=uut --signals 'uut.array.cells$*.regs$*.q'
  morpho wave-diff a.vcd b.vcd --signals 'morpho.array.rc_3_*' --from 100ns --to 2us --json")]
pub struct Args {
    /// First VCD file
    #[arg(value_name = "A.vcd")]
    a: PathBuf,

    /// Second VCD file
    #[arg(value_name = "B.vcd")]
    b: PathBuf,

    /// Read A's scope prefix P as B's prefix Q (repeatable; longest prefix wins)
    #[arg(long = "map", value_name = "P=Q", value_parser = wavediff::parse_map)]
    maps: Vec<(String, String)>,

    /// Compare only signals matching this glob (`*`, `?`, `[..]`; B's names; repeatable)
    #[arg(long = "signals", value_name = "GLOB", value_parser = Glob::new)]
    signals: Vec<Glob>,

    /// Leave out signals matching this glob (repeatable)
    #[arg(long = "exclude", value_name = "GLOB", value_parser = Glob::new)]
    exclude: Vec<Glob>,

    /// Start of the window: a time with a unit (100ns) or in A's timescale units
    #[arg(long, value_name = "T", value_parser = wavediff::parse_time)]
    from: Option<(u64, Option<u64>)>,

    /// End of the window (included)
    #[arg(long, value_name = "T", value_parser = wavediff::parse_time)]
    to: Option<(u64, Option<u64>)>,

    /// Compare only signals declared in both files with one width (others are counted, not
    /// reported)
    #[arg(long)]
    common: bool,

    /// Print the report as JSON
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let read = |p: &PathBuf| {
        wavediff::read_vcd_file(p).map_err(|e| CliError::input(format!("{}: {e}", p.display())))
    };
    let (a, b) = (read(&args.a)?, read(&args.b)?);
    let time = |t: Option<(u64, Option<u64>)>| {
        t.map(|t| wavediff::time_to_fs(t, &a))
            .transpose()
            .map_err(CliError::Usage)
    };
    let opt = DiffOptions {
        maps: args.maps,
        signals: args.signals,
        exclude: args.exclude,
        from_fs: time(args.from)?,
        to_fs: time(args.to)?,
        common_only: args.common,
    };
    if let (Some(f), Some(t)) = (opt.from_fs, opt.to_fs) {
        if f > t {
            return Err(CliError::Usage(format!(
                "--from is after --to ({f} fs > {t} fs)"
            )));
        }
    }
    let report = wavediff::diff(&a, &b, &opt).map_err(CliError::input)?;
    let text = if args.json {
        serde_json::to_string_pretty(&report)
            .map_err(|e| CliError::Internal(format!("JSON: {e}")))?
            + "\n"
    } else {
        format!("{report}\n")
    };
    write_output(None, text.as_bytes())?;
    if report.compared == 0 && report.differences.is_empty() {
        // A selection that matches nothing must not pass as "clean".
        Err(CliError::input(
            "no signal of either file matches the selection",
        ))
    } else if report.is_clean() {
        Ok(())
    } else {
        Err(CliError::input(format!(
            "{} and {} differ ({} findings)",
            args.a.display(),
            args.b.display(),
            report.differences.len()
        )))
    }
}
