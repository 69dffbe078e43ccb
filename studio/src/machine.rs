//! What the array view steps: an [`ArrayMachine`], one cycle at a time. The model's machine
//! ([`ModelMachine`]) is here; the RTL's and the model and the RTL in lockstep live in the
//! testbench crate and come through the CLI's [`crate::EngineProvider`]. The view reads
//! each one through the same snapshots (the model's state types), so the page shows any of
//! them the same way.

use model::image::MemoryImage;
use model::sim::state::{CellState, Command, DmaState, Status, ZCycle};
use model::sim::{Config, Machine, Memory, TinyRisc};
use serde::Serialize;
use std::io::Write;

/// The first difference a lockstep run found, as the testbench's lockstep reports it
/// (`testbench::lockstep::Divergence`, its fields and its text).
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct DivergenceReport {
    pub cycle: u64,
    pub pc: u32,
    /// `status`, `cell`, `dma`, `zbuf`, `cm`, `fb`, `zbuf-contents` or `engine`.
    pub block: String,
    /// (row, col) for a cell.
    pub cell: Option<(u8, u8)>,
    /// The architecture.md §6 name (or the memory entry).
    pub signal: String,
    pub model: u64,
    pub rtl: u64,
    /// The whole report (with the recent commands), as `morpho run --engine lockstep`
    /// prints it.
    pub text: String,
    /// An engine panicked or failed: it cannot be stepped further.
    pub failed: bool,
}

/// One machine the array view steps.
pub trait ArrayMachine {
    /// `model`, `rtl` or `lockstep`.
    fn engine(&self) -> &'static str;
    fn cycle(&self) -> u64;
    fn halted(&self) -> bool;
    /// One cycle. A lockstep divergence found in it is returned; a simulation failure
    /// (the program's: a fetch outside memory, ...) is an error.
    fn step(&mut self) -> Result<Option<DivergenceReport>, String>;
    fn risc(&self) -> &TinyRisc;
    fn memory(&self) -> &Memory;
    fn config(&self) -> &Config;
    /// The command of the last cycle and whether the TinyRISC stalled in it (when the
    /// engine knows).
    fn last_command(&self) -> Command;
    fn last_stall(&self) -> Option<bool>;
    /// The cells (row-major), as the engine holds them (the RTL's read back from its
    /// registers).
    fn cells(&self) -> [CellState; 64];
    fn dma(&self) -> DmaState;
    /// The module's outputs after the last cycle.
    fn status(&self) -> Status;
    /// What the Z-buffer latched and committed in the last cycle.
    fn zcycle(&self) -> ZCycle;
    /// The Z-buffer's stored colours, row-major.
    fn z_colours(&self) -> Vec<u32>;
    /// Frame-buffer bank `bank` of set `set`.
    fn fb_bank(&self, set: usize, bank: usize) -> Vec<u16>;
    /// Stream the §6 VCD of the run from now on into `w`.
    fn open_vcd(&mut self, w: Box<dyn Write>) -> Result<(), String>;
    /// What else the engine shows (lockstep: the cells whose RTL state differs).
    fn extra(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}

/// The model's machine.
pub struct ModelMachine(pub Machine);

impl ModelMachine {
    pub fn with_image(cfg: &Config, image: &MemoryImage) -> Result<ModelMachine, String> {
        Machine::with_image(cfg, image)
            .map(ModelMachine)
            .map_err(|e| e.to_string())
    }
}

impl ArrayMachine for ModelMachine {
    fn engine(&self) -> &'static str {
        "model"
    }
    fn cycle(&self) -> u64 {
        self.0.cycle()
    }
    fn halted(&self) -> bool {
        self.0.halted()
    }
    fn step(&mut self) -> Result<Option<DivergenceReport>, String> {
        self.0
            .step()
            .map(|_| None)
            .map_err(|e| format!("simulation: {e}"))
    }
    fn risc(&self) -> &TinyRisc {
        self.0.risc()
    }
    fn memory(&self) -> &Memory {
        self.0.memory()
    }
    fn config(&self) -> &Config {
        self.0.config()
    }
    fn last_command(&self) -> Command {
        self.0.last_command()
    }
    fn last_stall(&self) -> Option<bool> {
        Some(self.0.last_stall())
    }
    fn cells(&self) -> [CellState; 64] {
        std::array::from_fn(|i| self.0.module().cell(i))
    }
    fn dma(&self) -> DmaState {
        self.0.module().dma()
    }
    fn status(&self) -> Status {
        self.0.module().last_status()
    }
    fn zcycle(&self) -> ZCycle {
        self.0.module().last_zcycle()
    }
    fn z_colours(&self) -> Vec<u32> {
        self.0.module().zbuf().colours().to_vec()
    }
    fn fb_bank(&self, set: usize, bank: usize) -> Vec<u16> {
        self.0.module().fb().bank(set, bank).to_vec()
    }
    fn open_vcd(&mut self, w: Box<dyn Write>) -> Result<(), String> {
        self.0.open_vcd_writer(w).map_err(|e| e.to_string())
    }
}
