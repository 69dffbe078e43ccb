//! RcArray: interconnect geometry (torus wrap, quadrants, express lanes), broadcast
//! targeting and FB distribution, ZSTOR arbitration, and the rcrisc / wfb / rcawk paths.

use hdl::rc_array::RcArray;
use model::isa::*;
use rust_hdl::prelude::*;

struct Bench {
    a: Box<RcArray>,
}

impl Bench {
    fn new() -> Self {
        let mut a = Box::new(RcArray::default());
        a.connect_all();
        assert!(simulate(&mut *a, 200));
        Bench { a }
    }

    /// Delivers `words[l]` to the enabled lines of direction `dir` this cycle.
    fn deliver(&mut self, dir: bool, lines: u8, words: [u32; 8]) {
        let a = &mut self.a;
        a.bc_dir.next = dir;
        for l in 0..8 {
            a.bc_line_en[l].next = (lines >> l) & 1 == 1;
            a.bc_ctx[l].next = (words[l] as u64).into();
        }
    }

    fn quiet(&mut self) {
        self.deliver(false, 0, [0; 8]);
        self.a.bc_fba_en.next = false;
        self.a.bc_fbb_en.next = false;
        self.a.bc_per_line.next = false;
        self.a.bc_per_pos.next = false;
    }

    fn settle_low(&mut self) {
        self.a.clock.next = false.into();
        assert!(simulate(&mut *self.a, 200));
    }

    fn tick(&mut self) {
        self.settle_low();
        self.a.clock.next = true.into();
        assert!(simulate(&mut *self.a, 200));
    }

    /// All cells run `ctx` once (row broadcast to all rows, then an idle cycle).
    fn run_all(&mut self, ctx: &Context) {
        self.deliver(false, 0xff, [ctx.encode(); 8]);
        self.tick();
        self.quiet();
        self.tick();
    }

    fn set_out(&mut self, f: impl Fn(usize) -> u32) {
        for i in 0..64 {
            self.a.cells[i].out_reg.q.next = (f(i) as u64).into();
        }
        self.settle_low();
    }

    fn reg(&self, i: usize, r: usize) -> u16 {
        self.a.cells[i].regs[r].q.val().to_u16()
    }
}

fn idx(r: usize, c: usize) -> usize {
    8 * (r % 8) + c % 8
}

#[test]
fn interconnect_geometry() {
    let mut b = Bench::new();
    b.quiet();
    b.set_out(|i| 0xabcd_0100 + i as u32);
    let sources: Vec<(SrcA, Box<dyn Fn(usize, usize) -> usize>)> = vec![
        (SrcA::North, Box::new(|r, c| idx(r + 7, c))),
        (SrcA::South, Box::new(|r, c| idx(r + 1, c))),
        (SrcA::East, Box::new(|r, c| idx(r, c + 1))),
        (SrcA::West, Box::new(|r, c| idx(r, c + 7))),
        (SrcA::QRow(0), Box::new(|r, c| idx(r, c / 4 * 4))),
        (SrcA::QRow(1), Box::new(|r, c| idx(r, c / 4 * 4 + 1))),
        (SrcA::QRow(2), Box::new(|r, c| idx(r, c / 4 * 4 + 2))),
        (SrcA::QRow(3), Box::new(|r, c| idx(r, c / 4 * 4 + 3))),
        (SrcA::QCol(0), Box::new(|r, c| idx(r / 4 * 4, c))),
        (SrcA::QCol(1), Box::new(|r, c| idx(r / 4 * 4 + 1, c))),
        (SrcA::QCol(2), Box::new(|r, c| idx(r / 4 * 4 + 2, c))),
        (SrcA::QCol(3), Box::new(|r, c| idx(r / 4 * 4 + 3, c))),
        (SrcA::XRow, Box::new(|r, c| idx(r, c ^ 4))),
        (SrcA::XCol, Box::new(|r, c| idx(r ^ 4, c))),
        (SrcA::Out, Box::new(idx)),
    ];
    for (k, (src, want)) in sources.iter().enumerate() {
        // r[k] <- src, register only (OUT stays the cell index).
        let ctx = Context {
            wo: false,
            ..Context::da(RcOp::Bypas, k as u8, *src)
        };
        b.run_all(&ctx);
        for i in 0..64 {
            let (r, c) = (i / 8, i % 8);
            assert_eq!(
                b.reg(i, k),
                0x0100 + want(r, c) as u16,
                "{src} at ({r},{c})"
            );
        }
    }
    // B-side neighbours too.
    for (k, (src, want)) in [
        (SrcB::North, idx(7, 0)),
        (SrcB::South, idx(1, 0)),
        (SrcB::East, idx(0, 1)),
        (SrcB::West, idx(0, 7)),
    ]
    .into_iter()
    .enumerate()
    {
        let ctx = Context {
            wo: false,
            ..Context::db(RcOp::Bypsb, k as u8, OperandB::Src(src, Shift::None))
        };
        b.run_all(&ctx);
        assert_eq!(b.reg(0, k), 0x0100 + want as u16, "{src} at (0,0)");
    }
}

#[test]
fn broadcast_targets_lines_and_zeroes_the_rest() {
    let mut b = Bench::new();
    b.quiet();
    let words: [u32; 8] = std::array::from_fn(|l| 0x0800_0000 | l as u32);
    // Column broadcast to column 3 only.
    b.deliver(true, 1 << 3, words);
    b.tick();
    for i in 0..64 {
        let c = &b.a.cells[i];
        let on = i % 8 == 3;
        assert_eq!(
            c.ctx.q.val().to_u32(),
            if on { words[3] } else { 0 },
            "cell {i}"
        );
        assert_eq!(c.dir.q.val(), on, "cell {i} dir");
    }
    // Row broadcast to all rows: cell (r, c) gets line r's word, direction 0.
    b.deliver(false, 0xff, words);
    b.tick();
    for i in 0..64 {
        assert_eq!(b.a.cells[i].ctx.q.val().to_u32(), words[i / 8]);
        assert!(!b.a.cells[i].dir.q.val());
    }
    // Nothing delivered: everything latches 0.
    b.quiet();
    b.tick();
    assert!((0..64).all(|i| b.a.cells[i].ctx.q.val().to_u32() == 0));
}

#[test]
fn fb_distribution() {
    let mut b = Bench::new();
    b.quiet();
    for k in 0..8 {
        b.a.bc_fba[k].next = (0xa0 + k as u64).into();
        b.a.bc_fbb[k].next = (0xb0 + k as u64).into();
    }
    // (dir, per_line, per_pos) -> entry index for cell (r, c).
    let cases: [(bool, bool, bool, fn(usize, usize) -> usize); 6] = [
        (false, false, false, |_, _| 0),
        (true, false, false, |_, _| 0),
        (false, true, false, |r, _| r),
        (true, true, false, |_, c| c),
        (false, false, true, |_, c| c),
        (true, false, true, |r, _| r),
    ];
    for (dir, per_line, per_pos, want) in cases {
        b.deliver(dir, 0xff, [1; 8]);
        b.a.bc_per_line.next = per_line;
        b.a.bc_per_pos.next = per_pos;
        b.a.bc_fba_en.next = true;
        b.a.bc_fbb_en.next = !dir; // bus B driven only for row broadcasts here
        b.tick();
        for i in 0..64 {
            let (r, c) = (i / 8, i % 8);
            let cell = &b.a.cells[i];
            assert_eq!(
                cell.fba.q.val().to_u16(),
                0xa0 + want(r, c) as u16,
                "{dir} {per_line} {per_pos} ({r},{c})"
            );
            let fbb = if dir { 0 } else { 0xb0 + want(r, c) as u16 };
            assert_eq!(cell.fbb.q.val().to_u16(), fbb);
        }
    }
    // An untargeted line latches 0 on both buses.
    b.a.bc_per_pos.next = false;
    b.deliver(false, 0b1111_1110, [1; 8]);
    b.tick();
    assert_eq!(b.a.cells[3].fba.q.val().to_u16(), 0);
    assert_eq!(b.a.cells[11].fba.q.val().to_u16(), 0xa0);
}

/// Load r0 = cell index, r1 = y, r2 = z, r3..r5 colour bytes into every cell.
fn load_pixels(b: &mut Bench) {
    for i in 0..64 {
        let regs = &mut b.a.cells[i].regs;
        regs[0].q.next = (i as u64).into();
        regs[1].q.next = (100 + i as u64).into();
        regs[2].q.next = (200 + i as u64).into();
        regs[3].q.next = (0x1100u64).into();
        regs[4].q.next = (0x2200u64).into();
        regs[5].q.next = ((i as u64) << 8).into();
    }
    b.settle_low();
}

/// The two arbitrated requests (x of port 0, x of port 1) in the execute cycle of a ZSTOR
/// delivered with `words` to `lines` in direction `dir`.
fn arbitrate(b: &mut Bench, dir: bool, lines: u8, words: [u32; 8]) -> (Option<u16>, Option<u16>) {
    b.deliver(dir, lines, words);
    b.tick();
    b.quiet();
    b.settle_low();
    let a = &b.a;
    let p0 = a.z0_valid.val().then(|| a.z0_x.val().to_u16());
    let p1 = a.z1_valid.val().then(|| a.z1_x.val().to_u16());
    if let Some(x) = p0 {
        let i = x as u64;
        assert_eq!(a.z0_y.val().to_u64(), 100 + i);
        assert_eq!(a.z0_z.val().to_u64(), 200 + i);
        assert_eq!(a.z0_colour.val().to_u64(), 0x11_22_00 | i);
    }
    b.tick();
    (p0, p1)
}

#[test]
fn zstor_arbitration_lowest_index_wins_per_parity() {
    let mut b = Bench::new();
    b.quiet();
    load_pixels(&mut b);
    let all = Context::zstor(0, 0xff).encode();
    // Every cell requests; port = column parity; cells 0 and 1 win.
    assert_eq!(arbitrate(&mut b, false, 0xff, [all; 8]), (Some(0), Some(1)));
    // Positions 5 and 6 on rows 2..7: cells (2,6) and (2,5).
    let pos56 = Context::zstor(0, 0b0110_0000).encode();
    let words = [0, 0, pos56, pos56, pos56, pos56, pos56, pos56];
    assert_eq!(arbitrate(&mut b, false, 0xff, words), (Some(22), Some(21)));
    // Column broadcast: position = row. Rows 2 and 3 on every column: (2,0) and (3,0).
    let rows23 = Context::zstor(0, 0b0000_1100).encode();
    assert_eq!(
        arbitrate(&mut b, true, 0xff, [rows23; 8]),
        (Some(16), Some(24))
    );
    // Only odd positions, one column: port 0 idle.
    let odd = Context::zstor(0, 0b1010_1010).encode();
    assert_eq!(
        arbitrate(&mut b, true, 1 << 5, [odd; 8]),
        (None, Some(8 + 5))
    );
}

#[test]
fn read_paths() {
    let mut b = Bench::new();
    b.quiet();
    b.set_out(|i| 0x5000_0000 + 0x10 * i as u32);
    for i in [0, 9, 63] {
        b.a.sel_cell.next = (i as u64).into();
        b.settle_low();
        assert_eq!(b.a.sel_out.val().to_u32(), 0x5000_0000 + 0x10 * i as u32);
    }
    for (dir, line) in [(false, 2usize), (true, 6)] {
        b.a.line_dir.next = dir;
        b.a.line_sel.next = (line as u64).into();
        b.settle_low();
        for p in 0..8 {
            let i = if dir { 8 * p + line } else { 8 * line + p };
            assert_eq!(
                b.a.line_out[p].val().to_u16(),
                0x10 * i as u16,
                "dir {dir} line {line} p {p}"
            );
        }
    }
    assert_eq!(b.a.awake_count.val().to_u32(), 64);
    for i in [3, 40, 41] {
        b.a.cells[i].asleep.q.next = true;
    }
    b.settle_low();
    assert_eq!(b.a.awake_count.val().to_u32(), 61);
}
