//! `RtlModule`: steps [`ReconfigurableModule`] cycle by cycle and reads its state back as the
//! model's types (`model::sim::state`), for lockstep comparison and for the CLI's
//! `run --engine rtl` (the model's TinyRISC drives the command bus).
//!
//! One [`RtlModule::cycle`] is one clock cycle t:
//! 1. the DMA's memory port is a function of registered state only, so it is valid before
//!    anything is driven: the harness calls `mem(addr, we, wdata)` when the DMA writes or
//!    reads memory this cycle and feeds the result back as `mem_rdata`;
//! 2. the command is driven with the clock low and the design settles: the status outputs
//!    are those of cycle t (`rd_data` combinational for `rcrisc`/`rcawk`);
//! 3. the clock rises and the design settles: the state is now that at the start of t+1.
//!
//! Snapshots ([`RtlModule::cells`], [`RtlModule::dma`], memory readers) read the current
//! state, i.e. at the start of the next cycle; [`RtlModule::zcycle`] is what the Z-buffer did
//! in the last cycle run.
//!
//! VCD: [`RtlModule::trace_to`] writes the shared architectural names of
//! docs/architecture.md §6 with the model's writer ([`model::sim::wave::Wave`]) fed from
//! these snapshots, so the model's and the RTL's traces diff directly;
//! [`RtlModule::dump_to`] writes rust-hdl's full dump of every signal (two samples per
//! cycle: clock low at 10t ns, high at 10t+5 ns, the timing of `eda::Testbench`, so the
//! Verilog simulators' dumps diff against it).

use crate::reconfigurable_module::ReconfigurableModule;
use crate::{export, ConfigError, RtlConfig};
use model::sim::state::{CellState, Command, DmaState, Status, ZCycle, ZRequest};
use model::sim::wave::{Snapshot, Wave};
use rust_hdl::core::vcd_probe::VCDProbe;
use rust_hdl::prelude::*;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// rust-hdl's dump is in ps: 10 ns per cycle like the architectural trace and the Verilog
/// testbench (`#5` per clock phase at `timescale 1ns`).
const DUMP_PS_PER_CYCLE: u64 = 10_000;

/// Iterations `simulate` may take to settle one clock phase.
const SETTLE_LIMIT: usize = 200;

#[derive(Debug, thiserror::Error)]
pub enum RtlError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("cycle {cycle}: the design did not settle ({phase} phase)")]
    NoConvergence { cycle: u64, phase: &'static str },
    #[error("cycle {cycle}: the memory port changed with the command inputs")]
    MemoryPort { cycle: u64 },
    #[error("VCD: {0}")]
    Vcd(#[from] std::io::Error),
}

/// Test-only (feature `fault-injection`): `CYCLE` makes every new [`RtlModule`] panic at the
/// start of that cycle ([`RtlModule::inject_panic`]).
#[cfg(feature = "fault-injection")]
pub const PANIC_AT_VAR: &str = "MORPHO_FAULT_RTL_PANIC_AT";

/// Test-only: the cycle [`PANIC_AT_VAR`] names, if any.
#[cfg(feature = "fault-injection")]
pub(crate) fn panic_at_from_env() -> Option<u64> {
    std::env::var(PANIC_AT_VAR)
        .ok()
        .and_then(|v| v.parse().ok())
}

/// Test-only: the injected panic of the RTL engines ([`RtlModule`] and
/// [`crate::system_harness::RtlSystem`]) at the start of cycle `panic_at`.
#[cfg(feature = "fault-injection")]
pub(crate) fn panic_if_due(panic_at: Option<u64>, cycle: u64) {
    if panic_at == Some(cycle) {
        panic!("injected test panic in RTL cycle {cycle}");
    }
}

pub struct RtlModule {
    cfg: RtlConfig,
    uut: Box<ReconfigurableModule>,
    cycle: u64,
    last_z: ZCycle,
    trace: Option<Wave>,
    dump: Option<VCDProbe<BufWriter<File>>>,
    /// Fault to arm at the start of a cycle: (cycle, cell index, context XOR mask).
    #[cfg(feature = "fault-injection")]
    fault: Option<(u64, usize, u32)>,
    /// Faults to arm at the start of a cycle ([`RtlModule::inject`]).
    #[cfg(feature = "fault-injection")]
    faults: Vec<(u64, crate::fault::Fault)>,
    /// Cycle at whose start the simulation panics ([`RtlModule::inject_panic`]).
    #[cfg(feature = "fault-injection")]
    panic_at: Option<u64>,
}

impl RtlModule {
    /// A module in its reset state.
    pub fn new(cfg: RtlConfig) -> Result<Self, RtlError> {
        let uut = export::build(&cfg)?;
        let mut m = RtlModule {
            cfg,
            uut,
            cycle: 0,
            last_z: ZCycle::default(),
            trace: None,
            dump: None,
            #[cfg(feature = "fault-injection")]
            fault: None,
            #[cfg(feature = "fault-injection")]
            faults: Vec::new(),
            #[cfg(feature = "fault-injection")]
            panic_at: panic_at_from_env(),
        };
        m.settle("reset")?;
        Ok(m)
    }

    pub fn config(&self) -> &RtlConfig {
        &self.cfg
    }

    /// Back to the reset state (a fresh instance: the hardware resets by its initial
    /// values). Open traces are finished first.
    pub fn reset(&mut self) -> Result<(), RtlError> {
        self.finish()?;
        *self = RtlModule::new(self.cfg)?;
        Ok(())
    }

    /// Turns the design's evaluation shortcuts on or off from now on (and after a
    /// [`RtlModule::reset`]); they change no value, only the simulation's speed.
    pub fn set_eval_shortcuts(&mut self, on: bool) {
        self.cfg.eval_shortcuts = on;
        self.uut.set_eval_shortcuts(on);
    }

    /// Are the design's evaluation shortcuts on?
    pub fn eval_shortcuts(&self) -> bool {
        self.uut.eval_shortcuts()
    }

    /// Cycles run since reset.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    /// The rust-hdl design, for tests and probes.
    pub fn design(&self) -> &ReconfigurableModule {
        &self.uut
    }

    /// Mutable access to the design, for tests that preload memories by back door.
    pub fn design_mut(&mut self) -> &mut ReconfigurableModule {
        &mut self.uut
    }

    fn settle(&mut self, phase: &'static str) -> Result<(), RtlError> {
        if simulate(&mut *self.uut, SETTLE_LIMIT) {
            Ok(())
        } else {
            Err(RtlError::NoConvergence {
                cycle: self.cycle,
                phase,
            })
        }
    }

    /// Runs one cycle with `cmd` on the command bus. `mem(addr, we, wdata)` serves the DMA's
    /// external-memory port: it is called once in a cycle where the DMA reads (`we` false,
    /// returns `mem[addr]`) or writes (`we` true, the return value is ignored), and not at
    /// all otherwise. Returns the module's outputs in this cycle.
    pub fn cycle(
        &mut self,
        cmd: &Command,
        mem: &mut dyn FnMut(u32, bool, u32) -> u32,
    ) -> Result<Status, RtlError> {
        #[cfg(feature = "fault-injection")]
        if let Some((at, cell, mask)) = self.fault {
            if self.cycle >= at {
                self.uut.array.cells[cell % 64].inject_decode_fault(mask);
                self.fault = None;
            }
        }
        #[cfg(feature = "fault-injection")]
        arm_due(&mut self.faults, self.cycle, &mut self.uut);
        #[cfg(feature = "fault-injection")]
        panic_if_due(self.panic_at, self.cycle);
        let u = &mut *self.uut;
        // 1. Memory port (registered state).
        let (addr, re, we, wdata) = (
            u.mem_addr.val().to_u32(),
            u.mem_re.val(),
            u.mem_we.val(),
            u.mem_wdata.val().to_u32(),
        );
        let rdata = if we {
            mem(addr, true, wdata);
            0
        } else if re {
            mem(addr, false, 0)
        } else {
            0
        };
        // 2. Command, clock low.
        u.cmd_valid.next = cmd.valid;
        u.cmd_instr.next = (cmd.instr as u64).into();
        u.cmd_rs.next = (cmd.rs as u64).into();
        u.cmd_rt.next = (cmd.rt as u64).into();
        u.mem_rdata.next = (rdata as u64).into();
        u.clock.next = false.into();
        self.settle("low")?;
        let u = &*self.uut;
        if (u.mem_addr.val().to_u32(), u.mem_we.val(), u.mem_re.val()) != (addr, we, re) {
            return Err(RtlError::MemoryPort { cycle: self.cycle });
        }
        let status = Status {
            mem_addr: addr,
            mem_we: we,
            mem_wdata: wdata,
            ..self.status()
        };
        self.last_z = self.zbuf_activity();
        if let Some(mut t) = self.trace.take() {
            // The state registers are still those of the start of the cycle.
            let r = t.sample_start(self.cycle, None, &*self);
            let r = r.and_then(|_| t.sample_cycle(cmd, false, &status, &self.last_z));
            self.trace = Some(t);
            r?;
        }
        if let Some(d) = self.dump.take() {
            let mut d = write_vcd_change(d, &*self.uut);
            d.timestamp(DUMP_PS_PER_CYCLE * self.cycle + DUMP_PS_PER_CYCLE / 2)?;
            self.dump = Some(d);
        }
        // 3. Rising edge.
        self.uut.clock.next = true.into();
        self.settle("high")?;
        if let Some(d) = self.dump.take() {
            let mut d = write_vcd_change(d, &*self.uut);
            d.timestamp(DUMP_PS_PER_CYCLE * (self.cycle + 1))?;
            self.dump = Some(d);
        }
        self.cycle += 1;
        Ok(status)
    }

    /// Test-only fault injection: from the start of cycle `at` on, cell `cell`'s decoder
    /// sees its context word XOR `mask` (`1 << 22`: a wrong mux-A select). Simulation only;
    /// the exported Verilog is unaffected.
    #[cfg(feature = "fault-injection")]
    pub fn inject_decode_fault(&mut self, at: u64, cell: usize, mask: u32) {
        self.fault = Some((at, cell, mask));
    }

    /// Test-only fault injection: from the start of cycle `at` on, the design has the bug
    /// `fault` (in every instance of its block). Simulation only, like
    /// [`RtlModule::inject_decode_fault`].
    #[cfg(feature = "fault-injection")]
    pub fn inject(&mut self, fault: crate::fault::Fault, at: u64) {
        self.faults.push((at, fault));
    }

    /// Test-only: the simulation panics at the start of cycle `at` (lockstep reports an
    /// engine's panic as a finding). A module also arms it from the environment variable
    /// [`PANIC_AT_VAR`] when it is built, for tests of the command line.
    #[cfg(feature = "fault-injection")]
    pub fn inject_panic(&mut self, at: u64) {
        self.panic_at = Some(at);
    }

    /// Like [`RtlModule::cycle`] with no command.
    pub fn idle(&mut self, mem: &mut dyn FnMut(u32, bool, u32) -> u32) -> Result<Status, RtlError> {
        self.cycle(&Command::default(), mem)
    }

    // ---------------------------------------------------------------- snapshots ----------

    /// Cell `8 * row + col`.
    pub fn cell(&self, i: usize) -> CellState {
        self.uut.cell_state(i)
    }

    /// All cells, row-major (`8 * row + col`).
    pub fn cells(&self) -> [CellState; 64] {
        std::array::from_fn(|i| self.cell(i))
    }

    pub fn dma(&self) -> DmaState {
        self.uut.dma_state()
    }

    /// The module's outputs as they stand: at the start of the next cycle (after
    /// [`RtlModule::cycle`]) the registered ones are what the stall rules read
    /// (`state::REGISTERED_OUTPUTS`), as the model's `Module::status`.
    pub fn status(&self) -> Status {
        self.uut.status_outputs()
    }

    /// What the Z-buffer did in the last cycle run: the requests it had latched and the
    /// writes it committed at the end of that cycle.
    pub fn zcycle(&self) -> ZCycle {
        self.last_z
    }

    /// The Z requests latched for commit in the current cycle.
    pub fn z_pending(&self) -> [Option<ZRequest>; 2] {
        self.uut.z_requests()
    }

    fn zbuf_activity(&self) -> ZCycle {
        self.uut.z_activity()
    }

    /// `CM[block][set][ctx]`.
    pub fn cm_word(&self, block: usize, set: usize, ctx: usize) -> u32 {
        self.uut.cm.peek(block, set, ctx)
    }

    /// One CM block, context-major like the assembler's images: index `8 * ctx + set`.
    pub fn cm_block(&self, block: usize) -> Vec<u32> {
        (0..crate::context_memory::CONTEXTS * 8)
            .map(|i| self.cm_word(block, i % 8, i / 8))
            .collect()
    }

    /// `FB[set][bank][entry]`.
    pub fn fb_entry(&self, set: usize, bank: usize, entry: usize) -> u16 {
        self.uut.fb.peek(set, bank, entry)
    }

    /// One FB bank.
    pub fn fb_bank(&self, set: usize, bank: usize) -> Vec<u16> {
        (0..self.cfg.fb_depth)
            .map(|e| self.fb_entry(set, bank, e))
            .collect()
    }

    /// Z-buffer entry at linear address `y * W + x`: (depth, colour).
    pub fn zbuf_entry(&self, addr: usize) -> (u16, u32) {
        self.uut.zbuf.peek(addr)
    }

    /// The whole Z-buffer, row-major.
    pub fn zbuffer(&self) -> Vec<(u16, u32)> {
        (0..self.cfg.zbuf_width * self.cfg.zbuf_height)
            .map(|a| self.zbuf_entry(a))
            .collect()
    }

    // ---------------------------------------------------------------- waves --------------

    /// Streams the architectural VCD (§6 names) to `path`, from the current cycle on.
    pub fn trace_to(&mut self, path: &Path) -> Result<(), RtlError> {
        let out = Box::new(BufWriter::new(File::create(path)?));
        self.trace = Some(Wave::without_risc(out)?);
        Ok(())
    }

    /// Like [`RtlModule::trace_to`], into any writer (`morpho studio` keeps it in memory).
    pub fn trace_into(&mut self, out: Box<dyn std::io::Write>) -> Result<(), RtlError> {
        self.trace = Some(Wave::without_risc(out)?);
        Ok(())
    }

    /// Streams rust-hdl's dump of every signal to `path` (large: ~9 KB per cycle).
    pub fn dump_to(&mut self, path: &Path) -> Result<(), RtlError> {
        let w = BufWriter::new(File::create(path)?);
        let mut d = write_vcd_header(w, &*self.uut);
        d.timestamp(DUMP_PS_PER_CYCLE * self.cycle)?;
        self.dump = Some(write_vcd_dump(d, &*self.uut));
        Ok(())
    }

    /// Writes the final state sample (time 10·N) and flushes the waves.
    pub fn finish(&mut self) -> Result<(), RtlError> {
        if let Some(mut t) = self.trace.take() {
            t.finish_start(self.cycle, None, &*self)?;
        }
        if let Some(d) = self.dump.take() {
            // The falling edge that ends the last cycle (the next cycle would drive it):
            // at 10N ns the clock is low, as in the Verilog testbench.
            self.uut.clock.next = false.into();
            self.settle("final low")?;
            drop(write_vcd_change(d, &*self.uut));
        }
        Ok(())
    }
}

impl Drop for RtlModule {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

impl Snapshot for RtlModule {
    fn cell(&self, i: usize) -> CellState {
        RtlModule::cell(self, i)
    }
    fn dma(&self) -> DmaState {
        RtlModule::dma(self)
    }
    fn z_pending(&self) -> [Option<ZRequest>; 2] {
        RtlModule::z_pending(self)
    }
    fn z_state(&self) -> model::sim::ZState {
        self.uut.z_state()
    }
    fn status(&self) -> Status {
        RtlModule::status(self)
    }
}

#[cfg(feature = "fault-injection")]
/// Arm `f` in every instance of its block (a design bug is in every copy of the module);
/// the module has no TinyRISC (see [`crate::system_harness::RtlSystem::inject`]).
pub(crate) fn arm(m: &mut ReconfigurableModule, f: crate::fault::Fault) {
    match f.block() {
        "TinyRisc" => {}
        "ZBuffer" => m.zbuf._faults.insert(f),
        "FrameBuffer" => m.fb._faults.insert(f),
        "Dma" => m.dma._faults.insert(f),
        "ContextMemory" => m.cm._faults.insert(f),
        _ => {
            for c in m.array.cells.iter_mut() {
                c.arm_fault(f);
            }
        }
    }
}

#[cfg(feature = "fault-injection")]
/// Arm the faults of `pending` due at `cycle` (armed at the start of that cycle).
fn arm_due(
    pending: &mut Vec<(u64, crate::fault::Fault)>,
    cycle: u64,
    m: &mut ReconfigurableModule,
) {
    pending.retain(|&(at, f)| {
        if cycle >= at {
            arm(m, f);
        }
        cycle < at
    });
}
