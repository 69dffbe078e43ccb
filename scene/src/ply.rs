//! Streaming Stanford PLY reader and writer (docs/scene.md, "PLY"): written by hand rather
//! than with `ply-rs` because inputs can be multi-million-triangle scans and hostile files.
//! It keeps one 64 KiB buffer, never sizes anything from a header count, streams faces in
//! batches, and reports every problem as a [`SceneError`] with line/column (ASCII) or byte
//! offset (binary).

use crate::error::{ErrorKind, Location, Result, SceneError};
use crate::input::{Input, Mark, Pos};
use crate::math::{self, Vec3};
use crate::mesh::{Mesh, NormalWeighting, DEFAULT_COLOR};
use serde::Serialize;
use std::collections::VecDeque;
use std::io::{self, Read, Seek, Write};
use std::sync::Arc;

/// Longest header line accepted.
pub const MAX_HEADER_LINE: usize = 64 * 1024;
/// Largest header accepted, in bytes.
pub const MAX_HEADER_BYTES: u64 = 1024 * 1024;
/// Most elements / properties per element a header may declare.
pub const MAX_HEADER_ITEMS: usize = 1024;
/// Largest polygon (vertex count of one face) accepted; larger faces are
/// almost certainly forged and would make one face's fan unbounded.
pub const MAX_POLYGON_VERTICES: u64 = 1 << 16;
/// Longest ASCII number token accepted.
const MAX_TOKEN: usize = 128;

/// PLY data encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlyFormat {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

impl PlyFormat {
    /// The name used on the header's `format` line.
    pub fn header_name(self) -> &'static str {
        match self {
            PlyFormat::Ascii => "ascii",
            PlyFormat::BinaryLittleEndian => "binary_little_endian",
            PlyFormat::BinaryBigEndian => "binary_big_endian",
        }
    }

    /// Parses a `format` line name.
    pub fn from_header_name(s: &str) -> Option<PlyFormat> {
        match s {
            "ascii" => Some(PlyFormat::Ascii),
            "binary_little_endian" => Some(PlyFormat::BinaryLittleEndian),
            "binary_big_endian" => Some(PlyFormat::BinaryBigEndian),
            _ => None,
        }
    }
}

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ScalarType {
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Float32,
    Float64,
}

impl ScalarType {
    /// Accepts both the original (`uchar`) and the sized (`uint8`) spelling.
    pub fn from_name(s: &str) -> Option<ScalarType> {
        Some(match s {
            "char" | "int8" => ScalarType::Int8,
            "uchar" | "uint8" => ScalarType::UInt8,
            "short" | "int16" => ScalarType::Int16,
            "ushort" | "uint16" => ScalarType::UInt16,
            "int" | "int32" => ScalarType::Int32,
            "uint" | "uint32" => ScalarType::UInt32,
            "float" | "float32" => ScalarType::Float32,
            "double" | "float64" => ScalarType::Float64,
            _ => return None,
        })
    }

    /// The original spelling, which every PLY reader understands.
    pub fn name(self) -> &'static str {
        match self {
            ScalarType::Int8 => "char",
            ScalarType::UInt8 => "uchar",
            ScalarType::Int16 => "short",
            ScalarType::UInt16 => "ushort",
            ScalarType::Int32 => "int",
            ScalarType::UInt32 => "uint",
            ScalarType::Float32 => "float",
            ScalarType::Float64 => "double",
        }
    }

    /// Size in bytes in binary files.
    pub fn size(self) -> usize {
        match self {
            ScalarType::Int8 | ScalarType::UInt8 => 1,
            ScalarType::Int16 | ScalarType::UInt16 => 2,
            ScalarType::Int32 | ScalarType::UInt32 | ScalarType::Float32 => 4,
            ScalarType::Float64 => 8,
        }
    }

    pub fn is_integer(self) -> bool {
        !matches!(self, ScalarType::Float32 | ScalarType::Float64)
    }

    fn int_range(self) -> (i64, i64) {
        match self {
            ScalarType::Int8 => (i8::MIN as i64, i8::MAX as i64),
            ScalarType::UInt8 => (0, u8::MAX as i64),
            ScalarType::Int16 => (i16::MIN as i64, i16::MAX as i64),
            ScalarType::UInt16 => (0, u16::MAX as i64),
            ScalarType::Int32 => (i32::MIN as i64, i32::MAX as i64),
            ScalarType::UInt32 => (0, u32::MAX as i64),
            ScalarType::Float32 | ScalarType::Float64 => (i64::MIN, i64::MAX),
        }
    }

    /// Divisor mapping an integer colour channel to 0..1: 255 for 8-bit
    /// types (and, by common practice, 32-bit ones), 65535 for 16-bit ones;
    /// float channels are taken as already in 0..1.
    fn color_scale(self) -> f64 {
        match self {
            ScalarType::Int16 | ScalarType::UInt16 => 65535.0,
            ScalarType::Float32 | ScalarType::Float64 => 1.0,
            _ => 255.0,
        }
    }
}

/// One property value, exactly as stored: every integer type fits an `i64`
/// and every float type an `f64`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Value {
    Int(i64),
    Float(f64),
}

impl Value {
    pub fn as_f64(self) -> f64 {
        match self {
            Value::Int(i) => i as f64,
            Value::Float(f) => f,
        }
    }
}

/// Scalar or list property type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PropertyKind {
    Scalar(ScalarType),
    List { count: ScalarType, item: ScalarType },
}

/// A `property` header line.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PropertyDef {
    pub name: String,
    pub kind: PropertyKind,
}

/// An `element` header line with its properties.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ElementDef {
    pub name: String,
    /// Declared row count (not trusted for allocation).
    pub count: u64,
    pub properties: Vec<PropertyDef>,
}

impl ElementDef {
    fn property(&self, name: &str) -> Option<usize> {
        self.properties.iter().position(|p| p.name == name)
    }
}

/// The parsed header.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PlyHeader {
    pub format: PlyFormat,
    pub comments: Vec<String>,
    pub obj_info: Vec<String>,
    pub elements: Vec<ElementDef>,
}

impl PlyHeader {
    /// Finds an element by name.
    pub fn element(&self, name: &str) -> Option<&ElementDef> {
        self.elements.iter().find(|e| e.name == name)
    }

    /// Writes the header (ending with `end_header\n`) declaring `format`.
    pub fn write_to<W: Write>(&self, w: &mut W, format: PlyFormat) -> io::Result<()> {
        writeln!(w, "ply")?;
        writeln!(w, "format {} 1.0", format.header_name())?;
        for c in &self.comments {
            writeln!(w, "comment {c}")?;
        }
        for c in &self.obj_info {
            writeln!(w, "obj_info {c}")?;
        }
        for e in &self.elements {
            writeln!(w, "element {} {}", e.name, e.count)?;
            for p in &e.properties {
                match p.kind {
                    PropertyKind::Scalar(t) => writeln!(w, "property {} {}", t.name(), p.name)?,
                    PropertyKind::List { count, item } => writeln!(
                        w,
                        "property list {} {} {}",
                        count.name(),
                        item.name(),
                        p.name
                    )?,
                }
            }
        }
        writeln!(w, "end_header")
    }
}

fn header_err<R>(input: &Input<R>, line: u64, column: u64, kind: ErrorKind) -> SceneError {
    SceneError::new(input.name.clone(), Location::Line { line, column }, kind)
}

/// Byte column (1-based) of token `tok` inside `line`.
fn column_of(line: &str, tok: &str) -> u64 {
    let off = (tok.as_ptr() as usize).saturating_sub(line.as_ptr() as usize);
    off as u64 + 1
}

fn parse_header<R: Read>(input: &mut Input<R>) -> Result<PlyHeader> {
    let mut buf = Vec::new();
    // The magic line: tolerate `\r\n` and trailing blanks, nothing else.
    let first_ok = input.read_line(&mut buf, 64).is_ok_and(|any| any)
        && String::from_utf8_lossy(&buf).trim_end() == "ply";
    if !first_ok {
        return Err(header_err(input, 1, 1, ErrorKind::NotPly));
    }
    let mut format: Option<PlyFormat> = None;
    let mut comments = Vec::new();
    let mut obj_info = Vec::new();
    let mut elements: Vec<ElementDef> = Vec::new();
    // Line of each element's declaration, for errors found at `end_header`.
    let mut element_lines: Vec<u64> = Vec::new();
    loop {
        if input.offset() > MAX_HEADER_BYTES {
            let line = input.here().line;
            return Err(header_err(
                input,
                line,
                1,
                ErrorKind::BadHeader(format!("header longer than {MAX_HEADER_BYTES} bytes")),
            ));
        }
        let lineno = input.here().line;
        if !input.read_line(&mut buf, MAX_HEADER_LINE)? {
            return Err(header_err(
                input,
                lineno,
                1,
                ErrorKind::Truncated("the header has no `end_header` line".into()),
            ));
        }
        let line = String::from_utf8_lossy(&buf).into_owned();
        let toks: Vec<&str> = line.split_ascii_whitespace().collect();
        let Some(&kw) = toks.first() else {
            continue; // blank line: tolerated
        };
        let col = |t: &str| column_of(&line, t);
        let bad =
            |t: &str, msg: String| header_err(input, lineno, col(t), ErrorKind::BadHeader(msg));
        match kw {
            "comment" | "obj_info" => {
                let rest = line[col(kw) as usize - 1 + kw.len()..].trim().to_string();
                if kw == "comment" {
                    comments.push(rest);
                } else {
                    obj_info.push(rest);
                }
            }
            "format" => {
                if toks.len() != 3 {
                    return Err(bad(kw, "expected `format <encoding> 1.0`".into()));
                }
                if format.is_some() {
                    return Err(bad(kw, "duplicate `format` line".into()));
                }
                let Some(f) = PlyFormat::from_header_name(toks[1]) else {
                    return Err(header_err(
                        input,
                        lineno,
                        col(toks[1]),
                        ErrorKind::UnknownFormat(toks[1].to_string()),
                    ));
                };
                if toks[2].parse::<f64>().ok() != Some(1.0) {
                    return Err(header_err(
                        input,
                        lineno,
                        col(toks[2]),
                        ErrorKind::UnsupportedVersion(toks[2].to_string()),
                    ));
                }
                format = Some(f);
            }
            "element" => {
                if toks.len() != 3 {
                    return Err(bad(kw, "expected `element <name> <count>`".into()));
                }
                let name = toks[1];
                let Ok(count) = toks[2].parse::<u64>() else {
                    return Err(bad(
                        toks[2],
                        format!("element count `{}` is not a non-negative integer", toks[2]),
                    ));
                };
                if elements.iter().any(|e| e.name == name) {
                    return Err(bad(name, format!("duplicate element `{name}`")));
                }
                if elements.len() >= MAX_HEADER_ITEMS {
                    return Err(bad(kw, format!("more than {MAX_HEADER_ITEMS} elements")));
                }
                element_lines.push(lineno);
                elements.push(ElementDef {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            "property" => {
                let Some(elem) = elements.last_mut() else {
                    return Err(bad(kw, "`property` before any `element`".into()));
                };
                let ty = |t: &str| {
                    ScalarType::from_name(t).ok_or_else(|| {
                        header_err(
                            input,
                            lineno,
                            col(t),
                            ErrorKind::BadHeader(format!("unknown property type `{t}`")),
                        )
                    })
                };
                let (kind, name) = if toks.get(1) == Some(&"list") {
                    if toks.len() != 5 {
                        return Err(bad(
                            kw,
                            "expected `property list <count type> <item type> <name>`".into(),
                        ));
                    }
                    let count = ty(toks[2])?;
                    let item = ty(toks[3])?;
                    if !count.is_integer() {
                        return Err(bad(
                            toks[2],
                            format!("list count type must be an integer type, not `{}`", toks[2]),
                        ));
                    }
                    (PropertyKind::List { count, item }, toks[4])
                } else {
                    if toks.len() != 3 {
                        return Err(bad(kw, "expected `property <type> <name>`".into()));
                    }
                    (PropertyKind::Scalar(ty(toks[1])?), toks[2])
                };
                if elem.properties.iter().any(|p| p.name == name) {
                    return Err(bad(
                        name,
                        format!("duplicate property `{name}` in element `{}`", elem.name),
                    ));
                }
                if elem.properties.len() >= MAX_HEADER_ITEMS {
                    return Err(bad(kw, format!("more than {MAX_HEADER_ITEMS} properties")));
                }
                elem.properties.push(PropertyDef {
                    name: name.to_string(),
                    kind,
                });
            }
            "end_header" => {
                if toks.len() != 1 {
                    return Err(bad(toks[1], "unexpected text after `end_header`".into()));
                }
                let Some(format) = format else {
                    return Err(header_err(
                        input,
                        lineno,
                        1,
                        ErrorKind::BadHeader("no `format` line before `end_header`".into()),
                    ));
                };
                // Rows without properties occupy no bytes in the binary formats: a forged
                // count would make readers loop for ever without consuming input.
                if let Some((e, line)) = elements
                    .iter()
                    .zip(&element_lines)
                    .find(|(e, _)| e.count > 0 && e.properties.is_empty())
                {
                    return Err(header_err(
                        input,
                        *line,
                        1,
                        ErrorKind::BadHeader(format!(
                            "element `{}` declares {} rows but no properties",
                            e.name, e.count
                        )),
                    ));
                }
                return Ok(PlyHeader {
                    format,
                    comments,
                    obj_info,
                    elements,
                });
            }
            other => {
                let shown: String = other.chars().take(40).collect();
                return Err(bad(other, format!("unknown header keyword `{shown}`")));
            }
        }
    }
}

/// Decodes values of one encoding from the input, tracking positions.
struct Decoder<R> {
    input: Input<R>,
    format: PlyFormat,
    token: Vec<u8>,
    /// Values read so far in the current ASCII row (for messages).
    row_values: u64,
    /// Where the last value started (token or first byte).
    last: Pos,
}

impl<R: Read> Decoder<R> {
    fn name(&self) -> Arc<str> {
        self.input.name.clone()
    }

    /// Starts a row: in ASCII, skips to the next non-blank line and reports
    /// a truncation if the file has ended.
    fn begin_row(&mut self, elem: &ElementDef, row: u64) -> Result<()> {
        self.row_values = 0;
        if self.format == PlyFormat::Ascii && !elem.properties.is_empty() {
            self.input.skip_blank()?;
            if self.input.at_eof()? {
                let pos = self.input.here();
                return Err(SceneError::new(
                    self.name(),
                    pos.line_loc(),
                    ErrorKind::Truncated(format!(
                        "the file ends after {row} of {} `{}` rows",
                        elem.count, elem.name
                    )),
                )
                .with_row(&elem.name, row, None));
            }
        }
        Ok(())
    }

    /// Ends a row: in ASCII, the line must hold no further values.
    fn end_row(&mut self) -> Result<()> {
        if self.format == PlyFormat::Ascii {
            match self.input.skip_inline_space()? {
                None | Some(b'\n') => {}
                Some(_) => {
                    let pos = self.input.here();
                    return Err(SceneError::new(
                        self.name(),
                        pos.line_loc(),
                        ErrorKind::CountMismatch(format!(
                            "the row has more values than the header declares ({} expected)",
                            self.row_values
                        )),
                    ));
                }
            }
        }
        Ok(())
    }

    fn value(&mut self, ty: ScalarType) -> Result<Value> {
        match self.format {
            PlyFormat::Ascii => self.ascii_value(ty),
            PlyFormat::BinaryLittleEndian => self.binary_value(ty, false),
            PlyFormat::BinaryBigEndian => self.binary_value(ty, true),
        }
    }

    fn ascii_value(&mut self, ty: ScalarType) -> Result<Value> {
        match self.input.skip_inline_space()? {
            None => {
                let pos = self.input.here();
                return Err(SceneError::new(
                    self.name(),
                    pos.line_loc(),
                    ErrorKind::Truncated(format!(
                        "the file ends in the middle of a row (after {} values)",
                        self.row_values
                    )),
                ));
            }
            Some(b'\n') => {
                let pos = self.input.here();
                return Err(SceneError::new(
                    self.name(),
                    pos.line_loc(),
                    ErrorKind::CountMismatch(format!(
                        "the row ends after {} values; the header declares more",
                        self.row_values
                    )),
                ));
            }
            Some(_) => {}
        }
        let pos = self.input.read_token(&mut self.token, MAX_TOKEN)?;
        self.last = pos;
        self.row_values += 1;
        let text = std::str::from_utf8(&self.token).unwrap_or("");
        let bad = |reason: String| {
            SceneError::new(
                self.input.name.clone(),
                pos.line_loc(),
                ErrorKind::BadNumber {
                    token: String::from_utf8_lossy(&self.token)
                        .chars()
                        .take(40)
                        .collect(),
                    reason,
                },
            )
        };
        match ty {
            ScalarType::Float32 => text
                .parse::<f32>()
                .map(|f| Value::Float(f as f64))
                .map_err(|_| bad("not a number".into())),
            ScalarType::Float64 => text
                .parse::<f64>()
                .map(Value::Float)
                .map_err(|_| bad("not a number".into())),
            _ => {
                let i = text
                    .parse::<i64>()
                    .map_err(|_| bad(format!("not an integer (type {})", ty.name())))?;
                let (lo, hi) = ty.int_range();
                if i < lo || i > hi {
                    return Err(bad(format!("out of range for {}", ty.name())));
                }
                Ok(Value::Int(i))
            }
        }
    }

    fn binary_value(&mut self, ty: ScalarType, be: bool) -> Result<Value> {
        let pos = self.input.here();
        self.last = pos;
        macro_rules! get {
            ($n:literal, $t:ty) => {{
                match self.input.read_array::<$n>()? {
                    Some(b) => {
                        if be {
                            <$t>::from_be_bytes(b)
                        } else {
                            <$t>::from_le_bytes(b)
                        }
                    }
                    None => return Err(self.truncated(pos, ty)),
                }
            }};
        }
        Ok(match ty {
            ScalarType::Int8 => Value::Int(get!(1, i8) as i64),
            ScalarType::UInt8 => Value::Int(get!(1, u8) as i64),
            ScalarType::Int16 => Value::Int(get!(2, i16) as i64),
            ScalarType::UInt16 => Value::Int(get!(2, u16) as i64),
            ScalarType::Int32 => Value::Int(get!(4, i32) as i64),
            ScalarType::UInt32 => Value::Int(get!(4, u32) as i64),
            ScalarType::Float32 => Value::Float(get!(4, f32) as f64),
            ScalarType::Float64 => Value::Float(get!(8, f64)),
        })
    }

    fn truncated(&self, pos: Pos, ty: ScalarType) -> SceneError {
        SceneError::new(
            self.name(),
            pos.byte_loc(),
            ErrorKind::Truncated(format!(
                "the file ends inside a {}-byte {} value",
                ty.size(),
                ty.name()
            )),
        )
    }

    /// Position of the last value read, for errors about its meaning.
    fn loc(&self) -> Location {
        let p = self.last;
        match self.format {
            PlyFormat::Ascii => p.line_loc(),
            _ => p.byte_loc(),
        }
    }

    /// Reads a list count, which must be non-negative.
    fn list_count(&mut self, ty: ScalarType) -> Result<u64> {
        let v = self.value(ty)?;
        let loc = self.loc();
        match v {
            Value::Int(n) if n >= 0 => Ok(n as u64),
            v => Err(SceneError::new(
                self.name(),
                loc,
                ErrorKind::BadNumber {
                    token: match v {
                        Value::Int(n) => n.to_string(),
                        v => v.as_f64().to_string(),
                    },
                    reason: "a list count must be a non-negative integer".into(),
                },
            )),
        }
    }

    /// Reads and discards one property value (scalar or whole list).
    fn skip_property(&mut self, kind: PropertyKind) -> Result<()> {
        match kind {
            PropertyKind::Scalar(t) => {
                self.value(t)?;
            }
            PropertyKind::List { count, item } => {
                let n = self.list_count(count)?;
                for _ in 0..n {
                    self.value(item)?;
                }
            }
        }
        Ok(())
    }

    fn skip_row(&mut self, elem: &ElementDef, row: u64) -> Result<()> {
        self.begin_row(elem, row)?;
        for p in &elem.properties {
            self.skip_property(p.kind)
                .map_err(|e| e.with_row(&elem.name, row, Some(&p.name)))?;
        }
        self.end_row()
            .map_err(|e| e.with_row(&elem.name, row, None))
    }

    fn skip_element(&mut self, elem: &ElementDef) -> Result<()> {
        for row in 0..elem.count {
            self.skip_row(elem, row)?;
        }
        Ok(())
    }

    /// After the last element: only whitespace may follow.
    fn check_trailing(&mut self, header: &PlyHeader) -> Result<()> {
        let extra = match self.format {
            PlyFormat::Ascii => {
                self.input.skip_blank()?;
                if self.input.at_eof()? {
                    None
                } else {
                    Some(self.input.here().line_loc())
                }
            }
            _ => self
                .input
                .rest_all(|b| b.is_ascii_whitespace())?
                .map(Pos::byte_loc),
        };
        match extra {
            None => Ok(()),
            Some(loc) => {
                let decl: Vec<String> = header
                    .elements
                    .iter()
                    .map(|e| format!("{} {}", e.count, e.name))
                    .collect();
                Err(SceneError::new(
                    self.name(),
                    loc,
                    ErrorKind::CountMismatch(format!(
                        "data after the last element (the header declares {})",
                        if decl.is_empty() {
                            "no elements".to_string()
                        } else {
                            decl.join(", ")
                        }
                    )),
                ))
            }
        }
    }
}

/// Vertex attributes read from the `vertex` element. `normals`/`colors` are
/// `None` when the file lacks (any of) `nx ny nz` / `red green blue`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VertexData {
    pub positions: Vec<Vec3>,
    /// Unit normals (a zero normal in the file becomes +z).
    pub normals: Option<Vec<Vec3>>,
    /// Reflectance in 0..1 (integer channels scaled, floats clamped).
    pub colors: Option<Vec<Vec3>>,
}

/// Face counts gathered while streaming.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FaceStats {
    /// Face rows read.
    pub faces: u64,
    /// Triangles produced (a face of n ≥ 3 vertices gives n − 2).
    pub triangles: u64,
    /// Faces with more than 3 vertices, triangulated as a fan.
    pub polygons: u64,
    /// Faces with fewer than 3 vertices, which produce no triangle.
    pub skipped: u64,
}

/// Slot of a vertex property the renderer uses.
#[derive(Clone, Copy, PartialEq)]
enum VSlot {
    Pos(usize),
    Normal(usize),
    Color(usize, f64),
    Skip,
}

/// A streaming PLY reader: parse the header with [`PlyReader::new`], read
/// the vertices with [`read_vertices`](Self::read_vertices), then pull
/// triangles with [`next_faces`](Self::next_faces) and end with
/// [`finish`](Self::finish), which validates the rest of the file.
pub struct PlyReader<R> {
    dec: Decoder<R>,
    header: PlyHeader,
    vertex_elem: usize,
    face_elem: Option<usize>,
    face_prop: usize,
    next_elem: usize,
    vertex_count: Option<u64>,
    face_row: u64,
    face_mark: Option<Mark>,
    pending: VecDeque<[u32; 3]>,
    stats: FaceStats,
    finished: bool,
}

impl<R: Read> PlyReader<R> {
    /// Parses the header. `name` is used in error messages.
    pub fn new(reader: R, name: impl Into<Arc<str>>) -> Result<Self> {
        let mut input = Input::new(reader, name.into());
        let header = parse_header(&mut input)?;
        // What the header lacks is found at its end: point at the `end_header` line.
        let end_header = Location::Line {
            line: input.here().line.saturating_sub(1).max(1),
            column: 1,
        };
        let err = |kind| SceneError::new(input.name.clone(), end_header, kind);
        let Some(vertex_elem) = header.elements.iter().position(|e| e.name == "vertex") else {
            return Err(err(ErrorKind::Missing("`vertex` element".into())));
        };
        let face_elem = header.elements.iter().position(|e| e.name == "face");
        let mut face_prop = 0;
        if let Some(fe) = face_elem {
            if fe < vertex_elem {
                return Err(err(ErrorKind::Unsupported(
                    "the `face` element comes before the `vertex` element".into(),
                )));
            }
            let e = &header.elements[fe];
            let Some(p) = e
                .property("vertex_indices")
                .or_else(|| e.property("vertex_index"))
            else {
                return Err(err(ErrorKind::Missing(
                    "`vertex_indices` property in element `face`".into(),
                )));
            };
            match e.properties[p].kind {
                PropertyKind::List { item, .. } if item.is_integer() => {}
                _ => {
                    return Err(err(ErrorKind::BadHeader(
                        "`vertex_indices` must be a list of an integer type".into(),
                    )))
                }
            }
            face_prop = p;
        }
        let ve = &header.elements[vertex_elem];
        if ve.count > u32::MAX as u64 + 1 {
            return Err(err(ErrorKind::Unsupported(format!(
                "{} vertices (indices are 32-bit)",
                ve.count
            ))));
        }
        for n in ["x", "y", "z"] {
            match ve.property(n).map(|i| ve.properties[i].kind) {
                Some(PropertyKind::Scalar(_)) => {}
                Some(_) => {
                    return Err(err(ErrorKind::BadHeader(format!(
                        "vertex property `{n}` must be a scalar"
                    ))))
                }
                None => return Err(err(ErrorKind::Missing(format!("vertex property `{n}`")))),
            }
        }
        let format = header.format;
        Ok(PlyReader {
            dec: Decoder {
                input,
                format,
                token: Vec::with_capacity(MAX_TOKEN),
                row_values: 0,
                last: Pos {
                    offset: 0,
                    line: 1,
                    column: 1,
                },
            },
            header,
            vertex_elem,
            face_elem,
            face_prop,
            next_elem: 0,
            vertex_count: None,
            face_row: 0,
            face_mark: None,
            pending: VecDeque::new(),
            stats: FaceStats::default(),
            finished: false,
        })
    }

    pub fn header(&self) -> &PlyHeader {
        &self.header
    }

    /// File name used in errors.
    pub fn name(&self) -> &str {
        &self.dec.input.name
    }

    /// Face counts so far (complete after [`finish`](Self::finish)).
    pub fn face_stats(&self) -> FaceStats {
        self.stats
    }

    /// Names of `vertex`/`face` properties and whole elements that are read
    /// but not used (e.g. `confidence`, `intensity`, `edge`).
    pub fn ignored(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (i, e) in self.header.elements.iter().enumerate() {
            if i == self.vertex_elem {
                for p in &e.properties {
                    if vertex_slot_name(&p.name).is_none() {
                        out.push(format!("vertex.{}", p.name));
                    }
                }
            } else if Some(i) == self.face_elem {
                for (k, p) in e.properties.iter().enumerate() {
                    if k != self.face_prop {
                        out.push(format!("face.{}", p.name));
                    }
                }
            } else {
                out.push(e.name.clone());
            }
        }
        out
    }

    fn advance_to(&mut self, target: usize) -> Result<()> {
        while self.next_elem < target {
            let e = &self.header.elements[self.next_elem];
            self.dec.skip_element(e)?;
            self.next_elem += 1;
        }
        Ok(())
    }

    fn misuse(&self, msg: &str) -> SceneError {
        SceneError::general(self.dec.name(), ErrorKind::InvalidParameter(msg.into()))
    }

    /// Reads the `vertex` element (skipping any element before it). Memory
    /// grows with the rows actually present, never with the declared count.
    pub fn read_vertices(&mut self) -> Result<VertexData> {
        if self.vertex_count.is_some() || self.next_elem > self.vertex_elem {
            return Err(self.misuse("read_vertices called twice"));
        }
        self.advance_to(self.vertex_elem)?;
        let elem = &self.header.elements[self.vertex_elem];
        let slots: Vec<VSlot> = elem
            .properties
            .iter()
            .map(|p| match (vertex_slot_name(&p.name), p.kind) {
                (Some(VSlot::Color(c, _)), PropertyKind::Scalar(t)) => {
                    VSlot::Color(c, t.color_scale())
                }
                (Some(s), PropertyKind::Scalar(_)) => s,
                _ => VSlot::Skip,
            })
            .collect();
        let has = |f: &dyn Fn(&VSlot) -> bool| slots.iter().filter(|s| f(s)).count() == 3;
        let has_normals = has(&|s| matches!(s, VSlot::Normal(_)));
        let has_colors = has(&|s| matches!(s, VSlot::Color(..)));
        // Bounded initial capacity: a forged count allocates nothing big.
        let cap = elem.count.min(1 << 12) as usize;
        let mut positions = Vec::with_capacity(cap);
        let mut normals = Vec::with_capacity(if has_normals { cap } else { 0 });
        let mut colors = Vec::with_capacity(if has_colors { cap } else { 0 });
        for row in 0..elem.count {
            self.dec.begin_row(elem, row)?;
            let (mut p, mut n, mut c) = ([0.0; 3], [0.0; 3], DEFAULT_COLOR);
            for (prop, &slot) in elem.properties.iter().zip(&slots) {
                let ctx = |e: SceneError| e.with_row(&elem.name, row, Some(&prop.name));
                match (slot, prop.kind) {
                    (VSlot::Skip, kind) => self.dec.skip_property(kind).map_err(ctx)?,
                    (slot, PropertyKind::Scalar(t)) => {
                        let v = self.dec.value(t).map_err(ctx)?.as_f64();
                        if !v.is_finite() {
                            return Err(ctx(SceneError::new(
                                self.dec.name(),
                                self.dec.loc(),
                                ErrorKind::NonFinite {
                                    what: prop.name.clone(),
                                    value: v,
                                },
                            )));
                        }
                        match slot {
                            VSlot::Pos(i) => p[i] = v,
                            VSlot::Normal(i) => n[i] = v,
                            VSlot::Color(i, s) => c[i] = (v / s).clamp(0.0, 1.0),
                            VSlot::Skip => {}
                        }
                    }
                    (_, kind) => self.dec.skip_property(kind).map_err(ctx)?,
                }
            }
            self.dec
                .end_row()
                .map_err(|e| e.with_row(&elem.name, row, None))?;
            positions.push(p);
            if has_normals {
                normals.push(math::normalize_or_fallback(n));
            }
            if has_colors {
                colors.push(c);
            }
        }
        self.next_elem = self.vertex_elem + 1;
        self.vertex_count = Some(positions.len() as u64);
        Ok(VertexData {
            positions,
            normals: has_normals.then_some(normals),
            colors: has_colors.then_some(colors),
        })
    }

    /// Appends up to `max` triangles (vertex index triples, validated against
    /// the vertex count) to `out`; returns how many, 0 at the end of the
    /// faces. Polygons are fan-triangulated: (v0, v[k-1], v[k]) for k ≥ 2.
    pub fn next_faces(&mut self, max: usize, out: &mut Vec<[u32; 3]>) -> Result<usize> {
        let Some(vcount) = self.vertex_count else {
            return Err(self.misuse("next_faces called before read_vertices"));
        };
        let Some(fe) = self.face_elem else {
            return Ok(0);
        };
        if self.face_mark.is_none() {
            self.advance_to(fe)?;
            self.next_elem = fe + 1;
            self.face_mark = Some(self.dec.input.mark());
        }
        let mut n = 0;
        while n < max {
            if let Some(t) = self.pending.pop_front() {
                out.push(t);
                n += 1;
                continue;
            }
            let elem = &self.header.elements[fe];
            if self.face_row >= elem.count {
                break;
            }
            let row = self.face_row;
            self.dec.begin_row(elem, row)?;
            for (k, prop) in elem.properties.iter().enumerate() {
                let ctx = |e: SceneError| e.with_row(&elem.name, row, Some(&prop.name));
                match prop.kind {
                    PropertyKind::List { count, item } if k == self.face_prop => {
                        let len = self.dec.list_count(count).map_err(ctx)?;
                        if len > MAX_POLYGON_VERTICES {
                            return Err(ctx(SceneError::new(
                                self.dec.name(),
                                self.dec.loc(),
                                ErrorKind::Unsupported(format!(
                                    "a face with {len} vertices (limit {MAX_POLYGON_VERTICES})"
                                )),
                            )));
                        }
                        let (mut first, mut prev) = (0u32, 0u32);
                        for j in 0..len {
                            let idx = match self.dec.value(item).map_err(ctx)? {
                                Value::Int(i) => i,
                                Value::Float(f) => f as i64, // unreachable: header checked
                            };
                            if idx < 0 || idx as u64 >= vcount {
                                return Err(ctx(SceneError::new(
                                    self.dec.name(),
                                    self.dec.loc(),
                                    ErrorKind::IndexOutOfRange {
                                        index: idx,
                                        count: vcount,
                                    },
                                )));
                            }
                            let idx = idx as u32;
                            match j {
                                0 => first = idx,
                                1 => prev = idx,
                                _ => {
                                    self.pending.push_back([first, prev, idx]);
                                    prev = idx;
                                }
                            }
                        }
                        self.stats.faces += 1;
                        if len < 3 {
                            self.stats.skipped += 1;
                        } else {
                            self.stats.triangles += len - 2;
                            if len > 3 {
                                self.stats.polygons += 1;
                            }
                        }
                    }
                    kind => self.dec.skip_property(kind).map_err(ctx)?,
                }
            }
            self.dec
                .end_row()
                .map_err(|e| e.with_row(&elem.name, row, None))?;
            self.face_row += 1;
        }
        Ok(n)
    }

    /// Reads whatever is left (remaining faces, trailing elements) and checks
    /// that nothing follows the last element. Returns the face counts.
    pub fn finish(mut self) -> Result<FaceStats> {
        self.finish_in_place()
    }

    /// [`finish`](Self::finish) without consuming the reader (so that
    /// [`rewind_faces`](Self::rewind_faces) can still be used); idempotent.
    pub fn finish_in_place(&mut self) -> Result<FaceStats> {
        if self.finished {
            return Ok(self.stats);
        }
        if self.vertex_count.is_none() {
            self.read_vertices()?;
        }
        let mut scratch = Vec::new();
        while self.next_faces(1 << 12, &mut scratch)? > 0 {
            scratch.clear();
        }
        self.advance_to(self.header.elements.len())?;
        self.dec.check_trailing(&self.header)?;
        self.finished = true;
        Ok(self.stats)
    }
}

impl<R: Read + Seek> PlyReader<R> {
    /// Goes back to the first face so the faces can be streamed again (used
    /// to compute missing normals in a first pass without holding faces).
    pub fn rewind_faces(&mut self) -> Result<()> {
        if let Some(m) = self.face_mark {
            self.dec.input.restore(m)?;
            self.face_row = 0;
            self.pending.clear();
            self.stats = FaceStats::default();
            self.finished = false;
            if let Some(fe) = self.face_elem {
                self.next_elem = fe + 1;
            }
        }
        Ok(())
    }
}

fn vertex_slot_name(name: &str) -> Option<VSlot> {
    Some(match name {
        "x" => VSlot::Pos(0),
        "y" => VSlot::Pos(1),
        "z" => VSlot::Pos(2),
        "nx" => VSlot::Normal(0),
        "ny" => VSlot::Normal(1),
        "nz" => VSlot::Normal(2),
        "red" | "diffuse_red" => VSlot::Color(0, 1.0),
        "green" | "diffuse_green" => VSlot::Color(1, 1.0),
        "blue" | "diffuse_blue" => VSlot::Color(2, 1.0),
        _ => return None,
    })
}

/// What [`read_ply_mesh`] learned besides the mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlyReport {
    pub header: PlyHeader,
    pub faces: FaceStats,
    pub had_normals: bool,
    pub had_colors: bool,
    pub ignored: Vec<String>,
}

/// Reads a whole PLY file into a [`Mesh`], computing missing normals with
/// `weighting` and defaulting missing colours to [`DEFAULT_COLOR`].
pub fn read_ply_mesh<R: Read>(
    reader: R,
    name: impl Into<Arc<str>>,
    weighting: NormalWeighting,
) -> Result<(Mesh, PlyReport)> {
    let mut r = PlyReader::new(reader, name)?;
    let v = r.read_vertices()?;
    let mut faces = Vec::new();
    while r.next_faces(1 << 16, &mut faces)? > 0 {}
    let header = r.header().clone();
    let ignored = r.ignored();
    let stats = r.finish()?;
    let (had_normals, had_colors) = (v.normals.is_some(), v.colors.is_some());
    let n = v.positions.len();
    let normals = match v.normals {
        Some(n) => n,
        None => crate::mesh::compute_vertex_normals(&v.positions, &faces, weighting),
    };
    let mesh = Mesh {
        colors: v.colors.unwrap_or_else(|| vec![DEFAULT_COLOR; n]),
        positions: v.positions,
        normals,
        faces,
        viewport: None,
        normals_computed: !had_normals,
        colors_defaulted: !had_colors,
    };
    Ok((
        mesh,
        PlyReport {
            header,
            faces: stats,
            had_normals,
            had_colors,
            ignored,
        },
    ))
}

/// Writes PLY element data value by value in one encoding.
pub struct PlyValueWriter<W: Write> {
    out: W,
    format: PlyFormat,
    first_in_row: bool,
}

impl<W: Write> PlyValueWriter<W> {
    pub fn new(out: W, format: PlyFormat) -> Self {
        PlyValueWriter {
            out,
            format,
            first_in_row: true,
        }
    }

    /// Writes `v` as type `ty` (floats are converted to integer types with a
    /// saturating cast; callers pass matching values).
    pub fn value(&mut self, ty: ScalarType, v: Value) -> io::Result<()> {
        let be = self.format == PlyFormat::BinaryBigEndian;
        macro_rules! put {
            ($x:expr) => {{
                let x = $x;
                if be {
                    self.out.write_all(&x.to_be_bytes())
                } else {
                    self.out.write_all(&x.to_le_bytes())
                }
            }};
        }
        let (i, f) = match v {
            Value::Int(i) => (i, i as f64),
            Value::Float(f) => (f as i64, f),
        };
        if self.format == PlyFormat::Ascii {
            if !self.first_in_row {
                self.out.write_all(b" ")?;
            }
            self.first_in_row = false;
            return match ty {
                // Debug formatting is the shortest string that reads back to
                // the same value, with exponents for very large/small ones.
                ScalarType::Float32 => write!(self.out, "{:?}", f as f32),
                ScalarType::Float64 => write!(self.out, "{:?}", f),
                _ => {
                    let (lo, hi) = ty.int_range();
                    write!(self.out, "{}", i.clamp(lo, hi))
                }
            };
        }
        match ty {
            ScalarType::Int8 => put!(i.clamp(i8::MIN as i64, i8::MAX as i64) as i8),
            ScalarType::UInt8 => put!(i.clamp(0, u8::MAX as i64) as u8),
            ScalarType::Int16 => put!(i.clamp(i16::MIN as i64, i16::MAX as i64) as i16),
            ScalarType::UInt16 => put!(i.clamp(0, u16::MAX as i64) as u16),
            ScalarType::Int32 => put!(i.clamp(i32::MIN as i64, i32::MAX as i64) as i32),
            ScalarType::UInt32 => put!(i.clamp(0, u32::MAX as i64) as u32),
            ScalarType::Float32 => put!(f as f32),
            ScalarType::Float64 => put!(f),
        }
    }

    /// Ends a row (a newline in ASCII, nothing in binary).
    pub fn end_row(&mut self) -> io::Result<()> {
        self.first_in_row = true;
        if self.format == PlyFormat::Ascii {
            self.out.write_all(b"\n")?;
        }
        Ok(())
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

/// Counts from a PLY re-encoding.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct PlyCopyStats {
    pub elements: u64,
    pub rows: u64,
    pub values: u64,
}

/// Re-encodes a PLY stream (e.g. binary → ASCII) value for value, keeping
/// every element, property, comment and `obj_info` line. Structure is
/// checked (counts, truncation, number syntax and range, trailing data);
/// values are copied verbatim, NaN included — use the mesh reader to
/// validate geometry. Memory stays bounded: nothing is buffered.
pub fn convert_ply_stream<R: Read, W: Write>(
    reader: R,
    name: impl Into<Arc<str>>,
    writer: W,
    out_name: &str,
    format: PlyFormat,
) -> Result<PlyCopyStats> {
    let mut input = Input::new(reader, name.into());
    let header = parse_header(&mut input)?;
    let mut dec = Decoder {
        input,
        format: header.format,
        token: Vec::with_capacity(MAX_TOKEN),
        row_values: 0,
        last: Pos {
            offset: 0,
            line: 1,
            column: 1,
        },
    };
    let out_err = |e: io::Error| SceneError::general(out_name, ErrorKind::Io(e));
    let mut w = io::BufWriter::with_capacity(1 << 16, writer);
    header.write_to(&mut w, format).map_err(out_err)?;
    let mut vw = PlyValueWriter::new(w, format);
    let mut stats = PlyCopyStats::default();
    for elem in &header.elements {
        stats.elements += 1;
        for row in 0..elem.count {
            dec.begin_row(elem, row)?;
            for p in &elem.properties {
                let ctx = |e: SceneError| e.with_row(&elem.name, row, Some(&p.name));
                match p.kind {
                    PropertyKind::Scalar(t) => {
                        let v = dec.value(t).map_err(ctx)?;
                        vw.value(t, v).map_err(out_err)?;
                        stats.values += 1;
                    }
                    PropertyKind::List { count, item } => {
                        let n = dec.list_count(count).map_err(ctx)?;
                        vw.value(count, Value::Int(n as i64)).map_err(out_err)?;
                        for _ in 0..n {
                            let v = dec.value(item).map_err(ctx)?;
                            vw.value(item, v).map_err(out_err)?;
                            stats.values += 1;
                        }
                    }
                }
            }
            dec.end_row()
                .map_err(|e| e.with_row(&elem.name, row, None))?;
            vw.end_row().map_err(out_err)?;
            stats.rows += 1;
        }
    }
    dec.check_trailing(&header)?;
    vw.into_inner().flush().map_err(out_err)?;
    Ok(stats)
}

/// Writes a mesh as PLY: `x y z nx ny nz` of type `coord` (`Float32` for
/// compatibility, `Float64` to keep every bit), `uchar red green blue`, and
/// `list uchar int vertex_indices` triangles.
pub fn write_mesh_ply<W: Write>(
    mesh: &Mesh,
    writer: W,
    format: PlyFormat,
    coord: ScalarType,
    comments: &[String],
) -> io::Result<()> {
    let coord = if coord.is_integer() {
        ScalarType::Float32
    } else {
        coord
    };
    let scal = |n: &str, t| PropertyDef {
        name: n.into(),
        kind: PropertyKind::Scalar(t),
    };
    let header = PlyHeader {
        format,
        comments: comments.to_vec(),
        obj_info: Vec::new(),
        elements: vec![
            ElementDef {
                name: "vertex".into(),
                count: mesh.positions.len() as u64,
                properties: vec![
                    scal("x", coord),
                    scal("y", coord),
                    scal("z", coord),
                    scal("nx", coord),
                    scal("ny", coord),
                    scal("nz", coord),
                    scal("red", ScalarType::UInt8),
                    scal("green", ScalarType::UInt8),
                    scal("blue", ScalarType::UInt8),
                ],
            },
            ElementDef {
                name: "face".into(),
                count: mesh.faces.len() as u64,
                properties: vec![PropertyDef {
                    name: "vertex_indices".into(),
                    kind: PropertyKind::List {
                        count: ScalarType::UInt8,
                        item: ScalarType::Int32,
                    },
                }],
            },
        ],
    };
    let mut w = io::BufWriter::with_capacity(1 << 16, writer);
    header.write_to(&mut w, format)?;
    let mut vw = PlyValueWriter::new(w, format);
    for i in 0..mesh.positions.len() {
        let p = mesh.positions[i];
        let n = mesh
            .normals
            .get(i)
            .copied()
            .unwrap_or(math::FALLBACK_NORMAL);
        let c = mesh.colors.get(i).copied().unwrap_or(DEFAULT_COLOR);
        for v in p.iter().chain(n.iter()) {
            vw.value(coord, Value::Float(*v))?;
        }
        for v in c {
            vw.value(ScalarType::UInt8, Value::Int(quantize_u8(v) as i64))?;
        }
        vw.end_row()?;
    }
    for f in &mesh.faces {
        vw.value(ScalarType::UInt8, Value::Int(3))?;
        for &i in f {
            vw.value(ScalarType::Int32, Value::Int(i as i64))?;
        }
        vw.end_row()?;
    }
    vw.into_inner().flush()
}

/// Maps 0..1 to 0..255 by rounding (`floor(c·255 + 0.5)`), clamping first;
/// NaN maps to 0.
pub fn quantize_u8(c: f64) -> u8 {
    if c.is_nan() {
        return 0;
    }
    // The operand is ≥ 0.5, so truncation is floor (and avoids a libm call).
    (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}
