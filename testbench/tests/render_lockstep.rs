//! `morpho render --engine lockstep` (the model against the all-RTL system; the library's
//! tests below drive the module lockstep, `--engine lockstep-module`): the kernel under
//! per-cycle lockstep gives the model's
//! image and report (both strategies, cell planes, chunks, host setup, the specialised
//! kernel), and a fault injected into the RTL (hdl feature `fault-injection`) is reported as
//! a divergence with its VCDs; CI's kernel lockstep campaign (over 10^6 cycles). Cost: about
//! 20 s (five lockstep renders of 14–36 k cycles and one divergence with its replay) plus the
//! campaign's, about 270 s of CPU in two threads.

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
        err.contains(
            "model and all-RTL system agree in lockstep: TinyRISC and every block, every cycle"
        ),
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

/// One kernel configuration of the CI lockstep campaign.
struct Case {
    name: &'static str,
    scene: &'static str,
    size: u32,
    tweak: fn(&mut RenderOptions),
}

/// Renders `c` on the model and in lockstep: the same image, depths and kernel report, and
/// the specialised kernel where the name says so. Returns the lockstep cycles.
fn lockstep_case(c: &Case) -> u64 {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((c.size, c.size));
    opts.report.compare = false;
    (c.tweak)(&mut opts);
    let render = |lockstep: bool| {
        let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
            Ok(if lockstep {
                Box::new(LockstepEngine::new(s, None, None)?)
            } else {
                Box::new(kernels::engine::ModelEngine::new(s)?)
            })
        };
        kernels::render::render_with(c.scene, &opts, &mut factory, &mut |_, _, _| true)
            .unwrap_or_else(|e| panic!("{}: {e}", c.name))
    };
    let (m, l) = (render(false), render(true));
    let json = |o: &kernels::RenderOutput| serde_json::to_value(&o.report.kernel).unwrap();
    assert_eq!(json(&m), json(&l), "{}", c.name);
    assert_eq!(m.framebuffer.color, l.framebuffer.color, "{}", c.name);
    assert_eq!(m.depth, l.depth, "{}", c.name);
    let spec = l
        .report
        .specialisation
        .as_ref()
        .is_some_and(|s| s.specialised);
    assert_eq!(spec, c.name.contains("specialised"), "{}", c.name);
    l.report.kernel.as_ref().unwrap().cycles
}

/// CI's kernel lockstep campaign: the ball at 32×32 with both strategies, cell planes, host
/// setup, async refill and unroll 1, the scene-specialised cube, and larger balls in chunks,
/// at least 10^6 lockstep cycles in all (with the tests above, which cover the ball with the
/// defaults, strategy 1 with cell planes, chunks and the cube with host setup). Two threads;
/// about 270 s of CPU (docs/verification.md, "CI's kernel lockstep campaign").
#[test]
fn kernel_lockstep_campaign_of_a_million_cycles() {
    use kernels::gen::Refill;
    use kernels::Strategy;
    let ball = "builtin:icosphere:2";
    let cases = [
        Case {
            name: "ball 64x64 icosphere:4, strategy 2, cell planes",
            scene: "builtin:icosphere:4",
            size: 64,
            tweak: |o| o.setup.cell_planes = true,
        },
        Case {
            name: "ball 64x64 icosphere:4, strategy 1",
            scene: "builtin:icosphere:4",
            size: 64,
            tweak: |o| o.batch.strategy = Strategy::S1,
        },
        Case {
            name: "ball 64x64 icosphere:3, strategy 1, cell planes",
            scene: "builtin:icosphere:3",
            size: 64,
            tweak: |o| {
                o.batch.strategy = Strategy::S1;
                o.setup.cell_planes = true;
            },
        },
        Case {
            name: "ball 48x48 icosphere:3, chunks of 2 batches",
            scene: "builtin:icosphere:3",
            size: 48,
            tweak: |o| o.batch.chunk_batches = 2,
        },
        Case {
            name: "ball 64x64 icosphere:3, strategy 2",
            scene: "builtin:icosphere:3",
            size: 64,
            tweak: |_| {},
        },
        Case {
            name: "ball 32x32, strategy 2, cell planes",
            scene: ball,
            size: 32,
            tweak: |o| o.setup.cell_planes = true,
        },
        Case {
            name: "ball 32x32, strategy 2, async refill",
            scene: ball,
            size: 32,
            tweak: |o| o.kernel.refill = Refill::Async(1),
        },
        Case {
            name: "ball 32x32, strategy 1",
            scene: ball,
            size: 32,
            tweak: |o| o.batch.strategy = Strategy::S1,
        },
        Case {
            name: "ball 32x32, strategy 1, cell planes, async refill",
            scene: ball,
            size: 32,
            tweak: |o| {
                o.batch.strategy = Strategy::S1;
                o.setup.cell_planes = true;
                o.kernel.refill = Refill::Async(2);
            },
        },
        Case {
            name: "ball 32x32, strategy 1, unroll 1",
            scene: ball,
            size: 32,
            tweak: |o| {
                o.batch.strategy = Strategy::S1;
                o.kernel.unroll = 1;
            },
        },
        Case {
            name: "ball 32x32, strategy 2, host setup",
            scene: ball,
            size: 32,
            tweak: |o| o.batch.host_setup = true,
        },
        Case {
            name: "cube 32x32, specialised kernel, cell planes",
            scene: "builtin:cube",
            size: 32,
            tweak: |o| o.setup.cell_planes = true,
        },
        Case {
            name: "cube 32x32, specialised kernel",
            scene: "builtin:cube",
            size: 32,
            tweak: |_| {},
        },
    ];
    let t = std::time::Instant::now();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(c) = cases.get(i) else { break };
                let t = std::time::Instant::now();
                let cycles = lockstep_case(c);
                let line = format!(
                    "{}: {cycles} lockstep cycles ({:.1} s)",
                    c.name,
                    t.elapsed().as_secs_f64()
                );
                eprintln!("{line}");
                done.lock().unwrap().push((cycles, line));
            });
        }
    });
    let done = done.into_inner().unwrap();
    let total: u64 = done.iter().map(|d| d.0).sum();
    let lines: Vec<&str> = done.iter().map(|d| d.1.as_str()).collect();
    eprintln!(
        "kernel lockstep campaign: {} renders, {total} lockstep cycles, no divergence ({:.1} s)",
        done.len(),
        t.elapsed().as_secs_f64()
    );
    assert_eq!(done.len(), cases.len());
    assert!(total >= 1_000_000, "{total} cycles:\n{}", lines.join("\n"));
}
