//! `Module`: the reconfigurable module (`ReconfigurableModule` of docs/architecture.md §1),
//! the composition of the RC array, context memory, frame buffer, DMA and Z-buffer. It is
//! driven one cycle at a time by a command-bus beat and an external-memory port, and answers
//! with the [`Status`] of §4.1 — the same interface the RTL has, so a lockstep checker can
//! feed one command stream to both. Its cycle shortcuts (quiet cycles, idle stretches) are
//! in `module/fast.rs`.

mod fast;

use super::context_memory::ContextMemory;
use super::dma::{Dma, DmaCounters, MemoryFault};
use super::frame_buffer::FrameBuffer;
use super::memory::MemPort;
use super::rc_array::{
    set_line, BadContext, CellCounters, Latch, RcArray, ZArb, CELLS, LINE_CELLS,
};
use super::rc_cell::Dec;
use super::state::{CellState, Command, DmaKind, DmaState, Status, ZCycle, ZRequest, ZState};
use super::zbuffer::{ZBuffer, ZCounters};
use crate::isa::risc::{
    BC_ADDR, BC_BANK, BC_CTX, BC_DIST, BC_FBSET, BC_LINE, BC_RC, BC_SCOPE, MOP, RC_COL, RC_ROW,
};
use crate::isa::{Context, ContextError, Mop};

/// Sizes of the module's memories (architecture.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModuleConfig {
    /// Contexts per context-memory set.
    pub cm_depth: usize,
    /// 16-bit entries per frame-buffer bank.
    pub fb_depth: usize,
    pub z_width: u32,
    pub z_height: u32,
    /// The extensions this machine has (architecture.md §7); none by default.
    pub arch: crate::arch::Arch,
    /// Test-only bugs this module has ([`crate::sim::fault`]).
    #[cfg(feature = "fault-injection")]
    pub faults: crate::sim::fault::ModelFaults,
}

impl Default for ModuleConfig {
    fn default() -> Self {
        ModuleConfig {
            cm_depth: 64,
            fb_depth: 1024,
            z_width: 64,
            z_height: 64,
            arch: crate::arch::Arch::BASE,
            #[cfg(feature = "fault-injection")]
            faults: Default::default(),
        }
    }
}

impl ModuleConfig {
    /// Largest Z-buffer width and height: x and y on the Z ports are 12-bit unsigned
    /// (architecture.md §2), so a side of more than 4096 pixels cannot be addressed.
    pub const MAX_Z_SIDE: u32 = 4096;

    /// Why a Z-buffer side is out of range, or `None` when it is fine (1..=4096); shared
    /// by the model's configuration check and the CLI's `WxH` parsers.
    pub fn z_side_error(side: u32) -> Option<String> {
        (!(1..=Self::MAX_Z_SIDE).contains(&side)).then(|| {
            format!(
                "a Z-buffer side of {side} pixels is out of range: each of W and H must be \
                 1..={} (the Z ports carry 12-bit x and y)",
                Self::MAX_Z_SIDE
            )
        })
    }

    /// Check the ranges of architecture.md §2.
    pub fn validate(&self) -> Result<(), String> {
        if !matches!(self.cm_depth, 16 | 64) {
            return Err(format!("context-memory depth {} (16 or 64)", self.cm_depth));
        }
        if !(8..=2048).contains(&self.fb_depth) || !self.fb_depth.is_multiple_of(8) {
            return Err(format!(
                "frame-buffer depth {} (8..=2048, multiple of 8)",
                self.fb_depth
            ));
        }
        if let Some(e) = Self::z_side_error(self.z_width).or(Self::z_side_error(self.z_height)) {
            return Err(format!("Z-buffer {}x{}: {e}", self.z_width, self.z_height));
        }
        Ok(())
    }
}

/// Why the module cannot go on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModuleError {
    /// The DMA addressed external memory outside its range.
    Memory { cycle: u64, addr: u32, write: bool },
    /// A cell's context register holds a word that is not a valid context.
    InvalidContext {
        cycle: u64,
        row: u8,
        col: u8,
        word: u32,
        reason: ContextError,
    },
    /// A command whose word is not a MorphoSys instruction.
    InvalidCommand { cycle: u64, word: u32 },
}

/// Module statistics (not architectural state).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ModuleStats {
    pub cycles: u64,
    /// Broadcast commands (cbcast, sbcb, dbcb).
    pub broadcasts: u64,
    /// Of which FB broadcasts (sbcb, dbcb).
    pub fb_broadcasts: u64,
    /// `wfb`/`wfbi` line writes.
    pub fb_line_writes: u64,
    pub cells: CellCounters,
    pub dma: DmaCounters,
    pub z: ZCounters,
    /// Commands that break the issue rules of §4.1 (e.g. a DMA op while busy) and were ignored.
    pub ignored_commands: u64,
}

/// No module op (no command, or not a broadcast) for [`Module::broadcast_reads`].
const NO_MOP: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
struct WfbOp {
    line: usize,
    dir: usize,
    set: usize,
    bank: usize,
    addr: u64,
}

/// The reconfigurable module.
#[derive(Clone, Debug)]
pub struct Module {
    cfg: ModuleConfig,
    array: RcArray,
    cm: ContextMemory,
    fb: FrameBuffer,
    z: ZBuffer,
    dma: Dma,
    /// What the cells latch at the end of the current cycle.
    now: Box<Latch>,
    /// An FB broadcast issued last cycle (latched at the end of this one, §4.2).
    stage: Box<Latch>,
    stage_valid: bool,
    /// Z requests latched for commit at the end of this cycle.
    zreq: [Option<ZRequest>; 2],
    /// zrdz/zrdc value read in the issue cycle, on `rd_data` in the second.
    zrd: Option<u32>,
    /// wfb/wfbi issued last cycle, committed at the end of this one.
    wfb: Option<WfbOp>,
    last_status: Status,
    last_z: ZCycle,
    cycle: u64,
    stats: ModuleStats,
}

impl Module {
    /// A module in the reset state. `cfg` should satisfy [`ModuleConfig::validate`].
    pub fn new(cfg: &ModuleConfig) -> Self {
        let mut m = Module {
            cfg: *cfg,
            array: RcArray::new(),
            cm: ContextMemory::new(cfg.cm_depth.max(1)),
            fb: FrameBuffer::new(cfg.fb_depth.max(1)),
            z: ZBuffer::new(cfg.z_width.max(1), cfg.z_height.max(1), &cfg.arch),
            dma: Dma::default(),
            now: Box::default(),
            stage: Box::default(),
            stage_valid: false,
            zreq: [None; 2],
            zrd: None,
            wfb: None,
            last_status: Status::default(),
            last_z: ZCycle::default(),
            cycle: 0,
            stats: ModuleStats::default(),
        };
        m.array.ztie = m.z.ztie();
        m.arm_faults();
        m
    }

    /// Test-only: the bugs of `cfg.faults` into the parts they are in.
    fn arm_faults(&mut self) {
        #[cfg(feature = "fault-injection")]
        {
            use crate::sim::fault::ModelFault;
            let f = self.cfg.faults;
            self.array.fault_shift_logical = f.has(ModelFault::FastShiftLogical);
            self.z.fault_x_clip = f.has(ModelFault::ZClipXInclusive);
        }
    }

    /// Reset (architecture.md §5): everything 0 except `awake = 1`.
    pub fn reset(&mut self) {
        let reference = self.array.reference();
        self.array = RcArray::new();
        self.array.ztie = self.z.ztie();
        self.array.set_reference(reference);
        self.arm_faults();
        self.cm.reset();
        self.fb.reset();
        self.z.reset();
        self.dma = Dma::default();
        *self.now = Latch::default();
        *self.stage = Latch::default();
        self.stage_valid = false;
        self.zreq = [None; 2];
        self.zrd = None;
        self.wfb = None;
        self.last_status = Status::default();
        self.last_z = ZCycle::default();
        self.cycle = 0;
        self.stats = ModuleStats::default();
    }

    pub fn config(&self) -> &ModuleConfig {
        &self.cfg
    }

    /// Cycles run since reset.
    pub fn cycle_count(&self) -> u64 {
        self.cycle
    }

    /// The status outputs at the start of the current cycle, before its command: everything
    /// the TinyRISC's stall rules look at. `rd_data` holds a pending zrdz/zrdc value; the
    /// rcrisc/rcawk value only exists once the command is seen ([`Module::cycle`]).
    pub fn status(&self) -> Status {
        let d = &self.dma.st;
        Status {
            dma_busy: d.busy,
            dma_set: d.fb_set,
            dma_is_fb: d.busy && d.kind != DmaKind::Ldctx,
            array_busy: self.stage_valid
                || self.array.loaded
                || self.zreq[0].is_some()
                || self.zreq[1].is_some(),
            zclr_busy: self.z.clearing(),
            rd_data: self.zrd.unwrap_or(0),
            ..Status::default()
        }
    }

    /// Run one clock cycle with command `cmd` and memory port `mem`; returns this cycle's
    /// status outputs. Reads use the state at the start of the cycle, all writes land at its
    /// end (architecture.md §4).
    #[inline]
    pub fn cycle<M: MemPort + ?Sized>(
        &mut self,
        cmd: &Command,
        mem: &mut M,
    ) -> Result<Status, ModuleError> {
        if self.is_quiet(cmd) && !self.array.reference() {
            return self.cycle_quiet(cmd, mem);
        }
        self.cycle_general(cmd, mem)
    }

    /// [`Module::cycle`], every case.
    #[inline(never)]
    fn cycle_general<M: MemPort + ?Sized>(
        &mut self,
        cmd: &Command,
        mem: &mut M,
    ) -> Result<Status, ModuleError> {
        let mut st = self.status();
        self.zrd = None;
        let mop = self.decode_command(cmd)?;

        // --- Reads of the start-of-cycle state by this cycle's command (§4.1, §4.2, §4.7).
        let (now_valid, direct) = self.broadcast_reads(mop.map_or(NO_MOP, |m| m as u32), cmd.instr);
        self.read_back(mop, cmd, &mut st);
        // wfb/wfbi second cycle: the line's OUT[15:0] at the start of this cycle.
        let wfb = self.wfb.take().map(|op| {
            let mut v = [0u16; 8];
            for (p, x) in v.iter_mut().enumerate() {
                *x = self.array.out[LINE_CELLS[op.dir][op.line][p] as usize] as u16;
            }
            (op, v)
        });

        // --- Cells execute their context registers (§4.3).
        let mut zarb = ZArb::default();
        self.execute_array(&mut zarb)?;

        // --- Z-buffer: commit last cycle's requests, port 0 first (§4.7); then the clear.
        let zc = self.commit_z();
        if mop == Some(Mop::Zclr) {
            if self.z.start_clear(cmd.rs) {
                self.stats.z.clears += 1;
            } else {
                self.stats.ignored_commands += 1;
            }
        }
        self.z.clear_step(1);

        // --- DMA: this cycle's transfer step, then a new transfer (busy from next cycle).
        if self.dma.st.busy {
            self.dma_step(&mut st, mem)?;
        }
        self.start_dma_or_wfb(mop, cmd, &st);

        // --- FB write of a wfb/wfbi in its second cycle (§4.5).
        if let Some((op, v)) = wfb {
            for (p, x) in v.iter().enumerate() {
                self.fb.set(op.set, op.bank, op.addr + p as u64, *x);
            }
            self.stats.fb_line_writes += 1;
        }

        // --- End of cycle: context registers, Z requests.
        self.latch_contexts(now_valid, direct, cmd.instr);
        self.latch_zreq(&zarb);
        self.last_z = zc;
        self.last_status = st;
        self.cycle += 1;
        self.stats.cycles += 1;
        Ok(st)
    }

    /// The module op of a command, `None` for no command; an error for a word that is not
    /// a MorphoSys instruction.
    #[inline(always)]
    fn decode_command(&self, cmd: &Command) -> Result<Option<Mop>, ModuleError> {
        if !cmd.valid {
            return Ok(None);
        }
        match Mop::from_code(MOP.get(cmd.instr)) {
            Some(m) if cmd.instr >> 31 == 1 => Ok(Some(m)),
            _ => Err(ModuleError::InvalidCommand {
                cycle: self.cycle,
                word: cmd.instr,
            }),
        }
    }

    /// The read paths of rcrisc and rcawk (on `rd_data` now) and zrdz/zrdc (next cycle).
    #[inline(always)]
    fn read_back(&mut self, mop: Option<Mop>, cmd: &Command, st: &mut Status) {
        let w = cmd.instr;
        match mop {
            Some(Mop::Rcrisc) => {
                let i = 8 * RC_ROW.get(w) as usize + RC_COL.get(w) as usize;
                st.rd_data = self.array.out[i];
            }
            Some(Mop::Rcawk) => st.rd_data = self.array.awake_count(),
            Some(Mop::Zrdz) | Some(Mop::Zrdc) => {
                self.zrd = Some(self.z.read(cmd.rt as usize, mop == Some(Mop::Zrdc)));
            }
            _ => {}
        }
    }

    /// A DMA op starts a transfer (busy from next cycle; ignored while busy, `st` being the
    /// start-of-cycle status); a wfb/wfbi is committed next cycle.
    #[inline(always)]
    fn start_dma_or_wfb(&mut self, mop: Option<Mop>, cmd: &Command, st: &Status) {
        let w = cmd.instr;
        match mop {
            Some(m @ (Mop::Ldctx | Mop::Ldfb | Mop::Stfb)) => {
                if st.dma_busy {
                    self.stats.ignored_commands += 1;
                } else {
                    self.dma.start(m, cmd, &mut self.stats.dma);
                }
            }
            Some(Mop::Wfbi) | Some(Mop::Wfb) => {
                let addr = if mop == Some(Mop::Wfbi) {
                    BC_ADDR.get(w) as u64
                } else {
                    // wfb: the address comes from register `ra` on cmd_rt.
                    cmd.rt as u64
                };
                self.wfb = Some(WfbOp {
                    line: BC_LINE.get(w) as usize,
                    dir: BC_RC.get(w) as usize,
                    set: BC_FBSET.get(w) as usize,
                    bank: BC_BANK.get(w) as usize,
                    addr,
                });
            }
            _ => {}
        }
    }

    /// End of cycle: the broadcast's contexts reach the context registers (straight from the
    /// CM for a `direct` cbcast of command word `w`, see [`Module::broadcast_reads`]).
    #[inline(always)]
    fn latch_contexts(&mut self, now_valid: bool, direct: bool, w: u32) {
        if direct {
            let dir = BC_RC.get(w) as usize;
            self.array
                .latch_lines(dir == 1, self.cm.lines(dir, BC_CTX.get(w) as usize));
        } else {
            self.array.latch(now_valid.then_some(&*self.now));
        }
    }

    /// The cells execute their context registers (§4.3); the Z requests they form.
    #[inline(always)]
    fn execute_array(&mut self, zarb: &mut ZArb) -> Result<(), ModuleError> {
        match self.array.execute(&mut self.stats.cells, zarb) {
            Ok(()) => Ok(()),
            Err(BadContext { cell, word }) => {
                let reason = Context::decode(word)
                    .err()
                    .unwrap_or(ContextError::BadOp(word >> 27));
                Err(ModuleError::InvalidContext {
                    cycle: self.cycle,
                    row: (cell / 8) as u8,
                    col: (cell % 8) as u8,
                    word,
                    reason,
                })
            }
        }
    }

    /// Commit last cycle's Z requests, port 0 first (§4.7).
    #[inline(always)]
    fn commit_z(&mut self) -> ZCycle {
        let mut zc = ZCycle {
            req: self.zreq,
            writes: [None; 2],
        };
        for port in 0..2 {
            if let Some(r) = self.zreq[port] {
                zc.writes[port] = self.z.commit(&r, port, &mut self.stats.z);
            }
        }
        zc
    }

    /// End of cycle: the arbitration winners become the requests committed next cycle.
    #[inline(always)]
    fn latch_zreq(&mut self, zarb: &ZArb) {
        for port in 0..2 {
            let n = zarb.count[port] as u64;
            self.stats.z.requests[port] += n;
            self.stats.z.conflicts[port] += n.saturating_sub(1);
            self.zreq[port] = zarb.win[port].map(|(_, r)| r);
        }
    }

    /// The broadcast reads at the start of a cycle (§4.2): a staged FB broadcast moves to the
    /// latch; a cbcast fills the latch, or, to all lines with nothing else needing the latch
    /// (no staged broadcast, no ldctx writing the CM this cycle), is marked `direct`: the CM
    /// rows go straight to the context registers at the end of the cycle; an FB broadcast
    /// fills the stage. Returns (contexts reach the cells at the end of the cycle, direct).
    /// `mop` is the command's module-op code, [`NO_MOP`] for none.
    #[inline(always)]
    fn broadcast_reads(&mut self, mop: u32, w: u32) -> (bool, bool) {
        let mut now_valid = false;
        if self.stage_valid {
            std::mem::swap(&mut self.now, &mut self.stage);
            self.stage_valid = false;
            now_valid = true;
        }
        let mut direct = false;
        const CBCAST: u32 = Mop::Cbcast as u32;
        const SBCB: u32 = Mop::Sbcb as u32;
        const DBCB: u32 = Mop::Dbcb as u32;
        match mop {
            CBCAST => {
                if BC_SCOPE.get(w) == 0
                    && !now_valid
                    && !self.array.reference()
                    && (!self.dma.st.busy || self.dma.st.kind != DmaKind::Ldctx)
                {
                    self.stats.broadcasts += 1;
                    direct = true;
                } else {
                    self.fill_broadcast(w, false, false);
                }
                now_valid = true;
            }
            SBCB => {
                let bank = BC_BANK.get(w) as usize;
                self.fill_broadcast(w, bank == 0, bank == 1);
                self.stage_valid = true;
            }
            DBCB => {
                self.fill_broadcast(w, true, true);
                self.stage_valid = true;
            }
            _ => {}
        }
        (now_valid, direct)
    }

    /// Read the CM (and FB) for a broadcast into the latch it goes to (§4.2).
    #[allow(clippy::needless_range_loop)]
    fn fill_broadcast(&mut self, w: u32, bank0: bool, bank1: bool) {
        let fb = bank0 || bank1;
        let dir = BC_RC.get(w) as usize;
        let ctx = BC_CTX.get(w) as usize;
        let lines = if BC_SCOPE.get(w) == 1 {
            let l = BC_LINE.get(w) as usize;
            l..l + 1
        } else {
            0..8
        };
        self.stats.broadcasts += 1;
        self.stats.fb_broadcasts += fb as u64;
        let l = if fb { &mut *self.stage } else { &mut *self.now };
        l.dir = dir == 1;
        // Line `l` gets set `l` of the context (scope all: every line; single: one line).
        let src = self.cm.lines(dir, ctx);
        if lines.len() == 8 {
            l.hit = [true; 8];
            l.raw = src.raw;
            l.dec = src.dec;
            l.plan = Some(src.plan);
        } else {
            l.hit = [false; 8];
            l.raw = [0; 8];
            l.dec = [Dec::KEEPP; 8];
            set_line(l, lines.start, src.raw[lines.start], src.dec[lines.start]);
            l.plan = Some(src.single[lines.start]);
        }
        if l.fb_any {
            l.fba = [0; CELLS];
            l.fbb = [0; CELLS];
        }
        l.fb_any = fb;
        if fb {
            let set = BC_FBSET.get(w) as usize;
            let addr = BC_ADDR.get(w) as u64;
            let dist = BC_DIST.get(w);
            let (b0, b1) = (self.fb.bank(set, 0), self.fb.bank(set, 1));
            for line in lines {
                let cells = &LINE_CELLS[dir][line];
                for p in 0..8 {
                    let cell = cells[p] as usize;
                    // dist 0: one datum; 1: one per line; 2: one per cell (§4.2 "FB data").
                    let off = match dist {
                        1 => line as u64,
                        2 => p as u64,
                        _ => 0,
                    };
                    let e = self.fb.entry(addr + off);
                    if bank0 {
                        l.fba[cell] = b0[e];
                    }
                    if bank1 {
                        l.fbb[cell] = b1[e];
                    }
                }
            }
        }
    }

    /// One DMA cycle (architecture.md §4.6).
    #[inline(always)]
    fn dma_step<M: MemPort + ?Sized>(
        &mut self,
        st: &mut Status,
        mem: &mut M,
    ) -> Result<(), ModuleError> {
        let (cycle, c) = (self.cycle, &mut self.stats.dma);
        self.dma
            .step(st, mem, &mut self.cm, &mut self.fb, c)
            .map_err(|MemoryFault { addr, write }| ModuleError::Memory { cycle, addr, write })
    }

    // ----- Observability (architecture.md §5) -----

    /// Cell `i` (row-major `8·row + col`).
    pub fn cell(&self, i: usize) -> CellState {
        self.array.cell(i)
    }

    /// All cells, row-major.
    pub fn cells(&self) -> [CellState; 64] {
        std::array::from_fn(|i| self.array.cell(i))
    }

    pub fn array(&self) -> &RcArray {
        &self.array
    }
    pub fn cm(&self) -> &ContextMemory {
        &self.cm
    }
    pub fn fb(&self) -> &FrameBuffer {
        &self.fb
    }
    pub fn zbuf(&self) -> &ZBuffer {
        &self.z
    }
    /// The Z-buffer's clear registers (epoch, clear colour).
    pub fn z_state(&self) -> ZState {
        self.z.state()
    }
    pub fn dma(&self) -> DmaState {
        self.dma.state()
    }
    /// Z requests latched for commit in the current cycle.
    pub fn z_pending(&self) -> [Option<ZRequest>; 2] {
        self.zreq
    }
    /// Status outputs of the last cycle run.
    pub fn last_status(&self) -> Status {
        self.last_status
    }
    /// What the Z-buffer did in the last cycle run.
    pub fn last_zcycle(&self) -> ZCycle {
        self.last_z
    }
    pub fn stats(&self) -> &ModuleStats {
        &self.stats
    }

    // ----- Test and harness pokes (not instructions) -----

    /// Run the simple reference paths instead of the fast paths (same behaviour, slower):
    /// for tests that cross-check the two. Kept across [`Module::reset`].
    pub fn set_reference_path(&mut self, on: bool) {
        self.array.set_reference(on);
    }
    pub fn reference_path(&self) -> bool {
        self.array.reference()
    }

    /// Overwrite a cell's registers, OUT, flags, awake and tag (not its context register).
    pub fn poke_cell(&mut self, i: usize, s: &CellState) {
        self.array.poke(i & 63, s);
    }
    /// Write a context-memory word as the DMA would.
    pub fn poke_cm(&mut self, block: usize, set: usize, ctx: usize, word: u32) {
        self.cm.write(block, set, ctx, word);
    }
    /// Write a frame-buffer entry.
    pub fn poke_fb(&mut self, set: usize, bank: usize, addr: usize, v: u16) {
        self.fb.set(set, bank, addr as u64, v);
    }
    /// Write a Z-buffer entry (linear address; ignored when out of range).
    pub fn poke_z(&mut self, addr: usize, depth: u16, colour: u32) {
        self.z.poke(addr, depth, colour);
    }
}
