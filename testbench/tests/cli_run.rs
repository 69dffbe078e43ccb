//! `morpho run`, `bench`, `convert` and `info` through the binary.

mod cli_common;
use cli_common::*;

#[test]
fn run_model_halts_and_reports() {
    let d = scratch("run-model");
    let hex = sample_image(&d);
    let vcd = d.join("w/run.vcd");
    let r = ok(&["run", s(&hex), "--vcd", s(&vcd)]);
    assert!(r.stdout.starts_with("halted after "), "{}", r.stdout);
    assert!(r.stdout.contains("DMA: "), "{}", r.stdout);
    let text = std::fs::read_to_string(&vcd).unwrap();
    assert!(text.contains("$scope module morpho $end"), "VCD scope");
    let j = ok(&["run", s(&hex), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&j.stdout).unwrap();
    assert_eq!(v["outcome"], "halted");
    assert!(v["cycles"].as_u64().unwrap() > 0);
}

#[test]
fn run_cycle_limit_is_an_error() {
    let d = scratch("run-limit");
    let src = d.join("spin.s");
    std::fs::write(&src, "loop: j loop\n").unwrap();
    let hex = d.join("spin.hex");
    ok(&["asm", s(&src), "-o", s(&hex), "-q"]);
    let r = morpho(&["run", s(&hex), "--max-cycles", "1000"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stdout.contains("cycle limit reached: 1000 cycles"),
        "{}",
        r.stdout
    );
    assert!(
        r.stderr.contains("no halt within 1000 cycles"),
        "{}",
        r.stderr
    );
}

#[test]
fn run_rejects_bad_images_and_sizes() {
    let d = scratch("run-bad");
    let bad = d.join("bad.hex");
    std::fs::write(&bad, "@0\nzz\n").unwrap();
    let r = morpho(&["run", s(&bad)]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("bad.hex"), "{}", r.stderr);
    let hex = sample_image(&d);
    let r = morpho(&["run", s(&hex), "--zbuffer", "0x64"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn bench_model_reports_throughput() {
    let r = ok(&["bench", "model", "--cycles", "20000", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["cycles"].as_u64(), Some(20000));
    assert!(v["cycles_per_second"].as_f64().unwrap() > 0.0);
}

#[test]
fn convert_and_info_round_trip() {
    let d = scratch("convert");
    let tri = d.join("ball.tri");
    let r = ok(&["convert", "builtin:icosphere:2", s(&tri)]);
    assert!(r.stdout.contains("320 triangles"), "{}", r.stdout);
    let ply = d.join("ball.ply");
    ok(&["convert", "--ascii-ply", s(&tri), s(&ply)]);
    let j = ok(&["info", s(&ply), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&j.stdout).unwrap();
    assert_eq!(v["triangles"].as_u64(), Some(320));
    assert_eq!(v["format"], "ply ascii");
    let r = morpho(&["info", "builtin:nosuch"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("builtin:nosuch"), "{}", r.stderr);
}

#[test]
fn export_verilog_writes_a_top_module() {
    let d = scratch("export");
    let v = d.join("m.v");
    let r = ok(&[
        "export-verilog",
        "-o",
        s(&v),
        "--zbuffer",
        "8x8",
        "--fb-depth",
        "64",
    ]);
    assert!(r.stdout.contains("lines of Verilog"), "{}", r.stdout);
    assert!(
        r.stdout.contains("the system, TinyRISC reset pc 0"),
        "{}",
        r.stdout
    );
    let text = std::fs::read_to_string(&v).unwrap();
    assert!(text.contains("module top"), "no top module");
    // The whole system by default: the TinyRISC's fetch port, the reset pc in the header.
    assert!(text.contains("imem_addr"), "no TinyRISC in the system");
    assert!(text.contains("RESET PC: the TinyRISC starts at pc 0x0"));
    let m = d.join("module.v");
    let r = ok(&[
        "export-verilog",
        "--module",
        "-o",
        s(&m),
        "--zbuffer",
        "8x8",
    ]);
    assert!(
        r.stdout.contains("the reconfigurable module"),
        "{}",
        r.stdout
    );
    let text = std::fs::read_to_string(&m).unwrap();
    assert!(text.contains("module top") && text.contains("cmd_instr"));
    assert!(!text.contains("imem_addr"), "--module has no TinyRISC");
    let r = morpho(&["export-verilog", "-o", s(&v), "--fb-depth", "100"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("power of two"), "{}", r.stderr);
}

#[test]
fn run_rtl_matches_the_model_report() {
    // The model's TinyRISC drives the rust-hdl module: same cycles, registers and counters.
    let d = scratch("run-rtl");
    let hex = sample_image(&d);
    let m = ok(&["run", s(&hex), "--json"]);
    let vcd = d.join("rtl.vcd");
    let r = ok(&[
        "run",
        s(&hex),
        "--engine",
        "rtl",
        "--json",
        "--vcd",
        s(&vcd),
    ]);
    let mv: serde_json::Value = serde_json::from_str(&m.stdout).unwrap();
    let rv: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(mv["outcome"], "halted");
    assert_eq!(mv, rv, "model and RTL reports differ");
    let text = std::fs::read_to_string(&vcd).unwrap();
    assert!(text.contains("$scope module morpho $end"), "VCD scope");
}

#[test]
fn render_writes_png_into_new_folders() {
    let d = scratch("render");
    let png = d.join("new/dir/ball.png");
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--engine",
        "model",
        "--size",
        "48x48",
        "--png",
        s(&png),
    ]);
    assert!(r.stdout.contains("0 coverage mismatches"), "{}", r.stdout);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    // --engine rtl|both: testbench/tests/cli_render.rs.
}
