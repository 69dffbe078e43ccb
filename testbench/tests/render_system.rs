//! The render kernel on the all-RTL system (RTL TinyRISC + RTL module) in system lockstep
//! with the model's machine: the ball at 16×16 gives the model's image, Z-buffer and
//! cycle count, with every cycle compared (both TinyRISCs restarted between chunks).

use kernels::engine::{EngineSetup, KernelEngine, ModelEngine};
use kernels::{KernelError, RenderOptions};
use testbench::render_system::SystemLockstepEngine;

fn ball(system: bool, chunk_batches: usize) -> kernels::render::RenderOutput {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((16, 16));
    opts.batch.chunk_batches = chunk_batches;
    opts.report.compare = false;
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        Ok(if system {
            Box::new(SystemLockstepEngine::new(s)?)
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
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn ball_on_the_all_rtl_system_in_lockstep_equals_the_model() {
    let t = std::time::Instant::now();
    let (m, s) = (ball(false, 2), ball(true, 2));
    let (mk, sk) = (m.report.kernel.unwrap(), s.report.kernel.unwrap());
    assert!(sk.chunks > 1, "{sk:?}");
    assert_eq!(mk.cycles, sk.cycles);
    assert_eq!(m.depth, s.depth);
    assert_eq!(m.framebuffer.color, s.framebuffer.color);
    eprintln!(
        "system lockstep render: {} cycles in {:.1} s",
        sk.cycles,
        t.elapsed().as_secs_f64()
    );
}
