//! The testbench library: what the `morpho` CLI and the test suites share (lockstep
//! comparison, waveform diffing, random program generators, progress reporting).

pub mod bench_engines;
pub mod catch;
pub mod coverage;
pub mod drive;
pub mod icarus_engine;
pub mod lockstep;
pub mod progress;
pub mod randprog;
pub mod randrisc;
pub mod render_lockstep;
pub mod render_rtl;
pub mod render_system;
pub mod studio_engines;
pub mod system_lockstep;
pub mod threeway;
pub mod verilator_engine;
pub mod wavediff;
