//! The testbench library: what the `morpho` CLI and the test suites share (lockstep
//! comparison, waveform diffing, random program generators, progress reporting).

pub mod progress;
pub mod threeway;
pub mod wavediff;
