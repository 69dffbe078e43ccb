//! The f64 reference renderer (docs/scene.md, "Rasterisation"): per triangle, near-plane
//! clip (perspective only), project, light, snap, cull, scan with the exact rule of
//! [`crate::raster`], then per pixel interpolate depth linearly in screen space (the
//! kernel's scheme), depth-test (`depth > stored`, so ties keep the first triangle) and
//! shade only visible fragments. Colours are stored as `floor(c·255 + 0.5)`.

use crate::camera::Camera;
use crate::error::{ErrorKind, Result, SceneError};
use crate::lighting::{clamp_color, Lighting, Shading};
use crate::math::{self, Vec3};
use crate::mesh::{check_image_size, Triangle, TriangleSource};
use crate::ply::quantize_u8;
use crate::raster::{self, FixedTriangle, DEFAULT_SUBPIXEL_BITS, MAX_SUBPIXEL_BITS};
use serde::Serialize;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// Renderer settings that are not camera or lighting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RenderOptions {
    /// Triangles pulled from the source per batch (memory bound).
    pub batch: usize,
    /// Clear colour.
    pub background: [u8; 3],
    /// Skip triangles that wind clockwise as seen by the viewer.
    pub cull_backfaces: bool,
    /// Sub-pixel bits S of the snapping grid (1..=16).
    pub subpixel_bits: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            batch: 4096,
            background: [0, 0, 0],
            cull_backfaces: false,
            subpixel_bits: DEFAULT_SUBPIXEL_BITS,
        }
    }
}

/// Colour and depth buffers. Row 0 is the top of the image.
#[derive(Debug, Clone, PartialEq)]
pub struct Framebuffer {
    pub width: u32,
    pub height: u32,
    /// RGB8, row-major, 3 bytes per pixel.
    pub color: Vec<u8>,
    /// Depth per pixel in [0, 1], larger = closer, 0 = cleared.
    pub depth: Vec<f64>,
}

impl Framebuffer {
    /// A cleared buffer (size checked against the crate limits).
    pub fn new(width: u32, height: u32, background: [u8; 3]) -> Result<Framebuffer> {
        check_image_size(width, height)
            .map_err(|m| SceneError::general("framebuffer", ErrorKind::InvalidParameter(m)))?;
        let n = width as usize * height as usize;
        let mut color = Vec::with_capacity(n * 3);
        for _ in 0..n {
            color.extend_from_slice(&background);
        }
        Ok(Framebuffer {
            width,
            height,
            color,
            depth: vec![0.0; n],
        })
    }

    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.color[i], self.color[i + 1], self.color[i + 2]])
    }

    pub fn depth_at(&self, x: u32, y: u32) -> Option<f64> {
        if x >= self.width || y >= self.height {
            return None;
        }
        Some(self.depth[y as usize * self.width as usize + x as usize])
    }

    /// Encodes the colour buffer as an 8-bit RGB PNG.
    pub fn encode_png<W: Write>(&self, w: W) -> Result<()> {
        let err = |e: png::EncodingError| SceneError::general("png", ErrorKind::Png(e.to_string()));
        let mut enc = png::Encoder::new(w, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(err)?;
        wr.write_image_data(&self.color).map_err(err)?;
        wr.finish().map_err(err)
    }

    /// Encodes the depth buffer as a 16-bit grey PNG: depth d ∈ [0, 1] (larger = closer)
    /// as round(d·65535), so the cleared background is black and nearer is brighter.
    pub fn encode_depth_png<W: Write>(&self, w: W) -> Result<()> {
        let err = |e: png::EncodingError| SceneError::general("png", ErrorKind::Png(e.to_string()));
        let mut enc = png::Encoder::new(w, self.width, self.height);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mut wr = enc.write_header().map_err(err)?;
        let bytes: Vec<u8> = self
            .depth
            .iter()
            .flat_map(|d| ((d.clamp(0.0, 1.0) * 65535.0).round() as u16).to_be_bytes())
            .collect();
        wr.write_image_data(&bytes).map_err(err)?;
        wr.finish().map_err(err)
    }

    /// Writes the colour buffer to a PNG file.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        let name = path.display().to_string();
        let f = std::fs::File::create(path)
            .map_err(|e| SceneError::general(name.as_str(), ErrorKind::Io(e)))?;
        let mut w = std::io::BufWriter::new(f);
        self.encode_png(&mut w).map_err(|mut e| {
            e.file = name.as_str().into();
            e
        })?;
        w.flush()
            .map_err(|e| SceneError::general(name.as_str(), ErrorKind::Io(e)))
    }
}

/// Counters and timings of a render; `fragments / render_seconds` is the
/// fill rate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RenderStats {
    /// Triangles received.
    pub triangles_in: u64,
    /// Triangles (or near-clipped pieces) whose pixels were scanned.
    pub triangles_rasterized: u64,
    /// Non-finite or absurdly large coordinates.
    pub triangles_rejected: u64,
    /// Entirely behind the near plane.
    pub triangles_behind: u64,
    /// Cut by the near plane (pieces kept).
    pub triangles_near_clipped: u64,
    /// Back faces skipped (only with `cull_backfaces`).
    pub triangles_culled: u64,
    /// Zero area after snapping.
    pub triangles_degenerate: u64,
    /// Bounding box outside the image.
    pub triangles_offscreen: u64,
    /// Covered pixels inside the image (= depth tests).
    pub fragments: u64,
    /// Fragments that passed the depth test and were stored.
    pub pixels_written: u64,
    pub batches: u64,
    /// Time spent reading/parsing the source.
    pub read_seconds: f64,
    /// Time spent transforming, lighting and rasterising.
    pub render_seconds: f64,
}

impl RenderStats {
    /// Fragments (depth-tested pixels) per second of render time, in millions.
    pub fn mpixels_per_second(&self) -> f64 {
        rate(self.fragments, self.render_seconds)
    }
    /// Stored pixels per second of render time, in millions.
    pub fn written_mpixels_per_second(&self) -> f64 {
        rate(self.pixels_written, self.render_seconds)
    }
    /// Input triangles per second of render time, in millions.
    pub fn mtriangles_per_second(&self) -> f64 {
        rate(self.triangles_in, self.render_seconds)
    }
}

fn rate(n: u64, s: f64) -> f64 {
    if s > 0.0 {
        n as f64 / s / 1e6
    } else {
        0.0
    }
}

/// A vertex in screen space with everything the shading modes need.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScreenVertex {
    /// Pixel coordinates before snapping (y down).
    pub x: f64,
    pub y: f64,
    /// Normalised depth, larger = closer.
    pub depth: f64,
    /// Gouraud: lit colour clamped to [0, 1]; otherwise the reflectance.
    pub color: Vec3,
    pub world: Vec3,
    pub normal: Vec3,
    pub reflectance: Vec3,
}

/// A projected, lit, snapped triangle ready for scanning — what a hardware
/// kernel would be sent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScreenTriangle {
    pub v: [ScreenVertex; 3],
    pub fixed: FixedTriangle,
    /// Flat shading's single colour (clamped).
    pub flat: Option<Vec3>,
}

#[derive(Clone, Copy)]
struct ClipVertex {
    pos: Vec3,
    normal: Vec3,
    color: Vec3,
}

impl ClipVertex {
    fn lerp(a: &ClipVertex, b: &ClipVertex, t: f64) -> ClipVertex {
        ClipVertex {
            pos: math::lerp(a.pos, b.pos, t),
            normal: math::lerp(a.normal, b.normal, t),
            color: math::lerp(a.color, b.color, t),
        }
    }
}

/// Number of interpolated attributes: depth, colour 3, world 3, normal 3,
/// reflectance 3.
const NATTR: usize = 13;

/// Attribute planes a(x, y) = base + ddx·(x − x0) + ddy·(y − y0).
struct Plane {
    base: [f64; NATTR],
    ddx: [f64; NATTR],
    ddy: [f64; NATTR],
    x0: f64,
    y0: f64,
}

/// Scans `fixed`, interpolating the first `N` attributes (depth first) and
/// calling `shade` only for fragments that pass the depth test.
#[inline(always)]
fn fill<const N: usize>(
    fb: &mut Framebuffer,
    stats: &mut RenderStats,
    fixed: &FixedTriangle,
    plane: &Plane,
    mut shade: impl FnMut(&[f64; N]) -> Vec3,
) {
    let w = fb.width as usize;
    let (mut fragments, mut written) = (0u64, 0u64);
    let Framebuffer { depth, color, .. } = fb;
    raster::scan(fixed, fb.width, fb.height, |j, i0, i1| {
        let (fx, fy) = (i0 as f64 + 0.5 - plane.x0, j as f64 + 0.5 - plane.y0);
        let mut a = [0.0; N];
        let mut ddx = [0.0; N];
        for k in 0..N {
            a[k] = plane.base[k] + plane.ddx[k] * fx + plane.ddy[k] * fy;
            ddx[k] = plane.ddx[k];
        }
        let (s, e) = (j as usize * w + i0 as usize, j as usize * w + i1 as usize);
        let (Some(zrow), Some(crow)) = (depth.get_mut(s..e), color.get_mut(3 * s..3 * e)) else {
            return;
        };
        fragments += (e - s) as u64;
        for (z, px) in zrow.iter_mut().zip(crow.chunks_exact_mut(3)) {
            let d = a[0];
            if d > *z && d <= 1.0 {
                let c = clamp_color(shade(&a));
                *z = d;
                px[0] = quantize_u8(c[0]);
                px[1] = quantize_u8(c[1]);
                px[2] = quantize_u8(c[2]);
                written += 1;
            }
            for k in 0..N {
                a[k] += ddx[k];
            }
        }
    });
    stats.fragments += fragments;
    stats.pixels_written += written;
}

/// Triangles the front end ([`Renderer::prepare_source`]) reads per batch.
pub const FRONT_BATCH: usize = 4096;

/// Streams triangles into a [`Framebuffer`].
///
/// - **Interpolation** of depth and the shading attributes is linear in
///   screen space (no perspective correction — the kernel's scheme), from the
///   snapped vertex positions, evaluated at pixel centres: the value at the
///   span start from the plane equation, then `+ ∂/∂x` per pixel. Depth is
///   exact under perspective because it is affine in 1/ze.
/// - **Z-buffer**: f64 per pixel, cleared to 0 (the farthest value); a
///   fragment is stored iff `depth > stored` (strictly: on ties the first
///   triangle drawn wins) and `depth ≤ 1` (nearer than the near limit is
///   discarded). Depth ≤ 0 can therefore never be stored.
/// - **Colour**: f64, clamped to [0, 1], stored as 8 bits by
///   `floor(c·255 + 0.5)`.
/// - **Clipping**: perspective geometry is clipped to ze ≥ near in 3D
///   (Sutherland–Hodgman, one triangle becomes up to two, attributes
///   interpolated linearly in world space); everything else is clipped per
///   pixel at the image border (see [`crate::raster`]) and by the depth window.
pub struct Renderer<'a> {
    camera: &'a Camera,
    lighting: &'a Lighting,
    opts: RenderOptions,
    fb: Framebuffer,
    stats: RenderStats,
    scratch: Vec<ScreenTriangle>,
}

impl<'a> Renderer<'a> {
    /// Validates the settings and allocates the buffers.
    pub fn new(camera: &'a Camera, lighting: &'a Lighting, opts: RenderOptions) -> Result<Self> {
        let bad = |m: String| SceneError::general("render", ErrorKind::InvalidParameter(m));
        lighting.validate().map_err(bad)?;
        if opts.batch == 0 {
            return Err(bad("batch size must be at least 1".into()));
        }
        if !(1..=MAX_SUBPIXEL_BITS).contains(&opts.subpixel_bits) {
            return Err(bad(format!(
                "subpixel bits {} not in 1..={MAX_SUBPIXEL_BITS}",
                opts.subpixel_bits
            )));
        }
        let fb = Framebuffer::new(camera.width(), camera.height(), opts.background)?;
        Ok(Renderer {
            camera,
            lighting,
            opts,
            fb,
            stats: RenderStats::default(),
            scratch: Vec::with_capacity(2),
        })
    }

    pub fn framebuffer(&self) -> &Framebuffer {
        &self.fb
    }
    pub fn stats(&self) -> &RenderStats {
        &self.stats
    }
    pub fn finish(self) -> (Framebuffer, RenderStats) {
        (self.fb, self.stats)
    }

    /// Transforms one world triangle into 0–2 screen triangles (appended to
    /// `out`), counting rejections in `stats`. Does not touch the buffers.
    pub fn prepare(&self, t: &Triangle, out: &mut Vec<ScreenTriangle>, stats: &mut RenderStats) {
        if !t.is_finite() {
            stats.triangles_rejected += 1;
            return;
        }
        let flat = (self.lighting.shading == Shading::Flat).then(|| self.flat_color(t));
        let verts: [ClipVertex; 3] = std::array::from_fn(|k| ClipVertex {
            pos: t.pos[k],
            normal: t.normal[k],
            color: t.color[k],
        });
        let Some((poly, n)) = self.clip_near(&verts, stats) else {
            return;
        };
        let Some(sv) = self.project(&poly[..n], stats) else {
            return;
        };
        for k in 1..n.saturating_sub(1) {
            if let Some(st) = self.snap([sv[0], sv[k], sv[k + 1]], flat, stats) {
                out.push(st);
            }
        }
    }

    /// Perspective only: the triangle clipped to the near plane, a polygon of 3 or 4
    /// vertices; `None` when it lies wholly behind.
    fn clip_near(
        &self,
        verts: &[ClipVertex; 3],
        stats: &mut RenderStats,
    ) -> Option<([ClipVertex; 4], usize)> {
        let cam = self.camera;
        let mut poly: [ClipVertex; 4] = [verts[0]; 4];
        let mut n = 3;
        poly[..3].copy_from_slice(verts);
        if let Some(near) = cam.near_plane() {
            let d: [f64; 3] = std::array::from_fn(|k| cam.view_depth(verts[k].pos) - near);
            let inside = d.iter().filter(|&&v| v >= 0.0).count();
            if inside == 0 {
                stats.triangles_behind += 1;
                return None;
            }
            if inside < 3 {
                stats.triangles_near_clipped += 1;
                n = 0;
                for k in 0..3 {
                    let (a, b) = (k, (k + 1) % 3);
                    if d[a] >= 0.0 {
                        poly[n] = verts[a];
                        n += 1;
                    }
                    if (d[a] >= 0.0) != (d[b] >= 0.0) {
                        let s = d[a] / (d[a] - d[b]);
                        poly[n] = ClipVertex::lerp(&verts[a], &verts[b], s);
                        n += 1;
                    }
                }
            }
        }
        Some((poly, n))
    }

    /// The polygon's vertices projected and (Gouraud) lit; `None` if one does not project.
    fn project(&self, poly: &[ClipVertex], stats: &mut RenderStats) -> Option<[ScreenVertex; 4]> {
        let cam = self.camera;
        let mut sv = [ScreenVertex {
            x: 0.0,
            y: 0.0,
            depth: 0.0,
            color: [0.0; 3],
            world: [0.0; 3],
            normal: [0.0; 3],
            reflectance: [0.0; 3],
        }; 4];
        for (k, c) in poly.iter().enumerate() {
            let Some(p) = cam.project(c.pos) else {
                stats.triangles_rejected += 1;
                return None;
            };
            let color = if self.lighting.shading == Shading::Gouraud {
                clamp_color(
                    self.lighting
                        .shade(c.pos, c.normal, c.color, cam.to_viewer(c.pos)),
                )
            } else {
                c.color
            };
            sv[k] = ScreenVertex {
                x: p[0],
                y: p[1],
                depth: p[2],
                color,
                world: c.pos,
                normal: c.normal,
                reflectance: c.color,
            };
        }
        Some(sv)
    }

    /// One triangle of the polygon snapped to the grid; `None` (counted) when it is
    /// rejected, degenerate, culled or off screen.
    fn snap(
        &self,
        v: [ScreenVertex; 3],
        flat: Option<Vec3>,
        stats: &mut RenderStats,
    ) -> Option<ScreenTriangle> {
        let cam = self.camera;
        let Some(fixed) = FixedTriangle::snap(
            [[v[0].x, v[0].y], [v[1].x, v[1].y], [v[2].x, v[2].y]],
            self.opts.subpixel_bits,
        ) else {
            stats.triangles_rejected += 1;
            return None;
        };
        let area = fixed.area2();
        if area == 0 {
            stats.triangles_degenerate += 1;
            return None;
        }
        if self.opts.cull_backfaces && area > 0 {
            stats.triangles_culled += 1;
            return None;
        }
        let [x0, y0, x1, y1] = fixed.pixel_bounds();
        if x1 < 0 || y1 < 0 || x0 >= cam.width() as i64 || y0 >= cam.height() as i64 {
            stats.triangles_offscreen += 1;
            return None;
        }
        Some(ScreenTriangle { v, fixed, flat })
    }

    /// The front end over a whole source: reads it in batches of [`FRONT_BATCH`] and hands
    /// `each` every world triangle with the 0–2 screen triangles it became
    /// ([`Renderer::prepare`]), counting `triangles_in`, the rejections and
    /// `triangles_rasterized` (the screen triangles) in `stats`.
    pub fn prepare_source<E: From<SceneError>>(
        &self,
        source: &mut dyn TriangleSource,
        stats: &mut RenderStats,
        mut each: impl FnMut(&Triangle, &[ScreenTriangle]) -> std::result::Result<(), E>,
    ) -> std::result::Result<(), E> {
        let (mut tris, mut screen) = (Vec::new(), Vec::with_capacity(2));
        loop {
            tris.clear();
            if source.next_batch(FRONT_BATCH, &mut tris)? == 0 {
                return Ok(());
            }
            for t in &tris {
                stats.triangles_in += 1;
                screen.clear();
                self.prepare(t, &mut screen, stats);
                stats.triangles_rasterized += screen.len() as u64;
                each(t, &screen)?;
            }
        }
    }

    /// Flat shading: centroid, face normal turned towards the vertex
    /// normals' side (fallback: their mean, then +z), mean reflectance.
    fn flat_color(&self, t: &Triangle) -> Vec3 {
        let c = math::scale(
            math::add(t.pos[0], math::add(t.pos[1], t.pos[2])),
            1.0 / 3.0,
        );
        let nsum = math::add(
            math::normalize_or_fallback(t.normal[0]),
            math::add(
                math::normalize_or_fallback(t.normal[1]),
                math::normalize_or_fallback(t.normal[2]),
            ),
        );
        let n = match math::try_normalize(t.face_normal_raw()) {
            Some(f) if math::dot(f, nsum) < 0.0 => math::scale(f, -1.0),
            Some(f) => f,
            None => math::normalize_or_fallback(nsum),
        };
        let r = math::scale(
            math::add(t.color[0], math::add(t.color[1], t.color[2])),
            1.0 / 3.0,
        );
        clamp_color(self.lighting.shade(c, n, r, self.camera.to_viewer(c)))
    }

    /// Draws one world-space triangle.
    pub fn draw(&mut self, t: &Triangle) {
        self.stats.triangles_in += 1;
        let mut out = std::mem::take(&mut self.scratch);
        out.clear();
        let mut stats = self.stats;
        self.prepare(t, &mut out, &mut stats);
        self.stats = stats;
        for st in &out {
            self.draw_screen(st);
        }
        self.scratch = out;
    }

    /// Draws a batch of triangles.
    pub fn draw_batch(&mut self, tris: &[Triangle]) {
        for t in tris {
            self.draw(t);
        }
    }

    /// Scans a prepared triangle into the buffers.
    pub fn draw_screen(&mut self, st: &ScreenTriangle) {
        self.stats.triangles_rasterized += 1;
        let shading = self.lighting.shading;
        // Attribute values per vertex.
        let attrs: [[f64; NATTR]; 3] = std::array::from_fn(|k| {
            let v = &st.v[k];
            let mut a = [0.0; NATTR];
            a[0] = v.depth;
            a[1..4].copy_from_slice(&v.color);
            a[4..7].copy_from_slice(&v.world);
            a[7..10].copy_from_slice(&v.normal);
            a[10..13].copy_from_slice(&v.reflectance);
            a
        });
        let na = match shading {
            Shading::Flat => 1,
            Shading::Gouraud => 4,
            Shading::Phong => NATTR,
        };
        // Plane equations a(x, y) = a0 + dx·(x − x0) + dy·(y − y0) on the
        // snapped vertices (pixel units).
        let p: [[f64; 2]; 3] = std::array::from_fn(|k| st.fixed.vertex(k));
        let (e1x, e1y) = (p[1][0] - p[0][0], p[1][1] - p[0][1]);
        let (e2x, e2y) = (p[2][0] - p[0][0], p[2][1] - p[0][1]);
        let det = e1x * e2y - e2x * e1y;
        if det == 0.0 || !det.is_finite() {
            return;
        }
        let mut ddx = [0.0; NATTR];
        let mut ddy = [0.0; NATTR];
        for i in 0..na {
            let (d1, d2) = (attrs[1][i] - attrs[0][i], attrs[2][i] - attrs[0][i]);
            ddx[i] = (d1 * e2y - d2 * e1y) / det;
            ddy[i] = (d2 * e1x - d1 * e2x) / det;
        }
        let plane = Plane {
            base: attrs[0],
            ddx,
            ddy,
            x0: p[0][0],
            y0: p[0][1],
        };
        let (cam, lighting) = (self.camera, self.lighting);
        let Renderer { fb, stats, .. } = self;
        match shading {
            Shading::Flat => {
                let c = st.flat.unwrap_or([0.0; 3]);
                fill::<1>(fb, stats, &st.fixed, &plane, |_| c);
            }
            Shading::Gouraud => fill::<4>(fb, stats, &st.fixed, &plane, |a| [a[1], a[2], a[3]]),
            Shading::Phong => fill::<NATTR>(fb, stats, &st.fixed, &plane, |a| {
                let world = [a[4], a[5], a[6]];
                lighting.shade(
                    world,
                    [a[7], a[8], a[9]],
                    [a[10], a[11], a[12]],
                    cam.to_viewer(world),
                )
            }),
        }
    }

    /// Pulls every batch from `source` and draws it.
    pub fn render_source(&mut self, source: &mut dyn TriangleSource) -> Result<()> {
        let mut batch = Vec::with_capacity(self.opts.batch.min(1 << 16));
        loop {
            batch.clear();
            let t0 = Instant::now();
            let n = source.next_batch(self.opts.batch, &mut batch)?;
            self.stats.read_seconds += t0.elapsed().as_secs_f64();
            if n == 0 {
                return Ok(());
            }
            self.stats.batches += 1;
            let t1 = Instant::now();
            self.draw_batch(&batch);
            self.stats.render_seconds += t1.elapsed().as_secs_f64();
        }
    }
}

/// Renders a whole source: allocate, stream, return the image and counters.
pub fn render(
    source: &mut dyn TriangleSource,
    camera: &Camera,
    lighting: &Lighting,
    opts: RenderOptions,
) -> Result<(Framebuffer, RenderStats)> {
    let mut r = Renderer::new(camera, lighting, opts)?;
    r.render_source(source)?;
    Ok(r.finish())
}
