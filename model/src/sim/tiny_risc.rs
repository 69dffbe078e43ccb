//! TinyRISC: the control processor (docs/isa.md §2), modelled by its issue timing
//! (architecture.md §4.1): one instruction issues per cycle unless a stall rule adds cycles.
//! It drives the module through the command bus and reads the module's [`Status`].

use super::memory::Memory;
use super::state::{Command, DmaKind, Hold, Status};
use crate::isa::risc::{BC_FBSET, DMA_FBSET, RC_COL, RC_ROW};
use crate::isa::{Instr, InstrError, Mop, Opc};

/// Extra (non-issue) cycles, by cause. `cycles = instructions + total()`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StallCounters {
    /// Bubble after a taken branch or jump.
    pub branch: u64,
    /// Load-use: an instruction reading the register of the immediately preceding `lw`.
    pub load_use: u64,
    /// Second issue cycle of sbcb, dbcb, wfb, wfbi, zrdz, zrdc.
    pub two_cycle: u64,
    /// DMA ops and dwait waiting for the DMA.
    pub dma_busy: u64,
    /// FB ops waiting for a DMA transfer on the same FB set.
    pub fb_interlock: u64,
    /// rcrisc, rcawk, wfb, wfbi, zrd*, zclr waiting for the array to drain.
    pub array_drain: u64,
    /// zclr cycles after its first.
    pub zclr: u64,
    /// halt waiting for the array, the Z-buffer and the DMA.
    pub halt_drain: u64,
}

impl StallCounters {
    pub fn total(&self) -> u64 {
        self.branch
            + self.load_use
            + self.two_cycle
            + self.dma_busy
            + self.fb_interlock
            + self.array_drain
            + self.zclr
            + self.halt_drain
    }
}

/// TinyRISC counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RiscCounters {
    /// Instructions issued (halt included).
    pub instructions: u64,
    /// MorphoSys instructions issued.
    pub morpho_instructions: u64,
    pub taken_branches: u64,
    pub loads: u64,
    pub stores: u64,
    pub stalls: StallCounters,
}

/// What went wrong in the TinyRISC (the machine adds the cycle).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RiscError {
    Fetch {
        pc: u32,
    },
    Decode {
        pc: u32,
        word: u32,
        reason: InstrError,
    },
    Load {
        pc: u32,
        addr: u32,
    },
    Store {
        pc: u32,
        addr: u32,
    },
}

/// What the TinyRISC does in one cycle, before the module answers.
#[derive(Clone, Copy, Debug, Default)]
pub struct Issue {
    /// This cycle's command-bus beat.
    pub cmd: Command,
    /// An instruction issued this cycle (else: stall, bubble or a multi-cycle op's later cycle).
    pub issued: bool,
    /// `sw` to commit at the end of the cycle (address, value).
    pub store: Option<(u32, u32)>,
    /// Register to load from `Status::rd_data` at the end of the cycle.
    pub rd_from_status: Option<u8>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cont {
    None,
    /// Second cycle of a two-cycle op; zrdz/zrdc write `rd` from `rd_data` at its end.
    Second(Option<u8>),
    /// A zclr in progress.
    Zclr,
}

/// Slots of the decoded-instruction cache (direct-mapped by pc): more than the render
/// kernel's program (about 1.6 k instructions), so its loops never evict each other.
const DCACHE: usize = 4096;

/// The TinyRISC processor.
#[derive(Clone, Debug)]
pub struct TinyRisc {
    pub pc: u32,
    regs: [u32; 16],
    halted: bool,
    bubble: bool,
    /// Destination of an `lw` issued in the previous cycle.
    last_lw: Option<u8>,
    cont: Cont,
    /// pc of the last DMA instruction issued (DMA errors are reported there).
    dma_pc: u32,
    /// Direct-mapped decode cache: (pc, word, instr, instr re-encoded for the command bus).
    dcache: Vec<(u32, u32, Instr, u32)>,
    stats: RiscCounters,
}

fn reads_reg(i: &Instr, r: u8) -> bool {
    match *i {
        Instr::Alu { rs, rt, .. } => rs == r || rt == r,
        Instr::AluI { rs, .. } | Instr::Lw { rs, .. } | Instr::Jr { rs } => rs == r,
        Instr::Sw { rt, rs, .. } | Instr::Branch { rs, rt, .. } => rs == r || rt == r,
        Instr::Ldctx { rs, .. } | Instr::Zclr { rs } => rs == r,
        Instr::Ldfb { rs, rfb, .. } | Instr::Stfb { rs, rfb, .. } => rs == r || rfb == r,
        Instr::Wfb { ra, .. } => ra == r,
        Instr::Zrdz { rs, .. } | Instr::Zrdc { rs, .. } => rs == r,
        _ => false,
    }
}

impl TinyRisc {
    pub fn new(entry: u32) -> Self {
        TinyRisc {
            pc: entry,
            regs: [0; 16],
            halted: false,
            bubble: false,
            last_lw: None,
            cont: Cont::None,
            dma_pc: 0,
            dcache: vec![(u32::MAX, 0, Instr::Halt, 0); DCACHE],
            stats: RiscCounters::default(),
        }
    }

    pub fn reset(&mut self, entry: u32) {
        let dcache = std::mem::take(&mut self.dcache);
        *self = TinyRisc {
            dcache,
            ..TinyRisc::new(entry)
        };
    }

    /// Registers; `regs()[0]` is always 0.
    pub fn regs(&self) -> &[u32; 16] {
        &self.regs
    }
    pub fn reg(&self, r: u8) -> u32 {
        self.regs[(r & 15) as usize]
    }
    /// Set a register (r0 stays 0); for harnesses and tests.
    pub fn set_reg(&mut self, r: u8, v: u32) {
        if r & 15 != 0 {
            self.regs[(r & 15) as usize] = v;
        }
    }
    pub fn halted(&self) -> bool {
        self.halted
    }
    pub fn stats(&self) -> &RiscCounters {
        &self.stats
    }
    pub fn dma_pc(&self) -> u32 {
        self.dma_pc
    }

    #[inline]
    fn wr(&mut self, r: u8, v: u32) {
        if r != 0 {
            self.regs[r as usize] = v;
        }
    }

    /// The instruction at pc and its encoding (what a MorphoSys op puts on `cmd_instr`).
    #[inline]
    fn fetch(&mut self, mem: &Memory) -> Result<(Instr, u32), RiscError> {
        let pc = self.pc;
        let word = mem.get(pc).ok_or(RiscError::Fetch { pc })?;
        let slot = &mut self.dcache[pc as usize % DCACHE];
        if slot.0 == pc && slot.1 == word {
            return Ok((slot.2, slot.3));
        }
        let i = Instr::decode(word).map_err(|reason| RiscError::Decode { pc, word, reason })?;
        *slot = (pc, word, i, i.encode());
        Ok((i, slot.3))
    }

    /// The stall the next cycle starts, if it is one that lasts unchanged while its
    /// [`Hold`] holds (no other state moves: no bubble, second cycle or load-use pending,
    /// the instruction at pc decoded, not an `stfb` in flight that could rewrite it).
    /// `dma` is the DMA's kind when busy. For [`crate::sim::Machine::run`]'s idle stretches.
    pub fn lasting_stall(&self, pre: &Status, dma: Option<DmaKind>, mem: &Memory) -> Option<Hold> {
        if self.halted || self.bubble || self.last_lw.is_some() {
            return None;
        }
        match self.cont {
            Cont::Zclr if pre.zclr_busy => return Some(Hold::Zclr),
            Cont::None => {}
            _ => return None,
        }
        if dma == Some(DmaKind::Stfb) {
            return None;
        }
        let pc = self.pc;
        let word = mem.get(pc)?;
        let slot = &self.dcache[pc as usize % DCACHE];
        if slot.0 != pc || slot.1 != word {
            return None;
        }
        let fb_busy = |set: u32| pre.dma_busy && pre.dma_is_fb && pre.dma_set as u32 == set;
        // `begin_cycle`'s stall rules, in its order; the array is idle, so no drain. (Written
        // twice on purpose: one shared function made every cycle 4–7 % slower. The idle-stretch
        // tests compare the two paths' stall counters.)
        match slot.2 {
            Instr::Ldctx { .. } | Instr::Ldfb { .. } | Instr::Stfb { .. } | Instr::Dwait
                if pre.dma_busy =>
            {
                Some(Hold::Dma)
            }
            Instr::Sbcb { fb, .. } | Instr::Dbcb { fb, .. } if fb_busy(fb.set as u32) => {
                Some(Hold::Fb(fb.set))
            }
            Instr::Wfb { set, .. } | Instr::Wfbi { set, .. } if fb_busy(set as u32) => {
                Some(Hold::Fb(set))
            }
            Instr::Halt if pre.dma_busy => Some(Hold::Halt),
            _ => None,
        }
    }

    /// Count `n` cycles of a lasting stall ([`TinyRisc::lasting_stall`]).
    pub fn add_stall_cycles(&mut self, hold: Hold, n: u64) {
        let s = &mut self.stats.stalls;
        match hold {
            Hold::Zclr => s.zclr += n,
            Hold::Dma => s.dma_busy += n,
            Hold::Fb(_) => s.fb_interlock += n,
            Hold::Halt => s.halt_drain += n,
        }
    }

    /// First half of a cycle: decide stall or issue from the module's start-of-cycle status
    /// `pre`, execute the ordinary part of the instruction and form the command.
    #[inline]
    pub fn begin_cycle(&mut self, pre: &Status, mem: &Memory) -> Result<Issue, RiscError> {
        let mut out = Issue::default();
        if self.halted {
            return Ok(out);
        }
        let s = &mut self.stats.stalls;
        if self.bubble {
            self.bubble = false;
            s.branch += 1;
            return Ok(out);
        }
        match self.cont {
            Cont::Second(rd) => {
                self.cont = Cont::None;
                s.two_cycle += 1;
                out.rd_from_status = rd;
                return Ok(out);
            }
            Cont::Zclr if pre.zclr_busy => {
                s.zclr += 1;
                return Ok(out);
            }
            _ => self.cont = Cont::None,
        }
        let (instr, word) = self.fetch(mem)?;
        let s = &mut self.stats.stalls;
        // Load-use (§4.1): one cycle, only right after the lw.
        if let Some(r) = self.last_lw.take() {
            if reads_reg(&instr, r) {
                s.load_use += 1;
                return Ok(out);
            }
        }
        let drain = pre.array_busy;
        let fb_busy = |set: u32| pre.dma_busy && pre.dma_is_fb && pre.dma_set as u32 == set;
        let stall = match instr {
            Instr::Ldctx { .. } | Instr::Ldfb { .. } | Instr::Stfb { .. } | Instr::Dwait
                if pre.dma_busy =>
            {
                Some(&mut s.dma_busy)
            }
            Instr::Sbcb { fb, .. } | Instr::Dbcb { fb, .. } if fb_busy(fb.set as u32) => {
                Some(&mut s.fb_interlock)
            }
            Instr::Wfb { set, .. } | Instr::Wfbi { set, .. } if fb_busy(set as u32) => {
                Some(&mut s.fb_interlock)
            }
            Instr::Rcrisc { .. }
            | Instr::Rcawk { .. }
            | Instr::Wfb { .. }
            | Instr::Wfbi { .. }
            | Instr::Zrdz { .. }
            | Instr::Zrdc { .. }
            | Instr::Zclr { .. }
                if drain =>
            {
                Some(&mut s.array_drain)
            }
            Instr::Halt if drain || pre.dma_busy => Some(&mut s.halt_drain),
            _ => None,
        };
        if let Some(c) = stall {
            *c += 1;
            return Ok(out);
        }

        // Issue.
        out.issued = true;
        self.stats.instructions += 1;
        let pc = self.pc;
        let mut next = pc.wrapping_add(1);
        let r = |x: u8| self.regs[x as usize];
        match instr {
            Instr::Alu { op, rd, rs, rt } => {
                let v = alu(op, r(rs), r(rt));
                self.wr(rd, v);
            }
            Instr::AluI { op, rt, rs, imm } => {
                // andi/ori/xori zero-extend; the rest sign-extend (shift amounts are 0..31).
                let k = match op {
                    Opc::And | Opc::Or | Opc::Xor => imm as u32,
                    _ => imm as i16 as i32 as u32,
                };
                let v = alu(op, r(rs), k);
                self.wr(rt, v);
            }
            Instr::Lui { rt, imm } => self.wr(rt, (imm as u32) << 16),
            Instr::Lw { rt, rs, imm } => {
                let addr = r(rs).wrapping_add(imm as i32 as u32);
                let v = mem.get(addr).ok_or(RiscError::Load { pc, addr })?;
                self.wr(rt, v);
                self.stats.loads += 1;
                if rt != 0 {
                    self.last_lw = Some(rt);
                }
            }
            Instr::Sw { rt, rs, imm } => {
                let addr = r(rs).wrapping_add(imm as i32 as u32);
                if (addr as usize) >= mem.len() {
                    return Err(RiscError::Store { pc, addr });
                }
                out.store = Some((addr, r(rt)));
                self.stats.stores += 1;
            }
            Instr::Branch { op, rs, rt, off } => {
                let (a, b) = (r(rs) as i32, r(rt) as i32);
                let taken = match op {
                    Opc::Beq => a == b,
                    Opc::Bne => a != b,
                    Opc::Blt => a < b,
                    _ => a >= b,
                };
                if taken {
                    next = next.wrapping_add(off as i32 as u32);
                    self.bubble = true;
                    self.stats.taken_branches += 1;
                }
            }
            Instr::J { target } => {
                next = target as u32;
                self.bubble = true;
            }
            Instr::Jal { rt, target } => {
                self.wr(rt, next);
                next = target as u32;
                self.bubble = true;
            }
            Instr::Jr { rs } => {
                next = r(rs);
                self.bubble = true;
            }
            Instr::Halt => {
                self.halted = true;
                next = pc;
            }
            _ => {
                // MorphoSys instruction: one command beat in its first issue cycle (§4.1).
                self.stats.morpho_instructions += 1;
                let (rs, rt) = match instr {
                    Instr::Ldctx { rs, .. } | Instr::Zclr { rs } => (r(rs), 0),
                    Instr::Ldfb { rs, rfb, .. } | Instr::Stfb { rs, rfb, .. } => (r(rs), r(rfb)),
                    Instr::Wfb { ra, .. } => (0, r(ra)),
                    Instr::Zrdz { rs, .. } | Instr::Zrdc { rs, .. } => (0, r(rs)),
                    _ => (0, 0),
                };
                out.cmd = Command {
                    valid: true,
                    instr: word,
                    rs,
                    rt,
                };
                match instr {
                    Instr::Ldctx { .. } | Instr::Ldfb { .. } | Instr::Stfb { .. } => {
                        self.dma_pc = pc
                    }
                    Instr::Sbcb { .. }
                    | Instr::Dbcb { .. }
                    | Instr::Wfb { .. }
                    | Instr::Wfbi { .. } => self.cont = Cont::Second(None),
                    Instr::Zrdz { rd, .. } | Instr::Zrdc { rd, .. } => {
                        self.cont = Cont::Second(Some(rd))
                    }
                    Instr::Rcrisc { rd, .. } | Instr::Rcawk { rd } => out.rd_from_status = Some(rd),
                    Instr::Zclr { .. } => self.cont = Cont::Zclr,
                    _ => {}
                }
            }
        }
        self.pc = next;
        Ok(out)
    }

    /// Second half of a cycle: register writes from the module's `rd_data`, and the store.
    /// A DMA write to the same address in the same cycle wins over the `sw` (§4.6).
    #[inline]
    pub fn end_cycle(&mut self, issue: &Issue, st: &Status, mem: &mut Memory) {
        if let Some(rd) = issue.rd_from_status {
            self.wr(rd, st.rd_data);
        }
        if let Some((addr, v)) = issue.store {
            if !(st.mem_we && st.mem_addr == addr) {
                mem.set(addr, v);
            }
        }
    }
}

fn alu(op: Opc, a: u32, b: u32) -> u32 {
    match op {
        Opc::Add => a.wrapping_add(b),
        Opc::Sub => a.wrapping_sub(b),
        Opc::And => a & b,
        Opc::Or => a | b,
        Opc::Xor => a ^ b,
        Opc::Nor => !(a | b),
        Opc::Sll => a << (b & 31),
        Opc::Srl => a >> (b & 31),
        Opc::Sra => ((a as i32) >> (b & 31)) as u32,
        Opc::Slt => ((a as i32) < (b as i32)) as u32,
        Opc::Sltu => (a < b) as u32,
        Opc::Mul => a.wrapping_mul(b),
        _ => 0,
    }
}

/// The FB set an FB op touches (for the interlock); used by tests and harnesses.
pub fn fb_set_of(word: u32) -> Option<u8> {
    match Mop::from_code(crate::isa::risc::MOP.get(word))? {
        Mop::Sbcb | Mop::Dbcb | Mop::Wfb | Mop::Wfbi => Some(BC_FBSET.get(word) as u8),
        Mop::Ldfb | Mop::Stfb => Some(DMA_FBSET.get(word) as u8),
        _ => None,
    }
}

/// The cell an rcrisc word addresses (row, col).
pub fn rcrisc_cell(word: u32) -> (u8, u8) {
    (RC_ROW.get(word) as u8, RC_COL.get(word) as u8)
}
