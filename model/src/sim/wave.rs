//! VCD output with the shared hierarchical names of architecture.md §6, for both engines:
//! scope `morpho`, timescale 1 ns, one cycle = 10 ns. At time `10·t` the state signals hold
//! the state at the start of cycle `t`, and the per-cycle signals (`risc.stall`, `cmd.*`,
//! `status.*`, `zbuf.w*`) what happens during cycle `t`. The variables are the tables of
//! [`super::state`]; only changes are written; the file is streamed.

use super::state::{self, CellState, Command, DmaState, Signal, Status, ZCycle, ZRequest, ZState};
use super::{Module, TinyRisc};
use std::io::{self, Write};
use vcd::{IdCode, TimescaleUnit, Writer};

/// The start-of-cycle state a VCD shows, as an engine gives it (the model's [`Module`],
/// the RTL harness).
pub trait Snapshot {
    /// Cell `8 * row + col`.
    fn cell(&self, i: usize) -> CellState;
    fn dma(&self) -> DmaState;
    /// The Z requests latched for commit in the current cycle.
    fn z_pending(&self) -> [Option<ZRequest>; 2];
    /// The Z-buffer's clear registers.
    fn z_state(&self) -> ZState;
    /// The outputs at the start of the cycle (the per-cycle values of a file in which no
    /// cycle ran).
    fn status(&self) -> Status;
}

impl Snapshot for Module {
    fn cell(&self, i: usize) -> CellState {
        Module::cell(self, i)
    }
    fn dma(&self) -> DmaState {
        Module::dma(self)
    }
    fn z_pending(&self) -> [Option<ZRequest>; 2] {
        Module::z_pending(self)
    }
    fn z_state(&self) -> ZState {
        Module::z_state(self)
    }
    fn status(&self) -> Status {
        Module::status(self)
    }
}

/// One variable: its id, width and the last value written (`None` before the first).
struct Var {
    id: IdCode,
    width: u32,
    last: Option<u64>,
}

/// Where each table's variables start in `Wave::vars` (`cells`: 64 blocks of
/// [`state::CELL`]; `zbuf`: [`state::ZCYCLE`]); `risc`, `stall`: with `morpho.risc` only.
#[derive(Default)]
struct Bases {
    cycle: usize,
    risc: Option<usize>,
    stall: Option<usize>,
    cmd: usize,
    cells: usize,
    dma: usize,
    zbuf: usize,
    zstate: usize,
    status: usize,
}

/// A streaming VCD writer for one run.
pub struct Wave {
    w: Writer<Box<dyn Write>>,
    vars: Vec<Var>,
    at: Bases,
    time: Option<u64>,
}

impl Wave {
    /// The model's VCD: write the header (all scopes and variables, `morpho.risc` too).
    pub fn new(out: Box<dyn Write>) -> io::Result<Wave> {
        Wave::create(out, Some("morpho model"), true)
    }

    /// The RTL's VCD: every scope but `morpho.risc` (the RTL has no TinyRISC), no version.
    pub fn without_risc(out: Box<dyn Write>) -> io::Result<Wave> {
        Wave::create(out, None, false)
    }

    fn create(out: Box<dyn Write>, version: Option<&str>, risc: bool) -> io::Result<Wave> {
        let mut wave = Wave {
            w: Writer::new(out),
            vars: Vec::with_capacity(1800),
            at: Bases::default(),
            time: None,
        };
        if let Some(v) = version {
            wave.w.version(v)?;
        }
        wave.w.timescale(1, TimescaleUnit::NS)?;
        wave.w.add_module("morpho")?;
        wave.at.cycle = wave.declare(state::CYCLE)?;
        if risc {
            wave.w.add_module("risc")?;
            wave.at.risc = Some(wave.declare(state::RISC)?);
            wave.at.stall = Some(wave.declare(state::STALL)?);
            wave.w.upscope()?;
        }
        wave.at.cmd = wave.scope("cmd", state::COMMAND)?;
        wave.w.add_module("array")?;
        wave.at.cells = wave.vars.len();
        for i in 0..64 {
            wave.scope(&format!("rc_{}_{}", i / 8, i % 8), state::CELL)?;
        }
        wave.w.upscope()?;
        wave.at.dma = wave.scope("dma", state::DMA)?;
        wave.w.add_module("zbuf")?;
        wave.at.zbuf = wave.declare(state::ZCYCLE)?;
        wave.at.zstate = wave.declare(state::ZSTATE)?;
        wave.w.upscope()?;
        wave.at.status = wave.scope("status", state::STATUS_OUTPUTS)?;
        wave.w.upscope()?;
        wave.w.enddefinitions()?;
        Ok(wave)
    }

    /// Declares `table`'s variables in the current scope; the index of the first.
    fn declare<S>(&mut self, table: &[Signal<S>]) -> io::Result<usize> {
        let base = self.vars.len();
        for s in table {
            let id = self.w.add_wire(s.width, s.name)?;
            self.vars.push(Var {
                id,
                width: s.width,
                last: None,
            });
        }
        Ok(base)
    }

    /// [`Wave::declare`] in a scope of its own.
    fn scope<S>(&mut self, name: &str, table: &[Signal<S>]) -> io::Result<usize> {
        self.w.add_module(name)?;
        let base = self.declare(table)?;
        self.w.upscope()?;
        Ok(base)
    }

    fn set(&mut self, k: usize, v: u64) -> io::Result<()> {
        let s = &mut self.vars[k];
        let v = if s.width >= 64 {
            v
        } else {
            v & ((1u64 << s.width) - 1)
        };
        if s.last == Some(v) {
            return Ok(());
        }
        s.last = Some(v);
        let out = self.w.writer();
        if s.width == 1 {
            writeln!(out, "{}{}", v, s.id)
        } else {
            writeln!(out, "b{:b} {}", v, s.id)
        }
    }

    /// Writes `table`'s values in `s` to the variables from `base` on.
    fn put<S>(&mut self, base: usize, table: &[Signal<S>], s: &S) -> io::Result<()> {
        for (k, sig) in table.iter().enumerate() {
            self.set(base + k, sig.value(s))?;
        }
        Ok(())
    }

    fn stamp(&mut self, cycle: u64) -> io::Result<()> {
        let t = 10 * cycle;
        if self.time != Some(t) {
            self.time = Some(t);
            self.w.timestamp(t)?;
        }
        Ok(())
    }

    /// State at the start of cycle `cycle` (the model).
    pub fn sample_state(&mut self, cycle: u64, risc: &TinyRisc, m: &Module) -> io::Result<()> {
        self.sample_start(cycle, Some(risc), m)
    }

    /// State at the start of cycle `cycle` of any engine; `risc` goes to `morpho.risc`
    /// when the file has it.
    pub fn sample_start(
        &mut self,
        cycle: u64,
        risc: Option<&TinyRisc>,
        m: &dyn Snapshot,
    ) -> io::Result<()> {
        self.stamp(cycle)?;
        self.put(self.at.cycle, state::CYCLE, &cycle)?;
        if let (Some(base), Some(r)) = (self.at.risc, risc) {
            self.put(base, state::RISC, r)?;
        }
        for i in 0..64 {
            let base = self.at.cells + i * state::CELL.len();
            self.put(base, state::CELL, &m.cell(i))?;
        }
        self.put(self.at.dma, state::DMA, &m.dma())?;
        let pending = ZCycle {
            req: m.z_pending(),
            ..ZCycle::default()
        };
        self.put(self.at.zbuf, state::ZREQ, &pending)?;
        self.put(self.at.zstate, state::ZSTATE, &m.z_state())
    }

    /// What happens during the cycle just sampled by [`Wave::sample_start`] (`stall` goes
    /// to `morpho.risc` when the file has it).
    pub fn sample_cycle(
        &mut self,
        cmd: &Command,
        stall: bool,
        st: &Status,
        z: &ZCycle,
    ) -> io::Result<()> {
        if let Some(base) = self.at.stall {
            self.put(base, state::STALL, &stall)?;
        }
        self.put(self.at.cmd, state::COMMAND, cmd)?;
        self.put(self.at.zbuf + state::ZREQ.len(), state::ZWRITE, z)?;
        self.put(self.at.status, state::STATUS_OUTPUTS, st)
    }

    /// Final sample: the state after the last cycle (time `10·cycles`), then flush.
    pub fn finish(&mut self, cycles: u64, risc: &TinyRisc, m: &Module) -> io::Result<()> {
        self.finish_start(cycles, Some(risc), m)
    }

    /// [`Wave::finish`] for any engine.
    pub fn finish_start(
        &mut self,
        cycles: u64,
        risc: Option<&TinyRisc>,
        m: &dyn Snapshot,
    ) -> io::Result<()> {
        self.sample_start(cycles, risc, m)?;
        if self.vars[self.at.cmd].last.is_none() {
            // No cycle ran: give the per-cycle signals their idle values.
            self.sample_cycle(&Command::default(), false, &m.status(), &ZCycle::default())?;
        }
        self.w.flush()
    }
}
