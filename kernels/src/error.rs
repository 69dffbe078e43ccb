//! Everything that can go wrong in a render, as values: its own module, so that every stage
//! (and [`crate::specialise`]) returns it without importing the pipeline.

use crate::setup::SetupError;
use model::sim::SimError;
use scene::SceneError;

/// Everything that can go wrong, as values.
#[derive(Debug, thiserror::Error)]
pub enum KernelError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("setup: {0}")]
    Setup(#[from] SetupError),
    #[error("kernel does not assemble (a bug in kernels::gen): {0}")]
    Asm(String),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("the kernel did not halt within {0} cycles (raise --max-cycles)")]
    CycleLimit(u64),
    #[error("{0}")]
    Unsupported(String),
    #[error("{0}")]
    NotAvailable(String),
    /// Stopped by the progress hook (Ctrl-C) after this many cycles; waves are closed.
    #[error("interrupted after {0} cycles")]
    Interrupted(u64),
    /// `--engine both`: the model did not halt within the cycle limit (the message names it).
    #[error("{0}")]
    NotHalted(String),
    /// `--engine both`: the model and the RTL disagree.
    #[error("model and RTL differ: {0}")]
    Mismatch(String),
    /// `--engine lockstep`: the first divergence, its full report.
    #[error("{0}")]
    Diverged(String),
    /// A tool an engine needs is missing or failed (e.g. the Verilator build); the CLI
    /// exits 2 with it.
    #[error("{0}")]
    Tool(String),
    /// An engine outside this crate failed (the RTL).
    #[error("{0}")]
    Engine(String),
}
