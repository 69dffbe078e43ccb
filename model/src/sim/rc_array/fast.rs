//! The array's fast paths: the same effect as the reference path of [`RcArray::execute`]
//! (every cell through [`rc_cell::step`](super::rc_cell::step)), counters included, much
//! faster. Each assumes only what the ISA guarantees:
//!
//! - **64 lanes.** An ordinary context runs once over all 64 cells, the per-cell booleans
//!   (awake, flags, "executes") as 64-bit masks, values in the flat arrays (the loops
//!   vectorise; compiled twice, baseline and AVX2, picked at run time). Lanes that do not
//!   execute are computed and discarded: an op's result depends only on its own cell.
//! - **Fast path 1, uniform.** All 8 lines hold the same word: one pass.
//! - **Fast path 2, the plan.** A [`Plan`] worked out when the contexts were written to the
//!   context memory: KEEPP lines only count, PBRAN/PTARG/ZSTOR lines take effect in line
//!   order (they touch only their own line's cells, so the start-of-cycle awake mask stays
//!   exact for the others), each distinct ordinary context runs once over the lanes of every
//!   line holding it (equal words decode equally), or line by line when there are many.
//!
//! Checked against the reference path by model/tests/sim_fastpath.rs (random contexts, cell
//! states and command streams) and testbench/tests/bench_fastpath.rs (the render kernel's
//! frames), which turn these paths off with `Module::set_reference_path`; the 64-lane and
//! per-line passes against each other by sim_array.rs (`per_line_and_64_lane_paths_agree`).

// Lane loops index several arrays in step: plain index loops read best and vectorise.
#![allow(clippy::needless_range_loop)]

use super::{BadContext, CellCounters, RcArray, ZArb, CELLS, LINE_CELLS, NEIGHBOURS};
use crate::isa::{RcOp, Shift, SrcA, SrcB};
use crate::sim::rc_cell::{alu, link_a, link_b, overflows16, z_request, Dec};

/// How the 8 line contexts of a broadcast execute, worked out once when the contexts are
/// written to the context memory (a broadcast of a resident context then costs no
/// per-line classification): which lines only count (KEEPP), which take effect one by one
/// (PTARG, PBRAN, ZSTOR) and which distinct ordinary contexts run, each once over the lanes
/// of every line holding it. Lines as bit masks (bit `l` = line `l`).
// Aligned so that copies are whole words: byte-aligned, its copy out of an `Option` went
// through the stack in pieces and stalled on store forwarding (measured on the latch).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(align(8))]
pub struct Plan {
    pub keepp: u8,
    /// PTARG / PBRAN / ZSTOR lines.
    pub special: u8,
    /// Some line holds an invalid word (the per-line loop reports it in line order).
    pub invalid: bool,
    /// Some ordinary context reads OUT (a neighbour's or its own).
    pub reads_outs: bool,
    /// Distinct ordinary contexts: (first line holding it, lines holding it).
    pub groups: [(u8, u8); 8],
    pub ngroups: u8,
}

impl Plan {
    pub const ALL_KEEPP: Plan = Plan {
        keepp: 0xff,
        special: 0,
        invalid: false,
        reads_outs: false,
        groups: [(0, 0); 8],
        ngroups: 0,
    };

    /// The plan of a broadcast to line `line` only (the others hold KEEPP).
    pub fn single(line: usize, dec: &Dec) -> Plan {
        let bit = 1u8 << (line & 7);
        let mut p = Plan {
            keepp: !bit,
            ..Plan::ALL_KEEPP
        };
        match dec.op {
            Some(RcOp::Keepp) => p.keepp = 0xff,
            None => p.invalid = true,
            Some(RcOp::Ptarg | RcOp::Pbran | RcOp::Zstor) => p.special = bit,
            _ => {
                p.reads_outs = reads_outs(dec);
                p.groups[0] = ((line & 7) as u8, bit);
                p.ngroups = 1;
            }
        }
        p
    }

    /// The plan of line contexts `dec` (raw words `raw`; equal words decode equally).
    pub fn of(raw: &[u32; 8], dec: &[Dec; 8]) -> Plan {
        let mut p = Plan {
            keepp: 0,
            ..Plan::ALL_KEEPP
        };
        for l in 0..8 {
            let bit = 1u8 << l;
            match dec[l].op {
                Some(RcOp::Keepp) => p.keepp |= bit,
                None => p.invalid = true,
                Some(RcOp::Ptarg | RcOp::Pbran | RcOp::Zstor) => p.special |= bit,
                _ => {
                    p.reads_outs |= reads_outs(&dec[l]);
                    let n = p.ngroups as usize;
                    match p.groups[..n]
                        .iter_mut()
                        .find(|g| raw[g.0 as usize] == raw[l])
                    {
                        Some(g) => g.1 |= bit,
                        None => {
                            p.groups[n] = (l as u8, bit);
                            p.ngroups += 1;
                        }
                    }
                }
            }
        }
        p
    }
}

impl RcArray {
    /// Test-only ([`crate::sim::fault::ModelFault::FastShiftLogical`]): the fast paths'
    /// right shift is logical. Always false without the `fault-injection` feature.
    #[cfg(feature = "fault-injection")]
    #[inline(always)]
    fn logical_right_shift(&self) -> bool {
        self.fault_shift_logical
    }
    #[cfg(not(feature = "fault-injection"))]
    #[inline(always)]
    fn logical_right_shift(&self) -> bool {
        false
    }

    /// The fast paths of [`RcArray::execute`] (context registers loaded).
    #[inline(always)]
    pub(super) fn execute_fast(
        &mut self,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) -> Result<(), BadContext> {
        // The fast path is plain Rust compiled twice: for the baseline target and, picked at
        // run time when the CPU has it, with AVX2 (twice the vector width; same results).
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is only set when the CPU supports every feature
            // `execute_fast_avx2` is compiled for (`has_avx2`, at construction).
            return unsafe { self.execute_fast_avx2(cnt, zarb) };
        }
        self.execute_planned(cnt, zarb)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt,bmi1")]
    fn execute_fast_avx2(
        &mut self,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) -> Result<(), BadContext> {
        self.execute_planned(cnt, zarb)
    }

    /// Fast paths 1 and 2 (see the header).
    #[inline(always)]
    fn execute_planned(
        &mut self,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) -> Result<(), BadContext> {
        // Fast path 1: all 8 lines hold the same context (SIMD over the whole array, the
        // common case): one 64-lane pass.
        if self.uniform {
            let d = self.line_dec[0];
            match d.op {
                Some(RcOp::Keepp) => {
                    let aw = self.awake_bits().count_ones() as u64;
                    cnt.idle += aw;
                    cnt.sleeping += CELLS as u64 - aw;
                    return Ok(());
                }
                Some(RcOp::Ptarg | RcOp::Pbran) => {
                    let awake = self.awake_bits();
                    self.exec_branch_lanes(&d, u64::MAX, awake, cnt);
                    return Ok(());
                }
                // ZSTOR and invalid words: the general path below (per line, in line order).
                Some(RcOp::Zstor) | None => {}
                _ => {
                    // The plan of a uniform broadcast: one group, this context.
                    let outs = if self.plan.reads_outs {
                        self.outs()
                    } else {
                        [0; CELLS]
                    };
                    let awake = self.awake_bits();
                    self.exec_lanes(&d, u64::MAX, awake, &outs, cnt);
                    return Ok(());
                }
            }
        }
        if self.plan.invalid {
            return self.execute_lines(cnt, zarb);
        }
        // Fast path 2 (general), by the plan worked out when the contexts were written: KEEPP
        // lines only count; PBRAN/PTARG/ZSTOR lines take effect in line order (they touch
        // only their own line's cells, so the start-of-cycle awake mask stays exact for the
        // others); each distinct ordinary context runs once over the lanes of its lines.
        let p = self.plan;
        let dir = self.dir as usize;
        let awake = self.awake_bits();
        if p.keepp != 0 {
            let lanes = lines_lanes(dir, p.keepp);
            let n = (awake & lanes).count_ones() as u64;
            cnt.idle += n;
            cnt.sleeping += lanes.count_ones() as u64 - n;
        }
        let mut special = p.special;
        while special != 0 {
            let l = special.trailing_zeros() as usize;
            special &= special - 1;
            let d = self.line_dec[l];
            let lanes = LINE_MASK[dir][l];
            if d.op == Some(RcOp::Zstor) {
                self.exec_zstor_line(&d, dir, l, awake & lanes, cnt, zarb);
            } else {
                self.exec_branch_lanes(&d, lanes, awake & lanes, cnt);
            }
        }
        if p.ngroups == 0 {
            return Ok(());
        }
        let outs = if p.reads_outs {
            self.outs()
        } else {
            [0; CELLS]
        };
        for &(first, lines) in &p.groups[..p.ngroups as usize] {
            let lanes = lines_lanes(dir, lines);
            let aw = awake & lanes;
            if aw == 0 {
                // Every cell of these lines sleeps: sleeping cells ignore ordinary contexts.
                cnt.sleeping += lanes.count_ones() as u64;
                continue;
            }
            let d = self.line_dec[first as usize];
            if p.ngroups > 3 {
                // Many distinct contexts: per-line lanes are cheaper than several 64-lane passes.
                let mut m = lines;
                while m != 0 {
                    let l = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if awake & LINE_MASK[dir][l] == 0 {
                        cnt.sleeping += 8;
                    } else if dir == 0 {
                        self.exec_line::<0>(l, &d, &outs, cnt);
                    } else {
                        self.exec_line::<1>(l, &d, &outs, cnt);
                    }
                }
            } else {
                self.exec_lanes(&d, lanes, aw, &outs, cnt);
            }
        }
        Ok(())
    }

    /// Fast path 2 line by line (a line holds an invalid word): lines in order; PBRAN/PTARG/
    /// ZSTOR take effect as they come, an invalid line stops the cycle there; the distinct
    /// ordinary contexts are collected and each run once with a lane mask (or per line when
    /// there are many), lines whose cells all sleep only count (sleeping cells ignore
    /// everything but PTARG).
    #[inline(never)]
    fn execute_lines(&mut self, cnt: &mut CellCounters, zarb: &mut ZArb) -> Result<(), BadContext> {
        let dir = self.dir as usize;
        // Awake cells at the start of the cycle. PBRAN/PTARG change only their own line's
        // cells, so the mask stays exact for the other lines.
        let awake = self.awake_bits();
        // Ordinary contexts: (a line holding it, the lanes of every line holding it).
        let mut groups = [(0usize, 0u64); 8];
        let mut ng = 0;
        let mut asleep = 0;
        for l in 0..8 {
            let op = self.line_dec[l].op;
            let lanes = LINE_MASK[dir][l];
            let aw = awake & lanes;
            match op {
                Some(RcOp::Keepp) => {
                    let n = aw.count_ones() as u64;
                    cnt.idle += n;
                    cnt.sleeping += 8 - n;
                }
                None => {
                    return Err(BadContext {
                        cell: LINE_CELLS[dir][l][0] as usize,
                        word: self.line_raw[l],
                    });
                }
                Some(RcOp::Ptarg | RcOp::Pbran) => {
                    let d = self.line_dec[l];
                    self.exec_branch_lanes(&d, lanes, aw, cnt);
                }
                Some(RcOp::Zstor) => {
                    let d = self.line_dec[l];
                    self.exec_zstor_line(&d, dir, l, aw, cnt, zarb);
                }
                // An ordinary context on a line that sleeps: counted with the other ordinary
                // lines, once no invalid line has stopped the cycle.
                _ if aw == 0 => asleep += 8,
                _ => {
                    // Equal words decode equally: group by the raw word.
                    let w = self.line_raw[l];
                    match groups[..ng].iter_mut().find(|g| self.line_raw[g.0] == w) {
                        Some(g) => g.1 |= lanes,
                        None => {
                            groups[ng] = (l, lanes);
                            ng += 1;
                        }
                    }
                }
            }
        }
        cnt.sleeping += asleep;
        if ng == 0 {
            return Ok(());
        }
        let outs = self.outs();
        for &(first, lanes) in &groups[..ng] {
            let d = self.line_dec[first];
            if ng > 2 {
                // Many distinct contexts: per-line lanes are cheaper than several 64-lane passes.
                for l in 0..8 {
                    if lanes & LINE_MASK[dir][l] != 0 {
                        if dir == 0 {
                            self.exec_line::<0>(l, &d, &outs, cnt);
                        } else {
                            self.exec_line::<1>(l, &d, &outs, cnt);
                        }
                    }
                }
            } else {
                self.exec_lanes(&d, lanes, awake & lanes, &outs, cnt);
            }
        }
        Ok(())
    }

    #[inline(always)]
    pub(super) fn awake_bits(&self) -> u64 {
        debug_assert_eq!(self.awake_mask, bits(&self.awake));
        self.awake_mask
    }

    /// Cells whose flags satisfy the condition truth table `cmask` ([`Dec::cmask`]).
    #[inline(always)]
    fn cond_bits(&self, cmask: u8) -> u64 {
        if cmask == 0xf {
            return u64::MAX;
        }
        let (z, n) = (bits(&self.z), bits(&self.n));
        let c = |k: u8| 0u64.wrapping_sub(((cmask >> k) & 1) as u64);
        (c(0) & !z & !n) | (c(1) & !z & n) | (c(2) & z & !n) | (c(3) & z & n)
    }

    /// PBRAN / PTARG on the cells of `lanes` (architecture.md §4.3): PTARG wakes the sleepers
    /// whose tag is the label, PBRAN puts the awake cells whose condition holds to sleep.
    #[inline(always)]
    /// `awake` is the awake cells of `lanes`.
    fn exec_branch_lanes(&mut self, d: &Dec, lanes: u64, awake: u64, cnt: &mut CellCounters) {
        let n_awake = awake.count_ones() as u64;
        cnt.sleeping += lanes.count_ones() as u64 - n_awake;
        cnt.executed += n_awake;
        if d.op == Some(RcOp::Ptarg) {
            let mut tagged = 0u64;
            if d.imm <= 0xff {
                let l = d.imm as u8;
                for i in 0..CELLS {
                    tagged |= ((self.tag[i] == l) as u64) << i;
                }
            }
            let wake = lanes & !awake & tagged;
            cnt.woken += wake.count_ones() as u64;
            for_bits(wake, |i| self.awake[i] = 1);
            self.awake_mask |= wake;
        } else {
            let sleep = awake & self.cond_bits(d.cmask);
            cnt.slept += sleep.count_ones() as u64;
            let tag = d.imm as u8;
            for_bits(sleep, |i| {
                self.awake[i] = 0;
                self.tag[i] = tag;
            });
            self.awake_mask &= !sleep;
        }
    }

    /// ZSTOR on line `l` (direction `dir`), whose awake cells are `awake`: the cells whose
    /// predicate holds and whose position is in the mask request (architecture.md §4.7).
    #[inline(always)]
    fn exec_zstor_line(
        &mut self,
        d: &Dec,
        dir: usize,
        l: usize,
        awake: u64,
        cnt: &mut CellCounters,
        zarb: &mut ZArb,
    ) {
        let act = awake & self.cond_bits(d.cmask);
        let (n_awake, n_act) = (awake.count_ones() as u64, act.count_ones() as u64);
        cnt.sleeping += 8 - n_awake;
        cnt.executed += n_act;
        cnt.predicated_off += n_awake - n_act;
        // The line's acting cells by position, and of those the ones in the mask.
        let by_pos = if dir == 0 {
            (act >> (8 * l)) & 0xff
        } else {
            // Bit l of every byte, gathered into one byte (as in `bits`).
            ((act >> l) & 0x0101_0101_0101_0101).wrapping_mul(0x0102_0408_1020_4080) >> 56
        };
        if d.imm & 0xff == 0 && self.ztie {
            // `ZSTOR rb #0` with `ztie`: the acting cells load their order key from FBB.
            let mut load = by_pos;
            while load != 0 {
                let p = load.trailing_zeros() as usize;
                load &= load - 1;
                let i = LINE_CELLS[dir][l][p] as usize;
                self.key[i] = self.fbb[i];
            }
        }
        let mut send = by_pos & d.imm as u64 & 0xff;
        while send != 0 {
            let p = send.trailing_zeros() as usize;
            send &= send - 1;
            self.zstor(LINE_CELLS[dir][l][p] as usize, p, d.rd, zarb);
        }
    }

    /// Execute an ordinary (ALU) context on the cells of `lanes`, all 64 lanes at once.
    #[inline(always)]
    /// `awake` is the awake cells of `lanes`.
    fn exec_lanes(
        &mut self,
        d: &Dec,
        lanes: u64,
        awake: u64,
        outs: &[u16; CELLS],
        cnt: &mut CellCounters,
    ) {
        let act = awake & self.cond_bits(d.cmask);
        let (n_lanes, n_awake, n_act) = (
            lanes.count_ones() as u64,
            awake.count_ones() as u64,
            act.count_ones() as u64,
        );
        cnt.sleeping += n_lanes - n_awake;
        cnt.executed += n_act;
        cnt.predicated_off += n_awake - n_act;
        if act == 0 {
            return;
        }
        let mut r = self.alu_lanes(d, outs);
        // The lane mask as bytes, once for every blended write below.
        let m = if act == u64::MAX {
            [0xff; CELLS]
        } else {
            lanes8(act)
        };
        if d.op == Some(RcOp::Cmpab) {
            // Compare to flags: Z, N only, no shift (docs/isa.md).
            self.write_flags(&r, act, &m);
            return;
        }
        // One loop per direction (the test hoisted out of the lanes).
        match d.shift {
            Shift::None => {}
            Shift::Left(n) => {
                for x in r.iter_mut() {
                    *x <<= n;
                }
            }
            Shift::Right(n) => {
                let arithmetic = !self.logical_right_shift();
                for x in r.iter_mut() {
                    *x = if arithmetic {
                        ((*x as i32) >> n) as u32
                    } else {
                        *x >> n
                    };
                }
            }
        }
        if d.wr {
            cnt.overflow16 += self.write_reg(d.rd as usize & 15, &r, act, &m) as u64;
        }
        if d.wo {
            if act == u64::MAX {
                self.out = r;
            } else {
                for i in 0..CELLS {
                    let m32 = m[i] as i8 as i32 as u32;
                    self.out[i] = (self.out[i] & !m32) | (r[i] & m32);
                }
            }
            self.write_flags(&r, act, &m);
        }
    }

    /// R of the op for every lane (lanes that do not execute are computed and discarded).
    #[inline(always)]
    fn alu_lanes(&self, d: &Dec, outs: &[u16; CELLS]) -> [u32; CELLS] {
        let av = if uses_a(d) {
            self.operand_a(d.a, outs)
        } else {
            [0; CELLS]
        };
        let bv = match d.b {
            _ if !uses_b(d) => [0; CELLS],
            None => [d.imm; CELLS],
            Some(b) => self.operand_b(b, outs),
        };
        let ov = &self.out;
        let mut r = [0u32; CELLS];
        // One loop per op, each an `alu` call with a constant op.
        macro_rules! lanes {
            ($($op:ident),*) => {
                match d.op {
                    $( Some(RcOp::$op) => {
                        for i in 0..CELLS {
                            r[i] = alu(RcOp::$op, av[i], bv[i], ov[i]);
                        }
                    } )*
                    _ => {}
                }
            };
        }
        lanes!(
            Bypas, Bypsb, Incmt, Decmt, Addab, Subab, Subba, Andab, Orrab, Xorab, Notaa, Shlab,
            Shrab, Sraab, Mulab, Macab, Absaa, Absdf, Minab, Maxab, Cmpab, Negaa, Divst
        );
        r
    }

    /// `r[rd] ← S[15:0]` on the lanes of `act`; returns the number of 16-bit overflow events.
    #[inline(always)]
    /// `m` is `act` as byte lanes ([`lanes8`]).
    fn write_reg(&mut self, rd: usize, r: &[u32; CELLS], act: u64, m: &[u8; CELLS]) -> u32 {
        let regs = &mut self.regs[rd];
        let mut ovf = 0u32;
        if act == u64::MAX {
            for i in 0..CELLS {
                regs[i] = r[i] as u16;
                ovf += overflows16(r[i]) as u32;
            }
        } else {
            for i in 0..CELLS {
                let m16 = m[i] as i8 as i16 as u16;
                regs[i] = (regs[i] & !m16) | (r[i] as u16 & m16);
                ovf += (overflows16(r[i]) as u8 & m[i]) as u32 & 1;
            }
        }
        ovf
    }

    /// `Z ← (S == 0)`, `N ← S[31]` on the lanes of `act`.
    #[inline(always)]
    fn write_flags(&mut self, r: &[u32; CELLS], act: u64, m: &[u8; CELLS]) {
        let q = narrow_saturating(r);
        if act == u64::MAX {
            for i in 0..CELLS {
                self.z[i] = (q[i] == 0) as u8;
                self.n[i] = (q[i] < 0) as u8;
            }
        } else {
            for i in 0..CELLS {
                let a = m[i] & 1;
                self.z[i] = (self.z[i] & !a) | (a & (q[i] == 0) as u8);
                self.n[i] = (self.n[i] & !a) | (a & (q[i] < 0) as u8);
            }
        }
    }

    /// Mux A values of all 64 cells (docs/isa.md "Mux sources").
    #[inline(always)]
    fn operand_a(&self, a: SrcA, outs: &[u16; CELLS]) -> [u16; CELLS] {
        match a {
            SrcA::Reg(r) => self.regs[r as usize & 15],
            SrcA::FbA => self.fba,
            SrcA::Out => *outs,
            s => neighbour(link_a(s).unwrap_or(0), outs),
        }
    }

    /// Mux B values of all 64 cells (not the constant).
    #[inline(always)]
    fn operand_b(&self, b: SrcB, outs: &[u16; CELLS]) -> [u16; CELLS] {
        match b {
            SrcB::Reg(r) => self.regs[r as usize & 15],
            SrcB::FbA => self.fba,
            SrcB::FbB => self.fbb,
            SrcB::Out => *outs,
            s => neighbour(link_b(s).unwrap_or(0), outs),
        }
    }

    /// Execute an ordinary context on line `l`'s 8 cells: gather the operands of all 8,
    /// dispatch the op once, compute branch-free, write back where the cell is awake and its
    /// predicate holds.
    #[inline(always)]
    fn exec_line<const DIR: usize>(
        &mut self,
        l: usize,
        d: &Dec,
        outs: &[u16; CELLS],
        cnt: &mut CellCounters,
    ) {
        // Row line l: cells 8l..8l+7 (contiguous); column line l: cells l, l+8, …
        let idx = |p: usize| {
            if DIR == 0 {
                8 * (l & 7) + p
            } else {
                8 * p + (l & 7)
            }
        };
        let mut awake = [false; 8];
        for (p, a) in awake.iter_mut().enumerate() {
            *a = self.awake[idx(p)] != 0;
        }
        let n_awake = awake.iter().filter(|&&a| a).count() as u64;
        cnt.sleeping += 8 - n_awake;
        let mut act = [false; 8];
        for (p, x) in act.iter_mut().enumerate() {
            let i = idx(p);
            *x = awake[p] && d.holds(self.z[i] != 0, self.n[i] != 0);
        }
        let n_act = act.iter().filter(|&&a| a).count() as u64;
        cnt.executed += n_act;
        cnt.predicated_off += n_awake - n_act;
        if n_act == 0 {
            return;
        }
        // Operands (mux A, mux B) of the 8 cells; other cells' OUT as at the cycle start.
        let mut av = [0u16; 8];
        match d.a {
            SrcA::Reg(r) => {
                for (p, v) in av.iter_mut().enumerate() {
                    *v = self.regs[r as usize & 15][idx(p)];
                }
            }
            SrcA::FbA => {
                for (p, v) in av.iter_mut().enumerate() {
                    *v = self.fba[idx(p)];
                }
            }
            SrcA::Out => {
                for (p, v) in av.iter_mut().enumerate() {
                    *v = outs[idx(p)];
                }
            }
            s => {
                let k = link_a(s).unwrap_or(0);
                for (p, v) in av.iter_mut().enumerate() {
                    *v = outs[NEIGHBOURS[idx(p)][k] as usize & (CELLS - 1)];
                }
            }
        }
        let mut bv = [0u16; 8];
        match d.b {
            Some(SrcB::Reg(r)) => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = self.regs[r as usize & 15][idx(p)];
                }
            }
            Some(SrcB::FbA) => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = self.fba[idx(p)];
                }
            }
            Some(SrcB::FbB) => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = self.fbb[idx(p)];
                }
            }
            Some(SrcB::Out) => {
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = outs[idx(p)];
                }
            }
            Some(s) => {
                let k = link_b(s).unwrap_or(0);
                for (p, v) in bv.iter_mut().enumerate() {
                    *v = outs[NEIGHBOURS[idx(p)][k] as usize & (CELLS - 1)];
                }
            }
            None => bv = [d.imm; 8],
        }
        let mut ov = [0u32; 8];
        for (p, v) in ov.iter_mut().enumerate() {
            *v = self.out[idx(p)];
        }

        // R for all 8 lanes, one loop per op (each an `alu` call with a constant op).
        let mut r = [0u32; 8];
        macro_rules! lanes {
            ($($op:ident),*) => {
                match d.op {
                    $( Some(RcOp::$op) => {
                        for p in 0..8 {
                            r[p] = alu(RcOp::$op, av[p], bv[p], ov[p]);
                        }
                    } )*
                    _ => {}
                }
            };
        }
        lanes!(
            Bypas, Bypsb, Incmt, Decmt, Addab, Subab, Subba, Andab, Orrab, Xorab, Notaa, Shlab,
            Shrab, Sraab, Mulab, Macab, Absaa, Absdf, Minab, Maxab, Cmpab, Negaa, Divst
        );
        if d.op == Some(RcOp::Cmpab) {
            // Compare to flags: Z, N only, no shift (docs/isa.md).
            for (p, &a) in act.iter().enumerate() {
                if a {
                    let i = idx(p);
                    self.z[i] = (r[p] == 0) as u8;
                    self.n[i] = (r[p] >> 31) as u8;
                }
            }
            return;
        }
        // One loop per direction (the test hoisted out of the lanes).
        match d.shift {
            Shift::None => {}
            Shift::Left(n) => {
                for x in r.iter_mut() {
                    *x <<= n;
                }
            }
            Shift::Right(n) => {
                let arithmetic = !self.logical_right_shift();
                for x in r.iter_mut() {
                    *x = if arithmetic {
                        ((*x as i32) >> n) as u32
                    } else {
                        *x >> n
                    };
                }
            }
        }
        if d.wr {
            let rd = d.rd as usize & 15;
            for (p, &a) in act.iter().enumerate() {
                let s = r[p];
                let i = idx(p);
                // Select, not branch: keeps the lane loop vectorisable.
                self.regs[rd][i] = if a { s as u16 } else { self.regs[rd][i] };
                cnt.overflow16 += (a && overflows16(s)) as u64;
            }
        }
        if d.wo {
            for (p, &a) in act.iter().enumerate() {
                let i = idx(p);
                let s = r[p];
                self.out[i] = if a { s } else { self.out[i] };
                self.z[i] = if a { (s == 0) as u8 } else { self.z[i] };
                self.n[i] = if a { (s >> 31) as u8 } else { self.n[i] };
            }
        }
    }

    /// A ZSTOR request from cell `i` at position `p` (architecture.md §4.7): port `p mod 2`,
    /// the lowest-index cell wins.
    fn zstor(&self, i: usize, p: usize, base: u8, zarb: &mut ZArb) {
        zarb.offer(i, p, z_request(|k| self.regs[k][i], base, self.key[i]));
    }
}

// ----- Helpers of the 64-lane passes -----

/// Whether the CPU runs the AVX2 build of the fast path.
pub(super) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("popcnt")
            && std::arch::is_x86_feature_detected!("bmi1")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// `LINE_MASK[dir][line]`: the cells of a line as a 64-bit mask (bit = row-major index).
pub static LINE_MASK: [[u64; 8]; 2] = {
    let mut t = [[0u64; 8]; 2];
    let mut l = 0;
    while l < 8 {
        t[0][l] = 0xff << (8 * l);
        t[1][l] = 0x0101_0101_0101_0101 << l;
        l += 1;
    }
    t
};

/// The cells of a set of lines (bit `l` = line `l`) in direction `dir` as a 64-bit mask.
#[inline(always)]
fn lines_lanes(dir: usize, lines: u8) -> u64 {
    LINES_LANES[dir & 1][lines as usize]
}

/// [`lines_lanes`] for every set of lines.
static LINES_LANES: [[u64; 256]; 2] = {
    let mut t = [[0u64; 256]; 2];
    let mut m = 0;
    while m < 256 {
        t[0][m] = lines_lanes_calc(0, m as u8);
        t[1][m] = lines_lanes_calc(1, m as u8);
        m += 1;
    }
    t
};

const fn lines_lanes_calc(dir: usize, lines: u8) -> u64 {
    if dir == 0 {
        // Row lines: line l is byte l. Spread bit l to byte l, widen to 0xff.
        let x = (lines as u64).wrapping_mul(0x0101_0101_0101_0101) & 0x8040_2010_0804_0201;
        const LO7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
        let nz = ((((x & LO7) + LO7) | x) & !LO7) >> 7;
        nz.wrapping_mul(0xff)
    } else {
        // Column lines: line l is bit l of every byte.
        (lines as u64).wrapping_mul(0x0101_0101_0101_0101)
    }
}

/// Bit i set where `v[i]` is 1, for bytes that are 0 or 1 (the invariant of the flag and
/// awake arrays). Eight bytes at a time (SWAR): one multiply gathers byte j's bit 0 at bit
/// 56 + j (every partial product lands on a distinct bit, so there are no carries).
#[inline(always)]
fn bits(v: &[u8; CELLS]) -> u64 {
    debug_assert!(v.iter().all(|&x| x <= 1), "flag bytes are 0 or 1");
    // A fold from the top byte keeps this scalar (the vector forms are slower).
    v.chunks_exact(8).rev().fold(0u64, |m, chunk| {
        let w = u64::from_le_bytes(chunk.try_into().expect("8 bytes"));
        (m << 8) | (w.wrapping_mul(0x0102_0408_1020_4080) >> 56)
    })
}

/// The mask as byte lanes: 0xff where the bit is set, else 0. Eight lanes at a time: copy
/// the mask byte into every byte, keep bit j in byte j, widen non-zero bytes to 0xff.
#[inline(always)]
fn lanes8(m: u64) -> [u8; CELLS] {
    const LO7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    let mut v = [0u8; CELLS];
    for (k, chunk) in v.chunks_exact_mut(8).enumerate() {
        let b = (m >> (8 * k)) & 0xff;
        let x = b.wrapping_mul(0x0101_0101_0101_0101) & 0x8040_2010_0804_0201;
        let nz = ((((x & LO7) + LO7) | x) & !LO7) >> 7;
        chunk.copy_from_slice(&nz.wrapping_mul(0xff).to_le_bytes());
    }
    v
}

/// Call `f` with the index of every set bit, lowest first.
#[inline(always)]
fn for_bits(mut m: u64, mut f: impl FnMut(usize)) {
    while m != 0 {
        f(m.trailing_zeros() as usize);
        m &= m - 1;
    }
}

/// S narrowed to 8 bits with signed saturation (twice: 32 → 16 → 8, the vector pack
/// instructions): zero exactly when S is zero, negative exactly when S[31] is set.
#[inline(always)]
fn narrow_saturating(r: &[u32; CELLS]) -> [i8; CELLS] {
    let mut h = [0i16; CELLS];
    for i in 0..CELLS {
        h[i] = (r[i] as i32).clamp(i16::MIN as i32, i16::MAX as i32) as i16;
    }
    let mut q = [0i8; CELLS];
    for i in 0..CELLS {
        q[i] = h[i].clamp(i8::MIN as i16, i8::MAX as i16) as i8;
    }
    q
}

/// Ops that read mux A / mux B (docs/isa.md "Operations", shapes).
#[inline(always)]
fn uses_a(d: &Dec) -> bool {
    d.op.is_some_and(|op| op.shape().uses_a())
}
#[inline(always)]
fn uses_b(d: &Dec) -> bool {
    d.op.is_some_and(|op| op.shape().uses_b())
}

/// Whether an ordinary context reads other cells' (or its own) OUT[15:0].
#[inline(always)]
fn reads_outs(d: &Dec) -> bool {
    let a_outs = d.a == SrcA::Out || link_a(d.a).is_some();
    let b_outs = matches!(d.b, Some(s) if s == SrcB::Out || link_b(s).is_some());
    (uses_a(d) && a_outs) || (uses_b(d) && b_outs)
}

/// `v[8r + c] = src[8·row(r) + col(c)]`: an interconnect source as a row selection and a
/// within-row permutation, the same for every row and column (architecture.md §4.3). With
/// constant selections this compiles to row moves and in-register shuffles.
#[inline(always)]
fn permute(
    src: &[u16; CELLS],
    row: impl Fn(usize) -> usize,
    col: impl Fn(usize) -> usize,
) -> [u16; CELLS] {
    let mut v = [0u16; CELLS];
    for r in 0..8 {
        let s = 8 * (row(r) & 7);
        for c in 0..8 {
            v[8 * r + c] = src[s + (col(c) & 7)];
        }
    }
    v
}

/// Source `k` of [`NEIGHBOURS`] (N, S, E, W, QR0..3, QC0..3, XR, XC) for all 64 cells.
#[inline(always)]
fn neighbour(k: usize, outs: &[u16; CELLS]) -> [u16; CELLS] {
    let id = |x: usize| x;
    match k {
        0 => permute(outs, |r| r + 7, id),            // N: (r-1, c)
        1 => permute(outs, |r| r + 1, id),            // S: (r+1, c)
        2 => permute(outs, id, |c| c + 1),            // E: (r, c+1)
        3 => permute(outs, id, |c| c + 7),            // W: (r, c-1)
        4 => permute(outs, id, |c| 4 * (c / 4)),      // QR0
        5 => permute(outs, id, |c| 4 * (c / 4) + 1),  // QR1
        6 => permute(outs, id, |c| 4 * (c / 4) + 2),  // QR2
        7 => permute(outs, id, |c| 4 * (c / 4) + 3),  // QR3
        8 => permute(outs, |r| 4 * (r / 4), id),      // QC0
        9 => permute(outs, |r| 4 * (r / 4) + 1, id),  // QC1
        10 => permute(outs, |r| 4 * (r / 4) + 2, id), // QC2
        11 => permute(outs, |r| 4 * (r / 4) + 3, id), // QC3
        12 => permute(outs, id, |c| c ^ 4),           // XR
        _ => permute(outs, |r| r ^ 4, id),            // XC
    }
}
