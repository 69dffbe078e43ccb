//! `morpho run --engine lockstep` and `morpho fuzz-equiv` through the binary.

mod cli_common;
use cli_common::*;

#[test]
fn run_lockstep_report_equals_the_model_report() {
    // Every RTL cycle of the sample program is compared with the model; on success the
    // report is the model's (same JSON as --engine model).
    let d = scratch("run-lockstep");
    let hex = sample_image(&d);
    let m = ok(&["run", s(&hex), "--json"]);
    let l = ok(&["run", s(&hex), "--engine", "lockstep", "--json"]);
    let mv: serde_json::Value = serde_json::from_str(&m.stdout).unwrap();
    let lv: serde_json::Value = serde_json::from_str(&l.stdout).unwrap();
    assert_eq!(mv["outcome"], "halted");
    assert_eq!(mv, lv, "lockstep and model reports differ");
    // --vcd belongs to the single engines.
    let r = morpho(&[
        "run",
        s(&hex),
        "--engine",
        "lockstep",
        "--vcd",
        s(&d.join("x.vcd")),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn fuzz_equiv_prints_counts() {
    let d = scratch("fuzz-equiv");
    let r = ok(&["fuzz-equiv", "--cases", "3", "--seed", "5", "--out", s(&d)]);
    assert!(
        r.stdout.contains("fuzz-equiv: 3 programs,") && r.stdout.contains("0 divergences"),
        "{}",
        r.stdout
    );
    let r = morpho(&["fuzz-equiv", "--cases", "0"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}
