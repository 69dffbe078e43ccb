//! Memory primitives: one read port and one write port, like rust-hdl's `RAM`, but with a
//! depth chosen at construction (rust-hdl's `RAM<D, N>` always holds `2^N` words), a `Vec`
//! behind the simulation (faster than `RAM`'s `BTreeMap`), and back-door `peek`/`poke` so the
//! harness can snapshot memory contents for lockstep without extra ports.
//!
//! - [`SyncRam`]: read data registered at the clock edge (a block-RAM / SRAM macro). A read
//!   of an address written at the same edge returns the old word.
//! - [`AsyncRam`]: read data combinational from the address (a LUT-RAM / register file);
//!   writes at the clock edge, so a read in the cycle of a write returns the old word.
//!
//! Both start all-zero (`initial` block in Verilog), which is the architectural reset.

use rust_hdl::prelude::*;

/// Zero-fill of `mem` plus the declaration, shared by both primitives. A depth below 2^A
/// leaves high address bits unused; the `unused_*` wire (Verilator's naming convention)
/// marks that as intended.
fn verilog_memory(width: usize, depth: usize) -> String {
    format!(
        "\
reg [{msb}:0] mem [0:{last}];
integer i;
initial begin
   for (i = 0; i < {depth}; i = i + 1) mem[i] = 0;
end
wire unused_address_bits = ^{{read_address, write_address}};
",
        msb = width - 1,
        last = depth - 1,
        depth = depth
    )
}

/// Synchronous-read RAM: `read_data` is `mem[read_address]` sampled at the rising edge.
#[derive(LogicBlock)]
pub struct SyncRam<D: Synth, const A: usize> {
    pub clock: Signal<In, Clock>,
    pub read_address: Signal<In, Bits<A>>,
    pub read_data: Signal<Out, D>,
    pub write_address: Signal<In, Bits<A>>,
    pub write_data: Signal<In, D>,
    pub write_enable: Signal<In, Bit>,
    _mem: Vec<D>,
}

impl<D: Synth, const A: usize> SyncRam<D, A> {
    /// A RAM of `depth` words (1 ..= 2^A), all zero.
    pub fn new(depth: usize) -> Self {
        assert!(depth >= 1 && (A >= usize::BITS as usize || depth <= 1 << A));
        Self {
            clock: Default::default(),
            read_address: Default::default(),
            read_data: Default::default(),
            write_address: Default::default(),
            write_data: Default::default(),
            write_enable: Default::default(),
            _mem: vec![D::default(); depth],
        }
    }
    pub fn depth(&self) -> usize {
        self._mem.len()
    }
    /// Back-door read (no clock, no port).
    pub fn peek(&self, addr: usize) -> D {
        self._mem.get(addr).copied().unwrap_or_default()
    }
    /// Back-door write, for tests that preload a memory.
    pub fn poke(&mut self, addr: usize, value: D) {
        if let Some(w) = self._mem.get_mut(addr) {
            *w = value;
        }
    }
}

impl<D: Synth, const A: usize> Logic for SyncRam<D, A> {
    fn update(&mut self) {
        if self.clock.pos_edge() {
            // Read before write: a same-edge write is not seen (old data).
            let ra = self.read_address.val().index();
            self.read_data.next = self._mem.get(ra).copied().unwrap_or_default();
            if self.write_enable.val() {
                let wa = self.write_address.val().index();
                if let Some(w) = self._mem.get_mut(wa) {
                    *w = self.write_data.val();
                }
            }
        }
    }
    fn connect(&mut self) {
        self.read_data.connect();
    }
    fn hdl(&self) -> Verilog {
        Verilog::Custom(format!(
            "\
{mem}
initial read_data = 0;

always @(posedge clock) begin
   read_data <= mem[read_address];
   if (write_enable) begin
      mem[write_address] <= write_data;
   end
end
",
            mem = verilog_memory(D::BITS, self.depth())
        ))
    }
    fn timing(&self) -> Vec<TimingInfo> {
        vec![TimingInfo {
            name: "sync_ram".into(),
            clock: "clock".into(),
            inputs: vec![
                "read_address".into(),
                "write_address".into(),
                "write_data".into(),
                "write_enable".into(),
            ],
            outputs: vec!["read_data".into()],
        }]
    }
}

/// Asynchronous-read RAM: `read_data` follows `read_address` combinationally.
#[derive(LogicBlock)]
pub struct AsyncRam<D: Synth, const A: usize> {
    pub clock: Signal<In, Clock>,
    pub read_address: Signal<In, Bits<A>>,
    pub read_data: Signal<Out, D>,
    pub write_address: Signal<In, Bits<A>>,
    pub write_data: Signal<In, D>,
    pub write_enable: Signal<In, Bit>,
    _mem: Vec<D>,
}

impl<D: Synth, const A: usize> AsyncRam<D, A> {
    /// A RAM of `depth` words (1 ..= 2^A), all zero.
    pub fn new(depth: usize) -> Self {
        assert!(depth >= 1 && (A >= usize::BITS as usize || depth <= 1 << A));
        Self {
            clock: Default::default(),
            read_address: Default::default(),
            read_data: Default::default(),
            write_address: Default::default(),
            write_data: Default::default(),
            write_enable: Default::default(),
            _mem: vec![D::default(); depth],
        }
    }
    pub fn depth(&self) -> usize {
        self._mem.len()
    }
    pub fn peek(&self, addr: usize) -> D {
        self._mem.get(addr).copied().unwrap_or_default()
    }
    pub fn poke(&mut self, addr: usize, value: D) {
        if let Some(w) = self._mem.get_mut(addr) {
            *w = value;
        }
    }
}

impl<D: Synth, const A: usize> Logic for AsyncRam<D, A> {
    fn update(&mut self) {
        if self.clock.pos_edge() && self.write_enable.val() {
            let wa = self.write_address.val().index();
            if let Some(w) = self._mem.get_mut(wa) {
                *w = self.write_data.val();
            }
        }
        let ra = self.read_address.val().index();
        self.read_data.next = self._mem.get(ra).copied().unwrap_or_default();
    }
    fn connect(&mut self) {
        self.read_data.connect();
    }
    fn hdl(&self) -> Verilog {
        // Wrapper mode declares `read_data` as a net, so the read is a continuous assignment.
        Verilog::Wrapper(Wrapper {
            code: format!(
                "\
{mem}
assign read_data = mem[read_address];

always @(posedge clock) begin
   if (write_enable) begin
      mem[write_address] <= write_data;
   end
end
",
                mem = verilog_memory(D::BITS, self.depth())
            ),
            cores: String::new(),
        })
    }
    fn timing(&self) -> Vec<TimingInfo> {
        vec![TimingInfo {
            name: "async_ram_write".into(),
            clock: "clock".into(),
            inputs: vec![
                "write_address".into(),
                "write_data".into(),
                "write_enable".into(),
            ],
            outputs: vec![],
        }]
    }
}
