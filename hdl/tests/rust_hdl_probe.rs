//! Experiments behind `hdl/NOTES-rust-hdl.md`: every claim in the notes that is about
//! rust-hdl 0.46 behaviour is checked by one of these tests. They are fast (< 1 s each in
//! the test profile) and need no external tools (the EDA tools are exercised in
//! `eda_pipeline.rs`).
use rust_hdl::core::check_error::CheckError;
use rust_hdl::prelude::*;
use std::collections::BTreeMap;
use std::time::Instant;

/// One full clock period on `clock`: settle the inputs set by the caller, rising edge,
/// settle, falling edge, settle. The first settle is required (see
/// `inputs_must_settle_before_the_edge`).
fn cycle<B: Block>(uut: &mut B, clock: fn(&mut B) -> &mut Signal<In, Clock>) {
    assert!(simulate(uut, 100), "inputs did not settle");
    clock(uut).next = true.into();
    assert!(simulate(uut, 100), "did not settle after rising edge");
    clock(uut).next = false.into();
    assert!(simulate(uut, 100), "did not settle after falling edge");
}

fn count(haystack: &str, needle: &str) -> usize {
    haystack.matches(needle).count()
}

// ---------------------------------------------------------------------------------------
// Blocks used by the experiments
// ---------------------------------------------------------------------------------------

/// 16-bit accumulator with enable: the canonical LogicBlock + DFF pattern.
#[derive(LogicBlock, Default)]
pub struct Acc16 {
    pub clock: Signal<In, Clock>,
    pub enable: Signal<In, Bit>,
    pub data: Signal<In, Bits<16>>,
    pub sum: Signal<Out, Bits<16>>,
    acc: DFF<Bits<16>>,
}

impl Logic for Acc16 {
    #[hdl_gen]
    fn update(&mut self) {
        // clock every DFF from our clock and make d default to q (hold)
        dff_setup!(self, clock, acc);
        if self.enable.val() {
            self.acc.d.next = self.acc.q.val() + self.data.val();
        }
        self.sum.next = self.acc.q.val();
    }
}

/// Register file of 16 x 16-bit DFFs, one write port, two asynchronous read ports,
/// plus a 16x12 signed multiply of the two read values into a registered 32-bit result.
/// This is the shape of an RC cell, written the "pure hdl_gen" way.
#[derive(LogicBlock)]
pub struct RegFileCell {
    pub clock: Signal<In, Clock>,
    pub we: Signal<In, Bit>,
    pub waddr: Signal<In, Bits<4>>,
    pub wdata: Signal<In, Bits<16>>,
    pub raddr_a: Signal<In, Bits<4>>,
    pub raddr_b: Signal<In, Bits<4>>,
    pub a: Signal<Out, Bits<16>>,
    pub b: Signal<Out, Bits<16>>,
    pub out: Signal<Out, Bits<32>>,
    pub bias: Constant<Bits<16>>,
    regs: [DFF<Bits<16>>; 16],
    a_s: Signal<Local, Signed<16>>,
    b12_s: Signal<Local, Signed<16>>,
    prod: Signal<Local, Signed<32>>,
    out_reg: DFF<Bits<32>>,
}

impl Default for RegFileCell {
    // Constant<T> has no Default, so a block holding one needs a hand-written Default.
    fn default() -> Self {
        Self {
            clock: Default::default(),
            we: Default::default(),
            waddr: Default::default(),
            wdata: Default::default(),
            raddr_a: Default::default(),
            raddr_b: Default::default(),
            a: Default::default(),
            b: Default::default(),
            out: Default::default(),
            bias: Constant::new(0.into()),
            regs: Default::default(),
            a_s: Default::default(),
            b12_s: Default::default(),
            prod: Default::default(),
            out_reg: Default::default(),
        }
    }
}

impl Logic for RegFileCell {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, out_reg);
        // defaults first, so the combinational always-block infers no latch
        self.a.next = self.bias.val();
        self.b.next = self.bias.val();
        for i in 0..16 {
            self.regs[i].clock.next = self.clock.val();
            self.regs[i].d.next = self.regs[i].q.val();
            if self.we.val() & (self.waddr.val().index() == i) {
                self.regs[i].d.next = self.wdata.val();
            }
            if self.raddr_a.val().index() == i {
                self.a.next = self.regs[i].q.val();
            }
            if self.raddr_b.val().index() == i {
                self.b.next = self.regs[i].q.val();
            }
        }
        // 16 x 12 signed multiply: sign-extend the low 12 bits of b to 16, multiply as
        // Signed<16> x Signed<16> -> Signed<32> into a *signed 32-bit signal*, then cast.
        self.a_s.next = signed_cast(self.a.val());
        self.b12_s.next = signed_bit_cast::<16, 12>(signed_cast(self.b.val().get_bits::<12>(0)));
        self.prod.next = self.a_s.val() * self.b12_s.val();
        self.out_reg.d.next = unsigned_cast(self.prod.val());
        self.out.next = self.out_reg.q.val();
    }
}

/// Fast signed 16 x 12 -> 32 multiply with only `Bits` (no `Signed`, no BigInt in
/// simulation): unsigned 16x16 product, then subtract the two's-complement corrections.
#[derive(LogicBlock, Default)]
pub struct MulS16x12 {
    pub a: Signal<In, Bits<16>>,
    pub b: Signal<In, Bits<12>>,
    pub p: Signal<Out, Bits<32>>,
    b16: Signal<Local, Bits<16>>,
    prod: Signal<Local, Bits<32>>,
}

impl Logic for MulS16x12 {
    #[hdl_gen]
    fn update(&mut self) {
        self.b16.next = bit_cast::<16, 12>(self.b.val());
        if self.b.val().get_bit(11) {
            self.b16.next = bit_cast::<16, 12>(self.b.val()) | 0xf000;
        }
        self.prod.next = self.a.val() * self.b16.val();
        if self.a.val().get_bit(15) {
            self.prod.next = self.prod.val() - (bit_cast::<32, 16>(self.b16.val()) << 16);
        }
        if self.b16.val().get_bit(15) {
            self.prod.next = self.prod.val() - (bit_cast::<32, 16>(self.a.val()) << 16);
        }
        self.p.next = self.prod.val();
    }
}

/// The same with `Signed` types: exports cleanly (`p = a_s * b_s` on signed regs) but
/// simulates through BigInt.
#[derive(LogicBlock, Default)]
pub struct MulS16x12Signed {
    pub a: Signal<In, Bits<16>>,
    pub b: Signal<In, Bits<12>>,
    pub p: Signal<Out, Bits<32>>,
    a_s: Signal<Local, Signed<16>>,
    b_s: Signal<Local, Signed<16>>,
    prod: Signal<Local, Signed<32>>,
}

impl Logic for MulS16x12Signed {
    #[hdl_gen]
    fn update(&mut self) {
        self.a_s.next = signed_cast(self.a.val());
        self.b_s.next = signed_bit_cast::<16, 12>(signed_cast(self.b.val()));
        self.prod.next = self.a_s.val() * self.b_s.val();
        self.p.next = unsigned_cast(self.prod.val());
    }
}

/// An array of cells: checks naming of `[Block; N]` and `[Signal; N]`.
#[derive(LogicBlock)]
pub struct CellArray<const N: usize> {
    pub clock: Signal<In, Clock>,
    pub we: Signal<In, Bit>,
    pub wdata: Signal<In, Bits<16>>,
    pub outs: [Signal<Out, Bits<32>>; N],
    cells: [RegFileCell; N],
}

impl<const N: usize> Default for CellArray<N> {
    fn default() -> Self {
        Self {
            clock: Default::default(),
            we: Default::default(),
            wdata: Default::default(),
            // `[T; N]: Default` only exists for N <= 32, and `[x.clone(); N]` would
            // duplicate signal ids (VCD would break): build arrays with from_fn.
            outs: std::array::from_fn(|_| Default::default()),
            cells: std::array::from_fn(|_| RegFileCell::default()),
        }
    }
}

impl<const N: usize> Logic for CellArray<N> {
    #[hdl_gen]
    fn update(&mut self) {
        for i in 0..N {
            self.cells[i].clock.next = self.clock.val();
            self.cells[i].we.next = self.we.val();
            self.cells[i].wdata.next = self.wdata.val();
            self.cells[i].waddr.next = self.wdata.val().get_bits::<4>(0);
            self.cells[i].raddr_a.next = self.wdata.val().get_bits::<4>(4);
            self.cells[i].raddr_b.next = self.wdata.val().get_bits::<4>(8);
            self.outs[i].next = self.cells[i].out.val();
        }
    }
}

/// A hand-written leaf block: Rust `update` for simulation, `Verilog::Custom` for export.
/// 16 x 16-bit register file with one write port and two async read ports (a memory array
/// in Verilog). Much faster to simulate than 16 `DFF`s.
#[derive(LogicBlock, Default)]
pub struct RegFile16x16 {
    pub clock: Signal<In, Clock>,
    pub we: Signal<In, Bit>,
    pub waddr: Signal<In, Bits<4>>,
    pub wdata: Signal<In, Bits<16>>,
    pub raddr_a: Signal<In, Bits<4>>,
    pub raddr_b: Signal<In, Bits<4>>,
    pub a: Signal<Out, Bits<16>>,
    pub b: Signal<Out, Bits<16>>,
    _mem: [u16; 16], // leading underscore: not visited by the probes (no VCD, no Verilog)
}

impl Logic for RegFile16x16 {
    fn update(&mut self) {
        if self.clock.pos_edge() && self.we.val() {
            self._mem[self.waddr.val().index()] = self.wdata.val().to_u16();
        }
        self.a.next = (self._mem[self.raddr_a.val().index()] as u64).into();
        self.b.next = (self._mem[self.raddr_b.val().index()] as u64).into();
    }
    fn connect(&mut self) {
        self.a.connect();
        self.b.connect();
    }
    fn hdl(&self) -> Verilog {
        Verilog::Custom(
            "\
reg [15:0] mem [0:15];
integer k;
initial for (k = 0; k < 16; k = k + 1) mem[k] = 16'h0;
always @(posedge clock) if (we) mem[waddr] <= wdata;
always @(*) begin
    a = mem[raddr_a];
    b = mem[raddr_b];
end"
            .into(),
        )
    }
}

#[derive(LogicBlock, Default)]
pub struct FastCell {
    pub clock: Signal<In, Clock>,
    pub we: Signal<In, Bit>,
    pub waddr: Signal<In, Bits<4>>,
    pub wdata: Signal<In, Bits<16>>,
    pub raddr_a: Signal<In, Bits<4>>,
    pub raddr_b: Signal<In, Bits<4>>,
    pub a: Signal<Out, Bits<16>>,
    pub b: Signal<Out, Bits<16>>,
    rf: RegFile16x16,
}

impl Logic for FastCell {
    #[hdl_gen]
    fn update(&mut self) {
        self.rf.clock.next = self.clock.val();
        self.rf.we.next = self.we.val();
        self.rf.waddr.next = self.waddr.val();
        self.rf.wdata.next = self.wdata.val();
        self.rf.raddr_a.next = self.raddr_a.val();
        self.rf.raddr_b.next = self.raddr_b.val();
        self.a.next = self.rf.a.val();
        self.b.next = self.rf.b.val();
    }
}

// ---------------------------------------------------------------------------------------
// Bits / Signed arithmetic (plain Rust semantics, used by simulation)
// ---------------------------------------------------------------------------------------

#[test]
fn bits_and_signed_semantics() {
    let x: Bits<16> = 0xfffe.into();
    // wrapping arithmetic at the declared width; literals are u64 and adapt to the width
    assert_eq!(x + 3, bits::<16>(1));
    assert_eq!(bits::<16>(0x40) - bits::<16>(0x60), bits::<16>(0xffe0));
    // slicing
    assert_eq!(x.get_bits::<4>(4), bits::<4>(0xf));
    assert!(!x.get_bit(0) && x.get_bit(15));
    assert_eq!(x.replace_bit(0, true), bits::<16>(0xffff));
    let mut y = x;
    y.set_bits::<4>(4, bits(0x0)); // set_bits is Rust-only (not in hdl_gen)
    assert_eq!(y, bits::<16>(0xff0e));
    // casting: bit_cast zero-extends or truncates
    assert_eq!(bit_cast::<32, 16>(x), bits::<32>(0xfffe));
    assert_eq!(bit_cast::<8, 16>(x), bits::<8>(0xfe));
    // concatenation has no operator: widen, shift, or
    let cat = (bit_cast::<32, 16>(bits::<16>(0xdead)) << 16) | bit_cast::<32, 16>(bits(0xbeef));
    assert_eq!(cat, bits::<32>(0xdead_beef));
    // comparisons are unsigned; literals compare directly
    assert!(x > 5);
    assert!(bits::<16>(5) < x);
    // conversions out
    assert_eq!(x.to_u64(), 0xfffe);
    assert_eq!(x.index(), 0xfffe_usize);
    // the only unsigned multiply is Bits<16> * Bits<16> -> Bits<32>
    let p: Bits<32> = bits::<16>(0xffff) * bits::<16>(0xffff);
    assert_eq!(p, bits::<32>(0xfffe_0001));
    // Signed: two's complement, signed_cast reinterprets, signed_bit_cast sign-extends
    let s: Signed<16> = signed_cast(x);
    assert_eq!(s.bigint(), (-2).into());
    let k12: Bits<12> = bits(0xffd); // -3 in 12 bits
    let k: Signed<16> = signed_bit_cast::<16, 12>(signed_cast(k12));
    assert_eq!(k.bigint(), (-3).into());
    let sp: Signed<32> = s * k; // only Signed<16> * Signed<16> -> Signed<32> exists
    assert_eq!(sp.bigint(), 6.into());
    assert_eq!(unsigned_cast(signed::<32>(-1536)), bits::<32>(0xffff_fa00));
    // Bits<N> for N <= 32 is a u32 internally; N > 32 switches to a [bool; N] (slow)
    let wide: Bits<40> = bits(0xff_ffff_ffff);
    assert_eq!(wide + 1, bits::<40>(0));
}

// ---------------------------------------------------------------------------------------
// Direct stepping
// ---------------------------------------------------------------------------------------

#[test]
fn direct_stepping_accumulator() {
    let mut uut = Acc16::default();
    uut.connect_all(); // only needed for checks / generate_verilog, harmless here
    uut.enable.next = true;
    uut.data.next = 3.into();
    // inputs alone do not move the register: only a rising edge does
    assert!(simulate(&mut uut, 100));
    assert_eq!(uut.sum.val(), bits::<16>(0));
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.sum.val(), bits::<16>(3));
    uut.enable.next = false;
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.sum.val(), bits::<16>(3));
    uut.enable.next = true;
    uut.data.next = 0xffff.into();
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.sum.val(), bits::<16>(2)); // wraps at 16 bits
}

#[test]
fn direct_stepping_register_file_cell() {
    let mut uut = RegFileCell::default();
    uut.connect_all();
    uut.we.next = true;
    for r in 0..16u64 {
        uut.waddr.next = r.into();
        uut.wdata.next = (0x100 + r).into();
        cycle(&mut uut, |u| &mut u.clock);
    }
    uut.we.next = false;
    uut.raddr_a.next = 5.into();
    uut.raddr_b.next = 9.into();
    assert!(simulate(&mut uut, 100));
    // async read ports see the registers without a clock edge
    assert_eq!(uut.a.val(), bits::<16>(0x105));
    assert_eq!(uut.b.val(), bits::<16>(0x109));
    // the product register needs one edge
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.out.val(), bits::<32>(0x105 * 0x109));
    // negative 12-bit operand: write 0xfffd (-3) to r9 and 0x0ffd to r10 (low 12 bits = -3 too)
    uut.we.next = true;
    uut.waddr.next = 10.into();
    uut.wdata.next = 0x0ffd.into();
    cycle(&mut uut, |u| &mut u.clock);
    uut.we.next = false;
    uut.raddr_b.next = 10.into();
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.out.val(), unsigned_cast(signed::<32>(-3 * 0x105)));
}

#[test]
fn register_file_implementations_agree() {
    let mut slow = RegFileCell::default();
    let mut fast = FastCell::default();
    slow.connect_all();
    fast.connect_all();
    let mut lfsr = 0xace1u32;
    for _ in 0..500 {
        lfsr = (lfsr >> 1) ^ (-((lfsr & 1) as i32) as u32 & 0xb400);
        let we = lfsr & 1 == 1;
        let (wa, wd, ra, rb) = (lfsr & 15, lfsr & 0xffff, (lfsr >> 4) & 15, (lfsr >> 8) & 15);
        slow.we.next = we;
        fast.we.next = we;
        slow.waddr.next = (wa as u64).into();
        fast.waddr.next = (wa as u64).into();
        slow.wdata.next = (wd as u64).into();
        fast.wdata.next = (wd as u64).into();
        slow.raddr_a.next = (ra as u64).into();
        fast.raddr_a.next = (ra as u64).into();
        slow.raddr_b.next = (rb as u64).into();
        fast.raddr_b.next = (rb as u64).into();
        cycle(&mut slow, |u| &mut u.clock);
        cycle(&mut fast, |u| &mut u.clock);
        assert_eq!(slow.a.val(), fast.a.val());
        assert_eq!(slow.b.val(), fast.b.val());
    }
}

/// Clock and data both cross hierarchy levels one delta per level; a DFF-to-DFF path
/// between a shallow and a deeply nested register still behaves as a clean pipeline.
macro_rules! nest {
    ($name:ident, $inner:ty) => {
        #[derive(LogicBlock, Default)]
        pub struct $name {
            pub clock: Signal<In, Clock>,
            pub d: Signal<In, Bits<8>>,
            pub q: Signal<Out, Bits<8>>,
            inner: $inner,
        }

        impl Logic for $name {
            #[hdl_gen]
            fn update(&mut self) {
                self.inner.clock.next = self.clock.val();
                self.inner.d.next = self.d.val();
                self.q.next = self.inner.q.val();
            }
        }
    };
}

#[derive(LogicBlock, Default)]
pub struct Leaf {
    pub clock: Signal<In, Clock>,
    pub d: Signal<In, Bits<8>>,
    pub q: Signal<Out, Bits<8>>,
    r: DFF<Bits<8>>,
}

impl Logic for Leaf {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, r);
        self.r.d.next = self.d.val();
        self.q.next = self.r.q.val();
    }
}

nest!(Mid, Leaf);
nest!(Outer, Mid);

#[derive(LogicBlock, Default)]
pub struct DepthTop {
    pub clock: Signal<In, Clock>,
    pub din: Signal<In, Bits<8>>,
    pub q1: Signal<Out, Bits<8>>,
    pub q2: Signal<Out, Bits<8>>,
    pub q3: Signal<Out, Bits<8>>,
    shallow: DFF<Bits<8>>,
    deep: Outer,
    after: DFF<Bits<8>>,
}

impl Logic for DepthTop {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, shallow, after);
        self.deep.clock.next = self.clock.val();
        self.shallow.d.next = self.din.val();
        self.deep.d.next = self.shallow.q.val(); // level 1 -> level 4
        self.after.d.next = self.deep.q.val(); // level 4 -> level 1
        self.q1.next = self.shallow.q.val();
        self.q2.next = self.deep.q.val();
        self.q3.next = self.after.q.val();
    }
}

#[test]
fn registers_at_different_depths_form_a_clean_pipeline() {
    let mut uut = DepthTop::default();
    uut.connect_all();
    for c in 0..6u64 {
        uut.din.next = (c + 1).into();
        cycle(&mut uut, |u| &mut u.clock);
        assert_eq!(uut.q1.val().to_u64(), c + 1);
        assert_eq!(uut.q2.val().to_u64(), c);
        assert_eq!(uut.q3.val().to_u64(), c.saturating_sub(1));
    }
}

/// Input -> combinational sub-block -> register.
#[derive(LogicBlock, Default)]
pub struct MulReg {
    pub clock: Signal<In, Clock>,
    pub a: Signal<In, Bits<16>>,
    pub b: Signal<In, Bits<12>>,
    pub out: Signal<Out, Bits<32>>,
    mul: MulS16x12,
    r: DFF<Bits<32>>,
}

impl Logic for MulReg {
    #[hdl_gen]
    fn update(&mut self) {
        dff_setup!(self, clock, r);
        self.mul.a.next = self.a.val();
        self.mul.b.next = self.b.val();
        self.r.d.next = self.mul.p.val();
        self.out.next = self.r.q.val();
    }
}

#[test]
fn inputs_must_settle_before_the_edge() {
    // Changing inputs and raising the clock in the same `simulate` call races: every
    // hierarchy level costs one delta pass, the clock reaches the DFF in 2 passes, the new
    // product needs 3 -> the register samples the stale product.
    let mut uut = MulReg::default();
    uut.a.next = 7.into();
    uut.b.next = 3.into();
    uut.clock.next = true.into();
    assert!(simulate(&mut uut, 100));
    assert_eq!(uut.out.val(), bits::<32>(0), "stale value sampled");
    uut.clock.next = false.into();
    assert!(simulate(&mut uut, 100));
    // settle first, then the edge: correct
    let mut uut = MulReg::default();
    uut.a.next = 7.into();
    uut.b.next = 3.into();
    assert!(simulate(&mut uut, 100));
    uut.clock.next = true.into();
    assert!(simulate(&mut uut, 100));
    assert_eq!(uut.out.val(), bits::<32>(21));
}

fn rate<B: Block>(uut: &mut B, cycles: usize, clock: fn(&mut B) -> &mut Signal<In, Clock>) -> f64 {
    let t = Instant::now();
    for _ in 0..cycles {
        cycle(uut, clock);
    }
    cycles as f64 / t.elapsed().as_secs_f64()
}

#[test]
fn stepping_speed() {
    // Numbers land in the test output (--nocapture); assertions are loose on purpose.
    let mut acc = Acc16::default();
    acc.enable.next = true;
    acc.data.next = 1.into();
    let acc_rate = rate(&mut acc, 20_000, |u| &mut u.clock);

    let mut cell = RegFileCell::default();
    cell.we.next = true;
    cell.wdata.next = 0x1234.into();
    cell.raddr_b.next = 1.into();
    let cell_rate = rate(&mut cell, 2_000, |u| &mut u.clock);

    let mut fast = FastCell::default();
    fast.we.next = true;
    fast.wdata.next = 0x1234.into();
    let fast_rate = rate(&mut fast, 20_000, |u| &mut u.clock);

    let mut array = CellArray::<64>::default();
    array.we.next = true;
    array.wdata.next = 0x0321.into();
    let array_rate = rate(&mut array, 30, |u| &mut u.clock);

    println!(
        "cycles/s: Acc16 {acc_rate:.0}, RegFileCell(16 DFF + mul) {cell_rate:.0}, \
         FastCell(custom regfile) {fast_rate:.0}, CellArray<64> {array_rate:.0}"
    );
    assert!(acc_rate > 10_000.0);
    assert!(cell_rate > 1_000.0);
    assert!(array_rate > 10.0);
}

#[test]
fn signed_16x12_multiply_recipes_agree() {
    let mut fast = MulS16x12::default();
    let mut slow = MulS16x12Signed::default();
    let mut x = 0x1234_5678u32;
    let mut vals: Vec<(u32, u32)> = vec![
        (0x8000, 0x800),
        (0x7fff, 0x7ff),
        (0xffff, 0xfff),
        (0, 0x800),
    ];
    for _ in 0..2000 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        vals.push((x & 0xffff, (x >> 16) & 0xfff));
    }
    for (a, b) in vals {
        let want = ((a as u16 as i16 as i32) * (((b << 4) as u16 as i16 >> 4) as i32)) as u32;
        fast.a.next = (a as u64).into();
        fast.b.next = (b as u64).into();
        assert!(simulate(&mut fast, 100));
        assert_eq!(fast.p.val().to_u32(), want, "fast a={a:#x} b={b:#x}");
        if b == 0x800 {
            // rust-hdl bug: signed_bit_cast of the most negative value recurses forever
            // (`-x == x`): stack overflow. Never sign-extend Signed::<N>::min() that way.
            continue;
        }
        slow.a.next = (a as u64).into();
        slow.b.next = (b as u64).into();
        assert!(simulate(&mut slow, 100));
        assert_eq!(slow.p.val().to_u32(), want, "signed a={a:#x} b={b:#x}");
    }
    slow.connect_all();
    let v = generate_verilog(&slow);
    assert!(v.contains("prod = a_s * b_s;") && v.contains("reg signed [31:0] prod;"));
    // speed of one combinational evaluation
    let t = Instant::now();
    for i in 0..20_000u64 {
        fast.a.next = (i & 0xffff).into();
        simulate(&mut fast, 100);
    }
    let fast_rate = 20_000.0 / t.elapsed().as_secs_f64();
    let t = Instant::now();
    for i in 0..20_000u64 {
        slow.a.next = (i & 0xffff).into();
        simulate(&mut slow, 100);
    }
    let slow_rate = 20_000.0 / t.elapsed().as_secs_f64();
    println!(
        "evaluations/s: MulS16x12 (Bits) {fast_rate:.0}, MulS16x12Signed (Signed) {slow_rate:.0}"
    );
}

// ---------------------------------------------------------------------------------------
// VCD
// ---------------------------------------------------------------------------------------

#[test]
fn vcd_while_stepping() {
    let mut uut = CellArray::<2>::default();
    uut.connect_all();
    let mut buf: Vec<u8> = vec![];
    {
        // header walks the hierarchy (scope "uut" for the top), dump writes $dumpvars
        let mut vcd = write_vcd_header(&mut buf, &uut);
        vcd = write_vcd_dump(vcd, &uut);
        uut.we.next = true;
        let mut t = 0u64;
        for c in 0..4u64 {
            uut.wdata.next = (0x0510 + c).into();
            uut.clock.next = true.into();
            simulate(&mut uut, 100);
            t += 5_000; // timescale is 1 ps
            vcd.timestamp(t).unwrap();
            vcd = write_vcd_change(vcd, &uut); // only changed values are written
            uut.clock.next = false.into();
            simulate(&mut uut, 100);
            t += 5_000;
            vcd.timestamp(t).unwrap();
            vcd = write_vcd_change(vcd, &uut);
        }
    } // the VCDProbe borrows the writer; drop it before reading
    let text = String::from_utf8(buf).unwrap();
    assert!(text.starts_with("$timescale 1 ps $end"));
    assert!(text.contains("$scope module uut $end"));
    // arrays of blocks: one scope per element named field$index
    assert!(text.contains("$scope module cells$0 $end"));
    assert!(text.contains("$scope module cells$1 $end"));
    // nested block arrays inside: cells$0 -> regs$15 -> d/q/clock
    assert!(text.contains("$scope module regs$15 $end"));
    // arrays of signals: one var per element named field$index, in the owner's scope
    assert!(text.contains("$var wire 32 ") && text.contains(" outs$1 $end"));
    // Local signals and Constants are dumped too
    assert!(text.contains(" prod $end") && text.contains(" bias $end"));
    assert!(text.contains("$dumpvars"));
    assert!(text.contains("#5000") && text.contains("#40000"));
}

// ---------------------------------------------------------------------------------------
// Verilog export: names, loops, arrays, constants, widths, checks
// ---------------------------------------------------------------------------------------

#[test]
fn verilog_names_for_nested_and_arrayed_blocks() {
    let mut uut = CellArray::<2>::default();
    uut.connect_all();
    let v = generate_verilog(&uut);
    // the top module is always called `top`; every *instance* gets its own module, named
    // by its path: 2 cells x (cell + 16 regs + out_reg) + top = 37 modules
    assert_eq!(count(&v, "\nmodule "), 37);
    assert!(v.contains("module top(clock,we,wdata,outs$0,outs$1);"));
    assert!(v.contains("module top$cells$0(clock,we,"));
    assert!(v.contains("module top$cells$1$regs$15(d,q,clock);"));
    assert!(v.contains("module top$cells$0$out_reg(d,q,clock);"));
    // instances are named field$index, their ports become wires owner$port in the parent
    assert!(v.contains("top$cells$1 cells$1(\n"));
    assert!(v.contains("top$cells$0$regs$3 regs$3(\n"));
    assert!(v.contains("reg  cells$0$clock;"));
    assert!(v.contains("wire  [31:0] cells$1$out;"));
    assert!(v.contains("output reg  [31:0] outs$1;"));
    // loops are unrolled; `x.index() == i` becomes `x == <i>`
    assert!(v.contains("if (we & (waddr == 15)) begin"));
    assert!(v.contains("regs$15$d = wdata;"));
    // DFFs are initialised with `initial`, no reset
    assert!(v.contains("initial begin\n       q = 16'h0;"));
    // signed signals are declared signed; Constants become localparams
    assert!(v.contains("reg signed [31:0] prod;"));
    assert!(v.contains("localparam  bias = 16'h0;"));
    assert!(v.contains("prod = a_s * b12_s;"));
    assert!(v.contains("b12_s = $signed($signed(b[(32'h0)+:(12)]));"));
}

#[test]
fn literal_widths_and_casts_in_verilog() {
    #[derive(LogicBlock, Default)]
    pub struct Exprs {
        pub a: Signal<In, Bits<16>>,
        pub b: Signal<In, Bits<16>>,
        pub o_lit: Signal<Out, Bits<16>>,
        pub o_cat: Signal<Out, Bits<32>>,
        pub o_bad: Signal<Out, Bits<32>>,
        pub o_slice: Signal<Out, Bits<4>>,
        pub o_rep: Signal<Out, Bits<16>>,
        pub o_sh: Signal<Out, Bits<16>>,
        pub o_match: Signal<Out, Bits<16>>,
    }
    impl Logic for Exprs {
        #[hdl_gen]
        fn update(&mut self) {
            self.o_lit.next = self.a.val() + 1;
            self.o_cat.next =
                (bit_cast::<32, 16>(self.a.val()) << 16) | bit_cast::<32, 16>(self.b.val());
            // WRONG in Verilog: $unsigned(...) makes the product self-determined (16 bits)
            self.o_bad.next = unsigned_cast(signed_cast(self.a.val()) * signed_cast(self.b.val()));
            self.o_slice.next = self.a.val().get_bits::<4>(4);
            self.o_rep.next = self.a.val().replace_bit(0, true);
            self.o_sh.next = self.a.val() >> self.b.val().get_bits::<4>(0);
            match self.b.val().get_bits::<2>(0).index() {
                0 => self.o_match.next = 1.into(),
                1 => self.o_match.next = 2.into(),
                _ => self.o_match.next = 0.into(),
            }
        }
    }
    let mut uut = Exprs::default();
    uut.connect_all();
    uut.a.next = 0xfffe.into();
    uut.b.next = 0x0300.into();
    simulate(&mut uut, 10);
    // Rust simulation computes the full 32-bit signed product ...
    assert_eq!(uut.o_bad.val(), bits::<32>(0xffff_fa00));
    let v = generate_verilog(&uut);
    // ... but Verilog gets $unsigned(16-bit product): Icarus/Verilator give 0x0000fa00.
    assert!(v.contains("o_bad = $unsigned($signed(a) * $signed(b));"));
    // unsuffixed literals in hdl_gen code are i32 -> 32'h..  (Verilator WIDTH warnings)
    assert!(v.contains("o_lit = a + 32'h1;"));
    assert!(v.contains("o_match = 32'h1;"));
    // bit_cast is a mask, get_bits an indexed part-select, replace_bit a mask expression
    assert!(v.contains("o_cat = (((a) & 32'hffffffff) << 32'h10) | ((b) & 32'hffffffff);"));
    assert!(v.contains("o_slice = a[(32'h4)+:(4)];"));
    assert!(v.contains("o_rep = (a & ~(1 << (32'h0)) | ((1'b1) << (32'h0)));"));
    assert!(v.contains("o_sh = a >> b[(32'h0)+:(4)];"));
    assert!(v.contains("case (b[(32'h0)+:(2)])"));
    assert!(v.contains("default:"));
}

const K_MODULE: u64 = 5;
const N_SIGS: usize = 4;

#[derive(LogicBlock, Default)]
pub struct ConstInExpr {
    pub a: Signal<In, Bits<16>>,
    pub o: Signal<Out, Bits<16>>,
}

impl Logic for ConstInExpr {
    #[hdl_gen]
    fn update(&mut self) {
        self.o.next = self.a.val() + K_MODULE; // fine in Rust, undeclared name in Verilog
    }
}

#[derive(LogicBlock, Default)]
pub struct ConstInIndex {
    pub a: Signal<In, Bits<16>>,
    pub o: [Signal<Out, Bits<16>>; N_SIGS],
}

impl Logic for ConstInIndex {
    #[hdl_gen]
    fn update(&mut self) {
        for i in 0..N_SIGS {
            // a const as loop bound is fine (evaluated in Rust)
            self.o[i].next = self.a.val();
        }
        self.o[N_SIGS - 1].next = 0.into(); // index expression text goes to evalexpr: panics
    }
}

#[derive(LogicBlock, Default)]
pub struct LoopArithIndex {
    pub a: Signal<In, Bits<16>>,
    pub o: [Signal<Out, Bits<16>>; 4],
}

impl Logic for LoopArithIndex {
    #[hdl_gen]
    fn update(&mut self) {
        self.o[0].next = self.a.val();
        for i in 0..3 {
            self.o[i + 1].next = self.o[i].val() + 1; // loop-variable arithmetic is fine
        }
    }
}

#[derive(LogicBlock, Default)]
pub struct DynIndex {
    pub sel: Signal<In, Bits<2>>,
    pub o: Signal<Out, Bits<16>>,
    v: [Signal<Local, Bits<16>>; 4],
}

impl Logic for DynIndex {
    #[hdl_gen]
    fn update(&mut self) {
        for i in 0..4 {
            self.v[i].next = 7.into();
        }
        self.o.next = self.v[self.sel.val().index()].val(); // simulates, but cannot export
    }
}

fn export_panics<B: Block>(uut: &B) -> bool {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        generate_verilog_unchecked(uut)
    }));
    std::panic::set_hook(hook);
    r.is_err()
}

#[test]
fn constants_and_indices() {
    let mut c = ConstInExpr::default();
    c.a.next = 1.into();
    simulate(&mut c, 10);
    assert_eq!(c.o.val(), bits::<16>(6));
    let v = generate_verilog_unchecked(&c);
    assert!(
        v.contains("o = a + K_MODULE;"),
        "module const leaks as a raw identifier"
    );

    let mut c = ConstInIndex::default();
    simulate(&mut c, 10);
    assert!(
        export_panics(&c),
        "const in an index expression panics in evalexpr"
    );

    let v = generate_verilog_unchecked(&LoopArithIndex::default());
    assert!(v.contains("o$3 = o$2 + 32'h1;"));

    let mut d = DynIndex::default();
    simulate(&mut d, 10);
    assert_eq!(d.o.val(), bits::<16>(7));
    assert!(export_panics(&d), "signal-valued index cannot be exported");
}

#[test]
fn design_checks() {
    // generate_verilog = check_all (unwrap: panics) + export; connect_all() must run first
    let uut = Acc16::default();
    assert!(matches!(check_all(&uut), Err(CheckError::OpenSignal(_))));
    let mut uut = Acc16::default();
    uut.connect_all();
    assert!(check_all(&uut).is_ok());

    // a sub-block input nobody drives
    #[derive(LogicBlock, Default)]
    pub struct Undriven {
        pub clock: Signal<In, Clock>,
        pub sum: Signal<Out, Bits<16>>,
        acc: Acc16,
    }
    impl Logic for Undriven {
        #[hdl_gen]
        fn update(&mut self) {
            self.acc.clock.next = self.clock.val();
            self.acc.enable.next = true;
            self.sum.next = self.acc.sum.val(); // acc.data never driven
        }
    }
    let mut uut = Undriven::default();
    uut.connect_all();
    match check_all(&uut) {
        Err(CheckError::OpenSignal(m)) => {
            let names: Vec<_> = m
                .values()
                .map(|p| format!("{}.{}", p.path, p.name))
                .collect();
            assert_eq!(names, vec!["uut$acc.data".to_string()]);
        }
        other => panic!("expected OpenSignal, got {other:?}"),
    }

    // a Local read before it is written is reported as a logic loop
    #[derive(LogicBlock, Default)]
    pub struct ReadBeforeWrite {
        pub a: Signal<In, Bits<4>>,
        pub o: Signal<Out, Bits<4>>,
        t: Signal<Local, Bits<4>>,
    }
    impl Logic for ReadBeforeWrite {
        #[hdl_gen]
        fn update(&mut self) {
            self.o.next = self.t.val();
            self.t.next = self.a.val();
        }
    }
    let mut uut = ReadBeforeWrite::default();
    uut.connect_all();
    assert!(matches!(check_all(&uut), Err(CheckError::LogicLoops(_))));

    // writing an input of your own block
    #[derive(LogicBlock, Default)]
    pub struct WritesInput {
        pub a: Signal<In, Bits<4>>,
        pub o: Signal<Out, Bits<4>>,
    }
    impl Logic for WritesInput {
        #[hdl_gen]
        fn update(&mut self) {
            self.a.next = 1.into();
            self.o.next = self.a.val();
        }
    }
    let mut uut = WritesInput::default();
    uut.connect_all();
    assert!(matches!(
        check_all(&uut),
        Err(CheckError::WritesToInputs(_))
    ));
}

#[test]
fn verilog_keywords_as_field_names() {
    // `reg`, `wire`, `module`, `config`, `edge`, `disable` are rejected by the derive macro;
    // `input`/`output` used in hdl_gen abort the macro. Every other Verilog keyword compiles
    // in Rust and silently produces broken Verilog:
    #[derive(LogicBlock, Default)]
    pub struct Keywords {
        pub begin: Signal<In, Bits<4>>,
        pub end: Signal<Out, Bits<4>>,
    }
    impl Logic for Keywords {
        #[hdl_gen]
        fn update(&mut self) {
            self.end.next = self.begin.val();
        }
    }
    let mut uut = Keywords::default();
    uut.connect_all();
    let v = generate_verilog(&uut);
    assert!(v.contains("module top(begin,end);"));
}

// ---------------------------------------------------------------------------------------
// RAM / ROM widgets
// ---------------------------------------------------------------------------------------

#[derive(LogicBlock)]
pub struct RamProbe {
    pub clock: Signal<In, Clock>,
    pub raddr: Signal<In, Bits<4>>,
    pub waddr: Signal<In, Bits<4>>,
    pub wdata: Signal<In, Bits<16>>,
    pub we: Signal<In, Bit>,
    pub rdata: Signal<Out, Bits<16>>,
    pub rom_addr: Signal<In, Bits<2>>,
    pub rom_data: Signal<Out, Bits<16>>,
    pub srom_data: Signal<Out, Bits<16>>,
    ram: RAM<Bits<16>, 4>,
    rom: ROM<Bits<16>, 2>,
    srom: SyncROM<Bits<16>, 2>,
}

impl Default for RamProbe {
    fn default() -> Self {
        let init: BTreeMap<Bits<4>, Bits<16>> = [(bits(3), bits(0x33))].into_iter().collect();
        Self {
            clock: Default::default(),
            raddr: Default::default(),
            waddr: Default::default(),
            wdata: Default::default(),
            we: Default::default(),
            rdata: Default::default(),
            rom_addr: Default::default(),
            rom_data: Default::default(),
            srom_data: Default::default(),
            ram: RAM::new(init),
            rom: (0..4u64).map(|x| bits::<16>(0xa0 + x)).into(),
            srom: (0..4u64).map(|x| bits::<16>(0xb0 + x)).into(),
        }
    }
}

impl Logic for RamProbe {
    #[hdl_gen]
    fn update(&mut self) {
        self.ram.read_clock.next = self.clock.val();
        self.ram.write_clock.next = self.clock.val();
        self.ram.read_address.next = self.raddr.val();
        self.ram.write_address.next = self.waddr.val();
        self.ram.write_data.next = self.wdata.val();
        self.ram.write_enable.next = self.we.val();
        self.rdata.next = self.ram.read_data.val();
        self.rom.address.next = self.rom_addr.val();
        self.rom_data.next = self.rom.data.val();
        self.srom.clock.next = self.clock.val();
        self.srom.address.next = self.rom_addr.val();
        self.srom_data.next = self.srom.data.val();
    }
}

#[test]
fn ram_rom_semantics() {
    let mut uut = RamProbe::default();
    uut.connect_all();
    // initial contents from the BTreeMap; read is synchronous (registered)
    uut.raddr.next = 3.into();
    assert!(simulate(&mut uut, 100));
    assert_eq!(
        uut.rdata.val(),
        bits::<16>(0),
        "no edge yet: read_data not updated"
    );
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.rdata.val(), bits::<16>(0x33));
    // read-during-write to the same address on the same edge returns the OLD data
    uut.we.next = true;
    uut.waddr.next = 3.into();
    uut.wdata.next = 0x77.into();
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.rdata.val(), bits::<16>(0x33));
    uut.we.next = false;
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.rdata.val(), bits::<16>(0x77));
    // ROM is combinational, SyncROM registered
    uut.rom_addr.next = 2.into();
    assert!(simulate(&mut uut, 100));
    assert_eq!(uut.rom_data.val(), bits::<16>(0xa2));
    assert_eq!(uut.srom_data.val(), bits::<16>(0xb0)); // still the old address' data
    cycle(&mut uut, |u| &mut u.clock);
    assert_eq!(uut.srom_data.val(), bits::<16>(0xb2));
    let v = generate_verilog(&uut);
    assert!(v.contains("reg[15:0] mem[15:0];"));
    assert!(v.contains("always @(posedge read_clock) begin"));
    assert!(v.contains("read_data <= mem[read_address];"));
    // the RAM's `initial` block is built from its *current* simulated contents:
    // export from a fresh instance if you want the power-on image
    assert!(v.contains("mem[4'h3] = 16'h77"));
    let mut fresh = RamProbe::default();
    fresh.connect_all();
    assert!(generate_verilog(&fresh).contains("mem[4'h3] = 16'h33"));
}
