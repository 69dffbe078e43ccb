//! Ctrl-C (SIGINT) stops `morpho render` cleanly: a message, exit status 130 and a valid,
//! closed VCD. Cost: about 8 s (an RTL run interrupted once its VCD is being written, a
//! model run and a lockstep run interrupted after a moment).

mod cli_common;
use cli_common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn sigint(pid: u32) {
    let st = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .expect("run kill");
    assert!(st.success());
}

/// Spawns `morpho ARGS`, waits until `ready()` holds, sends SIGINT; (status, stderr).
fn interrupt(args: &[&str], ready: impl Fn() -> bool) -> (i32, String) {
    let mut child = Command::new(MORPHO)
        .args(args)
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn morpho");
    let t0 = Instant::now();
    while !ready() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "not ready after 2 min"
        );
        assert!(child.try_wait().unwrap().is_none(), "morpho ended early");
        std::thread::sleep(Duration::from_millis(50));
    }
    sigint(child.id());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (out.status.code().unwrap_or(-1), stderr)
}

#[test]
fn ctrl_c_stops_an_rtl_render_with_a_closed_vcd() {
    let d = scratch("render-interrupt");
    let vcd = d.join("ball.vcd");
    // ~90 k cycles: 20 s of RTL, interrupted once the VCD has its first samples.
    let (code, stderr) = interrupt(
        &[
            "render",
            "builtin:icosphere:2",
            "--engine",
            "rtl",
            "--size",
            "128x128",
            "--vcd",
            s(&vcd),
        ],
        || std::fs::metadata(&vcd).is_ok_and(|m| m.len() > 200_000),
    );
    assert_eq!(code, 130, "{stderr}");
    assert!(stderr.contains("interrupted after"), "{stderr}");
    assert!(stderr.contains("VCD closed"), "{stderr}");
    let bytes = std::fs::read(&vcd).unwrap();
    let mut p = vcd::Parser::new(&bytes[..]);
    p.parse_header().expect("VCD header");
    let mut last = 0;
    for c in p {
        if let vcd::Command::Timestamp(t) = c.expect("VCD command") {
            last = t;
        }
    }
    // Stopped at a poll point (every 1024 RTL cycles), the final sample written there.
    assert!(last > 0 && last % (10 * 1024) == 0, "last timestamp {last}");
}

#[test]
fn ctrl_c_stops_a_model_render() {
    let t0 = Instant::now();
    let (code, stderr) = interrupt(
        &[
            "render",
            "builtin:icostream:10000000",
            "--size",
            "1024x1024",
            "--no-compare",
        ],
        || t0.elapsed() > Duration::from_millis(1500),
    );
    assert_eq!(code, 130, "{stderr}");
    assert!(stderr.contains("interrupted after"), "{stderr}");
}

#[test]
fn ctrl_c_stops_a_lockstep_render() {
    let t0 = Instant::now();
    // ~90 k cycles of lockstep (about 20 s), interrupted after a moment.
    let (code, stderr) = interrupt(
        &[
            "render",
            "builtin:icosphere:2",
            "--engine",
            "lockstep",
            "--size",
            "128x128",
            "--no-compare",
        ],
        || t0.elapsed() > Duration::from_millis(2500),
    );
    assert_eq!(code, 130, "{stderr}");
    let cycles: u64 = stderr
        .split("interrupted after ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{stderr}"));
    // Stopped at a poll point (every 1024 lockstep cycles).
    assert!(cycles > 0 && cycles % 1024 == 0, "{stderr}");
}
