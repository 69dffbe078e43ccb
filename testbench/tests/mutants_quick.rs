//! The test command of `scripts/mutants.sh` (cargo-mutants): the model against the RTL and
//! the model's fast paths against its reference path, sized so that a mutant that none of it
//! catches costs well under a minute of tests, each check still a real one:
//!
//! - fixed-seed lockstep campaigns of random programs (mixed, Z-buffer and TinyRISC focus;
//!   every fourth mixed case on the all-RTL system), asserting that they executed every
//!   context op and mux source and reached the Z-buffer's cases (same-pixel pairs,
//!   forwarding, ties, clears, FB-interlock stalls);
//! - the render kernel on the ball at 24×24 in lockstep and on the RTL alone (image,
//!   depths and kernel report equal to the model's; the RTL's image is read through the
//!   harness's Z-buffer snapshot);
//! - the fast paths of `bench_fastpath.rs` (both bench frames, every cycle) and the focused
//!   tests of `mutants_killed.rs`, compiled into this binary.
//!
//! Not in `cargo test` by default (`test = false` in Cargo.toml): CI runs the larger
//! versions of all of it (lockstep_campaign, zbuffer_campaign, system_lockstep,
//! render_lockstep, bench_fastpath, mutants_killed).

#[path = "bench_fastpath.rs"]
mod bench_fastpath;
#[path = "mutants_killed.rs"]
mod mutants_killed;

use kernels::engine::{EngineSetup, KernelEngine, ModelEngine};
use kernels::{KernelError, RenderOptions};
use testbench::coverage::Coverage;
use testbench::randprog::{campaign_with, CampaignOptions, Engines, Focus, Setups};
use testbench::render_lockstep::LockstepEngine;
use testbench::render_rtl::RtlEngine;

/// A campaign without shrinking (a mutant caught needs no minimal program): its coverage.
fn run(name: &str, focus: Focus, engines: Engines, cases: u32, seed: u64) -> Coverage {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("mutants-{name}"));
    let opts = CampaignOptions {
        cases,
        seed,
        out,
        max_shrink_iters: 0,
        focus,
        engines,
        ..CampaignOptions::default()
    };
    let c = campaign_with(&opts, Setups::default(), &|_, _| {}, &|| false);
    let line = format!("{name}: {} programs, {} cycles", c.programs, c.cycles);
    eprintln!("{line}; coverage: {}", c.coverage);
    if let Some(f) = &c.failure {
        panic!("{line}: lockstep failed:\n{}", f.report);
    }
    assert_eq!(c.programs, cases as u64, "{line}");
    c.coverage
}

#[test]
fn mixed_campaign_executes_every_op_and_mux_source() {
    let v = run(
        "mixed",
        Focus::Mixed,
        Engines::SystemEvery(4),
        48,
        0x6d75_7461,
    );
    assert!(v.missing().is_empty(), "never executed: {:?}", v.missing());
    let reached = [
        ("FB broadcasts", v.fb_broadcasts),
        ("wfb/wfbi", v.fb_line_writes),
        ("predicated-off ops", v.predicated_off),
        ("PBRAN sleeps", v.slept),
        ("PTARG wake-ups", v.woken),
        ("DMA words", v.dma_words),
        ("FB interlock stalls", v.fb_interlock_stalls),
    ];
    for (what, n) in reached {
        assert!(n > 0, "no {what}: {v}");
    }
}

#[test]
fn zbuffer_campaign_reaches_same_pixel_forwarding_and_ties() {
    let v = run("zbuffer", Focus::Zbuffer, Engines::Module, 24, 0x7a62);
    let minimums = [
        ("Z writes", v.z_writes, 500),
        ("same-pixel pairs", v.z_same_pixel, 100),
        ("forwarding hits", v.z_forward_hits, 100),
        ("ties", v.z_ties, 100),
        ("Z depth rejects", v.z_rejects, 100),
        ("zclr", v.z_clears, 20),
    ];
    for (what, n, min) in minimums {
        assert!(n >= min, "{what} {n} < {min}: {v}");
    }
}

#[test]
fn tinyrisc_campaign_on_the_all_rtl_system() {
    run("risc", Focus::Risc, Engines::System, 10, 0x7269_7363);
}

/// The kernel in lockstep (the module lockstep of `--engine lockstep-module`: every block,
/// every cycle) and on the RTL alone (`--engine rtl`) gives the model's image, depths and
/// report.
#[test]
fn kernel_in_lockstep_and_on_the_rtl_equals_the_model_on_a_small_ball() {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((24, 24));
    opts.report.compare = false;
    let render = |engine: &str| {
        let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
            Ok(match engine {
                "lockstep" => Box::new(LockstepEngine::new(s, None, None)?),
                "rtl" => Box::new(RtlEngine::new(s)?),
                _ => Box::new(ModelEngine::new(s)?),
            })
        };
        kernels::render::render_with(
            "builtin:icosphere:2",
            &opts,
            &mut factory,
            &mut |_, _, _| true,
        )
        .unwrap_or_else(|e| panic!("{engine} render: {e}"))
    };
    let m = render("model");
    let json = |o: &kernels::RenderOutput| serde_json::to_value(&o.report.kernel).unwrap();
    for engine in ["lockstep", "rtl"] {
        let o = render(engine);
        assert_eq!(json(&m), json(&o), "{engine}");
        assert_eq!(m.framebuffer.color, o.framebuffer.color, "{engine}");
        assert_eq!(m.depth, o.depth, "{engine}");
    }
    let k = m.report.kernel.as_ref().unwrap();
    assert!(k.cycles > 5_000, "{}", k.cycles);
}
