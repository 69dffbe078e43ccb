//! Every simulated RTL bug (hdl feature `fault-injection`, `hdl::fault::Fault`) is caught by
//! a fuzz-equiv campaign (`--seed 1`, no shrinking, at most 100 programs); the Z-buffer
//! focus must catch the Z-buffer's bugs too (and is tried on the others for 30 programs). Prints the table of docs/verification.md ("Fault
//! injection"): the program and the cycle in it of the first divergence, and its signal.

use hdl::fault::Fault;
use std::sync::Arc;
use testbench::lockstep::RtlSetup;
use testbench::randprog::{campaign, CampaignOptions, Focus};

/// Programs a campaign may take to catch a bug; the Z focus on the other blocks' bugs.
const CASES: u32 = 100;
const Z_CASES: u32 = 30;

/// (programs run, cycle of the divergence in the failing program, block and signal).
fn detect(fault: Fault, at: u64, focus: Focus, cases: u32) -> Option<(u64, u64, String)> {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fault-campaign");
    let setup: RtlSetup = Arc::new(move |rtl| rtl.inject(fault, at));
    let opts = CampaignOptions {
        cases,
        seed: 1,
        out,
        max_shrink_iters: 0,
        focus,
        ..CampaignOptions::default()
    };
    let c = campaign(&opts, Some(&setup), &|_, _| {}, &|| false);
    let f = c.failure?;
    let d = f
        .divergence
        .unwrap_or_else(|| panic!("{fault:?}: not a divergence:\n{}", f.report));
    let cell = d
        .cell
        .map(|(r, c)| format!(" rc_{r}_{c}"))
        .unwrap_or_default();
    Some((
        c.programs,
        d.cycle,
        format!("{}{cell} {}", d.block, d.signal),
    ))
}

fn cell(r: &Option<(u64, u64, String)>, cases: u32) -> String {
    match r {
        Some((p, c, s)) => format!("program {p}, cycle {c} (`{s}`)"),
        None => format!("not caught in {cases} programs"),
    }
}

#[test]
fn every_injected_fault_is_caught_by_a_campaign() {
    let mut table = String::from(
        "| fault | block | fuzz-equiv --seed 1 | fuzz-equiv --seed 1 --focus zbuffer |\n|---|---|---|---|\n",
    );
    let mut missed = vec![];
    for f in Fault::ALL {
        let mixed = detect(f, 0, Focus::Mixed, CASES);
        // The Z focus rarely reaches some cell paths: fewer programs for the other blocks.
        let z_cases = if f.block() == "ZBuffer" {
            CASES
        } else {
            Z_CASES
        };
        let z = detect(f, 0, Focus::Zbuffer, z_cases);
        table.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            f.description(),
            f.block(),
            cell(&mixed, CASES),
            cell(&z, z_cases)
        ));
        if mixed.is_none() || (f.block() == "ZBuffer" && z.is_none()) {
            missed.push(f);
        }
    }
    eprintln!("{table}");
    assert!(missed.is_empty(), "missed {missed:?}\n{table}");
}

/// A fault armed from cycle N is dormant before it: the first divergence is at N or later,
/// and a fault never armed changes nothing.
#[test]
fn faults_are_armed_from_their_cycle() {
    let late = 100;
    let (_, c, _) = detect(Fault::CmReadCtxPlusOne, late, Focus::Mixed, CASES).expect("caught");
    assert!(c >= late, "armed at {late}, diverged at {c}");
    assert!(detect(Fault::ZCompareGe, u64::MAX, Focus::Zbuffer, 8).is_none());
}
