//! `FrameBuffer`: 2 sets x 2 banks x depth x 16 bits (docs/architecture.md §4.5). Each bank
//! is 8-way interleaved (entry `e` in sub-bank `e % 8`, row `e / 8`), so the 8 consecutive
//! entries of a broadcast read or a `wfb` write sit in 8 different one-port RAMs at any
//! alignment; the outputs come out rotated by `a % 8`, undone after the read. The depth is
//! a power of two (8 ..= 2048) so that "mod depth" is a mask; if a command stream breaks
//! the FB set interlock, the array's access wins that set's ports. The rotations are
//! 3-stage barrel rotators (by 1, 2, 4) and the DMA read a 5-level tree on the RAM index,
//! not compare-and-mux chains over every (offset, sub-bank) pair (docs/synthesis.md).

use crate::bits_ext::FbRow;
use crate::ram::SyncRam;
use rust_hdl::prelude::*;

/// RAM index of sub-bank `s` of `bank` in `set`.
pub fn sub_bank(set: usize, bank: usize, s: usize) -> usize {
    16 * set + 8 * bank + s
}

#[derive(LogicBlock)]
pub struct FrameBuffer {
    pub clock: Signal<In, Clock>,

    // ---- broadcast read ----
    pub bc_read: Signal<In, Bit>,
    pub bc_set: Signal<In, Bit>,
    pub bc_addr: Signal<In, Bits<11>>,
    pub bus_a: [Signal<Out, Bits<16>>; 8],
    pub bus_b: [Signal<Out, Bits<16>>; 8],

    // ---- wfb write ----
    pub wr_en: Signal<In, Bit>,
    pub wr_set: Signal<In, Bit>,
    pub wr_bank: Signal<In, Bit>,
    pub wr_addr: Signal<In, Bits<11>>,
    pub wr_data: [Signal<In, Bits<16>>; 8],

    // ---- DMA port ----
    pub dma_read: Signal<In, Bit>,
    pub dma_write: Signal<In, Bit>,
    pub dma_set: Signal<In, Bit>,
    pub dma_bank: Signal<In, Bit>,
    pub dma_addr: Signal<In, Bits<11>>,
    pub dma_wdata: Signal<In, Bits<16>>,
    pub dma_rdata: Signal<Out, Bits<16>>,

    /// Sub-bank RAMs, indexed by [`sub_bank`].
    pub subs: Vec<SyncRam<Bits<16>, 8>>,

    /// depth - 1 (entry mask) and depth / 8 - 1 (row mask).
    entry_mask: Constant<Bits<11>>,
    row_mask: Constant<Bits<8>>,

    /// Registered with a broadcast read: it happened, and `a % 8`.
    bc_valid: DFF<Bit>,
    bc_set_q: DFF<Bit>,
    bc_rot: DFF<Bits<3>>,
    /// Registered with a DMA read: the RAM that holds the entry.
    dma_valid: DFF<Bit>,
    dma_sel: DFF<Bits<5>>,

    // locals: masked addresses, their offset in a row, their row and the next row
    bc_e: Signal<Local, Bits<11>>,
    bc_o: Signal<Local, Bits<3>>,
    bc_row: Signal<Local, Bits<8>>,
    bc_row1: Signal<Local, Bits<8>>,
    wr_e: Signal<Local, Bits<11>>,
    wr_o: Signal<Local, Bits<3>>,
    wr_row: Signal<Local, Bits<8>>,
    wr_row1: Signal<Local, Bits<8>>,
    dma_e: Signal<Local, Bits<11>>,
    dma_row: Signal<Local, Bits<8>>,
    dma_s: Signal<Local, Bits<5>>,
    /// wfb data rotated by the offset: `wr_rot[s]` goes to sub-bank s (stages of 1, 2, 4).
    wr_rot1: [Signal<Local, Bits<16>>; 8],
    wr_rot2: [Signal<Local, Bits<16>>; 8],
    wr_rot: [Signal<Local, Bits<16>>; 8],
    /// Broadcast output: the read set's sub-banks, rotated back by `a % 8` (stages 1, 2, 4).
    set_a: [Signal<Local, Bits<16>>; 8],
    set_b: [Signal<Local, Bits<16>>; 8],
    rot_a1: [Signal<Local, Bits<16>>; 8],
    rot_b1: [Signal<Local, Bits<16>>; 8],
    rot_a2: [Signal<Local, Bits<16>>; 8],
    rot_b2: [Signal<Local, Bits<16>>; 8],
    out_a: [Signal<Local, Bits<16>>; 8],
    out_b: [Signal<Local, Bits<16>>; 8],
    /// DMA output: a binary tree over the 32 RAMs on the bits of `dma_sel`.
    dma_t1: [Signal<Local, Bits<16>>; 16],
    dma_t2: [Signal<Local, Bits<16>>; 8],
    dma_t3: [Signal<Local, Bits<16>>; 4],
    dma_t4: [Signal<Local, Bits<16>>; 2],
    out_dma: Signal<Local, Bits<16>>,
    /// Simulation only: armed test faults (crate::fault).
    #[cfg(feature = "fault-injection")]
    pub(crate) _faults: crate::fault::FaultSet,
}

impl FrameBuffer {
    /// A frame buffer of `depth` entries per bank; `depth` must be a power of two in
    /// 8 ..= 2048 (checked by [`crate::RtlConfig::validate`]).
    pub fn new(depth: usize) -> Self {
        let depth = depth.clamp(8, 2048).next_power_of_two();
        Self {
            clock: Default::default(),
            bc_read: Default::default(),
            bc_set: Default::default(),
            bc_addr: Default::default(),
            bus_a: Default::default(),
            bus_b: Default::default(),
            wr_en: Default::default(),
            wr_set: Default::default(),
            wr_bank: Default::default(),
            wr_addr: Default::default(),
            wr_data: Default::default(),
            dma_read: Default::default(),
            dma_write: Default::default(),
            dma_set: Default::default(),
            dma_bank: Default::default(),
            dma_addr: Default::default(),
            dma_wdata: Default::default(),
            dma_rdata: Default::default(),
            subs: (0..32).map(|_| SyncRam::new(depth / 8)).collect(),
            entry_mask: Constant::new(((depth - 1) as u64).into()),
            row_mask: Constant::new(((depth / 8 - 1) as u64).into()),
            bc_valid: Default::default(),
            bc_set_q: Default::default(),
            bc_rot: Default::default(),
            dma_valid: Default::default(),
            dma_sel: Default::default(),
            bc_e: Default::default(),
            bc_o: Default::default(),
            bc_row: Default::default(),
            bc_row1: Default::default(),
            wr_e: Default::default(),
            wr_o: Default::default(),
            wr_row: Default::default(),
            wr_row1: Default::default(),
            dma_e: Default::default(),
            dma_row: Default::default(),
            dma_s: Default::default(),
            wr_rot1: Default::default(),
            wr_rot2: Default::default(),
            wr_rot: Default::default(),
            set_a: Default::default(),
            set_b: Default::default(),
            rot_a1: Default::default(),
            rot_b1: Default::default(),
            rot_a2: Default::default(),
            rot_b2: Default::default(),
            out_a: Default::default(),
            out_b: Default::default(),
            dma_t1: Default::default(),
            dma_t2: Default::default(),
            dma_t3: Default::default(),
            dma_t4: Default::default(),
            out_dma: Default::default(),
            #[cfg(feature = "fault-injection")]
            _faults: Default::default(),
        }
    }

    /// Entries per bank.
    pub fn depth(&self) -> usize {
        self.subs[0].depth() * 8
    }

    /// Back-door read of `FB[set][bank][entry]`.
    pub fn peek(&self, set: usize, bank: usize, entry: usize) -> u16 {
        let e = entry % self.depth();
        self.subs[sub_bank(set & 1, bank & 1, e % 8)]
            .peek(e / 8)
            .to_u16()
    }

    /// Back-door write, for tests.
    pub fn poke(&mut self, set: usize, bank: usize, entry: usize, value: u16) {
        let e = entry % self.depth();
        self.subs[sub_bank(set & 1, bank & 1, e % 8)].poke(e / 8, (value as u64).into());
    }
}

impl Default for FrameBuffer {
    fn default() -> Self {
        Self::new(1024)
    }
}

impl Logic for FrameBuffer {
    fn update(&mut self) {
        self.logic();
        #[cfg(feature = "fault-injection")]
        self.apply_faults();
    }
    fn connect(&mut self) {
        FrameBuffer::connect(self);
    }
    fn hdl(&self) -> Verilog {
        FrameBuffer::hdl(self)
    }
}

impl FrameBuffer {
    #[hdl_gen]
    fn logic(&mut self) {
        dff_setup!(self, clock, bc_valid, bc_set_q, bc_rot, dma_valid, dma_sel);

        // Entry addresses mod depth, split into row and offset.
        self.bc_e.next = self.bc_addr.val() & self.entry_mask.val();
        self.bc_o.next = bit_cast::<3, 11>(self.bc_e.val());
        self.bc_row.next = self.bc_e.val().get_value_fb_row();
        self.bc_row1.next = (self.bc_row.val() + 1) & self.row_mask.val();
        self.wr_e.next = self.wr_addr.val() & self.entry_mask.val();
        self.wr_o.next = bit_cast::<3, 11>(self.wr_e.val());
        self.wr_row.next = self.wr_e.val().get_value_fb_row();
        self.wr_row1.next = (self.wr_row.val() + 1) & self.row_mask.val();
        self.dma_e.next = self.dma_addr.val() & self.entry_mask.val();
        self.dma_row.next = self.dma_e.val().get_value_fb_row();
        // RAM index of the DMA entry: set, bank, entry % 8.
        self.dma_s.next = bit_cast::<5, 3>(bit_cast::<3, 11>(self.dma_e.val()));
        if self.dma_bank.val() {
            self.dma_s.next = self.dma_s.val() + 8;
        }
        if self.dma_set.val() {
            self.dma_s.next = self.dma_s.val() + 16;
        }

        // Sub-bank s holds wfb entry a + p with p = (s - a) mod 8: rotate the data by a % 8.
        for s in 0..8 {
            self.wr_rot1[s].next = self.wr_data[s].val();
            if self.wr_o.val().get_bit(0) {
                self.wr_rot1[s].next = self.wr_data[(s + 7) % 8].val();
            }
        }
        for s in 0..8 {
            self.wr_rot2[s].next = self.wr_rot1[s].val();
            if self.wr_o.val().get_bit(1) {
                self.wr_rot2[s].next = self.wr_rot1[(s + 6) % 8].val();
            }
        }
        for s in 0..8 {
            self.wr_rot[s].next = self.wr_rot2[s].val();
            if self.wr_o.val().get_bit(2) {
                self.wr_rot[s].next = self.wr_rot2[(s + 4) % 8].val();
            }
        }

        for set in 0..2 {
            for bank in 0..2 {
                for s in 0..8 {
                    self.subs[16 * set + 8 * bank + s].clock.next = self.clock.val();
                    // Read port: the broadcast if it reads this set, else the DMA.
                    self.subs[16 * set + 8 * bank + s].read_address.next = self.dma_row.val();
                    if self.bc_read.val() & (self.bc_set.val() == (set == 1)) {
                        if self.bc_o.val().index() > s {
                            self.subs[16 * set + 8 * bank + s].read_address.next =
                                self.bc_row1.val();
                        } else {
                            self.subs[16 * set + 8 * bank + s].read_address.next =
                                self.bc_row.val();
                        }
                    }
                    // Write port: wfb if it writes this bank, else the DMA on its sub-bank.
                    self.subs[16 * set + 8 * bank + s].write_enable.next = false;
                    self.subs[16 * set + 8 * bank + s].write_address.next = self.dma_row.val();
                    self.subs[16 * set + 8 * bank + s].write_data.next = self.dma_wdata.val();
                    if self.wr_en.val()
                        & (self.wr_set.val() == (set == 1))
                        & (self.wr_bank.val() == (bank == 1))
                    {
                        self.subs[16 * set + 8 * bank + s].write_enable.next = true;
                        if self.wr_o.val().index() > s {
                            self.subs[16 * set + 8 * bank + s].write_address.next =
                                self.wr_row1.val();
                        } else {
                            self.subs[16 * set + 8 * bank + s].write_address.next =
                                self.wr_row.val();
                        }
                        self.subs[16 * set + 8 * bank + s].write_data.next = self.wr_rot[s].val();
                    } else if self.dma_write.val()
                        & (self.dma_s.val().index() == 16 * set + 8 * bank + s)
                    {
                        self.subs[16 * set + 8 * bank + s].write_enable.next = true;
                    }
                }
            }
        }

        // Registered with the reads, used by the output side next cycle.
        self.bc_valid.d.next = self.bc_read.val();
        self.bc_set_q.d.next = self.bc_set.val();
        self.bc_rot.d.next = self.bc_o.val();
        self.dma_valid.d.next = self.dma_read.val();
        self.dma_sel.d.next = self.dma_s.val();

        // Broadcast output: entry a + k is in sub-bank (a + k) mod 8 of the set read: pick
        // the set, rotate by a % 8, zero unless a read was registered.
        // (Outputs are written once per evaluation, from locals: see RcCell's docs.)
        for s in 0..8 {
            self.set_a[s].next = self.subs[s].read_data.val();
            self.set_b[s].next = self.subs[8 + s].read_data.val();
            if self.bc_set_q.q.val() {
                self.set_a[s].next = self.subs[16 + s].read_data.val();
                self.set_b[s].next = self.subs[24 + s].read_data.val();
            }
        }
        for k in 0..8 {
            self.rot_a1[k].next = self.set_a[k].val();
            self.rot_b1[k].next = self.set_b[k].val();
            if self.bc_rot.q.val().get_bit(0) {
                self.rot_a1[k].next = self.set_a[(k + 1) % 8].val();
                self.rot_b1[k].next = self.set_b[(k + 1) % 8].val();
            }
        }
        for k in 0..8 {
            self.rot_a2[k].next = self.rot_a1[k].val();
            self.rot_b2[k].next = self.rot_b1[k].val();
            if self.bc_rot.q.val().get_bit(1) {
                self.rot_a2[k].next = self.rot_a1[(k + 2) % 8].val();
                self.rot_b2[k].next = self.rot_b1[(k + 2) % 8].val();
            }
        }
        for k in 0..8 {
            self.out_a[k].next = 0.into();
            self.out_b[k].next = 0.into();
            if self.bc_valid.q.val() {
                self.out_a[k].next = self.rot_a2[k].val();
                self.out_b[k].next = self.rot_b2[k].val();
                if self.bc_rot.q.val().get_bit(2) {
                    self.out_a[k].next = self.rot_a2[(k + 4) % 8].val();
                    self.out_b[k].next = self.rot_b2[(k + 4) % 8].val();
                }
            }
        }
        for k in 0..8 {
            self.bus_a[k].next = self.out_a[k].val();
            self.bus_b[k].next = self.out_b[k].val();
        }

        // DMA output: RAM dma_sel, a tree on its bits (bit 0 first), zero without a read.
        for j in 0..16 {
            self.dma_t1[j].next = self.subs[2 * j].read_data.val();
            if self.dma_sel.q.val().get_bit(0) {
                self.dma_t1[j].next = self.subs[2 * j + 1].read_data.val();
            }
        }
        for j in 0..8 {
            self.dma_t2[j].next = self.dma_t1[2 * j].val();
            if self.dma_sel.q.val().get_bit(1) {
                self.dma_t2[j].next = self.dma_t1[2 * j + 1].val();
            }
        }
        for j in 0..4 {
            self.dma_t3[j].next = self.dma_t2[2 * j].val();
            if self.dma_sel.q.val().get_bit(2) {
                self.dma_t3[j].next = self.dma_t2[2 * j + 1].val();
            }
        }
        for j in 0..2 {
            self.dma_t4[j].next = self.dma_t3[2 * j].val();
            if self.dma_sel.q.val().get_bit(3) {
                self.dma_t4[j].next = self.dma_t3[2 * j + 1].val();
            }
        }
        self.out_dma.next = 0.into();
        if self.dma_valid.q.val() {
            self.out_dma.next = self.dma_t4[0].val();
            if self.dma_sel.q.val().get_bit(4) {
                self.out_dma.next = self.dma_t4[1].val();
            }
        }
        self.dma_rdata.next = self.out_dma.val();
    }
}

#[cfg(feature = "fault-injection")]
impl FrameBuffer {
    /// The armed [`crate::fault::Fault`]s, after `logic`: what the buggy line would drive.
    fn apply_faults(&mut self) {
        use crate::fault::Fault;
        let wfb = |fb: &Self, set: usize, bank: usize, any_set: bool| {
            fb.wr_en.val()
                & (any_set | (fb.wr_set.val() == (set == 1)))
                & (fb.wr_bank.val() == (bank == 1))
        };
        if self._faults.has(Fault::FbDmaStridesSwapped) {
            // RAM index e % 8 + 16 * bank + 8 * set instead of + 8 * bank + 16 * set.
            let s = self.dma_e.val().index() % 8
                + 16 * self.dma_bank.val() as usize
                + 8 * self.dma_set.val() as usize;
            self.dma_s.next = (s as u64).into();
            self.dma_sel.d.next = self.dma_s.val();
            for i in 0..32 {
                if !wfb(self, i / 16, i / 8 % 2, false) {
                    self.subs[i].write_enable.next = self.dma_write.val() & (i == s);
                }
            }
        }
        if self._faults.has(Fault::FbWriteIgnoresSet) {
            let o = self.wr_o.val().index();
            for i in 0..32 {
                let s = i % 8;
                if !wfb(self, i / 16, i / 8 % 2, true) {
                    continue;
                }
                self.subs[i].write_enable.next = true;
                self.subs[i].write_address.next = if o > s {
                    self.wr_row1.val()
                } else {
                    self.wr_row.val()
                };
                self.subs[i].write_data.next = self.wr_data[(s + 8 - o) % 8].val();
            }
        }
    }
}
