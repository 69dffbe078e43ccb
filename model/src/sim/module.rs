//! The reconfigurable module: RC array, context memory, frame buffer, DMA and Z-buffer
//! (everything inside `ReconfigurableModule` of architecture.md §1). It is driven one cycle
//! at a time by a command-bus beat and an external-memory port, and answers with the
//! [`Status`] of §4.1 — the same interface the RTL has, so a lockstep checker can feed one
//! command stream to both.

use super::array::{
    set_line, Array, BadContext, CellCounters, CtxLines, Dec, Latch, ZArb, CELLS, LINE_CELLS,
};
use super::memory::MemPort;
use super::state::{CellState, Command, DmaKind, DmaState, Hold, Status, ZCycle, ZRequest, ZWrite};
use crate::isa::risc::{
    BC_ADDR, BC_BANK, BC_CTX, BC_DIST, BC_FBSET, BC_LINE, BC_RC, BC_SCOPE, CTX_BLOCK, CTX_COUNT,
    CTX_FIRST, CTX_SET, DMA_BANK, DMA_FBSET, DMA_WORDS, MOP, RC_COL, RC_ROW,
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
}

impl Default for ModuleConfig {
    fn default() -> Self {
        ModuleConfig {
            cm_depth: 64,
            fb_depth: 1024,
            z_width: 64,
            z_height: 64,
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

/// DMA words moved, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DmaCounters {
    pub transfers: u64,
    pub busy_cycles: u64,
    /// Context words written to the CM.
    pub ldctx_words: u64,
    /// 32-bit memory words moved into the FB (two entries each).
    pub ldfb_words: u64,
    /// 32-bit memory words written from the FB.
    pub stfb_words: u64,
}

/// Z-buffer counters, per port (architecture.md §4.7).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ZCounters {
    /// Requests formed (every requesting cell, before arbitration).
    pub requests: [u64; 2],
    /// Requests dropped because a lower-index cell won the port.
    pub conflicts: [u64; 2],
    /// Requests outside the screen.
    pub clipped: [u64; 2],
    /// Requests that failed the depth test.
    pub rejects: [u64; 2],
    /// Pixels written.
    pub writes: [u64; 2],
    /// `zclr` operations.
    pub clears: u64,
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

/// Context memory: 2 blocks × 8 sets × depth words, with the pre-decoded form of every word
/// (architecture.md §4.4). Index `(block·8 + set)·depth + ctx`.
#[derive(Clone, Debug)]
pub struct ContextMemory {
    depth: usize,
    raw: Vec<u32>,
    /// The same words context-major, pre-decoded: entry `block·depth + ctx` holds what an
    /// all-lines broadcast of `ctx` sends (set `l` to line `l`), copied in one go.
    by_ctx: Vec<CtxLines>,
    /// Words decoded lately, direct-mapped by a hash of the word: a kernel reloads the
    /// same few dozen contexts over and over (and an `ldctx` writes each to 8 sets), so
    /// most writes find their decoding here. Not state: a pure function's cache.
    decoded: Box<[(u32, Dec); DEC_CACHE]>,
}

/// Entries of [`ContextMemory`]'s decode cache (a power of two).
const DEC_CACHE: usize = 256;

impl ContextMemory {
    fn new(depth: usize) -> Self {
        ContextMemory {
            depth,
            raw: vec![0; 16 * depth],
            by_ctx: vec![CtxLines::RESET; 2 * depth],
            // Word 0 (KEEPP) is its own decoding, so the empty cache is already right.
            decoded: Box::new([(0, Dec::from_word_or_invalid(0)); DEC_CACHE]),
        }
    }
    /// [`Dec::from_word_or_invalid`], through the cache.
    #[inline]
    fn decode(&mut self, w: u32) -> Dec {
        let h = (w.wrapping_mul(0x9E37_79B1) >> 24) as usize & (DEC_CACHE - 1);
        let e = &mut self.decoded[h];
        if e.0 != w {
            *e = (w, Dec::from_word_or_invalid(w));
        }
        e.1
    }
    pub fn depth(&self) -> usize {
        self.depth
    }
    #[inline]
    pub fn index(&self, block: usize, set: usize, ctx: usize) -> usize {
        (block * 8 + set) * self.depth + ctx % self.depth
    }
    pub fn word(&self, block: usize, set: usize, ctx: usize) -> u32 {
        self.raw[self.index(block & 1, set & 7, ctx)]
    }
    /// All words, index `(block·8 + set)·depth + ctx`.
    pub fn words(&self) -> &[u32] {
        &self.raw
    }
    /// Context `ctx` (modulo the depth) of every set of a block, decoded, with its derived
    /// fields brought up to date (see [`ContextMemory::write`]).
    #[inline]
    pub fn lines(&mut self, block: usize, ctx: usize) -> &CtxLines {
        // The depth is 16 or 64 (a mask, not a division), whatever else a test may pick.
        let ctx = if self.depth.is_power_of_two() {
            ctx & (self.depth - 1)
        } else {
            ctx % self.depth
        };
        let e = &mut self.by_ctx[(block & 1) * self.depth + ctx];
        if e.stale {
            e.refresh();
        }
        e
    }
    /// Write one word, decoding it once (invalid words are kept and reported when executed).
    /// The context's broadcast plan is worked out when it is next broadcast, not here: an
    /// `ldctx` writes each context 8 times (once per set), one word per cycle.
    pub fn write(&mut self, block: usize, set: usize, ctx: usize, w: u32) {
        let i = self.index(block & 1, set & 7, ctx);
        self.raw[i] = w;
        let d = self.decode(w);
        let e = &mut self.by_ctx[(block & 1) * self.depth + ctx % self.depth];
        e.raw[set & 7] = w;
        e.dec[set & 7] = d;
        e.stale = true;
    }
    fn reset(&mut self) {
        self.raw.fill(0);
        self.by_ctx.fill(CtxLines::RESET);
    }
}

/// Frame buffer: 2 sets × 2 banks × depth × 16 bit (architecture.md §4.5).
/// Index `(set·2 + bank)·depth + entry`.
#[derive(Clone, Debug)]
pub struct FrameBuffer {
    depth: usize,
    data: Vec<u16>,
}

impl FrameBuffer {
    fn new(depth: usize) -> Self {
        FrameBuffer {
            depth,
            data: vec![0; 4 * depth],
        }
    }
    pub fn depth(&self) -> usize {
        self.depth
    }
    /// Entry `addr mod depth` of a bank, as an index into [`FrameBuffer::bank`].
    #[inline]
    fn entry(&self, addr: u64) -> usize {
        // The depth is a power of two in every real configuration (a mask, not a division),
        // whatever else a test may pick.
        if self.depth.is_power_of_two() {
            addr as usize & (self.depth - 1)
        } else {
            (addr % self.depth as u64) as usize
        }
    }
    #[inline]
    fn index(&self, set: usize, bank: usize, addr: u64) -> usize {
        ((set & 1) * 2 + (bank & 1)) * self.depth + self.entry(addr)
    }
    /// Entry `addr mod depth` of a bank.
    #[inline]
    pub fn get(&self, set: usize, bank: usize, addr: u64) -> u16 {
        self.data[self.index(set, bank, addr)]
    }
    #[inline]
    pub fn set(&mut self, set: usize, bank: usize, addr: u64, v: u16) {
        let i = self.index(set, bank, addr);
        self.data[i] = v;
    }
    /// All entries, index `(set·2 + bank)·depth + entry`.
    pub fn entries(&self) -> &[u16] {
        &self.data
    }
    pub fn bank(&self, set: usize, bank: usize) -> &[u16] {
        let s = ((set & 1) * 2 + (bank & 1)) * self.depth;
        &self.data[s..s + self.depth]
    }
}

/// Z-buffer: W × H depth (16 bit) and colour (24 bit), architecture.md §4.7.
#[derive(Clone, Debug)]
pub struct ZBuffer {
    width: u32,
    height: u32,
    depth: Vec<u16>,
    colour: Vec<u32>,
}

impl ZBuffer {
    fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        ZBuffer {
            width,
            height,
            depth: vec![0; n],
            colour: vec![0; n],
        }
    }
    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    pub fn len(&self) -> usize {
        self.depth.len()
    }
    pub fn is_empty(&self) -> bool {
        self.depth.is_empty()
    }
    /// Depths, linear address `y·W + x`.
    pub fn depths(&self) -> &[u16] {
        &self.depth
    }
    /// Colours `0xRRGGBB`, linear address `y·W + x`.
    pub fn colours(&self) -> &[u32] {
        &self.colour
    }

    /// Commit one request on `port` (clip, depth test, write).
    fn commit(&mut self, r: &ZRequest, port: usize, c: &mut ZCounters) -> Option<ZWrite> {
        // Clip: x, y as signed 16-bit must lie in 0..W, 0..H.
        let (x, y) = (r.x as i16, r.y as i16);
        if x < 0 || y < 0 || x as u32 >= self.width || y as u32 >= self.height {
            c.clipped[port] += 1;
            return None;
        }
        let a = (y as u64 * self.width as u64 + x as u64) as usize;
        let addr = a as u32;
        // Larger depth = closer; a tie keeps the stored (first-drawn) pixel.
        if r.z > self.depth[a] {
            self.depth[a] = r.z;
            self.colour[a] = r.colour & 0xff_ffff;
            c.writes[port] += 1;
            Some(ZWrite {
                addr,
                depth: r.z,
                colour: r.colour & 0xff_ffff,
            })
        } else {
            c.rejects[port] += 1;
            None
        }
    }
}

/// The DMA controller's internal registers (architecture.md §4.6).
#[derive(Clone, Copy, Debug, Default)]
struct Dma {
    st: DmaState,
    /// Cycle index within the transfer (the `k` of §4.6).
    k: u32,
    base: u32,
    block: u8,
    set: u8,
    ctx: u8,
    bank: u8,
    rfb: u32,
    /// stfb: the even entry read in the previous cycle.
    low: u16,
}

#[derive(Clone, Copy, Debug)]
struct ZClear {
    next: u64,
    total: u64,
    colour: u32,
}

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
    array: Array,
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
    zclr: Option<ZClear>,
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
        Module {
            cfg: *cfg,
            array: Array::new(),
            cm: ContextMemory::new(cfg.cm_depth.max(1)),
            fb: FrameBuffer::new(cfg.fb_depth.max(1)),
            z: ZBuffer::new(cfg.z_width.max(1), cfg.z_height.max(1)),
            dma: Dma::default(),
            now: Box::default(),
            stage: Box::default(),
            stage_valid: false,
            zreq: [None; 2],
            zclr: None,
            zrd: None,
            wfb: None,
            last_status: Status::default(),
            last_z: ZCycle::default(),
            cycle: 0,
            stats: ModuleStats::default(),
        }
    }

    /// Reset (architecture.md §5): everything 0 except `awake = 1`.
    pub fn reset(&mut self) {
        let reference = self.array.reference();
        self.array = Array::new();
        self.array.set_reference(reference);
        self.cm.reset();
        self.fb.data.fill(0);
        self.z.depth.fill(0);
        self.z.colour.fill(0);
        self.dma = Dma::default();
        *self.now = Latch::default();
        *self.stage = Latch::default();
        self.stage_valid = false;
        self.zreq = [None; 2];
        self.zclr = None;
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
            zclr_busy: self.zclr.is_some(),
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
        let cycle = self.cycle;
        let mut st = self.status();
        self.zrd = None;
        let mop = if cmd.valid {
            match Mop::from_code(MOP.get(cmd.instr)) {
                Some(m) if cmd.instr >> 31 == 1 => Some(m),
                _ => {
                    return Err(ModuleError::InvalidCommand {
                        cycle,
                        word: cmd.instr,
                    })
                }
            }
        } else {
            None
        };
        let w = cmd.instr;

        // --- Reads of the start-of-cycle state by this cycle's command (§4.1, §4.2, §4.7).
        let (now_valid, direct) = self.broadcast_reads(mop.map_or(NO_MOP, |m| m as u32), w);
        match mop {
            Some(Mop::Rcrisc) => {
                let i = 8 * RC_ROW.get(w) as usize + RC_COL.get(w) as usize;
                st.rd_data = self.array.out[i];
            }
            Some(Mop::Rcawk) => st.rd_data = self.array.awake_count(),
            Some(Mop::Zrdz) | Some(Mop::Zrdc) => {
                let a = cmd.rt as usize;
                let v = if mop == Some(Mop::Zrdz) {
                    self.z.depth.get(a).map(|&d| d as u32)
                } else {
                    self.z.colour.get(a).copied()
                };
                self.zrd = Some(v.unwrap_or(0));
            }
            _ => {}
        }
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
        if mop == Some(Mop::Zclr) && self.zclr.is_none() {
            let n = self.z.depth.len() as u64;
            self.zclr = Some(ZClear {
                next: 0,
                total: n.div_ceil(2).max(1),
                colour: cmd.rs & 0xff_ffff,
            });
            self.stats.z.clears += 1;
        } else if mop == Some(Mop::Zclr) {
            self.stats.ignored_commands += 1;
        }
        self.zclr_step(1);

        // --- DMA: this cycle's transfer step, then a new transfer (busy from next cycle).
        if self.dma.st.busy {
            self.dma_step(&mut st, mem)?;
        }
        match mop {
            Some(m @ (Mop::Ldctx | Mop::Ldfb | Mop::Stfb)) => {
                if st.dma_busy {
                    self.stats.ignored_commands += 1;
                } else {
                    self.dma_start(m, cmd);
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

        // --- FB write of a wfb/wfbi in its second cycle (§4.5).
        if let Some((op, v)) = wfb {
            for (p, x) in v.iter().enumerate() {
                self.fb.set(op.set, op.bank, op.addr + p as u64, *x);
            }
            self.stats.fb_line_writes += 1;
        }

        // --- End of cycle: context registers, Z requests.
        if direct {
            let dir = BC_RC.get(w) as usize;
            self.array
                .latch_lines(dir == 1, self.cm.lines(dir, BC_CTX.get(w) as usize));
        } else {
            self.array.latch(now_valid.then_some(&*self.now));
        }
        self.latch_zreq(&zarb);
        self.last_z = zc;
        self.last_status = st;
        self.cycle += 1;
        self.stats.cycles += 1;
        Ok(st)
    }

    /// `k` cycles of a Z clear in progress (two entries a cycle, §4.7); `k` must not
    /// exceed the cycles it has left.
    #[inline(always)]
    fn zclr_step(&mut self, k: u64) {
        if let Some(zc) = self.zclr.as_mut() {
            let n = self.z.depth.len();
            let (a, b) = (
                (2 * zc.next).min(n as u64) as usize,
                (2 * (zc.next + k)).min(n as u64) as usize,
            );
            self.z.depth[a..b].fill(0);
            self.z.colour[a..b].fill(zc.colour);
            zc.next += k;
            if zc.next >= zc.total {
                self.zclr = None;
            }
        }
    }

    /// Nothing in flight but perhaps the DMA and a Z clear: no context in the cells or the
    /// broadcast pipeline, no Z request, read-back or FB write pending (and the fast paths
    /// on). A cycle with no command then only moves the DMA and the clear on.
    pub fn idle(&self) -> bool {
        !self.array.loaded
            && !self.stage_valid
            && self.zreq[0].is_none()
            && self.zreq[1].is_none()
            && self.wfb.is_none()
            && self.zrd.is_none()
            && !self.array.reference()
    }

    /// Up to `max` cycles with no command from an [`Module::idle`] state, for as long as
    /// `hold` holds on the start-of-cycle status: exactly what that many [`Module::cycle`]s
    /// with an invalid command do, without the per-cycle work that has nothing to do (a
    /// clear with no DMA goes in one step). Returns the cycles run and, if a cycle failed
    /// (a DMA access out of memory), its error: that cycle then counts as in
    /// [`Module::cycle`] (begun, not finished).
    pub fn run_idle<M: MemPort + ?Sized>(
        &mut self,
        max: u64,
        hold: Hold,
        mem: &mut M,
    ) -> (u64, Result<(), ModuleError>) {
        debug_assert!(self.idle());
        let mut n = 0u64;
        let res = loop {
            if n == max {
                break Ok(());
            }
            let mut st = self.status();
            if !hold.holds(&st) {
                break Ok(());
            }
            if !self.dma.st.busy {
                if let Some(zc) = &self.zclr {
                    // Only the clear moves: all its cycles (or up to `max`) at once.
                    let k = (zc.total - zc.next).min(max - n);
                    self.zclr_step(k);
                    self.last_status = st;
                    n += k;
                    self.cycle += k;
                    continue;
                }
            }
            self.zclr_step(1);
            if self.dma.st.busy {
                if let Err(e) = self.dma_step(&mut st, mem) {
                    break Err(e);
                }
            }
            self.last_status = st;
            n += 1;
            self.cycle += 1;
        };
        // Every cycle begun: the cells ran KEEPP or slept (the failed one too).
        let begun = n + res.is_err() as u64;
        let aw = self.array.awake_count() as u64;
        self.stats.cells.idle += begun * aw;
        self.stats.cells.sleeping += begun * (CELLS as u64 - aw);
        if n > 0 {
            self.last_z = ZCycle::default();
        }
        self.stats.cycles += n;
        (n, res)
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

    // ----- Fast path: the quiet cycle -----
    //
    // Most cycles of a compute kernel have nothing in flight but the broadcasts and perhaps a
    // DMA transfer: no Z-buffer request, clear or read-back, no wfb, and the command is a
    // broadcast or nothing. Then most of `cycle` above does nothing; `cycle_quiet` does the
    // rest with the same effect (checked against the general path by tests/sim_fastpath.rs,
    // which turns the fast paths off with `set_reference_path`).

    /// Whether cycle `cmd` is a quiet one (see above).
    #[inline(always)]
    fn is_quiet(&self, cmd: &Command) -> bool {
        let broadcast_or_none = !cmd.valid
            || (cmd.instr >> 31 == 1 && {
                let m = MOP.get(cmd.instr);
                m == Mop::Cbcast as u32 || m == Mop::Sbcb as u32 || m == Mop::Dbcb as u32
            });
        broadcast_or_none
            && self.zclr.is_none()
            && self.zrd.is_none()
            && self.wfb.is_none()
            && self.zreq[0].is_none()
            && self.zreq[1].is_none()
    }

    /// [`Module::cycle`] for a quiet cycle.
    #[inline(always)]
    fn cycle_quiet<M: MemPort + ?Sized>(
        &mut self,
        cmd: &Command,
        mem: &mut M,
    ) -> Result<Status, ModuleError> {
        let mut st = self.status();
        let w = cmd.instr;
        let mop = if cmd.valid { MOP.get(w) } else { NO_MOP };
        let (now_valid, direct) = self.broadcast_reads(mop, w);
        let mut zarb = ZArb::default();
        self.execute_array(&mut zarb)?;
        if self.dma.st.busy {
            self.dma_step(&mut st, mem)?;
        }
        if direct {
            let dir = BC_RC.get(w) as usize;
            self.array
                .latch_lines(dir == 1, self.cm.lines(dir, BC_CTX.get(w) as usize));
        } else {
            self.array.latch(now_valid.then_some(&*self.now));
        }
        self.latch_zreq(&zarb);
        // No request was pending, so the Z-buffer did nothing.
        self.last_z = ZCycle::default();
        self.last_status = st;
        self.cycle += 1;
        self.stats.cycles += 1;
        Ok(st)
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

    fn dma_start(&mut self, m: Mop, cmd: &Command) {
        let w = cmd.instr;
        let (kind, total) = match m {
            Mop::Ldctx => (DmaKind::Ldctx, CTX_COUNT.get(w)),
            Mop::Ldfb => (DmaKind::Ldfb, 2 * DMA_WORDS.get(w)),
            _ => (DmaKind::Stfb, 2 * DMA_WORDS.get(w) + 1),
        };
        // A count of 0 makes no transfer.
        if (kind != DmaKind::Stfb && total == 0) || (kind == DmaKind::Stfb && total == 1) {
            return;
        }
        let is_fb = kind != DmaKind::Ldctx;
        self.dma = Dma {
            st: DmaState {
                busy: true,
                kind,
                fb_set: if is_fb { DMA_FBSET.get(w) as u8 } else { 0 },
                remaining: total,
            },
            k: 0,
            base: cmd.rs,
            block: CTX_BLOCK.get(w) as u8,
            set: CTX_SET.get(w) as u8,
            ctx: CTX_FIRST.get(w) as u8,
            bank: DMA_BANK.get(w) as u8,
            rfb: cmd.rt,
            low: 0,
        };
        self.stats.dma.transfers += 1;
    }

    /// One DMA cycle `t+1+k` (architecture.md §4.6).
    fn dma_step<M: MemPort + ?Sized>(
        &mut self,
        st: &mut Status,
        mem: &mut M,
    ) -> Result<(), ModuleError> {
        let cycle = self.cycle;
        let d = &mut self.dma;
        let k = d.k;
        let read = |mem: &mut M, addr: u32, st: &mut Status| {
            st.mem_addr = addr;
            mem.read(addr).ok_or(ModuleError::Memory {
                cycle,
                addr,
                write: false,
            })
        };
        match d.st.kind {
            DmaKind::Ldctx => {
                let v = read(mem, d.base.wrapping_add(k), st)?;
                let sk = d.set as usize + k as usize;
                self.cm
                    .write(d.block as usize, sk % 8, d.ctx as usize + sk / 8, v);
                self.stats.dma.ldctx_words += 1;
            }
            DmaKind::Ldfb => {
                let v = read(mem, d.base.wrapping_add(k / 2), st)?;
                let e = if k.is_multiple_of(2) {
                    v as u16
                } else {
                    (v >> 16) as u16
                };
                self.fb.set(
                    d.st.fb_set as usize,
                    d.bank as usize,
                    d.rfb as u64 + k as u64,
                    e,
                );
                self.stats.dma.ldfb_words += (k % 2) as u64;
            }
            DmaKind::Stfb => {
                // Entries are read in cycles t+1 .. t+2w; word m is written at the end of
                // t+2+2m; the last busy cycle t+1+2w only retires (read-latency cycle).
                if d.st.remaining > 1 {
                    let e = self.fb.get(
                        d.st.fb_set as usize,
                        d.bank as usize,
                        d.rfb as u64 + k as u64,
                    );
                    if k.is_multiple_of(2) {
                        d.low = e;
                    } else {
                        let addr = d.base.wrapping_add(k / 2);
                        let v = (e as u32) << 16 | d.low as u32;
                        st.mem_addr = addr;
                        st.mem_we = true;
                        st.mem_wdata = v;
                        if !mem.write(addr, v) {
                            return Err(ModuleError::Memory {
                                cycle,
                                addr,
                                write: true,
                            });
                        }
                        self.stats.dma.stfb_words += 1;
                    }
                }
            }
        }
        self.stats.dma.busy_cycles += 1;
        d.k += 1;
        d.st.remaining -= 1;
        if d.st.remaining == 0 {
            // Idle: all DMA state reads 0 (kind = 0, fb_set = 0).
            *d = Dma::default();
        }
        Ok(())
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

    pub fn array(&self) -> &Array {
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
    pub fn dma(&self) -> DmaState {
        self.dma.st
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
        if addr < self.z.depth.len() {
            self.z.depth[addr] = depth;
            self.z.colour[addr] = colour & 0xff_ffff;
        }
    }
}
