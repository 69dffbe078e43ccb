//! The RTL engine of `morpho run`: the model's TinyRISC drives the rust-hdl
//! `ReconfigurableModule` through its command bus (docs/architecture.md §4.1), and the run is
//! reported in the model engine's format. The loop lives in the testbench library
//! ([`testbench::render_rtl::RtlDriver`]), shared with `morpho render --engine rtl|both`.

pub use testbench::render_rtl::run_image_rtl_until;
