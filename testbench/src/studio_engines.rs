//! The RTL engines `morpho studio` plugs in (the studio crate cannot depend on this one):
//! the render kernel on the RTL or in lockstep, and the array view's machines — the RTL
//! module driven by the model's TinyRISC ([`RtlArray`], its cells read back from the
//! registers) and the model and the RTL in per-cycle lockstep ([`LockstepArray`], whose
//! divergence is the lockstep's own [`Divergence`] report). An [`RtlSetup`] (a test arms a
//! fault) applies to every RTL built.

use crate::drive::{self, Driver, Fault};
use crate::lockstep::{Divergence, Lockstep, RtlSetup, WaveOptions};
use crate::render_lockstep::LockstepEngine;
use crate::render_rtl::RtlEngine;
use hdl::harness::RtlModule;
use kernels::engine::{EngineSetup, KernelEngine};
use kernels::{Engine, KernelError};
use model::sim::state::{CellState, Command, DmaState, Status, ZCycle};
use model::sim::{Config, Memory, TinyRisc};
use std::io::Write;
use std::path::PathBuf;
use studio::machine::{ArrayMachine, DivergenceReport};
use studio::ArraySetup;

/// The RTL and lockstep engines; divergence VCDs of renders go to `waves`.
#[derive(Clone, Default)]
pub struct StudioEngines {
    /// Runs on every RTL module after reset (tests arm faults with it).
    pub rtl_setup: Option<RtlSetup>,
    /// Where a lockstep render's divergence VCDs go (none: not written).
    pub waves: Option<WaveOptions>,
}

impl StudioEngines {
    /// As `morpho studio` runs them: divergence VCDs of renders in `waves/`.
    pub fn cli() -> StudioEngines {
        StudioEngines {
            rtl_setup: None,
            waves: Some(WaveOptions {
                dir: PathBuf::from("waves"),
                name: "studio".into(),
                window: 200,
            }),
        }
    }
}

impl studio::EngineProvider for StudioEngines {
    fn build(
        &self,
        engine: Engine,
        setup: &EngineSetup,
    ) -> Result<Box<dyn KernelEngine>, KernelError> {
        match engine {
            Engine::Rtl => {
                let mut e = RtlEngine::new(setup)?;
                if let Some(s) = &self.rtl_setup {
                    s(e.driver_mut().rtl_mut());
                }
                Ok(Box::new(e))
            }
            Engine::Lockstep => Ok(Box::new(LockstepEngine::new(
                setup,
                self.rtl_setup.clone(),
                self.waves.clone(),
            )?)),
            e => Err(KernelError::NotAvailable(format!(
                "engine {e:?}: not an RTL engine"
            ))),
        }
    }

    fn array(&self, engine: Engine, setup: &ArraySetup) -> Result<Box<dyn ArrayMachine>, String> {
        match engine {
            Engine::Rtl => Ok(Box::new(RtlArray::new(setup, self.rtl_setup.as_ref())?)),
            Engine::Lockstep => Ok(Box::new(LockstepArray::new(
                setup,
                self.rtl_setup.as_ref(),
            )?)),
            e => Err(format!("engine {e:?}: not an RTL engine")),
        }
    }
}

/// Writes the kernel's first chunk (if any) into `mem`.
fn load_chunk(setup: &ArraySetup, mem: &mut Memory) -> Result<(), String> {
    let Some((base, data)) = setup.chunk else {
        return Ok(());
    };
    if (0u32..)
        .zip(data)
        .all(|(k, w)| mem.set(base.wrapping_add(k), *w))
    {
        Ok(())
    } else {
        Err(format!(
            "chunk of {} words at {base:#x} does not fit the memory ({} words)",
            data.len(),
            mem.len()
        ))
    }
}

/// The RTL module driven by the model's TinyRISC, one cycle at a time.
pub struct RtlArray {
    rtl: RtlModule,
    drv: Driver,
    cfg: Config,
    last_cmd: Command,
    last_issued: bool,
}

impl RtlArray {
    pub fn new(setup: &ArraySetup, rtl_setup: Option<&RtlSetup>) -> Result<RtlArray, String> {
        setup.cfg.validate().map_err(|e| e.to_string())?;
        let mut rtl = RtlModule::new(drive::rtl_config(setup.cfg)?).map_err(|e| e.to_string())?;
        if let Some(s) = rtl_setup {
            s(&mut rtl);
        }
        let mut drv = Driver::new(setup.image, setup.cfg.mem_words)?;
        load_chunk(setup, &mut drv.mem)?;
        Ok(RtlArray {
            rtl,
            drv,
            cfg: *setup.cfg,
            last_cmd: Command::default(),
            last_issued: true,
        })
    }
}

impl ArrayMachine for RtlArray {
    fn engine(&self) -> &'static str {
        "rtl"
    }
    fn cycle(&self) -> u64 {
        self.drv.cycle()
    }
    fn halted(&self) -> bool {
        self.drv.risc.halted()
    }
    fn step(&mut self) -> Result<Option<DivergenceReport>, String> {
        let (cycle, pc) = (self.drv.cycle(), self.drv.risc.pc);
        let beat = self.drv.step(&mut self.rtl).map_err(|f| match f {
            Fault::Risc(e) => format!("cycle {cycle}, pc {pc:#x}: {e:?}"),
            Fault::Module(e) => format!("cycle {cycle}: RTL: {e}"),
            Fault::Memory { addr, write } => format!(
                "cycle {cycle}: {} at address {addr:#x} outside memory",
                if write { "DMA write" } else { "DMA read" }
            ),
        })?;
        self.last_cmd = beat.cmd;
        self.last_issued = beat.issued;
        Ok(None)
    }
    fn risc(&self) -> &TinyRisc {
        &self.drv.risc
    }
    fn memory(&self) -> &Memory {
        &self.drv.mem
    }
    fn config(&self) -> &Config {
        &self.cfg
    }
    fn last_command(&self) -> Command {
        self.last_cmd
    }
    fn last_stall(&self) -> Option<bool> {
        None
    }
    fn cells(&self) -> [CellState; 64] {
        self.rtl.cells()
    }
    fn dma(&self) -> DmaState {
        self.rtl.dma()
    }
    fn status(&self) -> Status {
        self.rtl.status()
    }
    fn zcycle(&self) -> ZCycle {
        self.rtl.zcycle()
    }
    fn z_colours(&self) -> Vec<u32> {
        self.rtl.zbuffer().iter().map(|e| e.1).collect()
    }
    fn fb_bank(&self, set: usize, bank: usize) -> Vec<u16> {
        self.rtl.fb_bank(set, bank)
    }
    fn open_vcd(&mut self, w: Box<dyn Write>) -> Result<(), String> {
        self.rtl.trace_into(w).map_err(|e| e.to_string())
    }
}

/// The model and the RTL in per-cycle lockstep; the state shown is the model's, with the
/// cells whose RTL state differs.
pub struct LockstepArray {
    ls: Lockstep,
}

impl LockstepArray {
    pub fn new(setup: &ArraySetup, rtl_setup: Option<&RtlSetup>) -> Result<LockstepArray, String> {
        let mut ls = Lockstep::new(setup.image, setup.cfg, rtl_setup).map_err(|e| e.to_string())?;
        load_chunk(setup, ls.memory_mut())?;
        Ok(LockstepArray { ls })
    }
}

/// The lockstep's divergence as the studio shows it (its fields and its report text).
pub fn divergence_report(d: &Divergence) -> DivergenceReport {
    DivergenceReport {
        cycle: d.cycle,
        pc: d.pc,
        block: d.block.to_string(),
        cell: d.cell,
        signal: d.signal.clone(),
        model: d.model,
        rtl: d.rtl,
        text: d.to_string(),
        failed: d.failure.is_some(),
    }
}

impl ArrayMachine for LockstepArray {
    fn engine(&self) -> &'static str {
        "lockstep"
    }
    fn cycle(&self) -> u64 {
        self.ls.cycle()
    }
    fn halted(&self) -> bool {
        self.ls.halted()
    }
    fn step(&mut self) -> Result<Option<DivergenceReport>, String> {
        let d = self.ls.step(true).map_err(|e| e.to_string())?;
        Ok(d.as_ref().map(divergence_report))
    }
    fn risc(&self) -> &TinyRisc {
        self.ls.risc()
    }
    fn memory(&self) -> &Memory {
        self.ls.memory()
    }
    fn config(&self) -> &Config {
        self.ls.config()
    }
    fn last_command(&self) -> Command {
        self.ls.last_command()
    }
    fn last_stall(&self) -> Option<bool> {
        None
    }
    fn cells(&self) -> [CellState; 64] {
        std::array::from_fn(|i| self.ls.model().cell(i))
    }
    fn dma(&self) -> DmaState {
        self.ls.model().dma()
    }
    fn status(&self) -> Status {
        self.ls.model().last_status()
    }
    fn zcycle(&self) -> ZCycle {
        self.ls.model().last_zcycle()
    }
    fn z_colours(&self) -> Vec<u32> {
        self.ls.model().zbuf().colours().to_vec()
    }
    fn fb_bank(&self, set: usize, bank: usize) -> Vec<u16> {
        self.ls.model().fb().bank(set, bank).to_vec()
    }
    fn open_vcd(&mut self, w: Box<dyn Write>) -> Result<(), String> {
        self.ls.trace_model_into(w).map_err(|e| e.to_string())
    }
    /// The cells whose RTL state (read back from its registers) differs from the model's.
    fn extra(&self) -> serde_json::Value {
        let differ: Vec<usize> = (0..64)
            .filter(|&i| self.ls.model().cell(i) != self.ls.rtl().cell(i))
            .collect();
        serde_json::json!({ "rtl_cells_differ": differ })
    }
}
