//! The `ztie` extension (docs/architecture.md §4.7, §7) against the model: random
//! Z-buffer programs in lockstep (module and system), depth-ladder programs whose cells load
//! order keys from the frame buffer (`ZSTOR #0` on an FB bus B broadcast) before tying on
//! one pixel, and the kernel in lockstep on the stiff suite's coplanar overlap, which then
//! matches the reference exactly. Cost: about 30 s in the test profile.

mod cli_common;
use cli_common::*;
use model::arch::Arch;
use model::isa::{Context, Dist, FbRef, Lines, RowCol};
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{Config as PtConfig, RngAlgorithm, TestRng, TestRunner};
use testbench::randprog::{
    campaign_with, check_arch, check_system_arch, z_program, CampaignOptions, Engines, Focus, Op,
    Setups,
};

fn ztie() -> Arch {
    Arch::parse("ztie").unwrap()
}

#[test]
fn ztie_random_programs_agree_in_lockstep() {
    let opts = CampaignOptions {
        cases: 16,
        seed: 0x26_71e,
        focus: Focus::Zbuffer,
        engines: Engines::SystemEvery(4),
        arch: ztie(),
        out: std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("ztie-campaign"),
        ..CampaignOptions::default()
    };
    let c = campaign_with(&opts, Setups::default(), &|_, _| {}, &|| false);
    if let Some(f) = &c.failure {
        panic!("ztie diverged:\n{}", f.report);
    }
    assert_eq!(c.programs, 16);
    assert!(c.coverage.z_writes >= 100, "{}", c.coverage);
}

/// Depth-ladder programs (ties on every row where the step is 0) with a key load first:
/// the FB's bank 1 from the program's data, then `ZSTOR r0 #0` broadcast to every row with
/// each cell's own entry on bus B (`sbcb`, one datum per cell), so cells tie with different
/// keys; then the program, and a clear and the program again (keys cleared to 0).
#[test]
fn ztie_keyed_ties_agree_in_lockstep() {
    let mut runner = TestRunner::new_with_rng(
        PtConfig::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &[0x7e; 32]),
    );
    let mut writes = 0;
    for k in 0..6 {
        let mut p = z_program(8..16).new_tree(&mut runner).unwrap().current();
        let key_ctx = p.row.len() as u8;
        p.row.push([Context::zstor(0, 0); 8]);
        let load = (0..8u8).map(|l| Op::Sbcb {
            lines: Lines {
                rc: RowCol::Row,
                only: Some(l),
            },
            ctx: key_ctx,
            fb: FbRef {
                set: 0,
                addr: 8 * l as u16,
                dist: Dist::PerCell,
            },
            bank: 1,
        });
        let body = std::mem::take(&mut p.body);
        let mut ops = vec![
            Op::Dwait,
            Op::Ldfb {
                set: 0,
                bank: 1,
                entry: 0,
                off: 0,
                words: 32,
            },
            Op::Dwait,
        ];
        ops.extend(load);
        ops.extend(body.iter().cloned());
        ops.push(Op::Zclr { colour: 0x123 });
        ops.extend(body);
        p.body = ops;
        let r = match k % 2 {
            0 => check_arch(&p, ztie(), 200_000, None),
            _ => check_system_arch(&p, ztie(), 200_000, None),
        };
        let (_, cov) = r.unwrap_or_else(|e| panic!("program {k}: {e}\n{p:?}"));
        writes += cov.z_writes;
    }
    assert!(writes > 0, "the programs write the Z-buffer");
}

/// `render FILE --json -` of the coplanar overlap on `engine` and `arch`: report and PNG.
fn coplanar(dir: &std::path::Path, engine: &str, arch: &str) -> (serde_json::Value, Vec<u8>) {
    let case = kernels::studies::stiff::cases()
        .into_iter()
        .find(|c| c.name == "coplanar-overlap")
        .unwrap();
    let tri = dir.join("coplanar.tri");
    std::fs::write(&tri, kernels::studies::stiff::tri_text(&case)).unwrap();
    let png = dir.join(format!("{engine}-{arch}.png"));
    let r = ok(&[
        "render",
        s(&tri),
        "--size",
        "64x64",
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
fn kernel_on_ztie_agrees_in_lockstep_and_matches_the_reference() {
    let d = scratch("ztie-kernel");
    let (base, base_png) = coplanar(&d, "model", "base");
    let (model, model_png) = coplanar(&d, "model", "ztie");
    let (ls, ls_png) = coplanar(&d, "lockstep", "ztie");
    assert_eq!(ls["kernel"]["cycles"], model["kernel"]["cycles"]);
    assert_eq!(ls_png, model_png, "lockstep and model images");
    let err = |j: &serde_json::Value| j["error"]["max_abs_error"].as_u64().unwrap();
    assert_eq!(err(&model), 0, "ztie: the reference's image");
    assert!(err(&base) > 100, "base: a tie won by either");
    assert_ne!(model_png, base_png);
}
