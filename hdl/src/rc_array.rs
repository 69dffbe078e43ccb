//! `RcArray`: the 8 x 8 array of [`RcCell`]s and its interconnect (docs/architecture.md
//! §4.2, §4.3, §4.7): the neighbour, quadrant and express-lane routes of every cell's
//! `OUT[15:0]`, context delivery by line (row or column) with the FB distribution, ZSTOR
//! arbitration onto the two Z ports (position parity, lowest index wins), and the read
//! paths of `rcrisc`, `wfb` and `rcawk`. Cell `i = 8 * row + col`; index arithmetic is
//! evaluated per unrolled loop iteration by rust-hdl's generator, so the row of cell `i` is
//! written `(i - i % 8) / 8`. The wide selections are trees, not compare-and-mux chains:
//! `rcrisc` is a binary tree on the bits of the cell index and each Z port a priority tree
//! (a node takes its lower half when that half requests), so their depth is 6, not 64, and
//! the context is masked once per line rather than once per cell (docs/synthesis.md).

use crate::rc_cell::{CellSnapshot, RcCell};
use rust_hdl::prelude::*;

pub const CELLS: usize = 64;

#[derive(LogicBlock)]
pub struct RcArray {
    pub clock: Signal<In, Clock>,

    // ---- context delivery: what the cells latch at the end of this cycle -----------------
    /// Broadcast direction: 0 = lines are rows, 1 = lines are columns.
    pub bc_dir: Signal<In, Bit>,
    /// Lines that receive a context this cycle (all 0 when nothing is delivered).
    pub bc_line_en: [Signal<In, Bit>; 8],
    /// The context word of each line.
    pub bc_ctx: [Signal<In, Bits<32>>; 8],
    /// FB buses: driven flags and the 8 consecutive entries `addr + k` of bank 0 / bank 1.
    pub bc_fba_en: Signal<In, Bit>,
    pub bc_fbb_en: Signal<In, Bit>,
    pub bc_fba: [Signal<In, Bits<16>>; 8],
    pub bc_fbb: [Signal<In, Bits<16>>; 8],
    /// Distribution: one datum per line (dist 1) / per position (dist 2); neither = dist 0.
    pub bc_per_line: Signal<In, Bit>,
    pub bc_per_pos: Signal<In, Bit>,

    // ---- read paths -----------------------------------------------------------------------
    /// `rcrisc`: the cell `8 * row + col` and its OUT.
    pub sel_cell: Signal<In, Bits<6>>,
    pub sel_out: Signal<Out, Bits<32>>,
    /// `wfb`: line `line_sel` in direction `line_dir`; `line_out[p]` = OUT[15:0] at position p.
    pub line_sel: Signal<In, Bits<3>>,
    pub line_dir: Signal<In, Bit>,
    pub line_out: [Signal<Out, Bits<16>>; 8],
    /// `rcawk`: number of awake cells.
    pub awake_count: Signal<Out, Bits<7>>,

    // ---- Z-buffer requests after arbitration (port = position parity) ----------------------
    pub z0_valid: Signal<Out, Bit>,
    pub z0_x: Signal<Out, Bits<16>>,
    pub z0_y: Signal<Out, Bits<16>>,
    pub z0_z: Signal<Out, Bits<16>>,
    pub z0_colour: Signal<Out, Bits<24>>,
    pub z1_valid: Signal<Out, Bit>,
    pub z1_x: Signal<Out, Bits<16>>,
    pub z1_y: Signal<Out, Bits<16>>,
    pub z1_z: Signal<Out, Bits<16>>,
    pub z1_colour: Signal<Out, Bits<24>>,
    /// `ztie`: the winners' order keys (the tree carries them above the colour bits).
    pub z0_key: Signal<Out, Bits<16>>,
    pub z1_key: Signal<Out, Bits<16>>,

    /// Cell `8 * row + col` (a Vec: 64 cells are too big for the stack).
    pub cells: Cells,

    /// Row and column of cell i, tied to the cells' position inputs.
    row_of: Vec<Constant<Bits<3>>>,
    col_of: Vec<Constant<Bits<3>>>,
    /// Cell i is on an enabled line; its line's context and bus entries.
    tgt: [Signal<Local, Bit>; CELLS],
    ctx_sel: [Signal<Local, Bits<32>>; CELLS],
    fba_sel: [Signal<Local, Bits<16>>; CELLS],
    fbb_sel: [Signal<Local, Bits<16>>; CELLS],
    /// Each line's context, zero on a line that receives none.
    ctx_line: [Signal<Local, Bits<32>>; 8],
    /// rcrisc: a binary tree over the 64 OUTs on the bits of `sel_cell` (bit 0 first).
    sel_t1: [Signal<Local, Bits<32>>; 32],
    sel_t2: [Signal<Local, Bits<32>>; 16],
    sel_t3: [Signal<Local, Bits<32>>; 8],
    sel_t4: [Signal<Local, Bits<32>>; 4],
    sel_t5: [Signal<Local, Bits<32>>; 2],
    /// ZSTOR arbitration as a priority tree per port (`p`): leaf i requests port p; a node
    /// takes its lower half when that half has a request (valid `v`, x, y, z, colour `c`).
    zr0: [Signal<Local, Bit>; CELLS],
    zr1: [Signal<Local, Bit>; CELLS],
    z0v1: [Signal<Local, Bit>; 32],
    z0x1: [Signal<Local, Bits<16>>; 32],
    z0y1: [Signal<Local, Bits<16>>; 32],
    z0z1: [Signal<Local, Bits<16>>; 32],
    z0c1: [Signal<Local, Bits<40>>; 32],
    z1v1: [Signal<Local, Bit>; 32],
    z1x1: [Signal<Local, Bits<16>>; 32],
    z1y1: [Signal<Local, Bits<16>>; 32],
    z1z1: [Signal<Local, Bits<16>>; 32],
    z1c1: [Signal<Local, Bits<40>>; 32],
    z0v2: [Signal<Local, Bit>; 16],
    z0x2: [Signal<Local, Bits<16>>; 16],
    z0y2: [Signal<Local, Bits<16>>; 16],
    z0z2: [Signal<Local, Bits<16>>; 16],
    z0c2: [Signal<Local, Bits<40>>; 16],
    z1v2: [Signal<Local, Bit>; 16],
    z1x2: [Signal<Local, Bits<16>>; 16],
    z1y2: [Signal<Local, Bits<16>>; 16],
    z1z2: [Signal<Local, Bits<16>>; 16],
    z1c2: [Signal<Local, Bits<40>>; 16],
    z0v3: [Signal<Local, Bit>; 8],
    z0x3: [Signal<Local, Bits<16>>; 8],
    z0y3: [Signal<Local, Bits<16>>; 8],
    z0z3: [Signal<Local, Bits<16>>; 8],
    z0c3: [Signal<Local, Bits<40>>; 8],
    z1v3: [Signal<Local, Bit>; 8],
    z1x3: [Signal<Local, Bits<16>>; 8],
    z1y3: [Signal<Local, Bits<16>>; 8],
    z1z3: [Signal<Local, Bits<16>>; 8],
    z1c3: [Signal<Local, Bits<40>>; 8],
    z0v4: [Signal<Local, Bit>; 4],
    z0x4: [Signal<Local, Bits<16>>; 4],
    z0y4: [Signal<Local, Bits<16>>; 4],
    z0z4: [Signal<Local, Bits<16>>; 4],
    z0c4: [Signal<Local, Bits<40>>; 4],
    z1v4: [Signal<Local, Bit>; 4],
    z1x4: [Signal<Local, Bits<16>>; 4],
    z1y4: [Signal<Local, Bits<16>>; 4],
    z1z4: [Signal<Local, Bits<16>>; 4],
    z1c4: [Signal<Local, Bits<40>>; 4],
    z0v5: [Signal<Local, Bit>; 2],
    z0x5: [Signal<Local, Bits<16>>; 2],
    z0y5: [Signal<Local, Bits<16>>; 2],
    z0z5: [Signal<Local, Bits<16>>; 2],
    z0c5: [Signal<Local, Bits<40>>; 2],
    z1v5: [Signal<Local, Bit>; 2],
    z1x5: [Signal<Local, Bits<16>>; 2],
    z1y5: [Signal<Local, Bits<16>>; 2],
    z1z5: [Signal<Local, Bits<16>>; 2],
    z1c5: [Signal<Local, Bits<40>>; 2],
    /// Read paths and arbitration winners before they go to the outputs.
    sel: Signal<Local, Bits<32>>,
    line: [Signal<Local, Bits<16>>; 8],
    w0: Signal<Local, Bit>,
    w0_x: Signal<Local, Bits<16>>,
    w0_y: Signal<Local, Bits<16>>,
    w0_z: Signal<Local, Bits<16>>,
    w0_colour: Signal<Local, Bits<40>>,
    w1: Signal<Local, Bit>,
    w1_x: Signal<Local, Bits<16>>,
    w1_y: Signal<Local, Bits<16>>,
    w1_z: Signal<Local, Bits<16>>,
    w1_colour: Signal<Local, Bits<40>>,
    /// The FB datum index is the cell's row / column (else entry offset 0).
    by_row: Signal<Local, Bit>,
    by_col: Signal<Local, Bit>,
    count: Signal<Local, Bits<7>>,

    /// Simulation only: `logic` has run at least once.
    _evaluated: bool,
    /// Simulation only: the evaluation shortcuts are on ([`RcArray::set_eval_shortcuts`]).
    _shortcut: bool,
}

impl RcArray {
    /// The array of a machine with or without the `ztie` extension (a constant of each cell).
    pub fn with_ztie(ztie: bool) -> Self {
        let mut a = Self::default();
        for i in 0..CELLS {
            a.cells[i].set_ztie(ztie);
        }
        a
    }
}

impl Default for RcArray {
    fn default() -> Self {
        Self {
            clock: Default::default(),
            bc_dir: Default::default(),
            bc_line_en: Default::default(),
            bc_ctx: Default::default(),
            bc_fba_en: Default::default(),
            bc_fbb_en: Default::default(),
            bc_fba: Default::default(),
            bc_fbb: Default::default(),
            bc_per_line: Default::default(),
            bc_per_pos: Default::default(),
            sel_cell: Default::default(),
            sel_out: Default::default(),
            line_sel: Default::default(),
            line_dir: Default::default(),
            line_out: Default::default(),
            awake_count: Default::default(),
            z0_valid: Default::default(),
            z0_x: Default::default(),
            z0_y: Default::default(),
            z0_z: Default::default(),
            z0_colour: Default::default(),
            z1_valid: Default::default(),
            z1_x: Default::default(),
            z1_y: Default::default(),
            z1_z: Default::default(),
            z1_colour: Default::default(),
            z0_key: Default::default(),
            z1_key: Default::default(),
            cells: Cells::new((0..CELLS).map(|i| RcCell::new(i / 8, i % 8)).collect()),
            row_of: (0..CELLS)
                .map(|i| Constant::new(((i / 8) as u64).into()))
                .collect(),
            col_of: (0..CELLS)
                .map(|i| Constant::new(((i % 8) as u64).into()))
                .collect(),
            tgt: std::array::from_fn(|_| Default::default()),
            ctx_sel: std::array::from_fn(|_| Default::default()),
            fba_sel: std::array::from_fn(|_| Default::default()),
            fbb_sel: std::array::from_fn(|_| Default::default()),
            ctx_line: Default::default(),
            sel_t1: Default::default(),
            sel_t2: Default::default(),
            sel_t3: Default::default(),
            sel_t4: Default::default(),
            sel_t5: Default::default(),
            zr0: std::array::from_fn(|_| Default::default()),
            zr1: std::array::from_fn(|_| Default::default()),
            z0v1: Default::default(),
            z0x1: Default::default(),
            z0y1: Default::default(),
            z0z1: Default::default(),
            z0c1: Default::default(),
            z1v1: Default::default(),
            z1x1: Default::default(),
            z1y1: Default::default(),
            z1z1: Default::default(),
            z1c1: Default::default(),
            z0v2: Default::default(),
            z0x2: Default::default(),
            z0y2: Default::default(),
            z0z2: Default::default(),
            z0c2: Default::default(),
            z1v2: Default::default(),
            z1x2: Default::default(),
            z1y2: Default::default(),
            z1z2: Default::default(),
            z1c2: Default::default(),
            z0v3: Default::default(),
            z0x3: Default::default(),
            z0y3: Default::default(),
            z0z3: Default::default(),
            z0c3: Default::default(),
            z1v3: Default::default(),
            z1x3: Default::default(),
            z1y3: Default::default(),
            z1z3: Default::default(),
            z1c3: Default::default(),
            z0v4: Default::default(),
            z0x4: Default::default(),
            z0y4: Default::default(),
            z0z4: Default::default(),
            z0c4: Default::default(),
            z1v4: Default::default(),
            z1x4: Default::default(),
            z1y4: Default::default(),
            z1z4: Default::default(),
            z1c4: Default::default(),
            z0v5: Default::default(),
            z0x5: Default::default(),
            z0y5: Default::default(),
            z0z5: Default::default(),
            z0c5: Default::default(),
            z1v5: Default::default(),
            z1x5: Default::default(),
            z1y5: Default::default(),
            z1z5: Default::default(),
            z1c5: Default::default(),
            sel: Default::default(),
            line: Default::default(),
            w0: Default::default(),
            w0_x: Default::default(),
            w0_y: Default::default(),
            w0_z: Default::default(),
            w0_colour: Default::default(),
            w1: Default::default(),
            w1_x: Default::default(),
            w1_y: Default::default(),
            w1_z: Default::default(),
            w1_colour: Default::default(),
            by_row: Default::default(),
            by_col: Default::default(),
            count: Default::default(),
            _evaluated: false,
            _shortcut: true,
        }
    }
}

/// The array's cells, as a `Vec<RcCell>` (same names, same Verilog), with a faster
/// simulation step. A settle iteration skips a cell that is *settled* (its last update
/// changed nothing in it) and has nothing new to take: no input pending
/// ([`RcCell::inputs_pending`]) and, in the first iteration of a settle, its flip-flops as
/// it left them (a test may poke them between settles). Updating such a cell would
/// recompute what it holds, so the result is the same. A cell settles after 2-3 of the
/// ~6 iterations of a clock phase; the rest are spent on the array, the CM and the FB.
/// [`RcArray::set_eval_shortcuts`] turns the skip off.
pub struct Cells {
    cells: Vec<RcCell>,
    /// Skip settled cells (the evaluation shortcut; on by default).
    shortcut: bool,
    settled: Vec<bool>,
    /// Each settled cell's flip-flops after its last update.
    state: Vec<CellSnapshot>,
    /// Something changed in the last iteration.
    changed: bool,
    /// Some cell's OUT changed in the last iteration (neighbour inputs may be pending).
    out_changed: bool,
    /// The last `has_changed` said no: the next iteration starts a settle.
    fresh: std::cell::Cell<bool>,
}

impl Cells {
    fn new(cells: Vec<RcCell>) -> Self {
        let n = cells.len();
        Self {
            cells,
            shortcut: true,
            settled: vec![false; n],
            state: vec![CellSnapshot::default(); n],
            changed: true,
            out_changed: true,
            fresh: std::cell::Cell::new(true),
        }
    }
}

impl std::ops::Deref for Cells {
    type Target = Vec<RcCell>;
    fn deref(&self) -> &Vec<RcCell> {
        &self.cells
    }
}

impl std::ops::DerefMut for Cells {
    fn deref_mut(&mut self) -> &mut Vec<RcCell> {
        // The array's logic writes the cells' inputs (`next`) through here every iteration;
        // a pending input makes the cell update (`inputs_pending`).
        &mut self.cells
    }
}

impl Logic for Cells {
    fn update(&mut self) {}
}

impl Block for Cells {
    fn connect_all(&mut self) {
        self.cells.connect_all();
    }

    fn update_all(&mut self) {
        let skip = self.shortcut;
        let (fresh, neighbours) = (self.fresh.replace(false), self.out_changed);
        let (mut changed, mut out_changed) = (false, false);
        let cells = self
            .cells
            .iter_mut()
            .zip(&mut self.settled)
            .zip(&mut self.state);
        for ((c, settled), state) in cells {
            if skip && *settled && !c.inputs_pending(neighbours) && (!fresh || c.state() == *state)
            {
                continue;
            }
            c.update_all();
            let ch = c.has_changed();
            *settled = !ch;
            if !ch {
                *state = c.state();
            }
            changed |= ch;
            out_changed |= c.out16.changed;
        }
        self.changed = changed;
        self.out_changed = out_changed;
    }

    fn has_changed(&self) -> bool {
        // A skipped cell's signals all had `changed` clear already.
        if !self.changed {
            self.fresh.set(true);
        }
        self.changed
    }

    fn accept(&self, name: &str, probe: &mut dyn Probe) {
        self.cells.accept(name, probe);
    }
}

impl Logic for RcArray {
    /// Simulation shortcut, exact (like the cells'): the logic is a function of the array's
    /// inputs and the cells' outputs, so when neither changed in the last settle iteration
    /// it would rewrite the same values. The Verilog is that of [`RcArray::logic`].
    fn update(&mut self) {
        let shortcut = self._shortcut;
        if self._evaluated && shortcut && !self.reads_changed() {
            return;
        }
        self._evaluated = true;
        self.logic();
        if shortcut && self.clock.changed {
            // The cells see the edge in this iteration (they update after the array).
            for c in self.cells.iter_mut() {
                c.clock.update_all();
            }
        }
    }
    fn connect(&mut self) {
        RcArray::connect(self);
    }
    fn hdl(&self) -> Verilog {
        RcArray::hdl(self)
    }
}

impl RcArray {
    /// Turns the evaluation shortcuts of the array, its skipping of settled cells and every
    /// cell's on or off (simulation only: none changes a value).
    pub fn set_eval_shortcuts(&mut self, on: bool) {
        self._shortcut = on;
        self._evaluated = false;
        self.cells.shortcut = on;
        self.cells.settled.iter_mut().for_each(|s| *s = false);
        for c in self.cells.cells.iter_mut() {
            c.set_eval_shortcuts(on);
        }
    }

    /// Are the array's evaluation shortcuts (and every cell's) on?
    pub fn eval_shortcuts(&self) -> bool {
        self._shortcut && self.cells.shortcut && self.cells.iter().all(|c| c.eval_shortcuts())
    }

    /// Did an input of the array, or anything in a cell, change in the last settle
    /// iteration? (The constants `row_of`, `col_of` never do.)
    fn reads_changed(&self) -> bool {
        self.cells.changed
            || self.clock.changed
            || self.bc_dir.changed
            || self.bc_fba_en.changed
            || self.bc_fbb_en.changed
            || self.bc_per_line.changed
            || self.bc_per_pos.changed
            || self.sel_cell.changed
            || self.line_sel.changed
            || self.line_dir.changed
            || self.bc_line_en.iter().any(|s| s.changed)
            || self.bc_ctx.iter().any(|s| s.changed)
            || self.bc_fba.iter().any(|s| s.changed)
            || self.bc_fbb.iter().any(|s| s.changed)
    }

    #[hdl_gen]
    fn logic(&mut self) {
        // Dist 1 (per line) indexes by the line, dist 2 (per cell) by the position; which of
        // row / column that is depends on the direction.
        self.by_row.next = (self.bc_per_line.val() & !self.bc_dir.val())
            | (self.bc_per_pos.val() & self.bc_dir.val());
        self.by_col.next = (self.bc_per_line.val() & self.bc_dir.val())
            | (self.bc_per_pos.val() & !self.bc_dir.val());

        // Untargeted cells latch KEEPP (0): the context is masked once per line.
        for l in 0..8 {
            self.ctx_line[l].next = 0.into();
            if self.bc_line_en[l].val() {
                self.ctx_line[l].next = self.bc_ctx[l].val();
            }
        }

        for i in 0..64 {
            self.cells[i].clock.next = self.clock.val();
            self.cells[i].row.next = self.row_of[i].val();
            self.cells[i].col.next = self.col_of[i].val();

            // ---- interconnect (torus) ----
            self.cells[i].north.next = self.cells[(i + 56) % 64].out16.val();
            self.cells[i].south.next = self.cells[(i + 8) % 64].out16.val();
            self.cells[i].east.next = self.cells[i - i % 8 + (i + 1) % 8].out16.val();
            self.cells[i].west.next = self.cells[i - i % 8 + (i + 7) % 8].out16.val();
            self.cells[i].qr0.next = self.cells[i - i % 4].out16.val();
            self.cells[i].qr1.next = self.cells[i - i % 4 + 1].out16.val();
            self.cells[i].qr2.next = self.cells[i - i % 4 + 2].out16.val();
            self.cells[i].qr3.next = self.cells[i - i % 4 + 3].out16.val();
            self.cells[i].qc0.next = self.cells[i - i % 32 + i % 8].out16.val();
            self.cells[i].qc1.next = self.cells[i - i % 32 + 8 + i % 8].out16.val();
            self.cells[i].qc2.next = self.cells[i - i % 32 + 16 + i % 8].out16.val();
            self.cells[i].qc3.next = self.cells[i - i % 32 + 24 + i % 8].out16.val();
            self.cells[i].xr.next = self.cells[i - i % 8 + (i + 4) % 8].out16.val();
            self.cells[i].xc.next = self.cells[(i + 32) % 64].out16.val();

            // ---- context delivery: line = row (dir 0) or column (dir 1) ----
            // Each cell input is written once (see RcCell's docs on glitches).
            if self.bc_dir.val() {
                self.tgt[i].next = self.bc_line_en[i % 8].val();
                self.ctx_sel[i].next = self.ctx_line[i % 8].val();
            } else {
                self.tgt[i].next = self.bc_line_en[(i - i % 8) / 8].val();
                self.ctx_sel[i].next = self.ctx_line[(i - i % 8) / 8].val();
            }
            if self.by_row.val() {
                self.fba_sel[i].next = self.bc_fba[(i - i % 8) / 8].val();
                self.fbb_sel[i].next = self.bc_fbb[(i - i % 8) / 8].val();
            } else if self.by_col.val() {
                self.fba_sel[i].next = self.bc_fba[i % 8].val();
                self.fbb_sel[i].next = self.bc_fbb[i % 8].val();
            } else {
                self.fba_sel[i].next = self.bc_fba[0].val();
                self.fbb_sel[i].next = self.bc_fbb[0].val();
            }
            // Untargeted cells latch KEEPP, direction 0; undriven buses latch 0.
            self.cells[i].dir_in.next = self.tgt[i].val() & self.bc_dir.val();
            self.cells[i].ctx_in.next = self.ctx_sel[i].val();
            if self.tgt[i].val() & self.bc_fba_en.val() {
                self.cells[i].fba_in.next = self.fba_sel[i].val();
            } else {
                self.cells[i].fba_in.next = 0.into();
            }
            if self.tgt[i].val() & self.bc_fbb_en.val() {
                self.cells[i].fbb_in.next = self.fbb_sel[i].val();
            } else {
                self.cells[i].fbb_in.next = 0.into();
            }
        }

        // ---- rcrisc / rcawk ----
        self.count.next = 0.into();
        for i in 0..64 {
            self.count.next = self.count.val() + self.cells[i].awake.val();
        }
        for j in 0..32 {
            self.sel_t1[j].next = self.cells[2 * j].out.val();
            if self.sel_cell.val().get_bit(0) {
                self.sel_t1[j].next = self.cells[2 * j + 1].out.val();
            }
        }
        for j in 0..16 {
            self.sel_t2[j].next = self.sel_t1[2 * j].val();
            if self.sel_cell.val().get_bit(1) {
                self.sel_t2[j].next = self.sel_t1[2 * j + 1].val();
            }
        }
        for j in 0..8 {
            self.sel_t3[j].next = self.sel_t2[2 * j].val();
            if self.sel_cell.val().get_bit(2) {
                self.sel_t3[j].next = self.sel_t2[2 * j + 1].val();
            }
        }
        for j in 0..4 {
            self.sel_t4[j].next = self.sel_t3[2 * j].val();
            if self.sel_cell.val().get_bit(3) {
                self.sel_t4[j].next = self.sel_t3[2 * j + 1].val();
            }
        }
        for j in 0..2 {
            self.sel_t5[j].next = self.sel_t4[2 * j].val();
            if self.sel_cell.val().get_bit(4) {
                self.sel_t5[j].next = self.sel_t4[2 * j + 1].val();
            }
        }
        self.sel.next = self.sel_t5[0].val();
        if self.sel_cell.val().get_bit(5) {
            self.sel.next = self.sel_t5[1].val();
        }
        self.sel_out.next = self.sel.val();
        self.awake_count.next = self.count.val();

        // ---- wfb: the OUTs of one line by position p ----
        for p in 0..8 {
            self.line[p].next = 0.into();
            for l in 0..8 {
                if self.line_sel.val().index() == l {
                    if self.line_dir.val() {
                        self.line[p].next = self.cells[8 * p + l].out16.val();
                    } else {
                        self.line[p].next = self.cells[8 * l + p].out16.val();
                    }
                }
            }
            self.line_out[p].next = self.line[p].val();
        }

        // ---- ZSTOR arbitration: per port a priority tree, so the lowest index wins ----
        for i in 0..64 {
            self.zr0[i].next = self.cells[i].zreq.val() & !self.cells[i].zport.val();
            self.zr1[i].next = self.cells[i].zreq.val() & self.cells[i].zport.val();
        }
        for j in 0..32 {
            self.z0v1[j].next = self.zr0[2 * j].val() | self.zr0[2 * j + 1].val();
            self.z0x1[j].next = self.cells[2 * j + 1].zx.val();
            self.z0y1[j].next = self.cells[2 * j + 1].zy.val();
            self.z0z1[j].next = self.cells[2 * j + 1].zz.val();
            self.z0c1[j].next = self.cells[2 * j + 1].zck.val();
            if self.zr0[2 * j].val() {
                self.z0x1[j].next = self.cells[2 * j].zx.val();
                self.z0y1[j].next = self.cells[2 * j].zy.val();
                self.z0z1[j].next = self.cells[2 * j].zz.val();
                self.z0c1[j].next = self.cells[2 * j].zck.val();
            }
            self.z1v1[j].next = self.zr1[2 * j].val() | self.zr1[2 * j + 1].val();
            self.z1x1[j].next = self.cells[2 * j + 1].zx.val();
            self.z1y1[j].next = self.cells[2 * j + 1].zy.val();
            self.z1z1[j].next = self.cells[2 * j + 1].zz.val();
            self.z1c1[j].next = self.cells[2 * j + 1].zck.val();
            if self.zr1[2 * j].val() {
                self.z1x1[j].next = self.cells[2 * j].zx.val();
                self.z1y1[j].next = self.cells[2 * j].zy.val();
                self.z1z1[j].next = self.cells[2 * j].zz.val();
                self.z1c1[j].next = self.cells[2 * j].zck.val();
            }
        }
        for j in 0..16 {
            self.z0v2[j].next = self.z0v1[2 * j].val() | self.z0v1[2 * j + 1].val();
            self.z0x2[j].next = self.z0x1[2 * j + 1].val();
            self.z0y2[j].next = self.z0y1[2 * j + 1].val();
            self.z0z2[j].next = self.z0z1[2 * j + 1].val();
            self.z0c2[j].next = self.z0c1[2 * j + 1].val();
            if self.z0v1[2 * j].val() {
                self.z0x2[j].next = self.z0x1[2 * j].val();
                self.z0y2[j].next = self.z0y1[2 * j].val();
                self.z0z2[j].next = self.z0z1[2 * j].val();
                self.z0c2[j].next = self.z0c1[2 * j].val();
            }
            self.z1v2[j].next = self.z1v1[2 * j].val() | self.z1v1[2 * j + 1].val();
            self.z1x2[j].next = self.z1x1[2 * j + 1].val();
            self.z1y2[j].next = self.z1y1[2 * j + 1].val();
            self.z1z2[j].next = self.z1z1[2 * j + 1].val();
            self.z1c2[j].next = self.z1c1[2 * j + 1].val();
            if self.z1v1[2 * j].val() {
                self.z1x2[j].next = self.z1x1[2 * j].val();
                self.z1y2[j].next = self.z1y1[2 * j].val();
                self.z1z2[j].next = self.z1z1[2 * j].val();
                self.z1c2[j].next = self.z1c1[2 * j].val();
            }
        }
        for j in 0..8 {
            self.z0v3[j].next = self.z0v2[2 * j].val() | self.z0v2[2 * j + 1].val();
            self.z0x3[j].next = self.z0x2[2 * j + 1].val();
            self.z0y3[j].next = self.z0y2[2 * j + 1].val();
            self.z0z3[j].next = self.z0z2[2 * j + 1].val();
            self.z0c3[j].next = self.z0c2[2 * j + 1].val();
            if self.z0v2[2 * j].val() {
                self.z0x3[j].next = self.z0x2[2 * j].val();
                self.z0y3[j].next = self.z0y2[2 * j].val();
                self.z0z3[j].next = self.z0z2[2 * j].val();
                self.z0c3[j].next = self.z0c2[2 * j].val();
            }
            self.z1v3[j].next = self.z1v2[2 * j].val() | self.z1v2[2 * j + 1].val();
            self.z1x3[j].next = self.z1x2[2 * j + 1].val();
            self.z1y3[j].next = self.z1y2[2 * j + 1].val();
            self.z1z3[j].next = self.z1z2[2 * j + 1].val();
            self.z1c3[j].next = self.z1c2[2 * j + 1].val();
            if self.z1v2[2 * j].val() {
                self.z1x3[j].next = self.z1x2[2 * j].val();
                self.z1y3[j].next = self.z1y2[2 * j].val();
                self.z1z3[j].next = self.z1z2[2 * j].val();
                self.z1c3[j].next = self.z1c2[2 * j].val();
            }
        }
        for j in 0..4 {
            self.z0v4[j].next = self.z0v3[2 * j].val() | self.z0v3[2 * j + 1].val();
            self.z0x4[j].next = self.z0x3[2 * j + 1].val();
            self.z0y4[j].next = self.z0y3[2 * j + 1].val();
            self.z0z4[j].next = self.z0z3[2 * j + 1].val();
            self.z0c4[j].next = self.z0c3[2 * j + 1].val();
            if self.z0v3[2 * j].val() {
                self.z0x4[j].next = self.z0x3[2 * j].val();
                self.z0y4[j].next = self.z0y3[2 * j].val();
                self.z0z4[j].next = self.z0z3[2 * j].val();
                self.z0c4[j].next = self.z0c3[2 * j].val();
            }
            self.z1v4[j].next = self.z1v3[2 * j].val() | self.z1v3[2 * j + 1].val();
            self.z1x4[j].next = self.z1x3[2 * j + 1].val();
            self.z1y4[j].next = self.z1y3[2 * j + 1].val();
            self.z1z4[j].next = self.z1z3[2 * j + 1].val();
            self.z1c4[j].next = self.z1c3[2 * j + 1].val();
            if self.z1v3[2 * j].val() {
                self.z1x4[j].next = self.z1x3[2 * j].val();
                self.z1y4[j].next = self.z1y3[2 * j].val();
                self.z1z4[j].next = self.z1z3[2 * j].val();
                self.z1c4[j].next = self.z1c3[2 * j].val();
            }
        }
        for j in 0..2 {
            self.z0v5[j].next = self.z0v4[2 * j].val() | self.z0v4[2 * j + 1].val();
            self.z0x5[j].next = self.z0x4[2 * j + 1].val();
            self.z0y5[j].next = self.z0y4[2 * j + 1].val();
            self.z0z5[j].next = self.z0z4[2 * j + 1].val();
            self.z0c5[j].next = self.z0c4[2 * j + 1].val();
            if self.z0v4[2 * j].val() {
                self.z0x5[j].next = self.z0x4[2 * j].val();
                self.z0y5[j].next = self.z0y4[2 * j].val();
                self.z0z5[j].next = self.z0z4[2 * j].val();
                self.z0c5[j].next = self.z0c4[2 * j].val();
            }
            self.z1v5[j].next = self.z1v4[2 * j].val() | self.z1v4[2 * j + 1].val();
            self.z1x5[j].next = self.z1x4[2 * j + 1].val();
            self.z1y5[j].next = self.z1y4[2 * j + 1].val();
            self.z1z5[j].next = self.z1z4[2 * j + 1].val();
            self.z1c5[j].next = self.z1c4[2 * j + 1].val();
            if self.z1v4[2 * j].val() {
                self.z1x5[j].next = self.z1x4[2 * j].val();
                self.z1y5[j].next = self.z1y4[2 * j].val();
                self.z1z5[j].next = self.z1z4[2 * j].val();
                self.z1c5[j].next = self.z1c4[2 * j].val();
            }
        }
        self.w0.next = self.z0v5[0].val() | self.z0v5[1].val();
        self.w0_x.next = 0.into();
        self.w0_y.next = 0.into();
        self.w0_z.next = 0.into();
        self.w0_colour.next = 0.into();
        if self.z0v5[0].val() {
            self.w0_x.next = self.z0x5[0].val();
            self.w0_y.next = self.z0y5[0].val();
            self.w0_z.next = self.z0z5[0].val();
            self.w0_colour.next = self.z0c5[0].val();
        } else if self.z0v5[1].val() {
            self.w0_x.next = self.z0x5[1].val();
            self.w0_y.next = self.z0y5[1].val();
            self.w0_z.next = self.z0z5[1].val();
            self.w0_colour.next = self.z0c5[1].val();
        }
        self.w1.next = self.z1v5[0].val() | self.z1v5[1].val();
        self.w1_x.next = 0.into();
        self.w1_y.next = 0.into();
        self.w1_z.next = 0.into();
        self.w1_colour.next = 0.into();
        if self.z1v5[0].val() {
            self.w1_x.next = self.z1x5[0].val();
            self.w1_y.next = self.z1y5[0].val();
            self.w1_z.next = self.z1z5[0].val();
            self.w1_colour.next = self.z1c5[0].val();
        } else if self.z1v5[1].val() {
            self.w1_x.next = self.z1x5[1].val();
            self.w1_y.next = self.z1y5[1].val();
            self.w1_z.next = self.z1z5[1].val();
            self.w1_colour.next = self.z1c5[1].val();
        }
        self.z0_valid.next = self.w0.val();
        self.z0_x.next = self.w0_x.val();
        self.z0_y.next = self.w0_y.val();
        self.z0_z.next = self.w0_z.val();
        self.z0_colour.next = bit_cast::<24, 40>(self.w0_colour.val());
        self.z0_key.next = bit_cast::<16, 40>(self.w0_colour.val() >> 24);
        self.z1_valid.next = self.w1.val();
        self.z1_x.next = self.w1_x.val();
        self.z1_y.next = self.w1_y.val();
        self.z1_z.next = self.w1_z.val();
        self.z1_colour.next = bit_cast::<24, 40>(self.w1_colour.val());
        self.z1_key.next = bit_cast::<16, 40>(self.w1_colour.val() >> 24);
    }
}
