//! The `ztie` machine (docs/architecture.md §4.7, §7) as Verilog: the system with the cells'
//! key registers and the Z-buffer's key banks passes Verilator lint and iverilog, and under
//! Icarus runs the sample kernel like the rust-hdl design, every port every cycle. (Yosys'
//! whole-system check is `morpho export-verilog --arch ztie --zbuffer 8x8 --check`.)

use hdl::system_export::{export_system_verilog, replay_system, Simulator, SYSTEM_LINT_WAIVERS};
use hdl::RtlConfig;
use model::arch::Arch;

fn tie() -> RtlConfig {
    RtlConfig {
        zbuf_width: 8,
        zbuf_height: 8,
        fb_depth: 64,
        arch: Arch::parse("ztie").unwrap(),
        ..Default::default()
    }
}

#[test]
fn ztie_system_passes_verilator_lint_and_replays_under_icarus() {
    let dir = std::env::temp_dir().join(format!("morpho-ztie-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("system.v");
    let v = export_system_verilog(&tie()).unwrap();
    assert!(
        v.contains("in0_key") && v.contains("zck"),
        "the key paths are exported"
    );
    std::fs::write(&path, v).unwrap();
    let lint = eda::run_verilator_lint_with(&path, "top", SYSTEM_LINT_WAIVERS)
        .and_then(|l| l.into_result())
        .unwrap_or_else(|e| panic!("Verilator lint ({}): {e}", eda::INSTALL_SCRIPT));
    assert!(lint.warnings.is_empty(), "{:?}", lint.warnings);
    let image = model::asm::build_kernel(
        Some(model::asm::Source::new(
            "sample.s",
            include_str!("../../kernels/asm/sample.s"),
        )),
        Some(model::asm::Source::new(
            "sample.ctx",
            include_str!("../../kernels/asm/sample.ctx"),
        )),
        &model::asm::KernelOptions::default(),
    )
    .unwrap()
    .image;
    let r = replay_system(
        &path,
        &tie(),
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
