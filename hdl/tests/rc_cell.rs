//! RcCell against directed and random vectors: every op, every A/B source, constants,
//! shifts, wr / wo / nout, flags and predication, MAC and DIVST, sleep / wake, ZSTOR.
//! The reference below is written from docs/isa.md.

use hdl::rc_cell::RcCell;
use model::isa::context::Shape;
use model::isa::*;
use model::sim::state::CellState;
use rust_hdl::prelude::*;

/// A single cell, stepped directly. Neighbour inputs: N, S, E, W, QR0..3, QC0..3, XR, XC.
struct Bench {
    c: Box<RcCell>,
    row: usize,
    col: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Default)]
struct Req {
    port: bool,
    x: u16,
    y: u16,
    z: u16,
    colour: u32,
}

impl Bench {
    fn new(row: usize, col: usize) -> Self {
        let mut c = Box::new(RcCell::new(row, col));
        c.connect_all();
        assert!(simulate(&mut *c, 100));
        Bench { c, row, col }
    }

    fn drive(&mut self, ctx: u32, fba: u16, fbb: u16, dir: bool, nb: &[u16; 14]) {
        let c = &mut self.c;
        c.ctx_in.next = (ctx as u64).into();
        c.fba_in.next = (fba as u64).into();
        c.fbb_in.next = (fbb as u64).into();
        c.dir_in.next = dir;
        let ports = [
            &mut c.north,
            &mut c.south,
            &mut c.east,
            &mut c.west,
            &mut c.qr0,
            &mut c.qr1,
            &mut c.qr2,
            &mut c.qr3,
            &mut c.qc0,
            &mut c.qc1,
            &mut c.qc2,
            &mut c.qc3,
            &mut c.xr,
            &mut c.xc,
        ];
        for (p, v) in ports.into_iter().zip(nb) {
            p.next = (*v as u64).into();
        }
    }

    /// One clock cycle with the given inputs; returns the ZSTOR request formed in it.
    fn tick(&mut self, ctx: u32, fba: u16, fbb: u16, dir: bool, nb: &[u16; 14]) -> Option<Req> {
        self.drive(ctx, fba, fbb, dir, nb);
        self.c.clock.next = false.into();
        assert!(simulate(&mut *self.c, 100));
        let c = &self.c;
        let req = c.zreq.val().then(|| Req {
            port: c.zport.val(),
            x: c.zx.val().to_u16(),
            y: c.zy.val().to_u16(),
            z: c.zz.val().to_u16(),
            colour: (c.zck.val().to_u64() & 0xff_ffff) as u32,
        });
        self.c.clock.next = true.into();
        assert!(simulate(&mut *self.c, 100));
        req
    }

    /// Latch `ctx` (with its buses and direction), then execute it.
    fn exec(&mut self, ctx: u32, fba: u16, fbb: u16, dir: bool, nb: &[u16; 14]) -> Option<Req> {
        self.tick(ctx, fba, fbb, dir, nb);
        self.tick(0, 0, 0, false, nb)
    }

    /// Back-door load of the architectural state (ctx, fba, fbb, dir excluded).
    fn load(&mut self, s: &CellState) {
        let c = &mut self.c;
        for (d, v) in c.regs.iter_mut().zip(s.regs) {
            d.q.next = (v as u64).into();
        }
        c.out_reg.q.next = (s.out as u64).into();
        c.flag_z.q.next = s.z;
        c.flag_n.q.next = s.n;
        c.asleep.q.next = !s.awake;
        c.tag.q.next = (s.tag as u64).into();
        c.clock.next = false.into();
        assert!(simulate(&mut **c, 100));
    }

    fn state(&self) -> CellState {
        self.c.cell_state()
    }
}

// ------------------------------------------------------------------ reference (isa.md) ----

fn sext16(x: u16) -> u32 {
    x as i16 as i32 as u32
}

fn holds(c: Cond, z: bool, n: bool) -> bool {
    match c {
        Cond::Al => true,
        Cond::Eq => z,
        Cond::Ne => !z,
        Cond::Lt => n,
        Cond::Ge => !n,
        Cond::Gt => !z && !n,
        Cond::Le => z || n,
        Cond::Nv => false,
    }
}

/// Executes `ctx` on `st` (with buses `fba`, `fbb`, direction `dir`, neighbours `nb`) for
/// the cell at (`row`, `col`): the next state (ctx/fba/fbb/dir zero) and the ZSTOR request.
#[allow(clippy::too_many_arguments)]
fn reference(
    ctx: &Context,
    st: &CellState,
    fba: u16,
    fbb: u16,
    dir: bool,
    nb: &[u16; 14],
    row: usize,
    col: usize,
) -> (CellState, Option<Req>) {
    let mut s = *st;
    s.ctx = 0;
    s.fba = 0;
    s.fbb = 0;
    s.dir = false;
    let a = match ctx.a {
        SrcA::Reg(r) => st.regs[r as usize],
        SrcA::North => nb[0],
        SrcA::South => nb[1],
        SrcA::East => nb[2],
        SrcA::West => nb[3],
        SrcA::QRow(k) => nb[4 + k as usize],
        SrcA::QCol(k) => nb[8 + k as usize],
        SrcA::XRow => nb[12],
        SrcA::XCol => nb[13],
        SrcA::FbA => fba,
        SrcA::Out => st.out as u16,
    };
    let (b, shift) = match ctx.b {
        OperandB::Imm(k) => (k as u16, Shift::None),
        OperandB::Src(src, sh) => (
            match src {
                SrcB::Reg(r) => st.regs[r as usize],
                SrcB::North => nb[0],
                SrcB::South => nb[1],
                SrcB::East => nb[2],
                SrcB::West => nb[3],
                SrcB::FbA => fba,
                SrcB::FbB => fbb,
                SrcB::Out => st.out as u16,
            },
            sh,
        ),
    };
    let (sa, sb) = (sext16(a), sext16(b));
    let b12 = (((b as u32) << 20) as i32 >> 20) as u32;
    let prod = (sa as i32).wrapping_mul(b12 as i32) as u32;
    let n4 = (b & 15) as u32;
    let r: u32 = match ctx.op {
        RcOp::Bypas => sa,
        RcOp::Bypsb => sb,
        RcOp::Incmt => sa.wrapping_add(1),
        RcOp::Decmt => sa.wrapping_sub(1),
        RcOp::Addab => sa.wrapping_add(sb),
        RcOp::Subab | RcOp::Cmpab => sa.wrapping_sub(sb),
        RcOp::Subba => sb.wrapping_sub(sa),
        RcOp::Andab => sa & sb,
        RcOp::Orrab => sa | sb,
        RcOp::Xorab => sa ^ sb,
        RcOp::Notaa => !sa,
        RcOp::Shlab => sa << n4,
        RcOp::Shrab => (a as u32) >> n4,
        RcOp::Sraab => ((sa as i32) >> n4) as u32,
        RcOp::Mulab => prod,
        RcOp::Macab => st.out.wrapping_add(prod),
        RcOp::Absaa => (sa as i32).unsigned_abs(),
        RcOp::Absdf => ((sa as i32) - (sb as i32)).unsigned_abs(),
        RcOp::Minab => (sa as i32).min(sb as i32) as u32,
        RcOp::Maxab => (sa as i32).max(sb as i32) as u32,
        RcOp::Negaa => 0u32.wrapping_sub(sa),
        RcOp::Divst => {
            let t = (st.out as u64) << 1;
            let hi = t >> 16;
            if hi >= b as u64 {
                ((((hi - b as u64) << 16) | (t & 0xffff)) | 1) as u32
            } else {
                t as u32
            }
        }
        _ => 0,
    };
    let sres = match shift {
        Shift::None => r,
        Shift::Left(n) => r << n,
        Shift::Right(n) => ((r as i32) >> n) as u32,
    };
    let run = st.awake && holds(ctx.cond, st.z, st.n);
    let mut req = None;
    match ctx.op {
        RcOp::Keepp => {}
        RcOp::Pbran => {
            if run {
                s.awake = false;
                s.tag = ctx.imm().unwrap_or(0) as u8;
            }
        }
        RcOp::Ptarg => {
            if !st.awake && st.tag == ctx.imm().unwrap_or(0) as u8 {
                s.awake = true;
            }
        }
        RcOp::Zstor => {
            let p = if dir { row } else { col };
            let mask = ctx.imm().unwrap_or(0) as u16;
            if run && (mask >> p) & 1 == 1 {
                let rr = |k: u8| st.regs[((ctx.rd + k) % 16) as usize];
                req = Some(Req {
                    port: p % 2 == 1,
                    x: rr(0),
                    y: rr(1),
                    z: rr(2),
                    colour: ((rr(3) as u32 >> 8) << 16)
                        | ((rr(4) as u32 >> 8) << 8)
                        | (rr(5) as u32 >> 8),
                });
            }
        }
        RcOp::Cmpab => {
            if run {
                s.z = r == 0;
                s.n = r >> 31 == 1;
            }
        }
        _ => {
            if run {
                if ctx.wr {
                    s.regs[ctx.rd as usize] = sres as u16;
                }
                if ctx.wo {
                    s.out = sres;
                    s.z = sres == 0;
                    s.n = sres >> 31 == 1;
                }
            }
        }
    }
    (s, req)
}

// ------------------------------------------------------------------ random vectors -------

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn below(&mut self, n: u32) -> u32 {
        self.next() % n
    }
    /// Operand values biased towards the edges (0, +-1, 0x7fff, 0x8000, ...).
    fn value16(&mut self) -> u16 {
        const EDGES: [u16; 8] = [0, 1, 0xffff, 0x7fff, 0x8000, 0x8001, 0x00ff, 0x0800];
        if self.below(4) == 0 {
            EDGES[self.below(8) as usize]
        } else {
            self.next() as u16
        }
    }
    fn state(&mut self) -> CellState {
        let mut s = CellState::reset();
        for r in s.regs.iter_mut() {
            *r = self.value16();
        }
        s.out = if self.below(3) == 0 {
            sext16(self.value16())
        } else {
            self.next() ^ (self.next() << 16)
        };
        s.z = self.below(2) == 1;
        s.n = self.below(2) == 1;
        s.awake = self.below(8) != 0;
        s.tag = self.below(16) as u8;
        s
    }
    fn src_a(&mut self) -> SrcA {
        loop {
            if let Some(s) = SrcA::from_code(self.below(32)) {
                return s;
            }
        }
    }
    fn src_b(&mut self) -> SrcB {
        loop {
            if let Some(s) = SrcB::from_code(self.below(32)) {
                return s;
            }
        }
    }
    /// A random canonical context of `op`.
    fn context(&mut self, op: RcOp) -> Context {
        let shape = op.shape();
        loop {
            let mut c = Context {
                op,
                ..Context::KEEPP
            };
            if shape.uses_a() {
                c.a = self.src_a();
            }
            if shape.uses_b() {
                c.b = if self.below(3) == 0 {
                    OperandB::Imm(self.below(4096) as i16 - 2048)
                } else {
                    OperandB::Src(self.src_b(), self.shift())
                };
            } else if shape == Shape::DA && self.below(2) == 0 {
                c.b = OperandB::Src(SrcB::Reg(0), self.shift());
            }
            match shape {
                Shape::DA | Shape::DB | Shape::DAB => {
                    match self.below(3) {
                        0 => {
                            c.wr = true;
                            c.wo = true
                        }
                        1 => c.wo = true,
                        _ => c.wr = true,
                    }
                    if c.wr {
                        c.rd = self.below(16) as u8;
                    }
                }
                Shape::Branch | Shape::Target => c.b = OperandB::Imm(self.below(16) as i16),
                Shape::Zport => {
                    c.rd = self.below(16) as u8;
                    c.b = OperandB::Imm(self.below(256) as i16);
                }
                _ => {}
            }
            if shape.predicable() || shape == Shape::Branch {
                c.cond = Cond::ALL[self.below(8) as usize];
            }
            if shape == Shape::AB {
                if let OperandB::Src(s, _) = c.b {
                    c.b = OperandB::Src(s, Shift::None);
                }
            }
            if c.validate().is_ok() {
                return c;
            }
        }
    }
    fn shift(&mut self) -> Shift {
        match self.below(4) {
            0 => Shift::Left(1 + self.below(15) as u8),
            1 => Shift::Right(1 + self.below(15) as u8),
            _ => Shift::None,
        }
    }
}

fn check(bench: &mut Bench, rng: &mut Lcg, ctx: &Context, st: &CellState) {
    let nb: [u16; 14] = std::array::from_fn(|_| rng.value16());
    let (fba, fbb, dir) = (rng.value16(), rng.value16(), rng.below(2) == 1);
    bench.load(st);
    let got_req = bench.exec(ctx.encode(), fba, fbb, dir, &nb);
    let got = bench.state();
    let (want, want_req) = reference(ctx, st, fba, fbb, dir, &nb, bench.row, bench.col);
    assert_eq!(
        got,
        want,
        "{ctx} (word {:#010x}) on {st:?}, nb {nb:?}, fba {fba:#x} fbb {fbb:#x}",
        ctx.encode()
    );
    assert_eq!(got_req, want_req, "{ctx} ZSTOR request");
}

#[test]
fn every_op_against_the_reference() {
    let mut bench = Bench::new(5, 2);
    let mut rng = Lcg(0x5eed);
    for &op in RcOp::ALL {
        for _ in 0..120 {
            let ctx = rng.context(op);
            let st = rng.state();
            check(&mut bench, &mut rng, &ctx, &st);
        }
    }
}

#[test]
fn every_source_and_shift_amount() {
    let mut bench = Bench::new(0, 7);
    let mut rng = Lcg(7);
    for code in 0..32 {
        let Some(a) = SrcA::from_code(code) else {
            continue;
        };
        let ctx = Context::da(RcOp::Bypas, 3, a);
        let st = rng.state();
        let st = CellState { awake: true, ..st };
        check(&mut bench, &mut rng, &ctx, &st);
    }
    for code in 0..32 {
        let Some(b) = SrcB::from_code(code) else {
            continue;
        };
        for n in 0..16u8 {
            for sh in [Shift::Left(n), Shift::Right(n)] {
                let sh = if n == 0 { Shift::None } else { sh };
                let ctx = Context::db(RcOp::Bypsb, 9, OperandB::Src(b, sh));
                let st = CellState {
                    awake: true,
                    ..rng.state()
                };
                check(&mut bench, &mut rng, &ctx, &st);
            }
        }
    }
    for k in [-2048i16, -1, 0, 1, 2047, 0x555] {
        let ctx = Context::db(RcOp::Bypsb, 1, OperandB::Imm(k));
        let st = CellState {
            awake: true,
            ..rng.state()
        };
        check(&mut bench, &mut rng, &ctx, &st);
    }
}

#[test]
fn predicates_on_every_flag_combination() {
    let mut bench = Bench::new(1, 1);
    let mut rng = Lcg(3);
    for cond in Cond::ALL {
        for (z, n) in [(false, false), (true, false), (false, true), (true, true)] {
            let ctx = Context::db(RcOp::Bypsb, 4, OperandB::Imm(77)).when(cond);
            let st = CellState {
                z,
                n,
                awake: true,
                ..rng.state()
            };
            check(&mut bench, &mut rng, &ctx, &st);
            let (after, _) = reference(&ctx, &st, 0, 0, false, &[0; 14], 1, 1);
            assert_eq!(after.regs[4] == 77, holds(cond, z, n) || st.regs[4] == 77);
        }
    }
}

#[test]
fn wr_wo_nout_and_flags() {
    let mut bench = Bench::new(2, 3);
    let nb = [0u16; 14];
    let mut st = CellState::reset();
    st.regs[1] = 0x8000;
    st.out = 0x1234_5678;
    // wr only (nout): r2 <- -32768 + 0x8000 = 0 low half; OUT and flags untouched.
    let c = Context {
        wo: false,
        ..Context::dab(
            RcOp::Addab,
            2,
            SrcA::Reg(1),
            OperandB::Src(SrcB::Reg(1), Shift::None),
        )
    };
    bench.load(&st);
    bench.exec(c.encode(), 0, 0, false, &nb);
    let s = bench.state();
    assert_eq!((s.regs[2], s.out, s.z, s.n), (0, 0x1234_5678, false, false));
    // wo only: OUT = 0xffff0000 (sext), N set, register file untouched.
    let c = Context {
        wr: false,
        rd: 0,
        ..Context::dab(
            RcOp::Addab,
            0,
            SrcA::Reg(1),
            OperandB::Src(SrcB::Reg(1), Shift::None),
        )
    };
    bench.exec(c.encode(), 0, 0, false, &nb);
    let s = bench.state();
    assert_eq!((s.regs[0], s.out, s.z, s.n), (0, 0xffff_0000, false, true));
    // Z from a zero result.
    let c = Context::dab(
        RcOp::Subab,
        5,
        SrcA::Reg(1),
        OperandB::Src(SrcB::Reg(1), Shift::None),
    );
    bench.exec(c.encode(), 0, 0, false, &nb);
    let s = bench.state();
    assert_eq!((s.regs[5], s.out, s.z, s.n), (0, 0, true, false));
    // CMPAB sets the flags only.
    let c = Context::cmp(SrcA::Reg(0), OperandB::Imm(1));
    bench.exec(c.encode(), 0, 0, false, &nb);
    let s = bench.state();
    assert_eq!((s.out, s.z, s.n), (0, false, true));
}

#[test]
fn mac_accumulates_and_divst_divides() {
    let mut bench = Bench::new(0, 0);
    let nb = [0u16; 14];
    let mut st = CellState::reset();
    st.regs[1] = (-300i16) as u16;
    st.regs[2] = 7;
    bench.load(&st);
    // OUT = 0; 5 x MAC out r1 r2 -> -10500.
    let mac = Context {
        wr: false,
        rd: 0,
        ..Context::dab(
            RcOp::Macab,
            0,
            SrcA::Reg(1),
            OperandB::Src(SrcB::Reg(2), Shift::None),
        )
    };
    for _ in 0..5 {
        bench.exec(mac.encode(), 0, 0, false, &nb);
    }
    assert_eq!(bench.state().out as i32, -10500);
    // 16-bit unsigned division by 16 DIVST steps after OUT <- zext(dividend).
    for (dividend, divisor) in [
        (50000u16, 7u16),
        (65535, 1),
        (1234, 0),
        (7, 9),
        (65535, 65535),
    ] {
        let mut st = CellState::reset();
        st.regs[1] = dividend;
        st.regs[2] = divisor;
        bench.load(&st);
        let load = Context {
            wr: false,
            rd: 0,
            ..Context::dab(RcOp::Shrab, 0, SrcA::Reg(1), OperandB::Imm(0))
        };
        bench.exec(load.encode(), 0, 0, false, &nb);
        assert_eq!(bench.state().out, dividend as u32);
        let div = Context {
            wr: false,
            rd: 0,
            ..Context::db(RcOp::Divst, 0, OperandB::Src(SrcB::Reg(2), Shift::None))
        };
        for _ in 0..16 {
            bench.exec(div.encode(), 0, 0, false, &nb);
        }
        let out = bench.state().out;
        let (q, r) = if divisor == 0 {
            (0xffff, dividend)
        } else {
            (dividend / divisor, dividend % divisor)
        };
        assert_eq!(
            (out & 0xffff, out >> 16),
            (q as u32, r as u32),
            "{dividend} / {divisor}"
        );
    }
}

#[test]
fn sleep_and_wake() {
    let mut bench = Bench::new(0, 0);
    let nb = [0u16; 14];
    let mut st = CellState::reset();
    st.z = true;
    bench.load(&st);
    // PBRANNE does not sleep (Z set); PBRANEQ L3 does.
    bench.exec(Context::pbran(Cond::Ne, 3).encode(), 0, 0, false, &nb);
    assert!(bench.state().awake);
    bench.exec(Context::pbran(Cond::Eq, 3).encode(), 0, 0, false, &nb);
    let s = bench.state();
    assert!(!s.awake);
    assert_eq!(s.tag, 3);
    // Asleep: ordinary ops, PBRAN and PTARG of another label are ignored.
    bench.exec(
        Context::db(RcOp::Bypsb, 1, OperandB::Imm(9)).encode(),
        0,
        0,
        false,
        &nb,
    );
    bench.exec(Context::pbran(Cond::Al, 5).encode(), 0, 0, false, &nb);
    bench.exec(Context::ptarg(4).encode(), 0, 0, false, &nb);
    let s = bench.state();
    assert_eq!((s.awake, s.tag, s.regs[1]), (false, 3, 0));
    assert_eq!(
        bench.exec(Context::zstor(0, 0xff).encode(), 0, 0, false, &nb),
        None
    );
    // PTARG L3 wakes; PTARG on an awake cell does nothing.
    bench.exec(Context::ptarg(3).encode(), 0, 0, false, &nb);
    assert!(bench.state().awake);
    bench.exec(Context::ptarg(3).encode(), 0, 0, false, &nb);
    assert!(bench.state().awake);
}

#[test]
fn zstor_forms_requests() {
    // Cell (3, 6): row broadcast position 6 (port 0), column broadcast position 3 (port 1).
    let mut bench = Bench::new(3, 6);
    let nb = [0u16; 14];
    let mut st = CellState::reset();
    for (i, r) in st.regs.iter_mut().enumerate() {
        *r = 0x1100 * i as u16 + i as u16;
    }
    bench.load(&st);
    let req = bench.exec(Context::zstor(14, 1 << 6).encode(), 0, 0, false, &nb);
    // Base r14: x r14, y r15, z r0, colour r1..r3 high bytes (indices mod 16).
    let want = Req {
        port: false,
        x: st.regs[14],
        y: st.regs[15],
        z: st.regs[0],
        colour: 0x11_22_33,
    };
    assert_eq!(req, Some(want));
    assert_eq!(
        bench.exec(Context::zstor(14, !(1u8 << 6)).encode(), 0, 0, false, &nb),
        None
    );
    let req = bench.exec(Context::zstor(0, 1 << 3).encode(), 0, 0, true, &nb);
    assert_eq!(req.map(|r| (r.port, r.x)), Some((true, st.regs[0])));
    // Predicated off.
    let off = Context::zstor(0, 0xff).when(Cond::Eq);
    assert_eq!(bench.exec(off.encode(), 0, 0, false, &nb), None);
}

#[test]
fn context_and_buses_latch_every_cycle() {
    let mut bench = Bench::new(0, 0);
    let nb = [0u16; 14];
    let w = Context::da(RcOp::Bypas, 1, SrcA::FbA).encode();
    bench.tick(w, 0xaaaa, 0xbbbb, true, &nb);
    let s = bench.state();
    assert_eq!((s.ctx, s.fba, s.fbb, s.dir), (w, 0xaaaa, 0xbbbb, true));
    bench.tick(0, 0, 0, false, &nb);
    let s = bench.state();
    assert_eq!(
        (s.ctx, s.fba, s.fbb, s.dir, s.regs[1]),
        (0, 0, 0, false, 0xaaaa)
    );
}
