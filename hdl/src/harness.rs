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
//! docs/architecture.md §6 (scope `morpho`, 1 ns, 10 ns per cycle) from the RTL state, so
//! the model's and the RTL's traces diff directly; [`RtlModule::dump_to`] writes rust-hdl's
//! full dump of every signal (two samples per cycle: clock low at 10t ns, high at 10t+5 ns,
//! the timing of `eda::Testbench`, so the Verilog simulators' dumps diff against it).

use crate::reconfigurable_module::ReconfigurableModule;
use crate::{export, ConfigError, RtlConfig};
use model::sim::state::{CellState, Command, DmaKind, DmaState, Status, ZCycle, ZRequest, ZWrite};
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

pub struct RtlModule {
    cfg: RtlConfig,
    uut: Box<ReconfigurableModule>,
    cycle: u64,
    last_z: ZCycle,
    trace: Option<Trace>,
    dump: Option<VCDProbe<BufWriter<File>>>,
    /// Fault to arm at the start of a cycle: (cycle, cell index, context XOR mask).
    #[cfg(feature = "fault-injection")]
    fault: Option<(u64, usize, u32)>,
    /// Faults to arm at the start of a cycle ([`RtlModule::inject`]).
    #[cfg(feature = "fault-injection")]
    faults: Vec<(u64, crate::fault::Fault)>,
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
        crate::fault::arm_due(&mut self.faults, self.cycle, &mut self.uut);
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
            dma_busy: u.dma_busy.val(),
            dma_set: u.dma_set.val() as u8,
            dma_is_fb: u.dma_is_fb.val(),
            array_busy: u.array_busy.val(),
            zclr_busy: u.zclr_busy.val(),
            rd_data: u.rd_data.val().to_u32(),
            mem_addr: addr,
            mem_we: we,
            mem_wdata: wdata,
        };
        self.last_z = self.zbuf_activity();
        if let Some(t) = &mut self.trace {
            t.sample(self.cycle, &self.uut, Some((cmd, &status, &self.last_z)))?;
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

    /// Like [`RtlModule::cycle`] with no command.
    pub fn idle(&mut self, mem: &mut dyn FnMut(u32, bool, u32) -> u32) -> Result<Status, RtlError> {
        self.cycle(&Command::default(), mem)
    }

    // ---------------------------------------------------------------- snapshots ----------

    /// Cell `8 * row + col`.
    pub fn cell(&self, i: usize) -> CellState {
        let c = &self.uut.array.cells[i % 64];
        let mut regs = [0u16; 16];
        for (r, d) in regs.iter_mut().zip(&c.regs) {
            *r = d.q.val().to_u16();
        }
        CellState {
            regs,
            out: c.out_reg.q.val().to_u32(),
            z: c.flag_z.q.val(),
            n: c.flag_n.q.val(),
            awake: !c.asleep.q.val(),
            tag: c.tag.q.val().to_u8(),
            ctx: c.ctx.q.val().to_u32(),
            fba: c.fba.q.val().to_u16(),
            fbb: c.fbb.q.val().to_u16(),
            dir: c.dir.q.val(),
        }
    }

    /// All cells, row-major (`8 * row + col`).
    pub fn cells(&self) -> [CellState; 64] {
        std::array::from_fn(|i| self.cell(i))
    }

    pub fn dma(&self) -> DmaState {
        let d = &self.uut.dma;
        let code = d.kind.q.val().to_u64();
        let kind = [DmaKind::Ldctx, DmaKind::Ldfb, DmaKind::Stfb]
            .into_iter()
            .find(|k| crate::dma::kind_code(*k) == code)
            .unwrap_or_default();
        let remaining = d.remaining.q.val().to_u32();
        DmaState {
            busy: remaining != 0,
            kind,
            fb_set: d.set.q.val() as u8,
            remaining,
        }
    }

    /// What the Z-buffer did in the last cycle run: the requests it had latched and the
    /// writes it committed at the end of that cycle.
    pub fn zcycle(&self) -> ZCycle {
        self.last_z
    }

    fn zbuf_activity(&self) -> ZCycle {
        let z = &self.uut.zbuf;
        let req = |v: bool, x: u16, y: u16, zz: u16, c: u32| {
            v.then_some(ZRequest {
                x,
                y,
                z: zz,
                colour: c,
            })
        };
        let r0 = req(
            z.req0_valid.q.val(),
            z.req0_x.q.val().to_u16(),
            z.req0_y.q.val().to_u16(),
            z.req0_z.q.val().to_u16(),
            z.req0_colour.q.val().to_u32(),
        );
        let r1 = req(
            z.req1_valid.q.val(),
            z.req1_x.q.val().to_u16(),
            z.req1_y.q.val().to_u16(),
            z.req1_z.q.val().to_u16(),
            z.req1_colour.q.val().to_u32(),
        );
        let w = |en: bool, addr: u32, r: Option<ZRequest>| match (en, r) {
            (true, Some(r)) => Some(ZWrite {
                addr,
                depth: r.z,
                colour: r.colour,
            }),
            _ => None,
        };
        ZCycle {
            req: [r0, r1],
            writes: [
                w(z.we0.val(), z.req0_addr.q.val().to_u32(), r0),
                w(z.we1.val(), z.req1_addr.q.val().to_u32(), r1),
            ],
        }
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
        self.trace = Some(Trace::create(path)?);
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
            t.sample(self.cycle, &self.uut, None)?;
            t.w.flush()?;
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

// ------------------------------------------------------------------------------------------
// Architectural VCD (docs/architecture.md §6)
// ------------------------------------------------------------------------------------------

/// One variable: its id, width and the last value written (`None` before the first).
struct Var {
    id: vcd::IdCode,
    width: u32,
    last: Option<u64>,
}

struct Trace {
    w: vcd::Writer<BufWriter<File>>,
    cycle: Var,
    cmd: Vec<Var>,
    status: Vec<Var>,
    cells: Vec<Vec<Var>>,
    dma: Vec<Var>,
    zreq: Vec<Var>,
    zw: Vec<Var>,
}

const CELL_VARS: [(&str, u32); 25] = [
    ("r0", 16),
    ("r1", 16),
    ("r2", 16),
    ("r3", 16),
    ("r4", 16),
    ("r5", 16),
    ("r6", 16),
    ("r7", 16),
    ("r8", 16),
    ("r9", 16),
    ("r10", 16),
    ("r11", 16),
    ("r12", 16),
    ("r13", 16),
    ("r14", 16),
    ("r15", 16),
    ("out", 32),
    ("z", 1),
    ("n", 1),
    ("awake", 1),
    ("tag", 4),
    ("ctx", 32),
    ("fba", 16),
    ("fbb", 16),
    ("dir", 1),
];
const CMD_VARS: [(&str, u32); 4] = [("valid", 1), ("instr", 32), ("rs", 32), ("rt", 32)];
const STATUS_VARS: [(&str, u32); 6] = [
    ("dma_busy", 1),
    ("dma_set", 1),
    ("dma_is_fb", 1),
    ("array_busy", 1),
    ("zclr_busy", 1),
    ("rd_data", 32),
];
const DMA_VARS: [(&str, u32); 4] = [("busy", 1), ("kind", 2), ("fb_set", 1), ("remaining", 32)];
/// Latched requests (state) and committed writes (per cycle), in the order of §6.
const ZREQ_VARS: [(&str, u32); 10] = [
    ("req0_valid", 1),
    ("req1_valid", 1),
    ("req0_x", 16),
    ("req0_y", 16),
    ("req0_z", 16),
    ("req0_colour", 24),
    ("req1_x", 16),
    ("req1_y", 16),
    ("req1_z", 16),
    ("req1_colour", 24),
];
const ZW_VARS: [(&str, u32); 8] = [
    ("w0_en", 1),
    ("w1_en", 1),
    ("w0_addr", 32),
    ("w1_addr", 32),
    ("w0_depth", 16),
    ("w1_depth", 16),
    ("w0_colour", 24),
    ("w1_colour", 24),
];

impl Trace {
    fn create(path: &Path) -> std::io::Result<Trace> {
        let mut w = vcd::Writer::new(BufWriter::new(File::create(path)?));
        w.timescale(1, vcd::TimescaleUnit::NS)?;
        w.add_module("morpho")?;
        let vars = |w: &mut vcd::Writer<_>, list: &[(&str, u32)]| -> std::io::Result<Vec<Var>> {
            list.iter()
                .map(|(name, width)| {
                    Ok(Var {
                        id: w.add_wire(*width, name)?,
                        width: *width,
                        last: None,
                    })
                })
                .collect()
        };
        let cycle = vars(&mut w, &[("cycle", 32)])?.remove(0);
        w.add_module("cmd")?;
        let cmd = vars(&mut w, &CMD_VARS)?;
        w.upscope()?;
        w.add_module("array")?;
        let mut cells = vec![];
        for i in 0..64 {
            w.add_module(&format!("rc_{}_{}", i / 8, i % 8))?;
            cells.push(vars(&mut w, &CELL_VARS)?);
            w.upscope()?;
        }
        w.upscope()?;
        w.add_module("dma")?;
        let dma = vars(&mut w, &DMA_VARS)?;
        w.upscope()?;
        w.add_module("zbuf")?;
        let zreq = vars(&mut w, &ZREQ_VARS)?;
        let zw = vars(&mut w, &ZW_VARS)?;
        w.upscope()?;
        w.add_module("status")?;
        let status = vars(&mut w, &STATUS_VARS)?;
        w.upscope()?;
        w.upscope()?;
        w.enddefinitions()?;
        Ok(Trace {
            w,
            cycle,
            cmd,
            status,
            cells,
            dma,
            zreq,
            zw,
        })
    }

    fn put(w: &mut vcd::Writer<BufWriter<File>>, v: &mut Var, value: u64) -> std::io::Result<()> {
        if v.last == Some(value) {
            return Ok(());
        }
        v.last = Some(value);
        if v.width == 1 {
            w.change_scalar(v.id, value & 1 == 1)
        } else {
            let bits = (0..v.width).rev().map(|b| {
                if (value >> b) & 1 == 1 {
                    vcd::Value::V1
                } else {
                    vcd::Value::V0
                }
            });
            w.change_vector(v.id, bits)
        }
    }

    fn put_all(
        w: &mut vcd::Writer<BufWriter<File>>,
        vars: &mut [Var],
        values: &[u64],
    ) -> std::io::Result<()> {
        for (v, x) in vars.iter_mut().zip(values) {
            Self::put(w, v, *x)?;
        }
        Ok(())
    }

    /// The sample at 10·`cycle`: state at the start of the cycle and, when the cycle was run
    /// (`per_cycle`), what happened during it (command, status, Z-buffer writes).
    fn sample(
        &mut self,
        cycle: u64,
        u: &ReconfigurableModule,
        per_cycle: Option<(&Command, &Status, &ZCycle)>,
    ) -> std::io::Result<()> {
        self.w.timestamp(10 * cycle)?;
        Self::put(&mut self.w, &mut self.cycle, cycle)?;
        for (i, vars) in self.cells.iter_mut().enumerate() {
            let c = &u.array.cells[i];
            let mut v: Vec<u64> = c.regs.iter().map(|r| r.q.val().to_u64()).collect();
            v.extend([
                c.out_reg.q.val().to_u64(),
                c.flag_z.q.val() as u64,
                c.flag_n.q.val() as u64,
                !c.asleep.q.val() as u64,
                c.tag.q.val().to_u64(),
                c.ctx.q.val().to_u64(),
                c.fba.q.val().to_u64(),
                c.fbb.q.val().to_u64(),
                c.dir.q.val() as u64,
            ]);
            Self::put_all(&mut self.w, vars, &v)?;
        }
        let d = &u.dma;
        let rem = d.remaining.q.val().to_u64();
        Self::put_all(
            &mut self.w,
            &mut self.dma,
            &[
                (rem != 0) as u64,
                d.kind.q.val().to_u64(),
                d.set.q.val() as u64,
                rem,
            ],
        )?;
        let z = &u.zbuf;
        let gate = |valid: bool, x: u64| if valid { x } else { 0 };
        let (v0, v1) = (z.req0_valid.q.val(), z.req1_valid.q.val());
        Self::put_all(
            &mut self.w,
            &mut self.zreq,
            &[
                v0 as u64,
                v1 as u64,
                gate(v0, z.req0_x.q.val().to_u64()),
                gate(v0, z.req0_y.q.val().to_u64()),
                gate(v0, z.req0_z.q.val().to_u64()),
                gate(v0, z.req0_colour.q.val().to_u64()),
                gate(v1, z.req1_x.q.val().to_u64()),
                gate(v1, z.req1_y.q.val().to_u64()),
                gate(v1, z.req1_z.q.val().to_u64()),
                gate(v1, z.req1_colour.q.val().to_u64()),
            ],
        )?;
        if let Some((cmd, st, zc)) = per_cycle {
            Self::put_all(
                &mut self.w,
                &mut self.cmd,
                &[
                    cmd.valid as u64,
                    cmd.instr as u64,
                    cmd.rs as u64,
                    cmd.rt as u64,
                ],
            )?;
            Self::put_all(
                &mut self.w,
                &mut self.status,
                &[
                    st.dma_busy as u64,
                    st.dma_set as u64,
                    st.dma_is_fb as u64,
                    st.array_busy as u64,
                    st.zclr_busy as u64,
                    st.rd_data as u64,
                ],
            )?;
            let wr = |i: usize| zc.writes[i].unwrap_or_default();
            let (w0, w1) = (wr(0), wr(1));
            Self::put_all(
                &mut self.w,
                &mut self.zw,
                &[
                    zc.writes[0].is_some() as u64,
                    zc.writes[1].is_some() as u64,
                    w0.addr as u64,
                    w1.addr as u64,
                    w0.depth as u64,
                    w1.depth as u64,
                    w0.colour as u64,
                    w1.colour as u64,
                ],
            )?;
        }
        Ok(())
    }
}
