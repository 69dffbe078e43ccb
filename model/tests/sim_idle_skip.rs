//! `Machine::run` runs the stretches in which only the DMA and the Z clear move (the
//! TinyRISC in a lasting stall, the array idle) in one go. Here that must leave exactly the
//! state `Machine::step` leaves cycle by cycle: every architectural value, every counter,
//! the last command and stall flag, and the same error on the same cycle, wherever a run
//! stops (run limits are drawn at random so that they land inside the stretches).

mod sim_util;
use sim_util::*;

/// A small deterministic generator.
struct Lcg(u64);
impl Lcg {
    fn below(&mut self, n: u64) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) % n
    }
}

fn cfg() -> Config {
    Config {
        mem_words: 1 << 16,
        z_width: 48,
        z_height: 40,
        ..Config::default()
    }
}

/// Every lasting stall: DMA busy (ldfb behind ldfb, ldctx, dwait), the FB interlock (sbcb
/// and wfbi on the set being loaded), the Z clear with and without a DMA beside it, an
/// stfb in flight (not skipped: it could rewrite the program), halt waiting for the DMA.
fn program() -> ImageBuilder {
    let c0 = Context::db(RcOp::Bypsb, 1, imm(7));
    let mut e = vec![];
    for s in 0..8 {
        e.push((0, s, c0));
    }
    let mut b = ImageBuilder::new();
    b.li(1, 0x400); // data
    b.li(2, 0x100); // contexts
    b.li(3, 0x2000); // stfb target
    b.li(9, 0x123456); // clear colour
    b.op(ldfb(1, 0, 0, 0, 300));
    b.op(ldfb(1, 1, 1, 0, 200)); // waits for the first
    b.op(ldctx(2, 0, RowCol::Row, 0, 8)); // waits again
    b.op(Instr::Dwait);
    b.op(ldfb(1, 0, 1, 0, 100));
    b.op(sbcb(
        Lines {
            rc: RowCol::Row,
            only: None,
        },
        0,
        0,
        1,
        0,
        Dist::PerCell,
    )); // FB interlock on set 0
    b.op(ldfb(1, 1, 0, 0, 150));
    b.op(Instr::Wfbi {
        line: 2,
        rc: RowCol::Row,
        set: 1,
        bank: 0,
        addr: 8,
    }); // FB interlock on set 1
    b.op(ldfb(1, 0, 0, 0, 120));
    b.op(Instr::Zclr { rs: 9 }); // clear with the DMA beside it, then alone
    b.op(cbcast_all(RowCol::Row, 0));
    b.op(Instr::Stfb {
        rs: 3,
        set: 0,
        bank: 0,
        rfb: 0,
        words: 64,
    });
    b.op(Instr::Dwait); // stfb in flight: stepped
    b.op(Instr::Zclr { rs: 0 }); // a clear alone
    b.op(ldfb(1, 1, 1, 0, 90));
    b.op(Instr::Halt); // waits for the DMA
    b.contexts(0x100, &e);
    b
}

fn same(a: &Machine, b: &Machine, what: &str) {
    assert_eq!(a.cycle(), b.cycle(), "cycle, {what}");
    assert_eq!(a.snapshot(), b.snapshot(), "snapshot, {what}");
    assert_eq!(a.counters(), b.counters(), "counters, {what}");
    assert_eq!(a.last_command(), b.last_command(), "last command, {what}");
    assert_eq!(a.last_stall(), b.last_stall(), "last stall, {what}");
    assert_eq!(a.module().status(), b.module().status(), "status, {what}");
    assert_eq!(a.memory().words(), b.memory().words(), "memory, {what}");
}

#[test]
fn runs_equal_steps_wherever_they_stop() {
    let img = program().build();
    // The whole program stepped, for its length and its stall mix.
    let mut stepped = Machine::with_image(&cfg(), &img).unwrap();
    while stepped.step().unwrap() {}
    let total = stepped.cycle();
    let st = stepped.counters().risc.stalls;
    assert!(st.dma_busy > 500 && st.fb_interlock > 50, "{st:?}");
    assert!(st.zclr > 1000 && st.halt_drain > 50, "{st:?}");
    let mut whole = Machine::with_image(&cfg(), &img).unwrap();
    let r = whole.run(u64::MAX).unwrap();
    assert!(r.halted());
    same(&whole, &stepped, "whole program");
    for seed in 0..12u64 {
        let mut g = Lcg(seed);
        let mut run = Machine::with_image(&cfg(), &img).unwrap();
        let mut step = Machine::with_image(&cfg(), &img).unwrap();
        while !run.halted() {
            let limit = run.cycle() + 1 + g.below([5, 60, 700][seed as usize % 3]);
            run.run(limit).unwrap();
            while step.cycle() < run.cycle() && step.step().unwrap() {}
            same(
                &run,
                &step,
                &format!("seed {seed}, stopped at {}", run.cycle()),
            );
        }
        assert_eq!(run.cycle(), total);
    }
}

#[test]
fn a_dma_error_inside_a_stretch_is_the_stepped_error() {
    // The second transfer reads past the end of memory while the TinyRISC waits in dwait.
    let mut b = ImageBuilder::new();
    b.li(1, 0x400);
    b.li(2, (1 << 16) - 40);
    b.op(ldfb(1, 0, 0, 0, 200));
    b.op(ldfb(2, 1, 0, 0, 100));
    b.op(Instr::Dwait);
    b.op(Instr::Halt);
    let img = b.build();
    let mut run = Machine::with_image(&cfg(), &img).unwrap();
    let mut step = Machine::with_image(&cfg(), &img).unwrap();
    let e_run = run.run(10_000).unwrap_err();
    let e_step = loop {
        match step.step() {
            Ok(true) => {}
            Ok(false) => panic!("halted without the error"),
            Err(e) => break e,
        }
    };
    assert_eq!(e_run, e_step);
    assert!(e_run.to_string().contains("DMA read"), "{e_run}");
    same(&run, &step, "after the error");
}
