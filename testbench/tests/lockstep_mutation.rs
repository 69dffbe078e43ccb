//! Mutation sanity: a fault injected into one RTL cell (hdl feature `fault-injection`: the
//! cell's decoder sees mux A's select flipped, r0 -> r1) is caught by lockstep in the first
//! cycle it is observable, in that cell, on the right signal; disarmed, the run agrees.

use model::asm::assemble_kernel;
use model::asm::Source;
use model::image::MemoryImage;
use model::isa::Context;
use model::sim::{Config, Machine};
use std::sync::Arc;
use testbench::lockstep::{run_lockstep, Block, RtlSetup, Verdict, WaveOptions};

const CTX: &str = "
.block row
set 0,0 BYPSB r0 #5; set 0,1 BYPSB r0 #5; set 0,2 BYPSB r0 #5; set 0,3 BYPSB r0 #5;
set 0,4 BYPSB r0 #5; set 0,5 BYPSB r0 #5; set 0,6 BYPSB r0 #5; set 0,7 BYPSB r0 #5;
set 1,0 BYPSB r1 #9; set 1,1 BYPSB r1 #9; set 1,2 BYPSB r1 #9; set 1,3 BYPSB r1 #9;
set 1,4 BYPSB r1 #9; set 1,5 BYPSB r1 #9; set 1,6 BYPSB r1 #9; set 1,7 BYPSB r1 #9;
set 2,0 ADDAB r3 r0 #1; set 2,1 ADDAB r3 r0 #1; set 2,2 ADDAB r3 r0 #1; set 2,3 ADDAB r3 r0 #1;
set 2,4 ADDAB r3 r0 #1; set 2,5 ADDAB r3 r0 #1; set 2,6 ADDAB r3 r0 #1; set 2,7 ADDAB r3 r0 #1;
";

// Row 5 runs ADDAB r3 r0 #1 every few cycles in a loop, between idle stretches.
const PROG: &str = "
main:   addi $15, $0, __ctx_row_base
        ldctx $15,0,0,0,__ctx_row_words
        dwait
        cbcast 0,0,0,0
        cbcast 0,0,0,1
        addi $1, $0, 6
loop:   nop
        nop
        nop
        cbcast 5,1,0,2
        addi $1, $1, -1
        bne $1, $0, loop
        halt
";

fn image() -> MemoryImage {
    assemble_kernel(PROG, "mutation.s", Some(Source::new("mutation.ctx", CTX))).expect("asm")
}

/// First cycle >= `from` in which cell `i` executes `word` (from the model alone).
fn first_execution(img: &MemoryImage, cfg: &Config, i: usize, word: u32, from: u64) -> u64 {
    let mut m = Machine::with_image(cfg, img).unwrap();
    while !m.halted() {
        if m.cycle() >= from && m.module().cell(i).ctx == word {
            return m.cycle();
        }
        m.step().unwrap();
    }
    panic!("cell {i} never executes {word:#x} from cycle {from}");
}

#[test]
fn injected_mux_fault_is_caught_at_the_right_cycle_cell_and_signal() {
    let img = image();
    let cfg = Config {
        fb_depth: 64,
        z_width: 8,
        z_height: 8,
        mem_words: 1 << 12,
        max_cycles: 10_000,
        ..Config::default()
    };
    // Disarmed (the feature is on for this test crate): the engines agree.
    match run_lockstep(&img, &cfg, None, None).unwrap() {
        Verdict::Agree(r) => assert!(r.halted()),
        Verdict::Diverged(d) => panic!("disarmed fault diverged:\n{d}"),
    }

    let add = model::asm::parse_context("ADDAB r3 r0 #1").unwrap();
    assert_eq!(add, Context::decode(add.encode()).unwrap());
    let (row, col) = (5u8, 3u8);
    let cell = 8 * row as usize + col as usize;
    // Arm after the first two executions of the ADD, so the fault is dormant for a while.
    let first = first_execution(&img, &cfg, cell, add.encode(), 0);
    let second = first_execution(&img, &cfg, cell, add.encode(), first + 1);
    let arm = second + 1;
    let expect = first_execution(&img, &cfg, cell, add.encode(), arm);
    assert!(
        expect > arm,
        "the fault must stay dormant for a cycle at least"
    );

    let setup: RtlSetup = Arc::new(move |rtl| rtl.inject_decode_fault(arm, cell, 1 << 22));
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("lockstep-mutation");
    let _ = std::fs::remove_dir_all(&dir);
    let waves = WaveOptions {
        dir: dir.clone(),
        name: "mutation".into(),
        window: 8,
    };
    let d = match run_lockstep(&img, &cfg, Some(&setup), Some(&waves)).unwrap() {
        Verdict::Diverged(d) => d,
        Verdict::Agree(_) => panic!("the injected fault was not caught"),
    };
    let text = d.to_string();
    assert_eq!(d.cycle, expect, "{text}");
    assert_eq!(d.block, Block::Cell, "{text}");
    assert_eq!(d.cell, Some((row, col)), "{text}");
    // r3 = r0 + 1 = 6 in the model; the faulty mux reads r1 (9): 10.
    assert_eq!((d.signal.as_str(), d.model, d.rtl), ("r3", 6, 10), "{text}");
    assert!(text.contains("rc_5_3 signal r3"), "{text}");
    assert!(
        d.history.last().is_some_and(|h| h.cycle == expect),
        "{text}"
    );
    // Waves of both engines around the cycle.
    assert_eq!(d.waves.len(), 2, "{text}");
    for w in &d.waves {
        let v = std::fs::read_to_string(w).unwrap();
        assert!(v.contains("rc_5_3"), "{}", w.display());
        assert!(
            v.contains(&format!("#{}", 10 * expect)),
            "{} lacks cycle {expect}",
            w.display()
        );
    }
}

/// The same fault found by the random campaign: shrinking ends in a small program, written
/// as `.s` + `.ctx` that assemble again, with waves of both engines.
#[test]
fn random_campaign_finds_and_shrinks_the_injected_fault() {
    use testbench::randprog::{campaign, CampaignOptions};
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("lockstep-mutation-fuzz");
    let _ = std::fs::remove_dir_all(&dir);
    let cell = 8 * 2 + 6;
    let setup: RtlSetup = Arc::new(move |rtl| rtl.inject_decode_fault(0, cell, 1 << 22));
    let opts = CampaignOptions {
        cases: 50,
        seed: 11,
        out: dir.clone(),
        max_shrink_iters: 400,
        ..CampaignOptions::default()
    };
    let c = campaign(&opts, Some(&setup), &|_, _| {}, &|| false);
    let f = c.failure.expect("the campaign missed the injected fault");
    assert!(f.report.contains("rc_2_6"), "{}", f.report);
    let ops: usize = f
        .program
        .body
        .iter()
        .map(|o| match o {
            testbench::randprog::Op::Loop { body, .. } => body.len() + 1,
            _ => 1,
        })
        .sum();
    assert!(
        ops <= 4,
        "shrunk program still has {ops} operations:\n{}",
        f.program.program_text()
    );
    let s = f.file.expect("program file");
    let text = std::fs::read_to_string(&s).unwrap();
    let ctx = std::fs::read_to_string(s.with_extension("ctx")).unwrap();
    assert_eq!(
        assemble_kernel(&text, "min.s", Some(Source::new("min.ctx", &ctx))).unwrap(),
        f.program.image().unwrap()
    );
    assert!(f.report.contains("wave: "), "{}", f.report);
    eprintln!(
        "minimal program ({ops} body ops):\n{text}{ctx}\n{}",
        f.report
    );
}
