use rust_hdl::prelude::*;

#[derive(LogicBlock, Default)]
pub struct Acc {
    pub clock: Signal<In, Clock>,
    pub enable: Signal<In, Bit>,
    pub data: Signal<In, Bits<16>>,
    pub sum: Signal<Out, Bits<16>>,
    acc: DFF<Bits<16>>,
}
impl Logic for Acc {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, acc);
        if self.enable.val() {
            self.acc.d.next = self.acc.q.val() + self.data.val();
        }
        self.sum.next = self.acc.q.val();
    }
}

#[derive(LogicBlock)]
pub struct Cell {
    pub clock: Signal<In, Clock>,
    pub we: Signal<In, Bit>,
    pub waddr: Signal<In, Bits<2>>,
    pub wdata: Signal<In, Bits<16>>,
    pub raddr_a: Signal<In, Bits<2>>,
    pub raddr_b: Signal<In, Bits<2>>,
    pub a: Signal<Out, Bits<16>>,
    pub b: Signal<Out, Bits<16>>,
    pub prod: Signal<Out, Bits<32>>,
    pub sprod: Signal<Out, Signed<32>>,
    regs: [DFF<Bits<16>>; 4],
    wires: [Signal<Local, Bits<16>>; 4],
    k: Constant<Bits<16>>,
}
impl Default for Cell {
    fn default() -> Self {
        Self { clock: Default::default(), we: Default::default(), waddr: Default::default(), wdata: Default::default(),
        raddr_a: Default::default(), raddr_b: Default::default(), a: Default::default(), b: Default::default(),
        prod: Default::default(), sprod: Default::default(), regs: Default::default(), wires: Default::default(), k: Constant::new(7.into()) }
    }
}
impl Logic for Cell {
    #[hdl_gen]
    fn update(&mut self) {
        self.a.next = 0.into();
        self.b.next = self.k.val();
        for i in 0..4 {
            self.regs[i].clock.next = self.clock.val();
            self.regs[i].d.next = self.regs[i].q.val();
            self.wires[i].next = self.regs[i].q.val();
            if self.we.val() & (self.waddr.val().index() == i) {
                self.regs[i].d.next = self.wdata.val();
            }
            if self.raddr_a.val().index() == i {
                self.a.next = self.wires[i].val();
            }
            if self.raddr_b.val().index() == i {
                self.b.next = self.regs[i].q.val();
            }
        }
        self.prod.next = self.regs[0].q.val() * self.regs[1].q.val();
        self.sprod.next = signed_cast(self.regs[0].q.val()) * signed_cast(self.regs[1].q.val());
    }
}

#[derive(LogicBlock)]
pub struct Top {
    pub clock: Signal<In, Clock>,
    pub outs: [Signal<Out, Bits<16>>; 3],
    cells: [Cell; 3],
}
impl Default for Top {
    fn default() -> Self {
        Self { clock: Default::default(), outs: Default::default(), cells: std::array::from_fn(|_| Cell::default()) }
    }
}
impl Logic for Top {
    #[hdl_gen]
    fn update(&mut self) {
        for i in 0..3 {
            self.cells[i].clock.next = self.clock.val();
            self.cells[i].we.next = false;
            self.cells[i].waddr.next = 0.into();
            self.cells[i].wdata.next = 0.into();
            self.cells[i].raddr_a.next = 0.into();
            self.cells[i].raddr_b.next = 0.into();
            self.outs[i].next = self.cells[i].a.val();
        }
    }
}

#[test]
fn scratch() {
    let mut uut = Acc::default();
    uut.connect_all();
    println!("{}", generate_verilog(&uut));
    let mut t = Top::default();
    t.connect_all();
    let v = generate_verilog(&t);
    std::fs::write("/tmp/top.v", &v).unwrap();
    let mut buf = vec![];
    let mut vcd = write_vcd_header(&mut buf, &t);
    vcd = write_vcd_dump(vcd, &t);
    vcd.timestamp(10).unwrap();
    drop(vcd);
    std::fs::write("/tmp/top.vcd", &buf).unwrap();
}

#[derive(LogicBlock, Default)]
pub struct Chain {
    pub clock: Signal<In, Clock>,
    pub din: Signal<In, Bits<8>>,
    pub dout: Signal<Out, Bits<8>>,
    s: [DFF<Bits<8>>; 3],
}
impl Logic for Chain {
    #[hdl_gen]
    fn update(&mut self) {
        for i in 0..3 {
            self.s[i].clock.next = self.clock.val();
        }
        self.s[0].d.next = self.din.val();
        self.s[1].d.next = self.s[0].q.val();
        self.s[2].d.next = self.s[1].q.val();
        self.dout.next = self.s[2].q.val();
    }
}

#[test]
fn scratch_chain() {
    let mut uut = Chain::default();
    uut.connect_all();
    std::fs::write("/tmp/chain.v", generate_verilog(&uut)).unwrap();
    let mut outs = vec![];
    for c in 0..8u64 {
        uut.din.next = (c + 1).into();
        uut.clock.next = true.into();
        assert!(simulate(&mut uut, 100));
        uut.clock.next = false.into();
        assert!(simulate(&mut uut, 100));
        outs.push(uut.dout.val().to_u64());
    }
    println!("RUST {:?}", outs);
}

fn step<B: Block>(uut: &mut B, clk: impl Fn(&mut B, bool)) {
    clk(uut, true);
    assert!(simulate(uut, 100));
    clk(uut, false);
    assert!(simulate(uut, 100));
}

#[test]
fn scratch_speed() {
    let mut uut = Acc::default();
    uut.connect_all();
    uut.enable.next = true;
    uut.data.next = 3.into();
    let n = 200_000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        step(&mut uut, |u, c| u.clock.next = c.into());
    }
    let dt = t.elapsed().as_secs_f64();
    println!("SPEED acc {:.0} cycles/s sum={:?}", n as f64 / dt, uut.sum.val());

    let mut uut = Cell::default();
    uut.connect_all();
    uut.we.next = true;
    uut.wdata.next = 3.into();
    let n = 50_000;
    let t = std::time::Instant::now();
    for c in 0..n {
        uut.waddr.next = ((c % 4) as u64).into();
        uut.wdata.next = ((c % 1000) as u64).into();
        step(&mut uut, |u, c| u.clock.next = c.into());
    }
    let dt = t.elapsed().as_secs_f64();
    println!("SPEED cell4 {:.0} cycles/s", n as f64 / dt);
    let mut uut = Top::default();
    uut.connect_all();
    let n = 20_000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        step(&mut uut, |u, c| u.clock.next = c.into());
    }
    let dt = t.elapsed().as_secs_f64();
    println!("SPEED top3 {:.0} cycles/s", n as f64 / dt);
}
