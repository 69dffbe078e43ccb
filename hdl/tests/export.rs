//! Export of the whole module and the Yosys / Verilator / Icarus checks
//! (tools from scripts/install-tools.sh; a missing tool fails the test naming the script).

use hdl::{export_and_check, export_verilog, ExportError, RtlConfig};

#[test]
fn full_module_passes_yosys_verilator_and_icarus() {
    // Memories are synthesised to flip-flops by Yosys' generic `synth` (no RAM library),
    // so the check uses a small Z-buffer and FB; the logic (64 cells) is the full design.
    let cfg = RtlConfig {
        zbuf_width: 8,
        zbuf_height: 8,
        fb_depth: 64,
        ..Default::default()
    };
    let dir = std::env::temp_dir().join(format!("morpho-hdl-export-{}", std::process::id()));
    let path = dir.join("morphosys.v");
    let report = match export_and_check(&path, &cfg) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    println!("{}", report.summary());
    let per = report.cells_per_block();
    for block in [
        "ReconfigurableModule",
        "CommandDecoder",
        "ContextMemory",
        "FrameBuffer",
        "Dma",
        "ZBuffer",
        "RcArray",
        "RcCell",
        "ContextDecoder",
    ] {
        assert!(
            per.get(block).copied().unwrap_or(0) > 0,
            "no cells in {block}"
        );
    }
    // 64 cells, each with 16 x 16 register bits among its flip-flops.
    let cells = report
        .instances
        .iter()
        .filter(|(p, _)| hdl::export::block_of(p) == "RcCell")
        .count();
    assert!(cells >= 64);
    assert!(report.lint.warnings.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn default_configuration_exports() {
    let v = export_verilog(&RtlConfig::default()).expect("default config exports");
    assert!(v.contains("module top("));
    // One module per distinct block definition: a single RcCell module for 64 instances.
    assert_eq!(v.matches("\nmodule top$array$cells$0(").count(), 1);
    assert!(!v.contains("\nmodule top$array$cells$1("));
    // Z-buffer 64 x 64: 2048 rows per even/odd RAM; FB 1024: 128 rows per sub-bank.
    assert!(v.contains("mem [0:2047]"));
    assert!(v.contains("mem [0:127]"));
    println!(
        "default export: {} bytes, {} lines",
        v.len(),
        v.lines().count()
    );
}

#[test]
fn bad_configurations_are_errors() {
    for cfg in [
        RtlConfig {
            zbuf_width: 0,
            ..Default::default()
        },
        RtlConfig {
            zbuf_height: 4097,
            ..Default::default()
        },
        RtlConfig {
            fb_depth: 1000,
            ..Default::default()
        },
        RtlConfig {
            fb_depth: 4,
            ..Default::default()
        },
    ] {
        assert!(
            matches!(export_verilog(&cfg), Err(ExportError::Config(_))),
            "{cfg:?}"
        );
    }
}
