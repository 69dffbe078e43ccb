//! `morpho render --engine lockstep`: the kernel under per-cycle lockstep gives the model's
//! image and report (both strategies, cell planes, chunks, host setup, the specialised
//! kernel), and a fault injected into the RTL (hdl feature `fault-injection`) is reported as
//! a divergence with its VCDs. Cost: about 20 s (five lockstep renders of 14–36 k cycles
//! and one divergence with its replay).

mod cli_common;
use cli_common::*;
use hdl::fault::Fault;
use kernels::engine::{EngineSetup, KernelEngine};
use kernels::{KernelError, RenderOptions};
use std::sync::Arc;
use testbench::lockstep::{RtlSetup, WaveOptions};
use testbench::render_lockstep::LockstepEngine;

/// `render builtin:icosphere:2 --size 32x32 --json - --png PNG EXTRA…` on `engine`.
fn ball(engine: &str, png: &std::path::Path, extra: &[&str]) -> (serde_json::Value, String) {
    let mut a = vec![
        "render",
        "builtin:icosphere:2",
        "--size",
        "32x32",
        "--engine",
        engine,
        "--json",
        "-",
        "--png",
        s(png),
    ];
    a.extend_from_slice(extra);
    let r = ok(&a);
    let j = serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("{e}: {}", r.stdout));
    (j, r.stderr)
}

/// Lockstep and model: the same PNG bytes and the same report (cycles, counters, error).
fn assert_lockstep_equals_model(test: &str, extra: &[&str]) {
    let d = scratch(test);
    let (mp, lp) = (d.join("model.png"), d.join("lockstep.png"));
    let (mut mj, _) = ball("model", &mp, extra);
    let (mut lj, err) = ball("lockstep", &lp, extra);
    assert!(
        err.contains("model and RTL agree in lockstep: every block, every cycle"),
        "{err}"
    );
    assert_eq!(lj["engine"], "lockstep");
    assert!(mj["kernel"]["cycles"].as_u64().unwrap() > 0);
    assert_eq!(mj["kernel"]["cycles"], lj["kernel"]["cycles"]);
    // The engine's name and the reference renderer's wall time differ.
    for j in [&mut mj, &mut lj] {
        j["engine"] = "-".into();
        j["reference_seconds"] = 0.into();
    }
    assert_eq!(mj, lj);
    assert_eq!(std::fs::read(&mp).unwrap(), std::fs::read(&lp).unwrap());
}

#[test]
fn lockstep_render_equals_the_model() {
    assert_lockstep_equals_model("render-lockstep", &[]);
}

#[test]
fn lockstep_render_strategy_1_with_cell_planes() {
    assert_lockstep_equals_model("render-lockstep-s1", &["--strategy", "1", "--cell-planes"]);
}

#[test]
fn lockstep_render_in_chunks() {
    let d = scratch("render-lockstep-chunks");
    let (j, _) = ball("model", &d.join("m.png"), &["--chunk-batches", "2"]);
    assert!(j["kernel"]["chunks"].as_u64() > Some(1), "{j}");
    assert_lockstep_equals_model("render-lockstep-chunks", &["--chunk-batches", "2"]);
}

#[test]
fn lockstep_render_of_the_specialised_cube_with_host_setup() {
    let d = scratch("render-lockstep-cube");
    let run = |engine: &str, png: &std::path::Path| {
        let r = ok(&[
            "render",
            "builtin:cube",
            "--size",
            "32x32",
            "--host-setup",
            "--engine",
            engine,
            "--json",
            "-",
            "--png",
            s(png),
        ]);
        serde_json::from_str::<serde_json::Value>(&r.stdout).unwrap()
    };
    let (mp, lp) = (d.join("model.png"), d.join("lockstep.png"));
    let (mj, lj) = (run("model", &mp), run("lockstep", &lp));
    assert_eq!(lj["specialisation"]["specialised"], true, "{lj}");
    assert!(
        lj["kernel"]["batches_host_setup"].as_u64() > Some(0),
        "{lj}"
    );
    assert_eq!(mj["kernel"], lj["kernel"]);
    assert_eq!(std::fs::read(&mp).unwrap(), std::fs::read(&lp).unwrap());
}

#[test]
fn lockstep_render_rejects_vcd_and_profile() {
    for extra in [["--vcd", "w.vcd"], ["--profile", "--no-sort"]] {
        let mut a = vec!["render", "builtin:triangle", "--engine", "lockstep"];
        a.extend_from_slice(&extra);
        let r = morpho(&a);
        assert_eq!(r.code, 2, "{extra:?}: {}", r.stderr);
    }
}

/// The ball at 32×32 in lockstep with `fault` armed in the RTL from cycle `at`, in chunks
/// of `chunk` batches.
fn render_with_fault(fault: Fault, at: u64, chunk: usize, dir: &std::path::Path) -> KernelError {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((32, 32));
    opts.batch.chunk_batches = chunk;
    opts.report.compare = false;
    let arm: RtlSetup = Arc::new(move |rtl| rtl.inject(fault, at));
    let waves = WaveOptions {
        dir: dir.to_path_buf(),
        name: "fault".into(),
        window: 16,
    };
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        let e = LockstepEngine::new(s, Some(arm.clone()), Some(waves.clone()))?;
        Ok(Box::new(e))
    };
    match kernels::render::render_with(
        "builtin:icosphere:2",
        &opts,
        &mut factory,
        &mut |_, _, _| true,
    ) {
        Ok(_) => panic!("{fault:?} was not caught"),
        Err(e) => e,
    }
}

#[test]
fn injected_fault_is_reported_as_a_divergence_with_waves() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("render-lockstep-fault");
    let _ = std::fs::remove_dir_all(&dir);
    // A Z-buffer bug the random campaigns rarely reach, armed in the third of four chunks:
    // the waves' replay goes through the TinyRISC restarts.
    let at = 20_000;
    let e = render_with_fault(Fault::ZForwardPort1Dropped, at, 2, &dir);
    let KernelError::Diverged(text) = e else {
        panic!("not a divergence: {e}");
    };
    let cycle: u64 = text
        .strip_prefix("lockstep divergence in cycle ")
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no cycle: {text}"));
    assert!((at..at + 1000).contains(&cycle), "{text}");
    assert!(text.contains("): zbuf signal w1_en"), "{text}");
    assert!(text.contains("recent commands:"), "{text}");
    for name in ["fault.model.vcd", "fault.rtl.vcd"] {
        let p = dir.join(name);
        assert!(text.contains(&format!("wave: {}", p.display())), "{text}");
        let v = std::fs::read_to_string(&p).unwrap();
        assert!(
            v.contains(&format!("#{}", 10 * cycle)),
            "{name} lacks cycle {cycle}"
        );
    }
}
