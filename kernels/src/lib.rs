//! The MorphoSys rendering kernel: a scanline triangle renderer for the 8 × 8 RC array,
//! with the host side that feeds it (docs/kernels.md).
//!
//! - [`format`]: the fixed-point formats and their ranges.
//! - [`setup`]: triangle → trapezoid pieces (edge walkers, attribute planes).
//! - [`cellsetup`]: the edge setup the cells run at each batch start, and its host replica.
//! - [`cellplanes`]: the attribute-plane setup the cells run with `cell_planes`, likewise.
//! - [`emu`]: a bit-exact software replica of one cell's arithmetic (the tests' oracle).
//! - [`gen`]: the kernel sources (contexts + TinyRISC program), generated as text and
//!   assembled by `model::asm`.
//! - [`pack`]: strategies 1 and 2: pieces → batches of 64 cells → external memory.
//! - [`render`]: the whole pipeline on the model, with the measurements and the error
//!   against the reference (`morpho render`).
pub mod accuracy;
pub mod cellplanes;
pub mod cellsetup;
pub mod emu;
pub mod format;
pub mod gen;
pub mod pack;
pub mod render;
pub mod setup;
pub mod specialise;
pub mod stats;
pub mod stiff;

pub use pack::Strategy;
pub use render::{
    render, render_with, Engine, KernelError, RenderOptions, RenderOutput, RenderReport,
};
pub use setup::SetupOptions;
