//! VCD reading and comparison (`morpho wave-diff`, docs/verification.md). [`read_vcd`] parses
//! a VCD into one value-change list per variable, times in femtoseconds and values in a
//! normal form so that equal values compare equal; [`diff`] maps scope prefixes, selects
//! signals by glob and reports each selected signal's first difference. Icarus' escaped
//! names lose their `\`, so the three simulators' names line up. Errors are values: a
//! malformed file gives a [`ReadError`] with line, column and byte offset.

use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::io::{self, BufRead, Read};
use std::path::Path;

// ------------------------------------------------------------------------------------------
// Values
// ------------------------------------------------------------------------------------------

/// One sampled value, in a normal form: equal values are equal `Val`s.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Val {
    /// All bits 0/1, width ≤ 128.
    Bits(u128),
    /// Anything else: MSB-first `0 1 x z` characters at the declared width, or a real
    /// (`r…`) or string (`s…`) value.
    Text(Box<str>),
}

impl Val {
    /// Human-readable form for a `width`-bit signal: `0`/`1` for one bit, `0x…` for
    /// integer vectors, `b…` when some bit is `x`/`z`.
    pub fn show(&self, width: u32) -> String {
        match self {
            Val::Bits(v) if width <= 1 => format!("{v}"),
            Val::Bits(v) => format!("{v:#x}"),
            Val::Text(t) if t.starts_with(['r', 's']) => t.to_string(),
            Val::Text(t) if width <= 1 => t.to_string(),
            Val::Text(t) => format!("b{t}"),
        }
    }
}

/// Normal form of a vector value `chars` (MSB first, each `0 1 x z`) for a `width`-bit
/// variable. `None` when the value has more bits than the variable.
fn normalise(chars: &[u8], width: u32) -> Option<Val> {
    let width = width.max(1) as usize;
    if chars.len() > width {
        return None;
    }
    if width <= 128 && chars.iter().all(|c| matches!(c, b'0' | b'1')) {
        let v = chars
            .iter()
            .fold(0u128, |acc, c| (acc << 1) | (*c == b'1') as u128);
        return Some(Val::Bits(v));
    }
    // VCD left-extension: 0 for a leading 1, else the leading character.
    let pad = match chars.first() {
        None | Some(b'1') => b'0',
        Some(c) => *c,
    };
    let mut s = String::with_capacity(width);
    s.extend(std::iter::repeat_n(pad as char, width - chars.len()));
    s.extend(chars.iter().map(|c| *c as char));
    Some(Val::Text(s.into_boxed_str()))
}

// ------------------------------------------------------------------------------------------
// Errors and positions
// ------------------------------------------------------------------------------------------

/// A place in a file: 1-based line and column, 0-based byte offset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Pos {
    pub line: u64,
    pub col: u64,
    pub offset: u64,
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{} (byte {})", self.line, self.col, self.offset)
    }
}

/// A malformed or unreadable VCD. Displays as `LINE:COL (byte N): message`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}{message}", pos.map(|p| format!("{p}: ")).unwrap_or_default())]
pub struct ReadError {
    /// `None` for errors that are not about a place in the file (cannot open it).
    pub pos: Option<Pos>,
    pub message: String,
}

/// A `BufRead` that counts lines, columns and bytes as the parser consumes them (the `vcd`
/// crate's errors only carry a line number, and its EOF errors none). Errors point at the
/// start of the last token read: the parser consumes a token and its delimiter before it
/// can tell the token is wrong.
struct Track<R> {
    inner: R,
    /// Position of the next byte.
    next: Pos,
    /// The last byte read was whitespace (or nothing was read yet).
    after_space: bool,
    token: Option<Pos>,
    /// First token since [`Track::mark`]: where the current command starts.
    command: Option<Pos>,
    marked: bool,
}

impl<R> Track<R> {
    fn new(inner: R) -> Self {
        Track {
            inner,
            next: Pos {
                line: 1,
                col: 1,
                offset: 0,
            },
            after_space: true,
            token: None,
            command: None,
            marked: false,
        }
    }
    /// The next token starts a command.
    fn mark(&mut self) {
        self.marked = true;
    }
    /// Start of the command being read (for errors about a whole command).
    fn command_at(&self) -> Pos {
        self.command.unwrap_or_else(|| self.at())
    }
    fn advance(&mut self, bytes: &[u8]) {
        for b in bytes {
            let space = matches!(b, b' ' | b'\n' | b'\r' | b'\t');
            if !space && self.after_space {
                self.token = Some(self.next);
                if self.marked {
                    self.command = self.token;
                    self.marked = false;
                }
            }
            self.after_space = space;
            self.next.offset += 1;
            if *b == b'\n' {
                self.next.line += 1;
                self.next.col = 1;
            } else {
                self.next.col += 1;
            }
        }
    }
    /// Start of the last token read (1:1 before any).
    fn at(&self) -> Pos {
        self.token.unwrap_or(Pos {
            line: 1,
            col: 1,
            offset: 0,
        })
    }
}

impl<R: Read> Read for Track<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.advance(&buf[..n]);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for Track<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        self.inner.fill_buf()
    }
    fn consume(&mut self, amt: usize) {
        let taken: Vec<u8> = match self.inner.fill_buf() {
            Ok(b) => b[..amt.min(b.len())].to_vec(),
            Err(_) => vec![],
        };
        self.advance(&taken);
        self.inner.consume(amt);
    }
}

/// What the parser expected, for each `vcd` crate error kind.
fn explain(kind: &vcd::ParseErrorKind) -> String {
    use vcd::ParseErrorKind as K;
    match kind {
        K::InvalidUtf8 => "invalid UTF-8 in a token (binary data?)".into(),
        K::UnexpectedCharacter => {
            "unexpected character: expected `$command`, `#time` or a value change \
             (`0 1 x z` + id, `b…`, `r…`, `s…`)"
                .into()
        }
        K::TokenTooLong => "token too long (binary data?)".into(),
        K::ExpectedEndCommand => "expected `$end`".into(),
        K::UnmatchedEnd => {
            "`$end` without an open `$dumpvars`/`$dumpall`/`$dumpon`/`$dumpoff`".into()
        }
        K::UnknownCommand => "unknown `$` command".into(),
        K::UnexpectedHeaderCommand => {
            "value change or time in the header: expected `$enddefinitions` first".into()
        }
        K::ParseIntError(e) => format!("expected a decimal number ({e})"),
        K::ParseFloatError(e) => format!("expected a real number ({e})"),
        K::InvalidTimescaleUnit(e) => format!("{e}: expected s, ms, us, ns, ps or fs"),
        K::InvalidScopeType(e) => {
            format!("{e}: expected module, task, function, begin or fork")
        }
        K::InvalidVarType(e) => format!("{e}: expected a variable type such as wire or reg"),
        K::InvalidReferenceIndex(e) => format!("{e}: expected `[N]` or `[M:N]`"),
        K::InvalidValueChar(e) => format!("{e}: expected 0, 1, x or z"),
        K::InvalidIdCode(e) => format!("{e}: expected an id code of printable characters"),
        other => other.to_string(),
    }
}

fn io_to_read_error(e: io::Error, pos: Pos, eof_context: &str) -> ReadError {
    if let Some(pe) = e
        .get_ref()
        .and_then(|inner| inner.downcast_ref::<vcd::ParseError>())
    {
        return ReadError {
            pos: Some(pos),
            message: explain(pe.kind()),
        };
    }
    let message = if e.kind() == io::ErrorKind::UnexpectedEof {
        format!("unexpected end of file {eof_context}")
    } else {
        e.to_string()
    };
    ReadError {
        pos: Some(pos),
        message,
    }
}

// ------------------------------------------------------------------------------------------
// Waves
// ------------------------------------------------------------------------------------------

/// One declared variable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Signal {
    /// Full name, scopes joined with `.` (bit-selects as `name[3]`).
    pub name: String,
    pub width: u32,
    /// Index into [`Wave::traces`] (shared by variables with the same id code).
    pub trace: usize,
}

/// A parsed VCD.
#[derive(Clone, Debug, Default)]
pub struct Wave {
    /// `$timescale` in femtoseconds; `None` when the file has none.
    pub timescale_fs: Option<u64>,
    /// By name.
    pub signals: BTreeMap<String, Signal>,
    /// Per id code: `(time in fs, value)`, strictly increasing times, each value different
    /// from the one before (repeated and same-time changes are folded).
    pub traces: Vec<Vec<(u64, Val)>>,
    /// The last `#time` in the file, in fs.
    pub end_fs: u64,
}

/// Femtoseconds per unit.
pub fn unit_fs(unit: vcd::TimescaleUnit) -> u64 {
    use vcd::TimescaleUnit::*;
    match unit {
        S => 1_000_000_000_000_000,
        MS => 1_000_000_000_000,
        US => 1_000_000_000,
        NS => 1_000_000,
        PS => 1_000,
        FS => 1,
    }
}

impl Wave {
    /// The value trace of the signal `name`.
    pub fn trace(&self, name: &str) -> Option<&[(u64, Val)]> {
        self.signals
            .get(name)
            .map(|s| self.traces[s.trace].as_slice())
    }

    /// Value of `name` at time `t_fs` (last change at or before it).
    pub fn value_at(&self, name: &str, t_fs: u64) -> Option<&Val> {
        let tr = self.trace(name)?;
        let i = tr.partition_point(|(t, _)| *t <= t_fs);
        i.checked_sub(1).map(|i| &tr[i].1)
    }
}

/// Reads a VCD file.
pub fn read_vcd_file(path: &Path) -> Result<Wave, ReadError> {
    let f = std::fs::File::open(path).map_err(|e| ReadError {
        pos: None,
        message: format!("cannot open: {e}"),
    })?;
    read_vcd(io::BufReader::new(f))
}

/// Reads a VCD from any buffered reader.
pub fn read_vcd<R: BufRead>(reader: R) -> Result<Wave, ReadError> {
    use vcd::Command as C;
    let mut p = vcd::Parser::new(Track::new(reader));
    let at = |p: &mut vcd::Parser<Track<R>>| p.reader().at();
    let err = |pos: Pos, message: String| ReadError {
        pos: Some(pos),
        message,
    };

    // Header, command by command (not `parse_header`: it loses where a scope went wrong).
    let mut wave = Wave::default();
    let mut scopes: Vec<String> = vec![];
    let mut ids: HashMap<vcd::IdCode, (usize, u32)> = HashMap::new();
    let mut saw_any = false;
    loop {
        p.reader().mark();
        let cmd = match p.next() {
            None if !saw_any => {
                let pos = at(&mut p);
                return Err(err(
                    pos,
                    "empty file: expected a VCD header ($timescale, $scope, $var, \
                     $enddefinitions)"
                        .into(),
                ));
            }
            None => {
                let pos = at(&mut p);
                let open = if scopes.is_empty() {
                    String::new()
                } else {
                    format!(" (scope `{}` still open)", scopes.join("."))
                };
                return Err(err(
                    pos,
                    format!(
                        "unexpected end of file in the header: expected `$enddefinitions`{open}"
                    ),
                ));
            }
            Some(Err(e)) => {
                let pos = at(&mut p);
                return Err(io_to_read_error(e, pos, "in the header"));
            }
            Some(Ok(c)) => c,
        };
        saw_any = true;
        let pos = p.reader().command_at();
        match cmd {
            C::Timescale(q, unit) => {
                if ![1, 10, 100].contains(&q) {
                    return Err(err(
                        pos,
                        format!("timescale {q} {unit}: expected 1, 10 or 100 units"),
                    ));
                }
                wave.timescale_fs = Some(q as u64 * unit_fs(unit));
            }
            C::ScopeDef(_, name) => scopes.push(unescape(&name).to_string()),
            C::Upscope => {
                if scopes.pop().is_none() {
                    return Err(err(pos, "`$upscope` without an open `$scope`".into()));
                }
            }
            C::VarDef(_, width, id, reference, index) => {
                // Width 0: rust-hdl's enum signals, whose values are strings (`sIdle`).
                let mut name = scopes.clone();
                let mut leaf = unescape(&reference).to_string();
                if let Some(vcd::ReferenceIndex::BitSelect(i)) = index {
                    leaf += &format!("[{i}]");
                }
                name.push(leaf);
                let name = name.join(".");
                let trace = match ids.get(&id) {
                    Some(&(t, w)) if w == width => t,
                    Some(&(_, w)) => {
                        return Err(err(
                            pos,
                            format!(
                                "`{name}`: id code `{id}` declared before with width {w}, \
                                 here {width}"
                            ),
                        ))
                    }
                    None => {
                        wave.traces.push(vec![]);
                        let t = wave.traces.len() - 1;
                        ids.insert(id, (t, width));
                        t
                    }
                };
                // A repeated name keeps its first declaration.
                wave.signals
                    .entry(name.clone())
                    .or_insert(Signal { name, width, trace });
            }
            C::Enddefinitions => {
                if !scopes.is_empty() {
                    return Err(err(
                        pos,
                        format!(
                            "`$enddefinitions` with scope `{}` still open: expected `$upscope`",
                            scopes.join(".")
                        ),
                    ));
                }
                break;
            }
            C::Comment(_) | C::Date(_) | C::Version(_) => {}
            other => {
                return Err(err(
                    pos,
                    format!(
                        "{} in the header: expected `$enddefinitions` first",
                        describe(&other)
                    ),
                ))
            }
        }
    }
    let scale = wave.timescale_fs.unwrap_or(1);

    // Value changes.
    let mut now: Option<u64> = None;
    loop {
        p.reader().mark();
        let Some(cmd) = p.next() else { break };
        let cmd = match cmd {
            Ok(c) => c,
            Err(e) => {
                let pos = at(&mut p);
                return Err(io_to_read_error(e, pos, "in a value change"));
            }
        };
        let pos = p.reader().command_at();
        let (id, val) = match cmd {
            C::Timestamp(t) => {
                let t_fs = t.checked_mul(scale).ok_or_else(|| {
                    err(pos, format!("time {t} overflows 64 bits of femtoseconds"))
                })?;
                if let Some(prev) = now.filter(|prev| t_fs < *prev) {
                    return Err(err(
                        pos,
                        format!(
                            "time goes backwards: #{t} after #{}: expected times in \
                             increasing order",
                            prev / scale
                        ),
                    ));
                }
                now = Some(t_fs);
                wave.end_fs = t_fs;
                continue;
            }
            C::ChangeScalar(id, v) => (id, ValueIn::Chars(vec![value_char(v)])),
            C::ChangeVector(id, v) => (id, ValueIn::Chars(v.iter().map(value_char).collect())),
            C::ChangeReal(id, r) => (id, ValueIn::Other(format!("r{r}"))),
            C::ChangeString(id, s) => (id, ValueIn::Other(format!("s{s}"))),
            C::Begin(_) | C::End(_) | C::Comment(_) => continue,
            other => {
                return Err(err(
                    pos,
                    format!(
                        "{} after `$enddefinitions`: expected value changes and times",
                        describe(&other)
                    ),
                ))
            }
        };
        let Some(&(trace, width)) = ids.get(&id) else {
            let id_pos = at(&mut p);
            return Err(err(
                id_pos,
                format!("unknown id code `{id}`: expected one declared by a `$var`"),
            ));
        };
        let val = match val {
            ValueIn::Chars(c) => normalise(&c, width).ok_or_else(|| {
                err(
                    pos,
                    format!(
                        "value of {} bits for id code `{id}`, declared {width} bits wide",
                        c.len()
                    ),
                )
            })?,
            ValueIn::Other(s) => Val::Text(s.into_boxed_str()),
        };
        let t = now.unwrap_or(0);
        let tr = &mut wave.traces[trace];
        if tr.last().is_some_and(|(lt, _)| *lt == t) {
            tr.pop();
        }
        if tr.last().map(|(_, v)| v) != Some(&val) {
            tr.push((t, val));
        }
    }
    Ok(wave)
}

enum ValueIn {
    Chars(Vec<u8>),
    Other(String),
}

fn value_char(v: vcd::Value) -> u8 {
    match v {
        vcd::Value::V0 => b'0',
        vcd::Value::V1 => b'1',
        vcd::Value::X => b'x',
        vcd::Value::Z => b'z',
    }
}

fn unescape(s: &str) -> &str {
    s.strip_prefix('\\').unwrap_or(s)
}

fn describe(c: &vcd::Command) -> String {
    use vcd::Command as C;
    match c {
        C::Timescale(..) => "`$timescale`".into(),
        C::ScopeDef(..) => "`$scope`".into(),
        C::Upscope => "`$upscope`".into(),
        C::VarDef(..) => "`$var`".into(),
        C::Enddefinitions => "`$enddefinitions`".into(),
        C::Timestamp(t) => format!("time `#{t}`"),
        C::ChangeScalar(..) | C::ChangeVector(..) | C::ChangeReal(..) | C::ChangeString(..) => {
            "a value change".into()
        }
        C::Begin(s) => format!("`${s}`"),
        C::End(_) => "`$end`".into(),
        _ => "a command".into(),
    }
}

// ------------------------------------------------------------------------------------------
// Globs and options
// ------------------------------------------------------------------------------------------

/// A name pattern: `*` any run of characters (dots included), `?` one character,
/// `[abc]`/`[a-z]`/`[!a]` a class; everything else literal (`$` and `.` included).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Glob(String);

impl Glob {
    pub fn new(pattern: &str) -> Result<Glob, String> {
        let b = pattern.as_bytes();
        let mut i = 0;
        while i < b.len() {
            if b[i] == b'[' {
                match b[i + 1..].iter().position(|c| *c == b']') {
                    Some(k) if k > 0 => i += k + 1,
                    _ => {
                        return Err(format!(
                            "glob `{pattern}`: `[` at {} without a closing `]`",
                            i + 1
                        ))
                    }
                }
            }
            i += 1;
        }
        Ok(Glob(pattern.to_string()))
    }

    pub fn matches(&self, name: &str) -> bool {
        glob_match(self.0.as_bytes(), name.as_bytes())
    }
}

impl fmt::Display for Glob {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

fn class_match(class: &[u8], c: u8) -> bool {
    let (neg, class) = match class.first() {
        Some(b'!') | Some(b'^') => (true, &class[1..]),
        _ => (false, class),
    };
    let mut i = 0;
    let mut hit = false;
    while i < class.len() {
        if i + 2 < class.len() && class[i + 1] == b'-' {
            hit |= (class[i]..=class[i + 2]).contains(&c);
            i += 3;
        } else {
            hit |= class[i] == c;
            i += 1;
        }
    }
    hit != neg
}

/// Iterative matcher with one backtrack point per `*` (linear in practice).
fn glob_match(p: &[u8], s: &[u8]) -> bool {
    let (mut pi, mut si) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while si < s.len() {
        if pi < p.len() {
            match p[pi] {
                b'*' => {
                    star = Some((pi, si));
                    pi += 1;
                    continue;
                }
                b'?' => {
                    pi += 1;
                    si += 1;
                    continue;
                }
                b'[' => {
                    if let Some(k) = p[pi + 1..].iter().position(|c| *c == b']') {
                        if class_match(&p[pi + 1..pi + 1 + k], s[si]) {
                            pi += k + 2;
                            si += 1;
                            continue;
                        }
                    }
                }
                c if c == s[si] => {
                    pi += 1;
                    si += 1;
                    continue;
                }
                _ => {}
            }
        }
        match star {
            Some((sp, ss)) => {
                pi = sp + 1;
                si = ss + 1;
                star = Some((sp, ss + 1));
            }
            None => return false,
        }
    }
    p[pi..].iter().all(|c| *c == b'*')
}

/// What to compare.
#[derive(Clone, Debug, Default)]
pub struct DiffOptions {
    /// `(prefix in A, prefix in B)`: A's names starting with the first (at a `.` boundary)
    /// are compared with B's names starting with the second. The longest matching prefix
    /// wins.
    pub maps: Vec<(String, String)>,
    /// Keep only signals matching one of these (B's names); empty = all.
    pub signals: Vec<Glob>,
    /// Drop signals matching one of these.
    pub exclude: Vec<Glob>,
    /// Time window, in fs, both ends included.
    pub from_fs: Option<u64>,
    pub to_fs: Option<u64>,
    /// Compare only signals declared in both files with one width: one-sided signals and
    /// width mismatches are counted in [`DiffReport::skipped`] instead of reported (for
    /// dumps of one design by different simulators: Verilog has port wires rust-hdl lacks,
    /// rust-hdl has constants and string-valued enums).
    pub common_only: bool,
}

/// Parses `PREFIX=PREFIX`.
pub fn parse_map(s: &str) -> Result<(String, String), String> {
    let (a, b) = s
        .split_once('=')
        .ok_or_else(|| format!("expected A_PREFIX=B_PREFIX (e.g. tb.dut=uut), found `{s}`"))?;
    let clean = |x: &str| x.trim().trim_end_matches('.').to_string();
    Ok((clean(a), clean(b)))
}

/// Parses a time: a number with an optional unit (`120ns`, `5 us`, `3000`). Returns the
/// number and the unit in fs (`None` = the timescale unit of file A).
pub fn parse_time(s: &str) -> Result<(u64, Option<u64>), String> {
    let t = s.trim();
    let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let n: u64 = num
        .parse()
        .map_err(|_| format!("expected a time such as 120, 120ns or 5us, found `{s}`"))?;
    let unit = match unit.trim() {
        "" => None,
        "s" => Some(unit_fs(vcd::TimescaleUnit::S)),
        "ms" => Some(unit_fs(vcd::TimescaleUnit::MS)),
        "us" => Some(unit_fs(vcd::TimescaleUnit::US)),
        "ns" => Some(unit_fs(vcd::TimescaleUnit::NS)),
        "ps" => Some(unit_fs(vcd::TimescaleUnit::PS)),
        "fs" => Some(1),
        u => {
            return Err(format!(
                "unknown time unit `{u}` in `{s}`: expected s, ms, us, ns, ps or fs"
            ))
        }
    };
    Ok((n, unit))
}

// ------------------------------------------------------------------------------------------
// Diff
// ------------------------------------------------------------------------------------------

/// One finding.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Difference {
    /// The first time the signal's values differ (`None` = no value yet).
    Value {
        signal: String,
        time_fs: u64,
        a: Option<String>,
        b: Option<String>,
    },
    /// Declared in one file only (`side` = "A" or "B").
    Missing {
        signal: String,
        side: String,
    },
    Width {
        signal: String,
        a: u32,
        b: u32,
    },
    /// The files end at different times inside the compared window.
    Span {
        a_end_fs: u64,
        b_end_fs: u64,
    },
}

/// What [`diff`] found.
#[derive(Clone, Debug, Default, Serialize)]
pub struct DiffReport {
    /// Signals compared value by value.
    pub compared: usize,
    /// Compared signals that never differ.
    pub equal: usize,
    pub differences: Vec<Difference>,
    /// Signals left out by [`DiffOptions::common_only`].
    pub skipped: usize,
    /// Unit used by [`DiffReport::show_time`] (A's timescale, or 1 fs).
    pub unit_fs: u64,
    /// Time of the last comparison (fs).
    pub end_fs: u64,
}

impl DiffReport {
    pub fn is_clean(&self) -> bool {
        self.differences.is_empty()
    }

    /// A time in the report's unit (`120 ns`, or `1234 fs` when it does not divide).
    pub fn show_time(&self, t_fs: u64) -> String {
        show_time(t_fs, self.unit_fs)
    }
}

fn unit_name(fs: u64) -> Option<&'static str> {
    Some(match fs {
        1 => "fs",
        1_000 => "ps",
        1_000_000 => "ns",
        1_000_000_000 => "us",
        1_000_000_000_000 => "ms",
        1_000_000_000_000_000 => "s",
        _ => return None,
    })
}

fn show_time(t_fs: u64, unit: u64) -> String {
    // Timescales of 10 or 100 units print in the base unit.
    let base = [
        1_000_000_000_000_000u64,
        1_000_000_000_000,
        1_000_000_000,
        1_000_000,
        1_000,
        1,
    ]
    .into_iter()
    .find(|u| unit >= *u && unit.is_multiple_of(*u))
    .unwrap_or(1);
    if t_fs.is_multiple_of(base) {
        format!("{} {}", t_fs / base, unit_name(base).unwrap_or("fs"))
    } else {
        format!("{t_fs} fs")
    }
}

impl fmt::Display for DiffReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in &self.differences {
            match d {
                Difference::Value {
                    signal,
                    time_fs,
                    a,
                    b,
                } => writeln!(
                    f,
                    "{signal}: first difference at {}: A = {}, B = {}",
                    self.show_time(*time_fs),
                    a.as_deref().unwrap_or("(no value)"),
                    b.as_deref().unwrap_or("(no value)")
                )?,
                Difference::Missing { signal, side } => writeln!(f, "{signal}: only in {side}")?,
                Difference::Width { signal, a, b } => {
                    writeln!(f, "{signal}: width {a} in A, {b} in B")?
                }
                Difference::Span { a_end_fs, b_end_fs } => writeln!(
                    f,
                    "time span: A ends at {}, B at {}",
                    self.show_time(*a_end_fs),
                    self.show_time(*b_end_fs)
                )?,
            }
        }
        let value_diffs = self
            .differences
            .iter()
            .filter(|d| matches!(d, Difference::Value { .. }))
            .count();
        write!(
            f,
            "{} signals compared up to {}: {} equal, {} differ; {} other findings",
            self.compared,
            self.show_time(self.end_fs),
            self.equal,
            value_diffs,
            self.differences.len() - value_diffs
        )?;
        if self.skipped > 0 {
            write!(
                f,
                "; {} one-sided or width-mismatched signals skipped",
                self.skipped
            )?;
        }
        Ok(())
    }
}

/// `name` of A in B's namespace.
fn map_name(name: &str, maps: &[(String, String)]) -> String {
    let mut best: Option<&(String, String)> = None;
    for m in maps {
        let hit = m.0.is_empty()
            || name == m.0
            || (name.starts_with(&m.0) && name.as_bytes().get(m.0.len()) == Some(&b'.'));
        if hit && best.is_none_or(|b| m.0.len() > b.0.len()) {
            best = Some(m);
        }
    }
    match best {
        None => name.to_string(),
        Some((a, b)) => {
            let rest = name[a.len()..].trim_start_matches('.');
            match (b.is_empty(), rest.is_empty()) {
                (true, _) => rest.to_string(),
                (false, true) => b.clone(),
                (false, false) => format!("{b}.{rest}"),
            }
        }
    }
}

/// Resolves a `--from`/`--to` argument to fs (a bare number is in A's timescale units).
pub fn time_to_fs(t: (u64, Option<u64>), a: &Wave) -> Result<u64, String> {
    let unit = t.1.or(a.timescale_fs).unwrap_or(1);
    t.0.checked_mul(unit)
        .ok_or_else(|| format!("time {} overflows 64 bits of femtoseconds", t.0))
}

/// Compares `a` with `b`. Errors only when the two cannot be aligned in time (one file has a
/// `$timescale`, the other none).
pub fn diff(a: &Wave, b: &Wave, opt: &DiffOptions) -> Result<DiffReport, String> {
    match (a.timescale_fs, b.timescale_fs) {
        (Some(x), None) | (None, Some(x)) => {
            return Err(format!(
                "only one file has a $timescale ({}): cannot align the times of a file \
                 without one",
                show_time(x, x)
            ))
        }
        _ => {}
    }
    let selected = |name: &str| {
        (opt.signals.is_empty() || opt.signals.iter().any(|g| g.matches(name)))
            && !opt.exclude.iter().any(|g| g.matches(name))
    };
    let mut from_a: BTreeMap<String, &Signal> = BTreeMap::new();
    for (name, s) in &a.signals {
        let m = map_name(name, &opt.maps);
        if selected(&m) {
            from_a.entry(m).or_insert(s);
        }
    }
    let from_b: BTreeMap<&str, &Signal> = b
        .signals
        .iter()
        .filter(|(n, _)| selected(n))
        .map(|(n, s)| (n.as_str(), s))
        .collect();

    let start = opt.from_fs.unwrap_or(0);
    let shorter = a.end_fs.min(b.end_fs);
    let end = opt.to_fs.unwrap_or(u64::MAX).min(shorter);
    let mut report = DiffReport {
        unit_fs: a.timescale_fs.unwrap_or(1),
        end_fs: end,
        ..Default::default()
    };
    if a.end_fs != b.end_fs && opt.to_fs.is_none_or(|t| t > shorter) {
        report.differences.push(Difference::Span {
            a_end_fs: a.end_fs,
            b_end_fs: b.end_fs,
        });
    }
    for (name, sa) in &from_a {
        let Some(sb) = from_b.get(name.as_str()) else {
            if opt.common_only {
                report.skipped += 1;
                continue;
            }
            report.differences.push(Difference::Missing {
                signal: name.clone(),
                side: "A".into(),
            });
            continue;
        };
        if sa.width != sb.width {
            if opt.common_only {
                report.skipped += 1;
                continue;
            }
            report.differences.push(Difference::Width {
                signal: name.clone(),
                a: sa.width,
                b: sb.width,
            });
            continue;
        }
        report.compared += 1;
        let (ta, tb) = (&a.traces[sa.trace], &b.traces[sb.trace]);
        match first_difference(ta, tb, start, end) {
            None => report.equal += 1,
            Some((t, va, vb)) => report.differences.push(Difference::Value {
                signal: name.clone(),
                time_fs: t,
                a: va.map(|v| v.show(sa.width)),
                b: vb.map(|v| v.show(sb.width)),
            }),
        }
    }
    for name in from_b.keys() {
        if !from_a.contains_key(*name) {
            if opt.common_only {
                report.skipped += 1;
                continue;
            }
            report.differences.push(Difference::Missing {
                signal: name.to_string(),
                side: "B".into(),
            });
        }
    }
    Ok(report)
}

type Trace = [(u64, Val)];

/// First time in `[start, end]` where the two traces hold different values.
fn first_difference<'a>(
    a: &'a Trace,
    b: &'a Trace,
    start: u64,
    end: u64,
) -> Option<(u64, Option<&'a Val>, Option<&'a Val>)> {
    if start > end {
        return None;
    }
    // Index of the first change after `start`, and the value at `start`.
    let mut ia = a.partition_point(|(t, _)| *t <= start);
    let mut ib = b.partition_point(|(t, _)| *t <= start);
    let mut va = ia.checked_sub(1).map(|i| &a[i].1);
    let mut vb = ib.checked_sub(1).map(|i| &b[i].1);
    let mut t = start;
    loop {
        if va != vb {
            return Some((t, va, vb));
        }
        let next = match (a.get(ia), b.get(ib)) {
            (None, None) => return None,
            (Some(x), None) => x.0,
            (None, Some(y)) => y.0,
            (Some(x), Some(y)) => x.0.min(y.0),
        };
        if next > end {
            return None;
        }
        t = next;
        if a.get(ia).is_some_and(|x| x.0 == t) {
            va = Some(&a[ia].1);
            ia += 1;
        }
        if b.get(ib).is_some_and(|y| y.0 == t) {
            vb = Some(&b[ib].1);
            ib += 1;
        }
    }
}

/// Reads both files and diffs them; read errors are prefixed with the file name.
pub fn diff_files(a: &Path, b: &Path, opt: &DiffOptions) -> Result<DiffReport, String> {
    let wa = read_vcd_file(a).map_err(|e| format!("{}: {e}", a.display()))?;
    let wb = read_vcd_file(b).map_err(|e| format!("{}: {e}", b.display()))?;
    diff(&wa, &wb, opt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn globs() {
        let g = |p: &str, s: &str| Glob::new(p).unwrap().matches(s);
        assert!(g("morpho.array.rc_3_*", "morpho.array.rc_3_7.r15"));
        assert!(!g("morpho.array.rc_3_*", "morpho.array.rc_4_7.r15"));
        assert!(g("*.regs$?.q", "uut.array.cells$0.regs$5.q"));
        assert!(!g("*.regs$?.q", "uut.array.cells$0.regs$15.q"));
        assert!(g("a.[bc]*", "a.cx"));
        assert!(!g("a.[!bc]*", "a.cx"));
        assert!(g("*", ""));
        assert!(g("a*b*c", "axxbyyc"));
        assert!(!g("a*b*c", "axxbyy"));
        assert!(Glob::new("a[b").is_err());
    }

    #[test]
    fn maps_take_the_longest_prefix_at_a_dot() {
        let maps = vec![
            ("tb".to_string(), "x".to_string()),
            ("tb.dut".to_string(), "uut".to_string()),
        ];
        assert_eq!(map_name("tb.dut.a.b", &maps), "uut.a.b");
        assert_eq!(map_name("tb.clock", &maps), "x.clock");
        assert_eq!(map_name("tbx.clock", &maps), "tbx.clock");
        assert_eq!(map_name("tb.dut", &maps), "uut");
    }

    #[test]
    fn vectors_extend_as_the_standard_says() {
        assert_eq!(normalise(b"101", 8), Some(Val::Bits(5)));
        assert_eq!(normalise(b"x1", 4), Some(Val::Text("xxx1".into())));
        assert_eq!(normalise(b"z", 3), Some(Val::Text("zzz".into())));
        assert_eq!(normalise(b"1x", 3), Some(Val::Text("01x".into())));
        assert_eq!(normalise(b"10101", 4), None);
    }
}
