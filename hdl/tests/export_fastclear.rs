//! The `fastclear` machine (docs/architecture.md §4.7, §7) as Verilog: the system passes
//! Yosys, Verilator lint and iverilog, and under Icarus runs the sample kernel with 17
//! clears in a row (the 16th the full one) like the rust-hdl design, every port every cycle.

use hdl::system_export::{
    export_system_and_check, export_system_verilog, replay_system, Simulator,
};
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
fn fastclear_system_passes_yosys_verilator_and_icarus_and_replays() {
    let dir = scratch("export");
    let report =
        export_system_and_check(&dir.join("system.v"), &fast()).unwrap_or_else(|e| panic!("{e}"));
    assert!(report.lint.warnings.is_empty(), "{}", report.summary());

    let image = many_clears();
    let path = dir.join("replay.v");
    let v = export_system_verilog(&fast()).unwrap();
    assert!(v.contains("mem [0:31]"), "tag RAMs of 32 rows");
    std::fs::write(&path, v).unwrap();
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
