//! `morpho stiff`: the stiff and extreme suite (docs/kernels.md §12), a row per case and
//! strategy.

use super::{write_output, CliError};
use kernels::KernelError;

/// The stiff and extreme cases on the model against the reference; exit 1 if one fails.
///
/// Render the stiff and extreme cases (zero-area, collinear, one-pixel and sub-pixel
/// triangles, 1 × 2000 slivers, near-horizontal/vertical edges, the largest coordinate,
/// partly and wholly off-screen, coincident triangles, depth extremes, specular exponent
/// 200, zero and huge light, zero normals, NaN/inf input) on the model with strategies 1
/// and 2: triangles in/rasterized, fragments, coverage mismatches and max error against
/// the reference, 16-bit overflow events, verdict. Exit 1 if a case fails.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho stiff
  morpho stiff --json build/stiff.json
  morpho stiff --arch ztie")]
pub struct Args {
    /// Write the rows as JSON to FILE (`-`: stdout, the table then on stderr)
    #[arg(long, value_name = "FILE")]
    json: Option<std::path::PathBuf>,
    /// Let the cells set up the attribute planes too (docs/kernels.md §3.3)
    #[arg(long)]
    cell_planes: bool,
    /// Machine variant: `base`, or extensions joined by `+` (`ztie`: depth ties in
    /// submission order); docs/architecture.md §7
    #[arg(long, value_name = "VARIANT", default_value = "base", value_parser = super::parse_arch)]
    arch: model::arch::Arch,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let rows =
        kernels::studies::stiff::run_all_on(args.cell_planes, args.arch).map_err(|e| match e {
            KernelError::Asm(m) => CliError::Internal(m),
            KernelError::Sim(e) => CliError::Internal(format!("simulation: {e}")),
            other => CliError::input(other.to_string()),
        })?;
    if let Some(p) = &args.json {
        let j =
            serde_json::to_string_pretty(&rows).map_err(|e| CliError::Internal(e.to_string()))?;
        write_output(Some(p), (j + "\n").as_bytes())?;
    }
    let stdout_taken = args.json.as_deref().is_some_and(super::is_stdout);
    super::write_summary(stdout_taken, &kernels::studies::stiff::table(&rows))?;
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| !r.pass)
        .map(|r| format!("stiff case {} (strategy {}) failed", r.case, r.strategy))
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(CliError::Input(failed))
    }
}
