//! Verilog export of the whole system, [`MorphoSystem`] (TinyRISC + module; top module
//! `top`, memory as ports), and its tool checks: the same design checks, module merging
//! and Yosys / Verilator / Icarus runs as [`crate::export`] does for the module alone, and
//! [`replay_system`]: a program run on the rust-hdl system, the memory's answers replayed
//! into the Verilog under Icarus or Verilator, every output port compared every cycle.
//!
//! The exported TinyRISC resets to pc 0 (its pc register's initial value): a synthesis
//! user's program starts at word 0 (where `morpho asm` puts the entry unless told
//! otherwise); the simulation harness ([`crate::system_harness::RtlSystem`]) sets the pc
//! register to the image's entry instead.

use crate::export::{check_verilog, CheckReport, ExportError};
use crate::morpho_system::MorphoSystem;
use crate::system_harness::{RtlSystem, PORTS_IN, PORTS_OUT};
use crate::verilog_dedup;
use crate::RtlConfig;
use model::image::MemoryImage;
use rust_hdl::prelude::*;
use std::path::Path;

/// The pc the exported TinyRISC starts at after reset.
pub const RESET_PC: u32 = 0;

/// The system for `cfg`, connected (ready to simulate or export).
pub fn build_system(cfg: &RtlConfig) -> Result<Box<MorphoSystem>, crate::ConfigError> {
    cfg.validate()?;
    let mut uut = Box::new(MorphoSystem::new(cfg));
    uut.connect_all();
    Ok(uut)
}

/// The comment the system's Verilog starts with: what it is, its ports, its reset pc.
fn header(cfg: &RtlConfig) -> String {
    format!(
        "// MorphoSys: TinyRISC + reconfigurable module (8x8 RC array, context memory, frame\n\
         // buffer {fb} entries per bank, DMA, Z-buffer {w}x{h}), exported by morpho from rust-hdl.\n\
         // Top module `top`; the external memory is outside the design, on three ports:\n\
         //   imem_* instruction fetch, dmem_* lw/sw, mem_* the DMA (reads combinational,\n\
         //   from the memory as at the start of the cycle; writes at its end, a DMA write\n\
         //   winning over a sw to the same word).\n\
         // RESET PC: the TinyRISC starts at pc {RESET_PC:#x} (its pc register's initial value);\n\
         //   load the program with its entry at word {RESET_PC}. `halted` rises after `halt`,\n\
         //   `trap` after an illegal instruction.\n",
        fb = cfg.fb_depth,
        w = cfg.zbuf_width,
        h = cfg.zbuf_height,
    )
}

/// Verilog of the whole system for `cfg` (top module `top`; the TinyRISC resets to
/// [`RESET_PC`], as its header comment says).
pub fn export_system_verilog(cfg: &RtlConfig) -> Result<String, ExportError> {
    let uut = build_system(cfg)?;
    check_all(&*uut).map_err(|e| ExportError::Check(format!("{e:?}")))?;
    let body = verilog_dedup::dedup_modules(&crate::verilog_clocks::direct_clocks(
        &generate_verilog_unchecked(&*uut),
    ));
    Ok(header(cfg) + &body)
}

/// The module's waivers; no `UNOPTFLAT`: the TinyRISC's command depends on the module's
/// registered status and the module's `rd_data` on the command, and the blocks that read
/// them are written so that Verilator sees no loop between blocks (the DMA's status and
/// port in statements of their own, the TinyRISC's `rd_data` write in `RdWrite`); the
/// lint fails if one comes back (it would cost Verilator's speed, and Verilator 5.006
/// scheduled such a loop wrongly, docs/performance.md).
pub const SYSTEM_LINT_WAIVERS: &str = crate::export::LINT_WAIVERS;

/// Writes the system's Verilog for `cfg` to `path` and runs Yosys, Verilator lint and
/// Icarus on it.
pub fn export_system_and_check(path: &Path, cfg: &RtlConfig) -> Result<CheckReport, ExportError> {
    check_verilog(path, &export_system_verilog(cfg)?, SYSTEM_LINT_WAIVERS)
}

/// The sample kernel (kernels/asm/sample.s and .ctx, entry 0): what `--check` replays.
pub fn sample_image() -> Result<MemoryImage, String> {
    use model::asm::{build_kernel, KernelOptions, Source};
    let src = |n, t| Some(Source::new(n, t));
    build_kernel(
        src("sample.s", include_str!("../../kernels/asm/sample.s")),
        src("sample.ctx", include_str!("../../kernels/asm/sample.ctx")),
        &KernelOptions::default(),
    )
    .map(|k| k.image)
    .map_err(|e| format!("sample kernel: {e:?}"))
}

/// The simulator of a [`replay_system`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simulator {
    Icarus,
    /// With `extra` arguments after `-fno-gate` (Debian's 5.006 miscompiles rust-hdl
    /// exports with gate optimisation).
    Verilator(&'static [&'static str]),
}

/// What [`replay_system`] compared.
#[derive(Clone, Debug)]
pub struct Replay {
    pub cycles: usize,
    pub build_time: std::time::Duration,
    pub run_time: std::time::Duration,
}

/// Runs `image` (entry [`RESET_PC`]) on the rust-hdl system for `cfg` until halt (at most
/// `max_cycles`), replays the memory's answers each cycle into the Verilog at `verilog`
/// under `sim` (build in `dir`) and compares every output port ([`PORTS_OUT`]) every cycle.
pub fn replay_system(
    verilog: &Path,
    cfg: &RtlConfig,
    image: &MemoryImage,
    mem_words: usize,
    max_cycles: u64,
    sim: Simulator,
    dir: &Path,
) -> Result<Replay, ExportError> {
    let fail = |m: String| ExportError::Check(format!("replay: {m}"));
    if image.entry != RESET_PC {
        return Err(fail(format!(
            "the image's entry is {:#x}; the Verilog starts at pc {RESET_PC:#x}",
            image.entry
        )));
    }
    let mut sys = RtlSystem::new(*cfg, image, mem_words).map_err(fail)?;
    sys.record_ports();
    sys.run(max_cycles).map_err(|e| fail(e.to_string()))?;
    if !sys.halted() {
        return Err(fail(format!("no halt within {max_cycles} cycles")));
    }
    let (vectors, expected): (Vec<_>, Vec<_>) = sys.take_ports().into_iter().unzip();
    let mut tb = eda::Testbench::new("top", "clock").without_vcd();
    for (n, w) in PORTS_IN {
        tb = tb.input(n, w);
    }
    for (n, w) in PORTS_OUT {
        tb = tb.output(n, w);
    }
    tb.sample_before_edge = true;
    let run = match sim {
        Simulator::Icarus => eda::run_icarus_sim(&[verilog], &tb, &vectors, dir)?,
        Simulator::Verilator(extra) => {
            let mut args = vec!["-fno-gate"];
            args.extend_from_slice(extra);
            eda::run_verilator_sim(&[verilog], &tb, &vectors, dir, &args)?
        }
    };
    if run.outputs.len() != expected.len() {
        return Err(fail(format!(
            "{} cycles simulated, {} expected",
            run.outputs.len(),
            expected.len()
        )));
    }
    for (c, (got, want)) in run.outputs.iter().zip(&expected).enumerate() {
        if got != want {
            let diff: Vec<String> = PORTS_OUT
                .iter()
                .zip(got.iter().zip(want))
                .filter(|(_, (g, w))| g != w)
                .map(|((n, _), (g, w))| format!("{n}: Verilog {g:#x}, rust-hdl {w:#x}"))
                .collect();
            return Err(fail(format!("cycle {c}: {}", diff.join(", "))));
        }
    }
    Ok(Replay {
        cycles: expected.len(),
        build_time: run.build_time,
        run_time: run.run_time,
    })
}
