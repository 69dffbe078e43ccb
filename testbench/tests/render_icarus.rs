//! The render kernel on the exported Verilog of the whole system under Icarus Verilog: the
//! ball at 12×12 (strategy 1) in two kernel runs, run apart on the model and on the Icarus testbench
//! (`BothEngine`, as `morpho render --engine both-icarus`), gives the same cycle count,
//! end state of every kernel run (registers, memory, context memory, frame buffer) and
//! Z-buffer (depths and colours, which are the image). Icarus makes a few hundred cycles a
//! second on the system, so the frame is the smallest that still makes two kernel runs
//! (10 723 cycles; about a minute); the compiled testbench is cached under
//! target/icarus-cache.

use kernels::engine::{EngineSetup, KernelEngine, ModelEngine};
use kernels::{KernelError, RenderOptions};
use testbench::icarus_engine::IcarusEngine;
use testbench::render_rtl::BothEngine;

fn ball(both: bool) -> Result<kernels::render::RenderOutput, KernelError> {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((12, 12));
    // Half a triangle per cell: the fewest cycles that still make two kernel runs (the
    // TinyRISC restarts between them, Z-buffer and FB carry on).
    opts.batch.strategy = kernels::Strategy::S1;
    opts.batch.chunk_batches = 2;
    opts.report.compare = false;
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        Ok(if both {
            Box::new(BothEngine::<IcarusEngine>::new(s, None, None)?)
        } else {
            Box::new(ModelEngine::new(s)?)
        })
    };
    kernels::render::render_with(
        "builtin:icosphere:2",
        &opts,
        &mut factory,
        &mut |_, _, _| true,
    )
}

#[test]
fn ball_under_icarus_equals_the_model() {
    if !eda::tool_available("iverilog") || !eda::tool_available("vvp") {
        panic!("iverilog is missing: run scripts/install-tools.sh");
    }
    let t = std::time::Instant::now();
    // Every kernel run's end compared (cycles, registers, memory, CM, FB), then the
    // Z-buffers; any difference is an error.
    let both = ball(true).unwrap_or_else(|e| panic!("{e}"));
    let secs = t.elapsed().as_secs_f64();
    let m = ball(false).unwrap_or_else(|e| panic!("{e}"));
    let (mk, bk) = (m.report.kernel.unwrap(), both.report.kernel.unwrap());
    assert!(bk.chunks > 1, "{bk:?}");
    assert_eq!(mk.cycles, bk.cycles);
    assert_eq!(m.depth, both.depth);
    assert_eq!(m.framebuffer.color, both.framebuffer.color);
    assert!(
        !both
            .report
            .warnings
            .iter()
            .any(|w| w.starts_with("nothing")),
        "{:?}",
        both.report.warnings
    );
    eprintln!(
        "icarus render: {} cycles, {} chunks, both-icarus {secs:.1} s",
        bk.cycles, bk.chunks
    );
}

fn morpho(args: &[&str], path: Option<&std::path::Path>) -> std::process::Output {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_morpho"));
    cmd.args(args);
    if let Some(p) = path {
        cmd.env("PATH", p);
    }
    cmd.output().unwrap()
}

#[test]
fn a_missing_iverilog_is_named_with_its_install_command_exit_2() {
    let empty = std::env::temp_dir().join(format!("morpho-no-iverilog-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let out = morpho(
        &[
            "render",
            "builtin:triangle",
            "--size",
            "8x8",
            "--engine",
            "icarus",
        ],
        Some(&empty),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("`iverilog` is not installed"), "{err}");
    assert!(err.contains("scripts/install-tools.sh"), "{err}");
    let _ = std::fs::remove_dir_all(&empty);
}

#[test]
fn a_frame_that_does_not_halt_names_the_cycle_limit_exit_1() {
    let out = morpho(
        &[
            "render",
            "builtin:icosphere:2",
            "--size",
            "8x8",
            "--engine",
            "icarus",
            "--max-cycles",
            "300",
        ],
        None,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("did not halt within 300 cycles"), "{err}");
}
