//! The editor's scene document: triangles in the canvas's pixel coordinates (x right, y
//! down, as the page draws them) with a world depth per vertex (larger = nearer), a normal
//! and an RGB reflectance. It is saved as the source's `.tri` with the window
//! `Coordenadas 0 W 0 H W H` (world y = H − pixel y), so the kernel's front view shows the
//! canvas pixel for pixel; loading goes through the scene crate's own readers, so a bad
//! file gets their `file:line:col` message.

use crate::http::ApiError;
use scene::{Mesh, NormalWeighting, Triangle, Viewport};
use serde::{Deserialize, Serialize};
use std::io::Cursor;

/// Largest document the editor takes (triangles): the page holds it as JSON.
pub const MAX_TRIANGLES: usize = 100_000;
/// Largest canvas side (the Z-buffer's limit).
pub const MAX_SIDE: u32 = kernels::render::MAX_VIEWPORT;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Vertex {
    pub x: f64,
    pub y: f64,
    /// World z: larger is nearer the viewer.
    pub z: f64,
    #[serde(default = "toward_viewer")]
    pub n: [f64; 3],
    /// RGB reflectance, 0..=1 per channel.
    pub c: [f64; 3],
}

fn toward_viewer() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Tri {
    pub v: [Vertex; 3],
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Doc {
    pub width: u32,
    pub height: u32,
    pub triangles: Vec<Tri>,
}

impl Doc {
    /// Size and numbers in range (finite, colours in 0..=1).
    pub fn validate(&self) -> Result<(), ApiError> {
        if !(1..=MAX_SIDE).contains(&self.width) || !(1..=MAX_SIDE).contains(&self.height) {
            return Err(ApiError::bad(format!(
                "scene size {}x{}: each side must be 1..={MAX_SIDE}",
                self.width, self.height
            )));
        }
        if self.triangles.len() > MAX_TRIANGLES {
            return Err(ApiError::too_large(format!(
                "{} triangles: the editor takes at most {MAX_TRIANGLES}",
                self.triangles.len()
            )));
        }
        for (i, t) in self.triangles.iter().enumerate() {
            for (k, v) in t.v.iter().enumerate() {
                let nums = [v.x, v.y, v.z, v.n[0], v.n[1], v.n[2]];
                if nums.iter().chain(&v.c).any(|x| !x.is_finite())
                    || v.c.iter().any(|c| !(0.0..=1.0).contains(c))
                {
                    return Err(ApiError::bad(format!(
                        "triangle {i} vertex {k}: numbers must be finite and colours in 0..=1"
                    )));
                }
            }
        }
        Ok(())
    }

    /// The `.tri` window that maps world x/y onto the canvas pixels.
    pub fn viewport(&self) -> Viewport {
        Viewport {
            xmin: 0.0,
            xmax: self.width as f64,
            ymin: 0.0,
            ymax: self.height as f64,
            width: self.width,
            height: self.height,
        }
    }

    /// The triangles in world coordinates (`.tri` and PLY).
    pub fn world_triangles(&self) -> Vec<Triangle> {
        let h = self.height as f64;
        self.triangles
            .iter()
            .map(|t| Triangle {
                pos: t.v.clone().map(|v| [v.x, h - v.y, v.z]),
                normal: t.v.clone().map(|v| v.n),
                color: t.v.clone().map(|v| v.c),
            })
            .collect()
    }

    /// The document as `.tri` text (the scene crate's writer).
    pub fn to_tri(&self, name: &str) -> Result<Vec<u8>, ApiError> {
        let tris = self.world_triangles();
        let vp = self.viewport();
        let mut w = scene::TriWriter::new(Vec::new(), name, Some(&vp), tris.len() as u64)
            .map_err(|e| ApiError::internal(e.to_string()))?;
        for t in &tris {
            w.write(t).map_err(|e| ApiError::internal(e.to_string()))?;
        }
        w.finish().map_err(|e| ApiError::internal(e.to_string()))
    }

    /// The document as ASCII PLY (the scene crate's writer; the window is not kept).
    pub fn to_ply(&self) -> Result<Vec<u8>, ApiError> {
        let mesh = Mesh::from_triangles(&self.world_triangles());
        let mut out = Vec::new();
        let comments = [format!(
            "morpho studio canvas {}x{}",
            self.width, self.height
        )];
        scene::ply::write_mesh_ply(
            &mesh,
            &mut out,
            scene::PlyFormat::Ascii,
            scene::ScalarType::Float64,
            &comments,
        )
        .map_err(|e| ApiError::internal(e.to_string()))?;
        Ok(out)
    }

    /// A mesh on a canvas of `size`: a `.tri` window is mapped onto the canvas (at the
    /// window's own size when `size` is none), anything else fitted to it with a 5 % margin.
    pub fn from_mesh(mesh: &Mesh, size: (u32, u32)) -> Result<Doc, ApiError> {
        if mesh.faces.len() > MAX_TRIANGLES {
            return Err(ApiError::too_large(format!(
                "{} triangles: the editor takes at most {MAX_TRIANGLES}",
                mesh.faces.len()
            )));
        }
        let (w, h) = match mesh.viewport {
            Some(vp) if vp.width <= MAX_SIDE && vp.height <= MAX_SIDE => (vp.width, vp.height),
            _ => size,
        };
        let vp = mesh
            .viewport
            .unwrap_or_else(|| Viewport::fit(&mesh.bounds(), w, Some(h), 0.05));
        let sx = w as f64 / (vp.xmax - vp.xmin);
        let sy = h as f64 / (vp.ymax - vp.ymin);
        let triangles = mesh
            .triangles()
            .map(|t| Tri {
                v: [0, 1, 2].map(|k| Vertex {
                    x: (t.pos[k][0] - vp.xmin) * sx,
                    y: (vp.ymax - t.pos[k][1]) * sy,
                    z: t.pos[k][2],
                    n: t.normal[k],
                    c: t.color[k].map(|c| c.clamp(0.0, 1.0)),
                }),
            })
            .collect();
        let doc = Doc {
            width: w,
            height: h,
            triangles,
        };
        doc.validate()?;
        Ok(doc)
    }
}

/// Parse a scene file's bytes (`.tri` or PLY, by extension, else by content) with the
/// scene crate's readers; `name` is the name errors give.
pub fn parse_scene(name: &str, bytes: &[u8]) -> Result<Mesh, ApiError> {
    let lower = name.to_ascii_lowercase();
    let is_ply = lower.ends_with(".ply") || (!lower.ends_with(".tri") && bytes.starts_with(b"ply"));
    let scene_err = |e: scene::SceneError| ApiError::unprocessable(e.to_string());
    if is_ply {
        let (mesh, _) = scene::ply::read_ply_mesh(Cursor::new(bytes), name, NormalWeighting::Area)
            .map_err(scene_err)?;
        return Ok(mesh);
    }
    let mut r = scene::TriReader::new(Cursor::new(bytes), name).map_err(scene_err)?;
    let mut mesh = Mesh::from_triangles(&[]);
    mesh.viewport = r.viewport();
    let mut batch = Vec::new();
    use scene::TriangleSource as _;
    while r.next_batch(1 << 14, &mut batch).map_err(scene_err)? > 0 {
        if mesh.faces.len() + batch.len() > MAX_TRIANGLES {
            return Err(ApiError::too_large(format!(
                "{name}: more than the {MAX_TRIANGLES} triangles the editor takes"
            )));
        }
        for t in batch.drain(..) {
            mesh.push_triangle(&t);
        }
    }
    Ok(mesh)
}

/// A builtin scene (`builtin:…`, as `morpho info` lists them) as a document of `size`.
pub fn builtin(spec: &str, size: (u32, u32)) -> Result<Doc, ApiError> {
    let b = scene::Builtin::parse(spec).map_err(|e| ApiError::bad(e.to_string()))?;
    if matches!(
        b,
        scene::Builtin::IcoStream(_) | scene::Builtin::Icosphere(5..)
    ) {
        return Err(ApiError::bad(format!(
            "{spec}: a streamed scene; the editor takes builtin:icosphere:N up to level 4, \
             cube, triangle, overlap and fan"
        )));
    }
    Doc::from_mesh(&b.mesh(), size)
}

/// The builtins the page offers.
pub const BUILTINS: &[&str] = &[
    "builtin:triangle",
    "builtin:overlap",
    "builtin:fan",
    "builtin:cube",
    "builtin:icosphere:1",
    "builtin:icosphere:2",
    "builtin:icosphere:3",
];
