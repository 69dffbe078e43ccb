//! TinyRISC instructions: an encoding derived from the Morpho MS1 (the descendant of
//! MorphoSys), whose public binutils port puts a MorphoSys flag in bit 31.
//!
//! ```text
//! ordinary, R form:  0 | op[30:25] | 0 | rs[23:20] | rt[19:16] | rd[15:12] | 0[11:0]
//! ordinary, I form:  0 | op[30:25] | 1 | rs[23:20] | rt[19:16] | imm16[15:0]
//! MorphoSys:         1 | mop[30:26] | operands[25:0] (layout per op, below)
//! ```
//! In the I form `rt` is the destination (ALU, LW), the stored register (SW) or the
//! second compared register (branches). Words are canonical: unused bits are zero.

use super::field::Field;
use std::fmt;

pub const MORPHO: Field = Field::new("morpho", 31, 1);
pub const OPC: Field = Field::new("op", 25, 6);
pub const IFORM: Field = Field::new("i", 24, 1);
pub const RS: Field = Field::new("rs", 20, 4);
pub const RT: Field = Field::new("rt", 16, 4);
pub const RD: Field = Field::new("rd", 12, 4);
pub const R_ZERO: Field = Field::new("zero", 0, 12);
pub const IMM16: Field = Field::new("imm16", 0, 16);

pub const MOP: Field = Field::new("mop", 26, 5);
/// Register operand in the top slot of a MorphoSys op (ldctx/ldfb/stfb rs, rcrisc/zrd*/rcawk rd, zclr rs).
pub const M_REG: Field = Field::new("m_reg", 22, 4);
/// Second register of zrdz/zrdc.
pub const M_REG2: Field = Field::new("m_reg2", 18, 4);
// ldctx
pub const CTX_SET: Field = Field::new("set", 19, 3);
pub const CTX_BLOCK: Field = Field::new("block", 18, 1);
pub const CTX_FIRST: Field = Field::new("ctx", 12, 6);
pub const CTX_COUNT: Field = Field::new("count", 0, 12);
// ldfb / stfb
pub const DMA_FBSET: Field = Field::new("fbset", 21, 1);
pub const DMA_BANK: Field = Field::new("bank", 20, 1);
pub const DMA_RFB: Field = Field::new("rfb", 16, 4);
pub const DMA_WORDS: Field = Field::new("words", 0, 16);
// broadcasts (cbcast, sbcb, dbcb) and frame-buffer writes (wfb, wfbi)
pub const BC_LINE: Field = Field::new("line", 23, 3);
pub const BC_SCOPE: Field = Field::new("scope", 22, 1);
pub const BC_RC: Field = Field::new("rc", 21, 1);
pub const BC_CTX: Field = Field::new("ctx", 15, 6);
pub const BC_FBSET: Field = Field::new("fbset", 14, 1);
pub const BC_BANK: Field = Field::new("bank", 13, 1);
pub const BC_DIST: Field = Field::new("dist", 11, 2);
pub const BC_ADDR: Field = Field::new("addr", 0, 11);
/// Address register of wfb (in the low bits of the address field).
pub const BC_AREG: Field = Field::new("areg", 0, 4);
// rcrisc
pub const RC_ROW: Field = Field::new("row", 19, 3);
pub const RC_COL: Field = Field::new("col", 16, 3);

/// Ordinary opcodes (field `op`, bits 30..25).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Opc {
    Add = 0,
    Sub = 1,
    And = 2,
    Or = 3,
    Xor = 4,
    Nor = 5,
    Sll = 6,
    Srl = 7,
    Sra = 8,
    Slt = 9,
    Sltu = 10,
    Mul = 11,
    Lui = 12,
    Lw = 13,
    Sw = 14,
    Beq = 15,
    Bne = 16,
    Blt = 17,
    Bge = 18,
    J = 19,
    Jal = 20,
    Jr = 21,
    Halt = 63,
}

/// MorphoSys opcodes (field `mop`, bits 30..26). 0, 1, 2, 16, 18, 19, 20 follow MS1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Mop {
    Ldctx = 0,
    Ldfb = 1,
    Stfb = 2,
    Dbcb = 3,
    Cbcast = 16,
    Sbcb = 17,
    Wfbi = 18,
    Wfb = 19,
    Rcrisc = 20,
    Zclr = 24,
    Zrdz = 25,
    Zrdc = 26,
    Dwait = 27,
    Rcawk = 28,
}

/// Which context-memory block a broadcast reads, and so the broadcast direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum RowCol {
    /// Row block: line = row; a context reaches the cells of a row.
    #[default]
    Row = 0,
    /// Column block: line = column.
    Col = 1,
}

/// How a frame-buffer broadcast spreads data over the target cells (line `l`, position `p`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Dist {
    /// Every cell gets `fb[addr]`.
    #[default]
    All = 0,
    /// Each line gets its own datum: `fb[addr + l]`.
    PerLine = 1,
    /// Each cell of a line gets its own datum: `fb[addr + p]`.
    PerCell = 2,
}

impl Dist {
    pub fn from_code(c: u32) -> Option<Dist> {
        [Dist::All, Dist::PerLine, Dist::PerCell]
            .get(c as usize)
            .copied()
    }
}

/// Target of a broadcast: all 8 lines (each from its own context set) or a single line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Lines {
    pub rc: RowCol,
    /// `None` = all lines, `Some(l)` = only line `l`.
    pub only: Option<u8>,
}

/// A frame-buffer operand of a broadcast.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FbRef {
    pub set: u8,
    pub addr: u16,
    pub dist: Dist,
}

/// One TinyRISC instruction. Registers are 0..=15; r0 reads as 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Instr {
    /// R form ALU: `rd = rs op rt`.
    Alu {
        op: Opc,
        rd: u8,
        rs: u8,
        rt: u8,
    },
    /// I form ALU: `rt = rs op imm` (ADDI, ANDI, ORI, XORI, SLLI, SRLI, SRAI, SLTI, SLTIU).
    AluI {
        op: Opc,
        rt: u8,
        rs: u8,
        imm: u16,
    },
    /// `rt = imm << 16`.
    Lui {
        rt: u8,
        imm: u16,
    },
    /// `rt = mem[rs + sext(imm)]` (word addresses).
    Lw {
        rt: u8,
        rs: u8,
        imm: i16,
    },
    /// `mem[rs + sext(imm)] = rt`.
    Sw {
        rt: u8,
        rs: u8,
        imm: i16,
    },
    /// Branch to `pc + 1 + off` when `rs cmp rt` (BEQ, BNE, BLT, BGE; signed).
    Branch {
        op: Opc,
        rs: u8,
        rt: u8,
        off: i16,
    },
    /// Jump to the absolute word address.
    J {
        target: u16,
    },
    /// `rt = pc + 1`, jump to `target`.
    Jal {
        rt: u8,
        target: u16,
    },
    /// Jump to the address in `rs`.
    Jr {
        rs: u8,
    },
    Halt,
    /// Load `count` context words from `mem[rs]` into block `block`, starting at (set, ctx).
    Ldctx {
        rs: u8,
        set: u8,
        block: RowCol,
        ctx: u8,
        count: u16,
    },
    /// DMA `words` 32-bit words from `mem[rs]` to FB set/bank at the entry address held in `rfb`.
    Ldfb {
        rs: u8,
        set: u8,
        bank: u8,
        rfb: u8,
        words: u16,
    },
    /// DMA from the FB to `mem[rs]`.
    Stfb {
        rs: u8,
        set: u8,
        bank: u8,
        rfb: u8,
        words: u16,
    },
    /// Broadcast context `ctx` to the lines, no FB data (one cycle).
    Cbcast {
        lines: Lines,
        ctx: u8,
    },
    /// Broadcast with one FB bank on the bus: bank 0 drives FBA, bank 1 drives FBB (two cycles).
    Sbcb {
        lines: Lines,
        ctx: u8,
        fb: FbRef,
        bank: u8,
    },
    /// Broadcast with both banks: bank 0 on FBA, bank 1 on FBB (two cycles).
    Dbcb {
        lines: Lines,
        ctx: u8,
        fb: FbRef,
    },
    /// Write the output registers of one line to FB `set/bank` at `addr + p`.
    Wfbi {
        line: u8,
        rc: RowCol,
        set: u8,
        bank: u8,
        addr: u16,
    },
    /// As `Wfbi`, with the address in register `ra`.
    Wfb {
        line: u8,
        rc: RowCol,
        set: u8,
        bank: u8,
        ra: u8,
    },
    /// `rd = OUT` of cell (row, col).
    Rcrisc {
        rd: u8,
        row: u8,
        col: u8,
    },
    /// Clear the Z-buffer: depth to farthest (0), colour to `rs[23:0]`.
    Zclr {
        rs: u8,
    },
    /// `rd = depth` of the Z-buffer entry at linear address `rs` (= y * width + x).
    Zrdz {
        rd: u8,
        rs: u8,
    },
    /// `rd = colour` (0x00RRGGBB) at linear address `rs`.
    Zrdc {
        rd: u8,
        rs: u8,
    },
    /// Wait until the DMA controller is idle.
    Dwait,
    /// `rd` = number of awake cells.
    Rcawk {
        rd: u8,
    },
}

/// Why a word is not a valid instruction.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InstrError {
    #[error("unknown opcode {0:#x}")]
    BadOpcode(u32),
    #[error("unknown MorphoSys opcode {0:#x}")]
    BadMop(u32),
    #[error("{0}: unused bits are not zero")]
    NonCanonical(&'static str),
    #[error("{0}: {1}")]
    Invalid(&'static str, String),
}

impl Opc {
    pub const ALL: [Opc; 23] = [
        Opc::Add,
        Opc::Sub,
        Opc::And,
        Opc::Or,
        Opc::Xor,
        Opc::Nor,
        Opc::Sll,
        Opc::Srl,
        Opc::Sra,
        Opc::Slt,
        Opc::Sltu,
        Opc::Mul,
        Opc::Lui,
        Opc::Lw,
        Opc::Sw,
        Opc::Beq,
        Opc::Bne,
        Opc::Blt,
        Opc::Bge,
        Opc::J,
        Opc::Jal,
        Opc::Jr,
        Opc::Halt,
    ];
    pub fn from_code(c: u32) -> Option<Opc> {
        Opc::ALL.iter().copied().find(|o| *o as u32 == c)
    }
    /// R-form ALU ops.
    pub fn is_alu_r(self) -> bool {
        (self as u8) <= Opc::Mul as u8
    }
    /// ALU ops with an I form.
    pub fn is_alu_i(self) -> bool {
        matches!(
            self,
            Opc::Add
                | Opc::And
                | Opc::Or
                | Opc::Xor
                | Opc::Sll
                | Opc::Srl
                | Opc::Sra
                | Opc::Slt
                | Opc::Sltu
        )
    }
    pub fn is_branch(self) -> bool {
        matches!(self, Opc::Beq | Opc::Bne | Opc::Blt | Opc::Bge)
    }
    /// Mnemonic of the R form (or of the only form).
    pub fn name(self) -> &'static str {
        match self {
            Opc::Add => "add",
            Opc::Sub => "sub",
            Opc::And => "and",
            Opc::Or => "or",
            Opc::Xor => "xor",
            Opc::Nor => "nor",
            Opc::Sll => "sll",
            Opc::Srl => "srl",
            Opc::Sra => "sra",
            Opc::Slt => "slt",
            Opc::Sltu => "sltu",
            Opc::Mul => "mul",
            Opc::Lui => "lui",
            Opc::Lw => "lw",
            Opc::Sw => "sw",
            Opc::Beq => "beq",
            Opc::Bne => "bne",
            Opc::Blt => "blt",
            Opc::Bge => "bge",
            Opc::J => "j",
            Opc::Jal => "jal",
            Opc::Jr => "jr",
            Opc::Halt => "halt",
        }
    }
    /// Mnemonic of the I form of an ALU op.
    pub fn name_i(self) -> &'static str {
        match self {
            Opc::Add => "addi",
            Opc::And => "andi",
            Opc::Or => "ori",
            Opc::Xor => "xori",
            Opc::Sll => "slli",
            Opc::Srl => "srli",
            Opc::Sra => "srai",
            Opc::Slt => "slti",
            Opc::Sltu => "sltiu",
            other => other.name(),
        }
    }
    /// Does the I form take a signed immediate (printed signed)?
    pub fn imm_signed(self) -> bool {
        matches!(self, Opc::Add | Opc::Slt | Opc::Sltu)
    }
    /// Shift immediates take 0..=31.
    pub fn imm_is_shamt(self) -> bool {
        matches!(self, Opc::Sll | Opc::Srl | Opc::Sra)
    }
}

impl Mop {
    pub const ALL: [Mop; 14] = [
        Mop::Ldctx,
        Mop::Ldfb,
        Mop::Stfb,
        Mop::Dbcb,
        Mop::Cbcast,
        Mop::Sbcb,
        Mop::Wfbi,
        Mop::Wfb,
        Mop::Rcrisc,
        Mop::Zclr,
        Mop::Zrdz,
        Mop::Zrdc,
        Mop::Dwait,
        Mop::Rcawk,
    ];
    pub fn from_code(c: u32) -> Option<Mop> {
        Mop::ALL.iter().copied().find(|o| *o as u32 == c)
    }
    pub fn name(self) -> &'static str {
        match self {
            Mop::Ldctx => "ldctx",
            Mop::Ldfb => "ldfb",
            Mop::Stfb => "stfb",
            Mop::Dbcb => "dbcb",
            Mop::Cbcast => "cbcast",
            Mop::Sbcb => "sbcb",
            Mop::Wfbi => "wfbi",
            Mop::Wfb => "wfb",
            Mop::Rcrisc => "rcrisc",
            Mop::Zclr => "zclr",
            Mop::Zrdz => "zrdz",
            Mop::Zrdc => "zrdc",
            Mop::Dwait => "dwait",
            Mop::Rcawk => "rcawk",
        }
    }
}

fn rowcol(bit: u32) -> RowCol {
    if bit == 1 {
        RowCol::Col
    } else {
        RowCol::Row
    }
}

fn check_reg(name: &'static str, regs: &[u8]) -> Result<(), InstrError> {
    if regs.iter().any(|r| *r > 15) {
        return Err(InstrError::Invalid(name, "register above 15".into()));
    }
    Ok(())
}

fn fit(name: &'static str, f: Field, v: u32) -> Result<(), InstrError> {
    if f.fits(v) {
        Ok(())
    } else {
        Err(InstrError::Invalid(
            name,
            format!("{} = {v} does not fit {} bits", f.name, f.width),
        ))
    }
}

impl Instr {
    /// The mnemonic as the assembler spells it.
    pub fn mnemonic(&self) -> &'static str {
        match self {
            Instr::Alu { op, .. } => op.name(),
            Instr::AluI { op, .. } => op.name_i(),
            Instr::Lui { .. } => "lui",
            Instr::Lw { .. } => "lw",
            Instr::Sw { .. } => "sw",
            Instr::Branch { op, .. } => op.name(),
            Instr::J { .. } => "j",
            Instr::Jal { .. } => "jal",
            Instr::Jr { .. } => "jr",
            Instr::Halt => "halt",
            Instr::Ldctx { .. } => "ldctx",
            Instr::Ldfb { .. } => "ldfb",
            Instr::Stfb { .. } => "stfb",
            Instr::Cbcast { .. } => "cbcast",
            Instr::Sbcb { .. } => "sbcb",
            Instr::Dbcb { .. } => "dbcb",
            Instr::Wfbi { .. } => "wfbi",
            Instr::Wfb { .. } => "wfb",
            Instr::Rcrisc { .. } => "rcrisc",
            Instr::Zclr { .. } => "zclr",
            Instr::Zrdz { .. } => "zrdz",
            Instr::Zrdc { .. } => "zrdc",
            Instr::Dwait => "dwait",
            Instr::Rcawk { .. } => "rcawk",
        }
    }

    /// Range checks that `encode` relies on.
    pub fn validate(&self) -> Result<(), InstrError> {
        let n = self.mnemonic();
        match *self {
            Instr::Alu { op, rd, rs, rt } => {
                check_reg(n, &[rd, rs, rt])?;
                if !op.is_alu_r() {
                    return Err(InstrError::Invalid(n, "not an R-form ALU op".into()));
                }
            }
            Instr::AluI { op, rt, rs, imm } => {
                check_reg(n, &[rt, rs])?;
                if !op.is_alu_i() {
                    return Err(InstrError::Invalid(n, "not an I-form ALU op".into()));
                }
                if op.imm_is_shamt() && imm > 31 {
                    return Err(InstrError::Invalid(n, "shift amount above 31".into()));
                }
            }
            Instr::Lui { rt, .. } => check_reg(n, &[rt])?,
            Instr::Lw { rt, rs, .. } | Instr::Sw { rt, rs, .. } => check_reg(n, &[rt, rs])?,
            Instr::Branch { op, rs, rt, .. } => {
                check_reg(n, &[rs, rt])?;
                if !op.is_branch() {
                    return Err(InstrError::Invalid(n, "not a branch".into()));
                }
            }
            Instr::J { .. } | Instr::Halt | Instr::Dwait => {}
            Instr::Jal { rt, .. } => check_reg(n, &[rt])?,
            Instr::Jr { rs } | Instr::Zclr { rs } => check_reg(n, &[rs])?,
            Instr::Rcawk { rd } => check_reg(n, &[rd])?,
            Instr::Zrdz { rd, rs } | Instr::Zrdc { rd, rs } => check_reg(n, &[rd, rs])?,
            Instr::Ldctx {
                rs,
                set,
                ctx,
                count,
                ..
            } => {
                check_reg(n, &[rs])?;
                fit(n, CTX_SET, set as u32)?;
                fit(n, CTX_FIRST, ctx as u32)?;
                fit(n, CTX_COUNT, count as u32)?;
            }
            Instr::Ldfb {
                rs, set, bank, rfb, ..
            }
            | Instr::Stfb {
                rs, set, bank, rfb, ..
            } => {
                check_reg(n, &[rs, rfb])?;
                fit(n, DMA_FBSET, set as u32)?;
                fit(n, DMA_BANK, bank as u32)?;
            }
            Instr::Cbcast { lines, ctx } => {
                fit(n, BC_LINE, lines.only.unwrap_or(0) as u32)?;
                fit(n, BC_CTX, ctx as u32)?;
            }
            Instr::Sbcb {
                lines,
                ctx,
                fb,
                bank,
            } => {
                fit(n, BC_LINE, lines.only.unwrap_or(0) as u32)?;
                fit(n, BC_CTX, ctx as u32)?;
                fit(n, BC_FBSET, fb.set as u32)?;
                fit(n, BC_BANK, bank as u32)?;
                fit(n, BC_ADDR, fb.addr as u32)?;
            }
            Instr::Dbcb { lines, ctx, fb } => {
                fit(n, BC_LINE, lines.only.unwrap_or(0) as u32)?;
                fit(n, BC_CTX, ctx as u32)?;
                fit(n, BC_FBSET, fb.set as u32)?;
                fit(n, BC_ADDR, fb.addr as u32)?;
            }
            Instr::Wfbi {
                line,
                set,
                bank,
                addr,
                ..
            } => {
                fit(n, BC_LINE, line as u32)?;
                fit(n, BC_FBSET, set as u32)?;
                fit(n, BC_BANK, bank as u32)?;
                fit(n, BC_ADDR, addr as u32)?;
            }
            Instr::Wfb {
                line,
                set,
                bank,
                ra,
                ..
            } => {
                check_reg(n, &[ra])?;
                fit(n, BC_LINE, line as u32)?;
                fit(n, BC_FBSET, set as u32)?;
                fit(n, BC_BANK, bank as u32)?;
            }
            Instr::Rcrisc { rd, row, col } => {
                check_reg(n, &[rd])?;
                fit(n, RC_ROW, row as u32)?;
                fit(n, RC_COL, col as u32)?;
            }
        }
        Ok(())
    }

    /// Encode to a word. The instruction should satisfy [`Instr::validate`].
    pub fn encode(&self) -> u32 {
        let ord_r = |op: Opc, rs: u8, rt: u8, rd: u8| {
            let mut w = OPC.put(0, op as u32);
            w = RS.put(w, rs as u32);
            w = RT.put(w, rt as u32);
            RD.put(w, rd as u32)
        };
        let ord_i = |op: Opc, rs: u8, rt: u8, imm: u16| {
            let mut w = OPC.put(0, op as u32);
            w = IFORM.put(w, 1);
            w = RS.put(w, rs as u32);
            w = RT.put(w, rt as u32);
            IMM16.put(w, imm as u32)
        };
        let m = |mop: Mop| MORPHO.put(MOP.put(0, mop as u32), 1);
        let lines = |w: u32, l: Lines| {
            let w = BC_LINE.put(w, l.only.unwrap_or(0) as u32);
            let w = BC_SCOPE.put(w, l.only.is_some() as u32);
            BC_RC.put(w, l.rc as u32)
        };
        match *self {
            Instr::Alu { op, rd, rs, rt } => ord_r(op, rs, rt, rd),
            Instr::AluI { op, rt, rs, imm } => ord_i(op, rs, rt, imm),
            Instr::Lui { rt, imm } => ord_i(Opc::Lui, 0, rt, imm),
            Instr::Lw { rt, rs, imm } => ord_i(Opc::Lw, rs, rt, imm as u16),
            Instr::Sw { rt, rs, imm } => ord_i(Opc::Sw, rs, rt, imm as u16),
            Instr::Branch { op, rs, rt, off } => ord_i(op, rs, rt, off as u16),
            Instr::J { target } => ord_i(Opc::J, 0, 0, target),
            Instr::Jal { rt, target } => ord_i(Opc::Jal, 0, rt, target),
            Instr::Jr { rs } => ord_r(Opc::Jr, rs, 0, 0),
            Instr::Halt => ord_r(Opc::Halt, 0, 0, 0),
            Instr::Ldctx {
                rs,
                set,
                block,
                ctx,
                count,
            } => {
                let mut w = M_REG.put(m(Mop::Ldctx), rs as u32);
                w = CTX_SET.put(w, set as u32);
                w = CTX_BLOCK.put(w, block as u32);
                w = CTX_FIRST.put(w, ctx as u32);
                CTX_COUNT.put(w, count as u32)
            }
            Instr::Ldfb {
                rs,
                set,
                bank,
                rfb,
                words,
            }
            | Instr::Stfb {
                rs,
                set,
                bank,
                rfb,
                words,
            } => {
                let mop = if matches!(self, Instr::Ldfb { .. }) {
                    Mop::Ldfb
                } else {
                    Mop::Stfb
                };
                let mut w = M_REG.put(m(mop), rs as u32);
                w = DMA_FBSET.put(w, set as u32);
                w = DMA_BANK.put(w, bank as u32);
                w = DMA_RFB.put(w, rfb as u32);
                DMA_WORDS.put(w, words as u32)
            }
            Instr::Cbcast { lines: l, ctx } => BC_CTX.put(lines(m(Mop::Cbcast), l), ctx as u32),
            Instr::Sbcb {
                lines: l,
                ctx,
                fb,
                bank,
            } => {
                let mut w = BC_CTX.put(lines(m(Mop::Sbcb), l), ctx as u32);
                w = BC_FBSET.put(w, fb.set as u32);
                w = BC_BANK.put(w, bank as u32);
                w = BC_DIST.put(w, fb.dist as u32);
                BC_ADDR.put(w, fb.addr as u32)
            }
            Instr::Dbcb { lines: l, ctx, fb } => {
                let mut w = BC_CTX.put(lines(m(Mop::Dbcb), l), ctx as u32);
                w = BC_FBSET.put(w, fb.set as u32);
                w = BC_DIST.put(w, fb.dist as u32);
                BC_ADDR.put(w, fb.addr as u32)
            }
            Instr::Wfbi {
                line,
                rc,
                set,
                bank,
                addr,
            } => {
                let mut w = BC_LINE.put(m(Mop::Wfbi), line as u32);
                w = BC_RC.put(w, rc as u32);
                w = BC_FBSET.put(w, set as u32);
                w = BC_BANK.put(w, bank as u32);
                BC_ADDR.put(w, addr as u32)
            }
            Instr::Wfb {
                line,
                rc,
                set,
                bank,
                ra,
            } => {
                let mut w = BC_LINE.put(m(Mop::Wfb), line as u32);
                w = BC_RC.put(w, rc as u32);
                w = BC_FBSET.put(w, set as u32);
                w = BC_BANK.put(w, bank as u32);
                BC_AREG.put(w, ra as u32)
            }
            Instr::Rcrisc { rd, row, col } => {
                let w = M_REG.put(m(Mop::Rcrisc), rd as u32);
                RC_COL.put(RC_ROW.put(w, row as u32), col as u32)
            }
            Instr::Zclr { rs } => M_REG.put(m(Mop::Zclr), rs as u32),
            Instr::Zrdz { rd, rs } => M_REG2.put(M_REG.put(m(Mop::Zrdz), rd as u32), rs as u32),
            Instr::Zrdc { rd, rs } => M_REG2.put(M_REG.put(m(Mop::Zrdc), rd as u32), rs as u32),
            Instr::Dwait => m(Mop::Dwait),
            Instr::Rcawk { rd } => M_REG.put(m(Mop::Rcawk), rd as u32),
        }
    }

    /// Decode a word; rejects unknown opcodes and non-canonical words.
    pub fn decode(w: u32) -> Result<Instr, InstrError> {
        let i = if MORPHO.get(w) == 1 {
            Self::decode_morpho(w)?
        } else {
            Self::decode_ordinary(w)?
        };
        // Canonical: re-encoding gives the same word.
        if i.encode() != w {
            return Err(InstrError::NonCanonical(i.mnemonic()));
        }
        Ok(i)
    }

    fn decode_ordinary(w: u32) -> Result<Instr, InstrError> {
        let op = Opc::from_code(OPC.get(w)).ok_or(InstrError::BadOpcode(OPC.get(w)))?;
        let rs = RS.get(w) as u8;
        let rt = RT.get(w) as u8;
        let rd = RD.get(w) as u8;
        let imm = IMM16.get(w) as u16;
        let iform = IFORM.get(w) == 1;
        let bad = || Err(InstrError::NonCanonical(op.name()));
        let i = match (op, iform) {
            (op, false) if op.is_alu_r() => Instr::Alu { op, rd, rs, rt },
            (op, true) if op.is_alu_i() => Instr::AluI { op, rt, rs, imm },
            (Opc::Lui, true) => Instr::Lui { rt, imm },
            (Opc::Lw, true) => Instr::Lw {
                rt,
                rs,
                imm: imm as i16,
            },
            (Opc::Sw, true) => Instr::Sw {
                rt,
                rs,
                imm: imm as i16,
            },
            (op, true) if op.is_branch() => Instr::Branch {
                op,
                rs,
                rt,
                off: imm as i16,
            },
            (Opc::J, true) => Instr::J { target: imm },
            (Opc::Jal, true) => Instr::Jal { rt, target: imm },
            (Opc::Jr, false) => Instr::Jr { rs },
            (Opc::Halt, false) => Instr::Halt,
            _ => return bad(),
        };
        i.validate()?;
        Ok(i)
    }

    fn decode_morpho(w: u32) -> Result<Instr, InstrError> {
        let mop = Mop::from_code(MOP.get(w)).ok_or(InstrError::BadMop(MOP.get(w)))?;
        let reg = M_REG.get(w) as u8;
        let lines = Lines {
            rc: rowcol(BC_RC.get(w)),
            only: (BC_SCOPE.get(w) == 1).then_some(BC_LINE.get(w) as u8),
        };
        let dist = Dist::from_code(BC_DIST.get(w)).ok_or(InstrError::Invalid(
            mop.name(),
            "distribution 3 is reserved".into(),
        ));
        let fb = |dist| FbRef {
            set: BC_FBSET.get(w) as u8,
            addr: BC_ADDR.get(w) as u16,
            dist,
        };
        let i = match mop {
            Mop::Ldctx => Instr::Ldctx {
                rs: reg,
                set: CTX_SET.get(w) as u8,
                block: rowcol(CTX_BLOCK.get(w)),
                ctx: CTX_FIRST.get(w) as u8,
                count: CTX_COUNT.get(w) as u16,
            },
            Mop::Ldfb | Mop::Stfb => {
                let (set, bank, rfb, words) = (
                    DMA_FBSET.get(w) as u8,
                    DMA_BANK.get(w) as u8,
                    DMA_RFB.get(w) as u8,
                    DMA_WORDS.get(w) as u16,
                );
                if mop == Mop::Ldfb {
                    Instr::Ldfb {
                        rs: reg,
                        set,
                        bank,
                        rfb,
                        words,
                    }
                } else {
                    Instr::Stfb {
                        rs: reg,
                        set,
                        bank,
                        rfb,
                        words,
                    }
                }
            }
            Mop::Cbcast => Instr::Cbcast {
                lines,
                ctx: BC_CTX.get(w) as u8,
            },
            Mop::Sbcb => Instr::Sbcb {
                lines,
                ctx: BC_CTX.get(w) as u8,
                fb: fb(dist?),
                bank: BC_BANK.get(w) as u8,
            },
            Mop::Dbcb => Instr::Dbcb {
                lines,
                ctx: BC_CTX.get(w) as u8,
                fb: fb(dist?),
            },
            Mop::Wfbi => Instr::Wfbi {
                line: BC_LINE.get(w) as u8,
                rc: lines.rc,
                set: BC_FBSET.get(w) as u8,
                bank: BC_BANK.get(w) as u8,
                addr: BC_ADDR.get(w) as u16,
            },
            Mop::Wfb => Instr::Wfb {
                line: BC_LINE.get(w) as u8,
                rc: lines.rc,
                set: BC_FBSET.get(w) as u8,
                bank: BC_BANK.get(w) as u8,
                ra: BC_AREG.get(w) as u8,
            },
            Mop::Rcrisc => Instr::Rcrisc {
                rd: reg,
                row: RC_ROW.get(w) as u8,
                col: RC_COL.get(w) as u8,
            },
            Mop::Zclr => Instr::Zclr { rs: reg },
            Mop::Zrdz => Instr::Zrdz {
                rd: reg,
                rs: M_REG2.get(w) as u8,
            },
            Mop::Zrdc => Instr::Zrdc {
                rd: reg,
                rs: M_REG2.get(w) as u8,
            },
            Mop::Dwait => Instr::Dwait,
            Mop::Rcawk => Instr::Rcawk { rd: reg },
        };
        i.validate()?;
        Ok(i)
    }

    /// Issue cost in cycles when nothing stalls. Dynamic costs (taken branches, load-use,
    /// DMA busy, array drain, Z-buffer clear) are added by the pipeline; see docs/isa.md.
    pub fn base_cycles(&self) -> u32 {
        match self {
            Instr::Sbcb { .. } | Instr::Dbcb { .. } | Instr::Wfbi { .. } | Instr::Wfb { .. } => 2,
            Instr::Zrdz { .. } | Instr::Zrdc { .. } => 2,
            _ => 1,
        }
    }

    /// Registers read (for hazards and for the RTL command port).
    pub fn reads(&self) -> Vec<u8> {
        match *self {
            Instr::Alu { rs, rt, .. } => vec![rs, rt],
            Instr::AluI { rs, .. } | Instr::Lw { rs, .. } | Instr::Jr { rs } => vec![rs],
            Instr::Sw { rt, rs, .. } | Instr::Branch { rs, rt, .. } => vec![rs, rt],
            Instr::Ldctx { rs, .. } | Instr::Zclr { rs } => vec![rs],
            Instr::Ldfb { rs, rfb, .. } | Instr::Stfb { rs, rfb, .. } => vec![rs, rfb],
            Instr::Wfb { ra, .. } => vec![ra],
            Instr::Zrdz { rs, .. } | Instr::Zrdc { rs, .. } => vec![rs],
            _ => vec![],
        }
    }

    /// Register written, if any (r0 writes are discarded).
    pub fn writes(&self) -> Option<u8> {
        match *self {
            Instr::Alu { rd, .. } => Some(rd),
            Instr::AluI { rt, .. } | Instr::Lui { rt, .. } | Instr::Lw { rt, .. } => Some(rt),
            Instr::Jal { rt, .. } => Some(rt),
            Instr::Rcrisc { rd, .. }
            | Instr::Zrdz { rd, .. }
            | Instr::Zrdc { rd, .. }
            | Instr::Rcawk { rd } => Some(rd),
            _ => None,
        }
    }
}

/// Canonical text. Branch offsets and jump targets print as numbers; the disassembler
/// substitutes labels where it knows them.
impl fmt::Display for Instr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.mnemonic();
        match *self {
            Instr::Alu {
                op: Opc::Add,
                rd: 0,
                rs: 0,
                rt: 0,
            } => f.write_str("nop"),
            Instr::Alu { rd, rs, rt, .. } => write!(f, "{n} ${rd}, ${rs}, ${rt}"),
            Instr::AluI { op, rt, rs, imm } => {
                if op.imm_signed() {
                    write!(f, "{n} ${rt}, ${rs}, {}", imm as i16)
                } else {
                    write!(f, "{n} ${rt}, ${rs}, {imm:#x}")
                }
            }
            Instr::Lui { rt, imm } => write!(f, "lui ${rt}, {imm:#x}"),
            Instr::Lw { rt, rs, imm } | Instr::Sw { rt, rs, imm } => {
                write!(f, "{n} ${rt}, {imm}(${rs})")
            }
            Instr::Branch { rs, rt, off, .. } => write!(f, "{n} ${rs}, ${rt}, {off}"),
            Instr::J { target } => write!(f, "j {target:#x}"),
            Instr::Jal { rt, target } => write!(f, "jal ${rt}, {target:#x}"),
            Instr::Jr { rs } => write!(f, "jr ${rs}"),
            Instr::Halt | Instr::Dwait => f.write_str(n),
            Instr::Ldctx {
                rs,
                set,
                block,
                ctx,
                count,
            } => write!(f, "ldctx ${rs},{set},{},{ctx},{count}", block as u8),
            Instr::Ldfb {
                rs,
                set,
                bank,
                rfb,
                words,
            }
            | Instr::Stfb {
                rs,
                set,
                bank,
                rfb,
                words,
            } => write!(f, "{n} ${rs},{set},{bank},${rfb},{words}"),
            Instr::Cbcast { lines, ctx } => write!(
                f,
                "cbcast {},{},{},{ctx}",
                lines.only.unwrap_or(0),
                lines.only.is_some() as u8,
                lines.rc as u8
            ),
            Instr::Sbcb {
                lines,
                ctx,
                fb,
                bank,
            } => {
                write!(
                    f,
                    "sbcb {},{},{},{ctx},{},{bank},{}",
                    lines.only.unwrap_or(0),
                    lines.only.is_some() as u8,
                    lines.rc as u8,
                    fb.set,
                    fb.addr
                )?;
                if fb.dist != Dist::All {
                    write!(f, ",{}", fb.dist as u8)?;
                }
                Ok(())
            }
            Instr::Dbcb { lines, ctx, fb } => {
                write!(
                    f,
                    "dbcb {},{},{},{ctx},{},{}",
                    lines.only.unwrap_or(0),
                    lines.only.is_some() as u8,
                    lines.rc as u8,
                    fb.set,
                    fb.addr
                )?;
                if fb.dist != Dist::All {
                    write!(f, ",{}", fb.dist as u8)?;
                }
                Ok(())
            }
            Instr::Wfbi {
                line,
                rc,
                set,
                bank,
                addr,
            } => write!(f, "wfbi {line},{},{set},{bank},{addr}", rc as u8),
            Instr::Wfb {
                line,
                rc,
                set,
                bank,
                ra,
            } => write!(f, "wfb {line},{},{set},{bank},${ra}", rc as u8),
            Instr::Rcrisc { rd, row, col } => write!(f, "rcrisc ${rd},{row},{col}"),
            Instr::Zclr { rs } => write!(f, "zclr ${rs}"),
            Instr::Zrdz { rd, rs } | Instr::Zrdc { rd, rs } => write!(f, "{n} ${rd},${rs}"),
            Instr::Rcawk { rd } => write!(f, "rcawk ${rd}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn source_snippets_encode_and_print() {
        let cases = [
            (
                Instr::Ldctx {
                    rs: 15,
                    set: 0,
                    block: RowCol::Row,
                    ctx: 0,
                    count: 384,
                },
                "ldctx $15,0,0,0,384",
            ),
            (
                Instr::Ldfb {
                    rs: 14,
                    set: 0,
                    bank: 0,
                    rfb: 5,
                    words: 28,
                },
                "ldfb $14,0,0,$5,28",
            ),
            (
                Instr::Cbcast {
                    lines: Lines {
                        rc: RowCol::Row,
                        only: None,
                    },
                    ctx: 2,
                },
                "cbcast 0,0,0,2",
            ),
            (
                Instr::Sbcb {
                    lines: Lines {
                        rc: RowCol::Row,
                        only: None,
                    },
                    ctx: 1,
                    fb: FbRef {
                        set: 0,
                        addr: 16,
                        dist: Dist::All,
                    },
                    bank: 0,
                },
                "sbcb 0,0,0,1,0,0,16",
            ),
        ];
        for (i, text) in cases {
            assert_eq!(i.to_string(), text);
            let w = i.encode();
            assert_eq!(MORPHO.get(w), 1);
            assert_eq!(Instr::decode(w), Ok(i));
        }
    }

    #[test]
    fn nop_is_zero_and_halt_decodes() {
        assert_eq!(Instr::decode(0).map(|i| i.to_string()), Ok("nop".into()));
        assert_eq!(Instr::decode(Instr::Halt.encode()), Ok(Instr::Halt));
    }
}
