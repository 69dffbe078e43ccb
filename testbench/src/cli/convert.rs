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

/// Convert a scene between PLY and the source's .tri format (or re-encode a PLY).
///
/// The output format follows OUT's extension: `.tri` (the source's own triangle format:
/// `Coordenadas`, `numTriangulos`, `Triangulo` lines) or `.ply`. A .tri gives each
/// triangle its own three vertices (shared vertices are dropped) and keeps positions,
/// normals and colours exactly; what a conversion drops is printed as `note:` lines.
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

    /// .tri output: image width on the Coordenadas line (1..=32768)
    #[arg(long, value_name = "PIXELS", default_value_t = 1024,
          value_parser = clap::value_parser!(u32).range(1..=32768))]
    width: u32,

    /// .tri output: image height, 1..=32768 (default: from the scene's aspect ratio)
    #[arg(long, value_name = "PIXELS", value_parser = clap::value_parser!(u32).range(1..=32768))]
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
    if super::is_stdout(&args.output) {
        return Err(CliError::Usage(
            "OUT -: convert writes through a temporary file renamed into place, and the \
             format follows OUT's extension: name a .tri or .ply file"
                .into(),
        ));
    }
    create_parent(&args.output)?;
    let opts = ConvertOptions {
        width: args.width,
        height: args.height,
        ply_format,
        ..ConvertOptions::default()
    };
    let report =
        convert(&args.input, &args.output, &opts).map_err(|e| CliError::input(e.to_string()))?;
    let notes = format_notes(&args.input, &report);
    let text = if args.json {
        let mut j =
            serde_json::to_value(&report).map_err(|e| CliError::Internal(format!("JSON: {e}")))?;
        j["notes"] = serde_json::json!(notes);
        serde_json::to_string_pretty(&j).map_err(|e| CliError::Internal(format!("JSON: {e}")))?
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
            + &notes
                .iter()
                .map(|n| format!("note: {n}\n"))
                .collect::<String>()
    };
    write_output(None, text.as_bytes())
}

/// What the output format keeps and what it drops.
fn format_notes(input: &str, r: &scene::ConvertReport) -> Vec<String> {
    let mut notes = Vec::new();
    if r.output_format == "tri" {
        if r.vertices < 3 * r.triangles {
            notes.push(format!(
                "shared vertices dropped: .tri gives each triangle its own three, so {} \
                 vertices became {}",
                r.vertices,
                3 * r.triangles
            ));
        }
        if let Ok(scene::SceneSpec::Ply(p)) = scene::parse_spec(input) {
            let ignored = std::fs::File::open(&p)
                .ok()
                .and_then(|f| scene::PlyReader::new(f, input).ok())
                .map(|r| r.ignored())
                .unwrap_or_default();
            if !ignored.is_empty() {
                notes.push(format!(
                    "dropped (no place in .tri): {}",
                    ignored.join(", ")
                ));
            }
        }
        notes.push(
            "kept exactly: positions, normals and colours (shortest round-trip decimals of \
             the f64 values)"
                .into(),
        );
    } else if !matches!(scene::parse_spec(input), Ok(scene::SceneSpec::Ply(_))) {
        notes.push(
            "PLY output: coordinates and normals as float32, colours as 8-bit (uchar)".into(),
        );
    }
    notes
}
