//! Context memory, frame buffer and DMA: ldctx mapping and overlap, ldfb/stfb per-cycle
//! timing, busy/remaining, FB dists, wfb/wfbi, the FB set interlock and DMA-busy stalls
//! (architecture.md §4.1, §4.2, §4.4–§4.6).

#![allow(clippy::needless_range_loop)]

mod sim_util;
use model::sim::{DmaKind, DmaState};
use sim_util::*;

fn ctxw(k: u16) -> u32 {
    Context::db(RcOp::Bypsb, 1, imm(k as i16)).encode()
}

#[test]
fn ldctx_mapping_and_per_cycle_timing() {
    let mut rig = Rig::new();
    for k in 0..20 {
        rig.mem.set(100 + k, ctxw(k as u16));
    }
    let i = ldctx(1, 3, RowCol::Col, 5, 20);
    let st = rig.issue(i, 100, 0);
    assert!(
        !st.dma_busy && !st.mem_we && st.mem_addr == 0,
        "no access in the issue cycle"
    );
    for k in 0..20u32 {
        // Start of t+1+k.
        let d = rig.m.dma();
        assert_eq!(
            d,
            DmaState {
                busy: true,
                kind: DmaKind::Ldctx,
                fb_set: 0,
                remaining: 20 - k
            }
        );
        let (set, ctx) = ((3 + k) % 8, 5 + (3 + k) / 8);
        assert_eq!(
            rig.m.cm().word(1, set as usize, ctx as usize),
            0,
            "not yet written"
        );
        let st = rig.idle(1);
        assert!(st.dma_busy && !st.dma_is_fb);
        assert_eq!((st.mem_addr, st.mem_we), (100 + k, false));
        assert_eq!(
            rig.m.cm().word(1, set as usize, ctx as usize),
            ctxw(k as u16)
        );
    }
    assert_eq!(rig.m.dma(), DmaState::default(), "idle: all zero");
    assert_eq!(rig.m.stats().dma.ldctx_words, 20);
    // Row block untouched.
    assert!(rig.m.cm().words()[..8 * 64].iter().all(|&w| w == 0));
}

#[test]
fn ldctx_wraps_context_index_and_zero_count_is_no_transfer() {
    let mut rig = Rig::with(ModuleConfig {
        cm_depth: 16,
        ..ModuleConfig::default()
    });
    rig.mem.set(0, ctxw(1));
    rig.mem.set(1, ctxw(2));
    rig.issue(ldctx(1, 7, RowCol::Row, 15, 2), 0, 0);
    rig.idle(2);
    assert_eq!(rig.m.cm().word(0, 7, 15), ctxw(1));
    assert_eq!(rig.m.cm().word(0, 0, 0), ctxw(2), "(15 + 1) mod 16 = 0");
    rig.issue(ldctx(1, 0, RowCol::Row, 0, 0), 0, 0);
    assert!(!rig.m.dma().busy);
}

#[test]
fn cm_load_overlaps_execution_read_during_write_returns_old_word() {
    let mut rig = Rig::new();
    rig.mem.set(10, ctxw(5));
    rig.mem.set(11, ctxw(6));
    rig.m.poke_cm(0, 1, 0, ctxw(99));
    rig.issue(ldctx(1, 0, RowCol::Row, 0, 2), 10, 0);
    // Cycle t+1 writes CM[0][0][0]; a broadcast of it in the same cycle reads the old word (0).
    rig.issue(cbcast_line(RowCol::Row, 0, 0), 0, 0);
    assert_eq!(rig.cell(0).ctx, 0);
    // Cycle t+2 writes CM[0][1][0] (old 99); the broadcast of row 0 now gets the new word,
    // and one of row 1 in t+2 gets the old one.
    rig.issue(cbcast_all(RowCol::Row, 0), 0, 0);
    assert_eq!(rig.cell(0).ctx, ctxw(5));
    assert_eq!(rig.cell(8).ctx, ctxw(99));
    rig.idle(1);
    assert_eq!(rig.cell(0).regs[1], 5);
    assert_eq!(rig.cell(8).regs[1], 99);
}

#[test]
fn ldfb_halves_wrap_and_timing() {
    let mut rig = Rig::new();
    rig.mem.set(200, 0x1111_2222);
    rig.mem.set(201, 0x3333_4444);
    rig.mem.set(202, 0x5555_6666);
    let i = Instr::Ldfb {
        rs: 1,
        set: 1,
        bank: 0,
        rfb: 2,
        words: 3,
    };
    rig.issue(i, 200, 1020);
    let want = [0x2222, 0x1111, 0x4444, 0x3333, 0x6666, 0x5555];
    for j in 0..6u32 {
        let d = rig.m.dma();
        assert_eq!(
            (d.busy, d.kind, d.fb_set, d.remaining),
            (true, DmaKind::Ldfb, 1, 6 - j)
        );
        let e = (1020 + j) % 1024;
        assert_eq!(rig.m.fb().get(1, 0, e as u64), 0);
        let st = rig.idle(1);
        assert!(st.dma_busy && st.dma_is_fb && st.dma_set == 1);
        assert_eq!(st.mem_addr, 200 + j / 2);
        assert_eq!(
            rig.m.fb().get(1, 0, e as u64),
            want[j as usize],
            "entry {j}"
        );
    }
    assert_eq!(rig.m.dma(), DmaState::default());
    assert_eq!(rig.m.stats().dma.ldfb_words, 3);
    assert!(rig.m.fb().bank(1, 1).iter().all(|&v| v == 0));
}

#[test]
fn stfb_timing_read_latency_cycle_and_words() {
    let mut rig = Rig::new();
    for (k, v) in [0xaaaa, 0xbbbb, 0xcccc, 0xdddd].into_iter().enumerate() {
        rig.m.poke_fb(0, 1, 10 + k, v);
    }
    let i = Instr::Stfb {
        rs: 1,
        set: 0,
        bank: 1,
        rfb: 2,
        words: 2,
    };
    rig.issue(i, 300, 10);
    // t+1: read entry 0; t+2: entry 1, write mem[300]; t+3: entry 2; t+4: entry 3, mem[301];
    // t+5: the read-latency cycle, no access.
    let expect = [
        None,
        Some((300, 0xbbbb_aaaa)),
        None,
        Some((301, 0xdddd_cccc)),
        None,
    ];
    for (k, e) in expect.iter().enumerate() {
        assert_eq!(rig.m.dma().remaining, 5 - k as u32);
        assert_eq!(rig.m.dma().kind, DmaKind::Stfb);
        let st = rig.idle(1);
        assert!(st.dma_busy);
        match e {
            Some((a, v)) => {
                assert!(st.mem_we);
                assert_eq!((st.mem_addr, st.mem_wdata), (*a, *v));
                assert_eq!(rig.mem.get(*a), Some(*v));
            }
            None => assert!(!st.mem_we),
        }
    }
    assert_eq!(rig.mem.get(300), Some(0xbbbb_aaaa));
    assert!(!rig.m.dma().busy);
    assert_eq!(rig.m.stats().dma.stfb_words, 2);
}

fn fb_rig() -> Rig {
    let mut rig = Rig::new();
    for e in 0..1024 {
        rig.m.poke_fb(1, 0, e, 0x1000 + e as u16);
        rig.m.poke_fb(1, 1, e, 0x2000 + e as u16);
    }
    rig
}

#[test]
fn fb_broadcast_dists_buses_and_timing() {
    let both = Context::dab(RcOp::Addab, 1, SrcA::FbA, src(SrcB::FbB));
    for rc in [RowCol::Row, RowCol::Col] {
        for dist in [Dist::All, Dist::PerLine, Dist::PerCell] {
            for (banks, bank) in [(1u8, 0u8), (1, 1), (2, 0)] {
                let mut rig = fb_rig();
                for s in 0..8 {
                    rig.m.poke_cm(rc as usize, s, 4, both.encode());
                }
                let lines = Lines { rc, only: None };
                let fb = FbRef {
                    set: 1,
                    addr: 1020,
                    dist,
                };
                let i = if banks == 2 {
                    Instr::Dbcb { lines, ctx: 4, fb }
                } else {
                    sbcb(lines, 4, 1, bank, 1020, dist)
                };
                rig.issue(i, 0, 0);
                // Start of t+1: nothing latched yet, but the broadcast is in flight.
                assert!(rig.m.status().array_busy);
                assert!((0..64).all(|c| rig.cell(c).ctx == 0));
                rig.idle(1);
                // Start of t+2: contexts and FB values latched.
                let mut sums = [0u16; 64];
                for c in 0..64 {
                    let (line, pos) = if rc == RowCol::Row {
                        (c / 8, c % 8)
                    } else {
                        (c % 8, c / 8)
                    };
                    let off = match dist {
                        Dist::All => 0,
                        Dist::PerLine => line,
                        Dist::PerCell => pos,
                    };
                    let e = ((1020 + off) % 1024) as u16;
                    let s = rig.cell(c);
                    let a = if banks == 2 || bank == 0 {
                        0x1000 + e
                    } else {
                        0
                    };
                    let b = if banks == 2 || bank == 1 {
                        0x2000 + e
                    } else {
                        0
                    };
                    assert_eq!(
                        (s.fba, s.fbb),
                        (a, b),
                        "{rc:?} {dist:?} banks {banks} bank {bank} cell {c}"
                    );
                    sums[c] = a.wrapping_add(b);
                    assert_eq!(s.ctx, both.encode());
                    assert_eq!(s.dir, rc == RowCol::Col);
                    assert_eq!(
                        s.regs[1], 0,
                        "executes in t+2: {rc:?} {dist:?} {banks} {bank} {c}"
                    );
                }
                rig.idle(1);
                for c in 0..64 {
                    let s = rig.cell(c);
                    assert_eq!(s.regs[1], sums[c]);
                    assert_eq!(
                        (s.fba, s.fbb, s.ctx),
                        (0, 0, 0),
                        "buses cleared when nothing arrives"
                    );
                }
            }
        }
    }
}

#[test]
fn wfbi_and_wfb_write_a_line_at_the_end_of_the_second_cycle() {
    for (rc, line) in [(RowCol::Row, 2u8), (RowCol::Col, 5u8)] {
        let mut rig = Rig::new();
        for c in 0..64 {
            rig.set_out(c, 0xdead_0000 | (0x300 + c as u32));
        }
        let i = Instr::Wfbi {
            line,
            rc,
            set: 0,
            bank: 1,
            addr: 1022,
        };
        rig.issue(i, 0, 0);
        assert!(
            rig.m.fb().entries().iter().all(|&v| v == 0),
            "nothing after the first cycle"
        );
        rig.idle(1);
        for p in 0..8usize {
            let cell = if rc == RowCol::Row {
                8 * line as usize + p
            } else {
                8 * p + line as usize
            };
            assert_eq!(rig.m.fb().get(0, 1, (1022 + p) as u64), 0x300 + cell as u16);
        }
        // wfb: address from the register value on cmd_rt.
        let i = Instr::Wfb {
            line,
            rc,
            set: 1,
            bank: 0,
            ra: 4,
        };
        rig.issue(i, 0, 40);
        rig.idle(1);
        for p in 0..8usize {
            let cell = if rc == RowCol::Row {
                8 * line as usize + p
            } else {
                8 * p + line as usize
            };
            assert_eq!(rig.m.fb().get(1, 0, 40 + p as u64), 0x300 + cell as u16);
        }
    }
}

#[test]
fn fb_set_interlock_and_dma_busy_stalls() {
    let c = Context::da(RcOp::Bypas, 1, SrcA::FbA);
    let entries: Vec<_> = (0..8).map(|s| (0u8, s, c)).collect();
    let mut b = ImageBuilder::new();
    b.li(1, 0x300); // data
    b.li(3, 0x400); // contexts
    b.op(ldctx(3, 0, RowCol::Row, 0, 8));
    b.op(Instr::Dwait); // 1 + 8 cycles
    b.op(Instr::Ldfb {
        rs: 1,
        set: 0,
        bank: 0,
        rfb: 0,
        words: 4,
    }); // t0, busy t0+1 .. t0+8
    b.op(sbcb(
        Lines {
            rc: RowCol::Row,
            only: None,
        },
        0,
        1,
        0,
        0,
        Dist::All,
    )); // other set: no stall
    b.op(sbcb(
        Lines {
            rc: RowCol::Row,
            only: None,
        },
        0,
        0,
        0,
        0,
        Dist::All,
    )); // same set: waits
    b.op(ldctx(3, 0, RowCol::Row, 0, 5)); // DMA idle again: issues at once
    b.op(ldctx(3, 0, RowCol::Row, 0, 5)); // waits 5 cycles
    b.op(Instr::Halt); // waits for the DMA (5) — array already drained
    b.data(0x300, &[0x0002_0001, 0x0004_0003, 0x0006_0005, 0x0008_0007]);
    b.contexts(0x400, &entries);
    let (m, r) = run(&b);
    let s = r.counters.risc.stalls;
    assert_eq!(s.dma_busy, 8 + 5, "dwait waits 8, second ldctx 5");
    assert_eq!(s.fb_interlock, 6, "t0+3 .. t0+8");
    assert_eq!(s.two_cycle, 2);
    assert_eq!(s.halt_drain, 5);
    assert_eq!(
        m.module().cell(0).regs[1],
        1,
        "the same-set broadcast saw the loaded FB"
    );
    // cycles: 2 li + ldctx + dwait(9) + ldfb + sbcb 2 + (6 + 2) + ldctx + (5 + 1) + (5 + 1)
    assert_eq!(r.cycles, 2 + 1 + 9 + 1 + 2 + 8 + 1 + 6 + 6);
}

#[test]
fn dwait_costs_one_plus_remaining() {
    for n in [0u16, 1, 7] {
        let mut b = ImageBuilder::new();
        b.op(ldctx(0, 0, RowCol::Row, 0, n));
        b.op(Instr::Dwait);
        b.op(Instr::Halt);
        let (_, r) = run(&b);
        assert_eq!(r.cycles, 1 + (1 + n as u64) + 1, "n = {n}");
    }
}

#[test]
fn dma_write_wins_over_a_same_cycle_sw() {
    for (gap, want) in [(1usize, 0x5678_1234u32), (2, 0x77)] {
        let mut b = ImageBuilder::new();
        b.li(1, 0x300);
        b.li(5, 0x77);
        b.op(Instr::Stfb {
            rs: 1,
            set: 0,
            bank: 0,
            rfb: 0,
            words: 1,
        }); // t: writes mem[0x300] at the end of t+2
        for _ in 0..gap {
            b.op(NOP);
        }
        b.op(Instr::Sw {
            rt: 5,
            rs: 1,
            imm: 0,
        }); // t+2 (gap 1) or t+3 (gap 2)
        b.op(Instr::Halt);
        let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
        m.module_mut().poke_fb(0, 0, 0, 0x1234);
        m.module_mut().poke_fb(0, 0, 1, 0x5678);
        m.run(1000).unwrap();
        assert_eq!(m.memory().get(0x300), Some(want), "gap {gap}");
    }
}

#[test]
fn dma_outside_memory_is_an_error_at_the_dma_instruction() {
    let mut b = ImageBuilder::new();
    b.li(1, 0xfff0);
    b.op(NOP);
    b.op(ldctx(1, 0, RowCol::Row, 0, 100)); // pc 2; memory has 0x10000 words
    b.op(Instr::Dwait);
    b.op(Instr::Halt);
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    let e = m.run(1000).unwrap_err();
    match e {
        SimError::MemoryOutOfRange {
            pc,
            addr,
            what,
            cycle,
            ..
        } => {
            assert_eq!((pc, addr, what), (2, 0x10000, "DMA read"));
            assert_eq!(cycle, 3 + 16);
        }
        other => panic!("{other}"),
    }
}
