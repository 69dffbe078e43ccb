//! `morpho render --engine rtl|both`, chunked renders and the viewport limit. Cost: about
//! 15 s (three RTL runs of 14–20 k cycles at ~4.5 k cycles/s; the rest is model-fast).

mod cli_common;
use cli_common::*;

fn json(r: &Run) -> serde_json::Value {
    serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("{e}: {}", r.stdout))
}

/// The whole VCD parses and its last timestamp is the run's final sample (10 per cycle).
/// `morpho render builtin:icosphere:2 --size 48x48 --json - --png PNG EXTRA…`, as JSON.
fn ball_json(png: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let mut a = vec![
        "render",
        "builtin:icosphere:2",
        "--size",
        "48x48",
        "--json",
        "-",
        "--png",
        s(png),
    ];
    a.extend_from_slice(extra);
    json(&ok(&a))
}

fn assert_closed_vcd(path: &std::path::Path) -> u64 {
    let bytes = std::fs::read(path).unwrap();
    let mut p = vcd::Parser::new(&bytes[..]);
    p.parse_header().expect("VCD header");
    let mut last = None;
    for c in p {
        if let vcd::Command::Timestamp(t) = c.expect("VCD command") {
            last = Some(t);
        }
    }
    last.expect("VCD has samples")
}

#[test]
fn both_engines_agree_and_write_two_vcds() {
    let d = scratch("render-both");
    let vcd = d.join("w/tri.vcd");
    let r = ok(&[
        "render",
        "builtin:triangle",
        "--engine",
        "both",
        "--size",
        "16x16",
        "--vcd",
        s(&vcd),
        "--png",
        s(&d.join("tri.png")),
    ]);
    assert!(
        r.stdout
            .contains("model and RTL agree: identical image, Z-buffer and cycle count"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("engine Both"), "{}", r.stdout);
    let cycles: u64 = r
        .stdout
        .split("cycles ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .expect("cycle count in the summary");
    for name in ["tri.model.vcd", "tri.rtl.vcd"] {
        let p = d.join("w").join(name);
        assert!(r.stdout.contains(s(&p)), "{}", r.stdout);
        assert_eq!(assert_closed_vcd(&p), 10 * cycles, "{name}");
    }
}

#[test]
fn rtl_png_equals_model_png() {
    let d = scratch("render-rtl");
    let (m, r) = (d.join("model.png"), d.join("rtl.png"));
    let run = |engine: &str, png: &std::path::Path| {
        json(&ok(&[
            "render",
            "builtin:overlap",
            "--size",
            "16x16",
            "--json",
            "-",
            "--engine",
            engine,
            "--png",
            s(png),
        ]))
    };
    let (mj, rj) = (run("model", &m), run("rtl", &r));
    assert_eq!(rj["engine"], "rtl");
    assert_eq!(mj["kernel"]["cycles"], rj["kernel"]["cycles"]);
    assert_eq!(mj["kernel"]["fragments"], rj["kernel"]["fragments"]);
    assert_eq!(std::fs::read(&m).unwrap(), std::fs::read(&r).unwrap());
}

#[test]
fn host_setup_renders_the_same_image() {
    // The cells' edge setup (cell-mode batches) and the host's (--host-setup): same PNG,
    // the report says who set up each batch; both engines agree in host mode too.
    let d = scratch("render-host-setup");
    let (c, h) = (d.join("cells.png"), d.join("host.png"));
    let cj = ball_json(&c, &[]);
    let hj = ball_json(&h, &["--host-setup", "--engine", "both"]);
    let batches = cj["kernel"]["batches"].as_u64().unwrap();
    assert!(batches > 1);
    assert_eq!(cj["kernel"]["batches_host_setup"], 0);
    assert_eq!(hj["kernel"]["batches_host_setup"], batches);
    assert_eq!(std::fs::read(&c).unwrap(), std::fs::read(&h).unwrap());
    // The in-cell setup costs array cycles per batch.
    assert!(cj["kernel"]["cycles"].as_u64() > hj["kernel"]["cycles"].as_u64());
    let text = ok(&["render", "builtin:icosphere:2", "--size", "48x48"]).stdout;
    assert!(
        text.contains(&format!(
            "edge setup: {batches} batches in the cells, 0 on the host"
        )),
        "{text}"
    );
}

#[test]
fn both_engines_agree_on_host_and_cell_mode_batches() {
    // The stiff suite's far-off-screen triangle (a vertex beyond the 16-bit grid: its
    // batch goes in host mode) among 70 one-pixel ones (cell mode): the model and the RTL
    // take both branches of the batch start and still agree.
    let cases = kernels::studies::stiff::cases();
    let get = |n: &str| cases.iter().find(|c| c.name == n).expect("stiff case");
    let mut case = get("far-off-screen").clone();
    let small = get("one-pixel").tris[0];
    case.tris.extend(std::iter::repeat_n(small, 70));
    let d = scratch("render-mixed-modes");
    let tri = d.join("mixed.tri");
    std::fs::write(&tri, kernels::studies::stiff::tri_text(&case)).unwrap();
    let r = ok(&["render", s(&tri), "--engine", "both", "--json", "-"]);
    let j = json(&r);
    let (batches, host) = (
        j["kernel"]["batches"].as_u64().unwrap(),
        j["kernel"]["batches_host_setup"].as_u64().unwrap(),
    );
    assert!(
        0 < host && host < batches,
        "{host} of {batches} batches in host mode"
    );
    assert!(r.stderr.contains("model and RTL agree"), "{}", r.stderr);
    assert_eq!(j["kernel"]["overflow_events"], 0);
    assert_eq!(j["error"]["coverage_mismatches"], 0);
}

#[test]
fn cell_planes_agree_on_both_engines() {
    // --cell-planes: the cells also set up the attribute planes (docs/kernels.md §3.3).
    // The ball: every batch so, the model and the RTL agree, no overflow, the reference's
    // coverage; the report says who set up the planes.
    let d = scratch("render-cell-planes");
    let j = ball_json(
        &d.join("planes.png"),
        &["--cell-planes", "--engine", "both"],
    );
    let batches = j["kernel"]["batches"].as_u64().unwrap();
    assert_eq!(j["kernel"]["batches_cell_planes"], batches);
    assert_eq!(j["kernel"]["overflow_events"], 0);
    assert_eq!(j["error"]["coverage_mismatches"], 0);
    assert!(j["error"]["max_abs_error"].as_u64().unwrap() <= 1);
    let text = ok(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        "48x48",
        "--cell-planes",
    ])
    .stdout;
    assert!(
        text.contains(&format!(
            "attribute planes: {batches} batches in the cells, 0 on the host"
        )),
        "{text}"
    );
    // A batch in host mode (the far-off-screen vertex) among cell-planes ones: all three
    // branches of the batch start, and both engines still agree.
    let cases = kernels::studies::stiff::cases();
    let get = |n: &str| cases.iter().find(|c| c.name == n).expect("stiff case");
    let mut case = get("far-off-screen").clone();
    let small = get("one-pixel").tris[0];
    case.tris.extend(std::iter::repeat_n(small, 70));
    let tri = d.join("mixed.tri");
    std::fs::write(&tri, kernels::studies::stiff::tri_text(&case)).unwrap();
    let r = ok(&[
        "render",
        s(&tri),
        "--engine",
        "both",
        "--cell-planes",
        "--json",
        "-",
    ]);
    let j = json(&r);
    let (batches, host, planes) = (
        j["kernel"]["batches"].as_u64().unwrap(),
        j["kernel"]["batches_host_setup"].as_u64().unwrap(),
        j["kernel"]["batches_cell_planes"].as_u64().unwrap(),
    );
    assert!(
        0 < host && 0 < planes && host + planes == batches,
        "{host} host, {planes} planes of {batches}"
    );
    assert!(r.stderr.contains("model and RTL agree"), "{}", r.stderr);
    assert_eq!(j["kernel"]["overflow_events"], 0);
    assert_eq!(j["error"]["coverage_mismatches"], 0);
}

#[test]
fn chunked_render_keeps_the_image() {
    // The ball's batches in kernel runs of 2: same image, re-entry costs cycles.
    let d = scratch("render-chunks");
    let run = |chunk: &str, png: &str| ball_json(&d.join(png), &["--chunk-batches", chunk]);
    let one = run("2048", "one.png");
    let five = run("2", "five.png");
    assert_eq!(one["kernel"]["chunks"], 1);
    let (batches, runs) = (
        one["kernel"]["batches"].as_u64().unwrap(),
        five["kernel"]["chunks"].as_u64().unwrap(),
    );
    // Every run but the last takes 2 batches; the last takes the rest of the scene.
    assert!(
        batches >= 6 && runs >= 3 && runs <= batches / 2,
        "{batches} batches, {runs} runs"
    );
    assert_eq!(five["kernel"]["batches"].as_u64().unwrap(), batches);
    assert_eq!(one["kernel"]["fragments"], five["kernel"]["fragments"]);
    let (c1, c5) = (
        one["kernel"]["cycles"].as_u64().unwrap(),
        five["kernel"]["cycles"].as_u64().unwrap(),
    );
    // Per re-entry: contexts reloaded, the first batch's data not overlapped (~3 k cycles).
    assert!(c5 > c1 && c5 - c1 < (runs - 1) * 4000, "{c1} → {c5}");
    assert_eq!(
        std::fs::read(d.join("one.png")).unwrap(),
        std::fs::read(d.join("five.png")).unwrap()
    );
}

#[test]
fn both_engines_agree_on_a_chunked_render() {
    // The RTL restarts its TinyRISC per chunk with the Z-buffer kept, as the model does.
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--engine",
        "both",
        "--size",
        "16x16",
        "--chunk-batches",
        "2",
        "--no-sort",
    ]);
    assert!(r.stdout.contains("model and RTL agree"), "{}", r.stdout);
    assert!(r.stdout.contains("kernel runs"), "{}", r.stdout);
}

#[test]
fn viewport_limit_is_clear() {
    for (size, message) in [
        (
            "8192x64",
            "larger than the hardware supports: the Z-buffer is at most 4096x4096",
        ),
        (
            "0x64",
            "viewport 0x64 is empty: width and height must be 1..=4096",
        ),
    ] {
        for engine in ["model", "rtl", "both"] {
            let r = morpho(&[
                "render",
                "builtin:triangle",
                "--engine",
                engine,
                "--size",
                size,
            ]);
            assert_eq!(r.code, 2, "{}", r.stderr);
            assert!(r.stderr.contains(message), "{}", r.stderr);
        }
    }
    let r = morpho(&[
        "render",
        "builtin:triangle",
        "--profile",
        "--engine",
        "rtl",
        "--size",
        "8x8",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}
