//! One RC cell through Yosys `synth_ice40`: its SB_LUT4 count stays within the budget of
//! docs/synthesis.md ("RC cell"). A cell count from a fixed Yosys version is deterministic,
//! so this is an area regression test, not a timing one. Yosys comes from
//! scripts/install-tools.sh; a missing Yosys fails the test, naming the script. About 1 min.

use hdl::cell_fpga::{rc_cell_verilog, CELL_TOP};
use std::path::PathBuf;
use std::process::Command;

/// SB_LUT4 budget of one cell under Debian's Yosys 0.23 (docs/synthesis.md has the figures;
/// the cell before the lean rewrite took 4 065; the lean cell 3 061 while its Verilog
/// zero-extended negative results, 3 103 with the sign extension fixed; 2 817 with the
/// output shifter and the multiplier reworked). The margin covers ABC's few-LUT noise
/// when unrelated parts of the cell's text change; the goal is 2 000.
const MAX_SB_LUT4: usize = 2_850;

#[test]
fn one_rc_cell_stays_within_its_ice40_lut_budget() {
    let version = eda::tool_version("yosys").unwrap_or_else(|e| panic!("{e}"));
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("rc-cell-area");
    std::fs::create_dir_all(&dir).expect("create the test directory");
    let path = dir.join("rc_cell.v");
    std::fs::write(&path, rc_cell_verilog()).expect("write the cell's Verilog");
    let script = format!(
        "read_verilog -noautowire {}; hierarchy -check -top {CELL_TOP}; synth_ice40; stat",
        path.display()
    );
    // Bounded memory, as every Yosys run on this design.
    let out = Command::new("bash")
        .arg("-c")
        .arg("ulimit -v 8000000; exec yosys -p \"$0\"")
        .arg(&script)
        .output()
        .expect("run bash");
    let log =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "yosys failed:\n{log}");
    let report = eda::parse_yosys_log(&log);
    let cell = report
        .modules
        .get(CELL_TOP)
        .unwrap_or_else(|| panic!("no `{CELL_TOP}` in the stat:\n{log}"));
    let count = |t: &str| cell.cells_by_type.get(t).copied().unwrap_or(0);
    let ffs: usize = cell
        .cells_by_type
        .iter()
        .filter(|(t, _)| t.starts_with("SB_DFF"))
        .map(|(_, n)| n)
        .sum();
    let luts = count("SB_LUT4");
    println!(
        "{version}: one RC cell, synth_ice40: {luts} SB_LUT4, {} SB_CARRY, {ffs} flip-flops",
        count("SB_CARRY")
    );
    assert!(
        !cell.cells_by_type.keys().any(|t| t.contains("DLATCH")),
        "latches in the cell: {:?}",
        cell.cells_by_type
    );
    assert!(
        luts <= MAX_SB_LUT4,
        "one RC cell takes {luts} SB_LUT4, over its budget of {MAX_SB_LUT4}"
    );
}
