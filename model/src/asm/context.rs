//! Context assembler and disassembler (docs/isa.md §1, "Context text" and "Context images").
//!
//! A context file is a list of `set CTX,LINE TEXT;` statements (`CTX` 0..63, `LINE` 0..7),
//! `//` comments and `.block row|col` directives. `TEXT` is a context in the canonical form
//! that [`Context`]'s `Display` prints, plus aliases, case-insensitive mnemonics, `PBRAN cc L`
//! with a separate condition, and symbolic pseudo-branch labels: a name gets the lowest tag
//! that no `L<n>` in the file uses, in order of first use.

use super::error::{AsmError, Err0, Sink};
use super::lex::{self, err_at, parse_int, Cursor, Tk, Token};
use crate::image::Segment;
use crate::isa::context::{Shape, TAGS};
use crate::isa::{Cond, Context, OperandB, RcOp, RowCol, Shift, SrcA, SrcB};
use std::collections::HashMap;
use std::fmt::Write as _;

/// Contexts per set: `ctx` fields are 6 bits (docs/architecture.md §2).
pub const CONTEXTS_PER_SET: u32 = 64;
/// Sets (lines) per block.
pub const SETS: u32 = 8;
/// Default word address of the row-block image (MuLate's layout: program at 0, contexts at
/// 0x64, data at 0x1f4).
pub const DEFAULT_CTX_BASE: u32 = 0x64;

/// One `set` statement after assembly.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CtxDef {
    pub block: RowCol,
    pub ctx: u8,
    pub set: u8,
    pub context: Context,
    /// Where the statement starts (the `set` keyword).
    pub line: usize,
    pub col: usize,
}

/// An assembled context file: both block images, context-major (`8 * ctx + set`), with
/// KEEPP in every slot no statement defines, up to the highest context of each block.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct ContextImages {
    pub name: String,
    pub defs: Vec<CtxDef>,
    pub row: Vec<u32>,
    pub col: Vec<u32>,
    /// Tags given to symbolic pseudo-branch labels, in order of first use.
    pub tags: Vec<(String, u8)>,
}

/// Where the two block images sit in memory; what a program needs to `ldctx` them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ContextLayout {
    pub row_base: u32,
    pub row_words: u32,
    pub col_base: u32,
    pub col_words: u32,
}

impl ContextLayout {
    /// Symbols predefined for a program assembled with this layout.
    pub fn symbols(&self) -> [(&'static str, u32); 4] {
        [
            ("__ctx_row_base", self.row_base),
            ("__ctx_row_words", self.row_words),
            ("__ctx_col_base", self.col_base),
            ("__ctx_col_words", self.col_words),
        ]
    }

    /// The `// contexts BLOCK ADDR WORDS` comment lines the hex writer records, so a
    /// disassembler can find the regions again.
    pub fn hex_comments(&self) -> Vec<String> {
        let mut v = Vec::new();
        if self.row_words > 0 {
            v.push(format!(
                "contexts row {:#x} {}",
                self.row_base, self.row_words
            ));
        }
        if self.col_words > 0 {
            v.push(format!(
                "contexts col {:#x} {}",
                self.col_base, self.col_words
            ));
        }
        v
    }
}

impl ContextImages {
    pub fn image(&self, block: RowCol) -> &[u32] {
        match block {
            RowCol::Row => &self.row,
            RowCol::Col => &self.col,
        }
    }

    /// The default layout: row image at `row_base`, column image right after it.
    pub fn layout(&self, row_base: u32) -> ContextLayout {
        let row_words = self.row.len() as u32;
        ContextLayout {
            row_base,
            row_words,
            col_base: row_base.saturating_add(row_words),
            col_words: self.col.len() as u32,
        }
    }

    /// A layout with both bases chosen.
    pub fn layout_at(&self, row_base: u32, col_base: u32) -> ContextLayout {
        ContextLayout {
            col_base,
            ..self.layout(row_base)
        }
    }

    /// The non-empty images as memory segments (row first).
    pub fn segments(&self, layout: &ContextLayout) -> Vec<Segment> {
        let mut v = Vec::new();
        if !self.row.is_empty() {
            v.push(Segment {
                addr: layout.row_base,
                words: self.row.clone(),
            });
        }
        if !self.col.is_empty() {
            v.push(Segment {
                addr: layout.col_base,
                words: self.col.clone(),
            });
        }
        v
    }

    /// The statement that first defines a slot of `block` (for error locations).
    pub fn first_def(&self, block: RowCol) -> Option<&CtxDef> {
        self.defs.iter().find(|d| d.block == block)
    }
}

/// A pseudo-branch label as written: a tag `L<n>` or a name still to be given a tag.
#[derive(Clone, Debug)]
enum LabelRef {
    Tag(u8),
    Name {
        name: String,
        line: usize,
        col: usize,
    },
}

/// Register syntax `rN`: `None` if the token is not of that shape, else the number (which
/// may be out of range, so the error can say "expected r0..r15").
fn reg_syntax(t: &Token<'_>) -> Option<u64> {
    if t.kind != Tk::Ident {
        return None;
    }
    let rest = t.text.strip_prefix(['r', 'R'])?;
    if rest.is_empty() || !rest.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some(rest.parse::<u64>().unwrap_or(u64::MAX))
}

fn src_a_named(text: &str) -> Option<SrcA> {
    Some(match text.to_ascii_uppercase().as_str() {
        "N" => SrcA::North,
        "S" => SrcA::South,
        "E" => SrcA::East,
        "W" => SrcA::West,
        "QR0" => SrcA::QRow(0),
        "QR1" => SrcA::QRow(1),
        "QR2" => SrcA::QRow(2),
        "QR3" => SrcA::QRow(3),
        "QC0" => SrcA::QCol(0),
        "QC1" => SrcA::QCol(1),
        "QC2" => SrcA::QCol(2),
        "QC3" => SrcA::QCol(3),
        "XR" => SrcA::XRow,
        "XC" => SrcA::XCol,
        "FBA" => SrcA::FbA,
        "OUT" => SrcA::Out,
        _ => return None,
    })
}

fn src_b_named(text: &str) -> Option<SrcB> {
    Some(match text.to_ascii_uppercase().as_str() {
        "N" => SrcB::North,
        "S" => SrcB::South,
        "E" => SrcB::East,
        "W" => SrcB::West,
        "FBA" => SrcB::FbA,
        "FBB" => SrcB::FbB,
        "OUT" => SrcB::Out,
        _ => return None,
    })
}

const A_SOURCES: &str = "an A source (r0..r15, N, S, E, W, QR0..QR3, QC0..QC3, XR, XC, FBA, OUT)";
const B_SOURCES: &str = "a B operand (r0..r15, N, S, E, W, FBA, FBB, OUT or #k)";

/// Mnemonic (or alias), with the condition of a `PBRANcc`/`PBRcc` spelling.
fn mnemonic(text: &str) -> Option<(RcOp, Option<Cond>)> {
    let u = text.to_ascii_uppercase();
    for op in RcOp::ALL {
        if u == op.mnemonic() || u == op.alias() {
            return Some((*op, None));
        }
    }
    for prefix in ["PBRAN", "PBR"] {
        if let Some(cc) = u.strip_prefix(prefix) {
            if let Some(c) = Cond::from_name(cc) {
                return Some((RcOp::Pbran, Some(c)));
            }
        }
    }
    None
}

fn all_mnemonics() -> impl Iterator<Item = &'static str> {
    RcOp::ALL
        .iter()
        .flat_map(|op| [op.mnemonic(), op.alias()])
        .chain(Cond::ALL.iter().map(|c| match c {
            Cond::Al => "PBRANAL",
            Cond::Eq => "PBRANEQ",
            Cond::Ne => "PBRANNE",
            Cond::Lt => "PBRANLT",
            Cond::Ge => "PBRANGE",
            Cond::Gt => "PBRANGT",
            Cond::Le => "PBRANLE",
            Cond::Nv => "PBRANNV",
        }))
}

struct Parser<'c, 'a> {
    cur: &'c mut Cursor<'a>,
    /// Inside a `set …;` statement: `;` ends the context text.
    in_stmt: bool,
}

impl<'a> Parser<'_, 'a> {
    fn at_term(&self) -> bool {
        match self.cur.peek() {
            None => true,
            Some(t) => self.in_stmt && t.is(";"),
        }
    }

    fn err(&self, t: &Token<'_>, msg: impl Into<String>) -> Err0 {
        err_at(self.cur.lineno, t, msg)
    }

    /// `rN` with N in 0..15.
    fn reg(&mut self, what: &str) -> Result<u8, Err0> {
        let Some(t) = self.cur.peek().filter(|_| !self.at_term()) else {
            return Err(self.cur.expected(what));
        };
        match reg_syntax(&t) {
            Some(n) if n <= 15 => {
                self.cur.next();
                Ok(n as u8)
            }
            Some(_) => Err(self.err(
                &t,
                format!("expected a register r0..r15, found '{}'", t.text),
            )),
            None => Err(self.cur.expected(what)),
        }
    }

    /// Destination: `(rd, wr)`; `out` writes only the output register.
    fn dest(&mut self) -> Result<(u8, bool), Err0> {
        if let Some(t) = self.cur.peek() {
            if t.is_word("out") && !self.at_term() {
                self.cur.next();
                return Ok((0, false));
            }
        }
        Ok((self.reg("a destination (r0..r15 or out)")?, true))
    }

    fn src_a(&mut self) -> Result<SrcA, Err0> {
        let Some(t) = self.cur.peek().filter(|_| !self.at_term()) else {
            return Err(self.cur.expected(A_SOURCES));
        };
        if reg_syntax(&t).is_some() {
            return Ok(SrcA::Reg(self.reg(A_SOURCES)?));
        }
        if t.kind == Tk::Ident {
            if let Some(s) = src_a_named(t.text) {
                self.cur.next();
                return Ok(s);
            }
            if src_b_named(t.text).is_some() {
                return Err(self.err(
                    &t,
                    format!("'{}' is not an A source; expected {A_SOURCES}", t.text),
                ));
            }
        }
        if t.is("#") {
            return Err(self.err(
                &t,
                "a constant can only be operand B; expected ".to_string() + A_SOURCES,
            ));
        }
        Err(self.cur.expected(A_SOURCES))
    }

    /// `#k`, `#-k`, `#0x…`; returns the value and the number token.
    fn constant(&mut self, lo: i64, hi: i64, what: &str) -> Result<i64, Err0> {
        let hash = self.cur.expect("#", &format!("{what} written #k"))?;
        let neg = self.cur.eat("-");
        let Some(t) = self.cur.peek().filter(|t| t.kind == Tk::Number) else {
            return Err(self
                .cur
                .expected(&format!("a number after '{}'", hash.text)));
        };
        self.cur.next();
        let v = parse_int(t.text).map_err(|m| self.err(&t, m))?;
        let v = if neg { -v } else { v };
        if v < lo || v > hi {
            let shown = if neg {
                format!("-{}", t.text)
            } else {
                t.text.to_string()
            };
            return Err(self.err(
                &t,
                format!("{what} out of range: expected {lo}..{hi}, found {shown}"),
            ));
        }
        Ok(v)
    }

    fn operand_b(&mut self) -> Result<OperandB, Err0> {
        let Some(t) = self.cur.peek().filter(|_| !self.at_term()) else {
            return Err(self.cur.expected(B_SOURCES));
        };
        if t.is("#") {
            return Ok(OperandB::Imm(self.constant(-2048, 2047, "constant")? as i16));
        }
        if reg_syntax(&t).is_some() {
            return Ok(OperandB::Src(SrcB::Reg(self.reg(B_SOURCES)?), Shift::None));
        }
        if t.kind == Tk::Ident {
            if let Some(s) = src_b_named(t.text) {
                self.cur.next();
                return Ok(OperandB::Src(s, Shift::None));
            }
            if src_a_named(t.text).is_some() {
                return Err(self.err(
                    &t,
                    format!("'{}' is not a B source; expected {B_SOURCES}", t.text),
                ));
            }
        }
        Err(self.cur.expected(B_SOURCES))
    }

    fn label(&mut self) -> Result<LabelRef, Err0> {
        const WHAT: &str = "a pseudo-branch label (L0..L15 or a name)";
        let Some(t) = self
            .cur
            .peek()
            .filter(|t| t.kind == Tk::Ident && !self.at_term())
        else {
            return Err(self.cur.expected(WHAT));
        };
        let digits = t.text.strip_prefix(['L', 'l']).unwrap_or("");
        if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
            let n = digits.parse::<u64>().unwrap_or(u64::MAX);
            if n >= TAGS as u64 {
                return Err(self.err(
                    &t,
                    format!(
                        "pseudo-branch label out of range: expected L0..L15, found '{}'",
                        t.text
                    ),
                ));
            }
            self.cur.next();
            return Ok(LabelRef::Tag(n as u8));
        }
        let ok = t
            .text
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && t.text
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(self.cur.expected(WHAT));
        }
        self.cur.next();
        Ok(LabelRef::Name {
            name: t.text.to_string(),
            line: self.cur.lineno,
            col: t.col,
        })
    }

    /// The context text up to the end of the line or the `;`.
    fn context(&mut self) -> Result<(Context, Option<LabelRef>), Err0> {
        let Some(mt) = self.cur.peek().filter(|_| !self.at_term()) else {
            return Err(self.cur.expected("an RC operation"));
        };
        let Some((op, cc)) = (mt.kind == Tk::Ident).then(|| mnemonic(mt.text)).flatten() else {
            return Err(self.err(
                &mt,
                format!(
                    "unknown RC operation '{}'{}",
                    mt.text,
                    lex::suggest(mt.text, all_mnemonics())
                ),
            ));
        };
        self.cur.next();
        let shape = op.shape();
        let mut c = Context {
            op,
            ..Context::KEEPP
        };
        let mut label = None;
        let default_b = OperandB::Src(SrcB::Reg(0), Shift::None);
        match shape {
            Shape::None => {}
            Shape::Branch => {
                c.cond = match cc {
                    Some(cc) => cc,
                    None => {
                        // `PBRAN EQ L1`: a condition word followed by the label.
                        let cond = self
                            .cur
                            .peek()
                            .filter(|t| t.kind == Tk::Ident)
                            .and_then(|t| Cond::from_name(t.text))
                            .filter(|_| self.cur.peek2().is_some_and(|t| t.kind == Tk::Ident));
                        if cond.is_some() {
                            self.cur.next();
                        }
                        cond.unwrap_or(Cond::Al)
                    }
                };
                c.b = OperandB::Imm(0);
                label = Some(self.label()?);
            }
            Shape::Target => {
                c.b = OperandB::Imm(0);
                label = Some(self.label()?);
            }
            Shape::Zport => {
                c.rd = self.reg("a base register r0..r15")?;
                c.b = OperandB::Imm(self.constant(0, 255, "position mask")? as i16);
            }
            Shape::DA | Shape::DB | Shape::DAB => {
                let (rd, wr) = self.dest()?;
                c.rd = rd;
                c.wr = wr;
                c.wo = true;
                if shape.uses_a() {
                    c.a = self.src_a()?;
                }
                c.b = if shape.uses_b() {
                    self.operand_b()?
                } else {
                    default_b
                };
            }
            Shape::AB => {
                c.a = self.src_a()?;
                c.b = self.operand_b()?;
            }
        }
        self.modifiers(&mut c)?;
        if let Err(e) = c.validate() {
            return Err(self.err(&mt, format!("invalid context: {e}")));
        }
        Ok((c, label))
    }

    /// Trailing `<<n`, `>>n`, `nout`, `?CC`, each at most once, in any order.
    fn modifiers(&mut self, c: &mut Context) -> Result<(), Err0> {
        let shape = c.op.shape();
        let name = c.op.mnemonic();
        let mut seen_shift = false;
        let mut seen_nout = false;
        let mut seen_cond = false;
        let mut allowed: Vec<&str> = Vec::new();
        let can_shift = matches!(shape, Shape::DA | Shape::DB | Shape::DAB);
        if can_shift {
            allowed.extend(["'<<n'", "'>>n'"]);
        }
        if shape.has_dest() {
            allowed.push("'nout'");
        }
        if shape.predicable() {
            allowed.push("'?CC'");
        }
        allowed.push(if self.in_stmt {
            "';'"
        } else {
            "the end of the context"
        });
        let expected = allowed.join(", ");
        while !self.at_term() {
            let Some(t) = self.cur.peek() else { break };
            if t.is("<<") || t.is(">>") {
                if !can_shift {
                    return Err(self.err(&t, format!("{name} has no output shift")));
                }
                if seen_shift {
                    return Err(self.err(&t, "duplicate output shift"));
                }
                seen_shift = true;
                self.cur.next();
                let Some(n) = self.cur.peek().filter(|n| n.kind == Tk::Number) else {
                    return Err(self.cur.expected("a shift amount 1..15"));
                };
                self.cur.next();
                let v = parse_int(n.text).map_err(|m| self.err(&n, m))?;
                if !(1..=15).contains(&v) {
                    return Err(self.err(
                        &n,
                        format!(
                            "shift amount out of range: expected 1..15, found {}",
                            n.text
                        ),
                    ));
                }
                let sh = if t.is("<<") {
                    Shift::Left(v as u8)
                } else {
                    Shift::Right(v as u8)
                };
                match &mut c.b {
                    OperandB::Src(_, s) => *s = sh,
                    OperandB::Imm(_) => {
                        return Err(self.err(&t, "a constant B operand (#k) takes no output shift"))
                    }
                }
            } else if t.is_word("nout") {
                if !shape.has_dest() {
                    return Err(self.err(&t, format!("{name} has no destination, so no 'nout'")));
                }
                if !c.wr {
                    return Err(self.err(
                        &t,
                        "'nout' needs a register destination (with 'out' nothing would be written)",
                    ));
                }
                if seen_nout {
                    return Err(self.err(&t, "duplicate 'nout'"));
                }
                seen_nout = true;
                self.cur.next();
                c.wo = false;
            } else if t.is("?") {
                if seen_cond {
                    return Err(self.err(&t, "duplicate predicate"));
                }
                if c.op == RcOp::Pbran {
                    return Err(self.err(
                        &t,
                        "PBRAN takes its condition in the mnemonic (e.g. PBRANEQ L1), not as ?CC",
                    ));
                }
                if !shape.predicable() {
                    return Err(self.err(&t, format!("{name} cannot be predicated")));
                }
                seen_cond = true;
                self.cur.next();
                let Some(cc) = self.cur.peek().filter(|t| t.kind == Tk::Ident) else {
                    return Err(self
                        .cur
                        .expected("a condition (AL, EQ, NE, LT, GE, GT, LE, NV)"));
                };
                let Some(cond) = Cond::from_name(cc.text) else {
                    return Err(self
                        .cur
                        .expected("a condition (AL, EQ, NE, LT, GE, GT, LE, NV)"));
                };
                self.cur.next();
                c.cond = cond;
            } else {
                return Err(self.cur.expected(&expected));
            }
        }
        Ok(())
    }
}

fn set_label(c: &mut Context, tag: u8) {
    c.b = OperandB::Imm(tag as i16);
}

/// Parse one context in canonical text (no `set` prefix, no `;`), e.g. `ADDAB out r1 #5 ?EQ`.
/// Labels must be tags `L0..L15`. Errors are located in the pseudo-file `<context>`.
pub fn parse_context(text: &str) -> Result<Context, AsmError> {
    let to_err = |e: Err0| AsmError::single(e.in_file("<context>"));
    if text.contains('\n') {
        return Err(to_err(Err0::new(1, 1, "", "a context is one line of text")));
    }
    let code = lex::strip_comment(text, false);
    let mut cur = Cursor::new(code, 1, lex::lex(code));
    let mut p = Parser {
        cur: &mut cur,
        in_stmt: false,
    };
    let (mut c, label) = p.context().map_err(to_err)?;
    match label {
        Some(LabelRef::Tag(t)) => set_label(&mut c, t),
        Some(LabelRef::Name { name, line, col }) => {
            return Err(to_err(Err0::new(
                line,
                col,
                &name,
                format!("symbolic label '{name}' needs a context file; write a tag L0..L15"),
            )))
        }
        None => {}
    }
    Ok(c)
}

/// A number token in `lo..=hi` (for `set CTX,LINE`).
fn small_number(cur: &mut Cursor<'_>, hi: u32, what: &str) -> Result<u32, Err0> {
    let expect = format!("{what} 0..{hi}");
    let Some(t) = cur.peek().filter(|t| t.kind == Tk::Number) else {
        return Err(cur.expected(&expect));
    };
    let v = parse_int(t.text).map_err(|m| err_at(cur.lineno, &t, m))?;
    if !(0..=hi as i64).contains(&v) {
        return Err(err_at(
            cur.lineno,
            &t,
            format!("{what} out of range: expected 0..{hi}, found {}", t.text),
        ));
    }
    cur.next();
    Ok(v as u32)
}

struct Pending {
    def: CtxDef,
    label: Option<LabelRef>,
}

/// Assemble a context file. `name` is used in diagnostics (`name:line:col: …`).
pub fn assemble_contexts(src: &str, name: &str) -> Result<ContextImages, AsmError> {
    let mut sink = Sink::new(name);
    let mut block = RowCol::Row;
    let mut pending: Vec<Pending> = Vec::new();
    let mut seen: HashMap<(u8, u8, u8), usize> = HashMap::new();
    let src = src.strip_prefix('\u{feff}').unwrap_or(src); // editors' byte-order mark
    for (i, raw) in src.lines().enumerate() {
        if sink.full() {
            break;
        }
        let lineno = i + 1;
        let code = lex::strip_comment(raw, false);
        let mut cur = Cursor::new(code, lineno, lex::lex(code));
        if let Err(e) = statements(&mut cur, &mut block, &mut pending, &mut seen) {
            sink.push(lex::bad_char_first(&cur.toks, e));
        }
    }
    // Give symbolic labels the tags no explicit `L<n>` uses, in order of first use.
    let mut used = [false; TAGS as usize];
    for p in &pending {
        if let Some(LabelRef::Tag(t)) = p.label {
            used[t as usize] = true;
        }
    }
    let explicit = used.iter().filter(|u| **u).count();
    let mut tags: Vec<(String, u8)> = Vec::new();
    let mut defs = Vec::with_capacity(pending.len());
    for mut p in pending {
        match p.label {
            Some(LabelRef::Tag(t)) => set_label(&mut p.def.context, t),
            Some(LabelRef::Name { name, line, col }) => {
                let tag = match tags.iter().find(|(n, _)| *n == name) {
                    Some((_, t)) => Some(*t),
                    None => match used.iter().position(|u| !*u) {
                        Some(t) => {
                            used[t] = true;
                            tags.push((name.clone(), t as u8));
                            Some(t as u8)
                        }
                        None => {
                            sink.push(Err0::new(
                                line,
                                col,
                                &name,
                                format!(
                                    "no pseudo-branch tag left for label '{name}': {TAGS} tags \
                                     (L0..L15) exist, {explicit} used as L<n> and {} by names",
                                    tags.len()
                                ),
                            ));
                            None
                        }
                    },
                };
                if let Some(t) = tag {
                    set_label(&mut p.def.context, t);
                }
            }
            None => {}
        }
        defs.push(p.def);
    }
    sink.finish()?;
    let image = |b: RowCol| {
        let words = defs
            .iter()
            .filter(|d| d.block == b)
            .map(|d| (d.ctx as usize + 1) * SETS as usize)
            .max()
            .unwrap_or(0);
        let mut v = vec![Context::KEEPP.encode(); words];
        for d in defs.iter().filter(|d| d.block == b) {
            v[d.ctx as usize * SETS as usize + d.set as usize] = d.context.encode();
        }
        v
    };
    Ok(ContextImages {
        name: name.to_string(),
        row: image(RowCol::Row),
        col: image(RowCol::Col),
        defs,
        tags,
    })
}

/// Every statement of one line.
fn statements(
    cur: &mut Cursor<'_>,
    block: &mut RowCol,
    pending: &mut Vec<Pending>,
    seen: &mut HashMap<(u8, u8, u8), usize>,
) -> Result<(), Err0> {
    while let Some(t) = cur.peek() {
        if t.is_word("set") {
            cur.next();
            let ctx = small_number(cur, CONTEXTS_PER_SET - 1, "context index")?;
            cur.expect(",", "',' between the context index and the line")?;
            let set = small_number(cur, SETS - 1, "line (set)")?;
            let mut p = Parser {
                cur: &mut *cur,
                in_stmt: true,
            };
            let (context, label) = p.context()?;
            cur.expect(";", "';' to end the statement")?;
            let key = (*block as u8, ctx as u8, set as u8);
            if let Some(prev) = seen.get(&key) {
                let b = if *block == RowCol::Row {
                    "row"
                } else {
                    "column"
                };
                return Err(err_at(
                    cur.lineno,
                    &t,
                    format!(
                        "context {ctx}, line {set} of the {b} block is already defined at line {prev}"
                    ),
                ));
            }
            seen.insert(key, cur.lineno);
            pending.push(Pending {
                def: CtxDef {
                    block: *block,
                    ctx: ctx as u8,
                    set: set as u8,
                    context,
                    line: cur.lineno,
                    col: t.col,
                },
                label,
            });
        } else if t.kind == Tk::Ident && t.text.starts_with('.') {
            if !t.text.eq_ignore_ascii_case(".block") {
                return Err(err_at(
                    cur.lineno,
                    &t,
                    format!("unknown directive '{}' (expected .block row|col)", t.text),
                ));
            }
            cur.next();
            let what = "'row' or 'col' after .block";
            let Some(b) = cur.peek().filter(|b| b.kind == Tk::Ident) else {
                return Err(cur.expected(what));
            };
            *block = match b.text.to_ascii_lowercase().as_str() {
                "row" => RowCol::Row,
                "col" | "column" => RowCol::Col,
                _ => return Err(cur.expected(what)),
            };
            cur.next();
            if !cur.at_end() && !cur.peek().is_some_and(|t| t.is(";")) {
                return Err(cur.expected("the end of the line after the .block directive"));
            }
            cur.eat(";");
        } else if t.is(";") {
            cur.next(); // empty statement
        } else {
            return Err(cur.expected("'set CTX,LINE CONTEXT;' or a .block directive"));
        }
    }
    Ok(())
}

/// `set k,s TEXT;` for a decodable word, else `// set k,s: invalid context 0x…: reason`.
pub fn context_line(ctx: u32, set: u32, word: u32) -> String {
    match Context::decode(word) {
        Ok(c) => format!("set {ctx},{set} {c};"),
        Err(e) => format!("// set {ctx},{set}: invalid context {word:#010x}: {e}"),
    }
}

/// Context source for two block images (context-major), which assembles back to the same
/// images. KEEPP slots are left out, except one that keeps a block's length.
pub fn disassemble_contexts(row: &[u32], col: &[u32]) -> String {
    let mut s = String::new();
    for (b, words) in [("row", row), ("col", col)] {
        if words.is_empty() {
            continue;
        }
        let n_ctx = words.len().div_ceil(SETS as usize);
        let _ = writeln!(s, "// {b} block: {n_ctx} contexts, {} words", words.len());
        let _ = writeln!(s, ".block {b}");
        let last = words.len() - 1;
        for (i, w) in words.iter().enumerate() {
            let (k, set) = (i as u32 / SETS, i as u32 % SETS);
            let keep_length = i == last && words[last / 8 * 8..].iter().all(|w| *w == 0);
            if *w != 0 || keep_length {
                let _ = writeln!(s, "{}", context_line(k, set, *w));
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_canonical_forms() {
        for t in [
            "SUBAB r10 r6 r11",
            "ADDAB out r1 #5 ?EQ",
            "MULAB r3 r1 FBA >>12",
            "BYPAS r2 N nout",
            "PBRANEQ L1",
            "PTARG L1",
            "ZSTOR r10 #0x03",
            "KEEPP",
            "CMPAB r1 #-3 ?GT",
            "INCMT r1 r1 <<2 nout ?LE",
        ] {
            assert_eq!(parse_context(t).map(|c| c.to_string()), Ok(t.to_string()));
        }
    }

    #[test]
    fn aliases_and_case() {
        assert_eq!(
            parse_context("mov r0 r1").unwrap().to_string(),
            "BYPAS r0 r1"
        );
        assert_eq!(
            parse_context("pbr ne l3").unwrap().to_string(),
            "PBRANNE L3"
        );
        assert_eq!(parse_context("PBRAN L2").unwrap().to_string(), "PBRAN L2");
    }

    #[test]
    fn symbolic_tags_avoid_explicit_ones() {
        let src =
            "set 0,0 PBRANEQ done;\nset 1,0 PBRAN L0;\nset 2,0 PTARG done;\nset 3,0 PTARG next;";
        let c = assemble_contexts(src, "t.ctx").unwrap();
        assert_eq!(c.tags, vec![("done".into(), 1), ("next".into(), 2)]);
    }
}
