//! The `fastclear` extension (docs/architecture.md §4.7, §7) against the model, and the
//! design-space tools around it: random programs with clears between Z writes in lockstep
//! (module and system, the epoch wrapping to the full clear), the kernel in lockstep on a
//! small scene with the base machine's image, and `morpho explore` through the CLI. Cost:
//! about 20 s (30 random programs, a 16x16 lockstep render, four model renders, a 32x32
//! explore).

mod cli_common;
use cli_common::*;
use model::arch::Arch;
use model::isa::{Lines, RowCol};
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config as PtConfig, RngAlgorithm, TestRng, TestRunner};
use testbench::randprog::{
    campaign_with, check_arch, check_system_arch, z_program, CampaignOptions, Engines, Focus, Op,
    Setups,
};

fn fast() -> Arch {
    Arch::parse("fastclear").unwrap()
}

#[test]
fn fastclear_random_programs_agree_in_lockstep() {
    let opts = CampaignOptions {
        cases: 24,
        seed: 0x26_fa57,
        focus: Focus::Zbuffer,
        engines: Engines::SystemEvery(4),
        arch: fast(),
        out: std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fastclear-campaign"),
        ..CampaignOptions::default()
    };
    let c = campaign_with(&opts, Setups::default(), &|_, _| {}, &|| false);
    if let Some(f) = &c.failure {
        panic!("fastclear diverged:\n{}", f.report);
    }
    let v = &c.coverage;
    eprintln!("{} programs, {} cycles; {v}", c.programs, c.cycles);
    assert_eq!(c.programs, 24);
    assert!(v.z_clears >= 100 && v.z_writes >= 500, "{v}");
}

/// Z-heavy programs rewritten as three loops of eight rounds of (zclr, the program's first
/// operations, its row contexts broadcast): 24 clears between Z writes, so the epoch wraps (the 16th clear is the full
/// one) with writes and reads on both sides; module and system lockstep.
#[test]
fn fastclear_epoch_wraps_between_z_writes_in_lockstep() {
    let mut runner = TestRunner::new_with_rng(
        PtConfig::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &[26; 32]),
    );
    let (mut writes, mut clears) = (0, 0);
    for k in 0..6 {
        let mut p = z_program(8..20).new_tree(&mut runner).unwrap().current();
        let leaves: Vec<Op> = (p.body.iter())
            .filter(|o| !matches!(o, Op::Loop { .. }))
            .take(6)
            .cloned()
            .collect();
        // The program's first operations, then every row context on all rows and row by
        // row (the ZSTOR contexts among them write, pairs on one pixel included).
        let rows = p.row.len() as u8;
        let all = |ctx, only| Op::Cbcast {
            lines: Lines {
                rc: RowCol::Row,
                only,
            },
            ctx,
        };
        let round = |colour: u16| {
            let mut body = vec![Op::Zclr { colour }];
            body.extend(leaves.iter().cloned());
            body.extend((0..rows).map(|k| all(k, None)));
            body.extend((0..rows).flat_map(|k| (0..8).map(move |l| all(k, Some(l)))));
            Op::Loop { n: 8, body }
        };
        p.body = vec![Op::Dwait, round(0x111), round(0x2222), round(0x3333)];
        let r = match k % 2 {
            0 => check_arch(&p, fast(), 200_000, None),
            _ => check_system_arch(&p, fast(), 200_000, None),
        };
        let (_, cov) = r.unwrap_or_else(|e| panic!("program {k}: {e}\n{p:?}"));
        writes += cov.z_writes;
        clears += cov.z_clears;
    }
    eprintln!("{clears} clears, {writes} Z writes");
    assert!(clears >= 6 * 24, "{clears} clears");
    assert!(writes > 0, "the rounds write the Z-buffer");
}

/// `render --json -` of the ball at `size` on `engine` and `arch`: the report and the PNG.
fn ball(
    dir: &std::path::Path,
    engine: &str,
    arch: &str,
    size: &str,
) -> (serde_json::Value, Vec<u8>) {
    let png = dir.join(format!("{engine}-{arch}.png"));
    let r = ok(&[
        "render",
        "builtin:icosphere:2",
        "--size",
        size,
        "--engine",
        engine,
        "--arch",
        arch,
        "--json",
        "-",
        "--png",
        s(&png),
    ]);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    (j, std::fs::read(&png).unwrap())
}

#[test]
fn kernel_on_fastclear_agrees_in_lockstep_with_the_base_image() {
    let d = scratch("fastclear-kernel");
    let (base, base_png) = ball(&d, "model", "base", "16x16");
    let (model, model_png) = ball(&d, "model", "fastclear", "16x16");
    let (ls, ls_png) = ball(&d, "lockstep", "fastclear", "16x16");
    assert_eq!(ls["kernel"]["cycles"], model["kernel"]["cycles"]);
    assert_eq!(ls_png, model_png, "lockstep and model images");
    assert_eq!(
        model_png, base_png,
        "fastclear draws the base machine's image"
    );
    let c = |j: &serde_json::Value, k: &str| j["kernel"][k].as_u64().unwrap();
    // The base machine's clear is W·H/2 cycles, the fast one a single cycle.
    assert_eq!(c(&base, "clear_cycles"), 16 * 16 / 2);
    assert_eq!(c(&model, "clear_cycles"), 1);
    // At 16x16 the clear hides behind the first DMA load; at 64x64 (2048 cycles) it does not.
    assert!(c(&model, "cycles") <= c(&base, "cycles"));
    let (base, base_png) = ball(&d, "model", "base", "64x64");
    let (model, model_png) = ball(&d, "model", "fastclear", "64x64");
    assert_eq!(model_png, base_png);
    let saved = c(&base, "cycles") - c(&model, "cycles");
    assert!(
        saved > 0 && saved < 2048,
        "{saved} cycles saved of the 2048-cycle clear"
    );
}

#[test]
fn explore_reports_each_variant_with_its_cost_and_front() {
    let d = scratch("explore");
    let (json, svg) = (d.join("e.json"), d.join("e.svg"));
    let r = ok(&[
        "explore",
        "builtin:icosphere:2",
        "--size",
        "32x32",
        "--arch",
        "base,fastclear,ztie",
        "--json",
        s(&json),
        "--svg",
        s(&svg),
    ]);
    assert!(
        r.stdout.contains("fastclear") && r.stdout.contains("RAM bits"),
        "{}",
        r.stdout
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    let (b, f, t) = (&rows[0], &rows[1], &rows[2]);
    assert_eq!(t["arch"].as_str(), Some("ztie"));
    assert_eq!(
        (b["arch"].as_str(), f["arch"].as_str()),
        (Some("base"), Some("fastclear"))
    );
    let n = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    assert!(n(f, "cycles") < n(b, "cycles"));
    assert_eq!(n(b, "clear_cycles"), 512.0);
    let bits = |r: &serde_json::Value| n(&r["cost"], "flip_flops") + n(&r["cost"], "ram_bits");
    assert!(bits(f) > bits(b), "the tags cost RAM");
    assert_eq!(
        n(&f["cost"], "ram_bits") - n(&b["cost"], "ram_bits"),
        (8 * 512 * 4) as f64
    );
    // ztie: its keys (banked like depth, 16 bits) and 1 088 flip-flops; no tie in the
    // ball, so no faster than base (the batch starts' key load costs a few cycles).
    assert_eq!(
        n(&t["cost"], "ram_bits") - n(&b["cost"], "ram_bits"),
        (8 * 512 * 16) as f64
    );
    assert_eq!(
        n(&t["cost"], "flip_flops") - n(&b["cost"], "flip_flops"),
        1088.0
    );
    assert!(n(t, "cycles") >= n(b, "cycles"));
    assert!(!t["pareto"].as_bool().unwrap());
    // Cheaper or faster: both on the front.
    assert!(b["pareto"].as_bool().unwrap() && f["pareto"].as_bool().unwrap());
    for r in rows {
        assert!(n(r, "fps") > 0.0 && n(r, "cycles_over_bound") >= 1.0);
        assert!(n(r, "program_words") > 0.0 && n(r, "contexts_row") > 0.0);
    }
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("base (Pareto)") && svg.contains("fastclear (Pareto)"));
    assert!(svg.contains("class=\"pareto\""));
    let bad = morpho(&["explore", "builtin:cube", "--arch", "lmem"]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);
    assert!(
        bad.stderr.contains("unknown architecture"),
        "{}",
        bad.stderr
    );
}
