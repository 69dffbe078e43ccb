//! Any bytes through the VCD reader of `morpho wave-diff` (testbench::wavediff).
#![no_main]

use libfuzzer_sys::fuzz_target;

// The reader is used from its source file: depending on the testbench crate would bring the
// whole RTL (rust-hdl) into every fuzz build.
#[allow(dead_code)]
#[path = "../../testbench/src/wavediff.rs"]
mod wavediff;

fuzz_target!(|data: &[u8]| {
    let _ = wavediff::read_vcd(std::io::Cursor::new(data));
});
