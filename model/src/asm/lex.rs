//! A line lexer shared by the context and TinyRISC assemblers. Both languages are
//! line-oriented, so tokens never span lines and every token knows its column.

use super::error::Err0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tk {
    /// `[A-Za-z_.$][A-Za-z0-9_.$]*`: mnemonics, registers (`$5`, `r5`), symbols, directives.
    Ident,
    /// `[0-9][A-Za-z0-9_]*`: validated by [`parse_int`], so `12abc` is one bad number.
    Number,
    /// Punctuation: `<<`, `>>` or one ASCII symbol.
    Punct,
    /// A character that starts no token (reported as unexpected).
    Bad,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Token<'a> {
    pub kind: Tk,
    pub text: &'a str,
    /// 1-based column in characters.
    pub col: usize,
    /// Byte range in the line, to quote whole operands.
    pub start: usize,
    pub end: usize,
}

impl Token<'_> {
    pub fn is(&self, p: &str) -> bool {
        self.kind == Tk::Punct && self.text == p
    }
    pub fn is_word(&self, w: &str) -> bool {
        self.kind == Tk::Ident && self.text.eq_ignore_ascii_case(w)
    }
}

fn ident_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_' || c == '.' || c == '$'
}
fn ident_cont(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '$'
}

/// Cut a line at the first comment marker (`//`, plus `;` when `semicolon_comments`).
pub(crate) fn strip_comment(line: &str, semicolon_comments: bool) -> &str {
    let mut prev_slash = false;
    for (i, c) in line.char_indices() {
        if c == '/' && prev_slash {
            return &line[..i - 1];
        }
        if c == ';' && semicolon_comments {
            return &line[..i];
        }
        prev_slash = c == '/';
    }
    line
}

/// Tokens of one (comment-free) line.
pub(crate) fn lex(line: &str) -> Vec<Token<'_>> {
    let mut out = Vec::new();
    let chars: Vec<(usize, char)> = line.char_indices().collect();
    let mut i = 0;
    while i < chars.len() {
        let (start, c) = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        let kind = if ident_start(c) {
            while j < chars.len() && ident_cont(chars[j].1) {
                j += 1;
            }
            Tk::Ident
        } else if c.is_ascii_digit() {
            while j < chars.len() && (chars[j].1.is_ascii_alphanumeric() || chars[j].1 == '_') {
                j += 1;
            }
            Tk::Number
        } else if (c == '<' || c == '>') && chars.get(i + 1).map(|x| x.1) == Some(c) {
            j = i + 2;
            Tk::Punct
        } else if c.is_ascii_punctuation() {
            Tk::Punct
        } else {
            Tk::Bad
        };
        let end = chars.get(j).map(|x| x.0).unwrap_or(line.len());
        out.push(Token {
            kind,
            text: &line[start..end],
            col,
            start,
            end,
        });
        i = j;
    }
    out
}

/// A parse error on a line that holds a character no token starts with is reported at that
/// character instead: it is the likelier cause (a stray NUL, a non-ASCII letter in a name),
/// and the parser's own message would quote only the ASCII part of the word.
pub(crate) fn bad_char_first(toks: &[Token<'_>], e: Err0) -> Err0 {
    let Some(t) = toks.iter().find(|t| t.kind == Tk::Bad) else {
        return e;
    };
    let c = t.text.chars().next().unwrap_or('?');
    let shown: String = if c.is_control() {
        c.escape_default().collect()
    } else {
        c.to_string()
    };
    Err0::new(
        e.line,
        t.col,
        t.text,
        format!(
            "unexpected character '{shown}' (U+{:04X}): names, mnemonics and operands are ASCII",
            c as u32
        ),
    )
}

/// Parse an integer literal: decimal, `0x` hex, `0b` binary, `0o` octal; `_` separators.
pub(crate) fn parse_int(text: &str) -> Result<i64, String> {
    let lower = text.to_ascii_lowercase();
    let (digits, radix) = if let Some(r) = lower.strip_prefix("0x") {
        (r, 16)
    } else if let Some(r) = lower.strip_prefix("0b") {
        (r, 2)
    } else if let Some(r) = lower.strip_prefix("0o") {
        (r, 8)
    } else {
        (lower.as_str(), 10)
    };
    let clean: String = digits.chars().filter(|c| *c != '_').collect();
    if clean.is_empty() || digits.starts_with('_') {
        return Err(format!("malformed number '{text}'"));
    }
    match i64::from_str_radix(&clean, radix) {
        Ok(v) => Ok(v),
        Err(e) => match e.kind() {
            std::num::IntErrorKind::PosOverflow => Err(format!("number '{text}' is too large")),
            _ => {
                let base = match radix {
                    16 => "hex",
                    2 => "binary",
                    8 => "octal",
                    _ => "decimal",
                };
                Err(format!("malformed {base} number '{text}'"))
            }
        },
    }
}

/// A cursor over one line's tokens, producing positioned errors.
pub(crate) struct Cursor<'a> {
    pub line: &'a str,
    pub lineno: usize,
    pub toks: Vec<Token<'a>>,
    pub pos: usize,
    /// Column just after the last token (where "end of line" errors point).
    pub eol_col: usize,
}

impl<'a> Cursor<'a> {
    pub fn new(line: &'a str, lineno: usize, toks: Vec<Token<'a>>) -> Self {
        let eol_col = match toks.last() {
            Some(t) => t.col + t.text.chars().count(),
            None => line.chars().count() + 1,
        };
        Cursor {
            line,
            lineno,
            toks,
            pos: 0,
            eol_col,
        }
    }
    pub fn peek(&self) -> Option<Token<'a>> {
        self.toks.get(self.pos).copied()
    }
    pub fn peek2(&self) -> Option<Token<'a>> {
        self.toks.get(self.pos + 1).copied()
    }
    pub fn next(&mut self) -> Option<Token<'a>> {
        let t = self.peek();
        if t.is_some() {
            self.pos += 1;
        }
        t
    }
    pub fn at_end(&self) -> bool {
        self.pos >= self.toks.len()
    }
    /// Consume punctuation `p` if it is next.
    pub fn eat(&mut self, p: &str) -> bool {
        if self.peek().is_some_and(|t| t.is(p)) {
            self.pos += 1;
            true
        } else {
            false
        }
    }
    /// "expected WHAT, found 'TOKEN'" at the next token (or at the end of the line).
    pub fn expected(&self, what: &str) -> Err0 {
        match self.peek() {
            Some(t) => err_at(
                self.lineno,
                &t,
                format!("expected {what}, found '{}'", t.text),
            ),
            None => Err0::new(
                self.lineno,
                self.eol_col,
                "",
                format!("expected {what}, found end of line"),
            ),
        }
    }
    pub fn expect(&mut self, p: &str, what: &str) -> Result<Token<'a>, Err0> {
        match self.peek() {
            Some(t) if t.is(p) => {
                self.pos += 1;
                Ok(t)
            }
            _ => Err(self.expected(what)),
        }
    }
    /// The source text from token `from` up to (not including) the current position.
    pub fn text_since(&self, from: usize) -> &'a str {
        let start = self
            .toks
            .get(from)
            .map(|t| t.start)
            .unwrap_or(self.line.len());
        let end = if self.pos == 0 {
            start
        } else {
            self.toks
                .get(self.pos - 1)
                .map(|t| t.end)
                .unwrap_or(start)
                .max(start)
        };
        self.line.get(start..end).unwrap_or("")
    }
}

/// An error located at a token.
pub(crate) fn err_at(lineno: usize, t: &Token<'_>, message: impl Into<String>) -> Err0 {
    Err0::new(lineno, t.col, t.text, message)
}

/// Edit distance, for "did you mean" hints on misspelt mnemonics and symbols.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().flat_map(|c| c.to_lowercase()).collect();
    let b: Vec<char> = b.chars().flat_map(|c| c.to_lowercase()).collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// `" (did you mean 'X'?)"` for the closest candidate within distance 2, else empty.
pub(crate) fn suggest<'c>(word: &str, candidates: impl IntoIterator<Item = &'c str>) -> String {
    if word.chars().count() > 40 {
        return String::new();
    }
    let best = candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|(d, _)| *d <= 2)
        .min_by_key(|(d, _)| *d);
    match best {
        Some((_, c)) => format!(" (did you mean '{c}'?)"),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lexes_operands() {
        let t: Vec<&str> = lex("lw $1, -4($2) <<3 ?EQ #0x1f")
            .iter()
            .map(|t| t.text)
            .collect();
        assert_eq!(
            t,
            ["lw", "$1", ",", "-", "4", "(", "$2", ")", "<<", "3", "?", "EQ", "#", "0x1f"]
        );
    }

    #[test]
    fn columns_count_characters() {
        let t = lex("é x");
        assert_eq!(t[0].kind, Tk::Bad);
        assert_eq!(t[1].col, 3);
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_int("0x1F"), Ok(31));
        assert_eq!(parse_int("0b101"), Ok(5));
        assert_eq!(parse_int("1_000"), Ok(1000));
        assert!(parse_int("12abc").is_err());
        assert!(parse_int("0x").is_err());
        assert!(parse_int("99999999999999999999").is_err());
    }

    #[test]
    fn comments() {
        assert_eq!(strip_comment("a // b", false), "a ");
        assert_eq!(strip_comment("a ; b", true), "a ");
        assert_eq!(strip_comment("a ; b", false), "a ; b");
        assert_eq!(strip_comment("a / b", false), "a / b");
    }
}
