//! Every simulated bug is caught by lockstep. The RTL's (hdl feature `fault-injection`,
//! `hdl::fault::Fault`): by a fuzz-equiv campaign (`--seed 1`, no shrinking, at most 100
//! programs; the Z-buffer focus must catch the Z-buffer's bugs too and is tried on the others
//! for 30 programs), and by the render kernel in lockstep (the ball at 32×32) unless the
//! kernel never takes the bug's path ([`KERNEL_NEVER_REACHES`]). The model's (model feature
//! `fault-injection`, `model::sim::fault::ModelFault`): by random programs in lockstep and by
//! the kernel. Prints the tables of docs/verification.md ("Fault injection"): the program and
//! the cycle of the first divergence, and its signal. The TinyRISC's bugs
//! (`Fault::RISC`, armed on the all-RTL system): by `fuzz-equiv --focus risc` (the system
//! lockstep). The cases run on two threads.

use hdl::fault::Fault;
use kernels::engine::{EngineSetup, KernelEngine};
use kernels::{KernelError, RenderOptions};
use model::sim::fault::{ModelFault, ModelFaults};
use model::sim::Config;
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};
use std::sync::{Arc, Mutex};
use testbench::lockstep::{Lockstep, RtlSetup};
use testbench::randprog::{self, campaign, campaign_with, CampaignOptions, Engines, Focus, Setups};
use testbench::render_lockstep::LockstepEngine;
use testbench::system_lockstep::SystemSetup;

/// Programs a campaign may take to catch a bug; the Z focus on the other blocks' bugs.
const CASES: u32 = 100;
const Z_CASES: u32 = 30;

/// The bugs whose path the ball's kernel run never takes (measured; docs/verification.md
/// says why from the kernel's code): no depth ties, no `stfb`, no context reads a
/// neighbour, tags L1..L3 only; no negative value through the shifter's `>>`, spans
/// clipped to the window before ZSTOR.
const KERNEL_NEVER_REACHES: [Fault; 4] = [
    Fault::ZCompareGe,
    Fault::StfbAddrStep2,
    Fault::MuxBNorthSouth,
    Fault::WakeTagThreeBits,
];
const KERNEL_NEVER_REACHES_MODEL: [ModelFault; 2] =
    [ModelFault::FastShiftLogical, ModelFault::ZClipXInclusive];

/// (programs run, cycle of the divergence in the failing program, block and signal).
type Found = Option<(u64, u64, String)>;

fn detect(fault: Fault, at: u64, focus: Focus, cases: u32) -> Found {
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

/// A TinyRISC fault armed on the all-RTL system, against `fuzz-equiv --focus risc`.
fn detect_risc(fault: Fault, cases: u32) -> Found {
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fault-campaign-risc");
    let setup: SystemSetup = Arc::new(move |sys| sys.inject(fault, 0));
    let opts = CampaignOptions {
        cases,
        seed: 1,
        out,
        max_shrink_iters: 0,
        focus: Focus::Risc,
        engines: Engines::System,
        ..CampaignOptions::default()
    };
    let setups = Setups {
        module: None,
        system: Some(&setup),
    };
    let c = campaign_with(&opts, setups, &|_, _| {}, &|| false);
    let f = c.failure?;
    let d = f
        .divergence
        .unwrap_or_else(|| panic!("{fault:?}: not a divergence:\n{}", f.report));
    Some((c.programs, d.cycle, format!("{} {}", d.block, d.signal)))
}

#[test]
fn every_tinyrisc_fault_is_caught_by_the_system_campaign() {
    let rows = parallel(&Fault::RISC, |&f| detect_risc(f, CASES));
    let mut table =
        String::from("| fault | block | fuzz-equiv --seed 1 --focus risc |\n|---|---|---|\n");
    let mut missed = vec![];
    for (f, r) in Fault::RISC.into_iter().zip(rows) {
        table.push_str(&format!(
            "| {} | {} | {} |\n",
            f.description(),
            f.block(),
            cell(&r, CASES)
        ));
        if r.is_none() {
            missed.push(f);
        }
    }
    println!("{table}");
    assert!(missed.is_empty(), "not caught: {missed:?}\n{table}");
}

fn cell(r: &Found, cases: u32) -> String {
    match r {
        Some((p, c, s)) => format!("program {p}, cycle {c} (`{s}`)"),
        None => format!("not caught in {cases} programs"),
    }
}

/// `f` on every item, on two threads; the results in the items' order.
fn parallel<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = Mutex::new(0usize);
    let out: Mutex<Vec<(usize, R)>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = {
                    let mut n = next.lock().unwrap();
                    *n += 1;
                    *n - 1
                };
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                out.lock().unwrap().push((i, r));
            });
        }
    });
    let mut out = out.into_inner().unwrap();
    out.sort_by_key(|e| e.0);
    out.into_iter().map(|e| e.1).collect()
}

#[test]
fn every_injected_fault_is_caught_by_a_campaign() {
    let rows = parallel(&Fault::ALL, |&f| {
        let mixed = detect(f, 0, Focus::Mixed, CASES);
        // The Z focus rarely reaches some cell paths: fewer programs for the other blocks.
        let z_cases = if f.block() == "ZBuffer" {
            CASES
        } else {
            Z_CASES
        };
        let z = detect(f, 0, Focus::Zbuffer, z_cases);
        (mixed, z, z_cases)
    });
    let mut table = String::from(
        "| fault | block | fuzz-equiv --seed 1 | fuzz-equiv --seed 1 --focus zbuffer |\n|---|---|---|---|\n",
    );
    let mut missed = vec![];
    for (f, (mixed, z, z_cases)) in Fault::ALL.into_iter().zip(rows) {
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

// ---------------------------------------------------------------- the kernel ------------

/// A bug to arm for the kernel's run: in the RTL or in the model.
#[derive(Clone, Copy, Debug)]
enum Bug {
    Rtl(Fault),
    Model(ModelFault),
}

/// The ball at 32×32 under the kernel in lockstep with `bugs` armed from reset: the cycle
/// of the first divergence and its block and signal, or None if the render agrees.
fn kernel_detect(bugs: &[Bug]) -> Option<(u64, String)> {
    let mut opts = RenderOptions::default();
    opts.front.size = Some((32, 32));
    opts.report.compare = false;
    let rtl: Vec<Fault> = bugs
        .iter()
        .filter_map(|b| match *b {
            Bug::Rtl(f) => Some(f),
            Bug::Model(_) => None,
        })
        .collect();
    let model: Vec<ModelFault> = bugs
        .iter()
        .filter_map(|b| match *b {
            Bug::Model(f) => Some(f),
            Bug::Rtl(_) => None,
        })
        .collect();
    let arm: RtlSetup = Arc::new(move |m| rtl.iter().for_each(|&f| m.inject(f, 0)));
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        let setup = EngineSetup {
            cfg: Config {
                model_faults: ModelFaults::of(&model),
                ..s.cfg
            },
            kernel: s.kernel.clone(),
            vcd: None,
            profile: false,
        };
        Ok(Box::new(LockstepEngine::new(
            &setup,
            Some(arm.clone()),
            None,
        )?))
    };
    let r = kernels::render::render_with(
        "builtin:icosphere:2",
        &opts,
        &mut factory,
        &mut |_, _, _| true,
    );
    match r {
        Ok(_) => None,
        Err(KernelError::Diverged(text)) => Some(parse_divergence(&text)),
        Err(e) => panic!("{bugs:?}: not a divergence: {e}"),
    }
}

/// (cycle, "block[ rc_r_c] signal") of a divergence report's first line.
fn parse_divergence(text: &str) -> (u64, String) {
    let line = text.lines().next().unwrap_or_default();
    let cycle = line
        .strip_prefix("lockstep divergence in cycle ")
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no cycle: {text}"));
    let what = line
        .split_once("): ")
        .and_then(|(_, t)| t.split_once(':'))
        .map_or(line, |(w, _)| w)
        .replacen(" signal ", " ", 1);
    (cycle, what)
}

/// Each bug the kernel reaches is caught alone; the others, armed all at once, change
/// nothing in the whole render (so the list stays true as the kernel changes).
#[test]
fn every_injected_fault_the_kernel_reaches_is_caught_by_the_kernel_in_lockstep() {
    let unreached: Vec<Bug> = KERNEL_NEVER_REACHES
        .into_iter()
        .map(Bug::Rtl)
        .chain(KERNEL_NEVER_REACHES_MODEL.into_iter().map(Bug::Model))
        .collect();
    let mut runs: Vec<Vec<Bug>> = Fault::ALL
        .into_iter()
        .filter(|f| !KERNEL_NEVER_REACHES.contains(f))
        .map(|f| vec![Bug::Rtl(f)])
        .collect();
    runs.push(unreached);
    let found = parallel(&runs, |bugs| kernel_detect(bugs));
    let mut table =
        String::from("| fault | block | kernel in lockstep (ball, 32×32) |\n|---|---|---|\n");
    for (bugs, r) in runs.iter().zip(&found) {
        for b in bugs {
            let (desc, block) = match *b {
                Bug::Rtl(f) => (f.description(), f.block()),
                Bug::Model(f) => (f.description(), f.block()),
            };
            let what = match r {
                Some((c, s)) if bugs.len() == 1 => format!("cycle {c} (`{s}`)"),
                Some((c, s)) => format!("one of the unreached diverges: cycle {c} (`{s}`)"),
                None if bugs.len() == 1 => "not caught".into(),
                None => "not reached".into(),
            };
            table.push_str(&format!("| {desc} | {block} | {what} |\n"));
        }
    }
    eprintln!("{table}");
    let (last, reached) = found.split_last().unwrap();
    assert!(reached.iter().all(|r| r.is_some()), "{table}");
    assert!(last.is_none(), "update KERNEL_NEVER_REACHES:\n{table}");
}

// ---------------------------------------------------------------- model bugs ------------

/// Random programs (`randprog`, seed 1, mixed focus) in lockstep with the model bug `f`:
/// (program, cycle of the first divergence or the model's panic, what).
fn model_fault_detect(f: ModelFault, focus: Focus, cases: u32) -> Found {
    let cfg = Config {
        model_faults: ModelFaults::of(&[f]),
        ..randprog::config()
    };
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&1u64.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Default::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed),
    );
    let programs = randprog::focused_program(focus, CampaignOptions::default().ops);
    for p in 1..=cases as u64 {
        let prog = programs.new_tree(&mut runner).unwrap().current();
        let image = prog.image().unwrap();
        let mut ls = Lockstep::new(&image, &cfg, None).unwrap();
        while !ls.halted() && ls.cycle() < cfg.max_cycles {
            let cycle = ls.cycle();
            let step = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| ls.step(true)));
            match step {
                Err(_) => return Some((p, cycle, "model panic".into())),
                Ok(Err(e)) => panic!("{f:?}: {e}"),
                Ok(Ok(Some(d))) => {
                    let cell = d.cell.map(|(r, c)| format!(" rc_{r}_{c}"));
                    let what = format!("{}{} {}", d.block, cell.unwrap_or_default(), d.signal);
                    return Some((p, d.cycle, what));
                }
                Ok(Ok(None)) => {}
            }
        }
    }
    None
}

#[test]
fn model_faults_are_caught_by_random_programs_in_lockstep() {
    let rows = parallel(&ModelFault::ALL, |&f| {
        let z_cases = if f == ModelFault::ZClipXInclusive {
            CASES
        } else {
            Z_CASES
        };
        (
            model_fault_detect(f, Focus::Mixed, CASES),
            model_fault_detect(f, Focus::Zbuffer, z_cases),
            z_cases,
        )
    });
    let mut table = String::from(
        "| model fault | part | random programs, seed 1 | Z-buffer focus |\n|---|---|---|---|\n",
    );
    for (f, (mixed, z, z_cases)) in ModelFault::ALL.into_iter().zip(&rows) {
        table.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            f.description(),
            f.block(),
            cell(mixed, CASES),
            cell(z, *z_cases)
        ));
    }
    eprintln!("{table}");
    assert!(rows.iter().all(|r| r.0.is_some()), "{table}");
}
