//! Assembler diagnostics. Every error names the file, line and column (1-based, counted in
//! characters), the offending token and what was expected, so an editor can jump to it.

use std::fmt;

/// One problem in one source file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters.
    pub col: usize,
    /// The offending token as written (empty at the end of a line or for whole-file problems).
    pub token: String,
    /// What went wrong, normally "expected X, found 'Y'".
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.col, self.message
        )
    }
}

/// The result of a failed assembly: one or more diagnostics, in source order.
///
/// The assemblers recover at the next line (context files: the next statement), so one run
/// reports every independent mistake; [`AsmError::MAX_DIAGNOSTICS`] caps the cascade.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AsmError {
    /// Never empty.
    pub diagnostics: Vec<Diagnostic>,
}

impl AsmError {
    /// Stop collecting after this many diagnostics: past that they are rarely useful.
    pub const MAX_DIAGNOSTICS: usize = 50;

    pub fn single(d: Diagnostic) -> Self {
        AsmError {
            diagnostics: vec![d],
        }
    }

    /// The first (usually the root-cause) diagnostic.
    pub fn first(&self) -> &Diagnostic {
        // Constructed non-empty everywhere; a default keeps this total anyway.
        static EMPTY: Diagnostic = Diagnostic {
            file: String::new(),
            line: 0,
            col: 0,
            token: String::new(),
            message: String::new(),
        };
        self.diagnostics.first().unwrap_or(&EMPTY)
    }

    pub(crate) fn from_vec(diagnostics: Vec<Diagnostic>) -> Option<Self> {
        (!diagnostics.is_empty()).then_some(AsmError { diagnostics })
    }
}

impl fmt::Display for AsmError {
    /// One diagnostic per line, `file:line:col: message`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for AsmError {}

/// A diagnostic without its file name: what the parsers produce before the file is known.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Err0 {
    pub line: usize,
    pub col: usize,
    pub token: String,
    pub message: String,
}

impl Err0 {
    pub fn new(line: usize, col: usize, token: &str, message: impl Into<String>) -> Self {
        Err0 {
            line,
            col,
            token: token.to_string(),
            message: message.into(),
        }
    }

    pub fn in_file(self, file: &str) -> Diagnostic {
        Diagnostic {
            file: file.to_string(),
            line: self.line,
            col: self.col,
            token: self.token,
            message: self.message,
        }
    }
}

/// Collects diagnostics up to the cap.
#[derive(Debug, Default)]
pub(crate) struct Sink {
    pub file: String,
    pub diags: Vec<Diagnostic>,
}

impl Sink {
    pub fn new(file: &str) -> Self {
        Sink {
            file: file.to_string(),
            diags: Vec::new(),
        }
    }
    pub fn push(&mut self, e: Err0) {
        if self.diags.len() < AsmError::MAX_DIAGNOSTICS {
            self.diags.push(e.in_file(&self.file));
        }
    }
    pub fn full(&self) -> bool {
        self.diags.len() >= AsmError::MAX_DIAGNOSTICS
    }
    pub fn finish(self) -> Result<(), AsmError> {
        match AsmError::from_vec(self.diags) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}
