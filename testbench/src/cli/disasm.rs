//! `morpho disasm`: memory image → listing (or context source).

use super::{write_output, CliError};
use model::asm::{disassemble_contexts, listing, CtxRegion};
use model::image::{ImageFormat, MemoryImage};
use model::isa::RowCol;
use std::path::PathBuf;

/// Disassemble a memory image into a listing that assembles back to the same image.
///
/// TinyRISC words print as instructions (branch and jump targets get labels L_xxxx),
/// words in context regions as `.word` with the decoded context in a comment, and
/// undecodable words as `.word 0x…  // invalid: reason`. Context regions come from
/// --contexts, else from the `// contexts …` lines `morpho asm` writes into hex images.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho disasm build/sample.hex
  morpho disasm build/sample.bin --contexts 0x64:384 --contexts 0x1e4:16:col
  morpho disasm build/sample.hex --ctx-source > contexts.ctx")]
pub struct Args {
    /// Image file: hex text or binary (told apart by the binary magic)
    #[arg(value_name = "IMAGE")]
    image: PathBuf,

    /// A context region ADDR:WORDS[:row|col] (decimal or 0x hex), repeatable or
    /// comma-separated; without a block the first region is row and the second column
    #[arg(long, value_name = "ADDR:WORDS[:row|col]", value_delimiter = ',')]
    contexts: Vec<String>,

    /// Decode every word as an instruction, ignoring recorded context regions
    #[arg(long, conflicts_with = "contexts")]
    no_contexts: bool,

    /// Print the context regions as context source (`.block`, `set k,s TEXT;`) instead of
    /// a listing
    #[arg(long, conflicts_with = "no_contexts")]
    ctx_source: bool,

    /// Write to a file instead of stdout
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let path = args.image.display().to_string();
    let bytes = std::fs::read(&args.image)
        .map_err(|e| CliError::input(format!("{path}: cannot read: {e}")))?;
    let image = MemoryImage::from_bytes(&bytes).map_err(|e| CliError::input(e.in_file(&path)))?;
    let mut regions = Vec::new();
    for (i, spec) in args.contexts.iter().enumerate() {
        let default = if i == 0 { RowCol::Row } else { RowCol::Col };
        let r = CtxRegion::parse(spec, default)
            .map_err(|e| CliError::Usage(format!("--contexts: {e}")))?;
        regions.push(r);
    }
    if regions.is_empty() && !args.no_contexts && ImageFormat::sniff(&bytes) == ImageFormat::Hex {
        let text = String::from_utf8_lossy(&bytes);
        regions = CtxRegion::from_hex_comments(&MemoryImage::hex_comments(&text));
    }
    let text = if args.ctx_source {
        if regions.is_empty() {
            return Err(CliError::input(format!(
                "{path}: no context regions recorded in the image; give them with --contexts ADDR:WORDS"
            )));
        }
        let words = |b: RowCol| -> Vec<u32> {
            regions
                .iter()
                .find(|r| r.block == b)
                .map(|r| {
                    (0..r.words)
                        .map(|k| image.get(r.addr.wrapping_add(k)).unwrap_or(0))
                        .collect()
                })
                .unwrap_or_default()
        };
        format!(
            "// contexts of {path}\n{}",
            disassemble_contexts(&words(RowCol::Row), &words(RowCol::Col))
        )
    } else {
        format!("// {path}\n{}", listing(&image, &regions))
    };
    write_output(args.output.as_deref(), text.as_bytes())
}
