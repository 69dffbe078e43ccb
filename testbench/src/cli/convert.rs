//! `morpho convert`: PLY → the source's `.tri` format, PLY re-encoding (binary → ASCII).

use super::{create_parent, write_output, CliError};
use scene::{convert, ConvertOptions, PlyFormat};
use std::path::PathBuf;

/// PLY encoding of a `.ply` output.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

/// Convert a scene. The output format follows OUT's extension: `.tri` (the source's own
/// triangle format: `Coordenadas`, `numTriangulos`, `Triangulo` lines) or `.ply`.
///
/// IN is a PLY file (ascii, binary_little_endian, binary_big_endian), a `.tri` file or a
/// built-in scene (`builtin:icosphere:N`, `builtin:cube`, `builtin:triangle`,
/// `builtin:overlap`, `builtin:fan`). Missing vertex normals are computed (area-weighted face
/// normals, normalised); missing colours default to grey. The output is written through a
/// temporary file, so a failed conversion leaves nothing behind.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho convert bunny.ply bunny.tri
  morpho convert --ascii-ply scan_binary.ply scan_ascii.ply
  morpho convert builtin:icosphere:2 ball.tri")]
pub struct Args {
    /// Input: PLY, .tri or builtin:…
    #[arg(value_name = "IN")]
    input: String,

    /// Output file (.tri or .ply)
    #[arg(value_name = "OUT")]
    output: PathBuf,

    /// Write ASCII PLY (the binary → ASCII converter); same as --ply-format ascii
    #[arg(long, conflicts_with = "ply_format")]
    ascii_ply: bool,

    /// Encoding of a .ply output
    #[arg(long, value_enum, value_name = "ENCODING")]
    ply_format: Option<Encoding>,

    /// .tri output: image width on the Coordenadas line
    #[arg(long, value_name = "PIXELS", default_value_t = 1024)]
    width: u32,

    /// .tri output: image height (default: from the scene's aspect ratio)
    #[arg(long, value_name = "PIXELS")]
    height: Option<u32>,

    /// Print the report as JSON
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    if args.width == 0 || args.height == Some(0) {
        return Err(CliError::Usage(
            "--width/--height must be at least 1".into(),
        ));
    }
    let ply_format = match (args.ascii_ply, args.ply_format) {
        (_, Some(Encoding::BinaryLittleEndian)) => PlyFormat::BinaryLittleEndian,
        (_, Some(Encoding::BinaryBigEndian)) => PlyFormat::BinaryBigEndian,
        _ => PlyFormat::Ascii,
    };
    create_parent(&args.output)?;
    let opts = ConvertOptions {
        width: args.width,
        height: args.height,
        ply_format,
        ..ConvertOptions::default()
    };
    let report =
        convert(&args.input, &args.output, &opts).map_err(|e| CliError::input(e.to_string()))?;
    let text = if args.json {
        serde_json::to_string_pretty(&report)
            .map_err(|e| CliError::Internal(format!("JSON: {e}")))?
            + "\n"
    } else {
        let mut s = format!(
            "{} -> {} ({}): {} triangles, {} vertices",
            report.input, report.output, report.output_format, report.triangles, report.vertices
        );
        if report.polygons_triangulated > 0 {
            s += &format!(
                ", {} polygons fan-triangulated",
                report.polygons_triangulated
            );
        }
        if report.faces_skipped > 0 {
            s += &format!(", {} degenerate faces skipped", report.faces_skipped);
        }
        if report.normals_computed {
            s += ", normals computed";
        }
        if report.colors_defaulted {
            s += ", colours defaulted to grey";
        }
        s + "\n"
    };
    write_output(None, text.as_bytes())
}
