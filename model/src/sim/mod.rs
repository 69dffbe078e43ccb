//! The cycle-level machine: TinyRISC, RC array, context memory, frame buffer, DMA, Z-buffer.
pub mod state;
