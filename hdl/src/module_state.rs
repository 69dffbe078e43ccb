//! The architectural state of a [`ReconfigurableModule`] read back as the model's types
//! (`model::sim::state`), wherever the module sits: alone under [`crate::harness::RtlModule`]
//! or inside [`crate::morpho_system::MorphoSystem`] under
//! [`crate::system_harness::RtlSystem`]. Reads the current values: after a rising edge, the
//! state at the start of the next cycle.

use crate::rc_cell::RcCell;
use crate::reconfigurable_module::ReconfigurableModule;
use model::sim::state::{CellState, DmaKind, DmaState, Status, ZCycle, ZRequest, ZState, ZWrite};
use model::sim::wave::Snapshot;

impl ReconfigurableModule {
    /// Cell `8 * row + col`.
    pub fn cell_state(&self, i: usize) -> CellState {
        self.array.cells[i % 64].cell_state()
    }

    pub fn dma_state(&self) -> DmaState {
        let d = &self.dma;
        let code = d.kind.q.val().to_u64();
        let kind = [DmaKind::Ldctx, DmaKind::Ldfb, DmaKind::Stfb]
            .into_iter()
            .find(|k| crate::dma::kind_code(*k) == code)
            .unwrap_or_default();
        let remaining = d.remaining.q.val().to_u32();
        DmaState {
            busy: remaining != 0,
            kind,
            fb_set: d.set.q.val() as u8,
            remaining,
        }
    }

    /// The outputs as they stand (after an edge: the registered ones the stall rules read).
    pub fn status_outputs(&self) -> Status {
        Status {
            dma_busy: self.dma_busy.val(),
            dma_set: self.dma_set.val() as u8,
            dma_is_fb: self.dma_is_fb.val(),
            array_busy: self.array_busy.val(),
            zclr_busy: self.zclr_busy.val(),
            rd_data: self.rd_data.val().to_u32(),
            mem_addr: self.mem_addr.val().to_u32(),
            mem_we: self.mem_we.val(),
            mem_wdata: self.mem_wdata.val().to_u32(),
        }
    }

    /// The Z requests latched for commit in the current cycle.
    pub fn z_requests(&self) -> [Option<ZRequest>; 2] {
        let z = &self.zbuf;
        let req = |v: bool, x: u16, y: u16, zz: u16, c: u32, key: u16| {
            v.then_some(ZRequest {
                x,
                y,
                z: zz,
                colour: c,
                key,
            })
        };
        [
            req(
                z.req0_valid.q.val(),
                z.req0_x.q.val().to_u16(),
                z.req0_y.q.val().to_u16(),
                z.req0_z.q.val().to_u16(),
                z.req0_colour.q.val().to_u32(),
                z.req0_key.q.val().to_u16(),
            ),
            req(
                z.req1_valid.q.val(),
                z.req1_x.q.val().to_u16(),
                z.req1_y.q.val().to_u16(),
                z.req1_z.q.val().to_u16(),
                z.req1_colour.q.val().to_u32(),
                z.req1_key.q.val().to_u16(),
            ),
        ]
    }

    /// The Z-buffer's clear registers: the `fastclear` epoch and the clear colour.
    pub fn z_state(&self) -> ZState {
        let (epoch, clear_colour) = self.zbuf.clear_state();
        ZState {
            epoch,
            clear_colour,
        }
    }

    /// What the Z-buffer does in the current cycle (read with the clock low, before the
    /// edge): the latched requests and the writes it commits at the edge.
    pub fn z_activity(&self) -> ZCycle {
        let z = &self.zbuf;
        let [r0, r1] = self.z_requests();
        let w = |en: bool, addr: u32, r: Option<ZRequest>| match (en, r) {
            (true, Some(r)) => Some(ZWrite {
                addr,
                depth: r.z,
                colour: r.colour,
                key: r.key,
            }),
            _ => None,
        };
        ZCycle {
            req: [r0, r1],
            writes: [
                w(z.we0.val(), z.req0_addr.q.val().to_u32(), r0),
                w(z.we1.val(), z.req1_addr.q.val().to_u32(), r1),
            ],
        }
    }
}

impl Snapshot for ReconfigurableModule {
    fn cell(&self, i: usize) -> CellState {
        self.cell_state(i)
    }
    fn dma(&self) -> DmaState {
        self.dma_state()
    }
    fn z_pending(&self) -> [Option<ZRequest>; 2] {
        self.z_requests()
    }
    fn z_state(&self) -> ZState {
        ReconfigurableModule::z_state(self)
    }
    fn status(&self) -> Status {
        self.status_outputs()
    }
}

impl RcCell {
    /// The cell's architectural state.
    pub fn cell_state(&self) -> CellState {
        let mut regs = [0u16; 16];
        for (r, d) in regs.iter_mut().zip(&self.regs) {
            *r = d.q.val().to_u16();
        }
        CellState {
            regs,
            out: self.out_reg.q.val().to_u32(),
            z: self.flag_z.q.val(),
            n: self.flag_n.q.val(),
            awake: !self.asleep.q.val(),
            tag: self.tag.q.val().to_u8(),
            ctx: self.ctx.q.val().to_u32(),
            fba: self.fba.q.val().to_u16(),
            fbb: self.fbb.q.val().to_u16(),
            dir: self.dir.q.val(),
            key: self.key.q.val().to_u16(),
        }
    }
}
