//! VCD output with the shared hierarchical names of architecture.md §6: scope `morpho`,
//! timescale 1 ns, one cycle = 10 ns. At time `10·t` the state signals hold the state at the
//! start of cycle `t`, and the per-cycle signals (`risc.stall`, `cmd.*`, `status.*`,
//! `zbuf.w*`) what happens during cycle `t`. Only changes are written; the file is streamed.

use super::module::Module;
use super::state::{Command, Status, ZCycle, ZRequest};
use super::tiny_risc::TinyRisc;
use std::io::{self, Write};
use vcd::{IdCode, TimescaleUnit, Writer};

struct Sig {
    id: IdCode,
    width: u32,
    last: Option<u64>,
}

/// Signal handles (indices into `Wave::sigs`).
#[derive(Default)]
struct Ids {
    cycle: usize,
    pc: usize,
    r: [usize; 16],
    stall: usize,
    cmd: [usize; 4],
    /// Per cell: r0..r15, out, z, n, awake, tag, ctx, fba, fbb, dir.
    cell: Vec<[usize; 25]>,
    dma: [usize; 4],
    /// req{p}_valid, x, y, z, colour for p = 0, 1.
    req: [[usize; 5]; 2],
    /// w{p}_en, addr, depth, colour.
    w: [[usize; 4]; 2],
    status: [usize; 6],
}

/// A streaming VCD writer for one run.
pub struct Wave {
    w: Writer<Box<dyn Write>>,
    sigs: Vec<Sig>,
    ids: Ids,
    time: Option<u64>,
}

impl Wave {
    /// Write the header (all scopes and variables).
    pub fn new(out: Box<dyn Write>) -> io::Result<Wave> {
        let mut w = Writer::new(out);
        w.version("morpho model")?;
        w.timescale(1, TimescaleUnit::NS)?;
        let mut sigs: Vec<Sig> = Vec::with_capacity(1800);
        let mut add =
            |w: &mut Writer<Box<dyn Write>>, width: u32, name: &str| -> io::Result<usize> {
                let id = w.add_wire(width, name)?;
                sigs.push(Sig {
                    id,
                    width,
                    last: None,
                });
                Ok(sigs.len() - 1)
            };
        let mut ids = Ids::default();
        w.add_module("morpho")?;
        ids.cycle = add(&mut w, 32, "cycle")?;

        w.add_module("risc")?;
        ids.pc = add(&mut w, 32, "pc")?;
        for k in 1..16 {
            ids.r[k] = add(&mut w, 32, &format!("r{k}"))?;
        }
        ids.stall = add(&mut w, 1, "stall")?;
        w.upscope()?;

        w.add_module("cmd")?;
        for (k, (name, width)) in [("valid", 1), ("instr", 32), ("rs", 32), ("rt", 32)]
            .into_iter()
            .enumerate()
        {
            ids.cmd[k] = add(&mut w, width, name)?;
        }
        w.upscope()?;

        w.add_module("array")?;
        for i in 0..64 {
            w.add_module(&format!("rc_{}_{}", i / 8, i % 8))?;
            let mut c = [0usize; 25];
            for (k, slot) in c.iter_mut().enumerate().take(16) {
                *slot = add(&mut w, 16, &format!("r{k}"))?;
            }
            let rest: [(&str, u32); 9] = [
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
            for (k, (name, width)) in rest.into_iter().enumerate() {
                c[16 + k] = add(&mut w, width, name)?;
            }
            ids.cell.push(c);
            w.upscope()?;
        }
        w.upscope()?;

        w.add_module("dma")?;
        for (k, (name, width)) in [("busy", 1), ("kind", 2), ("fb_set", 1), ("remaining", 32)]
            .into_iter()
            .enumerate()
        {
            ids.dma[k] = add(&mut w, width, name)?;
        }
        w.upscope()?;

        w.add_module("zbuf")?;
        for p in 0..2 {
            ids.req[p][0] = add(&mut w, 1, &format!("req{p}_valid"))?;
        }
        for p in 0..2 {
            for (k, (name, width)) in [("x", 16), ("y", 16), ("z", 16), ("colour", 24)]
                .into_iter()
                .enumerate()
            {
                ids.req[p][1 + k] = add(&mut w, width, &format!("req{p}_{name}"))?;
            }
        }
        for p in 0..2 {
            ids.w[p][0] = add(&mut w, 1, &format!("w{p}_en"))?;
        }
        for (k, (name, width)) in [("addr", 32), ("depth", 16), ("colour", 24)]
            .into_iter()
            .enumerate()
        {
            for p in 0..2 {
                ids.w[p][1 + k] = add(&mut w, width, &format!("w{p}_{name}"))?;
            }
        }
        w.upscope()?;

        w.add_module("status")?;
        for (k, (name, width)) in [
            ("dma_busy", 1),
            ("dma_set", 1),
            ("dma_is_fb", 1),
            ("array_busy", 1),
            ("zclr_busy", 1),
            ("rd_data", 32),
        ]
        .into_iter()
        .enumerate()
        {
            ids.status[k] = add(&mut w, width, name)?;
        }
        w.upscope()?;

        w.upscope()?;
        w.enddefinitions()?;
        Ok(Wave {
            w,
            sigs,
            ids,
            time: None,
        })
    }

    fn set(&mut self, k: usize, v: u64) -> io::Result<()> {
        let s = &mut self.sigs[k];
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

    fn stamp(&mut self, cycle: u64) -> io::Result<()> {
        let t = 10 * cycle;
        if self.time != Some(t) {
            self.time = Some(t);
            self.w.timestamp(t)?;
        }
        Ok(())
    }

    /// State at the start of cycle `cycle`.
    #[allow(clippy::needless_range_loop)]
    pub fn sample_state(&mut self, cycle: u64, risc: &TinyRisc, m: &Module) -> io::Result<()> {
        self.stamp(cycle)?;
        self.set(self.ids.cycle, cycle)?;
        self.set(self.ids.pc, risc.pc as u64)?;
        for k in 1..16 {
            self.set(self.ids.r[k], risc.reg(k as u8) as u64)?;
        }
        for i in 0..64 {
            let c = m.cell(i);
            let ids = self.ids.cell[i];
            for k in 0..16 {
                self.set(ids[k], c.regs[k] as u64)?;
            }
            let vals = [
                c.out as u64,
                c.z as u64,
                c.n as u64,
                c.awake as u64,
                c.tag as u64,
                c.ctx as u64,
                c.fba as u64,
                c.fbb as u64,
                c.dir as u64,
            ];
            for (k, v) in vals.into_iter().enumerate() {
                self.set(ids[16 + k], v)?;
            }
        }
        let d = m.dma();
        let dv = [
            d.busy as u64,
            d.kind as u64,
            d.fb_set as u64,
            d.remaining as u64,
        ];
        for (k, v) in dv.into_iter().enumerate() {
            self.set(self.ids.dma[k], v)?;
        }
        let req = m.z_pending();
        for (p, r) in req.iter().enumerate() {
            let r: ZRequest = r.unwrap_or_default();
            let vals = [
                req[p].is_some() as u64,
                r.x as u64,
                r.y as u64,
                r.z as u64,
                r.colour as u64,
            ];
            for (k, v) in vals.into_iter().enumerate() {
                self.set(self.ids.req[p][k], v)?;
            }
        }
        Ok(())
    }

    /// What happens during the cycle just sampled by [`Wave::sample_state`].
    pub fn sample_cycle(
        &mut self,
        cmd: &Command,
        stall: bool,
        st: &Status,
        z: &ZCycle,
    ) -> io::Result<()> {
        self.set(self.ids.stall, stall as u64)?;
        let cv = [
            cmd.valid as u64,
            cmd.instr as u64,
            cmd.rs as u64,
            cmd.rt as u64,
        ];
        for (k, v) in cv.into_iter().enumerate() {
            self.set(self.ids.cmd[k], v)?;
        }
        for p in 0..2 {
            let w = z.writes[p].unwrap_or_default();
            let vals = [
                z.writes[p].is_some() as u64,
                w.addr as u64,
                w.depth as u64,
                w.colour as u64,
            ];
            for (k, v) in vals.into_iter().enumerate() {
                self.set(self.ids.w[p][k], v)?;
            }
        }
        let sv = [
            st.dma_busy as u64,
            st.dma_set as u64,
            st.dma_is_fb as u64,
            st.array_busy as u64,
            st.zclr_busy as u64,
            st.rd_data as u64,
        ];
        for (k, v) in sv.into_iter().enumerate() {
            self.set(self.ids.status[k], v)?;
        }
        Ok(())
    }

    /// Final sample: the state after the last cycle (time `10·cycles`), then flush.
    pub fn finish(&mut self, cycles: u64, risc: &TinyRisc, m: &Module) -> io::Result<()> {
        self.sample_state(cycles, risc, m)?;
        if self.sigs[self.ids.stall].last.is_none() {
            // No cycle ran: give the per-cycle signals their idle values.
            self.sample_cycle(&Command::default(), false, &m.status(), &ZCycle::default())?;
        }
        self.w.flush()
    }
}
