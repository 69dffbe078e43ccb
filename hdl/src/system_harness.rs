//! `RtlSystem`: steps [`MorphoSystem`] (TinyRISC + module, all RTL) cycle by cycle with a
//! simulation memory (the model's `Memory`) on its three memory ports, and reads its state
//! back as the model's types. The memory's checks give the model's errors: a fetch, `lw`,
//! `sw` or DMA access outside memory and an illegal instruction stop the run with the
//! `SimError` (cycle, pc) `model::sim::Machine` gives, before the cycle's edge.
//!
//! One [`RtlSystem::cycle`] is one clock cycle t:
//! 1. the DMA's port and the pc are registered: the DMA's read and the instruction at pc
//!    are served from the memory as at the start of t, and the design settles (clock low);
//! 2. if a `lw` issues, its word is served and the design settles again;
//! 3. the checks above; the cycle's outputs (command, issue, status) are read;
//! 4. the clock rises; then the `sw` and the DMA's write are made (the DMA's wins, §4.6).
//!
//! The TinyRISC's counters (`RiscCounters`) are counted here from its per-cycle outputs
//! (issue, stall cause) and the issued words; the module's statistics are not computed.

use crate::decode::MopCode;
use crate::harness::RtlError;
use crate::morpho_system::MorphoSystem;
use crate::tiny_risc::{StallCause, TinyRisc as RtlTinyRisc};
use crate::RtlConfig;
use model::image::MemoryImage;
use model::isa::{Instr, Opc};
use model::sim::state::{Command, Status, ZCycle};
use model::sim::wave::Wave;
use model::sim::{Memory, RiscCounters, SimError, TinyRisc};
use rust_hdl::prelude::*;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Iterations `simulate` may take to settle one clock phase.
const SETTLE_LIMIT: usize = 200;

/// What stops a system cycle.
#[derive(Debug, thiserror::Error)]
pub enum SystemError {
    /// The program's fault, as the model reports it.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The simulation's (design did not settle, VCD output).
    #[error(transparent)]
    Rtl(#[from] RtlError),
}

/// One cycle as seen from outside.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SystemCycle {
    pub cmd: Command,
    /// An instruction issued (else a stall, a bubble or a later cycle of one).
    pub issued: bool,
    pub cause: Option<StallCause>,
    /// The module's outputs in the cycle (with its DMA port).
    pub status: Status,
    /// A `sw` issued: (address, value); made unless the DMA writes the same word.
    pub store: Option<(u32, u32)>,
    /// The address the DMA read in the cycle.
    pub read: Option<u32>,
}

pub struct RtlSystem {
    cfg: RtlConfig,
    uut: Box<MorphoSystem>,
    mem: Memory,
    cycle: u64,
    last: SystemCycle,
    last_z: ZCycle,
    /// pc of the last DMA instruction issued (DMA errors are reported there, as the model).
    dma_pc: u32,
    stats: RiscCounters,
    trace: Option<Wave>,
    /// Per cycle: the memory inputs served and the ports before the edge ([`PORTS_IN`],
    /// [`PORTS_OUT`]), for replaying the exported Verilog.
    ports: Option<Vec<(Vec<u128>, Vec<u128>)>>,
    /// Cycle at whose start the simulation panics (test-only, `PANIC_AT_VAR`).
    #[cfg(feature = "fault-injection")]
    panic_at: Option<u64>,
    /// Faults to arm at the start of a cycle ([`RtlSystem::inject`]).
    #[cfg(feature = "fault-injection")]
    faults: Vec<(u64, crate::fault::Fault)>,
}

/// The system's inputs besides the clock, as [`RtlSystem::record_ports`] records them.
pub const PORTS_IN: [(&str, usize); 3] =
    [("imem_rdata", 32), ("dmem_rdata", 32), ("mem_rdata", 32)];
/// The system's outputs.
pub const PORTS_OUT: [(&str, usize); 11] = [
    ("imem_addr", 32),
    ("dmem_addr", 32),
    ("dmem_re", 1),
    ("dmem_we", 1),
    ("dmem_wdata", 32),
    ("mem_addr", 32),
    ("mem_re", 1),
    ("mem_we", 1),
    ("mem_wdata", 32),
    ("halted", 1),
    ("trap", 1),
];

fn sim_cycle(e: RtlError) -> SystemError {
    SystemError::Rtl(e)
}

impl RtlSystem {
    /// The system in its reset state with `image` loaded into a memory of `mem_words`.
    pub fn new(cfg: RtlConfig, image: &MemoryImage, mem_words: usize) -> Result<Self, String> {
        cfg.validate().map_err(|e| e.to_string())?;
        let mut mem = Memory::new(mem_words);
        mem.load(image).map_err(|(addr, len)| {
            SimError::ImageOutOfRange {
                addr,
                len,
                size: mem_words,
            }
            .to_string()
        })?;
        let mut uut = crate::system_export::build_system(&cfg).map_err(|e| e.to_string())?;
        // The reset pc is the image's entry point (the register's initial value).
        uut.risc.pc.q.next = (image.entry as u64).into();
        let mut s = RtlSystem {
            cfg,
            uut,
            mem,
            cycle: 0,
            last: SystemCycle::default(),
            last_z: ZCycle::default(),
            dma_pc: 0,
            stats: RiscCounters::default(),
            trace: None,
            ports: None,
            #[cfg(feature = "fault-injection")]
            panic_at: crate::harness::panic_at_from_env(),
            #[cfg(feature = "fault-injection")]
            faults: Vec::new(),
        };
        s.settle("reset").map_err(|e| e.to_string())?;
        Ok(s)
    }

    pub fn config(&self) -> &RtlConfig {
        &self.cfg
    }
    pub fn design(&self) -> &MorphoSystem {
        &self.uut
    }
    /// The module's exact evaluation shortcuts on or off (they must change nothing).
    pub fn set_eval_shortcuts(&mut self, on: bool) {
        self.cfg.eval_shortcuts = on;
        self.uut.rm.set_eval_shortcuts(on);
    }
    pub fn memory(&self) -> &Memory {
        &self.mem
    }
    pub fn memory_mut(&mut self) -> &mut Memory {
        &mut self.mem
    }
    /// Cycles run since reset.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }
    pub fn halted(&self) -> bool {
        self.uut.risc.halted.q.val()
    }
    pub fn pc(&self) -> u32 {
        self.uut.risc.pc.q.val().to_u32()
    }
    pub fn regs(&self) -> [u32; 16] {
        std::array::from_fn(|i| self.uut.risc.regs[i].q.val().to_u32())
    }
    /// The TinyRISC's counters, counted from its outputs.
    pub fn stats(&self) -> &RiscCounters {
        &self.stats
    }
    /// The last cycle run.
    pub fn last(&self) -> &SystemCycle {
        &self.last
    }
    /// What the Z-buffer did in the last cycle run.
    pub fn zcycle(&self) -> ZCycle {
        self.last_z
    }
    /// The TinyRISC's architectural state as the model's type (pc and registers: the
    /// `state::RISC` table), for the VCD and lockstep.
    pub fn risc_state(&self) -> TinyRisc {
        let mut r = TinyRisc::new(self.pc());
        for (k, v) in self.regs().iter().enumerate() {
            r.set_reg(k as u8, *v);
        }
        r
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

    fn out_of_range(&self, pc: u32, addr: u32, what: &'static str) -> SystemError {
        SystemError::Sim(SimError::MemoryOutOfRange {
            cycle: self.cycle,
            pc,
            addr,
            what,
            size: self.mem.len(),
        })
    }

    /// Runs one cycle; `Ok(false)` (doing nothing) once the program has halted.
    pub fn step(&mut self) -> Result<bool, SystemError> {
        if self.halted() {
            return Ok(false);
        }
        #[cfg(feature = "fault-injection")]
        self.arm_due();
        let u = &mut *self.uut;
        // 1. Registered ports: the DMA's access and the fetch.
        let m = &u.rm;
        let (addr, re, we, wdata) = (
            m.mem_addr.val().to_u32(),
            m.mem_re.val(),
            m.mem_we.val(),
            m.mem_wdata.val().to_u32(),
        );
        let pc = u.risc.pc.q.val().to_u32();
        let word = self.mem.get(pc);
        let dma_read = if re && !we {
            self.mem.get(addr)
        } else {
            Some(0)
        };
        u.imem_rdata.next = (word.unwrap_or(0) as u64).into();
        u.mem_rdata.next = (dma_read.unwrap_or(0) as u64).into();
        u.clock.next = false.into();
        self.settle("low").map_err(sim_cycle)?;
        // 2. lw.
        if self.uut.risc.dmem_re.val() {
            let a = self.uut.risc.dmem_addr.val().to_u32();
            let v = self
                .mem
                .get(a)
                .ok_or_else(|| self.out_of_range(pc, a, "lw"))?;
            if self.uut.dmem_rdata.val().to_u32() != v {
                self.uut.dmem_rdata.next = (v as u64).into();
                self.settle("low").map_err(sim_cycle)?;
            }
        }
        if let Some(p) = self.ports.as_mut() {
            p.push(port_values(&self.uut));
        }
        // 3. The program's faults, in the model's order (TinyRISC, then the DMA).
        let r = &self.uut.risc;
        if r.fetch.val() && word.is_none() {
            return Err(self.out_of_range(pc, pc, "fetch"));
        }
        if r.illegal.val() {
            let w = word.unwrap_or(0);
            if let Err(reason) = Instr::decode(w) {
                return Err(SystemError::Sim(SimError::InvalidInstruction {
                    cycle: self.cycle,
                    pc,
                    word: w,
                    reason,
                }));
            }
        }
        let (store, st_addr) = (r.store.val(), r.dmem_addr.val().to_u32());
        if store && st_addr as usize >= self.mem.len() {
            return Err(self.out_of_range(pc, st_addr, "sw"));
        }
        if (we || re) && self.mem.get(addr).is_none() {
            let what = if we { "DMA write" } else { "DMA read" };
            return Err(self.out_of_range(self.dma_pc, addr, what));
        }
        let mut out = self.outputs(addr, we, wdata);
        out.store = store.then(|| (st_addr, self.uut.risc.dmem_wdata.val().to_u32()));
        out.read = (re && !we).then_some(addr);
        self.count(&out, word.unwrap_or(0));
        if out.issued && out.cmd.valid && is_dma_op(&self.uut.risc.dec.mop.val()) {
            self.dma_pc = pc;
        }
        let r = &self.uut.risc;
        let sw = r
            .dmem_we
            .val()
            .then(|| (st_addr, r.dmem_wdata.val().to_u32()));
        self.last_z = self.uut.rm.z_activity();
        if let Some(mut t) = self.trace.take() {
            let risc = self.risc_state();
            let res = t
                .sample_start(self.cycle, Some(&risc), &self.uut.rm)
                .and_then(|_| t.sample_cycle(&out.cmd, !out.issued, &out.status, &self.last_z));
            self.trace = Some(t);
            res.map_err(|e| SystemError::Rtl(e.into()))?;
        }
        // 4. Rising edge, then the memory writes.
        self.uut.clock.next = true.into();
        self.settle("high").map_err(sim_cycle)?;
        if out.issued && self.uut.risc.bubble.q.val() && is_branch(word.unwrap_or(0)) {
            self.stats.taken_branches += 1;
        }
        if let Some((a, v)) = sw {
            self.mem.set(a, v);
        }
        if we {
            self.mem.set(addr, wdata);
        }
        self.last = out;
        self.cycle += 1;
        Ok(true)
    }

    /// The cycle's outputs (clock low, settled).
    fn outputs(&self, addr: u32, we: bool, wdata: u32) -> SystemCycle {
        let r = &self.uut.risc;
        let cause = StallCause::from_code(r.stall_cause.val().to_u64());
        SystemCycle {
            cmd: Command {
                valid: r.cmd_valid.val(),
                instr: r.cmd_instr.val().to_u32(),
                rs: r.cmd_rs.val().to_u32(),
                rt: r.cmd_rt.val().to_u32(),
            },
            issued: r.issued.val(),
            cause: (cause != StallCause::None).then_some(cause),
            status: Status {
                mem_addr: addr,
                mem_we: we,
                mem_wdata: wdata,
                ..self.uut.rm.status_outputs()
            },
            store: None,
            read: None,
        }
    }

    /// The model's counters, from the cycle's issue and stall cause.
    fn count(&mut self, out: &SystemCycle, word: u32) {
        let s = &mut self.stats;
        if out.issued {
            s.instructions += 1;
            match Instr::decode(word) {
                Ok(Instr::Lw { .. }) => s.loads += 1,
                Ok(Instr::Sw { .. }) => s.stores += 1,
                _ => {}
            }
            s.morpho_instructions += (word >> 31) as u64;
        }
        let c = &mut s.stalls;
        match out.cause {
            Some(StallCause::Branch) => c.branch += 1,
            Some(StallCause::LoadUse) => c.load_use += 1,
            Some(StallCause::TwoCycle) => c.two_cycle += 1,
            Some(StallCause::DmaBusy) => c.dma_busy += 1,
            Some(StallCause::FbInterlock) => c.fb_interlock += 1,
            Some(StallCause::ArrayDrain) => c.array_drain += 1,
            Some(StallCause::Zclr) => c.zclr += 1,
            Some(StallCause::HaltDrain) => c.halt_drain += 1,
            Some(StallCause::None) | None => {}
        }
    }

    /// Test-only fault injection: from the start of cycle `at` on, the design has the bug
    /// `fault` (the TinyRISC's or, in every instance of its block, the module's).
    /// Simulation only: the exported Verilog is always the correct design.
    #[cfg(feature = "fault-injection")]
    pub fn inject(&mut self, fault: crate::fault::Fault, at: u64) {
        self.faults.push((at, fault));
    }

    /// The faults due at this cycle armed, and the injected panic.
    #[cfg(feature = "fault-injection")]
    fn arm_due(&mut self) {
        let (cycle, u) = (self.cycle, &mut *self.uut);
        self.faults.retain(|&(at, f)| {
            if cycle >= at {
                match f.block() {
                    "TinyRisc" => u.risc._faults.insert(f),
                    _ => crate::harness::arm(&mut u.rm, f),
                }
            }
            cycle < at
        });
        crate::harness::panic_if_due(self.panic_at, self.cycle);
    }

    /// Record every cycle's ports (see [`PORTS_IN`]) from now on.
    pub fn record_ports(&mut self) {
        self.ports = Some(Vec::new());
    }
    pub fn take_ports(&mut self) -> Vec<(Vec<u128>, Vec<u128>)> {
        self.ports.take().unwrap_or_default()
    }

    /// A fresh TinyRISC at `entry` (the next kernel chunk); the module, the memory and the
    /// cycle count carry on. Returns the old TinyRISC's counters.
    pub fn restart(&mut self, entry: u32) -> Result<RiscCounters, RtlError> {
        // With the clock low, so the new registers see no edge before the next cycle's.
        self.uut.clock.next = false.into();
        self.settle("restart")?;
        #[cfg(feature = "fault-injection")]
        let armed = self.uut.risc._faults;
        self.uut.risc = RtlTinyRisc::default();
        #[cfg(feature = "fault-injection")]
        {
            self.uut.risc._faults = armed;
        }
        self.uut.connect_all();
        self.uut.risc.pc.q.next = (entry as u64).into();
        self.settle("restart")?;
        Ok(std::mem::take(&mut self.stats))
    }

    /// Steps until halt or until `max_cycles` cycles have run in total.
    pub fn run(&mut self, max_cycles: u64) -> Result<(), SystemError> {
        while self.cycle < max_cycles && self.step()? {}
        Ok(())
    }

    // ---------------------------------------------------------------- waves --------------

    /// Streams the architectural VCD (§6 names, `morpho.risc` included) to `path`.
    pub fn trace_to(&mut self, path: &Path) -> Result<(), RtlError> {
        let out = Box::new(BufWriter::new(File::create(path)?));
        self.trace = Some(Wave::new(out)?);
        Ok(())
    }

    /// Writes the final state sample (time 10·N) and flushes the VCD.
    pub fn finish(&mut self) -> Result<(), RtlError> {
        if let Some(mut t) = self.trace.take() {
            let risc = self.risc_state();
            t.finish_start(self.cycle, Some(&risc), &self.uut.rm)?;
        }
        Ok(())
    }
}

impl Drop for RtlSystem {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

/// The values of [`PORTS_IN`] and [`PORTS_OUT`], in their order.
fn port_values(u: &MorphoSystem) -> (Vec<u128>, Vec<u128>) {
    let b = |v: bool| v as u128;
    let w = |v: Bits<32>| v.to_u64() as u128;
    let ins = vec![
        w(u.imem_rdata.val()),
        w(u.dmem_rdata.val()),
        w(u.mem_rdata.val()),
    ];
    let outs = vec![
        w(u.imem_addr.val()),
        w(u.dmem_addr.val()),
        b(u.dmem_re.val()),
        b(u.dmem_we.val()),
        w(u.dmem_wdata.val()),
        w(u.mem_addr.val()),
        b(u.mem_re.val()),
        b(u.mem_we.val()),
        w(u.mem_wdata.val()),
        b(u.halted.val()),
        b(u.trap.val()),
    ];
    (ins, outs)
}

fn is_dma_op(m: &MopCode) -> bool {
    matches!(m, MopCode::Ldctx | MopCode::Ldfb | MopCode::Stfb)
}

fn is_branch(word: u32) -> bool {
    matches!(Instr::decode(word), Ok(Instr::Branch { op, .. }) if matches!(op, Opc::Beq | Opc::Bne | Opc::Blt | Opc::Bge))
}
