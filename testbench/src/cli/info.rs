//! `morpho info`: what a scene holds.

use super::{write_output, CliError};
use scene::scene_info;

/// Print a scene's vertices, triangles, bounds and the properties present.
///
/// FILE is a PLY file, a `.tri` file or a built-in scene (`builtin:icosphere:N`, …). The whole
/// file is read and validated, so a malformed file reports its first error with its line (or
/// byte offset) and element row.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho info bunny.ply
  morpho info builtin:icosphere:2 --json")]
pub struct Args {
    /// PLY, .tri or builtin:…
    #[arg(value_name = "FILE")]
    file: String,

    /// Print as JSON
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let info = scene_info(&args.file).map_err(|e| CliError::input(e.to_string()))?;
    let text = if args.json {
        info.to_json() + "\n"
    } else {
        format!("{info}\n")
    };
    write_output(None, text.as_bytes())
}
