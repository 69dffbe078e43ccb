//! RC array: every op of docs/isa.md §1, shifter, wr/wo, flags, predication, every mux source
//! and the interconnect geometry of architecture.md §4.3, PBRAN/PTARG, the context pipeline
//! of §4.2, and the directed tests from the source (set 39, end of span).

#![allow(clippy::needless_range_loop)]

mod sim_util;
use sim_util::*;

/// Reference semantics, written from the isa.md table independently of the model.
fn reference(op: RcOp, a: u16, b: u16, out: u32) -> u32 {
    let sa = a as i16 as i64;
    let sb = b as i16 as i64;
    let b12 = {
        let v = (b & 0xfff) as i64;
        if v >= 0x800 {
            v - 0x1000
        } else {
            v
        }
    };
    let n = (b & 15) as u32;
    let r: i64 = match op {
        RcOp::Bypas => sa,
        RcOp::Bypsb => sb,
        RcOp::Incmt => sa + 1,
        RcOp::Decmt => sa - 1,
        RcOp::Addab => sa + sb,
        RcOp::Subab | RcOp::Cmpab => sa - sb,
        RcOp::Subba => sb - sa,
        RcOp::Andab => sa & sb,
        RcOp::Orrab => sa | sb,
        RcOp::Xorab => sa ^ sb,
        RcOp::Notaa => !sa,
        RcOp::Shlab => sa << n,
        RcOp::Shrab => (a as i64) >> n,
        RcOp::Sraab => sa >> n,
        RcOp::Mulab => sa * b12,
        RcOp::Macab => out as i32 as i64 + sa * b12,
        RcOp::Absaa => sa.abs(),
        RcOp::Absdf => (sa - sb).abs(),
        RcOp::Minab => sa.min(sb),
        RcOp::Maxab => sa.max(sb),
        RcOp::Negaa => -sa,
        RcOp::Divst => {
            let t = (out as u64) << 1;
            let hi = t >> 16;
            if hi >= b as u64 {
                (((hi - b as u64) << 16) | (t & 0xffff) | 1) as i64
            } else {
                t as i64
            }
        }
        _ => unreachable!(),
    };
    r as u32
}

const VALUES: [u16; 8] = [0, 1, 0xffff, 0x7fff, 0x8000, 0x1234, 0xfedc, 0x0801];

fn op_context(op: RcOp, shift: Shift) -> Context {
    use model::isa::context::Shape;
    let b = OperandB::Src(SrcB::Reg(2), shift);
    match op.shape() {
        Shape::DA => Context::da(op, 3, SrcA::Reg(1)).with_shift(shift),
        Shape::DB => Context::db(op, 3, b),
        Shape::DAB => Context::dab(op, 3, SrcA::Reg(1), b),
        Shape::AB => Context::cmp(SrcA::Reg(1), reg(2)),
        _ => unreachable!(),
    }
}

trait WithShift {
    fn with_shift(self, s: Shift) -> Self;
}
impl WithShift for Context {
    fn with_shift(mut self, s: Shift) -> Self {
        self.b = OperandB::Src(SrcB::Reg(0), s);
        self
    }
}

fn alu_ops() -> Vec<RcOp> {
    RcOp::ALL
        .iter()
        .copied()
        .filter(|o| !matches!(o, RcOp::Keepp | RcOp::Pbran | RcOp::Ptarg | RcOp::Zstor))
        .collect()
}

#[test]
fn every_op_every_shift_matches_the_table() {
    for op in alu_ops() {
        for shift in [
            Shift::None,
            Shift::Left(3),
            Shift::Right(5),
            Shift::Left(15),
        ] {
            if op == RcOp::Cmpab && shift != Shift::None {
                continue;
            }
            let c = op_context(op, shift);
            assert_eq!(Context::decode(c.encode()), Ok(c), "{c}");
            let mut rig = Rig::new();
            // 64 cells, 64 operand pairs; OUT seeds MAC and DIVST.
            for i in 0..64 {
                rig.set_reg(i, 1, VALUES[i % 8]);
                rig.set_reg(i, 2, VALUES[i / 8]);
                rig.set_reg(i, 3, 0xaaaa);
                rig.set_out(i, 0x0003_0000 | (i as u32 * 77));
            }
            let before: Vec<CellState> = (0..64).map(|i| rig.cell(i)).collect();
            rig.exec_rows(c);
            for i in 0..64 {
                let (a, b) = (VALUES[i % 8], VALUES[i / 8]);
                let r = reference(op, a, b, before[i].out);
                let s = match shift {
                    Shift::None => r,
                    Shift::Left(n) => r << n,
                    Shift::Right(n) => ((r as i32) >> n) as u32,
                };
                let got = rig.cell(i);
                if op == RcOp::Cmpab {
                    assert_eq!(got.regs, before[i].regs, "CMPAB writes no register");
                    assert_eq!(got.out, before[i].out, "CMPAB writes no OUT");
                    assert_eq!(
                        (got.z, got.n),
                        (r == 0, (r as i32) < 0),
                        "{c} a={a:#x} b={b:#x}"
                    );
                    continue;
                }
                assert_eq!(
                    got.out, s,
                    "{c}: a={a:#x} b={b:#x} out={:#x}",
                    before[i].out
                );
                assert_eq!(got.regs[3], s as u16, "{c}");
                assert_eq!(got.z, s == 0, "{c} Z from the shifted result");
                assert_eq!(got.n, (s as i32) < 0, "{c} N = S[31]");
            }
        }
    }
}

#[test]
fn constant_operand_is_sign_extended_12_bit() {
    let mut rig = Rig::new();
    rig.set_reg(0, 1, 10);
    rig.exec_rows(Context::dab(RcOp::Addab, 3, SrcA::Reg(1), imm(-2048)));
    assert_eq!(rig.cell(0).regs[3], (10 - 2048i32) as u16);
    rig.exec_rows(Context::db(RcOp::Bypsb, 4, imm(2047)));
    assert_eq!(rig.cell(5).regs[4], 2047);
    assert_eq!(rig.cell(5).out, 2047);
}

#[test]
fn wr_only_and_wo_only() {
    let mut rig = Rig::new();
    rig.set_reg(0, 1, 5);
    rig.set_out(0, 0x1234_5678);
    // nout: register only; OUT and flags keep their values.
    let mut c = Context::da(RcOp::Incmt, 3, SrcA::Reg(1));
    c.wo = false;
    rig.exec_rows(c);
    let s = rig.cell(0);
    assert_eq!((s.regs[3], s.out, s.z, s.n), (6, 0x1234_5678, false, false));
    // out: OUT and flags only.
    let mut c = Context::da(RcOp::Decmt, 0, SrcA::Reg(0));
    c.wr = false;
    rig.exec_rows(c);
    let s = rig.cell(0);
    assert_eq!(s.out, 0xffff_ffff);
    assert!(s.n && !s.z);
    assert_eq!(s.regs[0], 0, "no register written");
    assert_eq!(s.regs[3], 6);
}

#[test]
fn overflow_events_count_lost_high_bits() {
    let mut m = Machine::with_image(&small_cfg(), &{
        let mut b = ImageBuilder::new();
        b.li(1, 0x100);
        b.op(ldctx(1, 0, RowCol::Row, 0, 8));
        b.op(Instr::Dwait);
        b.op(cbcast_all(RowCol::Row, 0));
        b.op(Instr::Halt);
        // r3 = r1 << 4 stored in 16 bits
        let c = Context::dab(
            RcOp::Addab,
            3,
            SrcA::Reg(1),
            OperandB::Src(SrcB::Reg(0), Shift::Left(4)),
        );
        b.contexts(0x100, &(0..8).map(|s| (0, s, c)).collect::<Vec<_>>());
        b.build()
    })
    .unwrap();
    // Cell 0: 0x0fff << 4 = 0xfff0 (0x0000fff0 ≠ sext(0xfff0)) overflows; cell 1: 0x7ff fits.
    let mut s = m.module().cell(0);
    s.regs[1] = 0x0fff;
    m.module_mut().poke_cell(0, &s);
    s.regs[1] = 0x07ff;
    m.module_mut().poke_cell(1, &s);
    let r = m.run(1000).unwrap();
    assert_eq!(r.counters.module.cells.overflow16, 1);
    assert_eq!(m.module().cell(0).regs[3], 0xfff0);
}

#[test]
fn mac_accumulates_and_mul_is_16_by_12() {
    let mut rig = Rig::new();
    rig.set_reg(0, 1, 1000);
    rig.set_reg(0, 2, 0x0fff); // b12 = -1
    rig.set_reg(1, 1, 0x8000); // -32768
    rig.set_reg(1, 2, 0x07ff); // 2047
    rig.exec_rows(Context::dab(RcOp::Mulab, 3, SrcA::Reg(1), reg(2)));
    assert_eq!(rig.cell(0).out, (-1000i32) as u32);
    assert_eq!(rig.cell(1).out, (-32768i32 * 2047) as u32, "fits 28 bits");
    let mut c = Context::dab(RcOp::Macab, 3, SrcA::Reg(1), reg(2));
    c.wr = false;
    c.rd = 0;
    rig.exec_rows(c);
    rig.exec_rows(c);
    assert_eq!(rig.cell(0).out, (-3000i32) as u32);
}

#[test]
fn divst_sixteen_steps_divide() {
    for (n, d, q, r) in [
        (1000u16, 7u16, 142u16, 6u16),
        (65535, 1, 65535, 0),
        (5, 0, 0xffff, 5),
        (3, 9, 0, 3),
    ] {
        let mut rig = Rig::new();
        rig.set_out(0, n as u32);
        rig.set_reg(0, 2, d);
        let mut c = Context::db(RcOp::Divst, 0, reg(2));
        c.wr = false;
        for _ in 0..16 {
            rig.exec_rows(c);
        }
        let out = rig.cell(0).out;
        assert_eq!((out as u16, (out >> 16) as u16), (q, r), "{n}/{d}");
    }
}

#[test]
fn predication_on_every_condition() {
    // Flags per cell: (Z, N) = (0,0), (1,0), (0,1), (1,1) by column.
    for cond in Cond::ALL {
        let mut rig = Rig::new();
        for i in 0..64 {
            let mut s = rig.cell(i);
            s.z = i % 4 == 1 || i % 4 == 3;
            s.n = i % 4 >= 2;
            s.regs[3] = 7;
            rig.m.poke_cell(i, &s);
        }
        rig.exec_rows(Context::db(RcOp::Bypsb, 3, imm(1)).when(cond));
        let mut off = 0;
        for i in 0..64 {
            let (z, n) = (i % 4 == 1 || i % 4 == 3, i % 4 >= 2);
            let ran = rig.cell(i).regs[3] == 1;
            assert_eq!(ran, cond.holds(z, n), "{cond:?} z={z} n={n}");
            off += !ran as u64;
        }
        assert_eq!(rig.m.stats().cells.predicated_off, off);
    }
}

/// Expected source cell for mux A codes 16..=29 at (r, c), from architecture.md §4.3.
fn expected_source(code: u32, r: usize, c: usize) -> usize {
    let at = |r: usize, c: usize| 8 * (r % 8) + (c % 8);
    match code {
        16 => at(r + 7, c),
        17 => at(r + 1, c),
        18 => at(r, c + 1),
        19 => at(r, c + 7),
        20..=23 => at(r, 4 * (c / 4) + (code - 20) as usize),
        24..=27 => at(4 * (r / 4) + (code - 24) as usize, c),
        28 => at(r, c ^ 4),
        29 => at(r ^ 4, c),
        _ => unreachable!(),
    }
}

#[test]
fn every_interconnect_source_row_and_column_broadcasts() {
    for rc in [RowCol::Row, RowCol::Col] {
        for code in 16..=29u32 {
            let a = SrcA::from_code(code).unwrap();
            let mut rig = Rig::new();
            for i in 0..64 {
                // OUT high half must not leak: only OUT[15:0] is routed.
                rig.set_out(i, 0xabcd_0000 | (0x100 + i as u32));
            }
            let c = Context::da(RcOp::Bypas, 3, a);
            for s in 0..8 {
                rig.m.poke_cm(rc as usize, s, 0, c.encode());
            }
            rig.issue(cbcast_all(rc, 0), 0, 0);
            rig.idle(1);
            for i in 0..64 {
                let want = 0x100 + expected_source(code, i / 8, i % 8) as u16;
                assert_eq!(rig.cell(i).regs[3], want, "{a} at cell {i} ({rc:?})");
            }
        }
        // Mux B neighbours (codes 16..19) too.
        for code in 16..=19u32 {
            let b = SrcB::from_code(code).unwrap();
            let mut rig = Rig::new();
            for i in 0..64 {
                rig.set_out(i, 0x200 + i as u32);
            }
            let c = Context::db(RcOp::Bypsb, 4, src(b));
            for s in 0..8 {
                rig.m.poke_cm(rc as usize, s, 0, c.encode());
            }
            rig.issue(cbcast_all(rc, 0), 0, 0);
            rig.idle(1);
            for i in 0..64 {
                let want = 0x200 + expected_source(code, i / 8, i % 8) as u16;
                assert_eq!(rig.cell(i).regs[4], want, "B {b} at cell {i}");
            }
        }
    }
}

#[test]
fn register_and_own_out_sources() {
    let mut rig = Rig::new();
    for i in 0..64 {
        for k in 0..16 {
            rig.set_reg(i, k, (i * 16 + k) as u16);
        }
        rig.set_out(i, 0x5000 + i as u32);
    }
    for k in 0..16u8 {
        rig.exec_rows(Context::dab(RcOp::Addab, 15, SrcA::Reg(k), imm(0)));
        assert_eq!(rig.cell(9).regs[15], (9 * 16 + k as usize) as u16, "A r{k}");
        rig.set_reg(9, 15, 9 * 16 + 15);
        rig.exec_rows(Context::db(RcOp::Bypsb, 14, reg(k)));
        let want = if k == 14 {
            9 * 16 + 14
        } else {
            (9 * 16 + k as usize) as u16
        };
        assert_eq!(rig.cell(9).regs[14], want, "B r{k}");
        rig.set_reg(9, 14, 9 * 16 + 14);
        rig.set_out(9, 0x5009);
    }
    let mut rig = Rig::new();
    rig.set_out(3, 0xffff_8001);
    rig.exec_rows(Context::da(RcOp::Bypas, 1, SrcA::Out));
    assert_eq!(rig.cell(3).regs[1], 0x8001);
    assert_eq!(rig.cell(3).out, 0xffff_8001, "sext of OUT[15:0]");
    rig.set_out(3, 0x0000_0005);
    rig.exec_rows(Context::db(RcOp::Bypsb, 1, src(SrcB::Out)));
    assert_eq!(rig.cell(3).regs[1], 5);
}

#[test]
fn broadcast_pipeline_timing_and_untargeted_cells() {
    let mut rig = Rig::new();
    let c = Context::db(RcOp::Bypsb, 1, imm(9));
    rig.m.poke_cm(1, 2, 5, c.encode()); // column block, set 2, ctx 5
                                        // Cycle t: cbcast to column 2 only.
    let st = rig.issue(cbcast_line(RowCol::Col, 2, 5), 0, 0);
    assert!(!st.array_busy, "status is the start-of-cycle state");
    // Start of t+1: context registers loaded, nothing executed yet.
    assert!(rig.m.status().array_busy);
    for i in 0..64 {
        let s = rig.cell(i);
        if i % 8 == 2 {
            assert_eq!((s.ctx, s.dir), (c.encode(), true));
        } else {
            assert_eq!((s.ctx, s.dir, s.fba, s.fbb), (0, false, 0, 0));
        }
        assert_eq!(s.regs[1], 0);
    }
    // t+1 executes; visible from t+2.
    rig.idle(1);
    for i in 0..64 {
        assert_eq!(rig.cell(i).regs[1], if i % 8 == 2 { 9 } else { 0 });
        assert_eq!(
            rig.cell(i).ctx,
            0,
            "no context reached the cells at the end of t+1"
        );
    }
    assert!(!rig.m.status().array_busy);
    let st = rig.m.stats();
    assert_eq!(st.broadcasts, 1);
    assert_eq!(st.cells.executed, 8);
}

#[test]
fn mimd_across_lines_each_line_reads_its_own_set() {
    let mut rig = Rig::new();
    for s in 0..8u8 {
        rig.m.poke_cm(
            0,
            s as usize,
            7,
            Context::db(RcOp::Bypsb, 2, imm(s as i16 * 10)).encode(),
        );
    }
    rig.issue(cbcast_all(RowCol::Row, 7), 0, 0);
    rig.idle(1);
    for i in 0..64 {
        assert_eq!(rig.cell(i).regs[2], (i / 8 * 10) as u16);
    }
}

#[test]
fn pbran_sleeps_ptarg_wakes_by_tag_and_sleepers_keep_state() {
    let mut rig = Rig::new();
    for i in 0..64 {
        let mut s = rig.cell(i);
        s.z = i % 2 == 0;
        s.regs[5] = 100;
        rig.m.poke_cell(i, &s);
    }
    rig.exec_rows(Context::pbran(Cond::Eq, 3));
    for i in 0..64 {
        assert_eq!(rig.cell(i).awake, i % 2 == 1);
        if i % 2 == 0 {
            assert_eq!(rig.cell(i).tag, 3);
        }
    }
    assert_eq!(rig.m.stats().cells.slept, 32);
    // Sleeping cells ignore ordinary ops and PBRAN.
    rig.exec_rows(Context::db(RcOp::Bypsb, 5, imm(1)));
    rig.exec_rows(Context::pbran(Cond::Al, 4));
    for i in 0..64 {
        let s = rig.cell(i);
        if i % 2 == 0 {
            assert_eq!((s.regs[5], s.awake, s.tag), (100, false, 3));
        } else {
            assert_eq!((s.regs[5], s.awake, s.tag), (1, false, 4));
        }
    }
    // PTARG with the other label wakes only the tag-4 sleepers.
    rig.exec_rows(Context::ptarg(4));
    for i in 0..64 {
        assert_eq!(rig.cell(i).awake, i % 2 == 1);
    }
    rig.exec_rows(Context::ptarg(3));
    assert_eq!(rig.m.array().awake_count(), 64);
    assert_eq!(rig.m.stats().cells.woken, 64);
}

#[test]
fn invalid_context_executed_is_an_error_with_cell_and_word() {
    let mut rig = Rig::new();
    let bad = 31u32 << 27; // op 31 does not exist
    rig.m.poke_cm(0, 3, 1, bad);
    rig.issue(cbcast_line(RowCol::Row, 3, 1), 0, 0);
    let e = rig.m.cycle(&Command::default(), &mut rig.mem).unwrap_err();
    match e {
        model::sim::ModuleError::InvalidContext {
            row,
            col,
            word,
            cycle,
            ..
        } => {
            assert_eq!((row, col, word, cycle), (3, 0, bad, 1));
        }
        other => panic!("{other:?}"),
    }
}

/// Program: load a row-block image, then the given broadcasts, halt.
fn program(entries: &[(u8, u8, Context)], body: &[Instr]) -> ImageBuilder {
    let mut b = ImageBuilder::new();
    b.li(1, 0x200);
    let n = context_image(entries).len() as u16;
    b.op(ldctx(1, 0, RowCol::Row, 0, n));
    b.op(Instr::Dwait);
    b.ops(body);
    b.op(Instr::Halt);
    b.contexts(0x200, entries);
    b
}

#[test]
fn source_set_39_row_0_copies_r1_to_r0() {
    // `set 39,0 BYPAS r0 r1;` and KEEPP on the other rows, broadcast to all rows.
    let mut entries = vec![(39u8, 0u8, Context::da(RcOp::Bypas, 0, SrcA::Reg(1)))];
    for s in 1..8 {
        entries.push((39, s, Context::KEEPP));
    }
    let b = program(&entries, &[cbcast_all(RowCol::Row, 39)]);
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    for i in 0..64 {
        let mut s = m.module().cell(i);
        s.regs[0] = 0x1000 + i as u16;
        s.regs[1] = 0x2000 + i as u16;
        m.module_mut().poke_cell(i, &s);
    }
    let before = m.module().cells();
    let r = m.run(10_000).unwrap();
    assert!(r.halted());
    for i in 0..64 {
        let s = m.module().cell(i);
        if i < 8 {
            assert_eq!(s.regs[0], 0x2000 + i as u16, "row 0 copies r1 to r0");
            assert_eq!(s.out, 0x2000 + i as u32);
        } else {
            assert_eq!(s, before[i], "rows 1..7 unchanged");
        }
    }
    assert_eq!(m.module().cm().word(0, 0, 39), entries[0].2.encode());
}

#[test]
fn source_end_of_span_sleeps_exactly_the_finished_cells() {
    // Cell i scans x = r11 from 0 to its right end r6 = i % 5 + 1.
    let inc = Context::da(RcOp::Incmt, 11, SrcA::Reg(11));
    let sub = Context::dab(RcOp::Subab, 10, SrcA::Reg(6), reg(11));
    let pbr = Context::pbran(Cond::Eq, 1);
    let ptg = Context::ptarg(1);
    let mut entries = Vec::new();
    for s in 0..8 {
        entries.extend([(0, s, inc), (1, s, sub), (2, s, pbr), (3, s, ptg)]);
    }
    let mut body = Vec::new();
    for _ in 0..3 {
        body.extend([
            cbcast_all(RowCol::Row, 0),
            cbcast_all(RowCol::Row, 1),
            cbcast_all(RowCol::Row, 2),
        ]);
    }
    let b = program(&entries, &body);
    let mut m = Machine::with_image(&small_cfg(), &b.build()).unwrap();
    for i in 0..64 {
        let mut s = m.module().cell(i);
        s.regs[6] = (i % 5 + 1) as u16;
        m.module_mut().poke_cell(i, &s);
    }
    m.run(10_000).unwrap();
    for i in 0..64 {
        let end = i % 5 + 1;
        let s = m.module().cell(i);
        // Finished after `end` iterations (≤ 3): asleep with tag 1, x stopped at end.
        if end <= 3 {
            assert!(!s.awake, "cell {i} finished");
            assert_eq!((s.tag, s.regs[11]), (1, end as u16));
        } else {
            assert!(s.awake, "cell {i} still scanning");
            assert_eq!(s.regs[11], 3);
        }
    }
    // PTARG L1: the next scanline, everybody wakes.
    let b2 = program(&entries, &[cbcast_all(RowCol::Row, 3)]);
    let saved = m.module().cells();
    m.load(&b2.build()).unwrap();
    for (i, s) in saved.iter().enumerate() {
        m.module_mut().poke_cell(i, s);
    }
    m.run(10_000).unwrap();
    assert_eq!(m.module().array().awake_count(), 64);
    for (i, s) in saved.iter().enumerate() {
        assert_eq!(
            m.module().cell(i).regs,
            s.regs,
            "woken cells kept their state"
        );
    }
}

/// A small deterministic generator (no external randomness in tests).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[self.next() as usize % v.len()]
    }
}

fn random_context(g: &mut Lcg) -> Context {
    let ops = alu_ops();
    loop {
        let op = g.pick(&ops);
        let a: Vec<SrcA> = SrcA::all().collect();
        let b: Vec<SrcB> = SrcB::all().collect();
        let shift = match g.next() % 3 {
            0 => Shift::None,
            1 => Shift::Left(1 + (g.next() % 15) as u8),
            _ => Shift::Right(1 + (g.next() % 15) as u8),
        };
        let ob = if g.next().is_multiple_of(3) {
            OperandB::Imm((g.next() % 4096) as i16 - 2048)
        } else {
            OperandB::Src(g.pick(&b), shift)
        };
        let mut c = op_context(op, Shift::None);
        c.a = if op.shape().uses_a() {
            g.pick(&a)
        } else {
            SrcA::Reg(0)
        };
        c.b = if op.shape().uses_b() {
            ob
        } else {
            OperandB::Src(SrcB::Reg(0), shift)
        };
        if op.shape().has_dest() {
            c.rd = (g.next() % 16) as u8;
            match g.next() % 3 {
                0 => c.wo = false,
                1 => {
                    c.wr = false;
                    c.rd = 0;
                }
                _ => {}
            }
        }
        c.cond = Cond::ALL[(g.next() % 8) as usize];
        if c.validate().is_ok() {
            return c;
        }
    }
}

#[test]
fn per_line_and_64_lane_paths_agree() {
    let mut g = Lcg(0x5eed);
    for round in 0..300 {
        let c = random_context(&mut g);
        let other1 = Context::db(RcOp::Bypsb, 0, imm(1));
        let other2 = Context::db(RcOp::Bypsb, 0, imm(2));
        let line = (round % 8) as usize;
        let rc = if round % 2 == 0 {
            RowCol::Row
        } else {
            RowCol::Col
        };
        let mut state = vec![];
        for i in 0..64 {
            let mut s = CellState::reset();
            for k in 0..16 {
                s.regs[k] = g.next() as u16;
            }
            s.out = g.next();
            s.z = g.next().is_multiple_of(2);
            s.n = g.next().is_multiple_of(2);
            s.awake = !g.next().is_multiple_of(8);
            state.push((i, s));
        }
        let run = |sets: [Context; 8]| {
            let mut rig = Rig::new();
            for (i, s) in &state {
                rig.m.poke_cell(*i, s);
            }
            for (k, x) in sets.iter().enumerate() {
                rig.m.poke_cm(rc as usize, k, 0, x.encode());
            }
            rig.issue(cbcast_all(rc, 0), 0, 0);
            rig.idle(1);
            (rig.m.cells(), *rig.m.stats())
        };
        // All lines run c (one 64-lane pass) vs line `line` runs c among 3 distinct contexts
        // (per-line passes).
        let (all, _) = run([c; 8]);
        let mut mixed_sets = [other1; 8];
        for (k, x) in mixed_sets.iter_mut().enumerate() {
            if k % 2 == 1 {
                *x = other2;
            }
        }
        mixed_sets[line] = c;
        let (mixed, _) = run(mixed_sets);
        for i in 0..64 {
            let l = if rc == RowCol::Row { i / 8 } else { i % 8 };
            if l == line {
                assert_eq!(mixed[i], all[i], "{c} cell {i} round {round}");
            }
        }
    }
}
