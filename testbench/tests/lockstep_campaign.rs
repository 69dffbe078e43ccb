//! Random valid programs in lockstep (model vs RTL), plus the generator's own properties:
//! the rendered assembly assembles to the intended words, and shrinking gives small programs.

use model::isa::Mop;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestError, TestRunner};
use std::time::Instant;
use testbench::randprog::{self, campaign, CampaignOptions, Op, RandProgram};

/// CI campaign: at least 200 programs and 10^5 lockstep cycles (about 30-60 s here).
#[test]
fn lockstep_campaign_random_programs() {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("lockstep-campaign");
    let opts = CampaignOptions {
        cases: 260,
        seed: 0x6d6f_7270_686f,
        out: out.clone(),
        ..CampaignOptions::default()
    };
    let t = Instant::now();
    let c = campaign(&opts, None, &|_, _| {}, &|| false);
    let line = format!(
        "lockstep campaign: {} programs, {} cycles, {} divergences ({:.1} s)",
        c.programs,
        c.cycles,
        c.failure.is_some() as u32,
        t.elapsed().as_secs_f64()
    );
    // stderr shows with --nocapture; the assertion messages carry the counts otherwise.
    eprintln!("{line}");
    if let Some(f) = &c.failure {
        panic!(
            "{line}\nminimal failing program written to {:?}:\n{}",
            f.file, f.report
        );
    }
    eprintln!("lockstep campaign coverage: {}", c.coverage);
    assert!(c.programs >= 200, "{line}: too few programs");
    assert!(c.cycles >= 100_000, "{line}: too few cycles");
    // The generator reaches every part of the machine.
    let v = &c.coverage;
    let reached = [
        ("FB broadcasts", v.fb_broadcasts),
        ("wfb/wfbi", v.fb_line_writes),
        ("predicated-off ops", v.predicated_off),
        ("PBRAN sleeps", v.slept),
        ("PTARG wake-ups", v.woken),
        ("DMA words", v.dma_words),
        ("Z writes", v.z_writes),
        ("Z depth rejects", v.z_rejects),
        ("same-pixel Z pairs", v.z_same_pixel),
        ("zclr", v.z_clears),
        ("FB interlock stalls", v.fb_interlock_stalls),
    ];
    for (what, n) in reached {
        assert!(n > 0, "{line}: no {what} ({v})");
    }
}

fn mop_count(p: &RandProgram, m: Mop) -> usize {
    p.instructions()
        .iter()
        .filter(|i| i.encode() >> 31 == 1 && Mop::from_code((i.encode() >> 26) & 31) == Some(m))
        .count()
}

proptest! {
    #![proptest_config(Config { cases: 64, failure_persistence: None, ..Config::default() })]

    /// The `.s`/`.ctx` text assembles to exactly the generated words.
    #[test]
    fn rendered_programs_assemble_to_their_words(p in randprog::program(1..40)) {
        let img = p.image().map_err(TestCaseError::fail)?;
        let words = |base: u32, n: usize| -> Vec<u32> {
            (0..n as u32)
                .map(|k| {
                    img.segments
                        .iter()
                        .find_map(|s| {
                            let off = (base + k).checked_sub(s.addr)? as usize;
                            s.words.get(off).copied()
                        })
                        .unwrap_or(0xdead_beef)
                })
                .collect()
        };
        let prog: Vec<u32> = p.instructions().iter().map(|i| i.encode()).collect();
        prop_assert_eq!(words(randprog::PROGRAM, prog.len()), prog);
        prop_assert_eq!(img.entry, randprog::PROGRAM);
        let ctx = |b: &[[model::isa::Context; 8]]| -> Vec<u32> {
            b.iter().flat_map(|s| s.iter().map(|c| c.encode())).collect()
        };
        prop_assert_eq!(words(p.row_base(), 8 * p.row.len()), ctx(&p.row));
        prop_assert_eq!(words(p.col_base(), 8 * p.col.len()), ctx(&p.col));
        prop_assert_eq!(words(randprog::DATA, p.data.len()), p.data.clone());
        for c in p.row.iter().chain(&p.col).flatten() {
            prop_assert!(c.validate().is_ok(), "invalid context {}", c);
        }
    }
}

/// Shrinking a failing program gives a minimal one: a property that fails on any `zclr`
/// shrinks to a body of one operation and one all-KEEPP context per block.
#[test]
fn shrinking_gives_minimal_programs() {
    let mut runner = TestRunner::new(Config {
        cases: 256,
        max_shrink_iters: 1 << 16,
        failure_persistence: None,
        ..Config::default()
    });
    let r = runner.run(&randprog::program(1..40), |p| {
        prop_assert_eq!(mop_count(&p, Mop::Zclr), 0);
        Ok(())
    });
    let Err(TestError::Fail(_, p)) = r else {
        panic!("no program with a zclr in 256 cases: {r:?}")
    };
    assert_eq!(p.body, vec![Op::Zclr { colour: 0 }], "{p:?}");
    assert_eq!((p.row.len(), p.col.len()), (1, 1), "{p:?}");
    assert!(
        p.row
            .iter()
            .chain(&p.col)
            .flatten()
            .all(|c| c.encode() == 0),
        "contexts not simplified: {}",
        p.context_text()
    );
}
