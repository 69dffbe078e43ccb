//! The whole system (`MorphoSystem`: TinyRISC + module) as Verilog: it passes Yosys (no
//! latches, undriven or implicit nets), Verilator lint and iverilog, and under Icarus it
//! runs the sample kernel like the rust-hdl design, every port every cycle (the memory's
//! answers replayed as stimulus). Tools: scripts/install-tools.sh.

use hdl::system_export::{export_system_and_check, export_system_verilog};
use hdl::system_harness::{RtlSystem, PORTS_IN, PORTS_OUT};
use hdl::RtlConfig;
use model::asm::{build_kernel, KernelOptions, Source};

fn small() -> RtlConfig {
    RtlConfig {
        zbuf_width: 8,
        zbuf_height: 8,
        fb_depth: 64,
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
    let src = |n, t| Some(Source::new(n, t));
    let k = build_kernel(
        src("sample.s", include_str!("../../kernels/asm/sample.s")),
        src("sample.ctx", include_str!("../../kernels/asm/sample.ctx")),
        &KernelOptions::default(),
    )
    .unwrap();
    assert_eq!(k.image.entry, 0, "the Verilog resets to pc 0");
    let mut sys = RtlSystem::new(small(), &k.image, 1 << 12).unwrap();
    sys.record_ports();
    sys.run(100_000).unwrap();
    assert!(sys.halted());
    let trace = sys.take_ports();
    let (vectors, expected): (Vec<_>, Vec<_>) = trace.into_iter().unzip();

    let dir = scratch("replay");
    let path = dir.join("system.v");
    std::fs::write(&path, export_system_verilog(&small()).unwrap()).unwrap();
    let mut tb = eda::Testbench::new("top", "clock").without_vcd();
    for (n, w) in PORTS_IN {
        tb = tb.input(n, w);
    }
    for (n, w) in PORTS_OUT {
        tb = tb.output(n, w);
    }
    tb.sample_before_edge = true;
    // The memory is loaded by the stimulus; the Verilog's memories start empty, as here.
    let run = eda::run_icarus_sim(&[&path], &tb, &vectors, &dir)
        .unwrap_or_else(|e| panic!("Icarus simulation failed ({}): {e}", eda::INSTALL_SCRIPT));
    assert_eq!(run.outputs.len(), expected.len());
    for (c, (got, want)) in run.outputs.iter().zip(&expected).enumerate() {
        if got != want {
            let diff: Vec<String> = PORTS_OUT
                .iter()
                .zip(got.iter().zip(want))
                .filter(|(_, (g, w))| g != w)
                .map(|((n, _), (g, w))| format!("{n}: verilog {g:#x}, rust-hdl {w:#x}"))
                .collect();
            panic!("cycle {c}: {}", diff.join(", "));
        }
    }
    assert!(
        expected.iter().any(|o| o[3] == 1),
        "sw writes carry register state"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
