//! TinyRISC assembler (docs/isa.md §2; syntax in §4): what [`Instr`]'s `Display` prints,
//! plus labels, expressions, the directives `.org .word .space .entry .equ` and a few
//! pseudo-instructions (`li`, `move`, `b`, `beqz`…). A branch target that involves a label
//! assembles to `target - (pc + 1)`; a plain number is the raw offset, which is what the
//! disassembler prints.

use super::error::{AsmError, Err0, Sink};
use super::lex::{self, err_at, parse_int, Cursor, Tk, Token};
use crate::image::Segment;
use crate::isa::{Dist, FbRef, Instr, Lines, Opc, RowCol};
use std::collections::{BTreeMap, HashMap};

/// Largest program the assembler emits, in words: keeps a stray `.space` from exhausting
/// memory (the model's external memory is 1 Mi words by default, 256 Mi at most).
pub const MAX_PROGRAM_WORDS: u64 = 1 << 24;

/// A symbol: a label (an address) or an `.equ` constant.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Symbol {
    pub value: i64,
    /// Labels and expressions built on them are addresses; branches to an address
    /// assemble pc-relative.
    pub address: bool,
    /// Definition line; 0 for predefined symbols.
    pub line: usize,
}

/// An assembled TinyRISC source.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Program {
    pub name: String,
    pub segments: Vec<Segment>,
    /// Source line of every word, parallel to `segments`.
    pub lines: Vec<Vec<usize>>,
    pub entry: u32,
    pub symbols: BTreeMap<String, Symbol>,
}

impl Program {
    /// The source line that produced the word at `addr`.
    pub fn line_of(&self, addr: u32) -> Option<usize> {
        self.segments.iter().zip(&self.lines).find_map(|(s, l)| {
            let off = addr.checked_sub(s.addr)? as usize;
            l.get(off).copied()
        })
    }

    /// Labels (address symbols), by address, for listings.
    pub fn labels(&self) -> BTreeMap<u32, Vec<String>> {
        let mut m: BTreeMap<u32, Vec<String>> = BTreeMap::new();
        for (name, s) in &self.symbols {
            if s.address && s.line > 0 && (0..=u32::MAX as i64).contains(&s.value) {
                m.entry(s.value as u32).or_default().push(name.clone());
            }
        }
        m
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Shl,
    Shr,
    And,
    Or,
    Xor,
}

#[derive(Clone, Debug)]
enum Expr {
    Num(i64),
    Sym { name: String, col: usize },
    Neg(Box<Expr>),
    Not(Box<Expr>),
    Bin(BinOp, Box<Expr>, Box<Expr>, usize),
}

#[derive(Clone, Copy, Debug)]
struct Val {
    v: i64,
    addr: bool,
}

#[derive(Clone, Debug)]
enum OpKind {
    Reg(u8),
    Expr(Expr),
    /// `off($r)`; `off` absent in `($r)`.
    Mem(Option<Expr>, u8),
}

#[derive(Clone, Debug)]
struct Operand {
    kind: OpKind,
    col: usize,
    text: String,
}

#[derive(Clone, Debug)]
enum Stmt {
    Instr {
        mnem: String,
        col: usize,
        ops: Vec<Operand>,
    },
    Words(Vec<Operand>),
    Space(u32),
    Entry(Operand),
}

#[derive(Clone, Debug)]
struct Item {
    line: usize,
    addr: u32,
    size: u32,
    eol_col: usize,
    stmt: Stmt,
}

/// Mnemonics with their operand syntax (for messages and `--help`-like hints).
pub const SYNTAX: &[(&str, &str)] = &[
    ("add", "$rd, $rs, $rt"),
    ("sub", "$rd, $rs, $rt"),
    ("and", "$rd, $rs, $rt"),
    ("or", "$rd, $rs, $rt"),
    ("xor", "$rd, $rs, $rt"),
    ("nor", "$rd, $rs, $rt"),
    ("sll", "$rd, $rs, $rt"),
    ("srl", "$rd, $rs, $rt"),
    ("sra", "$rd, $rs, $rt"),
    ("slt", "$rd, $rs, $rt"),
    ("sltu", "$rd, $rs, $rt"),
    ("mul", "$rd, $rs, $rt"),
    ("addi", "$rt, $rs, simm16"),
    ("andi", "$rt, $rs, uimm16"),
    ("ori", "$rt, $rs, uimm16"),
    ("xori", "$rt, $rs, uimm16"),
    ("slli", "$rt, $rs, shamt"),
    ("srli", "$rt, $rs, shamt"),
    ("srai", "$rt, $rs, shamt"),
    ("slti", "$rt, $rs, simm16"),
    ("sltiu", "$rt, $rs, simm16"),
    ("lui", "$rt, uimm16"),
    ("lw", "$rt, offset($rs)"),
    ("sw", "$rt, offset($rs)"),
    ("beq", "$rs, $rt, target"),
    ("bne", "$rs, $rt, target"),
    ("blt", "$rs, $rt, target"),
    ("bge", "$rs, $rt, target"),
    ("j", "target"),
    ("jal", "[$rt,] target"),
    ("jr", "$rs"),
    ("halt", ""),
    ("nop", ""),
    ("ldctx", "$rs, set, block, ctx, count"),
    ("ldfb", "$rs, fbset, bank, $rfb, words"),
    ("stfb", "$rs, fbset, bank, $rfb, words"),
    ("dbcb", "line, scope, rc, ctx, fbset, addr[, dist]"),
    ("cbcast", "line, scope, rc, ctx"),
    ("sbcb", "line, scope, rc, ctx, fbset, bank, addr[, dist]"),
    ("wfbi", "line, rc, fbset, bank, addr"),
    ("wfb", "line, rc, fbset, bank, $ra"),
    ("rcrisc", "$rd, row, col"),
    ("zclr", "$rs"),
    ("zrdz", "$rd, $rs"),
    ("zrdc", "$rd, $rs"),
    ("dwait", ""),
    ("rcawk", "$rd"),
    ("li", "$rt, imm32"),
    ("la", "$rt, imm32"),
    ("move", "$rd, $rs"),
    ("not", "$rd, $rs"),
    ("neg", "$rd, $rs"),
    ("b", "target"),
    ("beqz", "$rs, target"),
    ("bnez", "$rs, target"),
    ("bgt", "$rs, $rt, target"),
    ("ble", "$rs, $rt, target"),
];

const DIRECTIVES: [&str; 5] = [".org", ".word", ".space", ".entry", ".equ"];

fn syntax_of(m: &str) -> Option<&'static str> {
    SYNTAX.iter().find(|(n, _)| *n == m).map(|(_, s)| *s)
}

/// Words a mnemonic emits (known in pass 1, so labels get their addresses).
fn size_of(m: &str) -> u32 {
    match m {
        "li" | "la" => 2,
        _ => 1,
    }
}

/// `$N` / `rN` register syntax: `None` if not register-shaped, else the number.
fn reg_syntax(t: &Token<'_>) -> Option<u64> {
    if t.kind != Tk::Ident {
        return None;
    }
    let rest = t
        .text
        .strip_prefix('$')
        .or_else(|| t.text.strip_prefix(['r', 'R']))?;
    if t.text.starts_with('$') && !rest.bytes().all(|b| b.is_ascii_digit()) {
        return Some(u64::MAX); // `$foo`, `$`: register-shaped but wrong
    }
    if rest.is_empty() || !rest.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some(rest.parse::<u64>().unwrap_or(u64::MAX))
}

fn valid_symbol(t: &Token<'_>) -> bool {
    t.kind == Tk::Ident && !t.text.contains('$') && reg_syntax(t).is_none() && t.text != "."
}

const MAX_DEPTH: usize = 64;

struct ExprParser<'c, 'a> {
    cur: &'c mut Cursor<'a>,
    depth: usize,
}

impl ExprParser<'_, '_> {
    fn parse(&mut self) -> Result<Expr, Err0> {
        self.binary(0)
    }

    /// Precedence climbing; level 0 is `|`, 5 is `* / %`.
    fn binary(&mut self, level: usize) -> Result<Expr, Err0> {
        const LEVELS: [&[(&str, BinOp)]; 6] = [
            &[("|", BinOp::Or)],
            &[("^", BinOp::Xor)],
            &[("&", BinOp::And)],
            &[("<<", BinOp::Shl), (">>", BinOp::Shr)],
            &[("+", BinOp::Add), ("-", BinOp::Sub)],
            &[("*", BinOp::Mul), ("/", BinOp::Div), ("%", BinOp::Rem)],
        ];
        if level == LEVELS.len() {
            return self.unary();
        }
        let mut lhs = self.binary(level + 1)?;
        'outer: loop {
            for (p, op) in LEVELS[level] {
                if let Some(t) = self.cur.peek().filter(|t| t.is(p)) {
                    self.cur.next();
                    let rhs = self.binary(level + 1)?;
                    lhs = Expr::Bin(*op, Box::new(lhs), Box::new(rhs), t.col);
                    continue 'outer;
                }
            }
            return Ok(lhs);
        }
    }

    fn unary(&mut self) -> Result<Expr, Err0> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self
                .cur
                .expected("a shallower expression (nesting limit 64)"));
        }
        let r = self.unary_inner();
        self.depth -= 1;
        r
    }

    fn unary_inner(&mut self) -> Result<Expr, Err0> {
        let Some(t) = self.cur.peek() else {
            return Err(self.cur.expected("a number or symbol"));
        };
        if t.is("-") {
            self.cur.next();
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        if t.is("~") {
            self.cur.next();
            return Ok(Expr::Not(Box::new(self.unary()?)));
        }
        if t.is("+") {
            self.cur.next();
            return self.unary();
        }
        if t.is("(") {
            self.cur.next();
            let e = self.binary(0)?;
            self.cur.expect(")", "')'")?;
            return Ok(e);
        }
        match t.kind {
            Tk::Number => {
                self.cur.next();
                parse_int(t.text)
                    .map(Expr::Num)
                    .map_err(|m| err_at(self.cur.lineno, &t, m))
            }
            Tk::Ident if reg_syntax(&t).is_some() => Err(err_at(
                self.cur.lineno,
                &t,
                format!("expected a number or symbol, found register '{}'", t.text),
            )),
            Tk::Ident if valid_symbol(&t) => {
                self.cur.next();
                Ok(Expr::Sym {
                    name: t.text.to_string(),
                    col: t.col,
                })
            }
            _ => Err(self.cur.expected("a number or symbol")),
        }
    }
}

type Symbols = HashMap<String, Symbol>;

fn eval(e: &Expr, syms: &Symbols, lineno: usize, note: &str) -> Result<Val, Err0> {
    Ok(match e {
        Expr::Num(v) => Val { v: *v, addr: false },
        Expr::Sym { name, col } => match syms.get(name) {
            Some(s) => Val {
                v: s.value,
                addr: s.address,
            },
            None => {
                let hint = lex::suggest(name, syms.keys().map(|k| k.as_str()));
                let ctx = if name.starts_with("__ctx_") {
                    " (the context layout symbols exist only when a context file is assembled \
                     with the program)"
                } else {
                    note
                };
                return Err(Err0::new(
                    lineno,
                    *col,
                    name,
                    format!("unknown symbol '{name}'{hint}{ctx}"),
                ));
            }
        },
        Expr::Neg(x) => {
            let a = eval(x, syms, lineno, note)?;
            Val {
                v: a.v.wrapping_neg(),
                addr: false,
            }
        }
        Expr::Not(x) => Val {
            v: !eval(x, syms, lineno, note)?.v,
            addr: false,
        },
        Expr::Bin(op, a, b, col) => {
            let a = eval(a, syms, lineno, note)?;
            let b = eval(b, syms, lineno, note)?;
            let fail = |m: &str| Err0::new(lineno, *col, "", m.to_string());
            let v = match op {
                BinOp::Add => a.v.checked_add(b.v),
                BinOp::Sub => a.v.checked_sub(b.v),
                BinOp::Mul => a.v.checked_mul(b.v),
                BinOp::Div | BinOp::Rem if b.v == 0 => return Err(fail("division by zero")),
                BinOp::Div => a.v.checked_div(b.v),
                BinOp::Rem => a.v.checked_rem(b.v),
                BinOp::Shl | BinOp::Shr if !(0..64).contains(&b.v) => {
                    return Err(fail("shift count outside 0..63"))
                }
                BinOp::Shl => Some(a.v.wrapping_shl(b.v as u32)),
                BinOp::Shr => Some(a.v.wrapping_shr(b.v as u32)),
                BinOp::And => Some(a.v & b.v),
                BinOp::Or => Some(a.v | b.v),
                BinOp::Xor => Some(a.v ^ b.v),
            };
            let Some(v) = v else {
                return Err(fail("arithmetic overflow in expression"));
            };
            let addr = match op {
                BinOp::Add => a.addr || b.addr,
                BinOp::Sub => a.addr && !b.addr,
                _ => false,
            };
            Val { v, addr }
        }
    })
}

/// Parse one operand: a register, `off($r)`, `($r)` or an expression.
fn operand(cur: &mut Cursor<'_>) -> Result<Operand, Err0> {
    let first = cur.pos;
    let Some(t) = cur.peek() else {
        return Err(cur.expected("an operand"));
    };
    let reg = |cur: &mut Cursor<'_>| -> Result<u8, Err0> {
        match cur.peek() {
            Some(t) => match reg_syntax(&t) {
                Some(n) if n <= 15 => {
                    cur.next();
                    Ok(n as u8)
                }
                Some(_) => Err(err_at(
                    cur.lineno,
                    &t,
                    format!("expected a register $0..$15, found '{}'", t.text),
                )),
                None => Err(cur.expected("a register $0..$15")),
            },
            None => Err(cur.expected("a register $0..$15")),
        }
    };
    let kind = if reg_syntax(&t).is_some() {
        OpKind::Reg(reg(cur)?)
    } else if t.is("(") && cur.peek2().is_some_and(|t| reg_syntax(&t).is_some()) {
        cur.next();
        let r = reg(cur)?;
        cur.expect(")", "')' after the base register")?;
        OpKind::Mem(None, r)
    } else {
        let e = ExprParser {
            cur: &mut *cur,
            depth: 0,
        }
        .parse()?;
        if cur.eat("(") {
            let r = reg(cur)?;
            cur.expect(")", "')' after the base register")?;
            OpKind::Mem(Some(e), r)
        } else {
            OpKind::Expr(e)
        }
    };
    Ok(Operand {
        kind,
        col: t.col,
        text: cur.text_since(first).to_string(),
    })
}

/// Comma-separated operands up to the end of the line.
fn operands(cur: &mut Cursor<'_>) -> Result<Vec<Operand>, Err0> {
    let mut v = Vec::new();
    if cur.at_end() {
        return Ok(v);
    }
    loop {
        v.push(operand(cur)?);
        if cur.at_end() {
            return Ok(v);
        }
        if !cur.eat(",") {
            return Err(cur.expected("',' or the end of the line"));
        }
    }
}

/// Pass-1 state.
struct Asm {
    syms: Symbols,
    items: Vec<Item>,
    pc: u64,
    total: u64,
    entry_seen: Option<usize>,
}

const EQU_NOTE: &str = " (.org, .space and .equ may only use symbols defined above them)";

impl Asm {
    fn define(&mut self, name: &str, line: usize, t: &Token<'_>, sym: Symbol) -> Result<(), Err0> {
        if let Some(prev) = self.syms.get(name) {
            let where_ = if prev.line == 0 {
                "predefined (context layout)".to_string()
            } else {
                format!("already defined at line {}", prev.line)
            };
            return Err(err_at(
                line,
                t,
                format!("duplicate symbol '{name}': {where_}"),
            ));
        }
        self.syms.insert(name.to_string(), sym);
        Ok(())
    }

    /// A pass-1 expression: value, column and source text.
    fn const_expr(&self, cur: &mut Cursor<'_>, what: &str) -> Result<(i64, usize, String), Err0> {
        let Some(t) = cur.peek() else {
            return Err(cur.expected(what));
        };
        let first = cur.pos;
        let e = ExprParser {
            cur: &mut *cur,
            depth: 0,
        }
        .parse()?;
        let v = eval(&e, &self.syms, cur.lineno, EQU_NOTE)?;
        Ok((v.v, t.col, cur.text_since(first).to_string()))
    }

    fn emit(
        &mut self,
        line: usize,
        size: u32,
        eol_col: usize,
        t: &Token<'_>,
        stmt: Stmt,
    ) -> Result<(), Err0> {
        let end = self.pc + size as u64;
        if end > 1 << 32 {
            return Err(err_at(
                line,
                t,
                "the program runs past word address 0xffffffff",
            ));
        }
        self.total += size as u64;
        if self.total > MAX_PROGRAM_WORDS {
            return Err(err_at(
                line,
                t,
                format!("the program exceeds {MAX_PROGRAM_WORDS} words"),
            ));
        }
        self.items.push(Item {
            line,
            addr: self.pc as u32,
            size,
            eol_col,
            stmt,
        });
        self.pc = end;
        Ok(())
    }

    fn line(&mut self, cur: &mut Cursor<'_>) -> Result<(), Err0> {
        let line = cur.lineno;
        // Labels.
        while let (Some(t), Some(c)) = (cur.peek(), cur.peek2()) {
            if !(t.kind == Tk::Ident && c.is(":")) {
                break;
            }
            if !valid_symbol(&t) {
                return Err(err_at(
                    line,
                    &t,
                    format!("'{}' cannot be a label (it reads as a register)", t.text),
                ));
            }
            let sym = Symbol {
                value: self.pc as i64,
                address: true,
                line,
            };
            self.define(t.text, line, &t, sym)?;
            cur.next();
            cur.next();
        }
        let Some(t) = cur.next() else { return Ok(()) };
        if t.kind != Tk::Ident {
            cur.pos -= 1;
            let hint = if t.is("#") {
                " ('#' does not start a comment: use // or ;)"
            } else {
                ""
            };
            let mut e = cur.expected("a label, instruction or directive");
            e.message.push_str(hint);
            return Err(e);
        }
        let lower = t.text.to_ascii_lowercase();
        if lower.starts_with('.') {
            return self.directive(cur, &t, &lower);
        }
        if syntax_of(&lower).is_none() {
            let hint = lex::suggest(&lower, SYNTAX.iter().map(|(n, _)| *n));
            return Err(err_at(
                line,
                &t,
                format!("unknown instruction '{}'{hint}", t.text),
            ));
        }
        let ops = operands(cur)?;
        let eol = cur.eol_col;
        self.emit(
            line,
            size_of(&lower),
            eol,
            &t,
            Stmt::Instr {
                mnem: lower,
                col: t.col,
                ops,
            },
        )
    }

    fn directive(&mut self, cur: &mut Cursor<'_>, t: &Token<'_>, d: &str) -> Result<(), Err0> {
        let line = cur.lineno;
        match d {
            ".org" => {
                let (v, col, text) = self.const_expr(cur, "an address after .org")?;
                if !(0..=u32::MAX as i64).contains(&v) {
                    return Err(Err0::new(
                        line,
                        col,
                        &text,
                        format!(".org address out of range: expected 0..0xffffffff, found {v}"),
                    ));
                }
                self.pc = v as u64;
            }
            ".space" => {
                let (v, col, text) = self.const_expr(cur, "a word count after .space")?;
                if !(0..=MAX_PROGRAM_WORDS as i64).contains(&v) {
                    return Err(Err0::new(
                        line,
                        col,
                        &text,
                        format!(
                            ".space count out of range: expected 0..{MAX_PROGRAM_WORDS}, found {v}"
                        ),
                    ));
                }
                if v > 0 {
                    self.emit(line, v as u32, cur.eol_col, t, Stmt::Space(v as u32))?;
                }
            }
            ".word" => {
                let ops = operands(cur)?;
                if ops.is_empty() {
                    return Err(cur.expected("one or more values after .word"));
                }
                let n = ops.len() as u32;
                self.emit(line, n, cur.eol_col, t, Stmt::Words(ops))?;
            }
            ".entry" => {
                if let Some(prev) = self.entry_seen {
                    return Err(err_at(
                        line,
                        t,
                        format!("duplicate .entry: already set at line {prev}"),
                    ));
                }
                let op = operand(cur)?;
                self.entry_seen = Some(line);
                self.items.push(Item {
                    line,
                    addr: self.pc as u32,
                    size: 0,
                    eol_col: cur.eol_col,
                    stmt: Stmt::Entry(op),
                });
            }
            ".equ" => {
                let Some(n) = cur.peek().filter(valid_symbol) else {
                    return Err(cur.expected("a symbol name after .equ"));
                };
                cur.next();
                cur.expect(",", "',' between the .equ name and its value")?;
                if cur.at_end() {
                    return Err(cur.expected("a value"));
                }
                let e = ExprParser {
                    cur: &mut *cur,
                    depth: 0,
                }
                .parse()?;
                let v = eval(&e, &self.syms, line, EQU_NOTE)?;
                self.define(
                    n.text,
                    line,
                    &n,
                    Symbol {
                        value: v.v,
                        address: v.addr,
                        line,
                    },
                )?;
            }
            _ => {
                let hint = lex::suggest(d, DIRECTIVES);
                return Err(err_at(
                    line,
                    t,
                    format!(
                        "unknown directive '{}'{hint} (expected .org, .word, .space, .entry or .equ)",
                        t.text
                    ),
                ));
            }
        }
        if !cur.at_end() {
            return Err(cur.expected("the end of the line"));
        }
        Ok(())
    }
}

/// Pass-2 view of one instruction's operands.
struct Args<'s> {
    mnem: &'s str,
    syntax: &'static str,
    ops: &'s [Operand],
    syms: &'s Symbols,
    line: usize,
    col: usize,
    eol_col: usize,
    pc: u32,
}

impl Args<'_> {
    fn names(&self) -> Vec<&'static str> {
        self.syntax
            .split(',')
            .map(|s| s.trim().trim_matches(['[', ']']).trim())
            .filter(|s| !s.is_empty())
            .collect()
    }

    fn usage(&self) -> String {
        if self.syntax.is_empty() {
            format!("{} takes no operands", self.mnem)
        } else {
            format!("{} takes {}", self.mnem, self.syntax)
        }
    }

    fn count(&self, lo: usize, hi: usize) -> Result<(), Err0> {
        let n = self.ops.len();
        if n < lo {
            let names = self.names();
            let missing = names.get(n).copied().unwrap_or("operand");
            return Err(Err0::new(
                self.line,
                self.eol_col,
                "",
                format!("missing operand '{missing}': {}", self.usage()),
            ));
        }
        if n > hi {
            let o = &self.ops[hi];
            return Err(Err0::new(
                self.line,
                o.col,
                &o.text,
                format!("unexpected operand '{}': {}", o.text, self.usage()),
            ));
        }
        Ok(())
    }

    fn at(&self, o: &Operand, msg: String) -> Err0 {
        Err0::new(self.line, o.col, &o.text, msg)
    }

    fn reg(&self, i: usize, name: &str) -> Result<u8, Err0> {
        let o = &self.ops[i];
        match o.kind {
            OpKind::Reg(r) => Ok(r),
            _ => Err(self.at(
                o,
                format!("expected a register $0..$15 for {name}, found '{}'", o.text),
            )),
        }
    }

    fn value(&self, i: usize, name: &str) -> Result<Val, Err0> {
        let o = &self.ops[i];
        match &o.kind {
            OpKind::Expr(e) => eval(e, self.syms, self.line, ""),
            OpKind::Reg(_) => Err(self.at(
                o,
                format!("expected a number for {name}, found register '{}'", o.text),
            )),
            OpKind::Mem(..) => Err(self.at(
                o,
                format!("expected a number for {name}, found '{}'", o.text),
            )),
        }
    }

    fn range_err(&self, i: usize, name: &str, lo: i64, hi: i64, v: i64, hex: bool) -> Err0 {
        let o = &self.ops[i];
        let hexs = |v: i64| {
            if v < 0 {
                format!("-{:#x}", v.unsigned_abs())
            } else {
                format!("{v:#x}")
            }
        };
        // A literal is quoted as written; a computed value is shown with its expression.
        let literal = o.text == v.to_string()
            || parse_int(&o.text) == Ok(v)
            || o.text.strip_prefix('-').map(parse_int) == Some(Ok(-v));
        let (shown, quoted) = if literal {
            (o.text.clone(), String::new())
        } else if hex {
            (hexs(v), format!(" ('{}')", o.text))
        } else {
            (v.to_string(), format!(" ('{}')", o.text))
        };
        let (l, h) = if hex {
            (hexs(lo), hexs(hi))
        } else {
            (lo.to_string(), hi.to_string())
        };
        self.at(
            o,
            format!("{name} out of range: expected {l}..{h}, found {shown}{quoted}"),
        )
    }

    fn int(&self, i: usize, name: &str, lo: i64, hi: i64) -> Result<i64, Err0> {
        let v = self.value(i, name)?.v;
        if v < lo || v > hi {
            return Err(self.range_err(i, name, lo, hi, v, hi >= 0xffff));
        }
        Ok(v)
    }

    fn uint(&self, i: usize, name: &str, max: u32) -> Result<u32, Err0> {
        Ok(self.int(i, name, 0, max as i64)? as u32)
    }

    /// 0/1, or `row`/`col`.
    fn rowcol(&self, i: usize, name: &str) -> Result<RowCol, Err0> {
        if let OpKind::Expr(Expr::Sym { name: s, .. }) = &self.ops[i].kind {
            match s.to_ascii_lowercase().as_str() {
                "row" => return Ok(RowCol::Row),
                "col" | "column" => return Ok(RowCol::Col),
                _ => {}
            }
        }
        Ok(if self.uint(i, name, 1)? == 1 {
            RowCol::Col
        } else {
            RowCol::Row
        })
    }

    fn mem(&self, i: usize) -> Result<(i16, u8), Err0> {
        let o = &self.ops[i];
        let (e, r) = match &o.kind {
            OpKind::Mem(e, r) => (e.as_ref(), *r),
            OpKind::Expr(e) => (Some(e), 0),
            OpKind::Reg(_) => {
                return Err(self.at(
                    o,
                    format!(
                        "expected offset($rs), found register '{}' (write 0({}))",
                        o.text, o.text
                    ),
                ))
            }
        };
        let v = match e {
            Some(e) => eval(e, self.syms, self.line, "")?.v,
            None => 0,
        };
        if !(-32768..=32767).contains(&v) {
            return Err(self.range_err(i, "offset", -32768, 32767, v, false));
        }
        Ok((v as i16, r))
    }

    /// Branch offset: `target - (pc + 1)` for an address, the number itself otherwise.
    fn branch(&self, i: usize) -> Result<i16, Err0> {
        let v = self.value(i, "the branch target")?;
        let off = if v.addr {
            v.v.wrapping_sub(self.pc as i64 + 1)
        } else {
            v.v
        };
        if !(-32768..=32767).contains(&off) {
            let o = &self.ops[i];
            return Err(self.at(
                o,
                format!(
                    "branch target out of reach: offset {off} outside -32768..32767 ('{}')",
                    o.text
                ),
            ));
        }
        Ok(off as i16)
    }

    fn jump(&self, i: usize) -> Result<u16, Err0> {
        Ok(self.uint(i, "jump target", 0xffff)? as u16)
    }

    fn lines(&self, line: usize, scope: usize, rc: usize) -> Result<Lines, Err0> {
        let l = self.uint(line, "line", 7)? as u8;
        let s = self.uint(scope, "scope", 1)?;
        let rc = self.rowcol(rc, "rc")?;
        if s == 0 && l != 0 {
            let o = &self.ops[line];
            return Err(self.at(
                o,
                format!(
                    "with scope 0 (all lines) the line must be 0, found {l} (use scope 1 for one line)"
                ),
            ));
        }
        Ok(Lines {
            rc,
            only: (s == 1).then_some(l),
        })
    }

    fn dist(&self, i: usize) -> Result<Dist, Err0> {
        if i >= self.ops.len() {
            return Ok(Dist::All);
        }
        let v = self.uint(i, "dist", 2)?;
        Ok(Dist::from_code(v).unwrap_or(Dist::All))
    }

    fn r3(&self, op: Opc) -> Result<Vec<Instr>, Err0> {
        self.count(3, 3)?;
        Ok(vec![Instr::Alu {
            op,
            rd: self.reg(0, "$rd")?,
            rs: self.reg(1, "$rs")?,
            rt: self.reg(2, "$rt")?,
        }])
    }

    fn encode(&self) -> Result<Vec<Instr>, Err0> {
        use Instr as I;
        let one = |i: Instr| Ok(vec![i]);
        let m = self.mnem;
        match m {
            "add" => self.r3(Opc::Add),
            "sub" => self.r3(Opc::Sub),
            "and" => self.r3(Opc::And),
            "or" => self.r3(Opc::Or),
            "xor" => self.r3(Opc::Xor),
            "nor" => self.r3(Opc::Nor),
            "sll" => self.r3(Opc::Sll),
            "srl" => self.r3(Opc::Srl),
            "sra" => self.r3(Opc::Sra),
            "slt" => self.r3(Opc::Slt),
            "sltu" => self.r3(Opc::Sltu),
            "mul" => self.r3(Opc::Mul),
            "addi" | "andi" | "ori" | "xori" | "slli" | "srli" | "srai" | "slti" | "sltiu" => {
                let op = Opc::ALL
                    .iter()
                    .copied()
                    .find(|o| o.is_alu_i() && o.name_i() == m)
                    .unwrap_or(Opc::Add);
                self.count(3, 3)?;
                let rt = self.reg(0, "$rt")?;
                let rs = self.reg(1, "$rs")?;
                let imm = if op.imm_is_shamt() {
                    self.uint(2, "shift amount", 31)? as u16
                } else if op.imm_signed() {
                    self.int(2, "immediate", -32768, 32767)? as i16 as u16
                } else {
                    self.uint(2, "immediate", 0xffff)? as u16
                };
                one(I::AluI { op, rt, rs, imm })
            }
            "lui" => {
                self.count(2, 2)?;
                let rt = self.reg(0, "$rt")?;
                one(I::Lui {
                    rt,
                    imm: self.uint(1, "immediate", 0xffff)? as u16,
                })
            }
            "lw" | "sw" => {
                self.count(2, 2)?;
                let rt = self.reg(0, "$rt")?;
                let (imm, rs) = self.mem(1)?;
                one(if m == "lw" {
                    I::Lw { rt, rs, imm }
                } else {
                    I::Sw { rt, rs, imm }
                })
            }
            "beq" | "bne" | "blt" | "bge" | "bgt" | "ble" => {
                self.count(3, 3)?;
                let (a, b) = (self.reg(0, "$rs")?, self.reg(1, "$rt")?);
                let off = self.branch(2)?;
                let (op, rs, rt) = match m {
                    "beq" => (Opc::Beq, a, b),
                    "bne" => (Opc::Bne, a, b),
                    "blt" => (Opc::Blt, a, b),
                    "bge" => (Opc::Bge, a, b),
                    "bgt" => (Opc::Blt, b, a),
                    _ => (Opc::Bge, b, a),
                };
                one(I::Branch { op, rs, rt, off })
            }
            "beqz" | "bnez" => {
                self.count(2, 2)?;
                let rs = self.reg(0, "$rs")?;
                let off = self.branch(1)?;
                let op = if m == "beqz" { Opc::Beq } else { Opc::Bne };
                one(I::Branch { op, rs, rt: 0, off })
            }
            "b" => {
                self.count(1, 1)?;
                one(I::Branch {
                    op: Opc::Beq,
                    rs: 0,
                    rt: 0,
                    off: self.branch(0)?,
                })
            }
            "j" => {
                self.count(1, 1)?;
                one(I::J {
                    target: self.jump(0)?,
                })
            }
            "jal" => {
                self.count(1, 2)?;
                if self.ops.len() == 2 {
                    one(I::Jal {
                        rt: self.reg(0, "$rt")?,
                        target: self.jump(1)?,
                    })
                } else {
                    one(I::Jal {
                        rt: 15,
                        target: self.jump(0)?,
                    })
                }
            }
            "jr" => {
                self.count(1, 1)?;
                one(I::Jr {
                    rs: self.reg(0, "$rs")?,
                })
            }
            "halt" | "nop" | "dwait" => {
                self.count(0, 0)?;
                one(match m {
                    "halt" => I::Halt,
                    "dwait" => I::Dwait,
                    _ => I::Alu {
                        op: Opc::Add,
                        rd: 0,
                        rs: 0,
                        rt: 0,
                    },
                })
            }
            "li" | "la" => {
                self.count(2, 2)?;
                let rt = self.reg(0, "$rt")?;
                let v = self.int(1, "immediate", -(1 << 31), u32::MAX as i64)? as u32;
                Ok(vec![
                    I::Lui {
                        rt,
                        imm: (v >> 16) as u16,
                    },
                    I::AluI {
                        op: Opc::Or,
                        rt,
                        rs: rt,
                        imm: v as u16,
                    },
                ])
            }
            "move" | "not" | "neg" => {
                self.count(2, 2)?;
                let rd = self.reg(0, "$rd")?;
                let rs = self.reg(1, "$rs")?;
                one(match m {
                    "move" => I::Alu {
                        op: Opc::Or,
                        rd,
                        rs,
                        rt: 0,
                    },
                    "not" => I::Alu {
                        op: Opc::Nor,
                        rd,
                        rs,
                        rt: 0,
                    },
                    _ => I::Alu {
                        op: Opc::Sub,
                        rd,
                        rs: 0,
                        rt: rs,
                    },
                })
            }
            "ldctx" => {
                self.count(5, 5)?;
                one(I::Ldctx {
                    rs: self.reg(0, "$rs")?,
                    set: self.uint(1, "set", 7)? as u8,
                    block: self.rowcol(2, "block")?,
                    ctx: self.uint(3, "ctx", 63)? as u8,
                    count: self.uint(4, "count", 4095)? as u16,
                })
            }
            "ldfb" | "stfb" => {
                self.count(5, 5)?;
                let rs = self.reg(0, "$rs")?;
                let set = self.uint(1, "fbset", 1)? as u8;
                let bank = self.uint(2, "bank", 1)? as u8;
                let rfb = self.reg(3, "$rfb")?;
                let words = self.uint(4, "words", 0xffff)? as u16;
                one(if m == "ldfb" {
                    I::Ldfb {
                        rs,
                        set,
                        bank,
                        rfb,
                        words,
                    }
                } else {
                    I::Stfb {
                        rs,
                        set,
                        bank,
                        rfb,
                        words,
                    }
                })
            }
            "cbcast" => {
                self.count(4, 4)?;
                one(I::Cbcast {
                    lines: self.lines(0, 1, 2)?,
                    ctx: self.uint(3, "ctx", 63)? as u8,
                })
            }
            "sbcb" => {
                self.count(7, 8)?;
                let lines = self.lines(0, 1, 2)?;
                let ctx = self.uint(3, "ctx", 63)? as u8;
                let set = self.uint(4, "fbset", 1)? as u8;
                let bank = self.uint(5, "bank", 1)? as u8;
                let addr = self.uint(6, "addr", 2047)? as u16;
                let dist = self.dist(7)?;
                one(I::Sbcb {
                    lines,
                    ctx,
                    fb: FbRef { set, addr, dist },
                    bank,
                })
            }
            "dbcb" => {
                self.count(6, 7)?;
                let lines = self.lines(0, 1, 2)?;
                let ctx = self.uint(3, "ctx", 63)? as u8;
                let set = self.uint(4, "fbset", 1)? as u8;
                let addr = self.uint(5, "addr", 2047)? as u16;
                let dist = self.dist(6)?;
                one(I::Dbcb {
                    lines,
                    ctx,
                    fb: FbRef { set, addr, dist },
                })
            }
            "wfbi" | "wfb" => {
                self.count(5, 5)?;
                let line = self.uint(0, "line", 7)? as u8;
                let rc = self.rowcol(1, "rc")?;
                let set = self.uint(2, "fbset", 1)? as u8;
                let bank = self.uint(3, "bank", 1)? as u8;
                one(if m == "wfbi" {
                    I::Wfbi {
                        line,
                        rc,
                        set,
                        bank,
                        addr: self.uint(4, "addr", 2047)? as u16,
                    }
                } else {
                    I::Wfb {
                        line,
                        rc,
                        set,
                        bank,
                        ra: self.reg(4, "$ra")?,
                    }
                })
            }
            "rcrisc" => {
                self.count(3, 3)?;
                one(I::Rcrisc {
                    rd: self.reg(0, "$rd")?,
                    row: self.uint(1, "row", 7)? as u8,
                    col: self.uint(2, "col", 7)? as u8,
                })
            }
            "zclr" => {
                self.count(1, 1)?;
                one(I::Zclr {
                    rs: self.reg(0, "$rs")?,
                })
            }
            "zrdz" | "zrdc" => {
                self.count(2, 2)?;
                let rd = self.reg(0, "$rd")?;
                let rs = self.reg(1, "$rs")?;
                one(if m == "zrdz" {
                    I::Zrdz { rd, rs }
                } else {
                    I::Zrdc { rd, rs }
                })
            }
            "rcawk" => {
                self.count(1, 1)?;
                one(I::Rcawk {
                    rd: self.reg(0, "$rd")?,
                })
            }
            _ => Err(Err0::new(
                self.line,
                self.col,
                m,
                format!("unknown instruction '{m}'"),
            )),
        }
    }
}

/// Assemble a TinyRISC source. `base` is the first word address (before any `.org`);
/// `predefined` symbols (e.g. the context layout) count as addresses.
pub fn assemble_program(
    src: &str,
    name: &str,
    base: u32,
    predefined: &[(&str, u32)],
) -> Result<Program, AsmError> {
    let mut sink = Sink::new(name);
    let mut asm = Asm {
        syms: HashMap::new(),
        items: Vec::new(),
        pc: base as u64,
        total: 0,
        entry_seen: None,
    };
    for (n, v) in predefined {
        asm.syms.insert(
            n.to_string(),
            Symbol {
                value: *v as i64,
                address: true,
                line: 0,
            },
        );
    }
    // Pass 1: addresses of every label and statement.
    let src = src.strip_prefix('\u{feff}').unwrap_or(src); // editors' byte-order mark
    for (i, raw) in src.lines().enumerate() {
        if sink.full() {
            break;
        }
        let code = lex::strip_comment(raw, true);
        let mut cur = Cursor::new(code, i + 1, lex::lex(code));
        if let Err(e) = asm.line(&mut cur) {
            sink.push(lex::bad_char_first(&cur.toks, e));
        }
    }
    // Pass 2: evaluate operands and encode.
    let mut segments: Vec<Segment> = Vec::new();
    let mut lines: Vec<Vec<usize>> = Vec::new();
    let mut entry: Option<u32> = None;
    let mut entry_item: Option<(usize, Operand)> = None;
    for item in &asm.items {
        if sink.full() {
            break;
        }
        let words: Vec<u32> = match &item.stmt {
            Stmt::Entry(op) => {
                entry_item = Some((item.line, op.clone()));
                continue;
            }
            Stmt::Space(n) => vec![0; *n as usize],
            Stmt::Words(ops) => {
                let mut v = Vec::with_capacity(ops.len());
                for (k, o) in ops.iter().enumerate() {
                    let a = Args {
                        mnem: ".word",
                        syntax: "v, v, …",
                        ops,
                        syms: &asm.syms,
                        line: item.line,
                        col: o.col,
                        eol_col: item.eol_col,
                        pc: item.addr,
                    };
                    match a.int(k, "word", -(1 << 31), u32::MAX as i64) {
                        Ok(x) => v.push(x as u32),
                        Err(e) => {
                            sink.push(e);
                            v.push(0);
                        }
                    }
                }
                v
            }
            Stmt::Instr { mnem, col, ops } => {
                let a = Args {
                    mnem,
                    syntax: syntax_of(mnem).unwrap_or(""),
                    ops,
                    syms: &asm.syms,
                    line: item.line,
                    col: *col,
                    eol_col: item.eol_col,
                    pc: item.addr,
                };
                match a.encode() {
                    Ok(instrs) => {
                        let mut v = Vec::new();
                        for (k, ins) in instrs.iter().enumerate() {
                            match ins.validate() {
                                Ok(()) => v.push(ins.encode()),
                                Err(e) => {
                                    sink.push(Err0::new(item.line, *col, mnem, e.to_string()));
                                    v.push(0);
                                }
                            }
                            let _ = k;
                        }
                        v
                    }
                    Err(e) => {
                        sink.push(e);
                        vec![0; item.size as usize]
                    }
                }
            }
        };
        match segments.last_mut() {
            Some(s) if s.addr as u64 + s.words.len() as u64 == item.addr as u64 => {
                s.words.extend_from_slice(&words);
                if let Some(l) = lines.last_mut() {
                    l.extend(std::iter::repeat_n(item.line, words.len()));
                }
            }
            _ => {
                if !words.is_empty() {
                    lines.push(vec![item.line; words.len()]);
                    segments.push(Segment {
                        addr: item.addr,
                        words,
                    });
                }
            }
        }
    }
    if let Some((line, op)) = entry_item {
        let a = Args {
            mnem: ".entry",
            syntax: "address",
            ops: std::slice::from_ref(&op),
            syms: &asm.syms,
            line,
            col: op.col,
            eol_col: 0,
            pc: 0,
        };
        match a.int(0, "entry", 0, u32::MAX as i64) {
            Ok(v) => {
                let inside = segments.iter().any(|s| {
                    (v as u64) >= s.addr as u64 && (v as u64) < s.addr as u64 + s.words.len() as u64
                });
                if inside || segments.is_empty() {
                    entry = Some(v as u32);
                } else {
                    sink.push(Err0::new(
                        line,
                        op.col,
                        &op.text,
                        format!("entry {v:#x} is not inside the program"),
                    ));
                }
            }
            Err(e) => sink.push(e),
        }
    }
    // Overlapping `.org` regions.
    let mut order: Vec<usize> = (0..segments.len()).collect();
    order.sort_by_key(|&i| segments[i].addr);
    for w in order.windows(2) {
        let (a, b) = (&segments[w[0]], &segments[w[1]]);
        let a_end = a.addr as u64 + a.words.len() as u64;
        if a_end > b.addr as u64 {
            // Report at the later statement of the two.
            let (later, addr) = if w[1] > w[0] {
                (w[1], b.addr)
            } else {
                (w[0], b.addr)
            };
            let off = (addr - segments[later].addr.min(addr)) as usize;
            let line = lines[later].get(off).copied().unwrap_or(1);
            sink.push(Err0::new(
                line,
                1,
                "",
                format!(
                    "code at {:#x}..{:#x} overlaps code at {:#x}..{:#x} (check the .org directives)",
                    b.addr,
                    b.addr as u64 + b.words.len() as u64,
                    a.addr,
                    a_end
                ),
            ));
        }
    }
    sink.finish()?;
    let entry = entry.unwrap_or_else(|| segments.first().map(|s| s.addr).unwrap_or(base));
    Ok(Program {
        name: name.to_string(),
        segments,
        lines,
        entry,
        symbols: asm.syms.into_iter().collect(),
    })
}

/// Parse one instruction in the text form `Display` prints (a plain number in a branch is
/// the raw offset). Pseudo-instructions that expand to more than one word are refused.
pub fn parse_instr(text: &str) -> Result<Instr, AsmError> {
    let file = "<instr>";
    let fail = |m: &str| AsmError::single(Err0::new(1, 1, text, m.to_string()).in_file(file));
    if text.contains('\n') {
        return Err(fail("an instruction is one line of text"));
    }
    let code = lex::strip_comment(text, true);
    let toks = lex::lex(code);
    match toks.first() {
        Some(t) if t.kind == Tk::Ident && !t.text.starts_with('.') => {}
        _ => {
            let cur = Cursor::new(code, 1, toks);
            return Err(AsmError::single(
                cur.expected("an instruction").in_file(file),
            ));
        }
    }
    if toks.get(1).is_some_and(|t| t.is(":")) {
        return Err(fail("expected an instruction, found a label"));
    }
    let p = assemble_program(code, file, 0, &[])?;
    match p.segments.as_slice() {
        [s] if s.words.len() == 1 => {
            Instr::decode(s.words[0]).map_err(|e| fail(&format!("internal: {e}")))
        }
        _ => Err(fail(
            "expected one instruction (this expands to several words)",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(src: &str) -> Vec<u32> {
        let p = assemble_program(src, "t.s", 0, &[]).unwrap();
        p.segments.iter().flat_map(|s| s.words.clone()).collect()
    }

    #[test]
    fn display_round_trips() {
        for t in [
            "nop",
            "add $1, $2, $3",
            "addi $1, $2, -5",
            "ori $1, $2, 0xff",
            "lw $1, -4($2)",
            "beq $1, $2, -3",
            "j 0x10",
            "jal $15, 0x10",
            "ldctx $15,0,0,0,384",
            "ldfb $14,0,0,$5,28",
            "cbcast 0,0,0,2",
            "sbcb 0,0,0,1,0,0,16",
            "sbcb 3,1,1,1,0,1,16,2",
            "halt",
        ] {
            assert_eq!(
                parse_instr(t).map(|i| i.to_string()),
                Ok(t.to_string()),
                "{t}"
            );
        }
    }

    #[test]
    fn labels_and_pseudos() {
        let w = words("start: li $1, 0x12345678\nloop: addi $1, $1, -1\n bnez $1, loop\n j start");
        assert_eq!(w.len(), 5);
        assert_eq!(Instr::decode(w[3]).unwrap().to_string(), "bne $1, $0, -2");
        assert_eq!(Instr::decode(w[4]).unwrap().to_string(), "j 0x0");
    }
}
