//! `RcArray`: the 8 × 8 array of [`RcCell`](super::rc_cell)s, its interconnect and context
//! registers (docs/architecture.md §4.2, §4.3, §4.7).
//!
//! State is kept as flat arrays (structure of arrays, row-major cell index `8·row + col`);
//! contexts arrive decoded ([`Dec`]) from the context memory. [`RcArray::execute`] runs one
//! cycle either by the reference path here (line by line, every cell through
//! [`rc_cell::step`], the spec) or by the fast paths of [`fast`], which tests check against it.

// Lane loops index several arrays in step: plain index loops read best and vectorise.
#![allow(clippy::needless_range_loop)]

pub mod fast;

use super::rc_cell::{self, Buses, CellCycle, Class, Dec, LINKS};
use super::state::{CellState, ZRequest};
use crate::isa::RcOp;
use fast::Plan;

pub const CELLS: usize = 64;

/// `LINE_CELLS[dir][line][pos]`: row-major cell index of position `pos` of `line` for a row
/// (`dir = 0`: line = row, pos = column) or column broadcast (`dir = 1`: line = column,
/// pos = row), architecture.md §4.2 "Targets".
pub static LINE_CELLS: [[[u8; 8]; 8]; 2] = {
    let mut t = [[[0u8; 8]; 8]; 2];
    let mut l = 0;
    while l < 8 {
        let mut p = 0;
        while p < 8 {
            t[0][l][p] = (8 * l + p) as u8;
            t[1][l][p] = (8 * p + l) as u8;
            p += 1;
        }
        l += 1;
    }
    t
};

const fn at(r: usize, c: usize) -> u8 {
    (8 * (r % 8) + (c % 8)) as u8
}

/// `NEIGHBOURS[cell][k]`: the row-major index of the cell that interconnect link `k`
/// ([`rc_cell::LINKS`] order: N, S, E, W, QR0..3, QC0..3, XR, XC) reads, architecture.md
/// §4.3; the array is a torus.
pub static NEIGHBOURS: [[u8; LINKS]; CELLS] = {
    let mut t = [[0u8; LINKS]; CELLS];
    let mut i = 0;
    while i < CELLS {
        let r = i / 8;
        let c = i % 8;
        t[i][0] = at(r + 7, c); // N: (r-1, c)
        t[i][1] = at(r + 1, c); // S: (r+1, c)
        t[i][2] = at(r, c + 1); // E: (r, c+1)
        t[i][3] = at(r, c + 7); // W: (r, c-1)
        let mut k = 0;
        while k < 4 {
            t[i][4 + k] = at(r, 4 * (c / 4) + k); // QRk
            t[i][8 + k] = at(4 * (r / 4) + k, c); // QCk
            k += 1;
        }
        t[i][12] = at(r, c ^ 4); // XR
        t[i][13] = at(r ^ 4, c); // XC
        i += 1;
    }
    t
};

/// What the cells latch at the end of a cycle (architecture.md §4.2): one context per line
/// of a broadcast and the FB bus values per cell.
#[derive(Clone, Debug)]
pub struct Latch {
    /// Direction: false = row broadcast, true = column broadcast.
    pub dir: bool,
    /// Lines that the broadcast targets.
    pub hit: [bool; 8],
    pub raw: [u32; 8],
    pub dec: [Dec; 8],
    /// Per cell (row-major); 0 where no bank drives the bus.
    pub fba: [u16; CELLS],
    pub fbb: [u16; CELLS],
    /// Some FB value is non-zero (lets the no-FB path skip clearing).
    pub fb_any: bool,
    /// The [`Plan`] of `dec` when known (copied from the context memory); `None`: worked
    /// out when latched.
    pub plan: Option<Plan>,
}

impl Default for Latch {
    fn default() -> Self {
        Latch {
            dir: false,
            hit: [false; 8],
            raw: [0; 8],
            dec: [Dec::KEEPP; 8],
            fba: [0; CELLS],
            fbb: [0; CELLS],
            fb_any: false,
            plan: Some(Plan::ALL_KEEPP),
        }
    }
}

/// Fill a [`Latch`] line with a context (used by broadcasts).
#[inline]
pub fn set_line(l: &mut Latch, line: usize, raw: u32, dec: Dec) {
    l.plan = None;
    l.hit[line] = true;
    l.raw[line] = raw;
    l.dec[line] = dec;
}

/// One context index of a context-memory block, all 8 sets: what an all-lines broadcast of
/// it delivers (set `l` to line `l`), raw and decoded, with the fast path's plans.
#[derive(Clone, Copy, Debug)]
pub struct CtxLines {
    pub raw: [u32; 8],
    pub dec: [Dec; 8],
    /// All 8 words are the same.
    pub uniform: bool,
    pub plan: Plan,
    /// `single[l]`: the plan of a broadcast of set `l` to line `l` only ([`Plan::single`]).
    pub single: [Plan; 8],
    /// `raw`/`dec` were written since `uniform`, `plan` and `single` were worked out.
    pub stale: bool,
}

impl CtxLines {
    pub const RESET: CtxLines = CtxLines {
        raw: [0; 8],
        dec: [Dec::KEEPP; 8],
        uniform: true,
        plan: Plan::ALL_KEEPP,
        single: [Plan::ALL_KEEPP; 8],
        stale: false,
    };

    /// Work out the derived fields from `raw` / `dec`.
    pub fn refresh(&mut self) {
        self.uniform = self.raw.iter().all(|&x| x == self.raw[0]);
        self.plan = Plan::of(&self.raw, &self.dec);
        for (l, p) in self.single.iter_mut().enumerate() {
            *p = Plan::single(l, &self.dec[l]);
        }
        self.stale = false;
    }
}

/// Per-cycle cell counters (architecture.md §4.3 classes of a cell-cycle).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CellCounters {
    /// Awake cell-cycles executing a non-KEEPP context that took effect (incl. PBRAN, PTARG).
    pub executed: u64,
    /// Awake cell-cycles whose op's predicate failed.
    pub predicated_off: u64,
    /// Awake cell-cycles executing KEEPP.
    pub idle: u64,
    /// Cell-cycles asleep at the start of the cycle.
    pub sleeping: u64,
    /// Sleeping cells woken by PTARG.
    pub woken: u64,
    /// Awake cells put to sleep by PBRAN.
    pub slept: u64,
    /// `wr` stored S[15:0] with S ≠ sext(S[15:0]) (docs/isa.md §1).
    pub overflow16: u64,
}

impl CellCounters {
    /// Count one cell-cycle.
    pub fn add(&mut self, c: &CellCycle) {
        match c.class {
            Class::Sleeping => self.sleeping += 1,
            Class::Idle => self.idle += 1,
            Class::PredicatedOff => self.predicated_off += 1,
            Class::Executed => self.executed += 1,
        }
        self.woken += c.woken as u64;
        self.slept += c.slept as u64;
        self.overflow16 += c.overflow16 as u64;
    }
}

/// The Z requests formed in an execute cycle, arbitrated per port.
#[derive(Clone, Copy, Debug, Default)]
pub struct ZArb {
    /// Winner per port: lowest-index cell (architecture.md §4.7).
    pub win: [Option<(u8, ZRequest)>; 2],
    /// All requests per port this cycle.
    pub count: [u32; 2],
}

impl ZArb {
    /// A request from cell `i` at line position `p`: port `p mod 2`, the lowest-index cell wins.
    #[inline(always)]
    pub fn offer(&mut self, i: usize, p: usize, req: ZRequest) {
        let port = p & 1;
        self.count[port] += 1;
        match self.win[port] {
            Some((w, _)) if (w as usize) < i => {}
            _ => self.win[port] = Some((i as u8, req)),
        }
    }
}

/// An invalid context word reached a cell.
#[derive(Clone, Copy, Debug)]
pub struct BadContext {
    pub cell: usize,
    pub word: u32,
}

/// Array state, structure of arrays, row-major cell index `8·row + col`.
#[derive(Clone, Debug)]
pub struct RcArray {
    /// Register-major: `regs[k][cell]` (a row's cells are contiguous per register).
    pub regs: [[u16; CELLS]; 16],
    pub out: [u32; CELLS],
    /// Flags and the awake bit as bytes 0/1 (vectorisable lanes).
    pub z: [u8; CELLS],
    pub n: [u8; CELLS],
    pub awake: [u8; CELLS],
    /// `awake` as a mask (bit i = cell i), kept in step with it by every write.
    awake_mask: u64,
    pub tag: [u8; CELLS],
    pub fba: [u16; CELLS],
    pub fbb: [u16; CELLS],
    /// `ztie`: the order key registers (architecture.md §7), and whether the machine has them.
    pub key: [u16; CELLS],
    pub ztie: bool,
    /// Context registers, held per line of the broadcast that loaded them (a broadcast
    /// delivers one context per line, so this is exact); untargeted lines hold KEEPP.
    pub line_raw: [u32; 8],
    pub line_dec: [Dec; 8],
    pub line_hit: [bool; 8],
    pub dir: bool,
    /// A broadcast's contexts are in the context registers (executing this cycle).
    pub loaded: bool,
    fb_any: bool,
    /// All 8 lines hold the same context (fast path 1).
    uniform: bool,
    /// The plan of `line_dec` (fast path 2).
    plan: Plan,
    /// Run the reference path instead of the fast paths (for cross-checks).
    reference: bool,
    /// The CPU runs the AVX2 build of the fast path (detected once, at construction).
    avx2: bool,
    /// Test-only: [`crate::sim::fault::ModelFault::FastShiftLogical`].
    #[cfg(feature = "fault-injection")]
    pub(super) fault_shift_logical: bool,
}

impl Default for RcArray {
    fn default() -> Self {
        RcArray::new()
    }
}

impl RcArray {
    pub fn new() -> Self {
        RcArray {
            regs: [[0; CELLS]; 16],
            out: [0; CELLS],
            z: [0; CELLS],
            n: [0; CELLS],
            awake: [1; CELLS],
            awake_mask: u64::MAX,
            tag: [0; CELLS],
            fba: [0; CELLS],
            fbb: [0; CELLS],
            key: [0; CELLS],
            ztie: false,
            line_raw: [0; 8],
            line_dec: [Dec::KEEPP; 8],
            line_hit: [false; 8],
            dir: false,
            loaded: false,
            fb_any: false,
            uniform: false,
            plan: Plan::ALL_KEEPP,
            reference: false,
            avx2: fast::has_avx2(),
            #[cfg(feature = "fault-injection")]
            fault_shift_logical: false,
        }
    }

    /// Use the reference (line-by-line) execution instead of the fast paths. Same results,
    /// slower; for cross-checking the fast paths.
    pub fn set_reference(&mut self, on: bool) {
        self.reference = on;
    }
    pub fn reference(&self) -> bool {
        self.reference
    }

    /// Line of cell `i` in the current context registers' direction.
    #[inline]
    fn line_of(&self, i: usize) -> usize {
        if self.dir {
            i % 8
        } else {
            i / 8
        }
    }

    /// One cell as the shared state type (architecture.md §5).
    pub fn cell(&self, i: usize) -> CellState {
        let l = self.line_of(i);
        let hit = self.loaded && self.line_hit[l];
        CellState {
            regs: std::array::from_fn(|k| self.regs[k][i]),
            out: self.out[i],
            z: self.z[i] != 0,
            n: self.n[i] != 0,
            awake: self.awake[i] != 0,
            tag: self.tag[i],
            ctx: if hit { self.line_raw[l] } else { 0 },
            fba: self.fba[i],
            fbb: self.fbb[i],
            dir: hit && self.dir,
            key: self.key[i],
        }
    }

    /// Overwrite a cell's data state (registers, OUT, flags, awake, tag). The context register
    /// and FB latches are left alone: they belong to the broadcast pipeline.
    pub fn poke(&mut self, i: usize, s: &CellState) {
        self.store(
            i,
            &CellState {
                tag: s.tag & 15,
                ..*s
            },
        );
    }

    /// Write back a cell's registers, OUT, flags, awake and tag.
    fn store(&mut self, i: usize, s: &CellState) {
        for k in 0..16 {
            self.regs[k][i] = s.regs[k];
        }
        self.out[i] = s.out;
        self.z[i] = s.z as u8;
        self.n[i] = s.n as u8;
        self.awake[i] = s.awake as u8;
        self.awake_mask = (self.awake_mask & !(1 << i)) | ((s.awake as u64) << i);
        self.tag[i] = s.tag;
        // Only a machine with `ztie` has the key registers.
        self.key[i] = if self.ztie { s.key } else { 0 };
    }

    pub fn awake_count(&self) -> u32 {
        self.awake.iter().map(|&a| a as u32).sum()
    }

    /// End-of-cycle latch (architecture.md §4.2): the broadcast's contexts and FB values, or,
    /// when no context reaches the cells, KEEPP and zeros.
    pub fn latch(&mut self, l: Option<&Latch>) {
        match l {
            Some(l) => {
                self.loaded = true;
                self.dir = l.dir;
                self.line_hit = l.hit;
                self.line_raw = l.raw;
                self.line_dec = l.dec;
                self.uniform = l.hit == [true; 8] && l.raw.iter().all(|&w| w == l.raw[0]);
                self.plan = l.plan.unwrap_or_else(|| Plan::of(&l.raw, &l.dec));
                if l.fb_any || self.fb_any {
                    self.fba = l.fba;
                    self.fbb = l.fbb;
                }
                self.fb_any = l.fb_any;
            }
            None => {
                // Only `loaded` matters: with it clear nothing reads the line contexts
                // (execution runs KEEPP, [`RcArray::cell`] reports no context) and the next
                // latch overwrites them all.
                self.loaded = false;
                if self.fb_any {
                    self.fba = [0; CELLS];
                    self.fbb = [0; CELLS];
                    self.fb_any = false;
                }
            }
        }
    }

    /// End-of-cycle latch of a cbcast to all lines (no FB data): line `l` gets set `l` of
    /// the context. The same as [`RcArray::latch`] with the equivalent [`Latch`].
    #[inline]
    pub fn latch_lines(&mut self, dir: bool, c: &CtxLines) {
        self.loaded = true;
        self.dir = dir;
        self.line_hit = [true; 8];
        self.line_raw = c.raw;
        self.line_dec = c.dec;
        self.uniform = c.uniform;
        self.plan = c.plan;
        if self.fb_any {
            self.fba = [0; CELLS];
            self.fbb = [0; CELLS];
            self.fb_any = false;
        }
    }

    /// Execute the context registers for one cycle (architecture.md §4.3). Reads the state at
    /// the start of the cycle, updates it in place; Z requests go to `zarb`. The reference
    /// path or, unless [`RcArray::set_reference`], the fast paths ([`fast`]): the same
    /// effect, counters included.
    pub fn execute(&mut self, cnt: &mut CellCounters, zarb: &mut ZArb) -> Result<(), BadContext> {
        if !self.loaded {
            // No broadcast reached the cells: every cell runs KEEPP.
            let aw = self.awake_bits().count_ones() as u64;
            cnt.idle += aw;
            cnt.sleeping += CELLS as u64 - aw;
            return Ok(());
        }
        if self.reference {
            return self.execute_reference(cnt, zarb);
        }
        self.execute_fast(cnt, zarb)
    }

    /// The reference path of [`RcArray::execute`] (context registers loaded): lines in
    /// order; an invalid line ends the cycle with an error, PBRAN, PTARG and ZSTOR lines
    /// take effect as they come, the ordinary lines run once all lines are checked (as in
    /// the fast paths; lines are disjoint, so the order only matters for the state an error
    /// leaves behind).
    fn execute_reference(
        &mut self,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) -> Result<(), BadContext> {
        let outs = self.outs();
        let dir = self.dir as usize;
        let mut ordinary = [false; 8];
        for l in 0..8 {
            match self.line_dec[l].op {
                None => {
                    return Err(BadContext {
                        cell: LINE_CELLS[dir][l][0] as usize,
                        word: self.line_raw[l],
                    })
                }
                Some(RcOp::Keepp | RcOp::Pbran | RcOp::Ptarg | RcOp::Zstor) => {
                    self.step_line(l, &outs, cnt, zarb)
                }
                Some(_) => ordinary[l] = true,
            }
        }
        for l in 0..8 {
            if ordinary[l] {
                self.step_line(l, &outs, cnt, zarb);
            }
        }
        Ok(())
    }

    /// Line `l`'s cells, one by one, through [`rc_cell::step`]; other cells' OUT as at the
    /// start of the cycle (`outs`).
    fn step_line(
        &mut self,
        l: usize,
        outs: &[u16; CELLS],
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) {
        let d = self.line_dec[l];
        for (p, &i) in LINE_CELLS[self.dir as usize][l].iter().enumerate() {
            let i = i as usize;
            let buses = Buses {
                links: std::array::from_fn(|k| outs[NEIGHBOURS[i][k] as usize]),
                fba: self.fba[i],
                fbb: self.fbb[i],
                ztie: self.ztie,
            };
            let mut c = self.cell(i);
            if let Some(r) = rc_cell::step(&d, &mut c, &buses, p) {
                self.store(i, &c);
                cnt.add(&r);
                if let Some(req) = r.z {
                    zarb.offer(i, p, req);
                }
            }
        }
    }

    /// OUT[15:0] of every cell (what neighbour, quadrant, express and OUT sources read).
    #[inline(always)]
    fn outs(&self) -> [u16; CELLS] {
        let mut o = [0u16; CELLS];
        for i in 0..CELLS {
            o[i] = self.out[i] as u16;
        }
        o
    }
}
