//! Focused tests that kill mutants of `hdl/src` and `model/src/sim` the lockstep campaigns
//! let survive (docs/verification.md, "Mutation score"): each checks one behaviour those
//! campaigns do not reach or do not observe, in a fraction of a second. Also compiled into
//! `mutants_quick.rs`, the test command of scripts/mutants.sh.

use hdl::rc_array::RcArray;
use rust_hdl::prelude::*;

fn settle(a: &mut RcArray) {
    assert!(simulate(a, 200), "the array does not settle");
}

/// One clock edge: low (settled), then high (settled).
fn edge(a: &mut RcArray) {
    a.clock.next = false.into();
    settle(a);
    a.clock.next = true.into();
    settle(a);
}

/// Cell (r, c)'s latched context, FB bus A and B words.
fn latched(a: &RcArray, r: usize, c: usize) -> (u32, u16, u16) {
    let cell = &a.cells[8 * r + c];
    (
        cell.ctx.q.val().to_u32(),
        cell.fba.q.val().to_u16(),
        cell.fbb.q.val().to_u16(),
    )
}

/// RcArray's evaluation shortcut skips the logic when no input changed in the last settle
/// iteration (`reads_changed`). Each input changed alone, with the clock low and nothing
/// else moving, must still reach the cells at the next edge (or the combinational outputs
/// at once): the lockstep campaigns change these inputs together with others, so a
/// shortcut that missed one of them alone went unseen.
#[test]
fn rc_array_takes_each_input_that_changes_alone() {
    let mut a = Box::new(RcArray::default());
    a.connect_all();
    settle(&mut a);
    // Every row runs context 1 with one FB word per row on both buses.
    a.bc_dir.next = false;
    a.bc_per_line.next = true;
    a.bc_fba_en.next = true;
    a.bc_fbb_en.next = true;
    for l in 0..8 {
        a.bc_line_en[l].next = true;
        a.bc_ctx[l].next = 1.into();
        a.bc_fba[l].next = (0xa0 + l as u64).into();
        a.bc_fbb[l].next = (0xb0 + l as u64).into();
    }
    edge(&mut a);
    let all = |a: &RcArray, f: &dyn Fn(usize, usize) -> (u32, u16, u16), what: &str| {
        for (r, c) in (0..64).map(|i| (i / 8, i % 8)) {
            assert_eq!(latched(a, r, c), f(r, c), "{what}: cell ({r},{c})");
        }
    };
    all(&a, &|r, _| (1, 0xa0 + r as u16, 0xb0 + r as u16), "start");
    // A change alone, made with the clock low and settled, then the edge.
    let alone = |a: &mut RcArray, change: &dyn Fn(&mut RcArray)| {
        a.clock.next = false.into();
        settle(a);
        change(a);
        settle(a);
        a.clock.next = true.into();
        settle(a);
    };
    alone(&mut a, &|a| {
        (0..8).for_each(|l| a.bc_fba[l].next = (0xc0 + l as u64).into())
    });
    all(
        &a,
        &|r, _| (1, 0xc0 + r as u16, 0xb0 + r as u16),
        "bus A alone",
    );
    alone(&mut a, &|a| {
        (0..8).for_each(|l| a.bc_fbb[l].next = (0xd0 + l as u64).into())
    });
    all(
        &a,
        &|r, _| (1, 0xc0 + r as u16, 0xd0 + r as u16),
        "bus B alone",
    );
    alone(&mut a, &|a| a.bc_per_line.next = false);
    all(&a, &|_, _| (1, 0xc0, 0xd0), "one datum for all cells");
    alone(&mut a, &|a| {
        (0..8).for_each(|l| a.bc_ctx[l].next = 2.into())
    });
    all(&a, &|_, _| (2, 0xc0, 0xd0), "context alone");
    alone(&mut a, &|a| a.bc_fbb_en.next = false);
    all(&a, &|_, _| (2, 0xc0, 0), "bus B disabled alone");
    alone(&mut a, &|a| a.bc_line_en[3].next = false);
    let row3 = |r: usize, _c: usize| if r == 3 { (0, 0, 0) } else { (2, 0xc0, 0) };
    all(&a, &row3, "row 3 untargeted");
    alone(&mut a, &|a| a.bc_dir.next = true);
    let col3 = |_r: usize, c: usize| if c == 3 { (0, 0, 0) } else { (2, 0xc0, 0) };
    all(&a, &col3, "column broadcast: column 3 untargeted");

    // The combinational read paths: rcrisc's cell select and wfb's line select.
    for i in 0..64 {
        a.cells[i].out_reg.q.next = (0x1_0000 + 0x100 * i as u64).into();
    }
    a.clock.next = false.into();
    settle(&mut a);
    for sel in [5u64, 42] {
        a.sel_cell.next = sel.into();
        settle(&mut a);
        assert_eq!(a.sel_out.val().to_u32(), 0x1_0000 + 0x100 * sel as u32);
    }
    for line in [2u64, 6] {
        a.line_sel.next = line.into();
        settle(&mut a);
        for p in 0..8 {
            let want = (0x100 * (8 * line as usize + p)) as u16;
            assert_eq!(
                a.line_out[p].val().to_u16(),
                want,
                "row {line} position {p}"
            );
        }
    }
    a.line_dir.next = true;
    settle(&mut a);
    for p in 0..8 {
        assert_eq!(a.line_out[p].val().to_u16(), (0x100 * (8 * p + 6)) as u16);
    }
}

/// `RtlConfig::validate` at each bound (the lockstep tests only build valid machines):
/// Z sides 1..=4096 (the ports' 12-bit x, y), FB depths powers of two in 8..=2048.
#[test]
fn rtl_configurations_are_checked_at_their_bounds() {
    use hdl::{ConfigError, RtlConfig};
    let max = model::sim::ModuleConfig::MAX_Z_SIDE as usize;
    let cfg = |zbuf_width, zbuf_height, fb_depth| RtlConfig {
        zbuf_width,
        zbuf_height,
        fb_depth,
        ..RtlConfig::default()
    };
    for ok in [cfg(1, 1, 8), cfg(max, max, 2048), cfg(64, 1, 16)] {
        assert_eq!(ok.validate(), Ok(()), "{ok:?}");
    }
    for (w, h) in [(0, 8), (8, 0), (max + 1, 8), (8, max + 1)] {
        assert_eq!(cfg(w, h, 64).validate(), Err(ConfigError::ZBuffer(w, h)));
    }
    for d in [4, 24, 1000, 4096] {
        assert_eq!(cfg(8, 8, d).validate(), Err(ConfigError::FbDepth(d)));
    }
}

/// ZSTOR with every base register `rb` (0..15, the six pixel registers wrapping past r15):
/// x, y, z and each colour byte (`r[15:8]`) from the right register, in lockstep. The
/// random programs' ZSTORs mostly use r10, so a wrong register or byte for a wrapped base
/// went unseen. Row 0's cells 0 and 1 send (mask 0x03), one request per port.
#[test]
fn zstor_reads_its_six_registers_from_every_base() {
    use model::isa::{Context, OperandB, RcOp, RowCol};
    use model::sim::testkit::{cbcast_all, cbcast_line, ldctx, ImageBuilder};
    use model::sim::Machine;
    use testbench::lockstep::{run_lockstep, Verdict};
    // Distinct values, each with a non-zero high byte (the colour bytes).
    let v = |k: usize| (0x100 * (1 + k % 7) + 16 * k + 3) as i16;
    let mut e = vec![];
    for k in 0..16u8 {
        for line in 0..8 {
            let set = Context::db(RcOp::Bypsb, k, OperandB::Imm(v(k as usize)));
            e.push((k, line, set));
            e.push((16 + k, line, Context::zstor(k, 0x03)));
        }
    }
    let mut b = ImageBuilder::new();
    b.li(1, 0x100);
    let words = b.contexts(0x100, &e);
    b.op(ldctx(1, 0, RowCol::Row, 0, words));
    b.op(model::isa::Instr::Dwait);
    for k in 0..16 {
        b.op(cbcast_all(RowCol::Row, k));
    }
    for k in 0..16 {
        b.op(cbcast_line(RowCol::Row, 0, 16 + k));
    }
    b.op(model::isa::Instr::Halt);
    let img = b.build();
    let cfg = testbench::randprog::config();

    // The model sends each base's pixel (so the lockstep below compares them).
    let r = |base: usize, k: usize| v((base + k) % 16) as u16 as u32;
    let pixel = |base| {
        let colour = (r(base, 3) >> 8) << 16 | (r(base, 4) >> 8) << 8 | r(base, 5) >> 8;
        (r(base, 0), r(base, 1), r(base, 2), colour)
    };
    let mut m = Machine::with_image(&cfg, &img).unwrap();
    let mut seen = vec![];
    while m.step().unwrap() {
        for q in m.module().last_zcycle().req.into_iter().flatten() {
            seen.push((q.x as u32, q.y as u32, q.z as u32, q.colour));
        }
    }
    for base in 0..16 {
        assert!(seen.contains(&pixel(base)), "base r{base}: {seen:x?}");
    }
    match run_lockstep(&img, &cfg, None, None).unwrap() {
        Verdict::Agree(r) => assert!(r.halted()),
        Verdict::Diverged(d) => panic!("{d}"),
    }
}
