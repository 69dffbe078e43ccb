//! A synthetic throughput benchmark: all 64 cells run multiply-accumulate loops while the
//! TinyRISC issues a `cbcast` every cycle (the loop is unrolled 64 times, so its one taken
//! jump costs 2 of every 66 cycles).

use super::testkit::{cbcast_all, ldctx, ImageBuilder};
use super::{Config, Machine};
use crate::isa::{Context, Instr, OperandB, RcOp, RowCol, Shift, SrcA, SrcB};
use std::time::Instant;

/// What [`bench_mac`] measured.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BenchResult {
    pub cycles: u64,
    pub seconds: f64,
    /// Simulated machine (array) cycles per second of host time.
    pub cycles_per_second: f64,
    /// Cell-contexts executed (awake cells running a non-KEEPP context).
    pub cell_contexts: u64,
    pub broadcasts: u64,
}

/// Run the MAC kernel for `cycles` cycles and time it.
pub fn bench_mac(cycles: u64) -> BenchResult {
    let reg = |r| OperandB::Src(SrcB::Reg(r), Shift::None);
    // ctx 0: r3 = OUT + W·r2 (MAC with the west neighbour); ctx 1: r2 = r2 + N >> 1;
    // ctx 2: r2 = #3 (set-up).
    let mac = Context::dab(RcOp::Macab, 3, SrcA::West, reg(2));
    let add = Context::dab(
        RcOp::Addab,
        2,
        SrcA::Reg(2),
        OperandB::Src(SrcB::North, Shift::Right(1)),
    );
    let init = Context::db(RcOp::Bypsb, 2, OperandB::Imm(3));
    let mut entries = Vec::new();
    for s in 0..8 {
        entries.push((0, s, mac));
        entries.push((1, s, add));
        entries.push((2, s, init));
    }
    let mut b = ImageBuilder::new();
    b.li(1, 0x400);
    b.op(ldctx(1, 0, RowCol::Row, 0, 24));
    b.op(Instr::Dwait);
    b.op(cbcast_all(RowCol::Row, 2));
    let top = b.here();
    for k in 0..64 {
        b.op(cbcast_all(RowCol::Row, (k % 2 == 1) as u8));
    }
    b.op(Instr::J { target: top as u16 });
    b.contexts(0x400, &entries);
    let img = b.build();
    let mut m = Machine::with_image(&Config::default(), &img).expect("bench image fits");
    let t0 = Instant::now();
    let rep = m.run(cycles).expect("bench kernel runs");
    let seconds = t0.elapsed().as_secs_f64();
    BenchResult {
        cycles: rep.cycles,
        seconds,
        cycles_per_second: rep.cycles as f64 / seconds.max(1e-12),
        cell_contexts: rep.counters.module.cells.executed,
        broadcasts: rep.counters.module.broadcasts,
    }
}
