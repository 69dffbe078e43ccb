//! Verilog export of [`ReconfigurableModule`] and its tool checks (`morpho export-verilog`).
//!
//! [`export_verilog`] runs rust-hdl's design checks (every input driven, no combinational
//! read-before-write, no writes to inputs) and returns the Verilog (top module `top`).
//! [`export_and_check`] writes it and runs, through the `eda` crate:
//! - Yosys `read_verilog -noautowire; hierarchy -check -top top; proc; check -assert;
//!   synth -top top; stat`, failing on implicit nets, undriven wires and latches;
//! - `verilator --lint-only -Wall`, with only what rust-hdl's generator always produces
//!   waived (see [`LINT_WAIVERS`]);
//! - `iverilog -g2005` compile.

use crate::reconfigurable_module::ReconfigurableModule;
use crate::verilog_dedup;
use crate::{ConfigError, RtlConfig};
use eda::{EdaError, LintReport, YosysReport};
use rust_hdl::prelude::*;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Verilator waivers: `WIDTH` (rust-hdl writes every literal as 32 bits and every
/// `bit_cast` as a mask, so widths differ on most assignments; Rust's type checker already
/// forces equal widths in the hdl_gen code), `DECLFILENAME` (module names are instance
/// paths) and `UNUSEDPARAM` (the enum-variant localparams of a flip-flop of an enum type).
/// Nothing else is waived.
pub const LINT_WAIVERS: &str = eda::RUST_HDL_LINT_WAIVERS;

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("rust-hdl design check failed: {0}")]
    Check(String),
    #[error("writing {path}: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Tool(#[from] EdaError),
}

/// The module for `cfg`, connected (ready to simulate or export).
pub fn build(cfg: &RtlConfig) -> Result<Box<ReconfigurableModule>, ConfigError> {
    cfg.validate()?;
    let mut uut = Box::new(ReconfigurableModule::new(cfg));
    uut.connect_all();
    Ok(uut)
}

/// Verilog of the whole module for `cfg` (top module `top`).
pub fn export_verilog(cfg: &RtlConfig) -> Result<String, ExportError> {
    let uut = build(cfg)?;
    check_all(&*uut).map_err(|e| ExportError::Check(format!("{e:?}")))?;
    Ok(verilog_dedup::dedup_modules(&generate_verilog_unchecked(
        &*uut,
    )))
}

/// What [`export_and_check`] found.
#[derive(Debug)]
pub struct CheckReport {
    pub path: PathBuf,
    pub bytes: usize,
    pub lines: usize,
    /// Distinct modules after merging, and instances under `top`.
    pub modules: usize,
    /// (instance path, module) for every instance.
    pub instances: Vec<(String, String)>,
    pub yosys: YosysReport,
    pub lint: LintReport,
    pub iverilog_warnings: Vec<String>,
}

/// Which block a Verilog module (an instance path) belongs to.
pub fn block_of(module: &str) -> &'static str {
    let parts: Vec<&str> = module.split('$').collect();
    match parts.as_slice() {
        // The whole system (`MorphoSystem`): the TinyRISC, and the module under `rm`.
        ["top", "risc", "dec", ..] => "RiscDecoder",
        ["top", "risc", ..] => "TinyRisc",
        ["top", "rm", rest @ ..] => block_of_module(rest),
        _ => block_of_module(&parts[1.min(parts.len())..]),
    }
}

/// [`block_of`] for a path inside the module (`top`'s children, without `top`).
fn block_of_module(parts: &[&str]) -> &'static str {
    match parts {
        [] => "ReconfigurableModule",
        ["dec", ..] => "CommandDecoder",
        ["cm", ..] => "ContextMemory",
        ["fb", ..] => "FrameBuffer",
        ["dma", ..] => "Dma",
        ["zbuf", ..] => "ZBuffer",
        ["array"] => "RcArray",
        ["array", "cells", _, "dec", ..] => "ContextDecoder",
        ["array", "cells", ..] => "RcCell",
        _ => "ReconfigurableModule",
    }
}

impl CheckReport {
    /// Synthesised cells per block, over all its instances (each instance counts the cells
    /// of its module, not those of the modules it instantiates).
    pub fn cells_per_block(&self) -> BTreeMap<&'static str, usize> {
        let mut per: BTreeMap<&'static str, usize> = BTreeMap::new();
        for (path, module) in &self.instances {
            let own: usize = self.yosys.modules.get(module).map_or(0, |m| {
                m.cells_by_type
                    .iter()
                    .filter(|(t, _)| !self.yosys.modules.contains_key(t.as_str()))
                    .map(|(_, n)| n)
                    .sum()
            });
            *per.entry(block_of(path)).or_default() += own;
        }
        per
    }

    /// Cells of one type over all instances (e.g. `$_DFF_P_` flip-flop bits).
    pub fn cell_type_total(&self, ty: &str) -> usize {
        self.instances
            .iter()
            .filter_map(|(_, m)| self.yosys.modules.get(m))
            .map(|m| m.cells_by_type.get(ty).copied().unwrap_or(0))
            .sum()
    }

    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {} bytes, {} lines of Verilog, {} modules, {} instances",
            self.path.display(),
            self.bytes,
            self.lines,
            self.modules,
            self.instances.len()
        );
        let _ = writeln!(s, "Yosys ({}): cells per block", self.yosys.version);
        let per = self.cells_per_block();
        for (block, n) in &per {
            let _ = writeln!(s, "    {block:<22} {n:>9}");
        }
        let _ = writeln!(s, "    {:<22} {:>9}", "total", per.values().sum::<usize>());
        let _ = writeln!(
            s,
            "Verilator lint: {} warnings after waivers; iverilog: {} messages",
            self.lint.warnings.len(),
            self.iverilog_warnings.len()
        );
        s
    }
}

/// Writes the Verilog for `cfg` to `path` and runs Yosys, Verilator lint and Icarus on it.
/// A missing tool is an error naming `scripts/install-tools.sh`.
pub fn export_and_check(path: &Path, cfg: &RtlConfig) -> Result<CheckReport, ExportError> {
    check_verilog(path, &export_verilog(cfg)?, LINT_WAIVERS)
}

/// Writes the Verilog `v` (top module `top`) to `path` and runs the three tools on it,
/// Verilator with the waivers `lint` (a `` `verilator_config `` text).
pub fn check_verilog(path: &Path, v: &str, lint: &str) -> Result<CheckReport, ExportError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| ExportError::Write {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, v).map_err(|source| ExportError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    let yosys = eda::run_yosys(path, "top")?;
    let lint = eda::run_verilator_lint_with(path, "top", lint)?.into_result()?;
    let out = path.with_extension("vvp");
    let iverilog_warnings = eda::run_iverilog_compile(&[path], "top", &out)?;
    let _ = std::fs::remove_file(&out);
    Ok(CheckReport {
        path: path.to_path_buf(),
        bytes: v.len(),
        lines: v.lines().count(),
        modules: v.matches("\nmodule ").count(),
        instances: verilog_dedup::instances(&v, "top"),
        yosys,
        lint,
        iverilog_warnings,
    })
}
