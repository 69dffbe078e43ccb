//! `morpho asm`: TinyRISC program and/or context file → memory image (hex or binary).

use super::{parse_addr, read_text, write_output, CliError};
use model::asm::{build_kernel, listing, KernelOptions, Source};
use model::image::ImageFormat;
use std::io::IsTerminal as _;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// `$readmemh`-compatible text: `@ADDR` lines, one 8-digit hex word per line
    Hex,
    /// Binary: magic `MPHO`, version, entry, segments (little-endian)
    Bin,
}

/// Assemble a TinyRISC program and/or a context file into a memory image.
///
/// The program goes at word 0 and the contexts at 0x64 (row block, then column block), the
/// MuLate layout; with --contexts the program sees the layout as the symbols
/// __ctx_row_base, __ctx_row_words, __ctx_col_base and __ctx_col_words.
/// Syntax: docs/isa.md; a sample using every instruction is kernels/asm/sample.{s,ctx}.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho asm kernels/asm/sample.s --contexts kernels/asm/sample.ctx -o build/sample.hex
  morpho asm kernels/asm/sample.s -c kernels/asm/sample.ctx -o build/sample.hex --listing
  morpho asm --contexts-only kernels/asm/sample.ctx -o build/ctx.bin
  morpho asm prog.s                      # hex image on stdout")]
pub struct Args {
    /// TinyRISC source file
    #[arg(
        value_name = "PROG.s",
        required_unless_present = "contexts_only",
        conflicts_with = "contexts_only"
    )]
    program: Option<PathBuf>,

    /// Context source assembled together with the program
    #[arg(short, long, value_name = "FILE.ctx")]
    contexts: Option<PathBuf>,

    /// Assemble only a context file (no program; entry 0)
    #[arg(long, value_name = "FILE.ctx", conflicts_with = "contexts")]
    contexts_only: Option<PathBuf>,

    /// Output image; the format follows the extension (.hex, .mem, .txt: hex; .bin: binary)
    /// unless --format is given. Without -o, the image goes to stdout
    #[arg(short, long, value_name = "OUT.hex|OUT.bin")]
    output: Option<PathBuf>,

    /// Output format (default: from the -o extension, else hex)
    #[arg(long, value_enum)]
    format: Option<Format>,

    /// Word address of the program's first word (before any .org)
    #[arg(long, value_name = "ADDR", default_value = "0", value_parser = parse_addr)]
    base: u32,

    /// Word address of the row-block context image
    #[arg(long, value_name = "ADDR", default_value = "0x64", value_parser = parse_addr)]
    ctx_base: u32,

    /// Word address of the column-block image [default: right after the row image]
    #[arg(long, value_name = "ADDR", value_parser = parse_addr)]
    col_base: Option<u32>,

    /// Also print a listing of the assembled image to stdout (what `morpho disasm` prints);
    /// needs -o
    #[arg(short, long, requires = "output")]
    listing: bool,

    /// Print nothing on success (the layout summary normally goes to stderr)
    #[arg(short, long)]
    quiet: bool,
}

fn name(p: &std::path::Path) -> String {
    p.display().to_string()
}

pub fn run(args: Args) -> Result<(), CliError> {
    let format = match (args.format, &args.output) {
        (Some(Format::Hex), _) => ImageFormat::Hex,
        (Some(Format::Bin), _) => ImageFormat::Bin,
        (None, Some(p)) => ImageFormat::from_path(p).ok_or_else(|| {
            CliError::Usage(format!(
                "cannot tell the output format from '{}': use a .hex or .bin extension, or --format hex|bin",
                p.display()
            ))
        })?,
        (None, None) => ImageFormat::Hex,
    };
    if format == ImageFormat::Bin && args.output.is_none() && std::io::stdout().is_terminal() {
        return Err(CliError::Usage(
            "refusing to write a binary image to a terminal: use -o FILE.bin".into(),
        ));
    }
    let ctx_path = args.contexts.as_ref().or(args.contexts_only.as_ref());
    let prog_text = args.program.as_deref().map(read_text).transpose()?;
    let ctx_text = ctx_path.map(|p| read_text(p)).transpose()?;
    let prog_name = args.program.as_deref().map(name).unwrap_or_default();
    let ctx_name = ctx_path.map(|p| name(p)).unwrap_or_default();
    let opts = KernelOptions {
        program_base: args.base,
        ctx_base: args.ctx_base,
        col_base: args.col_base,
    };
    let kernel = build_kernel(
        prog_text.as_deref().map(|t| Source::new(&prog_name, t)),
        ctx_text.as_deref().map(|t| Source::new(&ctx_name, t)),
        &opts,
    )?;
    let bytes = match format {
        ImageFormat::Hex => kernel.to_hex().into_bytes(),
        ImageFormat::Bin => kernel.image.to_bin(),
    };
    write_output(args.output.as_deref(), &bytes)?;
    if args.listing {
        let dest = args.output.as_deref().map(name).unwrap_or_default();
        let text = format!("// {dest}\n{}", listing(&kernel.image, &kernel.regions()));
        write_output(None, text.as_bytes())?;
    }
    if !args.quiet {
        let mut parts = Vec::new();
        if let Some(p) = &kernel.program {
            let words: usize = p.segments.iter().map(|s| s.words.len()).sum();
            parts.push(format!("program {words} words"));
        }
        if let Some(l) = &kernel.layout {
            if l.row_words > 0 {
                parts.push(format!(
                    "row contexts {:#06x}..{:#06x}",
                    l.row_base,
                    l.row_base as u64 + l.row_words as u64
                ));
            }
            if l.col_words > 0 {
                parts.push(format!(
                    "column contexts {:#06x}..{:#06x}",
                    l.col_base,
                    l.col_base as u64 + l.col_words as u64
                ));
            }
        }
        let dest = args
            .output
            .as_deref()
            .map(name)
            .unwrap_or_else(|| "stdout".into());
        eprintln!(
            "morpho asm: {dest}: {}; {} words in {} segments, entry {:#x}",
            if parts.is_empty() {
                "empty".to_string()
            } else {
                parts.join(", ")
            },
            kernel.image.word_count(),
            kernel.image.segments.len(),
            kernel.image.entry
        );
    }
    Ok(())
}
