//! Scene specs and the entry points the CLI wires up: [`load_scene`],
//! [`open_scene`], [`scene_info`] (`morpho info`), [`convert`]
//! (`morpho convert`) and [`render_scene`] (`morpho render --engine
//! reference`).
//!
//! A scene spec is `builtin:NAME[:ARG]` (see [`crate::builtin`]) or a path.
//! Paths ending in `.ply` or `.tri` (any case) are read as such; other paths
//! are recognised by content (`ply` magic line, or a first word
//! `Coordenadas`/`numTriangulos`).

use crate::builtin::Builtin;
use crate::camera::{Camera, LookAt, Projection, View};
use crate::error::{ErrorKind, Result, SceneError};
use crate::lighting::{Lighting, Material, Shading, ViewLight};
use crate::math::{self, Vec3, FALLBACK_NORMAL};
use crate::mesh::{
    Aabb, Mesh, MeshSource, NormalAccumulator, NormalWeighting, Triangle, TriangleSource, Viewport,
    DEFAULT_COLOR,
};
use crate::ply::{self, PlyFormat, PlyReader, PlyValueWriter, ScalarType, Value};
use crate::render::{self, Framebuffer, RenderOptions, RenderStats};
use crate::tri::{TriReader, TriWriter};
use serde::Serialize;
use std::fmt;
use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// What a spec refers to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SceneSpec {
    Builtin(Builtin),
    Ply(PathBuf),
    Tri(PathBuf),
}

fn io_err(name: &str, e: io::Error) -> SceneError {
    SceneError::general(name, ErrorKind::Io(e))
}

fn open(path: &Path) -> Result<File> {
    File::open(path).map_err(|e| io_err(&path.display().to_string(), e))
}

fn ext_lower(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

/// Resolves a spec string. Unknown `builtin:` names, and files that are
/// neither `.ply`/`.tri` nor recognisable by content, are
/// [`ErrorKind::UnknownSpec`] errors.
pub fn parse_spec(spec: &str) -> Result<SceneSpec> {
    if spec.starts_with("builtin:") {
        return Builtin::parse(spec).map(SceneSpec::Builtin);
    }
    if spec.is_empty() {
        return Err(SceneError::general(
            spec,
            ErrorKind::UnknownSpec("empty scene spec".into()),
        ));
    }
    let path = PathBuf::from(spec);
    match ext_lower(&path).as_deref() {
        Some("ply") => return Ok(SceneSpec::Ply(path)),
        Some("tri") => return Ok(SceneSpec::Tri(path)),
        _ => {}
    }
    // Sniff the first bytes.
    let mut head = [0u8; 64];
    let mut f = open(&path)?;
    let mut n = 0;
    while n < head.len() {
        match f.read(&mut head[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(io_err(spec, e)),
        }
    }
    let head = &head[..n];
    if head.starts_with(b"ply\n") || head.starts_with(b"ply\r") || head.starts_with(b"ply ") {
        return Ok(SceneSpec::Ply(path));
    }
    let text = String::from_utf8_lossy(head);
    let first = text.split_ascii_whitespace().next().unwrap_or("");
    if first == "Coordenadas" || first == "numTriangulos" {
        return Ok(SceneSpec::Tri(path));
    }
    Err(SceneError::general(
        spec,
        ErrorKind::UnknownSpec(format!(
            "`{spec}` is not a PLY or .tri file (expected a .ply/.tri path or builtin:{})",
            crate::builtin::BUILTIN_NAMES.join("|builtin:")
        )),
    ))
}

/// Loads a whole scene into memory (faces included). Missing normals are
/// computed (area weighted), missing colours set to [`DEFAULT_COLOR`].
pub fn load_scene(spec: &str) -> Result<Mesh> {
    match parse_spec(spec)? {
        SceneSpec::Builtin(b) => Ok(b.mesh()),
        SceneSpec::Ply(p) => {
            let f = open(&p)?;
            ply::read_ply_mesh(f, spec, NormalWeighting::Area).map(|(m, _)| m)
        }
        SceneSpec::Tri(p) => {
            let mut r = TriReader::new(open(&p)?, spec)?;
            let mut mesh = Mesh::from_triangles(&[]);
            mesh.viewport = r.viewport();
            let mut batch = Vec::new();
            loop {
                batch.clear();
                if r.next_batch(1 << 14, &mut batch)? == 0 {
                    break;
                }
                for t in &batch {
                    mesh.push_triangle(t);
                }
            }
            Ok(mesh)
        }
    }
}

/// A scene opened for streaming: bounds and viewport known up front,
/// triangles delivered in batches. Only the vertices of a PLY file are held;
/// faces and `.tri` triangles stream from disk.
pub struct SceneStream {
    pub name: String,
    /// Bounds of all vertices (PLY: every vertex, used or not).
    pub bounds: Aabb,
    pub viewport: Option<Viewport>,
    /// Triangle count if known before streaming.
    pub triangles: Option<u64>,
    source: Box<dyn TriangleSource + Send>,
}

impl TriangleSource for SceneStream {
    fn next_batch(&mut self, max: usize, out: &mut Vec<Triangle>) -> Result<usize> {
        self.source.next_batch(max, out)
    }
}

struct PlyStream {
    reader: PlyReader<File>,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    colors: Option<Vec<Vec3>>,
    faces: Vec<[u32; 3]>,
    done: bool,
}

impl PlyStream {
    fn triangle(&self, f: [u32; 3]) -> Triangle {
        let get = |v: &[Vec3], i: u32, d: Vec3| v.get(i as usize).copied().unwrap_or(d);
        Triangle {
            pos: f.map(|i| get(&self.positions, i, [0.0; 3])),
            normal: f.map(|i| get(&self.normals, i, FALLBACK_NORMAL)),
            color: match &self.colors {
                Some(c) => f.map(|i| get(c, i, DEFAULT_COLOR)),
                None => [DEFAULT_COLOR; 3],
            },
        }
    }
}

impl TriangleSource for PlyStream {
    fn next_batch(&mut self, max: usize, out: &mut Vec<Triangle>) -> Result<usize> {
        self.faces.clear();
        let n = self.reader.next_faces(max, &mut self.faces)?;
        if n == 0 && !self.done {
            self.reader.finish_in_place()?;
            self.done = true;
        }
        for i in 0..self.faces.len() {
            let t = self.triangle(self.faces[i]);
            out.push(t);
        }
        Ok(n)
    }
}

/// Opens a scene for streaming. A PLY file without normals is read twice
/// (first pass accumulates normals, see [`NormalAccumulator`]); a `.tri`
/// file is read twice (first pass finds its bounds), so memory stays
/// bounded by the vertex count (PLY) or the batch size (`.tri`).
pub fn open_scene(spec: &str) -> Result<SceneStream> {
    match parse_spec(spec)? {
        SceneSpec::Builtin(crate::builtin::Builtin::IcoStream(n)) => {
            let mut bounds = Aabb::EMPTY;
            bounds.include([-1.0; 3]);
            bounds.include([1.0; 3]);
            Ok(SceneStream {
                name: spec.to_string(),
                bounds,
                viewport: None,
                triangles: Some(n),
                source: Box::new(crate::builtin::IcoStream::new(n)),
            })
        }
        SceneSpec::Builtin(b) => {
            let mesh = b.mesh();
            Ok(SceneStream {
                name: spec.to_string(),
                bounds: mesh.bounds(),
                viewport: mesh.viewport,
                triangles: Some(mesh.faces.len() as u64),
                source: Box::new(MeshSource::new(mesh)),
            })
        }
        SceneSpec::Ply(p) => {
            let mut reader = PlyReader::new(open(&p)?, spec)?;
            let v = reader.read_vertices()?;
            let mut bounds = Aabb::EMPTY;
            v.positions.iter().for_each(|&p| bounds.include(p));
            let (normals, triangles) = match v.normals {
                Some(n) => (n, None),
                None => {
                    let mut acc = NormalAccumulator::new(v.positions.len(), NormalWeighting::Area);
                    let mut faces = Vec::new();
                    loop {
                        faces.clear();
                        if reader.next_faces(1 << 14, &mut faces)? == 0 {
                            break;
                        }
                        faces.iter().for_each(|&f| acc.add(&v.positions, f));
                    }
                    let stats = reader.finish_in_place()?;
                    reader.rewind_faces()?;
                    (acc.finish(), Some(stats.triangles))
                }
            };
            Ok(SceneStream {
                name: spec.to_string(),
                bounds,
                viewport: None,
                triangles,
                source: Box::new(PlyStream {
                    reader,
                    positions: v.positions,
                    normals,
                    colors: v.colors,
                    faces: Vec::new(),
                    done: false,
                }),
            })
        }
        SceneSpec::Tri(p) => {
            let mut r = TriReader::new(open(&p)?, spec)?;
            let bounds = tri_bounds(&mut r)?;
            r.rewind()?;
            Ok(SceneStream {
                name: spec.to_string(),
                bounds,
                viewport: r.viewport(),
                triangles: Some(r.declared()),
                source: Box::new(r),
            })
        }
    }
}

/// Reads all triangles (validating them) and returns their bounds.
fn tri_bounds<R: Read>(r: &mut TriReader<R>) -> Result<Aabb> {
    let mut b = Aabb::EMPTY;
    let mut batch = Vec::new();
    loop {
        batch.clear();
        if r.next_batch(1 << 14, &mut batch)? == 0 {
            return Ok(b);
        }
        for t in &batch {
            t.pos.iter().for_each(|&p| b.include(p));
        }
    }
}

/// One element of a PLY header, for [`SceneInfo`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ElementSummary {
    pub name: String,
    pub count: u64,
    /// `type name` or `list count_type item_type name`.
    pub properties: Vec<String>,
}

/// What `morpho info FILE [--json]` prints. Gathering it reads (and so
/// validates) the whole file, holding only vertices.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneInfo {
    pub source: String,
    /// `ply ascii`, `ply binary_little_endian`, `ply binary_big_endian`,
    /// `tri` or `builtin`.
    pub format: String,
    pub file_bytes: Option<u64>,
    /// Distinct vertices (PLY, builtin); `.tri` has 3 per triangle.
    pub vertices: u64,
    /// Face rows (PLY) or triangles (`.tri`, builtin).
    pub faces: u64,
    /// Triangles after fan triangulation.
    pub triangles: u64,
    /// Faces with more than 3 vertices.
    pub polygons_triangulated: u64,
    /// Faces with fewer than 3 vertices (ignored).
    pub faces_skipped: u64,
    /// Triangles of zero area (drawn as nothing).
    pub degenerate_triangles: u64,
    pub has_normals: bool,
    pub has_colors: bool,
    /// `None` for an empty scene.
    pub bounds: Option<Aabb>,
    pub viewport: Option<Viewport>,
    pub comments: Vec<String>,
    pub obj_info: Vec<String>,
    pub elements: Vec<ElementSummary>,
    /// Elements and properties present but not used.
    pub ignored: Vec<String>,
}

impl SceneInfo {
    /// Pretty JSON (for `--json`).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }
}

impl fmt::Display for SceneInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "source:     {}", self.source)?;
        writeln!(f, "format:     {}", self.format)?;
        if let Some(b) = self.file_bytes {
            writeln!(f, "size:       {b} bytes")?;
        }
        writeln!(f, "vertices:   {}", self.vertices)?;
        writeln!(f, "faces:      {}", self.faces)?;
        writeln!(
            f,
            "triangles:  {} ({} polygons fan-triangulated, {} faces skipped, {} degenerate)",
            self.triangles,
            self.polygons_triangulated,
            self.faces_skipped,
            self.degenerate_triangles
        )?;
        writeln!(
            f,
            "normals:    {}",
            if self.has_normals {
                "yes"
            } else {
                "no (computed on load)"
            }
        )?;
        writeln!(
            f,
            "colours:    {}",
            if self.has_colors {
                "yes"
            } else {
                "no (grey 0.8)"
            }
        )?;
        match &self.bounds {
            Some(b) => writeln!(
                f,
                "bounds:     x {} .. {}, y {} .. {}, z {} .. {}",
                b.min[0], b.max[0], b.min[1], b.max[1], b.min[2], b.max[2]
            )?,
            None => writeln!(f, "bounds:     (empty)")?,
        }
        if let Some(v) = &self.viewport {
            writeln!(
                f,
                "viewport:   x {} .. {}, y {} .. {}, {}x{} pixels",
                v.xmin, v.xmax, v.ymin, v.ymax, v.width, v.height
            )?;
        }
        for c in &self.comments {
            writeln!(f, "comment:    {c}")?;
        }
        for c in &self.obj_info {
            writeln!(f, "obj_info:   {c}")?;
        }
        for e in &self.elements {
            writeln!(
                f,
                "element:    {} {} [{}]",
                e.name,
                e.count,
                e.properties.join(", ")
            )?;
        }
        if !self.ignored.is_empty() {
            writeln!(f, "ignored:    {}", self.ignored.join(", "))?;
        }
        Ok(())
    }
}

fn is_degenerate(p: [Vec3; 3]) -> bool {
    math::length(math::cross(math::sub(p[1], p[0]), math::sub(p[2], p[0]))) == 0.0
}

/// Gathers [`SceneInfo`] for a spec, validating the whole file.
pub fn scene_info(spec: &str) -> Result<SceneInfo> {
    let parsed = parse_spec(spec)?;
    let file_bytes = match &parsed {
        SceneSpec::Ply(p) | SceneSpec::Tri(p) => std::fs::metadata(p).ok().map(|m| m.len()),
        SceneSpec::Builtin(_) => None,
    };
    let mut info = SceneInfo {
        source: spec.to_string(),
        format: String::new(),
        file_bytes,
        vertices: 0,
        faces: 0,
        triangles: 0,
        polygons_triangulated: 0,
        faces_skipped: 0,
        degenerate_triangles: 0,
        has_normals: true,
        has_colors: true,
        bounds: None,
        viewport: None,
        comments: Vec::new(),
        obj_info: Vec::new(),
        elements: Vec::new(),
        ignored: Vec::new(),
    };
    let mut bounds = Aabb::EMPTY;
    match parsed {
        SceneSpec::Builtin(crate::builtin::Builtin::IcoStream(n)) => {
            // Not materialised: counts only (3 unshared vertices per triangle).
            info.format = "builtin".into();
            info.vertices = 3 * n;
            info.faces = n;
            info.triangles = n;
            bounds.include([-1.0; 3]);
            bounds.include([1.0; 3]);
        }
        SceneSpec::Builtin(b) => {
            let m = b.mesh();
            info.format = "builtin".into();
            info.vertices = m.positions.len() as u64;
            info.faces = m.faces.len() as u64;
            info.triangles = info.faces;
            info.degenerate_triangles = m.degenerate_faces();
            bounds = m.bounds();
        }
        SceneSpec::Ply(p) => {
            let mut r = PlyReader::new(open(&p)?, spec)?;
            let h = r.header().clone();
            info.format = format!("ply {}", h.format.header_name());
            info.comments = h.comments.clone();
            info.obj_info = h.obj_info.clone();
            info.elements = h
                .elements
                .iter()
                .map(|e| ElementSummary {
                    name: e.name.clone(),
                    count: e.count,
                    properties: e
                        .properties
                        .iter()
                        .map(|p| match p.kind {
                            ply::PropertyKind::Scalar(t) => format!("{} {}", t.name(), p.name),
                            ply::PropertyKind::List { count, item } => {
                                format!("list {} {} {}", count.name(), item.name(), p.name)
                            }
                        })
                        .collect(),
                })
                .collect();
            info.ignored = r.ignored();
            let v = r.read_vertices()?;
            info.vertices = v.positions.len() as u64;
            info.has_normals = v.normals.is_some();
            info.has_colors = v.colors.is_some();
            v.positions.iter().for_each(|&p| bounds.include(p));
            let mut faces = Vec::new();
            loop {
                faces.clear();
                if r.next_faces(1 << 14, &mut faces)? == 0 {
                    break;
                }
                for f in &faces {
                    let t = f.map(|i| v.positions.get(i as usize).copied().unwrap_or([0.0; 3]));
                    if is_degenerate(t) {
                        info.degenerate_triangles += 1;
                    }
                }
            }
            let s = r.finish()?;
            info.faces = s.faces;
            info.triangles = s.triangles;
            info.polygons_triangulated = s.polygons;
            info.faces_skipped = s.skipped;
        }
        SceneSpec::Tri(p) => {
            let mut r = TriReader::new(open(&p)?, spec)?;
            info.format = "tri".into();
            info.viewport = r.viewport();
            let mut batch = Vec::new();
            loop {
                batch.clear();
                if r.next_batch(1 << 14, &mut batch)? == 0 {
                    break;
                }
                for t in &batch {
                    t.pos.iter().for_each(|&p| bounds.include(p));
                    if is_degenerate(t.pos) {
                        info.degenerate_triangles += 1;
                    }
                }
            }
            info.faces = r.read_count();
            info.triangles = info.faces;
            info.vertices = 3 * info.faces;
        }
    }
    info.bounds = (!bounds.is_empty()).then_some(bounds);
    Ok(info)
}

/// Settings for [`convert`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConvertOptions {
    /// `.tri` output: image width of the `Coordenadas` line.
    pub width: u32,
    /// `.tri` output: image height; `None` = from the scene's aspect ratio.
    pub height: Option<u32>,
    /// `.tri` output: free border around the scene, fraction of its extent.
    pub margin: f64,
    /// `.ply` output encoding.
    pub ply_format: PlyFormat,
    /// `.ply` output coordinate type when writing meshes (PLY → PLY keeps
    /// the input's types).
    pub ply_coord: ScalarType,
    /// How missing normals are computed.
    pub weighting: NormalWeighting,
}

impl Default for ConvertOptions {
    fn default() -> Self {
        ConvertOptions {
            width: 1024,
            height: None,
            margin: 0.05,
            ply_format: PlyFormat::Ascii,
            ply_coord: ScalarType::Float32,
            weighting: NormalWeighting::Area,
        }
    }
}

/// What [`convert`] did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvertReport {
    pub input: String,
    pub output: String,
    /// `tri` or `ply <encoding>`.
    pub output_format: String,
    /// Triangles written (PLY → PLY re-encoding: the face row count).
    pub triangles: u64,
    /// Vertices written (`.tri` output: distinct PLY vertices read).
    pub vertices: u64,
    pub polygons_triangulated: u64,
    pub faces_skipped: u64,
    pub normals_computed: bool,
    pub colors_defaulted: bool,
    /// The `Coordenadas` written (`.tri` output).
    pub viewport: Option<Viewport>,
}

/// Writes `output` through a temporary file in the same directory, renamed
/// into place only on success, so a failed conversion never leaves a
/// truncated file (and converting a file onto itself is safe).
fn write_atomically<T>(
    output: &Path,
    f: impl FnOnce(&mut BufWriter<File>) -> Result<T>,
) -> Result<T> {
    let name = output.display().to_string();
    let fname = output
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = output.with_file_name(format!(".{fname}.partial-{}", std::process::id()));
    let file = File::create(&tmp).map_err(|e| io_err(&name, e))?;
    let mut w = BufWriter::with_capacity(1 << 16, file);
    let r = f(&mut w).and_then(|v| {
        w.flush().map_err(|e| io_err(&name, e))?;
        Ok(v)
    });
    drop(w);
    match r {
        Ok(v) => {
            std::fs::rename(&tmp, output).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                io_err(&name, e)
            })?;
            Ok(v)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

enum OutKind {
    Ply,
    Tri,
}

/// Converts any scene spec to `.tri` or `.ply` (chosen by `output`'s
/// extension):
///
/// - PLY → `.tri`: the source's converter. Streams in two passes (the first
///   counts triangles — `numTriangulos` precedes the data — and accumulates
///   missing normals), holding only vertices. `Coordenadas` is fitted to
///   the x/y extent ([`Viewport::fit`]).
/// - PLY → PLY: re-encoding to `opts.ply_format`, value for value (e.g.
///   binary → ASCII), see [`ply::convert_ply_stream`].
/// - `.tri` → PLY: three vertices per triangle (colours quantised to uchar).
/// - `.tri` → `.tri`, builtin → either: rewritten/validated.
pub fn convert(input: &str, output: &Path, opts: &ConvertOptions) -> Result<ConvertReport> {
    let out_name = output.display().to_string();
    let kind = match ext_lower(output).as_deref() {
        Some("ply") => OutKind::Ply,
        Some("tri") => OutKind::Tri,
        _ => {
            return Err(SceneError::general(
                out_name.as_str(),
                ErrorKind::UnknownSpec("the output must end in .ply or .tri".into()),
            ))
        }
    };
    let mut rep = ConvertReport {
        input: input.to_string(),
        output: out_name.clone(),
        output_format: match kind {
            OutKind::Tri => "tri".into(),
            OutKind::Ply => format!("ply {}", opts.ply_format.header_name()),
        },
        triangles: 0,
        vertices: 0,
        polygons_triangulated: 0,
        faces_skipped: 0,
        normals_computed: false,
        colors_defaulted: false,
        viewport: None,
    };
    let on = out_name.as_str();
    match (parse_spec(input)?, kind) {
        (SceneSpec::Builtin(b), kind) => {
            let mesh = b.mesh();
            rep.triangles = mesh.faces.len() as u64;
            rep.vertices = mesh.positions.len() as u64;
            rep.colors_defaulted = mesh.colors_defaulted;
            match kind {
                OutKind::Ply => write_atomically(output, |w| {
                    let c = [format!("morpho scene {}", b.spec())];
                    ply::write_mesh_ply(&mesh, w, opts.ply_format, opts.ply_coord, &c)
                        .map_err(|e| io_err(on, e))
                })?,
                OutKind::Tri => {
                    let vp = Viewport::fit(&mesh.bounds(), opts.width, opts.height, opts.margin);
                    rep.viewport = Some(vp);
                    write_atomically(output, |w| {
                        let mut tw = TriWriter::new(w, on, Some(&vp), rep.triangles)?;
                        for t in mesh.triangles() {
                            tw.write(&t)?;
                        }
                        tw.finish().map(|_| ())
                    })?
                }
            }
        }
        (SceneSpec::Ply(p), OutKind::Ply) => {
            let f = open(&p)?;
            let stats = write_atomically(output, |w| {
                ply::convert_ply_stream(f, input, w, on, opts.ply_format)
            })?;
            rep.vertices = stats.rows;
            let info_reader = PlyReader::new(open(&p)?, input)?;
            if let Some(e) = info_reader.header().element("vertex") {
                rep.vertices = e.count;
            }
            if let Some(e) = info_reader.header().element("face") {
                rep.triangles = e.count;
            }
        }
        (SceneSpec::Ply(p), OutKind::Tri) => {
            let mut r = PlyReader::new(open(&p)?, input)?;
            let v = r.read_vertices()?;
            let mut bounds = Aabb::EMPTY;
            v.positions.iter().for_each(|&p| bounds.include(p));
            let mut acc = v
                .normals
                .is_none()
                .then(|| NormalAccumulator::new(v.positions.len(), opts.weighting));
            let mut faces = Vec::new();
            loop {
                faces.clear();
                if r.next_faces(1 << 14, &mut faces)? == 0 {
                    break;
                }
                if let Some(acc) = acc.as_mut() {
                    faces.iter().for_each(|&f| acc.add(&v.positions, f));
                }
            }
            let stats = r.finish_in_place()?;
            r.rewind_faces()?;
            rep.normals_computed = acc.is_some();
            rep.colors_defaulted = v.colors.is_none();
            let normals = match (v.normals, acc) {
                (Some(n), _) => n,
                (None, Some(acc)) => acc.finish(),
                (None, None) => vec![FALLBACK_NORMAL; v.positions.len()],
            };
            rep.triangles = stats.triangles;
            rep.vertices = v.positions.len() as u64;
            rep.polygons_triangulated = stats.polygons;
            rep.faces_skipped = stats.skipped;
            let vp = Viewport::fit(&bounds, opts.width, opts.height, opts.margin);
            rep.viewport = Some(vp);
            let mut stream = PlyStream {
                reader: r,
                positions: v.positions,
                normals,
                colors: v.colors,
                faces: Vec::new(),
                done: true,
            };
            write_atomically(output, |w| {
                let mut tw = TriWriter::new(w, on, Some(&vp), stats.triangles)?;
                let mut batch = Vec::new();
                loop {
                    batch.clear();
                    if stream.next_batch(1 << 14, &mut batch)? == 0 {
                        break;
                    }
                    for t in &batch {
                        tw.write(t)?;
                    }
                }
                tw.finish().map(|_| ())
            })?;
        }
        (SceneSpec::Tri(p), OutKind::Tri) => {
            let mut r = TriReader::new(open(&p)?, input)?;
            let vp = match r.viewport() {
                Some(v) => v,
                None => {
                    let b = tri_bounds(&mut r)?;
                    r.rewind()?;
                    Viewport::fit(&b, opts.width, opts.height, opts.margin)
                }
            };
            rep.viewport = Some(vp);
            let n = r.declared();
            let written = write_atomically(output, |w| {
                let mut tw = TriWriter::new(w, on, Some(&vp), n)?;
                let mut batch = Vec::new();
                let mut k = 0u64;
                loop {
                    batch.clear();
                    if r.next_batch(1 << 14, &mut batch)? == 0 {
                        break;
                    }
                    for t in &batch {
                        tw.write(t)?;
                        k += 1;
                    }
                }
                tw.finish()?;
                Ok(k)
            })?;
            rep.triangles = written;
            rep.vertices = 3 * written;
        }
        (SceneSpec::Tri(p), OutKind::Ply) => {
            let mut r = TriReader::new(open(&p)?, input)?;
            let n = r.declared();
            if n.saturating_mul(3) > i32::MAX as u64 {
                return Err(SceneError::general(
                    input,
                    ErrorKind::Unsupported(format!(
                        "{n} triangles need more vertices than a PLY int index can address"
                    )),
                ));
            }
            write_atomically(output, |w| {
                tri_to_ply(&mut r, n, w, on, opts.ply_format, opts.ply_coord)
            })?;
            rep.triangles = n;
            rep.vertices = 3 * n;
        }
    }
    Ok(rep)
}

fn tri_to_ply<R: Read, W: Write>(
    r: &mut TriReader<R>,
    n: u64,
    w: W,
    out_name: &str,
    format: PlyFormat,
    coord: ScalarType,
) -> Result<()> {
    let oe = |e: io::Error| io_err(out_name, e);
    let coord = if coord.is_integer() {
        ScalarType::Float32
    } else {
        coord
    };
    let mut w = BufWriter::new(w);
    let mut header = Vec::new();
    let c = coord.name();
    write!(
        header,
        "ply\nformat {} 1.0\ncomment converted from .tri by morpho\nelement vertex {}\n\
         property {c} x\nproperty {c} y\nproperty {c} z\n\
         property {c} nx\nproperty {c} ny\nproperty {c} nz\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face {n}\nproperty list uchar int vertex_indices\nend_header\n",
        format.header_name(),
        3 * n
    )
    .map_err(oe)?;
    w.write_all(&header).map_err(oe)?;
    let mut vw = PlyValueWriter::new(w, format);
    let mut batch = Vec::new();
    loop {
        batch.clear();
        if r.next_batch(1 << 14, &mut batch)? == 0 {
            break;
        }
        for t in &batch {
            for k in 0..3 {
                for &v in t.pos[k].iter().chain(&t.normal[k]) {
                    vw.value(coord, Value::Float(v)).map_err(oe)?;
                }
                for &v in &t.color[k] {
                    vw.value(ScalarType::UInt8, Value::Int(ply::quantize_u8(v) as i64))
                        .map_err(oe)?;
                }
                vw.end_row().map_err(oe)?;
            }
        }
    }
    for i in 0..n {
        vw.value(ScalarType::UInt8, Value::Int(3)).map_err(oe)?;
        for k in 0..3 {
            vw.value(ScalarType::Int32, Value::Int((3 * i + k) as i64))
                .map_err(oe)?;
        }
        vw.end_row().map_err(oe)?;
    }
    vw.into_inner().flush().map_err(oe)
}

/// Settings for [`render_scene`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RenderSettings {
    pub projection: Projection,
    /// Image size; default: the file's viewport, else 1024×1024.
    pub size: Option<(u32, u32)>,
    /// Free border when fitting (fraction of the extent).
    pub margin: f64,
    /// Lights and material; `None` = [`Lighting::default_for`] the camera.
    pub lighting: Option<Lighting>,
    /// Overrides the lighting's shading mode.
    pub shading: Shading,
    /// Free camera, rotation and viewer-frame lights (`morpho render --look-at …`).
    pub view: ViewSettings,
    pub options: RenderOptions,
}

/// What the command line adds to a projection and the default light (docs/scene.md,
/// "Camera and light options"); the default changes nothing.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ViewSettings {
    /// A perspective eye instead of the fitted projection.
    pub look_at: Option<LookAt>,
    /// Turn the scene about its centre (degrees about x, then y, then z) before viewing.
    pub rotate_deg: Option<Vec3>,
    /// Lights in the viewer's frame instead of the default light (`Some(vec![])`: none);
    /// ignored when [`RenderSettings::lighting`] is given.
    pub lights: Option<Vec<ViewLight>>,
    /// Global ambient (default 0.1).
    pub ambient: Option<f64>,
    /// The surface constants instead of [`Material::default`] (with any lighting but a
    /// whole [`RenderSettings::lighting`]'s own).
    pub material: Option<Material>,
    /// Light back faces as front faces (normals turned to the viewer).
    pub two_sided: bool,
    /// Show a `.tri` window at a `size` of another aspect ratio without stretching it
    /// (the window widened or heightened about its centre).
    pub keep_aspect: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            projection: Projection::orthographic(View::Front),
            size: None,
            margin: 0.05,
            lighting: None,
            shading: Shading::Gouraud,
            view: ViewSettings::default(),
            options: RenderOptions::default(),
        }
    }
}

/// A finished render.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    pub framebuffer: Framebuffer,
    pub stats: RenderStats,
    pub camera: Camera,
}

/// A scene opened with its camera and lighting: the front end every renderer starts from
/// (the reference here, the kernel in `kernels::render`, `morpho bench`).
pub struct PreparedScene {
    pub stream: SceneStream,
    pub camera: Camera,
    pub lighting: Lighting,
}

impl RenderSettings {
    /// Opens `spec`, fits its camera ([`Camera::for_scene`]) and chooses its lighting
    /// (`lighting`, else [`Lighting::default_for`] the camera, with `shading`'s mode).
    pub fn open(&self, spec: &str) -> Result<PreparedScene> {
        let stream = open_scene(spec)?;
        let camera = self.camera(&stream)?;
        let v = &self.view;
        let mut lighting = match (&self.lighting, &v.lights) {
            (Some(l), _) => l.clone(),
            (None, Some(lights)) => {
                Lighting::from_view(&camera, lights, v.ambient.unwrap_or(DEFAULT_AMBIENT))
            }
            (None, None) => Lighting::default_for(&camera),
        };
        if let Some(a) = v.ambient {
            lighting.global_ambient = [a; 3];
        }
        if let (Some(m), None) = (v.material, &self.lighting) {
            lighting.material = m;
        }
        lighting.two_sided |= v.two_sided;
        lighting.shading = self.shading;
        Ok(PreparedScene {
            stream,
            camera,
            lighting,
        })
    }

    /// The camera: the look-at eye, else the projection fitted (turned by `rotate_deg`),
    /// else [`Camera::for_scene`].
    fn camera(&self, stream: &SceneStream) -> Result<Camera> {
        let v = &self.view;
        let size = || {
            self.size
                .or(stream.viewport.map(|v| (v.width, v.height)))
                .unwrap_or((1024, 1024))
        };
        if let Some(la) = &v.look_at {
            let (w, h) = size();
            return Camera::for_look_at(la, &stream.bounds, w, h, v.rotate_deg);
        }
        if let Some(deg) = v.rotate_deg {
            let (w, h) = size();
            return Camera::fit_rotated(&self.projection, &stream.bounds, w, h, self.margin, deg);
        }
        let viewport = match (stream.viewport, self.size) {
            (Some(vp), Some(size)) if v.keep_aspect => Some(vp.with_aspect(size)),
            (vp, _) => vp,
        };
        Camera::for_scene(
            &self.projection,
            &stream.bounds,
            viewport.as_ref(),
            self.size,
            self.margin,
        )
    }
}

/// The default light's global ambient ([`Lighting::default_for`]).
pub const DEFAULT_AMBIENT: f64 = 0.1;

/// Opens, fits a camera, lights and renders a scene with the reference renderer,
/// streaming it in `options.batch` batches.
pub fn render_scene(spec: &str, settings: &RenderSettings) -> Result<RenderOutput> {
    let PreparedScene {
        mut stream,
        camera,
        lighting,
    } = settings.open(spec)?;
    let (framebuffer, stats) = render::render(&mut stream, &camera, &lighting, settings.options)?;
    Ok(RenderOutput {
        framebuffer,
        stats,
        camera,
    })
}
