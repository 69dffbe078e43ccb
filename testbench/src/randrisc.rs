//! Random TinyRISC sequences for the system lockstep (the RTL TinyRISC against the model's):
//! ALU ops in R and I form on chains of registers (every read-after-write distance; now and
//! then writing r0, which must stay 0),
//! branches taken and not, `jal`/`jr` calls, `lw` and its immediate use (load-use), and
//! `sw`/`lw` beside DMA transfers (the same-word DMA/sw write order of §4.6). They only
//! touch the body's result registers and the scratch area, so every program still halts.

use crate::randprog::{leaf_op, Op, RandProgram, PROGRAM};
use model::isa::{Instr, Opc};
use proptest::prelude::*;

/// One TinyRISC sequence (a few instructions).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RiscOp {
    /// `rd = rs op rt` (R form).
    Alu {
        op: Opc,
        rd: u8,
        rs: u8,
        rt: u8,
    },
    /// `rt = rs op imm` (I form; shift amounts 0..31).
    AluI {
        op: Opc,
        rt: u8,
        rs: u8,
        imm: u16,
    },
    Lui {
        rt: u8,
        imm: u16,
    },
    /// `lw rt, off($2)`, then `rd = rt op rt` right after it.
    LoadUse {
        rt: u8,
        off: u16,
        op: Opc,
        rd: u8,
    },
    /// A forward branch over `skip` increments of `inc`.
    Branch {
        op: Opc,
        rs: u8,
        rt: u8,
        skip: u8,
        inc: u8,
    },
    /// `jal` to a subroutine that increments `reg` and returns with `jr`.
    Call {
        link: u8,
        reg: u8,
    },
    /// `stfb` of `words` to scratch at `off`, then `sw`s and `lw`s on those words while it
    /// runs.
    StoreBesideDma {
        words: u16,
        off: u16,
        rt: u8,
    },
}

/// Registers the sequences may write (the body's result registers).
fn reg() -> impl Strategy<Value = u8> {
    prop_oneof![6u8..13, Just(15u8)]
}

/// Where an ALU op writes: a result register, now and then r0 (the write is dropped).
fn dest() -> impl Strategy<Value = u8> {
    prop_oneof![8 => reg(), 1 => Just(0u8)]
}

/// Registers they may read: results, and the fixed bases and counters.
fn src() -> impl Strategy<Value = u8> {
    0u8..16
}

fn alu_r() -> impl Strategy<Value = Opc> {
    prop::sample::select(
        Opc::ALL
            .iter()
            .copied()
            .filter(|o| o.is_alu_r())
            .collect::<Vec<_>>(),
    )
}

fn alu_i() -> impl Strategy<Value = Opc> {
    prop::sample::select(
        Opc::ALL
            .iter()
            .copied()
            .filter(|o| o.is_alu_i())
            .collect::<Vec<_>>(),
    )
}

fn branch() -> impl Strategy<Value = Opc> {
    prop::sample::select(vec![Opc::Beq, Opc::Bne, Opc::Blt, Opc::Bge])
}

/// A TinyRISC sequence.
pub fn risc_op() -> impl Strategy<Value = RiscOp> {
    prop_oneof![
        6 => (alu_r(), dest(), src(), src()).prop_map(|(op, rd, rs, rt)| RiscOp::Alu { op, rd, rs, rt }),
        4 => (alu_i(), dest(), src(), any::<u16>()).prop_map(|(op, rt, rs, imm)| {
            let imm = if op.imm_is_shamt() { imm % 32 } else { imm };
            RiscOp::AluI { op, rt, rs, imm }
        }),
        1 => (reg(), any::<u16>()).prop_map(|(rt, imm)| RiscOp::Lui { rt, imm }),
        3 => (reg(), 0u16..48, alu_r(), reg())
            .prop_map(|(rt, off, op, rd)| RiscOp::LoadUse { rt, off, op, rd }),
        3 => (branch(), src(), src(), 0u8..3, reg())
            .prop_map(|(op, rs, rt, skip, inc)| RiscOp::Branch { op, rs, rt, skip, inc }),
        // The subroutine must not change its return address.
        2 => (reg(), reg()).prop_map(|(link, reg)| {
            let reg = if reg == link { 6 + (link == 6) as u8 } else { reg };
            RiscOp::Call { link, reg }
        }),
        2 => (1u16..6, 0u16..40, reg())
            .prop_map(|(words, off, rt)| RiscOp::StoreBesideDma { words, off, rt }),
    ]
}

impl RiscOp {
    /// The instructions, appended to the program `out` (which starts at [`PROGRAM`]).
    pub fn emit(&self, out: &mut Vec<Instr>) {
        match *self {
            RiscOp::Alu { op, rd, rs, rt } => out.push(Instr::Alu { op, rd, rs, rt }),
            RiscOp::AluI { op, rt, rs, imm } => out.push(Instr::AluI { op, rt, rs, imm }),
            RiscOp::Lui { rt, imm } => out.push(Instr::Lui { rt, imm }),
            RiscOp::LoadUse { rt, off, op, rd } => {
                out.push(Instr::Lw {
                    rt,
                    rs: 2,
                    imm: off as i16,
                });
                out.push(Instr::Alu { op, rd, rs: rt, rt });
            }
            RiscOp::Branch {
                op,
                rs,
                rt,
                skip,
                inc,
            } => {
                out.push(Instr::Branch {
                    op,
                    rs,
                    rt,
                    off: skip as i16,
                });
                for _ in 0..skip {
                    out.push(addi(inc, inc, 1));
                }
            }
            RiscOp::Call { link, reg } => {
                let at = PROGRAM + out.len() as u32;
                out.push(Instr::Jal {
                    rt: link,
                    target: (at + 2) as u16,
                });
                out.push(Instr::J {
                    target: (at + 4) as u16,
                });
                out.push(addi(reg, reg, 1));
                out.push(Instr::Jr { rs: link });
            }
            RiscOp::StoreBesideDma { words, off, rt } => {
                out.push(addi(3, 2, off as i32));
                out.push(addi(5, 0, 0));
                out.push(Instr::Stfb {
                    rs: 3,
                    set: 0,
                    bank: 0,
                    rfb: 5,
                    words,
                });
                for k in 0..2 * words {
                    let imm = (off + k / 2) as i16;
                    out.push(Instr::Sw { rt, rs: 2, imm });
                    out.push(Instr::Lw { rt, rs: 2, imm });
                }
            }
        }
    }
}

fn addi(rt: u8, rs: u8, k: i32) -> Instr {
    Instr::AluI {
        op: Opc::Add,
        rt,
        rs,
        imm: k as i16 as u16,
    }
}

/// Programs whose bodies mix TinyRISC sequences (two thirds) with the MorphoSys
/// operations of [`crate::randprog::program`] (its contexts and data too).
pub fn risc_program(ops: std::ops::Range<usize>) -> impl Strategy<Value = RandProgram> {
    let op = prop_oneof![
        2 => risc_op().prop_map(Op::Risc),
        1 => leaf_op(),
    ];
    (
        prop::collection::vec(op, ops),
        crate::randprog::program(1..2),
    )
        .prop_map(|(body, mut p)| {
            p.body = body;
            p
        })
}
