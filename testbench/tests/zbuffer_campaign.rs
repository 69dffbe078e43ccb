//! CI campaigns with coverage minimums: one with a fixed seed, one seeded from the commit
//! under test (`MORPHO_CAMPAIGN_SEED`, else `git rev-parse HEAD`), so every commit also
//! runs programs no earlier commit ran. The seed is printed: `morpho fuzz-equiv --cases N
//! --seed S` reproduces a failure. The minimums are what makes a passing campaign mean
//! something for the Z-buffer (same-pixel pairs, forwarding, ties) and the array (every
//! context op and mux source executed).

use std::time::Instant;
use testbench::randprog::{campaign, CampaignOptions};

const CASES: u32 = 120;

fn commit_seed() -> (u64, String) {
    if let Some(s) = std::env::var("MORPHO_CAMPAIGN_SEED")
        .ok()
        .and_then(|s| s.trim().parse().ok())
    {
        return (s, "MORPHO_CAMPAIGN_SEED".into());
    }
    let head = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    match head
        .as_deref()
        .and_then(|h| u64::from_str_radix(h.get(..16)?, 16).ok())
    {
        Some(s) => (s, format!("commit {}", head.unwrap_or_default())),
        None => (0x7a63_6865_636b, "fallback (no git)".into()),
    }
}

fn run(seed: u64, origin: &str) {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("zcampaign-{seed}"));
    let opts = CampaignOptions {
        cases: CASES,
        seed,
        out,
        ..CampaignOptions::default()
    };
    let t = Instant::now();
    let c = campaign(&opts, None, &|_, _| {}, &|| false);
    let line = format!(
        "campaign seed {seed} ({origin}): {} programs, {} cycles, {} divergences ({:.1} s); \
         reproduce: morpho fuzz-equiv --cases {CASES} --seed {seed}",
        c.programs,
        c.cycles,
        c.failure.is_some() as u32,
        t.elapsed().as_secs_f64()
    );
    eprintln!("{line}\ncoverage: {}", c.coverage);
    if let Some(f) = &c.failure {
        panic!(
            "{line}\nminimal failing program {:?}:\n{}",
            f.file, f.report
        );
    }
    let v = &c.coverage;
    // About half of what the two campaigns measured (docs/verification.md), so another
    // commit's seed passes too.
    let minimums = [
        ("Z writes", v.z_writes, 2_000),
        ("same-pixel pairs", v.z_same_pixel, 1_000),
        ("forwarding hits", v.z_forward_hits, 1_000),
        ("ties", v.z_ties, 1_000),
        ("FB-interlock stalls", v.fb_interlock_stalls, 1_500),
        ("zclr", v.z_clears, 400),
        ("Z depth rejects", v.z_rejects, 1_000),
        ("asleep cell-cycles", v.slept, 3_000),
        ("PTARG wake-ups", v.woken, 3_000),
    ];
    for (what, n, min) in minimums {
        assert!(n >= min, "{line}: {what} {n} < {min}\n{v}");
    }
    assert!(
        v.missing().is_empty(),
        "{line}: never executed: {:?}\n{v}",
        v.missing()
    );
}

#[test]
fn fixed_seed_campaign_reaches_the_coverage_minimums() {
    run(0x5a_6275_6666, "fixed");
}

#[test]
fn commit_seeded_campaign_reaches_the_coverage_minimums() {
    let (seed, origin) = commit_seed();
    run(seed, &origin);
}
