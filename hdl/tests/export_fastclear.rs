//! The `fastclear` machine (docs/architecture.md §4.7, §7) as Verilog: the system passes
//! Verilator lint and iverilog, and under Icarus runs the sample kernel with 17 clears in a
//! row (the 16th the full one) like the rust-hdl design, every port every cycle. (Yosys'
//! whole-system check, minutes on two cores, is `morpho export-verilog --arch fastclear
//! --zbuffer 8x8 --check`; the base machine's runs in system_export.rs.)

use hdl::system_export::{export_system_verilog, replay_system, Simulator, SYSTEM_LINT_WAIVERS};
use hdl::RtlConfig;
use model::arch::Arch;

fn fast() -> RtlConfig {
    RtlConfig {
        zbuf_width: 8,
        zbuf_height: 8,
        fb_depth: 64,
        arch: Arch::parse("fastclear").unwrap(),
        ..Default::default()
    }
}

fn scratch(what: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("morpho-fastclear-{what}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The sample kernel with its `zclr` issued 17 times.
fn many_clears() -> model::image::MemoryImage {
    use model::asm::{build_kernel, KernelOptions, Source};
    let s = include_str!("../../kernels/asm/sample.s");
    assert!(s.contains("        zclr $0"));
    let s = s.replacen("        zclr $0", &"        zclr $0\n".repeat(17), 1);
    build_kernel(
        Some(Source::new("sample.s", &s)),
        Some(Source::new(
            "sample.ctx",
            include_str!("../../kernels/asm/sample.ctx"),
        )),
        &KernelOptions::default(),
    )
    .unwrap()
    .image
}

#[test]
fn fastclear_system_passes_verilator_lint_and_replays_under_icarus() {
    let dir = scratch("export");
    let path = dir.join("system.v");
    let v = export_system_verilog(&fast()).unwrap();
    assert!(v.contains("mem [0:31]"), "tag RAMs of 32 rows");
    std::fs::write(&path, v).unwrap();
    let lint = eda::run_verilator_lint_with(&path, "top", SYSTEM_LINT_WAIVERS)
        .and_then(|l| l.into_result())
        .unwrap_or_else(|e| panic!("Verilator lint ({}): {e}", eda::INSTALL_SCRIPT));
    assert!(lint.warnings.is_empty(), "{:?}", lint.warnings);

    let image = many_clears();
    let r = replay_system(
        &path,
        &fast(),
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
