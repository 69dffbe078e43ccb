//! Host-side scene library for morpho: everything between a mesh file and a reference image
//! (PLY and `.tri` readers and writers, built-in scenes, cameras, lighting, the exact fill
//! rule and the f64 reference renderer), kept apart from the kernel. Conventions, formats
//! and limits are in docs/scene.md; every input error is a [`SceneError`] value.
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
pub use camera::{Camera, LookAt, Projection, View};
pub use error::{ErrorKind, Location, Result, RowContext, SceneError};
pub use lighting::{Light, LightKind, Lighting, Material, Shading, ViewLight};
pub use mesh::{Aabb, Mesh, NormalWeighting, Triangle, TriangleSource, Viewport};
pub use ply::{PlyFormat, PlyReader, ScalarType};
pub use render::{Framebuffer, RenderOptions, RenderStats, Renderer};
pub use scene::{
    convert, load_scene, open_scene, parse_spec, render_scene, scene_info, ConvertOptions,
    ConvertReport, PreparedScene, RenderOutput, RenderSettings, SceneInfo, SceneSpec, SceneStream,
    ViewSettings,
};
pub use tri::{TriReader, TriWriter};
