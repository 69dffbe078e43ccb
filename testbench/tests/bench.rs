//! `morpho bench`: every engine runs the same frames and the report is well-formed JSON.
//!
//! Cost: about 60 s on 2 cores (137 s with other builds loading them), nearly all of it
//! Verilator's C++ build of the exported module (one build serves both frames); the
//! engines themselves run 300 cycles per frame (Icarus: ~2 s). Needs the tools of
//! scripts/install-tools.sh.

mod cli_common;
use cli_common::*;
use serde_json::Value;

#[test]
fn bench_runs_every_engine_on_both_frames_and_reports_json() {
    let dir = scratch("bench-engines");
    let work = dir.join("work");
    let r = morpho(&[
        "bench",
        "--cycles",
        "300",
        "--min-seconds",
        "0",
        "--json",
        "--work-dir",
        work.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "stderr: {}", r.stderr);
    let j: Value = serde_json::from_str(&r.stdout).expect("JSON report");
    assert!(j["machine"].as_str().unwrap().contains("cores"));
    let frames = j["frames"].as_array().unwrap();
    let names: Vec<&str> = frames
        .iter()
        .map(|f| f["frame"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["ball", "fill"]);
    for f in frames {
        let frame_cycles = f["frame_cycles"].as_u64().unwrap();
        assert_eq!(f["window_cycles"].as_u64(), Some(300));
        assert!(frame_cycles > 10_000, "a real frame: {frame_cycles} cycles");
        assert!(f["triangles"].as_u64().unwrap() >= 2);
        assert!(f["reference_mpixels_per_second"].as_f64().unwrap() > 0.0);
        assert!(f["reference_fragments"].as_u64().unwrap() > 1000);
        let engines = f["engines"].as_array().unwrap();
        let rows: Vec<(&str, &str)> = engines
            .iter()
            .map(|e| (e["engine"].as_str().unwrap(), e["span"].as_str().unwrap()))
            .collect();
        assert_eq!(
            rows,
            [
                ("model", "frame"),
                ("model", "window"),
                ("rtl", "window"),
                ("rtl-system", "window"),
                ("verilator", "window"),
                ("icarus", "window"),
            ]
        );
        for e in engines {
            let cycles = e["cycles"].as_u64().unwrap();
            let want = if e["span"] == "frame" {
                frame_cycles
            } else {
                300
            };
            assert_eq!(cycles, want, "{e}");
            let cps = e["cycles_per_second"].as_f64().unwrap();
            let secs = e["seconds"].as_f64().unwrap();
            assert!(cps.is_finite() && cps > 0.0 && secs > 0.0, "{e}");
            assert!((cps * secs / cycles as f64 - 1.0).abs() < 1e-6, "{e}");
            assert!(e["model_ratio"].as_f64().unwrap() > 0.0, "{e}");
            let verilog = matches!(e["engine"].as_str(), Some("verilator" | "icarus"));
            assert_eq!(e["compile_seconds"].is_f64(), verilog, "{e}");
            assert_eq!(e["startup_seconds"].is_f64(), verilog, "{e}");
        }
        assert!(f["model_over_verilator"].as_f64().unwrap() > 0.0);
        assert!(f["model_over_rtl"].as_f64().unwrap() > 0.0);
        assert!(f["model_over_rtl_system"].as_f64().unwrap() > 0.0);
        assert!(f["rtl_over_rtl_system"].as_f64().unwrap() > 0.0);
    }
    let t = &j["targets"];
    assert_eq!(t["model_over_verilator_min"].as_f64(), Some(20.0));
    assert_eq!(t["model_over_rtl_min"].as_f64(), Some(500.0));
    assert_eq!(t["model_cycles_per_second_min"].as_f64(), Some(20e6));
    for k in [
        "model_over_verilator_met",
        "model_over_rtl_met",
        "model_cycles_per_second_met",
    ] {
        assert!(t[k].is_boolean(), "{k}: {}", t[k]);
    }
    // --work-dir keeps what the simulators ran.
    for f in [
        "verilator/tb.v",
        "icarus/morphosys.v",
        "icarus/ball/stim.hex",
    ] {
        assert!(work.join(f).is_file(), "{f}");
    }
    let stim = std::fs::read_to_string(work.join("icarus/fill/stim.hex")).unwrap();
    assert_eq!(stim.lines().count(), 300);
    assert!(stim.lines().all(|l| l.len() == 33), "129-bit words");
}

#[test]
fn bench_text_table_and_the_mac_mode() {
    let r = morpho(&[
        "bench",
        "--frames",
        "fill",
        "--engines",
        "model,rtl",
        "--cycles",
        "200",
        "--min-seconds",
        "0",
    ]);
    assert_eq!(r.code, 0, "stderr: {}", r.stderr);
    assert!(
        r.stdout.contains("frame fill: builtin:overlap at 64x64"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("model/RTL = "), "{}", r.stdout);
    assert!(r.stdout.contains("reference renderer: "), "{}", r.stdout);
    assert!(
        r.stdout.contains("model/Verilator >= 20x not measured"),
        "{}",
        r.stdout
    );

    let r = morpho(&["bench", "model", "--cycles", "10000", "--json"]);
    assert_eq!(r.code, 0, "stderr: {}", r.stderr);
    let j: Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(j["cycles"].as_u64(), Some(10000));

    for bad in [
        &["bench", "--cycles", "0"][..],
        &["bench", "--engines", "gpu"],
        &["bench", "--min-seconds", "-1"],
    ] {
        assert_eq!(morpho(bad).code, 2, "{bad:?}");
    }
}
