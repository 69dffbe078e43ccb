//! The linker-ish step: a TinyRISC program and a context file become one memory image.
//! The context layout is fixed first, so the program can `ldctx` the images through the
//! predefined symbols `__ctx_row_base`, `__ctx_row_words`, `__ctx_col_base`, `__ctx_col_words`.

use super::context::{assemble_contexts, ContextImages, ContextLayout, DEFAULT_CTX_BASE};
use super::disasm::CtxRegion;
use super::error::{AsmError, Diagnostic};
use super::risc::{assemble_program, Program};
use crate::image::MemoryImage;
use crate::isa::RowCol;

/// A named source text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Source<'a> {
    /// Used in diagnostics (`name:line:col`).
    pub name: &'a str,
    pub text: &'a str,
}

impl<'a> Source<'a> {
    pub fn new(name: &'a str, text: &'a str) -> Self {
        Source { name, text }
    }
}

/// Where things go. The defaults are MuLate's: program at 0, contexts at 0x64.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KernelOptions {
    pub program_base: u32,
    pub ctx_base: u32,
    /// Column image base; `None` = right after the row image.
    pub col_base: Option<u32>,
}

impl Default for KernelOptions {
    fn default() -> Self {
        KernelOptions {
            program_base: 0,
            ctx_base: DEFAULT_CTX_BASE,
            col_base: None,
        }
    }
}

/// Everything an assembly produced, for tools that want more than the image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Kernel {
    pub image: MemoryImage,
    pub program: Option<Program>,
    pub contexts: Option<ContextImages>,
    pub layout: Option<ContextLayout>,
}

impl Kernel {
    /// Hex text that also records the context layout, so `morpho disasm` finds it again.
    pub fn to_hex(&self) -> String {
        let comments = self.layout.map(|l| l.hex_comments()).unwrap_or_default();
        self.image.to_hex_with_comments(&comments)
    }

    /// The context regions of the image.
    pub fn regions(&self) -> Vec<CtxRegion> {
        self.layout
            .map(|l| CtxRegion::from_layout(&l))
            .unwrap_or_default()
    }
}

/// Program at 0 and contexts at 0x64 (defaults), as one image. Contexts are optional.
pub fn assemble_kernel(
    program_src: &str,
    program_name: &str,
    contexts: Option<Source<'_>>,
) -> Result<MemoryImage, AsmError> {
    build_kernel(
        Some(Source::new(program_name, program_src)),
        contexts,
        &KernelOptions::default(),
    )
    .map(|k| k.image)
}

/// A named memory range, for overlap reports.
struct Region {
    what: String,
    start: u64,
    end: u64,
    at: Diagnostic,
}

fn at(file: &str, line: usize, col: usize) -> Diagnostic {
    Diagnostic {
        file: file.to_string(),
        line,
        col,
        token: String::new(),
        message: String::new(),
    }
}

/// Assemble a program and/or a context file into one image, checking that no two pieces
/// share an address. With no program the entry is 0.
pub fn build_kernel(
    program: Option<Source<'_>>,
    contexts: Option<Source<'_>>,
    opts: &KernelOptions,
) -> Result<Kernel, AsmError> {
    let mut diags: Vec<Diagnostic> = Vec::new();
    let ctx = contexts.map(|c| assemble_contexts(c.text, c.name));
    let (ctx, layout) = match ctx {
        Some(Ok(images)) => {
            let layout = match opts.col_base {
                Some(b) => images.layout_at(opts.ctx_base, b),
                None => images.layout(opts.ctx_base),
            };
            (Some(images), Some(layout))
        }
        Some(Err(e)) => {
            diags.extend(e.diagnostics);
            // Keep going with a placeholder layout so program errors are reported too,
            // without a cascade of "unknown symbol __ctx_…".
            (None, Some(ContextImages::default().layout(opts.ctx_base)))
        }
        None => (None, None),
    };
    let symbols: Vec<(&str, u32)> = layout.map(|l| l.symbols().to_vec()).unwrap_or_default();
    let prog = match program {
        Some(p) => match assemble_program(p.text, p.name, opts.program_base, &symbols) {
            Ok(p) => Some(p),
            Err(e) => {
                diags.extend(e.diagnostics);
                None
            }
        },
        None => None,
    };
    if let Some(e) = AsmError::from_vec(diags) {
        return Err(e);
    }
    let layout = ctx.as_ref().and(layout);

    // Collect every placed range and check for overlaps.
    let mut regions: Vec<Region> = Vec::new();
    let mut image = MemoryImage {
        entry: prog.as_ref().map(|p| p.entry).unwrap_or(0),
        segments: Vec::new(),
    };
    if let Some(p) = &prog {
        for (s, lines) in p.segments.iter().zip(&p.lines) {
            regions.push(Region {
                what: format!("program '{}'", p.name),
                start: s.addr as u64,
                end: s.addr as u64 + s.words.len() as u64,
                at: at(&p.name, lines.first().copied().unwrap_or(1), 1),
            });
        }
        image.segments.extend(p.segments.iter().cloned());
    }
    if let (Some(c), Some(l)) = (&ctx, &layout) {
        for (block, base, words, what) in [
            (RowCol::Row, l.row_base, l.row_words, "row"),
            (RowCol::Col, l.col_base, l.col_words, "column"),
        ] {
            if words == 0 {
                continue;
            }
            let d = c.first_def(block);
            let loc = at(
                &c.name,
                d.map(|d| d.line).unwrap_or(1),
                d.map(|d| d.col).unwrap_or(1),
            );
            let end = base as u64 + words as u64;
            if end > 1 << 32 {
                let mut e = loc.clone();
                e.message = format!(
                    "the {what} context image ({words} words at {base:#x}) runs past address 0xffffffff"
                );
                return Err(AsmError::single(e));
            }
            regions.push(Region {
                what: format!("{what} contexts of '{}'", c.name),
                start: base as u64,
                end,
                at: loc,
            });
        }
        image.segments.extend(c.segments(l));
    }
    regions.sort_by_key(|r| r.start);
    for i in 1..regions.len() {
        let (a, b) = (&regions[i - 1], &regions[i]);
        if a.end > b.start {
            // Point at the program side if there is one: that is where a `.org` fixes it.
            let (here, other) = if b.what.starts_with("program") {
                (b, a)
            } else {
                (a, b)
            };
            let mut d = here.at.clone();
            if let (Some(p), true) = (&prog, here.what.starts_with("program")) {
                let first = b.start.max(a.start) as u32;
                if let Some(line) = p.line_of(first) {
                    d.line = line;
                }
            }
            d.message = format!(
                "{} at {:#06x}..{:#06x} overlaps {} at {:#06x}..{:#06x} (move the code with \
                 .org or the contexts with the context base option)",
                here.what, here.start, here.end, other.what, other.start, other.end
            );
            return Err(AsmError::single(d));
        }
    }
    image.segments.sort_by_key(|s| s.addr);
    Ok(Kernel {
        image,
        program: prog,
        contexts: ctx,
        layout,
    })
}
