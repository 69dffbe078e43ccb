//! Verilog export of the whole system, [`MorphoSystem`] (TinyRISC + module; top module
//! `top`, memory as ports), and its tool checks: the same design checks, module merging
//! and Yosys / Verilator / Icarus runs as [`crate::export`] does for the module alone.

use crate::export::{check_verilog, CheckReport, ExportError};
use crate::morpho_system::MorphoSystem;
use crate::verilog_dedup;
use crate::RtlConfig;
use rust_hdl::prelude::*;
use std::path::Path;

/// The system for `cfg`, connected (ready to simulate or export).
pub fn build_system(cfg: &RtlConfig) -> Result<Box<MorphoSystem>, crate::ConfigError> {
    cfg.validate()?;
    let mut uut = Box::new(MorphoSystem::new(cfg));
    uut.connect_all();
    Ok(uut)
}

/// Verilog of the whole system for `cfg` (top module `top`; the TinyRISC resets to pc 0).
pub fn export_system_verilog(cfg: &RtlConfig) -> Result<String, ExportError> {
    let uut = build_system(cfg)?;
    check_all(&*uut).map_err(|e| ExportError::Check(format!("{e:?}")))?;
    Ok(verilog_dedup::dedup_modules(&generate_verilog_unchecked(
        &*uut,
    )))
}

/// The module's waivers plus `UNOPTFLAT`: the TinyRISC's command depends on the module's
/// registered status, and rust-hdl writes both in `always @(*)` blocks that also read the
/// command, so Verilator sees a loop between whole blocks that no signal closes (Yosys'
/// `check -assert`, which fails on real combinational loops, passes; Icarus settles). The
/// warning is about Verilator's static scheduling speed only.
pub const SYSTEM_LINT_WAIVERS: &str = "`verilator_config\n\
lint_off -rule WIDTH -file \"*\"\n\
lint_off -rule DECLFILENAME -file \"*\"\n\
lint_off -rule UNOPTFLAT -file \"*\"\n";

/// Writes the system's Verilog for `cfg` to `path` and runs Yosys, Verilator lint and
/// Icarus on it.
pub fn export_system_and_check(path: &Path, cfg: &RtlConfig) -> Result<CheckReport, ExportError> {
    check_verilog(path, &export_system_verilog(cfg)?, SYSTEM_LINT_WAIVERS)
}
