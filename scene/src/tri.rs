//! The source's own triangle-list format (`.tri`, docs/scene.md): an optional
//! `Coordenadas xmin xmax ymin ymax width height`, `numTriangulos N`, then one `Triangulo`
//! line of 27 numbers per triangle (per vertex position, normal, RGB reflectance). Reading
//! streams in batches; errors carry `file:line:column`.

use crate::error::{ErrorKind, Location, Result, SceneError};
use crate::input::{Input, Mark};
use crate::mesh::{Triangle, TriangleSource, Viewport};
use std::io::{self, Read, Seek, Write};
use std::sync::Arc;

const MAX_TOKEN: usize = 128;
const FIELD_NAMES: [&str; 9] = ["x", "y", "z", "nx", "ny", "nz", "Rr", "Rg", "Rb"];

/// Streaming `.tri` reader.
pub struct TriReader<R> {
    input: Input<R>,
    token: Vec<u8>,
    viewport: Option<Viewport>,
    declared: u64,
    read: u64,
    data_mark: Mark,
    done: bool,
}

impl<R: Read> TriReader<R> {
    /// Reads the header (`Coordenadas`, `numTriangulos`).
    pub fn new(reader: R, name: impl Into<Arc<str>>) -> Result<Self> {
        let mut input = Input::new(reader, name.into());
        let mut token = Vec::with_capacity(MAX_TOKEN);
        input.skip_blank()?;
        let pos = input.read_token(&mut token, MAX_TOKEN)?;
        let mut viewport = None;
        let mut t = Self::token_text(&token);
        if t == "Coordenadas" {
            let mut v = [0.0f64; 4];
            for (i, slot) in v.iter_mut().enumerate() {
                let name = ["xmin", "xmax", "ymin", "ymax"][i];
                *slot = Self::number(&mut input, &mut token, name)?;
            }
            let w = Self::integer(&mut input, &mut token, "width")?;
            let h = Self::integer(&mut input, &mut token, "height")?;
            Self::end_line(&mut input)?;
            let vp = Viewport {
                xmin: v[0],
                xmax: v[1],
                ymin: v[2],
                ymax: v[3],
                width: u32::try_from(w).unwrap_or(u32::MAX),
                height: u32::try_from(h).unwrap_or(u32::MAX),
            };
            if let Err(msg) = vp.validate() {
                return Err(SceneError::new(
                    input.name.clone(),
                    pos.line_loc(),
                    ErrorKind::InvalidParameter(format!("Coordenadas: {msg}")),
                ));
            }
            viewport = Some(vp);
            input.skip_blank()?;
            let pos2 = input.read_token(&mut token, MAX_TOKEN)?;
            t = Self::token_text(&token);
            if t != "numTriangulos" {
                return Err(Self::syntax(&input, pos2.line_loc(), "`numTriangulos`", &t));
            }
        } else if t != "numTriangulos" {
            return Err(Self::syntax(
                &input,
                pos.line_loc(),
                "`Coordenadas` or `numTriangulos`",
                &t,
            ));
        }
        let declared = Self::integer(&mut input, &mut token, "numTriangulos")?;
        Self::end_line(&mut input)?;
        let data_mark = input.mark();
        Ok(TriReader {
            input,
            token,
            viewport,
            declared,
            read: 0,
            data_mark,
            done: false,
        })
    }

    fn token_text(tok: &[u8]) -> String {
        // Control characters (NUL, escape sequences) would garble the terminal: escape them.
        String::from_utf8_lossy(tok)
            .chars()
            .take(40)
            .flat_map(|c| {
                let esc: Vec<char> = if c.is_control() {
                    c.escape_default().collect()
                } else {
                    vec![c]
                };
                esc
            })
            .collect()
    }

    fn syntax(input: &Input<R>, loc: Location, expected: &str, found: &str) -> SceneError {
        let found = if found.is_empty() {
            "end of file".to_string()
        } else {
            format!("`{found}`")
        };
        SceneError::new(
            input.name.clone(),
            loc,
            ErrorKind::Syntax(format!("expected {expected}, found {found}")),
        )
    }

    /// Reads a token on the current line.
    fn inline_token(input: &mut Input<R>, token: &mut Vec<u8>, what: &str) -> Result<Location> {
        match input.skip_inline_space()? {
            None | Some(b'\n') => {
                let at_eof = input.at_eof()?;
                let loc = input.here().line_loc();
                let kind = if at_eof {
                    ErrorKind::Truncated(format!("the file ends before `{what}`"))
                } else {
                    ErrorKind::CountMismatch(format!("the line ends before `{what}`"))
                };
                Err(SceneError::new(input.name.clone(), loc, kind))
            }
            Some(_) => Ok(input.read_token(token, MAX_TOKEN)?.line_loc()),
        }
    }

    fn number(input: &mut Input<R>, token: &mut Vec<u8>, what: &str) -> Result<f64> {
        let loc = Self::inline_token(input, token, what)?;
        let text = std::str::from_utf8(token).unwrap_or("");
        let v: f64 = text.parse().map_err(|_| {
            SceneError::new(
                input.name.clone(),
                loc,
                ErrorKind::BadNumber {
                    token: Self::token_text(token),
                    reason: format!("`{what}` must be a number"),
                },
            )
        })?;
        if !v.is_finite() {
            return Err(SceneError::new(
                input.name.clone(),
                loc,
                ErrorKind::NonFinite {
                    what: what.into(),
                    value: v,
                },
            ));
        }
        Ok(v)
    }

    fn integer(input: &mut Input<R>, token: &mut Vec<u8>, what: &str) -> Result<u64> {
        let loc = Self::inline_token(input, token, what)?;
        let text = std::str::from_utf8(token).unwrap_or("");
        text.parse::<u64>().map_err(|_| {
            SceneError::new(
                input.name.clone(),
                loc,
                ErrorKind::BadNumber {
                    token: Self::token_text(token),
                    reason: format!("`{what}` must be a non-negative integer"),
                },
            )
        })
    }

    fn end_line(input: &mut Input<R>) -> Result<()> {
        match input.skip_inline_space()? {
            None | Some(b'\n') => Ok(()),
            Some(_) => Err(SceneError::new(
                input.name.clone(),
                input.here().line_loc(),
                ErrorKind::CountMismatch("unexpected extra values at the end of the line".into()),
            )),
        }
    }

    /// The `Coordenadas` viewport, if the file has one.
    pub fn viewport(&self) -> Option<Viewport> {
        self.viewport
    }

    /// The `numTriangulos` count (not trusted for allocation).
    pub fn declared(&self) -> u64 {
        self.declared
    }

    /// Triangles read so far.
    pub fn read_count(&self) -> u64 {
        self.read
    }

    fn read_one(&mut self) -> Result<Triangle> {
        let row = self.read;
        let ctx = |e: SceneError| e.with_row("Triangulo", row, None);
        self.input.skip_blank()?;
        if self.input.at_eof()? {
            return Err(SceneError::new(
                self.input.name.clone(),
                self.input.here().line_loc(),
                ErrorKind::Truncated(format!(
                    "the file ends after {row} of {} triangles",
                    self.declared
                )),
            ));
        }
        let pos = self.input.read_token(&mut self.token, MAX_TOKEN)?;
        if self.token != b"Triangulo" {
            let t = Self::token_text(&self.token);
            return Err(ctx(Self::syntax(
                &self.input,
                pos.line_loc(),
                "`Triangulo`",
                &t,
            )));
        }
        let mut vals = [0.0f64; 27];
        for (i, v) in vals.iter_mut().enumerate() {
            let what = format!("{}{}", FIELD_NAMES[i % 9], i / 9);
            let r = Self::number(&mut self.input, &mut self.token, &what);
            *v = r.map_err(|e| e.with_row("Triangulo", row, Some(&what)))?;
        }
        Self::end_line(&mut self.input).map_err(ctx)?;
        let mut t = Triangle {
            pos: [[0.0; 3]; 3],
            normal: [[0.0; 3]; 3],
            color: [[0.0; 3]; 3],
        };
        for k in 0..3 {
            let b = k * 9;
            t.pos[k] = [vals[b], vals[b + 1], vals[b + 2]];
            t.normal[k] = [vals[b + 3], vals[b + 4], vals[b + 5]];
            t.color[k] = [vals[b + 6], vals[b + 7], vals[b + 8]];
        }
        self.read += 1;
        Ok(t)
    }

    /// Checks nothing but blank space follows the declared triangles.
    fn check_end(&mut self) -> Result<()> {
        self.input.skip_blank()?;
        if self.input.at_eof()? {
            return Ok(());
        }
        Err(SceneError::new(
            self.input.name.clone(),
            self.input.here().line_loc(),
            ErrorKind::CountMismatch(format!(
                "more data after the {} triangles declared by numTriangulos",
                self.declared
            )),
        ))
    }

    /// Reads the rest and validates the end of the file.
    pub fn finish(mut self) -> Result<u64> {
        let mut v = Vec::new();
        while self.next_batch(4096, &mut v)? > 0 {
            v.clear();
        }
        Ok(self.read)
    }
}

impl<R: Read + Seek> TriReader<R> {
    /// Goes back to the first triangle (for a bounds pre-pass).
    pub fn rewind(&mut self) -> Result<()> {
        self.input.restore(self.data_mark)?;
        self.read = 0;
        self.done = false;
        Ok(())
    }
}

impl<R: Read> TriangleSource for TriReader<R> {
    fn next_batch(&mut self, max: usize, out: &mut Vec<Triangle>) -> Result<usize> {
        let mut n = 0;
        while n < max && self.read < self.declared {
            out.push(self.read_one()?);
            n += 1;
        }
        if self.read >= self.declared && !self.done {
            self.done = true;
            self.check_end()?;
        }
        Ok(n)
    }
}

/// Streaming `.tri` writer. The count goes in the header, so it is given up
/// front and checked by [`finish`](Self::finish).
pub struct TriWriter<W: Write> {
    out: io::BufWriter<W>,
    name: Arc<str>,
    declared: u64,
    written: u64,
    line: String,
}

impl<W: Write> TriWriter<W> {
    /// Writes the header. `name` is used in errors.
    pub fn new(
        writer: W,
        name: impl Into<Arc<str>>,
        viewport: Option<&Viewport>,
        count: u64,
    ) -> Result<Self> {
        let name = name.into();
        let mut out = io::BufWriter::with_capacity(1 << 16, writer);
        let r = (|| -> io::Result<()> {
            if let Some(v) = viewport {
                writeln!(
                    out,
                    "Coordenadas {:?} {:?} {:?} {:?} {} {}",
                    v.xmin, v.xmax, v.ymin, v.ymax, v.width, v.height
                )?;
            }
            writeln!(out, "numTriangulos {count}")
        })();
        r.map_err(|e| SceneError::general(name.clone(), ErrorKind::Io(e)))?;
        Ok(TriWriter {
            out,
            name,
            declared: count,
            written: 0,
            line: String::with_capacity(512),
        })
    }

    /// Writes one `Triangulo` line (numbers in shortest round-trip form).
    pub fn write(&mut self, t: &Triangle) -> Result<()> {
        use std::fmt::Write as _;
        if self.written >= self.declared {
            return Err(SceneError::general(
                self.name.clone(),
                ErrorKind::CountMismatch(format!(
                    "more triangles written than the {} declared",
                    self.declared
                )),
            ));
        }
        self.line.clear();
        self.line.push_str("Triangulo");
        for k in 0..3 {
            for v in t.pos[k].iter().chain(&t.normal[k]).chain(&t.color[k]) {
                let _ = write!(self.line, " {v:?}");
            }
        }
        self.line.push('\n');
        self.out
            .write_all(self.line.as_bytes())
            .map_err(|e| SceneError::general(self.name.clone(), ErrorKind::Io(e)))?;
        self.written += 1;
        Ok(())
    }

    /// Flushes and checks the declared count was written.
    pub fn finish(mut self) -> Result<W> {
        if self.written != self.declared {
            return Err(SceneError::general(
                self.name.clone(),
                ErrorKind::CountMismatch(format!(
                    "{} triangles written, {} declared",
                    self.written, self.declared
                )),
            ));
        }
        self.out
            .flush()
            .map_err(|e| SceneError::general(self.name.clone(), ErrorKind::Io(e)))?;
        self.out
            .into_inner()
            .map_err(|e| SceneError::general(self.name.clone(), ErrorKind::Io(e.into_error())))
    }
}
