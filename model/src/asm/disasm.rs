//! Disassembly of memory images into listings that assemble back to the same image:
//! instructions as text with labels for branch and jump targets, context regions as
//! `.word` lines whose comments show the decoded context, undecodable words as `.word`
//! with the reason.

use super::context::{context_line, ContextLayout, SETS};
use crate::image::MemoryImage;
use crate::isa::{Instr, RowCol};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// A range of words holding a context block image (context-major, `base + 8*ctx + set`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CtxRegion {
    pub block: RowCol,
    pub addr: u32,
    pub words: u32,
}

impl CtxRegion {
    pub fn from_layout(l: &ContextLayout) -> Vec<CtxRegion> {
        let mut v = Vec::new();
        if l.row_words > 0 {
            v.push(CtxRegion {
                block: RowCol::Row,
                addr: l.row_base,
                words: l.row_words,
            });
        }
        if l.col_words > 0 {
            v.push(CtxRegion {
                block: RowCol::Col,
                addr: l.col_base,
                words: l.col_words,
            });
        }
        v
    }

    fn contains(&self, a: u32) -> bool {
        a >= self.addr && (a as u64) < self.addr as u64 + self.words as u64
    }

    /// `ADDR:WORDS[:row|col]` (numbers decimal or 0x hex), e.g. `0x64:384:row`.
    pub fn parse(spec: &str, default_block: RowCol) -> Result<CtxRegion, String> {
        let num = |s: &str| -> Result<u32, String> {
            let s = s.trim();
            let r = match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
                Some(h) => u32::from_str_radix(h, 16),
                None => s.parse::<u32>(),
            };
            r.map_err(|_| format!("expected a number (decimal or 0x hex), found '{s}'"))
        };
        let parts: Vec<&str> = spec.split(':').collect();
        if !(2..=3).contains(&parts.len()) {
            return Err(format!("expected ADDR:WORDS[:row|col], found '{spec}'"));
        }
        let block = match parts.get(2).map(|s| s.trim().to_ascii_lowercase()) {
            None => default_block,
            Some(b) if b == "row" => RowCol::Row,
            Some(b) if b == "col" || b == "column" => RowCol::Col,
            Some(b) => return Err(format!("expected 'row' or 'col', found '{b}'")),
        };
        Ok(CtxRegion {
            block,
            addr: num(parts[0])?,
            words: num(parts[1])?,
        })
    }

    /// Regions recorded by the assembler in a hex file's `// contexts BLOCK ADDR WORDS` lines.
    pub fn from_hex_comments(comments: &[String]) -> Vec<CtxRegion> {
        comments
            .iter()
            .filter_map(|c| {
                let mut it = c.split_whitespace();
                if it.next()? != "contexts" {
                    return None;
                }
                let block = it.next()?;
                let spec = format!("{}:{}:{block}", it.next()?, it.next()?);
                CtxRegion::parse(&spec, RowCol::Row).ok()
            })
            .collect()
    }
}

/// One word as an instruction, or `.word 0x…  // invalid: reason`.
pub fn disassemble_word(w: u32) -> String {
    match Instr::decode(w) {
        Ok(i) => i.to_string(),
        Err(e) => format!(".word {w:#010x}  // invalid: {e}"),
    }
}

fn label_name(a: u32) -> String {
    format!("L_{a:04x}")
}

/// Branch or jump target of an instruction at `pc`.
fn target(i: &Instr, pc: u32) -> Option<u32> {
    match *i {
        Instr::Branch { off, .. } => {
            let t = pc as i64 + 1 + off as i64;
            (0..=u32::MAX as i64).contains(&t).then_some(t as u32)
        }
        Instr::J { target } | Instr::Jal { target, .. } => Some(target as u32),
        _ => None,
    }
}

/// Instruction text with the target replaced by its label.
fn with_label(i: &Instr, label: &str) -> String {
    match *i {
        Instr::Branch { rs, rt, .. } => format!("{} ${rs}, ${rt}, {label}", i.mnemonic()),
        Instr::J { .. } => format!("j {label}"),
        Instr::Jal { rt, .. } => format!("jal ${rt}, {label}"),
        _ => i.to_string(),
    }
}

/// Zero words in a row that the listing writes as one `.space N`.
const ZERO_RUN_MIN: usize = 16;

/// How many of `words` from the first are zero, stopping before a word for which `stop(j)`.
fn zero_run(words: &[u32], stop: impl Fn(usize) -> bool) -> usize {
    words
        .iter()
        .enumerate()
        .take_while(|&(j, &w)| w == 0 && !stop(j))
        .count()
}

/// A listing of the whole image: `.entry`, one `.org` per segment, labels `L_xxxx` on
/// branch/jump targets inside the image, `// ADDR: WORD` comments. Words inside `contexts`
/// regions are listed as `.word` with the decoded context (`set k,s TEXT;`); a run of 16 or
/// more zero words outside them as `.space N`.
pub fn listing(image: &MemoryImage, contexts: &[CtxRegion]) -> String {
    let region_of = |a: u32| contexts.iter().find(|r| r.contains(a));
    let present = |t: u32| {
        image
            .segments
            .iter()
            .any(|s| t >= s.addr && ((t - s.addr) as usize) < s.words.len())
    };
    let mut labels: BTreeMap<u32, String> = BTreeMap::new();
    for (a, w) in image.words() {
        if region_of(a).is_some() {
            continue;
        }
        if let Ok(i) = Instr::decode(w) {
            if let Some(t) = target(&i, a).filter(|&t| present(t)) {
                labels.insert(t, label_name(t));
            }
        }
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "// morpho listing: {} words in {} segments",
        image.word_count(),
        image
            .segments
            .iter()
            .filter(|s| !s.words.is_empty())
            .count()
    );
    if present(image.entry) {
        labels
            .entry(image.entry)
            .or_insert_with(|| label_name(image.entry));
        let _ = writeln!(s, "        .entry {}", labels[&image.entry]);
    }
    let mut in_region: Option<CtxRegion> = None;
    for seg in image.segments.iter().filter(|s| !s.words.is_empty()) {
        let _ = writeln!(s, "        .org {:#x}", seg.addr);
        let mut skip_to = 0;
        for (k, w) in seg.words.iter().enumerate() {
            if k < skip_to {
                continue;
            }
            let a = seg.addr.wrapping_add(k as u32);
            let region = region_of(a).copied();
            // A long run of zero words outside the context regions (a `.space`) is one
            // `.space N` line: the listing of a large reservation stays short.
            let run = zero_run(&seg.words[k..], |j| {
                let b = a.wrapping_add(j as u32);
                j > 0 && labels.contains_key(&b) || region_of(b).is_some()
            });
            if run >= ZERO_RUN_MIN {
                if let Some(l) = labels.get(&a) {
                    let _ = writeln!(s, "{l}:");
                }
                let end = a as u64 + run as u64;
                let text = format!(".space {run}");
                let _ = writeln!(s, "        {text:<32} // {a:#06x}..{end:#06x}: zero");
                skip_to = k + run;
                in_region = None;
                continue;
            }
            if region != in_region {
                if let Some(r) = region {
                    let b = if r.block == RowCol::Row {
                        "row"
                    } else {
                        "column"
                    };
                    let _ = writeln!(
                        s,
                        "        // {b} contexts {:#06x}..{:#06x} ({} words)",
                        r.addr,
                        r.addr as u64 + r.words as u64,
                        r.words
                    );
                }
                in_region = region;
            }
            if let Some(l) = labels.get(&a) {
                let _ = writeln!(s, "{l}:");
            }
            let (text, note) = match region {
                Some(r) => {
                    let off = a - r.addr;
                    (
                        format!(".word {w:#010x}"),
                        context_line(off / SETS, off % SETS, *w)
                            .trim_start_matches("// ")
                            .to_string(),
                    )
                }
                None => match Instr::decode(*w) {
                    Ok(i) => {
                        let text = match target(&i, a).and_then(|t| labels.get(&t)) {
                            Some(l) => with_label(&i, l),
                            None => i.to_string(),
                        };
                        (text, format!("{w:08x}"))
                    }
                    Err(e) => (format!(".word {w:#010x}"), format!("invalid: {e}")),
                },
            };
            let _ = writeln!(s, "        {text:<32} // {a:#06x}: {note}");
        }
    }
    s
}
