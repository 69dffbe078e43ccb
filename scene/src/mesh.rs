//! Shared scene types: triangles, indexed meshes, bounds, the `.tri`
//! viewport, vertex-normal computation and the streaming
//! [`TriangleSource`] trait the renderer consumes.

use crate::error::{ErrorKind, Result, SceneError};
use crate::math::{self, Vec3, FALLBACK_NORMAL};
use serde::Serialize;

/// Reflectance used for vertices whose file carries no colour (the source's
/// converter used grey): 0.8 on every channel.
pub const DEFAULT_COLOR: Vec3 = [0.8, 0.8, 0.8];

/// One triangle with everything the lighting model needs per vertex:
/// position, normal (need not be unit length; the renderer normalises) and
/// RGB reflectance in 0..1 (ambient = diffuse = specular reflectance, as in
/// the source's format).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Triangle {
    pub pos: [Vec3; 3],
    pub normal: [Vec3; 3],
    pub color: [Vec3; 3],
}

impl Triangle {
    /// Unnormalised geometric normal `(p1-p0)×(p2-p0)`; its length is twice
    /// the area, and it points towards the side from which the vertices run
    /// counter-clockwise.
    pub fn face_normal_raw(&self) -> Vec3 {
        math::cross(
            math::sub(self.pos[1], self.pos[0]),
            math::sub(self.pos[2], self.pos[0]),
        )
    }

    /// Whether every coordinate, normal and colour component is finite.
    pub fn is_finite(&self) -> bool {
        (0..3).all(|i| {
            math::is_finite(self.pos[i])
                && math::is_finite(self.normal[i])
                && math::is_finite(self.color[i])
        })
    }
}

/// Axis-aligned bounding box. An empty box has `min > max`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (identity for [`Aabb::include`]).
    pub const EMPTY: Aabb = Aabb {
        min: [f64::INFINITY; 3],
        max: [f64::NEG_INFINITY; 3],
    };

    /// Grows the box to contain `p` (non-finite points are ignored).
    pub fn include(&mut self, p: Vec3) {
        if !math::is_finite(p) {
            return;
        }
        for (i, &c) in p.iter().enumerate() {
            self.min[i] = self.min[i].min(c);
            self.max[i] = self.max[i].max(c);
        }
    }

    pub fn is_empty(&self) -> bool {
        (0..3).any(|i| self.min[i] > self.max[i])
    }

    pub fn center(&self) -> Vec3 {
        math::scale(math::add(self.min, self.max), 0.5)
    }

    /// Half the diagonal: the radius of a sphere around [`center`](Self::center)
    /// that contains the box.
    pub fn radius(&self) -> f64 {
        0.5 * math::length(math::sub(self.max, self.min))
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            [a[0], a[1], a[2]],
            [b[0], a[1], a[2]],
            [a[0], b[1], a[2]],
            [b[0], b[1], a[2]],
            [a[0], a[1], b[2]],
            [b[0], a[1], b[2]],
            [a[0], b[1], b[2]],
            [b[0], b[1], b[2]],
        ]
    }

    /// The box, or the unit cube around the origin if it is empty, so that a
    /// camera can always be fitted.
    pub fn or_unit(&self) -> Aabb {
        if self.is_empty() {
            Aabb {
                min: [-1.0; 3],
                max: [1.0; 3],
            }
        } else {
            *self
        }
    }
}

/// The `.tri` header's `Coordenadas xmin xmax ymin ymax width height`: the
/// world-space window (in the front view's x/y) shown in a `width`×`height`
/// pixel image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Viewport {
    pub xmin: f64,
    pub xmax: f64,
    pub ymin: f64,
    pub ymax: f64,
    pub width: u32,
    pub height: u32,
}

/// Largest image side accepted anywhere (viewports, cameras, renders).
pub const MAX_IMAGE_SIDE: u32 = 32768;
/// Largest pixel count accepted for a render (8192×8192).
pub const MAX_IMAGE_PIXELS: u64 = 1 << 26;

impl Viewport {
    /// Checks the window is finite and non-empty and the size is 1..=32768.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let vals = [self.xmin, self.xmax, self.ymin, self.ymax];
        if !vals.iter().all(|v| v.is_finite()) {
            return Err("viewport bounds must be finite".into());
        }
        if self.xmax <= self.xmin || self.ymax <= self.ymin {
            return Err(format!(
                "viewport must have xmin < xmax and ymin < ymax (got x {}..{}, y {}..{})",
                self.xmin, self.xmax, self.ymin, self.ymax
            ));
        }
        check_image_size(self.width, self.height)
    }

    /// The window widened (or heightened) about its centre to the aspect ratio of `size`,
    /// at that size: shown at `size`, it keeps square pixels (`--fit`).
    pub fn with_aspect(&self, (width, height): (u32, u32)) -> Viewport {
        let (cx, cy) = (0.5 * (self.xmin + self.xmax), 0.5 * (self.ymin + self.ymax));
        let (mut w, mut h) = (self.xmax - self.xmin, self.ymax - self.ymin);
        let want = width as f64 / height as f64;
        if w / h < want {
            w = h * want;
        } else {
            h = w / want;
        }
        Viewport {
            xmin: cx - 0.5 * w,
            xmax: cx + 0.5 * w,
            ymin: cy - 0.5 * h,
            ymax: cy + 0.5 * h,
            width,
            height,
        }
    }

    /// A viewport centred on the x/y extent of `bounds` with a relative
    /// `margin` on each side, widened along one axis so that its aspect
    /// ratio matches `width`×`height` (pixels stay square). If `height` is
    /// `None` it is derived from the extent's aspect ratio.
    pub fn fit(bounds: &Aabb, width: u32, height: Option<u32>, margin: f64) -> Viewport {
        let b = bounds.or_unit();
        let margin = if margin.is_finite() && margin >= 0.0 {
            margin
        } else {
            0.0
        };
        let mut w = (b.max[0] - b.min[0]).max(0.0);
        let mut h = (b.max[1] - b.min[1]).max(0.0);
        if w == 0.0 && h == 0.0 {
            w = 1.0;
            h = 1.0;
        } else if w == 0.0 {
            w = h;
        } else if h == 0.0 {
            h = w;
        }
        let w = w * (1.0 + 2.0 * margin);
        let h = h * (1.0 + 2.0 * margin);
        let width = width.clamp(1, MAX_IMAGE_SIDE);
        let height = match height {
            Some(hp) => hp.clamp(1, MAX_IMAGE_SIDE),
            None => ((width as f64) * h / w)
                .round()
                .clamp(1.0, MAX_IMAGE_SIDE as f64) as u32,
        };
        // Widen one side so world units per pixel are equal on both axes.
        let upp = (w / width as f64).max(h / height as f64);
        let (cx, cy) = (0.5 * (b.min[0] + b.max[0]), 0.5 * (b.min[1] + b.max[1]));
        let (hw, hh) = (0.5 * upp * width as f64, 0.5 * upp * height as f64);
        Viewport {
            xmin: cx - hw,
            xmax: cx + hw,
            ymin: cy - hh,
            ymax: cy + hh,
            width,
            height,
        }
    }
}

/// Checks an image size against [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`].
pub fn check_image_size(width: u32, height: u32) -> std::result::Result<(), String> {
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(format!(
            "image size {width}x{height} out of range (each side 1..={MAX_IMAGE_SIDE})"
        ));
    }
    if width as u64 * height as u64 > MAX_IMAGE_PIXELS {
        return Err(format!(
            "image size {width}x{height} exceeds {MAX_IMAGE_PIXELS} pixels"
        ));
    }
    Ok(())
}

/// How face normals are combined into vertex normals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum NormalWeighting {
    /// Sum of unnormalised face normals: each face weighs by its area.
    /// Small sliver triangles then barely disturb the result.
    #[default]
    Area,
    /// Plain average of unit face normals, as the source's converter did.
    Uniform,
}

/// Accumulates face normals into vertex normals while faces stream past, so
/// missing normals can be computed without holding the faces.
///
/// Zero-area faces contribute nothing; a vertex whose accumulated normal is
/// zero (no faces, only degenerate faces, or faces cancelling out) gets
/// [`FALLBACK_NORMAL`] (+z). No NaN can come out.
#[derive(Debug, Clone)]
pub struct NormalAccumulator {
    acc: Vec<Vec3>,
    weighting: NormalWeighting,
}

impl NormalAccumulator {
    pub fn new(vertex_count: usize, weighting: NormalWeighting) -> Self {
        NormalAccumulator {
            acc: vec![[0.0; 3]; vertex_count],
            weighting,
        }
    }

    /// Adds one face. Indices must be in range (readers validate them);
    /// out-of-range faces are ignored rather than panicking.
    pub fn add(&mut self, positions: &[Vec3], f: [u32; 3]) {
        let (Some(&a), Some(&b), Some(&c)) = (
            positions.get(f[0] as usize),
            positions.get(f[1] as usize),
            positions.get(f[2] as usize),
        ) else {
            return;
        };
        let mut n = math::cross(math::sub(b, a), math::sub(c, a));
        if self.weighting == NormalWeighting::Uniform {
            match math::try_normalize(n) {
                Some(u) => n = u,
                None => return,
            }
        }
        if !math::is_finite(n) {
            return;
        }
        for &i in &f {
            if let Some(s) = self.acc.get_mut(i as usize) {
                *s = math::add(*s, n);
            }
        }
    }

    /// Normalised vertex normals.
    pub fn finish(self) -> Vec<Vec3> {
        self.acc
            .into_iter()
            .map(math::normalize_or_fallback)
            .collect()
    }
}

/// Computes vertex normals for an indexed mesh (see [`NormalAccumulator`]).
pub fn compute_vertex_normals(
    positions: &[Vec3],
    faces: &[[u32; 3]],
    weighting: NormalWeighting,
) -> Vec<Vec3> {
    let mut acc = NormalAccumulator::new(positions.len(), weighting);
    for &f in faces {
        acc.add(positions, f);
    }
    acc.finish()
}

/// An indexed triangle mesh held in memory. `normals` and `colors` always
/// have one entry per position (loaders fill them in).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub colors: Vec<Vec3>,
    pub faces: Vec<[u32; 3]>,
    /// The `.tri` file's `Coordenadas`, when the scene came with one.
    pub viewport: Option<Viewport>,
    /// True when the normals were computed rather than read.
    pub normals_computed: bool,
    /// True when the colours are [`DEFAULT_COLOR`] rather than read.
    pub colors_defaulted: bool,
}

impl Mesh {
    /// A mesh from positions and faces: normals computed (area weighted),
    /// colours set to `color`.
    pub fn from_faces(positions: Vec<Vec3>, faces: Vec<[u32; 3]>, color: Vec3) -> Mesh {
        let normals = compute_vertex_normals(&positions, &faces, NormalWeighting::Area);
        let colors = vec![color; positions.len()];
        Mesh {
            positions,
            normals,
            colors,
            faces,
            viewport: None,
            normals_computed: true,
            colors_defaulted: false,
        }
    }

    /// A mesh holding a triangle soup (three vertices per triangle), as
    /// `.tri` files are.
    pub fn from_triangles(tris: &[Triangle]) -> Mesh {
        let mut m = Mesh {
            positions: Vec::with_capacity(tris.len() * 3),
            normals: Vec::with_capacity(tris.len() * 3),
            colors: Vec::with_capacity(tris.len() * 3),
            faces: Vec::with_capacity(tris.len()),
            viewport: None,
            normals_computed: false,
            colors_defaulted: false,
        };
        for t in tris {
            m.push_triangle(t);
        }
        m
    }

    /// Appends a triangle as three new vertices.
    pub fn push_triangle(&mut self, t: &Triangle) {
        let base = self.positions.len() as u32;
        for i in 0..3 {
            self.positions.push(t.pos[i]);
            self.normals.push(t.normal[i]);
            self.colors.push(t.color[i]);
        }
        self.faces.push([base, base + 1, base + 2]);
    }

    pub fn bounds(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for &p in &self.positions {
            b.include(p);
        }
        b
    }

    /// The `i`-th face as a [`Triangle`], or `None` if `i` or one of its
    /// indices is out of range.
    pub fn triangle(&self, i: usize) -> Option<Triangle> {
        let f = self.faces.get(i)?;
        let mut t = Triangle {
            pos: [[0.0; 3]; 3],
            normal: [FALLBACK_NORMAL; 3],
            color: [DEFAULT_COLOR; 3],
        };
        for (k, &v) in f.iter().enumerate() {
            let v = v as usize;
            t.pos[k] = *self.positions.get(v)?;
            t.normal[k] = self.normals.get(v).copied().unwrap_or(FALLBACK_NORMAL);
            t.color[k] = self.colors.get(v).copied().unwrap_or(DEFAULT_COLOR);
        }
        Some(t)
    }

    /// Iterates over the faces as triangles (faces with bad indices skipped).
    pub fn triangles(&self) -> impl Iterator<Item = Triangle> + '_ {
        (0..self.faces.len()).filter_map(move |i| self.triangle(i))
    }

    /// Checks indices are in range, arrays have matching lengths and all
    /// values are finite; for meshes built by hand.
    pub fn validate(&self, name: &str) -> Result<()> {
        let n = self.positions.len();
        if self.normals.len() != n || self.colors.len() != n {
            return Err(SceneError::general(
                name,
                ErrorKind::CountMismatch(format!(
                    "{} positions, {} normals, {} colours",
                    n,
                    self.normals.len(),
                    self.colors.len()
                )),
            ));
        }
        for (i, p) in self.positions.iter().enumerate() {
            for (k, &c) in p.iter().enumerate() {
                if !c.is_finite() {
                    return Err(SceneError::general(
                        name,
                        ErrorKind::NonFinite {
                            what: ["x", "y", "z"][k].into(),
                            value: c,
                        },
                    )
                    .with_row("vertex", i as u64, None));
                }
            }
        }
        for (i, f) in self.faces.iter().enumerate() {
            for &v in f {
                if v as usize >= n {
                    return Err(SceneError::general(
                        name,
                        ErrorKind::IndexOutOfRange {
                            index: v as i64,
                            count: n as u64,
                        },
                    )
                    .with_row("face", i as u64, None));
                }
            }
        }
        Ok(())
    }

    /// Number of faces whose area is zero.
    pub fn degenerate_faces(&self) -> u64 {
        self.triangles()
            .filter(|t| math::length(t.face_normal_raw()) == 0.0)
            .count() as u64
    }
}

/// A stream of triangles delivered in batches, so that a renderer or
/// converter never holds more than one batch of a large scene.
pub trait TriangleSource {
    /// Appends up to `max` triangles to `out` (which the caller cleared) and
    /// returns how many were appended; 0 means the stream is finished. The
    /// end of the stream also validates the rest of the input (extra data,
    /// count mismatches), so an error can come with the final call.
    fn next_batch(&mut self, max: usize, out: &mut Vec<Triangle>) -> Result<usize>;
}

/// Streams the faces of a [`Mesh`] it owns.
#[derive(Debug, Clone)]
pub struct MeshSource {
    mesh: Mesh,
    next: usize,
}

impl MeshSource {
    pub fn new(mesh: Mesh) -> Self {
        MeshSource { mesh, next: 0 }
    }
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
}

impl TriangleSource for MeshSource {
    fn next_batch(&mut self, max: usize, out: &mut Vec<Triangle>) -> Result<usize> {
        let mut n = 0;
        while n < max && self.next < self.mesh.faces.len() {
            if let Some(t) = self.mesh.triangle(self.next) {
                out.push(t);
                n += 1;
            }
            self.next += 1;
        }
        Ok(n)
    }
}

/// Streams a borrowed slice of triangles.
#[derive(Debug, Clone)]
pub struct SliceSource<'a> {
    tris: &'a [Triangle],
    next: usize,
}

impl<'a> SliceSource<'a> {
    pub fn new(tris: &'a [Triangle]) -> Self {
        SliceSource { tris, next: 0 }
    }
}

impl TriangleSource for SliceSource<'_> {
    fn next_batch(&mut self, max: usize, out: &mut Vec<Triangle>) -> Result<usize> {
        let end = self.tris.len().min(self.next.saturating_add(max));
        let slice = self.tris.get(self.next..end).unwrap_or(&[]);
        out.extend_from_slice(slice);
        self.next = end;
        Ok(slice.len())
    }
}
