//! The RTL with its evaluation shortcuts off (`--no-eval-shortcuts`, per `RtlModule`) agrees
//! with the model in lockstep: the render kernel (the ball at 24×24, through the render
//! options the CLI sets) and a fuzz-equiv campaign (through the CLI), so CI checks that the
//! shortcuts change nothing on the real workload too. Cost: about 30 s.

mod cli_common;
use cli_common::*;
use kernels::engine::{EngineSetup, KernelEngine};
use kernels::{KernelError, RenderOptions};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use testbench::lockstep::RtlSetup;
use testbench::render_lockstep::LockstepEngine;

#[test]
fn kernel_in_lockstep_without_eval_shortcuts() {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((24, 24));
    opts.report.compare = false;
    opts.run.rtl_eval_shortcuts = false;
    // Every RTL module built for the render has them off.
    let modules = Arc::new(AtomicUsize::new(0));
    let seen = modules.clone();
    let check: RtlSetup = Arc::new(move |rtl| {
        assert!(!rtl.eval_shortcuts(), "the RTL runs with its shortcuts on");
        seen.fetch_add(1, Ordering::Relaxed);
    });
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        Ok(Box::new(LockstepEngine::new(s, Some(check.clone()), None)?))
    };
    let out = kernels::render::render_with(
        "builtin:icosphere:2",
        &opts,
        &mut factory,
        &mut |_, _, _| true,
    );
    if let Err(e) = out {
        panic!("lockstep without the shortcuts: {e}");
    }
    assert!(modules.load(Ordering::Relaxed) >= 1);
}

#[test]
fn fuzz_equiv_without_eval_shortcuts() {
    let d = scratch("fuzz-no-shortcuts");
    let r = ok(&[
        "fuzz-equiv",
        "--cases",
        "24",
        "--seed",
        "3",
        "--no-eval-shortcuts",
        "--out",
        s(&d),
    ]);
    assert!(
        r.stdout.contains("fuzz-equiv: 24 programs") && r.stdout.contains(" 0 divergences"),
        "{}",
        r.stdout
    );
}

/// Every command that runs the RTL takes the flag.
#[test]
fn every_rtl_command_takes_the_flag() {
    for cmd in ["run", "render", "fuzz-equiv", "bench"] {
        let r = ok(&[cmd, "--help"]);
        assert!(
            r.stdout.contains("--no-eval-shortcuts"),
            "{cmd}: {}",
            r.stdout
        );
    }
    let image = sample_image(&scratch("run-no-shortcuts"));
    let run = |engine: &str, extra: &[&str]| {
        let mut a = vec!["run", s(&image), "--engine", engine, "--json"];
        a.extend_from_slice(extra);
        let j: serde_json::Value = serde_json::from_str(&ok(&a).stdout).unwrap();
        j
    };
    let model = run("model", &[]);
    assert_eq!(model, run("rtl", &["--no-eval-shortcuts"]));
    assert_eq!(model, run("lockstep", &["--no-eval-shortcuts"]));
}
