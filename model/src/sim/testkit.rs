//! Building small programs from the ISA types directly (no text assembler): used by the
//! model's tests, the benchmark and harnesses. Encoding goes through `Instr::encode` and
//! `Context::encode`, the one ISA definition.

use crate::image::{MemoryImage, Segment};
use crate::isa::{Context, Dist, FbRef, Instr, Lines, Opc, RowCol};

/// A memory image under construction: program words from address 0 (or `origin`), plus
/// data segments.
#[derive(Clone, Debug, Default)]
pub struct ImageBuilder {
    origin: u32,
    code: Vec<u32>,
    data: Vec<Segment>,
}

impl ImageBuilder {
    pub fn new() -> Self {
        ImageBuilder::default()
    }

    /// Program at `origin` (entry point = origin).
    pub fn at(origin: u32) -> Self {
        ImageBuilder {
            origin,
            ..Default::default()
        }
    }

    /// Address of the next instruction.
    pub fn here(&self) -> u32 {
        self.origin + self.code.len() as u32
    }

    /// Append an instruction. Panics on an instruction that does not validate (a bug in the
    /// calling test, not user input).
    pub fn op(&mut self, i: Instr) -> &mut Self {
        if let Err(e) = i.validate() {
            panic!("testkit: invalid instruction {i:?}: {e}");
        }
        self.code.push(i.encode());
        self
    }

    pub fn ops(&mut self, is: &[Instr]) -> &mut Self {
        for i in is {
            self.op(*i);
        }
        self
    }

    /// Append a raw word to the program.
    pub fn word(&mut self, w: u32) -> &mut Self {
        self.code.push(w);
        self
    }

    /// Load a 32-bit constant: `lui` + `ori` (or just `ori`/`addi` when it fits).
    pub fn li(&mut self, rt: u8, v: u32) -> &mut Self {
        if v <= 0xffff {
            self.op(Instr::AluI {
                op: Opc::Or,
                rt,
                rs: 0,
                imm: v as u16,
            })
        } else {
            self.op(Instr::Lui {
                rt,
                imm: (v >> 16) as u16,
            });
            if v & 0xffff != 0 {
                self.op(Instr::AluI {
                    op: Opc::Or,
                    rt,
                    rs: rt,
                    imm: v as u16,
                });
            }
            self
        }
    }

    /// A data segment.
    pub fn data(&mut self, addr: u32, words: &[u32]) -> &mut Self {
        self.data.push(Segment {
            addr,
            words: words.to_vec(),
        });
        self
    }

    /// A context image (see [`context_image`]) at `addr`; returns its length in words.
    pub fn contexts(&mut self, addr: u32, entries: &[(u8, u8, Context)]) -> u16 {
        let img = context_image(entries);
        let n = img.len() as u16;
        self.data(addr, &img);
        n
    }

    pub fn build(&self) -> MemoryImage {
        let mut segments = vec![Segment {
            addr: self.origin,
            words: self.code.clone(),
        }];
        segments.extend(self.data.iter().cloned());
        MemoryImage {
            entry: self.origin,
            segments,
        }
    }
}

/// A block's context image, context-major (docs/isa.md "Context images"): the word of
/// (ctx `k`, set `s`) at `8·k + s`, up to the highest context given; other slots KEEPP.
/// Entries are `(ctx, set, context)`.
pub fn context_image(entries: &[(u8, u8, Context)]) -> Vec<u32> {
    let kmax = entries.iter().map(|e| e.0 as usize).max().unwrap_or(0);
    let mut img = vec![0u32; 8 * (kmax + 1)];
    for &(k, s, c) in entries {
        img[8 * k as usize + (s as usize & 7)] = c.encode();
    }
    img
}

/// `cbcast` to all lines of a block.
pub fn cbcast_all(rc: RowCol, ctx: u8) -> Instr {
    Instr::Cbcast {
        lines: Lines { rc, only: None },
        ctx,
    }
}

/// `cbcast` to one line.
pub fn cbcast_line(rc: RowCol, line: u8, ctx: u8) -> Instr {
    Instr::Cbcast {
        lines: Lines {
            rc,
            only: Some(line),
        },
        ctx,
    }
}

/// `sbcb` (one bank on the bus).
pub fn sbcb(lines: Lines, ctx: u8, set: u8, bank: u8, addr: u16, dist: Dist) -> Instr {
    Instr::Sbcb {
        lines,
        ctx,
        fb: FbRef { set, addr, dist },
        bank,
    }
}

/// `ldfb rs, set, bank, rfb, words`.
pub fn ldfb(rs: u8, set: u8, bank: u8, rfb: u8, words: u16) -> Instr {
    Instr::Ldfb {
        rs,
        set,
        bank,
        rfb,
        words,
    }
}

/// `ldctx rs, set, block, ctx, count`.
pub fn ldctx(rs: u8, set: u8, block: RowCol, ctx: u8, count: u16) -> Instr {
    Instr::Ldctx {
        rs,
        set,
        block,
        ctx,
        count,
    }
}

/// `addi rt, rs, k`.
pub fn addi(rt: u8, rs: u8, k: i16) -> Instr {
    Instr::AluI {
        op: Opc::Add,
        rt,
        rs,
        imm: k as u16,
    }
}

pub const NOP: Instr = Instr::Alu {
    op: Opc::Add,
    rd: 0,
    rs: 0,
    rt: 0,
};
