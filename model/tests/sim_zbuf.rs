//! Z-buffer (architecture.md §4.7): request formation by position parity, lowest-index
//! arbitration, commit timing, clipping, depth test and tie, two ports on one pixel, clear
//! timing, read-back and the array drain.

mod sim_util;
use model::sim::{ZRequest, ZWrite};
use sim_util::*;

const BASE: usize = 8;

/// Set cell `i`'s pixel registers r8..r13 = x, y, z, R, G, B (colour bytes in the high half).
fn pixel(rig: &mut Rig, i: usize, x: i16, y: i16, z: u16, rgb: u32) {
    let mut s = rig.cell(i);
    s.regs[BASE] = x as u16;
    s.regs[BASE + 1] = y as u16;
    s.regs[BASE + 2] = z;
    s.regs[BASE + 3] = ((rgb >> 16) as u16 & 0xff) << 8 | 0x11;
    s.regs[BASE + 4] = ((rgb >> 8) as u16 & 0xff) << 8 | 0x22;
    s.regs[BASE + 5] = (rgb as u16 & 0xff) << 8 | 0x33;
    rig.m.poke_cell(i, &s);
}

/// ZSTOR with `mask` on row/column `line`; returns the cycle's ZCycle of the commit.
fn zstor(rig: &mut Rig, rc: RowCol, line: u8, mask: u8) -> model::sim::ZCycle {
    rig.m.poke_cm(
        rc as usize,
        line as usize,
        1,
        Context::zstor(BASE as u8, mask).encode(),
    );
    rig.issue(cbcast_line(rc, line, 1), 0, 0); // t
    rig.idle(1); // t+1: execute, requests formed
    assert!(rig.m.status().array_busy, "request uncommitted");
    rig.idle(1); // t+2: commit
    assert!(!rig.m.status().array_busy);
    rig.m.last_zcycle()
}

#[test]
fn request_ports_by_parity_and_commit_timing() {
    let mut rig = Rig::new();
    pixel(&mut rig, 0, 1, 2, 10, 0xaabbcc);
    pixel(&mut rig, 1, 3, 4, 20, 0x112233);
    rig.m
        .poke_cm(0, 0, 1, Context::zstor(BASE as u8, 0x03).encode());
    rig.issue(cbcast_line(RowCol::Row, 0, 1), 0, 0);
    rig.idle(1);
    // Latched for commit at the start of t+2, nothing written yet.
    let p = rig.m.z_pending();
    assert_eq!(
        p,
        [
            Some(ZRequest {
                x: 1,
                y: 2,
                z: 10,
                colour: 0xaabbcc,
                key: 0,
            }),
            Some(ZRequest {
                x: 3,
                y: 4,
                z: 20,
                colour: 0x112233,
                key: 0,
            })
        ]
    );
    assert!(rig.m.zbuf().depths().iter().all(|&d| d == 0));
    rig.idle(1);
    let zc = rig.m.last_zcycle();
    assert_eq!(zc.req, p);
    assert_eq!(
        zc.writes[0],
        Some(ZWrite {
            addr: 2 * 8 + 1,
            depth: 10,
            colour: 0xaabbcc,
            key: 0,
        })
    );
    assert_eq!(
        zc.writes[1],
        Some(ZWrite {
            addr: 4 * 8 + 3,
            depth: 20,
            colour: 0x112233,
            key: 0,
        })
    );
    assert_eq!(rig.m.zbuf().depths()[17], 10);
    assert_eq!(rig.m.zbuf().colours()[35], 0x112233);
    let z = rig.m.stats().z;
    assert_eq!((z.requests, z.writes), ([1, 1], [1, 1]));
}

#[test]
fn depth_test_strictly_greater_and_tie_keeps_first() {
    let mut rig = Rig::new();
    rig.m.poke_z(9, 100, 0x010101);
    for (z, wins) in [(100u16, false), (99, false), (101, true)] {
        pixel(&mut rig, 0, 1, 1, z, 0xffffff);
        let zc = zstor(&mut rig, RowCol::Row, 0, 0x01);
        assert_eq!(zc.writes[0].is_some(), wins, "z = {z}");
    }
    assert_eq!(rig.m.zbuf().depths()[9], 101);
    assert_eq!(rig.m.stats().z.rejects[0], 2);
}

#[test]
fn clipping_by_signed_coordinates() {
    let mut rig = Rig::new();
    for (i, (x, y)) in [(-1i16, 0i16), (8, 0), (0, 8), (0, -300), (7, 7)]
        .into_iter()
        .enumerate()
    {
        // Alternate positions 0 and 2 (port 0) one at a time.
        pixel(&mut rig, 0, x, y, 5, 0);
        let zc = zstor(&mut rig, RowCol::Row, 0, 0x01);
        assert_eq!(zc.writes[0].is_some(), i == 4, "({x},{y})");
    }
    assert_eq!(rig.m.stats().z.clipped[0], 4);
    assert_eq!(rig.m.zbuf().depths()[63], 5);
}

#[test]
fn lowest_index_wins_a_port_and_conflicts_count() {
    let mut rig = Rig::new();
    for i in 0..8 {
        pixel(&mut rig, i, i as i16, 0, 1 + i as u16, 0);
    }
    // Row 0, positions 0, 2, 4 (port 0) and 3, 5 (port 1).
    let zc = zstor(&mut rig, RowCol::Row, 0, 0b0011_1101);
    assert_eq!(zc.writes[0].map(|w| w.addr), Some(0));
    assert_eq!(zc.writes[1].map(|w| w.addr), Some(3));
    let z = rig.m.stats().z;
    assert_eq!((z.requests, z.conflicts), ([3, 2], [2, 1]));
    // Column broadcast: position = row. Column 3, rows 1 and 3 → port 1; winner cell 11.
    let mut rig = Rig::new();
    for r in 0..8 {
        pixel(&mut rig, 8 * r + 3, r as i16, 7, 9, 0);
    }
    let zc = zstor(&mut rig, RowCol::Col, 3, 0b0000_1010);
    assert_eq!(zc.writes[0], None);
    assert_eq!(zc.writes[1].map(|w| w.addr), Some(7 * 8 + 1));
    assert_eq!(rig.m.stats().z.conflicts, [0, 1]);
}

#[test]
fn both_ports_one_pixel_port_0_first() {
    // (z0, z1) → expected (w0, w1, final)
    let cases = [
        ((50u16, 60u16), (true, true, 60u16)),
        ((70, 70), (true, false, 70)),
        ((80, 75), (true, false, 80)),
    ];
    let mut rig = Rig::new();
    for ((z0, z1), (w0, w1, fin)) in cases {
        pixel(&mut rig, 0, 2, 3, z0, 0x000001);
        pixel(&mut rig, 1, 2, 3, z1, 0x000002);
        let zc = zstor(&mut rig, RowCol::Row, 0, 0x03);
        assert_eq!(
            (zc.writes[0].is_some(), zc.writes[1].is_some()),
            (w0, w1),
            "{z0} {z1}"
        );
        assert_eq!(rig.m.zbuf().depths()[3 * 8 + 2], fin);
        let c = if w1 { 2 } else { 1 };
        assert_eq!(rig.m.zbuf().colours()[3 * 8 + 2], c);
    }
}

#[test]
fn consecutive_cycles_commit_in_order() {
    let mut rig = Rig::new();
    pixel(&mut rig, 0, 4, 4, 10, 0);
    pixel(&mut rig, 8, 4, 4, 9, 0); // row 1 position 0
    rig.m
        .poke_cm(0, 0, 1, Context::zstor(BASE as u8, 1).encode());
    rig.m
        .poke_cm(0, 1, 1, Context::zstor(BASE as u8, 1).encode());
    rig.issue(cbcast_line(RowCol::Row, 0, 1), 0, 0);
    rig.issue(cbcast_line(RowCol::Row, 1, 1), 0, 0);
    rig.idle(1); // t+2: commits row 0's request, row 1 executes
    assert_eq!(rig.m.last_zcycle().writes[0].map(|w| w.depth), Some(10));
    assert!(rig.m.status().array_busy);
    rig.idle(1); // t+3: commits row 1's
    assert!(
        rig.m.last_zcycle().writes[0].is_none(),
        "9 after 10 is rejected"
    );
    assert_eq!(rig.m.zbuf().depths()[36], 10);
}

#[test]
fn clear_two_entries_per_cycle_and_busy() {
    let mut rig = Rig::with(ModuleConfig {
        z_width: 5,
        z_height: 3,
        ..ModuleConfig::default()
    });
    for a in 0..15 {
        rig.m.poke_z(a, 9, 0x999999);
    }
    let st = rig.issue(Instr::Zclr { rs: 1 }, 0x12_345678, 0); // t: entries 0, 1
    assert!(!st.zclr_busy);
    for i in 1..=8usize {
        let cleared = (2 * i).min(15);
        let d = rig.m.zbuf().depths();
        assert!(
            d[..cleared].iter().all(|&v| v == 0),
            "after cycle t+{}",
            i - 1
        );
        assert!(d[cleared..].iter().all(|&v| v == 9));
        assert!(rig.m.zbuf().colours()[..cleared]
            .iter()
            .all(|&c| c == 0x345678));
        assert_eq!(rig.m.status().zclr_busy, i < 8, "start of t+{i}");
        if i < 8 {
            rig.idle(1);
        }
    }
}

#[test]
fn zclr_occupies_ceil_wh_over_2_cycles() {
    let cfg = Config {
        z_width: 5,
        z_height: 3,
        ..small_cfg()
    };
    let mut b = ImageBuilder::new();
    b.op(Instr::Zclr { rs: 0 });
    b.op(Instr::Halt);
    let (_, r) = run_cfg(&b, &cfg);
    assert_eq!(r.cycles, 8 + 1);
    assert_eq!(r.counters.risc.stalls.zclr, 7);
    let cfg1 = Config {
        z_width: 1,
        z_height: 1,
        ..small_cfg()
    };
    let (_, r) = run_cfg(&b, &cfg1);
    assert_eq!(r.cycles, 2, "max(1, ceil(1/2)) = 1");
}

#[test]
fn zrdz_zrdc_read_back_in_two_cycles() {
    let mut b = ImageBuilder::new();
    b.li(1, 5);
    b.li(4, 1000);
    b.ops(&[
        Instr::Zrdz { rd: 2, rs: 1 },
        Instr::Zrdc { rd: 3, rs: 1 },
        Instr::Zrdz { rd: 5, rs: 4 },
        Instr::Zrdc { rd: 6, rs: 4 },
        Instr::Halt,
    ]);
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    m.module_mut().poke_z(5, 0x1234, 0xabcdef);
    let r = m.run(1000).unwrap();
    assert_eq!(r.regs[2], 0x1234);
    assert_eq!(r.regs[3], 0xabcdef);
    assert_eq!((r.regs[5], r.regs[6]), (0, 0), "out of range reads 0");
    assert_eq!(r.cycles, 2 + 4 * 2 + 1);
    // Module level: rd_data only in the second cycle.
    let mut rig = Rig::new();
    rig.m.poke_z(7, 77, 0);
    let s1 = rig.issue(Instr::Zrdz { rd: 1, rs: 2 }, 0, 7);
    let s2 = rig.idle(1);
    assert_eq!((s1.rd_data, s2.rd_data), (0, 77));
}

#[test]
fn drain_waits_for_uncommitted_requests() {
    let mut b = ImageBuilder::new();
    b.li(1, 0x200);
    b.op(ldctx(1, 0, RowCol::Row, 0, 16));
    b.op(Instr::Dwait);
    b.op(cbcast_line(RowCol::Row, 0, 1)); // t
    b.op(Instr::Rcrisc {
        rd: 2,
        row: 0,
        col: 0,
    }); // waits t+1 (in flight), t+2 (uncommitted)
    b.op(Instr::Halt);
    let mut e = vec![];
    for s in 0..8 {
        e.push((1, s, Context::zstor(BASE as u8, 0xff)));
    }
    b.contexts(0x200, &e);
    let (_, r) = run(&b);
    assert_eq!(r.counters.risc.stalls.array_drain, 2);
    assert_eq!(r.counters.module.z.requests, [4, 4]);
    assert_eq!(r.counters.module.z.conflicts, [3, 3]);
}

/// `fastclear` (architecture.md §4.7, §7): zclr is one cycle and leaves every entry reading
/// as cleared, but the 16th (at epoch 15) is the full clear back to epoch 0.
#[test]
fn fastclear_zclr_is_one_cycle_and_every_16th_is_full() {
    let fast = model::arch::Arch::parse("fastclear").unwrap();
    let mut rig = Rig::with(ModuleConfig {
        z_width: 5,
        z_height: 3,
        arch: fast,
        ..ModuleConfig::default()
    });
    for a in 0..15 {
        rig.m.poke_z(a, 9, 0x999999);
    }
    let st = rig.issue(Instr::Zclr { rs: 1 }, 0x12_345678, 0);
    assert!(!st.zclr_busy && !rig.m.status().zclr_busy, "one cycle");
    assert!(rig.m.zbuf().depths().iter().all(|&d| d == 0));
    assert!(rig.m.zbuf().colours().iter().all(|&c| c == 0x345678));
    assert_eq!(rig.m.z_state().epoch, 1);
    assert_eq!(rig.m.z_state().clear_colour, 0x345678);

    let mut b = ImageBuilder::new();
    for _ in 0..20 {
        b.op(Instr::Zclr { rs: 0 });
    }
    b.op(Instr::Halt);
    let cfg = |arch| Config {
        z_width: 5,
        z_height: 3,
        arch,
        ..small_cfg()
    };
    // 15 clears of 1 cycle, the 16th of ceil(15/2) = 8, 4 more of 1, halt.
    let (m, r) = run_cfg(&b, &cfg(fast));
    assert_eq!(r.cycles, 15 + 8 + 4 + 1);
    assert_eq!(r.counters.risc.stalls.zclr, 7);
    assert_eq!(m.module().z_state().epoch, 4);
    let (_, r) = run_cfg(&b, &cfg(model::arch::Arch::BASE));
    assert_eq!(r.cycles, 20 * 8 + 1, "the base machine is unchanged");
}

/// `ztie` (architecture.md §4.7, §7): a depth tie goes to the smaller order key, on both
/// ports of one cycle and against a stored pixel; without the extension the first-drawn
/// (port 0, then the stored pixel) wins, and the key registers stay 0.
#[test]
fn ztie_depth_ties_go_to_the_smaller_order_key() {
    for ztie in [false, true] {
        let arch = if ztie {
            model::arch::Arch::parse("ztie").unwrap()
        } else {
            model::arch::Arch::BASE
        };
        let mut rig = Rig::with(ModuleConfig {
            z_width: 8,
            z_height: 4,
            arch,
            ..ModuleConfig::default()
        });
        // Cells 0 and 1 (row 0, positions 0 and 1: ports 0 and 1) on one pixel, one depth.
        for (i, key, rgb) in [(0, 5, 0xff0000), (1, 3, 0x00ff00)] {
            pixel(&mut rig, i, 2, 1, 40, rgb);
            let s = model::sim::CellState { key, ..rig.cell(i) };
            rig.m.poke_cell(i, &s);
        }
        let zc = zstor(&mut rig, RowCol::Row, 0, 0x03);
        let a = 8 + 2;
        let stored = |rig: &Rig| rig.m.zbuf().colours()[a];
        if ztie {
            assert_eq!(zc.req[1].map(|r| r.key), Some(3));
            assert_eq!(stored(&rig), 0x00ff00, "port 1's smaller key wins the tie");
            assert_eq!(rig.m.zbuf().keys()[a], 3);
        } else {
            assert_eq!(zc.req[1].map(|r| r.key), Some(0), "no key without ztie");
            assert_eq!(stored(&rig), 0xff0000, "port 0 wins the tie");
            assert!(rig.m.zbuf().keys().is_empty());
        }
        // Cell 0 again, with key 2 on ztie: smaller than the stored 3, it wins the tie.
        let s = model::sim::CellState {
            key: if ztie { 2 } else { 0 },
            ..rig.cell(0)
        };
        rig.m.poke_cell(0, &s);
        zstor(&mut rig, RowCol::Row, 0, 0x01);
        assert_eq!(stored(&rig), 0xff0000);
        // Cell 1 (key 3 on ztie) ties again and loses: the stored key is 2.
        zstor(&mut rig, RowCol::Row, 0, 0x02);
        assert_eq!(stored(&rig), 0xff0000);
        // A clear leaves key 0: no tie at depth 0 is ever won.
        if ztie {
            rig.issue(Instr::Zclr { rs: 1 }, 0, 0);
            rig.idle(40);
            assert!(rig.m.zbuf().keys().iter().all(|&k| k == 0));
        }
    }
}
