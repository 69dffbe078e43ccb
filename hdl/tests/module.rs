//! ReconfigurableModule through the harness: broadcast pipeline timing and array_busy,
//! wfb/wfbi, rcrisc/rcawk, zrdz/zrdc, zclr, ZSTOR end to end, VCD traces, and the cell
//! evaluation shortcut.

mod common;
use common::*;
use hdl::harness::RtlModule;
use hdl::RtlConfig;
use model::isa::*;
use model::sim::state::{Command, ZRequest, ZWrite};

fn fb(set: u8, addr: u16, dist: Dist) -> FbRef {
    FbRef { set, addr, dist }
}

fn col(line: u8) -> Lines {
    Lines {
        rc: RowCol::Col,
        only: Some(line),
    }
}

/// Contexts 1.. of every row-block set, from `ctxs`.
fn setup(ctxs: &[Context]) -> (RtlModule, Mem) {
    setup_with(small(), ctxs)
}

fn setup_with(cfg: RtlConfig, ctxs: &[Context]) -> (RtlModule, Mem) {
    let mut r = rtl(cfg);
    let mut mem = Mem::new(4096);
    let mut words = vec![0];
    words.extend(ctxs.iter().map(|c| c.encode()));
    load_contexts(&mut r, &mut mem, RowCol::Row, 1000, &uniform_image(&words));
    load_contexts(&mut r, &mut mem, RowCol::Col, 2000, &uniform_image(&words));
    (r, mem)
}

#[test]
fn cbcast_latches_at_the_end_of_the_issue_cycle() {
    let inc = Context::da(RcOp::Incmt, 1, SrcA::Reg(1));
    let (mut r, mut mem) = setup(&[inc]);
    let st = step(&mut r, &cbcast(all_rows(), 1), &mut mem); // t
    assert!(!st.array_busy);
    assert_eq!(r.cell(0).ctx, inc.encode(), "ctx at the start of t+1");
    assert_eq!(r.cell(0).regs[1], 0);
    let st = step(&mut r, &nop(), &mut mem); // t+1: executes
    assert!(st.array_busy, "a context is executing");
    assert_eq!(
        (r.cell(0).ctx, r.cell(63).regs[1]),
        (0, 1),
        "visible from t+2"
    );
    let st = step(&mut r, &nop(), &mut mem);
    assert!(!st.array_busy);
    // Back to back, one per cycle, single column: only column 5 counts.
    for _ in 0..3 {
        step(&mut r, &cbcast(col(5), 1), &mut mem);
        assert!(
            r.cell(5).dir && !r.cell(4).dir,
            "direction latched by targeted cells only"
        );
    }
    step(&mut r, &nop(), &mut mem);
    assert_eq!(
        (r.cell(5).regs[1], r.cell(61).regs[1], r.cell(4).regs[1]),
        (4, 4, 1)
    );
    assert!(!r.cell(5).dir, "no context: direction 0");
}

#[test]
fn sbcb_and_dbcb_deliver_fb_data_one_cycle_later() {
    let ld_a = Context::da(RcOp::Bypas, 2, SrcA::FbA);
    let ld_b = Context::db(RcOp::Bypsb, 3, OperandB::Src(SrcB::FbB, Shift::None));
    let (mut r, mut mem) = setup(&[ld_a, ld_b]);
    for e in 0..64 {
        r.design_mut().fb.poke(1, 0, e, 0xa000 + e as u16);
        r.design_mut().fb.poke(1, 1, e, 0xb000 + e as u16);
    }
    // sbcb all rows, context 1, set 1, bank 0, addr 10, one datum per row.
    let sb = Instr::Sbcb {
        lines: all_rows(),
        ctx: 1,
        fb: fb(1, 10, Dist::PerLine),
        bank: 0,
    };
    let st = step(&mut r, &cmd(sb, 0, 0), &mut mem); // t
    assert!(!st.array_busy);
    let st = step(&mut r, &nop(), &mut mem); // t+1: FB data on the bus, cells latch
    assert!(st.array_busy, "between the two cycles of an FB broadcast");
    let c = r.cell(8 * 3 + 1);
    assert_eq!(
        (c.ctx, c.fba, c.fbb, c.dir),
        (ld_a.encode(), 0xa000 + 13, 0, false)
    );
    let st = step(&mut r, &nop(), &mut mem); // t+2: executes
    assert!(st.array_busy);
    assert_eq!(r.cell(8 * 3 + 1).regs[2], 0xa000 + 13, "visible from t+3");
    assert_eq!(r.cell(8 * 7).regs[2], 0xa000 + 17);
    assert!(!step(&mut r, &nop(), &mut mem).array_busy);
    // dbcb to column 6 only, one datum per cell (position = row): both buses.
    let db = Instr::Dbcb {
        lines: col(6),
        ctx: 2,
        fb: fb(1, 60, Dist::PerCell),
    };
    step(&mut r, &cmd(db, 0, 0), &mut mem);
    step(&mut r, &nop(), &mut mem);
    let c = r.cell(8 * 5 + 6);
    assert_eq!(
        (c.fba, c.fbb, c.dir),
        (0xa000 + (60 + 5) % 64, 0xb000 + 1, true)
    );
    assert_eq!(r.cell(8 * 5 + 5).fbb, 0);
    step(&mut r, &nop(), &mut mem);
    assert_eq!(r.cell(8 * 5 + 6).regs[3], 0xb001);
    // sbcb bank 1: bus B only.
    let sb1 = Instr::Sbcb {
        lines: all_rows(),
        ctx: 2,
        fb: fb(1, 0, Dist::All),
        bank: 1,
    };
    step(&mut r, &cmd(sb1, 0, 0), &mut mem);
    step(&mut r, &nop(), &mut mem);
    assert_eq!((r.cell(9).fba, r.cell(9).fbb), (0, 0xb000));
}

#[test]
fn wfb_writes_a_line_at_the_end_of_its_second_cycle() {
    let set_out = Context::dab(RcOp::Addab, 0, SrcA::Reg(0), OperandB::Imm(0));
    let (mut r, mut mem) = setup(&[set_out]);
    for i in 0..64 {
        r.design_mut().array.cells[i].regs[0].q.next = ((0x300 + i) as u64).into();
    }
    step(&mut r, &cbcast(all_rows(), 1), &mut mem);
    step(&mut r, &nop(), &mut mem);
    // wfbi line 2 (row), set 0, bank 1, addr 62: entries 62, 63, 0 .. 5.
    let w = Instr::Wfbi {
        line: 2,
        rc: RowCol::Row,
        set: 0,
        bank: 1,
        addr: 62,
    };
    step(&mut r, &cmd(w, 0, 0), &mut mem);
    assert_eq!(r.fb_entry(0, 1, 62), 0, "not yet: end of the second cycle");
    step(&mut r, &nop(), &mut mem);
    for p in 0..8 {
        assert_eq!(r.fb_entry(0, 1, (62 + p) % 64), 0x300 + 16 + p as u16);
    }
    // wfb: column 7, address from the register value (cmd_rt).
    let w = Instr::Wfb {
        line: 7,
        rc: RowCol::Col,
        set: 1,
        bank: 0,
        ra: 9,
    };
    step(&mut r, &cmd(w, 0, 20), &mut mem);
    step(&mut r, &nop(), &mut mem);
    for p in 0..8 {
        assert_eq!(r.fb_entry(1, 0, 20 + p), 0x300 + 8 * p as u16 + 7);
    }
}

#[test]
fn rcrisc_rcawk_and_zbuffer_read_back_on_rd_data() {
    let sleep = Context::pbran(Cond::Al, 2);
    let (mut r, mut mem) = setup(&[sleep]);
    for i in 0..64 {
        r.design_mut().array.cells[i].out_reg.q.next = ((0xdead_0000u32 + i as u32) as u64).into();
    }
    let st = step(
        &mut r,
        &cmd(
            Instr::Rcrisc {
                rd: 1,
                row: 6,
                col: 3,
            },
            0,
            0,
        ),
        &mut mem,
    );
    assert_eq!(
        st.rd_data,
        0xdead_0000 + 51,
        "combinational in the issue cycle"
    );
    assert_eq!(step(&mut r, &nop(), &mut mem).rd_data, 0);
    // Column 2 sleeps: 56 awake.
    step(&mut r, &cbcast(col(2), 1), &mut mem);
    step(&mut r, &nop(), &mut mem);
    assert_eq!(
        step(&mut r, &cmd(Instr::Rcawk { rd: 1 }, 0, 0), &mut mem).rd_data,
        56
    );
    // zrdz / zrdc: the entry in the second cycle.
    r.design_mut().zbuf.d0[0].poke(3, (0x1234u64).into()); // entry 6 = row 3, even
    r.design_mut().zbuf.c0[0].poke(3, (0xabcdefu64).into());
    let st = step(&mut r, &cmd(Instr::Zrdz { rd: 2, rs: 3 }, 0, 6), &mut mem);
    assert_eq!(st.rd_data, 0);
    assert_eq!(step(&mut r, &nop(), &mut mem).rd_data, 0x1234);
    step(&mut r, &cmd(Instr::Zrdc { rd: 2, rs: 3 }, 0, 6), &mut mem);
    assert_eq!(step(&mut r, &nop(), &mut mem).rd_data, 0xabcdef);
    step(
        &mut r,
        &cmd(Instr::Zrdc { rd: 2, rs: 3 }, 0, 16 * 8),
        &mut mem,
    );
    assert_eq!(step(&mut r, &nop(), &mut mem).rd_data, 0, "out of range");
}

#[test]
fn zclr_clears_two_entries_per_cycle() {
    let mut r = rtl(small()); // 16 x 8 = 128 entries: 64 cycles
    let mut mem = Mem::new(16);
    for row in 0..64 {
        r.design_mut().zbuf.d0[0].poke(row, 9u64.into());
        r.design_mut().zbuf.d0[2].poke(row, 9u64.into());
    }
    let st = step(
        &mut r,
        &cmd(Instr::Zclr { rs: 1 }, 0x00ff_8844, 0),
        &mut mem,
    );
    assert!(!st.zclr_busy);
    for i in 1..64 {
        assert_eq!(r.zbuf_entry(2 * i - 1), (0, 0xff8844));
        assert_eq!(r.zbuf_entry(2 * i).0, 9, "entry {} not yet", 2 * i);
        assert!(step(&mut r, &nop(), &mut mem).zclr_busy, "cycle t+{i}");
    }
    assert!(!step(&mut r, &nop(), &mut mem).zclr_busy);
    assert_eq!(r.zbuffer().len(), 16 * 8, "the snapshot has W·H entries");
    assert!(r.zbuffer().iter().all(|e| *e == (0, 0xff8844)));
}

/// Every cell stores a pixel: x = column, y = row, z = 10 + 8 * row + col.
fn pixel_program() -> Vec<Context> {
    let imm = |k: i16| OperandB::Imm(k);
    vec![
        // FBA carries 8 * row + col (loaded by per-cell sbcb).
        Context::db(RcOp::Bypsb, 0, OperandB::Src(SrcB::FbA, Shift::None)), // r0 = idx
        Context::dab(RcOp::Andab, 1, SrcA::Reg(0), imm(7)),                 // r1 = col
        Context::dab(RcOp::Shrab, 2, SrcA::Reg(0), imm(3)),                 // r2 = row
        Context::dab(RcOp::Addab, 3, SrcA::Reg(0), imm(10)),                // r3 = z
        Context::db(RcOp::Bypsb, 4, imm(0x7ff)),                            // r4..r6 colour
        Context::dab(RcOp::Shlab, 5, SrcA::Reg(0), imm(8)),
        Context::db(RcOp::Bypsb, 6, imm(0x100)),
        Context::zstor(1, 0xff),
    ]
}

#[test]
fn zstor_from_the_array_into_the_zbuffer() {
    let prog = pixel_program();
    let (mut r, mut mem) = setup(&prog);
    // FB entry e = e; one sbcb per row with dist 2 hands cell (row, col) entry 8 row + col.
    for e in 0..64 {
        r.design_mut().fb.poke(0, 0, e, e as u16);
    }
    for row in 0..8u8 {
        let s = Instr::Sbcb {
            lines: Lines {
                rc: RowCol::Row,
                only: Some(row),
            },
            ctx: 1,
            fb: fb(0, 8 * row as u16, Dist::PerCell),
            bank: 0,
        };
        step(&mut r, &cmd(s, 0, 0), &mut mem);
        step(&mut r, &nop(), &mut mem);
    }
    for k in 2..=7 {
        step(&mut r, &cbcast(all_rows(), k), &mut mem);
    }
    step(&mut r, &nop(), &mut mem);
    step(&mut r, &nop(), &mut mem);
    assert_eq!(r.cell(8 * 5 + 3).regs[..4], [43, 3, 5, 53]);
    // ZSTOR on all rows: per port, the lowest index wins (cells 0 and 1).
    step(&mut r, &cbcast(all_rows(), 8), &mut mem); // t
    let st = step(&mut r, &nop(), &mut mem); // t+1: executes, requests formed
    assert!(st.array_busy);
    assert_eq!(r.zcycle().req, [None, None]);
    let st = step(&mut r, &nop(), &mut mem); // t+2: latched, committed at its end
    assert!(st.array_busy, "a Z request is uncommitted");
    let req0 = ZRequest {
        x: 0,
        y: 0,
        z: 10,
        colour: 0x07_00_01,
        key: 0,
    };
    let req1 = ZRequest {
        x: 1,
        y: 0,
        z: 11,
        colour: 0x07_01_01,
        key: 0,
    };
    assert_eq!(r.zcycle().req, [Some(req0), Some(req1)]);
    let w = |addr, q: ZRequest| {
        Some(ZWrite {
            addr,
            depth: q.z,
            colour: q.colour,
            key: 0,
        })
    };
    assert_eq!(r.zcycle().writes, [w(0, req0), w(1, req1)]);
    assert_eq!(
        (r.zbuf_entry(0), r.zbuf_entry(1)),
        ((10, 0x070001), (11, 0x070101))
    );
    assert!(!step(&mut r, &nop(), &mut mem).array_busy);
    // One row at a time, one pair per cycle (a different context per pair): all 64 land.
    let pairs: Vec<Context> = (0..4).map(|p| Context::zstor(1, 0b11 << (2 * p))).collect();
    let mut words = vec![0u32];
    words.extend(prog.iter().chain(&pairs).map(|c| c.encode()));
    load_contexts(&mut r, &mut mem, RowCol::Row, 1000, &uniform_image(&words));
    for row in 0..8u8 {
        for p in 0..4u8 {
            let lines = Lines {
                rc: RowCol::Row,
                only: Some(row),
            };
            step(&mut r, &cbcast(lines, 9 + p), &mut mem);
        }
    }
    step(&mut r, &nop(), &mut mem);
    step(&mut r, &nop(), &mut mem);
    for i in 0..64usize {
        let (y, x) = (i / 8, i % 8);
        assert_eq!(
            r.zbuf_entry(16 * y + x),
            (10 + i as u16, 0x07_00_01 | (i as u32) << 8),
            "pixel {i}"
        );
    }
}

#[test]
fn vcd_trace_uses_the_shared_names() {
    let inc = Context::da(RcOp::Incmt, 1, SrcA::Reg(1));
    let (mut r, mut mem) = setup(&[inc]);
    let dir = std::env::temp_dir().join(format!("morpho-hdl-vcd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("arch.vcd");
    let full = dir.join("full.vcd");
    r.trace_to(&path).unwrap();
    r.dump_to(&full).unwrap();
    let start = r.cycles();
    step(&mut r, &cbcast(all_rows(), 1), &mut mem);
    step(&mut r, &nop(), &mut mem);
    step(&mut r, &nop(), &mut mem);
    r.finish().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let vars = eda::vcd_variables(&text);
    let has = |scope: &str, name: &str| vars.iter().any(|(s, n)| s == scope && n == name);
    assert!(has("morpho", "cycle"));
    assert!(has("morpho.cmd", "instr"));
    assert!(has("morpho.array.rc_7_3", "r15"));
    assert!(has("morpho.array.rc_0_0", "awake"));
    assert!(has("morpho.dma", "remaining"));
    assert!(has("morpho.zbuf", "w1_colour"));
    assert!(has("morpho.status", "rd_data"));
    assert_eq!(vars.len(), 1 + 4 + 64 * 25 + 4 + 18 + 2 + 6);
    assert!(text.contains("$timescale 1 ns $end") || text.contains("$timescale 1ns $end"));
    for t in 0..=3 {
        assert!(
            text.contains(&format!("\n#{}\n", 10 * (start + t))),
            "sample at cycle {t}"
        );
    }
    assert!(std::fs::metadata(&full).unwrap().len() > 10_000);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A program that reads the neighbours, the quadrants, the express lanes and OUT, sleeps
/// and wakes (for the evaluation-shortcut tests).
fn shortcut_program() -> Vec<Context> {
    vec![
        Context::dab(
            RcOp::Macab,
            3,
            SrcA::North,
            OperandB::Src(SrcB::Reg(3), Shift::Right(3)),
        ),
        Context::dab(
            RcOp::Addab,
            4,
            SrcA::East,
            OperandB::Src(SrcB::Out, Shift::Left(2)),
        ),
        Context::dab(RcOp::Subab, 5, SrcA::QRow(1), OperandB::Imm(-7)),
        Context::pbran(Cond::Lt, 1),
        Context::ptarg(1),
        Context::dab(
            RcOp::Xorab,
            3,
            SrcA::XCol,
            OperandB::Src(SrcB::Reg(4), Shift::None),
        ),
    ]
}

/// Cycle `c` of the shortcut tests: a broadcast of context `1 + ...` to all rows or a column.
fn shortcut_beat(c: u32, contexts: usize) -> Command {
    let k = 1 + (c * 7 + c / 5) % contexts as u32;
    let lines = if c.is_multiple_of(3) {
        all_rows()
    } else {
        col((c % 8) as u8)
    };
    cbcast(lines, k as u8)
}

/// The cells' evaluation shortcut and the array's skipping of settled cells
/// (`hdl::rc_array::Cells`) change nothing: not the state after each cycle, and not any
/// signal of the full rust-hdl dump (which would show an input a skipped cell had not
/// taken), with registers poked before the first cycle. The switch is per module: one
/// instance with the shortcuts off and one with them on step side by side.
#[test]
fn evaluation_shortcut_changes_nothing() {
    let dir = std::env::temp_dir().join(format!("morpho-hdl-shortcut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let prog = shortcut_program();
    let make = |shortcuts: bool| {
        let cfg = RtlConfig {
            eval_shortcuts: shortcuts,
            ..small()
        };
        let (mut r, mem) = setup_with(cfg, &prog);
        assert_eq!(r.eval_shortcuts(), shortcuts);
        for i in 0..64 {
            r.design_mut().array.cells[i].regs[3].q.next = ((i * 977) as u64).into();
        }
        let vcd = dir.join(format!("dump-{shortcuts}.vcd"));
        r.dump_to(&vcd).unwrap();
        (r, mem, vcd)
    };
    let (mut slow, mut slow_mem, slow_vcd) = make(false);
    let (mut fast, mut fast_mem, fast_vcd) = make(true);
    for c in 0..120u32 {
        let beat = shortcut_beat(c, prog.len());
        step(&mut slow, &beat, &mut slow_mem);
        step(&mut fast, &beat, &mut fast_mem);
        assert_eq!(slow.cells(), fast.cells(), "cycle {c}");
    }
    slow.finish().unwrap();
    fast.finish().unwrap();
    // The value changes, after the header (whose identifiers may differ).
    let body = |p: &std::path::Path| {
        let text = std::fs::read_to_string(p).unwrap();
        text.split("$enddefinitions").nth(1).unwrap().to_string()
    };
    let (slow_body, fast_body) = (body(&slow_vcd), body(&fast_vcd));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        slow_body.len() > 100_000,
        "dump of {} bytes",
        slow_body.len()
    );
    assert!(slow_body == fast_body, "the full dumps differ");
}

/// The switch reaches every block and can be flipped between cycles (and survives a
/// reset): a module whose shortcuts go off and on every few cycles ends every cycle in the
/// state of one that keeps them on.
#[test]
fn evaluation_shortcuts_switch_per_instance_at_run_time() {
    let prog = shortcut_program();
    let (mut flip, mut flip_mem) = setup(&prog);
    let (mut fast, mut fast_mem) = setup(&prog);
    assert!(flip.eval_shortcuts() && fast.eval_shortcuts());
    for c in 0..90u32 {
        if c % 7 == 0 {
            let on = c % 14 != 0;
            flip.set_eval_shortcuts(on);
            assert_eq!(flip.eval_shortcuts(), on, "cycle {c}");
            assert!(fast.eval_shortcuts(), "the other instance keeps its own");
            let cells = &flip.design().array.cells;
            assert!(cells.iter().all(|cell| cell.eval_shortcuts() == on));
        }
        let beat = shortcut_beat(c, prog.len());
        step(&mut flip, &beat, &mut flip_mem);
        step(&mut fast, &beat, &mut fast_mem);
        assert_eq!(flip.cells(), fast.cells(), "cycle {c}");
    }
    flip.set_eval_shortcuts(false);
    flip.reset().unwrap();
    assert!(!flip.eval_shortcuts(), "a reset keeps the setting");
}

#[test]
fn busy_kernel_speed() {
    // All 64 cells execute a MAC with an output shift every cycle (cbcast each cycle).
    let mac = Context::dab(
        RcOp::Macab,
        3,
        SrcA::North,
        OperandB::Src(SrcB::Reg(3), Shift::Right(1)),
    );
    let mut r = rtl(hdl::RtlConfig::default());
    let mut mem = Mem::new(4096);
    load_contexts(
        &mut r,
        &mut mem,
        RowCol::Row,
        1000,
        &uniform_image(&[0, mac.encode()]),
    );
    let n = 2000;
    let c = cbcast(all_rows(), 1);
    let t = std::time::Instant::now();
    for _ in 0..n {
        step(&mut r, &c, &mut mem);
    }
    let rate = n as f64 / t.elapsed().as_secs_f64();
    println!("busy kernel (64 x MAC per cycle, default config): {rate:.0} cycles/s");
    let idle = Command::default();
    let t = std::time::Instant::now();
    for _ in 0..n {
        step(&mut r, &idle, &mut mem);
    }
    println!(
        "idle module: {:.0} cycles/s",
        n as f64 / t.elapsed().as_secs_f64()
    );
    assert!(rate > 100.0);
}
