//! Ctrl-C on `morpho run` (model and RTL engines): the run stops at a cycle boundary, the
//! report of the cycles run is printed, the VCD is closed (it parses to the end and its last
//! timestamp is the stopping cycle's) and the exit status is 130.

mod cli_common;
use cli_common::*;
use std::io::BufReader;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A program that never halts.
const FOREVER: &str = "loop:   addi $1, $1, 1\n        j loop\n";

/// Starts `morpho run` on FOREVER, waits until the VCD has `min_bytes`, sends SIGINT and
/// checks the exit status, messages and the VCD.
fn interrupt_run(test: &str, engine: &str, min_bytes: u64) {
    let d = scratch(test);
    let (src, hex, vcd) = (d.join("f.s"), d.join("f.hex"), d.join("run.vcd"));
    std::fs::write(&src, FOREVER).unwrap();
    ok(&["asm", s(&src), "-o", s(&hex), "-q"]);
    let child = Command::new(MORPHO)
        .args(["run", s(&hex), "--engine", engine, "--vcd", s(&vcd)])
        .args(["--max-cycles", "1000000000000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn morpho");
    // The VCD is created after the Ctrl-C handler is installed; wait for some cycles.
    let t0 = Instant::now();
    while std::fs::metadata(&vcd).map_or(0, |m| m.len()) < min_bytes {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{engine}: the VCD did not grow"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(130), "{engine}: {stderr}");

    // "… interrupted by Ctrl-C at cycle N; FILE is complete up to that cycle"
    let n: u64 = stderr
        .split("interrupted by Ctrl-C at cycle ")
        .nth(1)
        .and_then(|r| r.split(';').next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("{engine}: no stopping cycle in: {stderr}"));
    assert!(n > 0);
    assert!(
        stderr.contains(&format!("{} is complete up to that cycle", s(&vcd))),
        "{stderr}"
    );
    assert!(
        stdout.starts_with(&format!(
            "interrupted after {n} cycles (of at most 1000000000000)"
        )),
        "{stdout}"
    );
    let last = last_timestamp(&vcd);
    // The final sample is the state at the start of cycle n, at time 10·n.
    assert_eq!(last, 10 * n, "{engine}: last VCD timestamp");
}

/// Parses the whole VCD (header and every command); returns the last timestamp.
fn last_timestamp(path: &Path) -> u64 {
    let f = std::fs::File::open(path).unwrap();
    let mut p = vcd::Parser::new(BufReader::new(f));
    let header = p.parse_header().expect("VCD header");
    assert!(header.find_var(&["morpho", "cycle"]).is_some());
    let mut last = None;
    for cmd in p {
        if let vcd::Command::Timestamp(t) = cmd.expect("VCD body parses to the end") {
            last = Some(t);
        }
    }
    last.expect("a timestamp")
}

#[test]
fn ctrl_c_stops_a_model_run_cleanly() {
    // ~45 KB of header and initial values, then ~45 bytes per cycle: ~20 k cycles.
    interrupt_run("int-model", "model", 1 << 20);
}

#[test]
fn ctrl_c_stops_an_rtl_run_cleanly() {
    // ~55 bytes per cycle: ~5 k cycles, about a second of RTL simulation.
    interrupt_run("int-rtl", "rtl", 300 << 10);
}

/// True once process `pid` catches SIGINT (bit 1 of `SigCgt` in /proc/PID/status): the
/// Ctrl-C handler is installed, so a SIGINT no longer kills it outright.
fn catches_sigint(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("SigCgt:"))
                .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
        })
        .is_some_and(|mask| mask & (1 << (2 - 1)) != 0)
}

#[test]
fn ctrl_c_stops_a_lockstep_run_cleanly() {
    // Lockstep writes no VCD to watch: wait for the handler, let it run some polls
    // (~0.3 s each), interrupt. Costs about 2 s.
    let d = scratch("int-lockstep");
    let (src, hex) = (d.join("f.s"), d.join("f.hex"));
    std::fs::write(&src, FOREVER).unwrap();
    ok(&["asm", s(&src), "-o", s(&hex), "-q"]);
    let child = Command::new(MORPHO)
        .args(["run", s(&hex), "--engine", "lockstep"])
        .args(["--max-cycles", "1000000000000"])
        .current_dir(&d)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn morpho");
    let t0 = Instant::now();
    while !catches_sigint(child.id()) {
        assert!(t0.elapsed() < Duration::from_secs(60), "no Ctrl-C handler");
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(1000));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(kill.success());
    let t_int = Instant::now();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    // It stops at the next poll, well within the time a full run would take.
    assert!(t_int.elapsed() < Duration::from_secs(30), "slow to stop");
    let n: u64 = stderr
        .split("interrupted by Ctrl-C at cycle ")
        .nth(1)
        .and_then(|r| r.lines().next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no stopping cycle in: {stderr}"));
    // Stopped at a poll boundary, after at least one poll.
    assert!(
        n > 0 && n.is_multiple_of(testbench::lockstep::POLL_CYCLES),
        "{n}"
    );
    assert!(
        stdout.starts_with(&format!(
            "interrupted after {n} cycles (of at most 1000000000000)"
        )),
        "{stdout}"
    );
    assert!(!d.join("waves").exists(), "no divergence waves");
}
