//! The render kernel on the exported Verilog of the whole system, Verilated into our C++
//! harness: the ball at 32×32 run apart on the model and on the Verilator build
//! (`BothEngine`, as `morpho render --engine both-verilator`) gives identical image,
//! Z-buffer, cycle count and end state of every kernel run (registers, memory, context
//! memory, frame buffer). The build is cached under target/verilator-cache (the first
//! takes minutes; later tests and runs reuse it).

use kernels::engine::{EngineSetup, KernelEngine, ModelEngine};
use kernels::{KernelError, RenderOptions};
use testbench::render_rtl::{BothEngine, RtlSide};
use testbench::verilator_engine::VerilatorEngine;

#[derive(Clone, Copy, PartialEq)]
enum Which {
    Model,
    Verilator,
    Both,
}

fn ball(which: Which) -> Result<kernels::render::RenderOutput, KernelError> {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((32, 32));
    // Several kernel runs: the TinyRISC restarts between them, Z-buffer and FB carry on.
    opts.batch.chunk_batches = 2;
    opts.report.compare = false;
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        Ok(match which {
            Which::Model => Box::new(ModelEngine::new(s)?),
            Which::Verilator => Box::new(<VerilatorEngine as RtlSide>::new(s)?),
            Which::Both => Box::new(BothEngine::<VerilatorEngine>::new(s, None, None)?),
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
fn ball_on_the_verilated_system_equals_the_model() {
    if !eda::tool_available("verilator") {
        panic!("verilator is missing: run scripts/install-tools.sh");
    }
    let t = std::time::Instant::now();
    // Both: every kernel run compared at its end, then the Z-buffers.
    let both = ball(Which::Both).unwrap_or_else(|e| panic!("{e}"));
    let built = t.elapsed();
    let m = ball(Which::Model).unwrap_or_else(|e| panic!("{e}"));
    let t1 = std::time::Instant::now();
    let v = ball(Which::Verilator).unwrap_or_else(|e| panic!("{e}"));
    let (mk, vk) = (m.report.kernel.unwrap(), v.report.kernel.unwrap());
    assert!(vk.chunks > 1, "{vk:?}");
    assert_eq!(mk.cycles, vk.cycles);
    assert_eq!(m.depth, v.depth);
    assert_eq!(m.framebuffer.color, v.framebuffer.color);
    assert_eq!(both.depth, v.depth);
    eprintln!(
        "verilator render: {} cycles, {} chunks; both-verilator (build or cache) {:.1} s, \
         verilator alone {:.1} s",
        vk.cycles,
        vk.chunks,
        built.as_secs_f64(),
        t1.elapsed().as_secs_f64()
    );
}

#[test]
fn a_missing_verilator_is_named_with_its_install_command_exit_2() {
    let empty = std::env::temp_dir().join(format!("morpho-no-tools-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_morpho"))
        .args([
            "render",
            "builtin:triangle",
            "--size",
            "8x8",
            "--engine",
            "verilator",
        ])
        .env("PATH", &empty)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("`verilator` is not installed"), "{err}");
    assert!(err.contains("apt-get install verilator"), "{err}");
    let _ = std::fs::remove_dir_all(&empty);
}
