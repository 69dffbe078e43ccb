//! The model's fast paths against its reference path on the real render kernel: both bench
//! frames, every cycle (cells, counters), and the Z-buffer at the end. The random streams of
//! model/tests/sim_fastpath.rs cover the corner cases; this covers the kernel's own mix of
//! broadcasts (MIMD rows, single-line FB broadcasts, ZSTOR every cycle). Cost: ~130 k cycles
//! on both paths, a few seconds.

use model::sim::Machine;
use testbench::bench_engines::{build_frame, FrameKind};

#[test]
fn fast_and_reference_paths_agree_on_the_bench_frames() {
    for kind in [FrameKind::Ball, FrameKind::Fill] {
        let f = build_frame(kind).unwrap();
        let mut fast = Machine::with_image(&f.cfg, &f.image).unwrap();
        let mut refr = Machine::with_image(&f.cfg, &f.image).unwrap();
        refr.module_mut().set_reference_path(true);
        let mut cycles = 0u64;
        loop {
            let a = fast.step().unwrap();
            let b = refr.step().unwrap();
            assert_eq!(a, b, "{kind:?} cycle {cycles}");
            if !a {
                break;
            }
            assert!(
                fast.module().cells() == refr.module().cells(),
                "{kind:?}: cells differ after cycle {cycles}"
            );
            cycles += 1;
            assert!(cycles < 1_000_000, "{kind:?} halts");
        }
        assert!(cycles > 10_000);
        assert_eq!(fast.counters(), refr.counters(), "{kind:?}");
        let (zf, zr) = (fast.module().zbuf(), refr.module().zbuf());
        assert_eq!(zf.depths(), zr.depths(), "{kind:?}");
        assert_eq!(zf.colours(), zr.colours(), "{kind:?}");
        assert!(fast.counters().module.z.writes.iter().sum::<u64>() > 1000);
    }
}

/// `Machine::run` runs the kernel's idle stretches (the Z clear, DMA waits) in one go: runs
/// stopped at random cycles leave exactly the state of stepping to the same cycle.
#[test]
fn runs_and_steps_agree_on_the_bench_frames() {
    for kind in [FrameKind::Ball, FrameKind::Fill] {
        let f = build_frame(kind).unwrap();
        let mut run = Machine::with_image(&f.cfg, &f.image).unwrap();
        let mut step = Machine::with_image(&f.cfg, &f.image).unwrap();
        let mut g = 0x9e37_79b9_7f4a_7c15u64;
        let mut stops = 0;
        while !run.halted() {
            g = g
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let limit = run.cycle() + 1 + (g >> 33) % 3000;
            run.run(limit).unwrap();
            while step.cycle() < run.cycle() && step.step().unwrap() {}
            let what = format!("{kind:?}, stopped at cycle {}", run.cycle());
            assert_eq!(run.snapshot(), step.snapshot(), "{what}");
            assert_eq!(run.counters(), step.counters(), "{what}");
            assert_eq!(run.last_command(), step.last_command(), "{what}");
            assert_eq!(run.last_stall(), step.last_stall(), "{what}");
            stops += 1;
        }
        assert!(stops > 10, "{kind:?}: {stops} stops");
    }
}
