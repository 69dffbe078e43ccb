//! The whole system (`MorphoSystem`: TinyRISC + module) as Verilog: it passes Yosys (no
//! latches, undriven or implicit nets), Verilator lint and iverilog, and under Icarus it
//! runs the sample kernel like the rust-hdl design, every port every cycle (the memory's
//! answers replayed as stimulus). Tools: scripts/install-tools.sh.

use hdl::system_export::{
    export_system_and_check, export_system_verilog, replay_system, sample_image, Simulator,
    RESET_PC,
};
use hdl::system_harness::RtlSystem;
use hdl::RtlConfig;

fn small() -> RtlConfig {
    RtlConfig {
        zbuf_width: 8,
        zbuf_height: 8,
        fb_depth: 64,
        arch: Default::default(),
        eval_shortcuts: true,
    }
}

fn scratch(what: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("morpho-system-{what}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn system_passes_yosys_verilator_and_icarus() {
    let dir = scratch("export");
    let report =
        export_system_and_check(&dir.join("system.v"), &small()).unwrap_or_else(|e| panic!("{e}"));
    println!("{}", report.summary());
    let per = report.cells_per_block();
    for block in ["TinyRisc", "RiscDecoder", "RcCell", "ZBuffer", "Dma"] {
        assert!(
            per.get(block).copied().unwrap_or(0) > 0,
            "no cells in {block}"
        );
    }
    assert!(report.lint.warnings.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn system_verilog_runs_the_sample_kernel_like_rust_hdl() {
    let image = sample_image().unwrap();
    assert_eq!(image.entry, RESET_PC, "the Verilog resets to pc 0");
    // sw writes carry register state: the sample stores.
    let mut sys = RtlSystem::new(small(), &image, 1 << 12).unwrap();
    sys.record_ports();
    sys.run(100_000).unwrap();
    let stores = sys.take_ports().iter().filter(|(_, o)| o[3] == 1).count();
    assert!(stores > 0, "the sample must store");

    let dir = scratch("replay");
    let path = dir.join("system.v");
    let v = export_system_verilog(&small()).unwrap();
    assert!(v.starts_with("// MorphoSys"), "header comment first");
    assert!(v.contains("RESET PC: the TinyRISC starts at pc 0x0"));
    std::fs::write(&path, v).unwrap();
    // The memory is loaded by the stimulus; the Verilog's memories start empty, as here.
    let r = replay_system(
        &path,
        &small(),
        &image,
        1 << 12,
        100_000,
        Simulator::Icarus,
        &dir,
    )
    .unwrap_or_else(|e| panic!("Icarus replay failed ({}): {e}", eda::INSTALL_SCRIPT));
    assert!(r.cycles > 100, "{} cycles", r.cycles);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_refuses_an_entry_the_verilog_does_not_start_at() {
    let mut image = sample_image().unwrap();
    image.entry = 4;
    let dir = scratch("entry");
    let e = replay_system(
        &dir.join("x.v"),
        &small(),
        &image,
        1 << 12,
        10,
        Simulator::Icarus,
        &dir,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("entry is 0x4"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
