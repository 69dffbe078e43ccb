//! MorphoSys RTL in rust-hdl (docs/architecture.md is the timing contract).
//!
//! One LogicBlock per hardware block: [`rc_cell::RcCell`], [`rc_array::RcArray`],
//! [`context_memory::ContextMemory`], [`frame_buffer::FrameBuffer`], [`dma::Dma`],
//! [`zbuffer::ZBuffer`] and the top [`reconfigurable_module::ReconfigurableModule`].
//! [`harness::RtlModule`] steps the top directly and snapshots its state as the model's
//! `model::sim::state` types for lockstep comparison. [`tiny_risc::TinyRisc`] and the module
//! make the whole system, [`morpho_system::MorphoSystem`], which
//! [`system_harness::RtlSystem`] steps with a simulation memory.
pub mod bits_ext;
pub mod cell_fpga;
pub mod context_memory;
pub mod cost;
pub mod decode;
pub mod dma;
pub mod export;
#[cfg(feature = "fault-injection")]
pub mod fault;
pub mod frame_buffer;
pub mod harness;
pub mod module_state;
pub mod morpho_system;
pub mod ram;
pub mod rc_array;
pub mod rc_cell;
pub mod reconfigurable_module;
pub mod system_export;
pub mod system_harness;
pub mod tiny_risc;
pub mod verilog_clocks;
pub mod verilog_dedup;
pub mod zbuffer;

use model::sim::ModuleConfig;

/// Sizes of the parts of the machine that are parameters (docs/architecture.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtlConfig {
    /// Z-buffer width and height in pixels, each 1 ..= `ModuleConfig::MAX_Z_SIDE`.
    pub zbuf_width: usize,
    pub zbuf_height: usize,
    /// Frame-buffer entries per bank: a power of two, 8 ..= 2048.
    pub fb_depth: usize,
    /// The extensions this machine has (docs/architecture.md §7); none by default.
    pub arch: model::arch::Arch,
    /// Simulation only: the exact evaluation shortcuts of the RC array and its cells
    /// (hdl/README.md); off to check them. The Verilog does not depend on it.
    pub eval_shortcuts: bool,
}

impl Default for RtlConfig {
    fn default() -> Self {
        RtlConfig {
            zbuf_width: 64,
            zbuf_height: 64,
            fb_depth: 1024,
            arch: model::arch::Arch::BASE,
            eval_shortcuts: true,
        }
    }
}

/// A configuration the RTL cannot build.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    #[error(
        "Z-buffer {0}x{1}: width and height must be 1..={max} (the Z ports carry 12-bit x and y)",
        max = ModuleConfig::MAX_Z_SIDE
    )]
    ZBuffer(usize, usize),
    #[error("frame-buffer depth {0}: must be a power of two in 8..=2048")]
    FbDepth(usize),
}

impl RtlConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        let ok = |v: usize| (1..=ModuleConfig::MAX_Z_SIDE as usize).contains(&v);
        if !ok(self.zbuf_width) || !ok(self.zbuf_height) {
            return Err(ConfigError::ZBuffer(self.zbuf_width, self.zbuf_height));
        }
        if !(8..=2048).contains(&self.fb_depth) || !self.fb_depth.is_power_of_two() {
            return Err(ConfigError::FbDepth(self.fb_depth));
        }
        Ok(())
    }
}

pub use export::{export_and_check, export_verilog, CheckReport, ExportError};
