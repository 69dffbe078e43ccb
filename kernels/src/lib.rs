//! The MorphoSys rendering kernel: a scanline triangle renderer for the 8 × 8 RC array,
//! with the host side that feeds it (docs/kernels.md).
//!
//! The render pipeline, stage by stage ([`render`] chains them): the scene crate's front end
//! (projected, lit, snapped triangles) → [`setup`] (triangle → [`piece`]s) → [`batch`]
//! (sorted and packed by [`pack`] into batches of 64 cells) → [`machine`] (the kernel from
//! [`gen`], built and run on an [`engine`]) → [`report`] (image, measurements, error).
//! Beside them: [`format`] (the fixed-point formats), [`cellsetup`] and [`cellplanes`]
//! (the setups the cells run, with host replicas), [`emu`] (one cell's arithmetic, the
//! tests' oracle), [`specialise`] (scene-specialised kernels) and the [`studies`]
//! (`morpho stats`, `stiff`, `accuracy`).
pub mod batch;
pub mod cellplanes;
pub mod cellsetup;
pub mod emu;
pub mod engine;
pub mod error;
pub mod format;
pub mod gen;
pub mod machine;
pub mod pack;
pub mod piece;
pub mod render;
pub mod report;
pub mod setup;
pub mod specialise;
pub mod studies;

pub use error::KernelError;
pub use pack::Strategy;
pub use render::{render, render_with, Engine, RenderOptions, RenderOutput};
pub use report::RenderReport;
pub use setup::SetupOptions;
