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
