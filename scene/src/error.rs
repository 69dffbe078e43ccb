//! Error values for every fallible operation of the crate.
//!
//! Every error names the file (or scene spec) it concerns, where in it the
//! problem was found — `line:column` for text (ASCII PLY, `.tri`), a byte
//! offset for binary PLY — and, for element data, which element, row and
//! property was being read. Nothing in this crate panics on user input: a
//! malformed file always ends up as a [`SceneError`].

use serde::Serialize;
use std::fmt;
use std::sync::Arc;

/// Where in a file an error was detected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Location {
    /// Not tied to a position (e.g. opening the file failed).
    Unknown,
    /// Text input: 1-based line and 1-based byte column.
    Line { line: u64, column: u64 },
    /// Binary input: 0-based byte offset from the start of the file.
    Byte { offset: u64 },
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Unknown => Ok(()),
            Location::Line { line, column } => write!(f, ":{line}:{column}"),
            Location::Byte { offset } => write!(f, ": byte {offset}"),
        }
    }
}

/// Which element row was being read when the error happened.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RowContext {
    /// Element name (`vertex`, `face`, …; `Triangulo` for `.tri` files).
    pub element: String,
    /// 0-based row index inside the element (the same number a face uses to
    /// refer to a vertex).
    pub row: u64,
    /// The property being read, when known.
    pub property: Option<String>,
}

/// What went wrong. [`SceneError`] adds the where.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
    #[error("not a PLY file: the first line must be `ply`")]
    NotPly,
    #[error(
        "unknown PLY format `{0}` (expected ascii, binary_little_endian or binary_big_endian)"
    )]
    UnknownFormat(String),
    #[error("unsupported PLY version `{0}` (only 1.0 is defined)")]
    UnsupportedVersion(String),
    #[error("bad header: {0}")]
    BadHeader(String),
    #[error("truncated data: {0}")]
    Truncated(String),
    #[error("bad number `{token}`: {reason}")]
    BadNumber { token: String, reason: String },
    #[error("vertex index {index} out of range (the file has {count} vertices)")]
    IndexOutOfRange { index: i64, count: u64 },
    #[error("non-finite value {value} for `{what}`")]
    NonFinite { what: String, value: f64 },
    #[error("count mismatch: {0}")]
    CountMismatch(String),
    #[error("missing {0}")]
    Missing(String),
    #[error("unsupported: {0}")]
    Unsupported(String),
    #[error("syntax error: {0}")]
    Syntax(String),
    #[error("unknown scene: {0}")]
    UnknownSpec(String),
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

impl ErrorKind {
    /// A stable, machine-readable name for the kind (for `--json` output and
    /// tests): `io`, `not_ply`, `unknown_format`, `unsupported_version`,
    /// `bad_header`, `truncated`, `bad_number`, `index_out_of_range`,
    /// `non_finite`, `count_mismatch`, `missing`, `unsupported`, `syntax`,
    /// `unknown_spec`, `invalid_parameter`, `png`.
    pub fn code(&self) -> &'static str {
        match self {
            ErrorKind::Io(_) => "io",
            ErrorKind::NotPly => "not_ply",
            ErrorKind::UnknownFormat(_) => "unknown_format",
            ErrorKind::UnsupportedVersion(_) => "unsupported_version",
            ErrorKind::BadHeader(_) => "bad_header",
            ErrorKind::Truncated(_) => "truncated",
            ErrorKind::BadNumber { .. } => "bad_number",
            ErrorKind::IndexOutOfRange { .. } => "index_out_of_range",
            ErrorKind::NonFinite { .. } => "non_finite",
            ErrorKind::CountMismatch(_) => "count_mismatch",
            ErrorKind::Missing(_) => "missing",
            ErrorKind::Unsupported(_) => "unsupported",
            ErrorKind::Syntax(_) => "syntax",
            ErrorKind::UnknownSpec(_) => "unknown_spec",
            ErrorKind::InvalidParameter(_) => "invalid_parameter",
            ErrorKind::Png(_) => "png",
        }
    }
}

/// An error with its file, position and row context.
///
/// Displays as `FILE:LINE:COL: element `vertex` row 12 property `x`: MESSAGE`
/// (text) or `FILE: byte 1234: …` (binary).
#[derive(Debug)]
pub struct SceneError {
    /// The file path or scene spec the error concerns.
    pub file: Arc<str>,
    pub location: Location,
    pub context: Option<Box<RowContext>>,
    pub kind: ErrorKind,
}

/// Result alias used throughout the crate.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;

impl SceneError {
    /// Builds an error without row context.
    pub fn new(file: impl Into<Arc<str>>, location: Location, kind: ErrorKind) -> Self {
        SceneError {
            file: file.into(),
            location,
            context: None,
            kind,
        }
    }

    /// An error about a whole file or a parameter, with no position.
    pub fn general(file: impl Into<Arc<str>>, kind: ErrorKind) -> Self {
        Self::new(file, Location::Unknown, kind)
    }

    /// Attaches row context unless some is already present (the innermost
    /// reader knows best).
    pub fn with_row(mut self, element: &str, row: u64, property: Option<&str>) -> Self {
        if self.context.is_none() {
            self.context = Some(Box::new(RowContext {
                element: element.to_string(),
                row,
                property: property.map(str::to_string),
            }));
        }
        self
    }

    /// Shorthand for `self.kind.code()`.
    pub fn code(&self) -> &'static str {
        self.kind.code()
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", self.file, self.location)?;
        if let Some(c) = &self.context {
            write!(f, ": element `{}` row {}", c.element, c.row)?;
            if let Some(p) = &c.property {
                write!(f, " property `{p}`")?;
            }
        }
        write!(f, ": {}", self.kind)
    }
}

impl std::error::Error for SceneError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }
}
