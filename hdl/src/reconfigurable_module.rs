//! `ReconfigurableModule`: everything of MorphoSys except TinyRISC, behind the command bus
//! and status of docs/architecture.md §4.1: the command decoder, the broadcast pipeline
//! (§4.2: an `sbcb`/`dbcb`'s CM words and targeting are held in `fbp_*` registers for the
//! cycle the FB data takes; `wfb` is held one cycle, then writes the line's OUTs), and the
//! status. Status comes from registers except `rd_data` for `rcrisc`/`rcawk`, combinational
//! in the issue cycle; `mem_re` (not in §4.1) says the DMA consumes `mem_rdata` this cycle.
//!
//! ```text
//!  cmd_* ──> CommandDecoder ──┬──> ContextMemory (read) ──> 8 words ──┬──────────> RcArray
//!                             │                          sbcb/dbcb: held 1 cycle ─┘   │ ▲
//!                             ├──> FrameBuffer (broadcast read) ──> 2 x 8 entries ────┘ │
//!                             ├──> Dma <──> mem_*,  Dma ──> CM write, FB port           │
//!                             ├──> wfb: held 1 cycle, then line OUTs ──> FB write <─────┤
//!                             ├──> rcrisc / rcawk ──> rd_data (same cycle) <────────────┤
//!                             └──> ZBuffer (clear, read-back) <── 2 arbitrated requests ┘
//! ```

use crate::context_memory::ContextMemory;
use crate::decode::{CommandDecoder, DistSel, MopCode};
use crate::dma::Dma;
use crate::frame_buffer::FrameBuffer;
use crate::rc_array::RcArray;
use crate::zbuffer::ZBuffer;
use crate::RtlConfig;
use rust_hdl::prelude::*;

#[derive(LogicBlock)]
pub struct ReconfigurableModule {
    pub clock: Signal<In, Clock>,

    // ---- command bus (§4.1) ----
    pub cmd_valid: Signal<In, Bit>,
    pub cmd_instr: Signal<In, Bits<32>>,
    pub cmd_rs: Signal<In, Bits<32>>,
    pub cmd_rt: Signal<In, Bits<32>>,

    // ---- status ----
    pub dma_busy: Signal<Out, Bit>,
    pub dma_set: Signal<Out, Bit>,
    pub dma_is_fb: Signal<Out, Bit>,
    pub array_busy: Signal<Out, Bit>,
    pub zclr_busy: Signal<Out, Bit>,
    pub rd_data: Signal<Out, Bits<32>>,

    // ---- external memory (served combinationally by the testbench) ----
    pub mem_addr: Signal<Out, Bits<32>>,
    pub mem_re: Signal<Out, Bit>,
    pub mem_we: Signal<Out, Bit>,
    pub mem_wdata: Signal<Out, Bits<32>>,
    pub mem_rdata: Signal<In, Bits<32>>,

    // ---- blocks ----
    pub dec: CommandDecoder,
    pub cm: ContextMemory,
    pub fb: FrameBuffer,
    pub dma: Dma,
    pub array: RcArray,
    pub zbuf: ZBuffer,

    // ---- pipeline registers ----
    /// A context reached the cells at the end of the last cycle: it executes now.
    pub exec: DFF<Bit>,
    /// An FB broadcast read the FB last cycle and delivers now: lines, words, buses.
    pub fbp_valid: DFF<Bit>,
    fbp_dir: DFF<Bit>,
    fbp_mask: DFF<Bits<8>>,
    fbp_ctx: [DFF<Bits<32>>; 8],
    fbp_per_line: DFF<Bit>,
    fbp_per_pos: DFF<Bit>,
    fbp_a_en: DFF<Bit>,
    fbp_b_en: DFF<Bit>,
    /// A wfb/wfbi issued last cycle writes now.
    wfp_valid: DFF<Bit>,
    wfp_line: DFF<Bits<3>>,
    wfp_dir: DFF<Bit>,
    wfp_set: DFF<Bit>,
    wfp_bank: DFF<Bit>,
    wfp_addr: DFF<Bits<11>>,
    /// A zrdz (colour = 0) / zrdc (colour = 1) issued last cycle answers now.
    zrd_valid: DFF<Bit>,
    zrd_colour: DFF<Bit>,

    // ---- locals ----
    is_cbcast: Signal<Local, Bit>,
    /// sbcb or dbcb, and dbcb alone.
    is_fbbc: Signal<Local, Bit>,
    is_dbcb: Signal<Local, Bit>,
    is_wfb: Signal<Local, Bit>,
    is_rcrisc: Signal<Local, Bit>,
    is_rcawk: Signal<Local, Bit>,
    is_zrd: Signal<Local, Bit>,
    is_zclr: Signal<Local, Bit>,
    per_line: Signal<Local, Bit>,
    per_pos: Signal<Local, Bit>,
    is_ldctx: Signal<Local, Bit>,
    is_ldfb: Signal<Local, Bit>,
    is_stfb: Signal<Local, Bit>,
    rd: Signal<Local, Bits<32>>,
    line_en: [Signal<Local, Bit>; 8],
    mask_now: Signal<Local, Bits<8>>,
    sel_cell: Signal<Local, Bits<6>>,

    /// Simulation only: the evaluation shortcuts are on ([`RtlConfig::eval_shortcuts`]).
    _shortcut: bool,
}

impl ReconfigurableModule {
    /// The module for a configuration (see [`RtlConfig::validate`]).
    pub fn new(cfg: &RtlConfig) -> Self {
        let mut m = Self {
            clock: Default::default(),
            cmd_valid: Default::default(),
            cmd_instr: Default::default(),
            cmd_rs: Default::default(),
            cmd_rt: Default::default(),
            dma_busy: Default::default(),
            dma_set: Default::default(),
            dma_is_fb: Default::default(),
            array_busy: Default::default(),
            zclr_busy: Default::default(),
            rd_data: Default::default(),
            mem_addr: Default::default(),
            mem_re: Default::default(),
            mem_we: Default::default(),
            mem_wdata: Default::default(),
            mem_rdata: Default::default(),
            dec: Default::default(),
            cm: Default::default(),
            fb: FrameBuffer::new(cfg.fb_depth),
            dma: Dma::new(cfg.fb_depth),
            array: RcArray::with_ztie(cfg.arch.ztie),
            zbuf: ZBuffer::with_arch(cfg.zbuf_width, cfg.zbuf_height, &cfg.arch),
            exec: Default::default(),
            fbp_valid: Default::default(),
            fbp_dir: Default::default(),
            fbp_mask: Default::default(),
            fbp_ctx: Default::default(),
            fbp_per_line: Default::default(),
            fbp_per_pos: Default::default(),
            fbp_a_en: Default::default(),
            fbp_b_en: Default::default(),
            wfp_valid: Default::default(),
            wfp_line: Default::default(),
            wfp_dir: Default::default(),
            wfp_set: Default::default(),
            wfp_bank: Default::default(),
            wfp_addr: Default::default(),
            zrd_valid: Default::default(),
            zrd_colour: Default::default(),
            is_cbcast: Default::default(),
            is_fbbc: Default::default(),
            is_dbcb: Default::default(),
            is_wfb: Default::default(),
            is_rcrisc: Default::default(),
            is_rcawk: Default::default(),
            is_zrd: Default::default(),
            is_zclr: Default::default(),
            per_line: Default::default(),
            per_pos: Default::default(),
            is_ldctx: Default::default(),
            is_ldfb: Default::default(),
            is_stfb: Default::default(),
            rd: Default::default(),
            line_en: Default::default(),
            mask_now: Default::default(),
            sel_cell: Default::default(),
            _shortcut: true,
        };
        m.set_eval_shortcuts(cfg.eval_shortcuts);
        m
    }

    /// Turns the evaluation shortcuts of the module, the array and every cell on or off
    /// (simulation only: none changes a value or the Verilog; off, every block evaluates in
    /// every settle iteration).
    pub fn set_eval_shortcuts(&mut self, on: bool) {
        self._shortcut = on;
        self.array.set_eval_shortcuts(on);
    }

    /// Are the evaluation shortcuts on (in every block that has some)?
    pub fn eval_shortcuts(&self) -> bool {
        self._shortcut && self.array.eval_shortcuts()
    }
}

impl Default for ReconfigurableModule {
    fn default() -> Self {
        Self::new(&RtlConfig::default())
    }
}

impl Logic for ReconfigurableModule {
    /// Simulation only (the Verilog is that of [`ReconfigurableModule::logic`]): with the
    /// shortcuts on, the clock takes its new value at once in every flip-flop and block it
    /// drives, so an edge reaches them in the iteration it reaches the module.
    fn update(&mut self) {
        self.logic();
        if self._shortcut && self.clock.changed {
            self.commit_clock_tree();
        }
    }
    fn connect(&mut self) {
        ReconfigurableModule::connect(self);
    }
    fn hdl(&self) -> Verilog {
        ReconfigurableModule::hdl(self)
    }
}

impl ReconfigurableModule {
    /// The clock inputs `logic` writes, committed now. One left out of this list (a new
    /// flip-flop) still works: it takes the edge one iteration later, as it would with the
    /// shortcuts off.
    fn commit_clock_tree(&mut self) {
        self.exec.clock.update_all();
        self.fbp_valid.clock.update_all();
        self.fbp_dir.clock.update_all();
        self.fbp_mask.clock.update_all();
        self.fbp_per_line.clock.update_all();
        self.fbp_per_pos.clock.update_all();
        self.fbp_a_en.clock.update_all();
        self.fbp_b_en.clock.update_all();
        self.wfp_valid.clock.update_all();
        self.wfp_line.clock.update_all();
        self.wfp_dir.clock.update_all();
        self.wfp_set.clock.update_all();
        self.wfp_bank.clock.update_all();
        self.wfp_addr.clock.update_all();
        self.zrd_valid.clock.update_all();
        self.zrd_colour.clock.update_all();
        for f in self.fbp_ctx.iter_mut() {
            f.clock.update_all();
        }
        self.cm.clock.update_all();
        self.fb.clock.update_all();
        self.dma.clock.update_all();
        self.array.clock.update_all();
        self.zbuf.clock.update_all();
    }

    #[hdl_gen]
    fn logic(&mut self) {
        dff_setup!(
            self,
            clock,
            exec,
            fbp_valid,
            fbp_dir,
            fbp_mask,
            fbp_per_line,
            fbp_per_pos,
            fbp_a_en,
            fbp_b_en,
            wfp_valid,
            wfp_line,
            wfp_dir,
            wfp_set,
            wfp_bank,
            wfp_addr,
            zrd_valid,
            zrd_colour
        );
        for l in 0..8 {
            self.fbp_ctx[l].clock.next = self.clock.val();
            self.fbp_ctx[l].d.next = self.fbp_ctx[l].q.val();
        }
        self.cm.clock.next = self.clock.val();
        self.fb.clock.next = self.clock.val();
        self.dma.clock.next = self.clock.val();
        self.array.clock.next = self.clock.val();
        self.zbuf.clock.next = self.clock.val();

        // ---- decode: which command is on the bus this cycle ----
        self.dec.word.next = self.cmd_instr.val();
        self.is_cbcast.next = false;
        self.is_fbbc.next = false;
        self.is_dbcb.next = false;
        self.is_wfb.next = false;
        self.is_rcrisc.next = false;
        self.is_rcawk.next = false;
        self.is_zrd.next = false;
        self.is_zclr.next = false;
        self.is_ldctx.next = false;
        self.is_ldfb.next = false;
        self.is_stfb.next = false;
        if self.cmd_valid.val() {
            match self.dec.mop.val() {
                MopCode::Ldctx => self.is_ldctx.next = true,
                MopCode::Ldfb => self.is_ldfb.next = true,
                MopCode::Stfb => self.is_stfb.next = true,
                MopCode::Dbcb => {
                    self.is_fbbc.next = true;
                    self.is_dbcb.next = true;
                }
                MopCode::Cbcast => self.is_cbcast.next = true,
                MopCode::Sbcb => self.is_fbbc.next = true,
                MopCode::Wfbi => self.is_wfb.next = true,
                MopCode::Wfb => self.is_wfb.next = true,
                MopCode::Rcrisc => self.is_rcrisc.next = true,
                MopCode::Zclr => self.is_zclr.next = true,
                MopCode::Zrdz => self.is_zrd.next = true,
                MopCode::Zrdc => self.is_zrd.next = true,
                MopCode::Rcawk => self.is_rcawk.next = true,
                // dwait only stalls TinyRISC; non-MorphoSys words are not commands.
                MopCode::Dwait => {}
                MopCode::Invalid => {}
            }
        }
        // FB distribution of a broadcast; the reserved code behaves as dist 0.
        self.per_line.next = false;
        self.per_pos.next = false;
        match self.dec.bc_dist.val() {
            DistSel::All => {}
            DistSel::PerLine => self.per_line.next = true,
            DistSel::PerCell => self.per_pos.next = true,
            DistSel::Reserved => {}
        }
        // Lines of the broadcast: all (scope 0) or just `line` (scope 1).
        self.mask_now.next = 0.into();
        for l in 0..8 {
            self.line_en[l].next = !self.dec.bc_scope.val() | (self.dec.bc_line.val().index() == l);
            self.mask_now.next = self.mask_now.val().replace_bit(l, self.line_en[l].val());
        }

        // ---- context memory read (every broadcast) and DMA write ----
        self.cm.read_block.next = self.dec.bc_rc.val();
        self.cm.read_ctx.next = self.dec.bc_ctx.val();
        self.cm.write_enable.next = self.dma.cm_we.val();
        self.cm.write_block.next = self.dma.cm_block.val();
        self.cm.write_set.next = self.dma.cm_set.val();
        self.cm.write_ctx.next = self.dma.cm_ctx.val();
        self.cm.write_data.next = self.dma.cm_data.val();

        // ---- frame buffer: broadcast read, wfb write (pending), DMA port ----
        self.fb.bc_read.next = self.is_fbbc.val();
        self.fb.bc_set.next = self.dec.bc_fbset.val();
        self.fb.bc_addr.next = self.dec.bc_addr.val();
        self.fb.wr_en.next = self.wfp_valid.q.val();
        self.fb.wr_set.next = self.wfp_set.q.val();
        self.fb.wr_bank.next = self.wfp_bank.q.val();
        self.fb.wr_addr.next = self.wfp_addr.q.val();
        for p in 0..8 {
            self.fb.wr_data[p].next = self.array.line_out[p].val();
        }
        self.fb.dma_read.next = self.dma.fb_read.val();
        self.fb.dma_write.next = self.dma.fb_write.val();
        self.fb.dma_set.next = self.dma.fb_sel_set.val();
        self.fb.dma_bank.next = self.dma.fb_sel_bank.val();
        self.fb.dma_addr.next = self.dma.fb_addr.val();
        self.fb.dma_wdata.next = self.dma.fb_wdata.val();
        self.dma.fb_rdata.next = self.fb.dma_rdata.val();

        // ---- context delivery to the array ----
        // A pending FB broadcast delivers this cycle; otherwise a cbcast delivers at once.
        self.exec.d.next = self.fbp_valid.q.val() | self.is_cbcast.val();
        // (Each input of a combinational child is written once per evaluation: a default
        // then an override would glitch, see RcCell's docs.)
        for l in 0..8 {
            self.array.bc_fba[l].next = self.fb.bus_a[l].val();
            self.array.bc_fbb[l].next = self.fb.bus_b[l].val();
        }
        if self.fbp_valid.q.val() {
            self.array.bc_dir.next = self.fbp_dir.q.val();
            self.array.bc_per_line.next = self.fbp_per_line.q.val();
            self.array.bc_per_pos.next = self.fbp_per_pos.q.val();
            self.array.bc_fba_en.next = self.fbp_a_en.q.val();
            self.array.bc_fbb_en.next = self.fbp_b_en.q.val();
            for l in 0..8 {
                self.array.bc_line_en[l].next = self.fbp_mask.q.val().get_bit(l);
                self.array.bc_ctx[l].next = self.fbp_ctx[l].q.val();
            }
        } else {
            self.array.bc_dir.next = self.dec.bc_rc.val();
            self.array.bc_per_line.next = false;
            self.array.bc_per_pos.next = false;
            self.array.bc_fba_en.next = false;
            self.array.bc_fbb_en.next = false;
            for l in 0..8 {
                self.array.bc_line_en[l].next = self.is_cbcast.val() & self.line_en[l].val();
                self.array.bc_ctx[l].next = self.cm.words[l].val();
            }
        }
        // An FB broadcast issued now delivers next cycle: hold its CM words and targeting.
        self.fbp_valid.d.next = self.is_fbbc.val();
        if self.is_fbbc.val() {
            self.fbp_dir.d.next = self.dec.bc_rc.val();
            self.fbp_mask.d.next = self.mask_now.val();
            self.fbp_per_line.d.next = self.per_line.val();
            self.fbp_per_pos.d.next = self.per_pos.val();
            // sbcb: bank 0 drives bus A, bank 1 bus B; dbcb: both.
            self.fbp_a_en.d.next = self.is_dbcb.val() | !self.dec.bc_bank.val();
            self.fbp_b_en.d.next = self.is_dbcb.val() | self.dec.bc_bank.val();
            for l in 0..8 {
                self.fbp_ctx[l].d.next = self.cm.words[l].val();
            }
        }

        // ---- wfb / wfbi: write the line's OUTs next cycle ----
        self.wfp_valid.d.next = self.is_wfb.val();
        if self.is_wfb.val() {
            self.wfp_line.d.next = self.dec.bc_line.val();
            self.wfp_dir.d.next = self.dec.bc_rc.val();
            self.wfp_set.d.next = self.dec.bc_fbset.val();
            self.wfp_bank.d.next = self.dec.bc_bank.val();
            self.wfp_addr.d.next = self.dec.bc_addr.val();
            // wfb: the address is the value of register ra; wfbi: the immediate.
            if self.dec.mop.val() == MopCode::Wfb {
                self.wfp_addr.d.next = bit_cast::<11, 32>(self.cmd_rt.val());
            }
        }
        self.array.line_sel.next = self.wfp_line.q.val();
        self.array.line_dir.next = self.wfp_dir.q.val();

        // ---- rcrisc / rcawk (combinational) and zrdz / zrdc (next cycle) ----
        // Cell index 8 * row + col, assembled bit by bit.
        self.sel_cell.next = bit_cast::<6, 3>(self.dec.rc_col.val());
        self.sel_cell.next = self
            .sel_cell
            .val()
            .replace_bit(3, self.dec.rc_row.val().get_bit(0));
        self.sel_cell.next = self
            .sel_cell
            .val()
            .replace_bit(4, self.dec.rc_row.val().get_bit(1));
        self.sel_cell.next = self
            .sel_cell
            .val()
            .replace_bit(5, self.dec.rc_row.val().get_bit(2));
        self.array.sel_cell.next = self.sel_cell.val();
        self.rd.next = 0.into();
        if self.is_rcrisc.val() {
            self.rd.next = self.array.sel_out.val();
        }
        if self.is_rcawk.val() {
            self.rd.next = bit_cast::<32, 7>(self.array.awake_count.val());
        }
        self.zbuf.rb_start.next = self.is_zrd.val();
        self.zbuf.rb_addr.next = self.cmd_rt.val();
        self.zrd_valid.d.next = self.zbuf.rb_start.val();
        self.zrd_colour.d.next = self.dec.mop.val() == MopCode::Zrdc;
        if self.zrd_valid.q.val() {
            self.rd.next = bit_cast::<32, 16>(self.zbuf.rb_depth.val());
            if self.zrd_colour.q.val() {
                self.rd.next = bit_cast::<32, 24>(self.zbuf.rb_colour.val());
            }
        }
        self.rd_data.next = self.rd.val();

        // ---- Z-buffer: the array's two requests, clear ----
        self.zbuf.in0_valid.next = self.array.z0_valid.val();
        self.zbuf.in0_x.next = self.array.z0_x.val();
        self.zbuf.in0_y.next = self.array.z0_y.val();
        self.zbuf.in0_z.next = self.array.z0_z.val();
        self.zbuf.in0_colour.next = self.array.z0_colour.val();
        self.zbuf.in1_valid.next = self.array.z1_valid.val();
        self.zbuf.in1_x.next = self.array.z1_x.val();
        self.zbuf.in1_y.next = self.array.z1_y.val();
        self.zbuf.in1_z.next = self.array.z1_z.val();
        self.zbuf.in1_colour.next = self.array.z1_colour.val();
        self.zbuf.in0_key.next = self.array.z0_key.val();
        self.zbuf.in1_key.next = self.array.z1_key.val();
        self.zbuf.clr_start.next = self.is_zclr.val();
        self.zbuf.clr_colour.next = bit_cast::<24, 32>(self.cmd_rs.val());

        // ---- DMA ----
        self.dma.start_ldctx.next = self.is_ldctx.val();
        self.dma.start_ldfb.next = self.is_ldfb.val();
        self.dma.start_stfb.next = self.is_stfb.val();
        self.dma.base.next = self.cmd_rs.val();
        if self.dec.mop.val() == MopCode::Ldctx {
            self.dma.count.next = bit_cast::<16, 12>(self.dec.ctx_count.val());
        } else {
            self.dma.count.next = self.dec.dma_words.val();
        }
        self.dma.ctx_set.next = self.dec.ctx_set.val();
        self.dma.ctx_block.next = self.dec.ctx_block.val();
        self.dma.ctx_first.next = self.dec.ctx_first.val();
        self.dma.fb_set.next = self.dec.dma_fbset.val();
        self.dma.fb_bank.next = self.dec.dma_bank.val();
        self.dma.fb_entry.next = self.cmd_rt.val();
        self.dma.mem_rdata.next = self.mem_rdata.val();
        self.mem_addr.next = self.dma.mem_addr.val();
        self.mem_re.next = self.dma.mem_re.val();
        self.mem_we.next = self.dma.mem_we.val();
        self.mem_wdata.next = self.dma.mem_wdata.val();

        // ---- status ----
        self.dma_busy.next = self.dma.busy.val();
        self.dma_set.next = self.dma.set_out.val();
        self.dma_is_fb.next = self.dma.is_fb.val();
        self.array_busy.next = self.exec.q.val() | self.fbp_valid.q.val() | self.zbuf.pending.val();
        self.zclr_busy.next = self.zbuf.clr_busy.val();
    }
}
