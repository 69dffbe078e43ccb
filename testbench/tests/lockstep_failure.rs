//! An engine's panic or run-time error during lockstep is a finding, reported as a divergence
//! is (cycle, pc, engine, message, recent commands, VCDs of both engines; exit 1) by `morpho
//! run`, `morpho render` and `morpho fuzz-equiv` (which shrinks and saves the program). The
//! RTL is made to panic in a given cycle by the test-only hook of hdl's `fault-injection`
//! feature (the environment variable `hdl::harness::PANIC_AT_VAR`). Cost: about 15 s.

mod cli_common;
use cli_common::*;
use hdl::harness::PANIC_AT_VAR;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `morpho ARGS…` in `dir` with the RTL set to panic at the start of cycle `panic_at`.
fn morpho_in(dir: &Path, panic_at: Option<u64>, args: &[&str]) -> Run {
    let mut c = Command::new(MORPHO);
    c.args(args).current_dir(dir);
    if let Some(at) = panic_at {
        c.env(PANIC_AT_VAR, at.to_string());
    }
    let out = c.output().expect("run morpho");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// The report of the RTL's injected panic in `cycle`, once, with both VCDs `waves` (as
/// printed; relative to `dir`) reaching the cycle before it, and no crash report.
fn assert_rtl_panic_reported(r: &Run, cycle: u64, dir: &Path, waves: &[PathBuf]) {
    assert_eq!(r.code, 1, "{}", r.stderr);
    let head = format!("lockstep: the RTL panicked in cycle {cycle} (pc 0x");
    assert_eq!(r.stderr.matches(&head).count(), 1, "{}", r.stderr);
    let message = format!("injected test panic in RTL cycle {cycle} at hdl/src/harness.rs:");
    assert!(r.stderr.contains(&message), "{}", r.stderr);
    assert!(r.stderr.contains("recent commands:"), "{}", r.stderr);
    assert!(!r.stderr.contains("internal error"), "{}", r.stderr);
    assert!(!r.stderr.contains("thread '"), "{}", r.stderr);
    assert_eq!(waves.len(), 2);
    for w in waves {
        let shown = format!("wave: {}", w.display());
        assert!(r.stderr.contains(&shown), "{shown}: {}", r.stderr);
        let p = dir.join(w);
        let v = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let t = format!("#{}\n", 10 * (cycle - 1));
        assert!(v.contains(&t), "{} lacks cycle {}", p.display(), cycle - 1);
    }
}

/// waves/NAME.model.vcd and waves/NAME.rtl.vcd.
fn waves_named(name: &str) -> Vec<PathBuf> {
    ["model", "rtl"]
        .iter()
        .map(|e| Path::new("waves").join(format!("{name}.{e}.vcd")))
        .collect()
}

#[test]
fn run_lockstep_reports_an_rtl_panic_with_waves() {
    let d = scratch("lockstep-failure-run");
    let hex = sample_image(&d);
    let r = morpho_in(&d, Some(100), &["run", s(&hex), "--engine", "lockstep"]);
    assert_rtl_panic_reported(&r, 100, &d, &waves_named("sample"));
}

#[test]
fn render_lockstep_reports_an_rtl_panic_with_waves() {
    let d = scratch("lockstep-failure-render");
    let args = [
        "render",
        "builtin:icosphere:2",
        "--size",
        "32x32",
        "--engine",
        "lockstep",
        "--vcd-window",
        "50",
        "--no-compare",
    ];
    let r = morpho_in(&d, Some(3000), &args);
    let waves = waves_named("builtin-icosphere-2");
    assert_rtl_panic_reported(&r, 3000, &d, &waves);
    for w in &waves {
        let v = std::fs::read_to_string(d.join(w)).unwrap();
        assert!(
            !v.contains("#29000\n"),
            "{} starts before the window",
            w.display()
        );
    }
}

#[test]
fn fuzz_equiv_shrinks_and_saves_a_panicking_program() {
    let d = scratch("lockstep-failure-fuzz");
    let out = d.join("found");
    let r = morpho_in(
        &d,
        Some(40),
        &[
            "fuzz-equiv",
            "--cases",
            "20",
            "--seed",
            "3",
            "--out",
            s(&out),
        ],
    );
    assert!(r.stdout.contains("1 divergences"), "{}", r.stdout);
    assert!(
        r.stderr.contains("minimal failing program:"),
        "{}",
        r.stderr
    );
    let prog = out.join("fuzz-equiv-seed3.s");
    assert!(prog.exists() && out.join("fuzz-equiv-seed3.ctx").exists());
    assert!(
        r.stderr.contains(&format!("program: {}", prog.display())),
        "{}",
        r.stderr
    );
    let waves: Vec<PathBuf> = ["model", "rtl"]
        .iter()
        .map(|e| out.join(format!("fuzz-equiv-seed3.{e}.vcd")))
        .collect();
    assert_rtl_panic_reported(&r, 40, &d, &waves);
    // Shrunk: the minimal program still runs past cycle 40, with few instructions.
    let text = std::fs::read_to_string(&prog).unwrap();
    let lines = text.lines().filter(|l| !l.trim().is_empty()).count();
    assert!(lines < 120, "not shrunk ({lines} lines):\n{text}");
}

#[test]
fn a_model_run_time_error_in_lockstep_is_reported_with_waves() {
    // A DMA read outside a 4096-word memory: the model stops with its error, the RTL module
    // reads 0; a clear error with exit 1 and VCDs of both engines (here: bad input). The
    // all-RTL system checks its memory as the model does: the same error, bad input.
    let d = scratch("lockstep-failure-model");
    std::fs::write(
        d.join("far.s"),
        "        .entry main\nmain:   li $1, 0x3000\n        addi $5, $0, 0\n        \
         ldfb $1,0,0,$5,4\n        dwait\n        halt\n",
    )
    .unwrap();
    let hex = d.join("far.hex");
    let a = morpho_in(&d, None, &["asm", "far.s", "-o", s(&hex), "-q"]);
    assert_eq!(a.code, 0, "{}", a.stderr);
    let r = morpho_in(
        &d,
        None,
        &[
            "run",
            s(&hex),
            "--engine",
            "lockstep-module",
            "--mem-words",
            "4096",
        ],
    );
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("lockstep: the model stopped with an error in cycle ")
            && r.stderr
                .contains("DMA read at address 0x3000 outside memory"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("wave: waves/far.model.vcd"),
        "{}",
        r.stderr
    );
    assert!(d.join("waves/far.rtl.vcd").exists());
    let run = |engine| {
        let args = ["run", s(&hex), "--engine", engine, "--mem-words", "4096"];
        morpho_in(&d, None, &args)
    };
    let (m, l) = (run("model"), run("lockstep"));
    assert_eq!((m.code, l.code), (1, 1), "{}\n{}", m.stderr, l.stderr);
    assert!(m
        .stderr
        .contains("cycle 4, pc 0x3: DMA read at address 0x3000 outside memory"));
    assert_eq!(l.stderr, m.stderr);
}
