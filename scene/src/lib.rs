//! Host-side scene library for morpho: everything between a mesh file and a
//! reference image.
//!
//! - [`ply`]: streaming Stanford PLY reader (ASCII and binary, bounded
//!   memory, robust to forged headers) and writers.
//! - [`tri`]: the source's own `.tri` triangle-list format.
//! - [`builtin`]: `builtin:icosphere:N`, `builtin:cube`, … scenes.
//! - [`scene`]: spec dispatch ([`load_scene`], [`open_scene`]), file info
//!   ([`scene_info`]), conversion ([`convert`]) and one-call rendering
//!   ([`render_scene`]).
//! - [`camera`]: orthographic, oblique and perspective cameras.
//! - [`lighting`]: the Phong reflection model; flat, Gouraud, Phong shading.
//! - [`raster`]: the exact fill rule the hardware kernel must match.
//! - [`render`]: the f64 scanline reference renderer with Z-buffer and PNG output.
//!
//! Conventions (detailed in `docs/scene.md`): world right-handed, y up;
//! screen pixels, origin top-left, y down, pixel centres at +0.5; depth in
//! [0, 1], larger = closer. All input errors are [`SceneError`] values —
//! nothing panics on malformed input.
//!
//! ```
//! use scene::{render_scene, scene_info, Projection, RenderSettings, Shading, View};
//!
//! let info = scene_info("builtin:icosphere:2")?;
//! assert_eq!((info.triangles, info.vertices), (320, 162));
//!
//! let settings = RenderSettings {
//!     projection: Projection::cavalier(View::Front),
//!     size: Some((64, 48)),
//!     shading: Shading::Phong,
//!     ..Default::default()
//! };
//! let out = render_scene("builtin:icosphere:2", &settings)?;
//! assert_eq!(out.stats.triangles_in, 320);
//! println!("{:.1} Mpixel/s", out.stats.mpixels_per_second());
//! # Ok::<(), scene::SceneError>(())
//! ```

pub mod builtin;
pub mod camera;
pub mod error;
mod input;
pub mod lighting;
pub mod math;
pub mod mesh;
pub mod ply;
pub mod raster;
pub mod render;
pub mod scene;
pub mod tri;

pub use builtin::Builtin;
pub use camera::{Camera, Projection, View};
pub use error::{ErrorKind, Location, Result, RowContext, SceneError};
pub use lighting::{Light, LightKind, Lighting, Material, Shading};
pub use mesh::{Aabb, Mesh, NormalWeighting, Triangle, TriangleSource, Viewport};
pub use ply::{PlyFormat, PlyReader, ScalarType};
pub use render::{Framebuffer, RenderOptions, RenderStats, Renderer};
pub use scene::{
    convert, load_scene, open_scene, parse_spec, render_scene, scene_info, ConvertOptions,
    ConvertReport, PreparedScene, RenderOutput, RenderSettings, SceneInfo, SceneSpec, SceneStream,
};
pub use tri::{TriReader, TriWriter};
