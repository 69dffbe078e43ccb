//! `ZBuffer`: W x H entries of 16-bit depth and 24-bit colour with two read-compare-write
//! ports, a 2-entries-per-cycle clear and a read-back port (docs/architecture.md §4.7: timing,
//! clipping, the depth test). rust-hdl's RAMs have one read and one write port, so the memory
//! is an XOR-banked multi-port memory split into even and odd RAMs, with the last commit kept
//! in forwarding registers; hdl/README.md "Z-buffer" gives the design and its cost.
//! With the `fastclear` extension (architecture.md §4.7, §7) each entry also has an epoch tag,
//! banked like the depth: an entry whose tag is not the current epoch reads as cleared, and a
//! `zclr` advances the epoch in one cycle (every 16th is the full clear, back to epoch 0).
//! With `ztie` each entry also has a 16-bit order key, banked and forwarded like the depth:
//! a request of equal depth wins when its key is smaller than the stored one.

use crate::bits_ext::ZRow;
use crate::ram::SyncRam;
use model::sim::zbuffer::{EPOCH_BITS, EPOCH_MAX};
use rust_hdl::prelude::*;

/// Width of the epoch register and tags (`model::sim::zbuffer::EPOCH_BITS`).
pub const TAG_BITS: usize = EPOCH_BITS as usize;

/// Index of the depth RAM for (parity, read copy).
pub fn d_ram(parity: usize, copy: usize) -> usize {
    2 * parity + copy
}

#[derive(LogicBlock)]
pub struct ZBuffer {
    pub clock: Signal<In, Clock>,

    // ---- requests formed this cycle (from the array's arbitration) ----
    pub in0_valid: Signal<In, Bit>,
    pub in0_x: Signal<In, Bits<16>>,
    pub in0_y: Signal<In, Bits<16>>,
    pub in0_z: Signal<In, Bits<16>>,
    pub in0_colour: Signal<In, Bits<24>>,
    pub in1_valid: Signal<In, Bit>,
    pub in1_x: Signal<In, Bits<16>>,
    pub in1_y: Signal<In, Bits<16>>,
    pub in1_z: Signal<In, Bits<16>>,
    pub in1_colour: Signal<In, Bits<24>>,
    /// `ztie`: the requests' order keys.
    pub in0_key: Signal<In, Bits<16>>,
    pub in1_key: Signal<In, Bits<16>>,

    // ---- clear (zclr) and read-back (zrdz / zrdc) ----
    pub clr_start: Signal<In, Bit>,
    pub clr_colour: Signal<In, Bits<24>>,
    pub clr_busy: Signal<Out, Bit>,
    pub rb_start: Signal<In, Bit>,
    pub rb_addr: Signal<In, Bits<32>>,
    /// The entry at `rb_addr`, the cycle after `rb_start`.
    pub rb_depth: Signal<Out, Bits<16>>,
    pub rb_colour: Signal<Out, Bits<24>>,

    /// A request is latched and not yet committed.
    pub pending: Signal<Out, Bit>,

    // ---- latched requests (the commit stage) ----
    pub req0_valid: DFF<Bit>,
    pub req0_x: DFF<Bits<16>>,
    pub req0_y: DFF<Bits<16>>,
    pub req0_z: DFF<Bits<16>>,
    pub req0_colour: DFF<Bits<24>>,
    pub req0_addr: DFF<Bits<32>>,
    req0_inside: DFF<Bit>,
    pub req1_valid: DFF<Bit>,
    pub req1_x: DFF<Bits<16>>,
    pub req1_y: DFF<Bits<16>>,
    pub req1_z: DFF<Bits<16>>,
    pub req1_colour: DFF<Bits<24>>,
    pub req1_addr: DFF<Bits<32>>,
    req1_inside: DFF<Bit>,
    pub req0_key: DFF<Bits<16>>,
    pub req1_key: DFF<Bits<16>>,

    // ---- forwarding: the raw bank words of the last cycle's writes ----
    fwd0_en: DFF<Bit>,
    fwd0_addr: DFF<Bits<32>>,
    fwd0_d: DFF<Bits<16>>,
    fwd0_c: DFF<Bits<24>>,
    fwd1_en: DFF<Bit>,
    fwd1_addr: DFF<Bits<32>>,
    fwd1_d: DFF<Bits<16>>,
    fwd1_c: DFF<Bits<24>>,

    // ---- clear and read-back state ----
    pub clr_active: DFF<Bit>,
    clr_row: DFF<Bits<24>>,
    clr_value: DFF<Bits<24>>,
    rb_valid: DFF<Bit>,
    rb_parity: DFF<Bit>,
    rb_inside: DFF<Bit>,

    // ---- fastclear: the epoch, the forwarded tag words and the tag banks ----
    pub epoch: DFF<Bits<TAG_BITS>>,
    fwd0_t: DFF<Bits<TAG_BITS>>,
    fwd1_t: DFF<Bits<TAG_BITS>>,
    /// Tag banks, like the depth: `t0[d_ram(parity, copy)]`, `t1[..]` (one word each on the
    /// base machine, where nothing reads them).
    pub t0: Vec<SyncRam<Bits<TAG_BITS>, 24>>,
    pub t1: Vec<SyncRam<Bits<TAG_BITS>, 24>>,
    fast: Constant<Bit>,
    // ---- ztie: the forwarded key words and the key banks (like the tags) ----
    fwd0_k: DFF<Bits<16>>,
    fwd1_k: DFF<Bits<16>>,
    pub k0: Vec<SyncRam<Bits<16>, 24>>,
    pub k1: Vec<SyncRam<Bits<16>, 24>>,
    tie: Constant<Bit>,
    p0_k0: Signal<Local, Bits<16>>,
    p0_k1: Signal<Local, Bits<16>>,
    p1_k0: Signal<Local, Bits<16>>,
    p1_k1: Signal<Local, Bits<16>>,
    skey0: Signal<Local, Bits<16>>,
    skey1: Signal<Local, Bits<16>>,
    new0_k: Signal<Local, Bits<16>>,
    new1_k: Signal<Local, Bits<16>>,
    epoch_max: Constant<Bits<TAG_BITS>>,

    /// Depth banks: `d0[d_ram(parity, copy)]`, `d1[..]`; colour banks by parity.
    pub d0: Vec<SyncRam<Bits<16>, 24>>,
    pub d1: Vec<SyncRam<Bits<16>, 24>>,
    pub c0: Vec<SyncRam<Bits<24>, 24>>,
    pub c1: Vec<SyncRam<Bits<24>, 24>>,

    width: Constant<Bits<16>>,
    height: Constant<Bits<16>>,
    size: Constant<Bits<32>>,
    last_row: Constant<Bits<24>>,

    // ---- fastclear locals: raw tag words per port, liveness, new tag words ----
    p0_t0: Signal<Local, Bits<TAG_BITS>>,
    p0_t1: Signal<Local, Bits<TAG_BITS>>,
    p1_t0: Signal<Local, Bits<TAG_BITS>>,
    p1_t1: Signal<Local, Bits<TAG_BITS>>,
    live0: Signal<Local, Bit>,
    live1: Signal<Local, Bit>,
    new0_t: Signal<Local, Bits<TAG_BITS>>,
    new1_t: Signal<Local, Bits<TAG_BITS>>,
    rb_live: Signal<Local, Bit>,
    full_clear: Signal<Local, Bit>,

    // ---- locals ----
    f0_inside: Signal<Local, Bit>,
    f0_addr: Signal<Local, Bits<32>>,
    f0_row: Signal<Local, Bits<24>>,
    f1_inside: Signal<Local, Bit>,
    f1_addr: Signal<Local, Bits<32>>,
    f1_row: Signal<Local, Bits<24>>,
    rb_row: Signal<Local, Bits<24>>,
    clr_c: Signal<Local, Bits<24>>,
    rb_d: Signal<Local, Bits<16>>,
    rb_c: Signal<Local, Bits<24>>,
    /// Commit: raw bank words at each port's address (after forwarding).
    p0_d0: Signal<Local, Bits<16>>,
    p0_d1: Signal<Local, Bits<16>>,
    p0_c1: Signal<Local, Bits<24>>,
    p1_d0: Signal<Local, Bits<16>>,
    p1_d1: Signal<Local, Bits<16>>,
    p1_c0: Signal<Local, Bits<24>>,
    stored0: Signal<Local, Bits<16>>,
    stored1: Signal<Local, Bits<16>>,
    same: Signal<Local, Bit>,
    /// The writes committed at the end of this cycle, as the ports see them (port 0 then
    /// port 1: on one pixel both are reported, port 1's value is the one kept).
    pub we0: Signal<Local, Bit>,
    pub we1: Signal<Local, Bit>,
    phys0: Signal<Local, Bit>,
    row0: Signal<Local, Bits<24>>,
    row1: Signal<Local, Bits<24>>,
    new0_d: Signal<Local, Bits<16>>,
    new0_c: Signal<Local, Bits<24>>,
    new1_d: Signal<Local, Bits<16>>,
    new1_c: Signal<Local, Bits<24>>,
    /// Simulation only: armed test faults (crate::fault).
    #[cfg(feature = "fault-injection")]
    pub(crate) _faults: crate::fault::FaultSet,
}

impl ZBuffer {
    /// A `width` x `height` Z-buffer of the base machine (both 1 ..=
    /// `ModuleConfig::MAX_Z_SIDE`, checked by [`crate::RtlConfig::validate`]).
    pub fn new(width: usize, height: usize) -> Self {
        Self::with_arch(width, height, &model::arch::Arch::BASE)
    }

    /// [`ZBuffer::new`] for the machine variant `arch` (its `fastclear`).
    pub fn with_arch(width: usize, height: usize, arch: &model::arch::Arch) -> Self {
        let max = model::sim::ModuleConfig::MAX_Z_SIDE as usize;
        let (w, h) = (width.clamp(1, max), height.clamp(1, max));
        let rows = (w * h).div_ceil(2);
        let ram16 = || (0..4).map(|_| SyncRam::new(rows)).collect::<Vec<_>>();
        let ram24 = || (0..2).map(|_| SyncRam::new(rows)).collect::<Vec<_>>();
        let tag_rows = if arch.fastclear { rows } else { 1 };
        let tags = || (0..4).map(|_| SyncRam::new(tag_rows)).collect::<Vec<_>>();
        let key_rows = if arch.ztie { rows } else { 1 };
        let keys = || (0..4).map(|_| SyncRam::new(key_rows)).collect::<Vec<_>>();
        Self {
            in0_key: Default::default(),
            in1_key: Default::default(),
            req0_key: Default::default(),
            req1_key: Default::default(),
            fwd0_k: Default::default(),
            fwd1_k: Default::default(),
            k0: keys(),
            k1: keys(),
            tie: Constant::new(arch.ztie),
            p0_k0: Default::default(),
            p0_k1: Default::default(),
            p1_k0: Default::default(),
            p1_k1: Default::default(),
            skey0: Default::default(),
            skey1: Default::default(),
            new0_k: Default::default(),
            new1_k: Default::default(),
            epoch: Default::default(),
            fwd0_t: Default::default(),
            fwd1_t: Default::default(),
            t0: tags(),
            t1: tags(),
            fast: Constant::new(arch.fastclear),
            epoch_max: Constant::new((EPOCH_MAX as u64).into()),
            p0_t0: Default::default(),
            p0_t1: Default::default(),
            p1_t0: Default::default(),
            p1_t1: Default::default(),
            live0: Default::default(),
            live1: Default::default(),
            new0_t: Default::default(),
            new1_t: Default::default(),
            rb_live: Default::default(),
            full_clear: Default::default(),
            clock: Default::default(),
            in0_valid: Default::default(),
            in0_x: Default::default(),
            in0_y: Default::default(),
            in0_z: Default::default(),
            in0_colour: Default::default(),
            in1_valid: Default::default(),
            in1_x: Default::default(),
            in1_y: Default::default(),
            in1_z: Default::default(),
            in1_colour: Default::default(),
            clr_start: Default::default(),
            clr_colour: Default::default(),
            clr_busy: Default::default(),
            rb_start: Default::default(),
            rb_addr: Default::default(),
            rb_depth: Default::default(),
            rb_colour: Default::default(),
            pending: Default::default(),
            req0_valid: Default::default(),
            req0_x: Default::default(),
            req0_y: Default::default(),
            req0_z: Default::default(),
            req0_colour: Default::default(),
            req0_addr: Default::default(),
            req0_inside: Default::default(),
            req1_valid: Default::default(),
            req1_x: Default::default(),
            req1_y: Default::default(),
            req1_z: Default::default(),
            req1_colour: Default::default(),
            req1_addr: Default::default(),
            req1_inside: Default::default(),
            fwd0_en: Default::default(),
            fwd0_addr: Default::default(),
            fwd0_d: Default::default(),
            fwd0_c: Default::default(),
            fwd1_en: Default::default(),
            fwd1_addr: Default::default(),
            fwd1_d: Default::default(),
            fwd1_c: Default::default(),
            clr_active: Default::default(),
            clr_row: Default::default(),
            clr_value: Default::default(),
            rb_valid: Default::default(),
            rb_parity: Default::default(),
            rb_inside: Default::default(),
            d0: ram16(),
            d1: ram16(),
            c0: ram24(),
            c1: ram24(),
            width: Constant::new((w as u64).into()),
            height: Constant::new((h as u64).into()),
            size: Constant::new(((w * h) as u64).into()),
            last_row: Constant::new(((rows - 1) as u64).into()),
            f0_inside: Default::default(),
            f0_addr: Default::default(),
            f0_row: Default::default(),
            f1_inside: Default::default(),
            f1_addr: Default::default(),
            f1_row: Default::default(),
            rb_row: Default::default(),
            clr_c: Default::default(),
            rb_d: Default::default(),
            rb_c: Default::default(),
            p0_d0: Default::default(),
            p0_d1: Default::default(),
            p0_c1: Default::default(),
            p1_d0: Default::default(),
            p1_d1: Default::default(),
            p1_c0: Default::default(),
            stored0: Default::default(),
            stored1: Default::default(),
            same: Default::default(),
            we0: Default::default(),
            we1: Default::default(),
            phys0: Default::default(),
            row0: Default::default(),
            row1: Default::default(),
            new0_d: Default::default(),
            new0_c: Default::default(),
            new1_d: Default::default(),
            new1_c: Default::default(),
            #[cfg(feature = "fault-injection")]
            _faults: Default::default(),
        }
    }

    pub fn width(&self) -> usize {
        self.width.val().index()
    }
    pub fn height(&self) -> usize {
        self.height.val().index()
    }

    /// Back-door read of entry `addr` (= y * W + x): (depth, colour) as a read sees them
    /// (with `fastclear`, an entry of an older epoch is depth 0 and the clear colour).
    pub fn peek(&self, addr: usize) -> (u16, u32) {
        let (p, row) = (addr % 2, addr / 2);
        if self.fastclear() {
            let t =
                self.t0[d_ram(p, 0)].peek(row).to_u64() ^ self.t1[d_ram(p, 0)].peek(row).to_u64();
            if t != self.epoch.q.val().to_u64() {
                return (0, self.clr_value.q.val().to_u32());
            }
        }
        let d = self.d0[d_ram(p, 0)].peek(row).to_u16() ^ self.d1[d_ram(p, 0)].peek(row).to_u16();
        let c = self.c0[p].peek(row).to_u32() ^ self.c1[p].peek(row).to_u32();
        (d, c)
    }

    /// The machine has the `fastclear` extension.
    pub fn fastclear(&self) -> bool {
        self.fast.val()
    }

    /// The clear registers: (epoch, clear colour).
    pub fn clear_state(&self) -> (u8, u32) {
        (self.epoch.q.val().to_u8(), self.clr_value.q.val().to_u32())
    }
}

impl Default for ZBuffer {
    fn default() -> Self {
        Self::new(64, 64)
    }
}

impl Logic for ZBuffer {
    fn update(&mut self) {
        self.logic();
        #[cfg(feature = "fault-injection")]
        self.apply_faults();
    }
    fn connect(&mut self) {
        ZBuffer::connect(self);
    }
    fn hdl(&self) -> Verilog {
        ZBuffer::hdl(self)
    }
}

impl ZBuffer {
    #[hdl_gen]
    fn logic(&mut self) {
        dff_setup!(
            self,
            clock,
            req0_valid,
            req0_x,
            req0_y,
            req0_z,
            req0_colour,
            req0_addr,
            req0_inside,
            req1_valid,
            req1_x,
            req1_y,
            req1_z,
            req1_colour,
            req1_addr,
            req1_inside,
            fwd0_en,
            fwd0_addr,
            fwd0_d,
            fwd0_c,
            fwd1_en,
            fwd1_addr,
            fwd1_d,
            fwd1_c,
            clr_active,
            clr_row,
            clr_value,
            rb_valid,
            rb_parity,
            rb_inside,
            epoch,
            fwd0_t,
            fwd1_t,
            req0_key,
            req1_key,
            fwd0_k,
            fwd1_k
        );
        for i in 0..4 {
            self.d0[i].clock.next = self.clock.val();
            self.d1[i].clock.next = self.clock.val();
            self.d0[i].write_enable.next = false;
            self.d1[i].write_enable.next = false;
            self.t0[i].clock.next = self.clock.val();
            self.t1[i].clock.next = self.clock.val();
            self.t0[i].write_enable.next = false;
            self.t1[i].write_enable.next = false;
            self.k0[i].clock.next = self.clock.val();
            self.k1[i].clock.next = self.clock.val();
            self.k0[i].write_enable.next = false;
            self.k1[i].write_enable.next = false;
        }
        for i in 0..2 {
            self.c0[i].clock.next = self.clock.val();
            self.c1[i].clock.next = self.clock.val();
            self.c0[i].write_enable.next = false;
            self.c1[i].write_enable.next = false;
        }

        // ================= formation: clip, address, start the reads, latch ==============
        self.f0_inside.next = false;
        self.f0_addr.next = 0.into();
        if self.in0_valid.val() {
            self.f0_inside.next = !self.in0_x.val().get_bit(15)
                & !self.in0_y.val().get_bit(15)
                & (self.in0_x.val() < self.width.val())
                & (self.in0_y.val() < self.height.val());
            self.f0_addr.next =
                (self.in0_y.val() * self.width.val()) + bit_cast::<32, 16>(self.in0_x.val());
        }
        self.f0_row.next = self.f0_addr.val().get_value_z_row();
        self.f1_inside.next = false;
        self.f1_addr.next = 0.into();
        if self.in1_valid.val() {
            self.f1_inside.next = !self.in1_x.val().get_bit(15)
                & !self.in1_y.val().get_bit(15)
                & (self.in1_x.val() < self.width.val())
                & (self.in1_y.val() < self.height.val());
            self.f1_addr.next =
                (self.in1_y.val() * self.width.val()) + bit_cast::<32, 16>(self.in1_x.val());
        }
        self.f1_row.next = self.f1_addr.val().get_value_z_row();
        self.rb_row.next = self.rb_addr.val().get_value_z_row();

        // Read copy r serves port r; colour: port 0 needs C_1, port 1 needs C_0.
        // Read-back takes copy 0 and both colour banks (no requests are in flight then).
        for p in 0..2 {
            self.d0[2 * p].read_address.next = self.f0_row.val();
            self.d1[2 * p].read_address.next = self.f0_row.val();
            self.d0[2 * p + 1].read_address.next = self.f1_row.val();
            self.d1[2 * p + 1].read_address.next = self.f1_row.val();
            self.t0[2 * p].read_address.next = self.f0_row.val();
            self.t1[2 * p].read_address.next = self.f0_row.val();
            self.t0[2 * p + 1].read_address.next = self.f1_row.val();
            self.t1[2 * p + 1].read_address.next = self.f1_row.val();
            self.k0[2 * p].read_address.next = self.f0_row.val();
            self.k1[2 * p].read_address.next = self.f0_row.val();
            self.k0[2 * p + 1].read_address.next = self.f1_row.val();
            self.k1[2 * p + 1].read_address.next = self.f1_row.val();
            self.c1[p].read_address.next = self.f0_row.val();
            self.c0[p].read_address.next = self.f1_row.val();
            if self.rb_start.val() {
                self.d0[2 * p].read_address.next = self.rb_row.val();
                self.d1[2 * p].read_address.next = self.rb_row.val();
                self.t0[2 * p].read_address.next = self.rb_row.val();
                self.t1[2 * p].read_address.next = self.rb_row.val();
                self.c0[p].read_address.next = self.rb_row.val();
                self.c1[p].read_address.next = self.rb_row.val();
            }
        }
        self.req0_valid.d.next = self.in0_valid.val();
        self.req0_x.d.next = self.in0_x.val();
        self.req0_y.d.next = self.in0_y.val();
        self.req0_z.d.next = self.in0_z.val();
        self.req0_colour.d.next = self.in0_colour.val();
        self.req0_addr.d.next = self.f0_addr.val();
        self.req0_inside.d.next = self.f0_inside.val();
        self.req1_valid.d.next = self.in1_valid.val();
        self.req1_x.d.next = self.in1_x.val();
        self.req1_y.d.next = self.in1_y.val();
        self.req1_z.d.next = self.in1_z.val();
        self.req1_colour.d.next = self.in1_colour.val();
        self.req1_addr.d.next = self.f1_addr.val();
        self.req1_inside.d.next = self.f1_inside.val();
        self.req0_key.d.next = self.in0_key.val();
        self.req1_key.d.next = self.in1_key.val();
        self.pending.next = self.req0_valid.q.val() | self.req1_valid.q.val();

        // ================= commit: compare with forwarding, write ========================
        self.p0_d0.next = 0.into();
        self.p0_d1.next = 0.into();
        self.p0_c1.next = 0.into();
        self.p1_d0.next = 0.into();
        self.p1_d1.next = 0.into();
        self.p1_c0.next = 0.into();
        self.p0_t0.next = 0.into();
        self.p0_t1.next = 0.into();
        self.p1_t0.next = 0.into();
        self.p1_t1.next = 0.into();
        self.live0.next = true;
        self.live1.next = true;
        self.new0_t.next = 0.into();
        self.new1_t.next = 0.into();
        self.p0_k0.next = 0.into();
        self.p0_k1.next = 0.into();
        self.p1_k0.next = 0.into();
        self.p1_k1.next = 0.into();
        self.skey0.next = 0.into();
        self.skey1.next = 0.into();
        self.new0_k.next = 0.into();
        self.new1_k.next = 0.into();
        self.stored0.next = 0.into();
        self.stored1.next = 0.into();
        self.same.next = false;
        self.we0.next = false;
        self.we1.next = false;
        self.phys0.next = false;
        self.row0.next = self.req0_addr.q.val().get_value_z_row();
        self.row1.next = self.req1_addr.q.val().get_value_z_row();
        self.new0_d.next = 0.into();
        self.new0_c.next = 0.into();
        self.new1_d.next = 0.into();
        self.new1_c.next = 0.into();
        if self.req0_valid.q.val() | self.req1_valid.q.val() {
            // RAM words at each port's address: copy = port, RAM = parity of the address.
            if self.req0_addr.q.val().get_bit(0) {
                self.p0_d0.next = self.d0[2].read_data.val();
                self.p0_d1.next = self.d1[2].read_data.val();
                self.p0_c1.next = self.c1[1].read_data.val();
                self.p0_t0.next = self.t0[2].read_data.val();
                self.p0_t1.next = self.t1[2].read_data.val();
                self.p0_k0.next = self.k0[2].read_data.val();
                self.p0_k1.next = self.k1[2].read_data.val();
            } else {
                self.p0_d0.next = self.d0[0].read_data.val();
                self.p0_d1.next = self.d1[0].read_data.val();
                self.p0_c1.next = self.c1[0].read_data.val();
                self.p0_t0.next = self.t0[0].read_data.val();
                self.p0_t1.next = self.t1[0].read_data.val();
                self.p0_k0.next = self.k0[0].read_data.val();
                self.p0_k1.next = self.k1[0].read_data.val();
            }
            if self.req1_addr.q.val().get_bit(0) {
                self.p1_d0.next = self.d0[3].read_data.val();
                self.p1_d1.next = self.d1[3].read_data.val();
                self.p1_c0.next = self.c0[1].read_data.val();
                self.p1_t0.next = self.t0[3].read_data.val();
                self.p1_t1.next = self.t1[3].read_data.val();
                self.p1_k0.next = self.k0[3].read_data.val();
                self.p1_k1.next = self.k1[3].read_data.val();
            } else {
                self.p1_d0.next = self.d0[1].read_data.val();
                self.p1_d1.next = self.d1[1].read_data.val();
                self.p1_c0.next = self.c0[0].read_data.val();
                self.p1_t0.next = self.t0[1].read_data.val();
                self.p1_t1.next = self.t1[1].read_data.val();
                self.p1_k0.next = self.k0[1].read_data.val();
                self.p1_k1.next = self.k1[1].read_data.val();
            }
            // Forward the last cycle's writes (not yet visible to this cycle's reads).
            if self.fwd0_en.q.val() & (self.fwd0_addr.q.val() == self.req0_addr.q.val()) {
                self.p0_d0.next = self.fwd0_d.q.val();
                self.p0_t0.next = self.fwd0_t.q.val();
                self.p0_k0.next = self.fwd0_k.q.val();
            }
            if self.fwd1_en.q.val() & (self.fwd1_addr.q.val() == self.req0_addr.q.val()) {
                self.p0_d1.next = self.fwd1_d.q.val();
                self.p0_c1.next = self.fwd1_c.q.val();
                self.p0_t1.next = self.fwd1_t.q.val();
                self.p0_k1.next = self.fwd1_k.q.val();
            }
            if self.fwd0_en.q.val() & (self.fwd0_addr.q.val() == self.req1_addr.q.val()) {
                self.p1_d0.next = self.fwd0_d.q.val();
                self.p1_c0.next = self.fwd0_c.q.val();
                self.p1_t0.next = self.fwd0_t.q.val();
                self.p1_k0.next = self.fwd0_k.q.val();
            }
            if self.fwd1_en.q.val() & (self.fwd1_addr.q.val() == self.req1_addr.q.val()) {
                self.p1_d1.next = self.fwd1_d.q.val();
                self.p1_t1.next = self.fwd1_t.q.val();
                self.p1_k1.next = self.fwd1_k.q.val();
            }
            self.stored0.next = self.p0_d0.val() ^ self.p0_d1.val();
            self.stored1.next = self.p1_d0.val() ^ self.p1_d1.val();
            self.skey0.next = self.p0_k0.val() ^ self.p0_k1.val();
            self.skey1.next = self.p1_k0.val() ^ self.p1_k1.val();
            // fastclear: an entry of an older epoch holds depth 0 (the clear).
            if self.fast.val() {
                self.live0.next = (self.p0_t0.val() ^ self.p0_t1.val()) == self.epoch.q.val();
                self.live1.next = (self.p1_t0.val() ^ self.p1_t1.val()) == self.epoch.q.val();
                if !self.live0.val() {
                    self.stored0.next = 0.into();
                    self.skey0.next = 0.into();
                }
                if !self.live1.val() {
                    self.stored1.next = 0.into();
                    self.skey1.next = 0.into();
                }
            }

            // Port 0 first; port 1 sees port 0's result on the same pixel.
            self.we0.next = self.req0_valid.q.val()
                & self.req0_inside.q.val()
                & ((self.req0_z.q.val() > self.stored0.val())
                    | (self.tie.val()
                        & (self.req0_z.q.val() == self.stored0.val())
                        & (self.req0_key.q.val() < self.skey0.val())));
            self.same.next = self.req0_valid.q.val()
                & self.req1_valid.q.val()
                & (self.req0_addr.q.val() == self.req1_addr.q.val());
            if self.we0.val() & self.same.val() {
                self.stored1.next = self.req0_z.q.val();
                self.skey1.next = self.req0_key.q.val();
            }
            self.we1.next = self.req1_valid.q.val()
                & self.req1_inside.q.val()
                & ((self.req1_z.q.val() > self.stored1.val())
                    | (self.tie.val()
                        & (self.req1_z.q.val() == self.stored1.val())
                        & (self.req1_key.q.val() < self.skey1.val())));
            // Both on one pixel: only port 1's (final) value goes to the RAMs.
            self.phys0.next = self.we0.val() & !(self.we1.val() & self.same.val());
            self.new0_d.next = self.req0_z.q.val() ^ self.p0_d1.val();
            self.new0_c.next = self.req0_colour.q.val() ^ self.p0_c1.val();
            self.new1_d.next = self.req1_z.q.val() ^ self.p1_d0.val();
            self.new1_c.next = self.req1_colour.q.val() ^ self.p1_c0.val();
            self.new0_t.next = self.epoch.q.val() ^ self.p0_t1.val();
            self.new1_t.next = self.epoch.q.val() ^ self.p1_t0.val();
            self.new0_k.next = self.req0_key.q.val() ^ self.p0_k1.val();
            self.new1_k.next = self.req1_key.q.val() ^ self.p1_k0.val();
        }
        self.fwd0_en.d.next = self.phys0.val();
        self.fwd0_addr.d.next = self.req0_addr.q.val();
        self.fwd0_d.d.next = self.new0_d.val();
        self.fwd0_c.d.next = self.new0_c.val();
        self.fwd1_en.d.next = self.we1.val();
        self.fwd1_addr.d.next = self.req1_addr.q.val();
        self.fwd1_d.d.next = self.new1_d.val();
        self.fwd1_c.d.next = self.new1_c.val();
        self.fwd0_t.d.next = self.new0_t.val();
        self.fwd1_t.d.next = self.new1_t.val();
        self.fwd0_k.d.next = self.new0_k.val();
        self.fwd1_k.d.next = self.new1_k.val();
        for p in 0..2 {
            for c in 0..2 {
                self.d0[2 * p + c].write_address.next = self.row0.val();
                self.d0[2 * p + c].write_data.next = self.new0_d.val();
                self.d1[2 * p + c].write_address.next = self.row1.val();
                self.d1[2 * p + c].write_data.next = self.new1_d.val();
                self.t0[2 * p + c].write_address.next = self.row0.val();
                self.t0[2 * p + c].write_data.next = self.new0_t.val();
                self.t1[2 * p + c].write_address.next = self.row1.val();
                self.t1[2 * p + c].write_data.next = self.new1_t.val();
                self.k0[2 * p + c].write_address.next = self.row0.val();
                self.k0[2 * p + c].write_data.next = self.new0_k.val();
                self.k1[2 * p + c].write_address.next = self.row1.val();
                self.k1[2 * p + c].write_data.next = self.new1_k.val();
            }
            self.c0[p].write_address.next = self.row0.val();
            self.c0[p].write_data.next = self.new0_c.val();
            self.c1[p].write_address.next = self.row1.val();
            self.c1[p].write_data.next = self.new1_c.val();
        }
        if self.phys0.val() {
            if self.req0_addr.q.val().get_bit(0) {
                self.d0[2].write_enable.next = true;
                self.d0[3].write_enable.next = true;
                self.c0[1].write_enable.next = true;
                self.t0[2].write_enable.next = self.fast.val();
                self.t0[3].write_enable.next = self.fast.val();
                self.k0[2].write_enable.next = self.tie.val();
                self.k0[3].write_enable.next = self.tie.val();
            } else {
                self.d0[0].write_enable.next = true;
                self.d0[1].write_enable.next = true;
                self.c0[0].write_enable.next = true;
                self.t0[0].write_enable.next = self.fast.val();
                self.t0[1].write_enable.next = self.fast.val();
                self.k0[0].write_enable.next = self.tie.val();
                self.k0[1].write_enable.next = self.tie.val();
            }
        }
        if self.we1.val() {
            if self.req1_addr.q.val().get_bit(0) {
                self.d1[2].write_enable.next = true;
                self.d1[3].write_enable.next = true;
                self.c1[1].write_enable.next = true;
                self.t1[2].write_enable.next = self.fast.val();
                self.t1[3].write_enable.next = self.fast.val();
                self.k1[2].write_enable.next = self.tie.val();
                self.k1[3].write_enable.next = self.tie.val();
            } else {
                self.d1[0].write_enable.next = true;
                self.d1[1].write_enable.next = true;
                self.c1[0].write_enable.next = true;
                self.t1[0].write_enable.next = self.fast.val();
                self.t1[1].write_enable.next = self.fast.val();
                self.k1[0].write_enable.next = self.tie.val();
                self.k1[1].write_enable.next = self.tie.val();
            }
        }

        // ================= clear: row i of every RAM in cycle t+i =========================
        // `clr_row` is 0 when idle, so the issue cycle clears row 0 (entries 0 and 1).
        // fastclear: the epoch advances instead, but from the last epoch (the full clear).
        self.clr_busy.next = self.clr_active.q.val();
        self.clr_c.next = self.clr_value.q.val();
        self.full_clear.next = self.clr_start.val();
        if self.clr_start.val() {
            self.clr_c.next = self.clr_colour.val();
            self.clr_value.d.next = self.clr_colour.val();
            if self.fast.val() & (self.epoch.q.val() != self.epoch_max.val()) {
                self.epoch.d.next = self.epoch.q.val() + 1;
                self.full_clear.next = false;
            }
        }
        if self.full_clear.val() | self.clr_active.q.val() {
            for i in 0..4 {
                self.d0[i].write_enable.next = true;
                self.d1[i].write_enable.next = true;
                self.d0[i].write_address.next = self.clr_row.q.val();
                self.d1[i].write_address.next = self.clr_row.q.val();
                self.d0[i].write_data.next = 0.into();
                self.d1[i].write_data.next = 0.into();
                self.t0[i].write_enable.next = self.fast.val();
                self.t1[i].write_enable.next = self.fast.val();
                self.t0[i].write_address.next = self.clr_row.q.val();
                self.t1[i].write_address.next = self.clr_row.q.val();
                self.t0[i].write_data.next = 0.into();
                self.t1[i].write_data.next = 0.into();
                self.k0[i].write_enable.next = self.tie.val();
                self.k1[i].write_enable.next = self.tie.val();
                self.k0[i].write_address.next = self.clr_row.q.val();
                self.k1[i].write_address.next = self.clr_row.q.val();
                self.k0[i].write_data.next = 0.into();
                self.k1[i].write_data.next = 0.into();
            }
            for i in 0..2 {
                self.c0[i].write_enable.next = true;
                self.c1[i].write_enable.next = true;
                self.c0[i].write_address.next = self.clr_row.q.val();
                self.c1[i].write_address.next = self.clr_row.q.val();
                self.c0[i].write_data.next = self.clr_c.val();
                self.c1[i].write_data.next = 0.into();
            }
            self.fwd0_en.d.next = false;
            self.fwd1_en.d.next = false;
            if self.clr_row.q.val() == self.last_row.val() {
                self.clr_active.d.next = false;
                self.clr_row.d.next = 0.into();
                // fastclear: the full clear ends at epoch 0 (it ran at the last epoch).
                self.epoch.d.next = 0.into();
            } else {
                self.clr_active.d.next = true;
                self.clr_row.d.next = self.clr_row.q.val() + 1;
            }
        }

        // ================= read-back: the entry, the cycle after rb_start =================
        self.rb_valid.d.next = self.rb_start.val();
        self.rb_parity.d.next = self.rb_addr.val().get_bit(0);
        self.rb_inside.d.next = self.rb_addr.val() < self.size.val();
        self.rb_d.next = 0.into();
        self.rb_c.next = 0.into();
        self.rb_live.next = true;
        if self.rb_valid.q.val() & self.rb_inside.q.val() {
            if self.rb_parity.q.val() {
                self.rb_d.next = self.d0[2].read_data.val() ^ self.d1[2].read_data.val();
                self.rb_c.next = self.c0[1].read_data.val() ^ self.c1[1].read_data.val();
                self.rb_live.next =
                    (self.t0[2].read_data.val() ^ self.t1[2].read_data.val()) == self.epoch.q.val();
            } else {
                self.rb_d.next = self.d0[0].read_data.val() ^ self.d1[0].read_data.val();
                self.rb_c.next = self.c0[0].read_data.val() ^ self.c1[0].read_data.val();
                self.rb_live.next =
                    (self.t0[0].read_data.val() ^ self.t1[0].read_data.val()) == self.epoch.q.val();
            }
            if self.fast.val() & !self.rb_live.val() {
                self.rb_d.next = 0.into();
                self.rb_c.next = self.clr_value.q.val();
            }
        }
        // Outputs once per evaluation (see RcCell's docs).
        self.rb_depth.next = self.rb_d.val();
        self.rb_colour.next = self.rb_c.val();
    }
}

#[cfg(feature = "fault-injection")]
impl ZBuffer {
    /// The armed [`crate::fault::Fault`]s, after `logic`: what the buggy line would drive.
    fn apply_faults(&mut self) {
        use crate::fault::Fault;
        if self._faults.is_empty() {
            return;
        }
        let clearing = self.clr_start.val() | self.clr_active.q.val();
        let requests = self.req0_valid.q.val() | self.req1_valid.q.val();
        if self._faults.has(Fault::ZCompareGe) && requests && !clearing {
            self.commit_port0_ge();
        }
        if self._faults.has(Fault::ZForwardPort1Dropped) {
            self.fwd1_en.d.next = false;
        }
        if self._faults.has(Fault::ZclrShort)
            && clearing
            && (self.clr_row.q.val() + 1 == self.last_row.val())
        {
            self.clr_active.d.next = false;
            self.clr_row.d.next = 0.into();
        }
    }

    /// The commit decisions of `logic` with port 0's test `z >= stored`.
    fn commit_port0_ge(&mut self) {
        let z0 = self.req0_z.q.val();
        let we0 = self.req0_valid.q.val() & self.req0_inside.q.val() & (z0 >= self.stored0.val());
        let same = self.same.val();
        let mut stored1 = self.p1_d0.val() ^ self.p1_d1.val();
        if we0 & same {
            stored1 = z0;
        }
        let we1 =
            self.req1_valid.q.val() & self.req1_inside.q.val() & (self.req1_z.q.val() > stored1);
        let phys0 = we0 & !(we1 & same);
        self.stored1.next = stored1;
        self.we0.next = we0;
        self.we1.next = we1;
        self.phys0.next = phys0;
        self.fwd0_en.d.next = phys0;
        self.fwd1_en.d.next = we1;
        let p0 = self.req0_addr.q.val().get_bit(0) as usize;
        let p1 = self.req1_addr.q.val().get_bit(0) as usize;
        for c in 0..2 {
            self.d0[d_ram(p0, c)].write_enable.next = phys0;
            self.d1[d_ram(p1, c)].write_enable.next = we1;
        }
        self.c0[p0].write_enable.next = phys0;
        self.c1[p1].write_enable.next = we1;
    }
}
