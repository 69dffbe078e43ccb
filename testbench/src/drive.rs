//! The one cycle loop in which the model's TinyRISC drives a module: start-of-cycle status
//! → `TinyRisc::begin_cycle` → the module's cycle with the command beat and the external
//! memory → `TinyRisc::end_cycle` (docs/architecture.md §4.1). [`Driver`] holds the TinyRISC
//! and the memory; a [`Driven`] module is the RTL ([`RtlModule`]), the model's [`Module`], or
//! both at once (lockstep). `morpho run --engine rtl` (`render_rtl`), lockstep, the three-way
//! check's stimulus recording and `morpho bench`'s all step through [`Driver::step`].

use hdl::harness::{RtlError, RtlModule};
use hdl::RtlConfig;
use model::image::MemoryImage;
use model::sim::state::{Command, Status};
use model::sim::{
    Config, Counters, MemPort, Memory, Module, ModuleError, ModuleStats, Outcome, RiscCounters,
    RiscError, RunReport, TinyRisc,
};

/// A module the TinyRISC drives for one cycle at a time.
pub trait Driven {
    type Error;
    /// The status at the start of the cycle, before its command: the registered busy flags
    /// the TinyRISC's stall rules read.
    fn pre_status(&self) -> Status;
    /// One cycle with `cmd` on the command bus, the DMA's accesses served by `port`.
    fn drive(&mut self, cmd: &Command, port: &mut Port) -> Result<Status, Self::Error>;
}

impl Driven for RtlModule {
    type Error = RtlError;
    /// The registered outputs as [`RtlModule::status`] reads them; the per-cycle ones
    /// (`rd_data` and the memory port) are 0 before the cycle runs.
    fn pre_status(&self) -> Status {
        Status {
            rd_data: 0,
            mem_addr: 0,
            mem_we: false,
            mem_wdata: 0,
            ..self.status()
        }
    }
    fn drive(&mut self, cmd: &Command, port: &mut Port) -> Result<Status, RtlError> {
        self.cycle(cmd, &mut |addr, we, wdata| port.serve(addr, we, wdata))
    }
}

impl Driven for Module {
    type Error = ModuleError;
    fn pre_status(&self) -> Status {
        self.status()
    }
    fn drive(&mut self, cmd: &Command, port: &mut Port) -> Result<Status, ModuleError> {
        self.cycle(cmd, port)
    }
}

/// The external memory as one cycle's DMA sees it: notes the read (for stimulus recording)
/// and the first access outside memory (the RTL's port cannot fail, so the driver reports it).
pub struct Port<'a> {
    mem: &'a mut Memory,
    read: Option<(u32, u32)>,
    bad: Option<(u32, bool)>,
}

impl Port<'_> {
    /// The memory as at the start of the cycle (lockstep serves the RTL's read from it
    /// without making its write).
    pub fn memory(&self) -> &Memory {
        self.mem
    }

    /// The RTL harness's `mem(addr, we, wdata)`: a write is made, a read returns the word.
    pub fn serve(&mut self, addr: u32, we: bool, wdata: u32) -> u32 {
        if we {
            self.write(addr, wdata);
            0
        } else {
            self.read(addr).unwrap_or(0)
        }
    }
}

impl MemPort for Port<'_> {
    fn read(&mut self, addr: u32) -> Option<u32> {
        let v = self.mem.get(addr);
        self.read = Some((addr, v.unwrap_or(0)));
        if v.is_none() {
            self.bad.get_or_insert((addr, false));
        }
        v
    }
    fn write(&mut self, addr: u32, value: u32) -> bool {
        let ok = self.mem.set(addr, value);
        if !ok {
            self.bad.get_or_insert((addr, true));
        }
        ok
    }
}

/// What one cycle put on the module's inputs and got from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Beat {
    /// The start-of-cycle status the TinyRISC saw.
    pub pre: Status,
    pub cmd: Command,
    /// An instruction issued this cycle (else stall, bubble or a later cycle of one).
    pub issued: bool,
    /// The module's outputs in the cycle.
    pub status: Status,
    /// The DMA's read (address, word; 0 outside memory).
    pub read: Option<(u32, u32)>,
}

impl Beat {
    /// The `mem_rdata` input of the cycle: the word read, 0 when the DMA did not read.
    pub fn rdata(&self) -> u32 {
        self.read.map_or(0, |r| r.1)
    }
}

/// Why a cycle failed (the cycle and the TinyRISC are as at its start).
#[derive(Debug)]
pub enum Fault<E> {
    Risc(RiscError),
    Module(E),
    /// A DMA access outside memory the module did not report itself.
    Memory {
        addr: u32,
        write: bool,
    },
}

/// The model's TinyRISC and the external memory.
pub struct Driver {
    pub risc: TinyRisc,
    pub mem: Memory,
    entry: u32,
    cycle: u64,
}

impl Driver {
    /// `image` loaded into a memory of `mem_words`, the TinyRISC at its entry.
    pub fn new(image: &MemoryImage, mem_words: usize) -> Result<Driver, String> {
        let mut mem = Memory::new(mem_words);
        mem.load(image).map_err(|(addr, len)| {
            format!(
                "image segment at {addr:#x} ({len} words) does not fit a memory of {mem_words} words"
            )
        })?;
        Ok(Driver {
            risc: TinyRisc::new(image.entry),
            mem,
            entry: image.entry,
            cycle: 0,
        })
    }

    /// Cycles run (over all restarts).
    pub fn cycle(&self) -> u64 {
        self.cycle
    }

    /// Not halted and under `max_cycles` cycles.
    pub fn running(&self, max_cycles: u64) -> bool {
        !self.risc.halted() && self.cycle < max_cycles
    }

    /// A fresh TinyRISC at the image's entry (returning the old one); the memory and the
    /// cycle count carry on.
    pub fn restart(&mut self) -> TinyRisc {
        std::mem::replace(&mut self.risc, TinyRisc::new(self.entry))
    }

    /// One cycle of `module`. On a fault nothing of the cycle is committed on the TinyRISC's
    /// side (the module may have run it).
    pub fn step<D: Driven + ?Sized>(&mut self, module: &mut D) -> Result<Beat, Fault<D::Error>> {
        let pre = module.pre_status();
        let issue = self
            .risc
            .begin_cycle(&pre, &self.mem)
            .map_err(Fault::Risc)?;
        let mut port = Port {
            mem: &mut self.mem,
            read: None,
            bad: None,
        };
        let status = module.drive(&issue.cmd, &mut port).map_err(Fault::Module)?;
        let (read, bad) = (port.read, port.bad);
        if let Some((addr, write)) = bad {
            return Err(Fault::Memory { addr, write });
        }
        self.risc.end_cycle(&issue, &status, &mut self.mem);
        self.cycle += 1;
        Ok(Beat {
            pre,
            cmd: issue.cmd,
            issued: issue.issued,
            status,
            read,
        })
    }

    /// The run so far in the model's report format (`morpho run`), with the TinyRISC's
    /// counters `risc` (summed over restarts) and the module's `module`; `interrupted`: a
    /// poll hook stopped it.
    pub fn report(
        &self,
        interrupted: bool,
        max_cycles: u64,
        risc: RiscCounters,
        module: ModuleStats,
    ) -> RunReport {
        let r = &self.risc;
        RunReport {
            outcome: if r.halted() {
                Outcome::Halted
            } else if interrupted {
                Outcome::Interrupted
            } else {
                Outcome::CycleLimit
            },
            cycles: self.cycle,
            max_cycles,
            pc: r.pc,
            regs: *r.regs(),
            counters: Counters { risc, module },
        }
    }

    /// Steps `module` until halt or `max_cycles` cycles, returning every cycle's beat.
    pub fn record<D: Driven + ?Sized>(
        &mut self,
        module: &mut D,
        max_cycles: u64,
    ) -> Result<Vec<Beat>, Fault<D::Error>> {
        let mut beats = Vec::with_capacity(max_cycles.min(1 << 20) as usize);
        while self.running(max_cycles) {
            beats.push(self.step(module)?);
        }
        Ok(beats)
    }
}

/// The RTL configuration matching a model configuration (the RTL has 64 contexts per set),
/// with its evaluation shortcuts as `cfg.rtl_eval_shortcuts` says.
pub fn rtl_config(cfg: &Config) -> Result<RtlConfig, String> {
    if cfg.cm_depth != 64 {
        return Err(format!(
            "the RTL has 64 contexts per set; context-memory depth {} runs on the model only",
            cfg.cm_depth
        ));
    }
    Ok(RtlConfig {
        zbuf_width: cfg.z_width as usize,
        zbuf_height: cfg.z_height as usize,
        fb_depth: cfg.fb_depth,
        arch: cfg.arch,
        eval_shortcuts: cfg.rtl_eval_shortcuts,
    })
}
