//! Round trips over every valid context word and TinyRISC instruction:
//! `decode(encode(x)) == x`, `parse(x.to_string()) == x`, and for arbitrary words
//! "decode fails, or re-encodes to the same word and prints text that parses back".

use model::asm::{parse_context, parse_instr};
use model::isa::context::Shape;
use model::isa::{
    Cond, Context, Dist, FbRef, Instr, Lines, Mop, Opc, OperandB, RcOp, RowCol, Shift, SrcA, SrcB,
};
use proptest::prelude::*;

fn rowcol(b: u16) -> RowCol {
    if b & 1 == 1 {
        RowCol::Col
    } else {
        RowCol::Row
    }
}

/// Build a valid context of op `RcOp::ALL[k]` from raw random fields.
fn context_from(k: usize, r: [u16; 8]) -> Context {
    let op = RcOp::ALL[k % RcOp::ALL.len()];
    let a = SrcA::from_code(r[0] as u32 % 32).unwrap();
    let shift = match r[1] % 3 {
        0 => Shift::None,
        1 => Shift::Left((r[1] / 3 % 15 + 1) as u8),
        _ => Shift::Right((r[1] / 3 % 15 + 1) as u8),
    };
    let b = if r[2].is_multiple_of(3) {
        OperandB::Imm((r[3] % 4096) as i16 - 2048)
    } else {
        OperandB::Src(SrcB::from_code(r[3] as u32 % 23).unwrap(), shift)
    };
    let (rd, wr, wo) = match r[4] % 3 {
        0 => ((r[5] % 16) as u8, true, true),
        1 => (0, false, true),
        _ => ((r[5] % 16) as u8, true, false),
    };
    let cond = Cond::from_code(r[6] as u32 % 8).unwrap();
    let tag = (r[7] % 16) as u8;
    match op.shape() {
        Shape::None => Context::KEEPP,
        Shape::DA => Context {
            op,
            a,
            b: OperandB::Src(SrcB::Reg(0), shift),
            rd,
            wr,
            wo,
            cond,
        },
        Shape::DB => Context {
            op,
            a: SrcA::Reg(0),
            b,
            rd,
            wr,
            // DIVST keeps its state in OUT.
            wo: wo || op == RcOp::Divst,
            cond,
        },
        Shape::DAB => Context {
            op,
            a,
            b,
            rd,
            wr,
            wo,
            cond,
        },
        Shape::AB => Context::cmp(
            a,
            match b {
                OperandB::Src(s, _) => OperandB::Src(s, Shift::None),
                imm => imm,
            },
        )
        .when(cond),
        Shape::Branch => Context::pbran(cond, tag),
        Shape::Target => Context::ptarg(tag),
        Shape::Zport => Context::zstor((r[5] % 16) as u8, (r[3] % 256) as u8).when(cond),
    }
}

fn arb_context() -> impl Strategy<Value = Context> {
    (0usize..RcOp::ALL.len(), any::<[u16; 8]>()).prop_map(|(k, r)| context_from(k, r))
}

fn lines(r: u16) -> Lines {
    Lines {
        rc: rowcol(r),
        only: (r & 2 == 2).then_some((r >> 2) as u8 % 8),
    }
}

fn fb(r: u16, a: u16) -> FbRef {
    FbRef {
        set: (r & 1) as u8,
        addr: a % 2048,
        dist: Dist::from_code((r >> 1) as u32 % 3).unwrap(),
    }
}

/// Build a valid instruction of variant `k` from raw random fields.
fn instr_from(k: u8, r: [u16; 6]) -> Instr {
    let reg = |i: usize| (r[i] % 16) as u8;
    let alu_r: Vec<Opc> = Opc::ALL.iter().copied().filter(|o| o.is_alu_r()).collect();
    let alu_i: Vec<Opc> = Opc::ALL.iter().copied().filter(|o| o.is_alu_i()).collect();
    let branches = [Opc::Beq, Opc::Bne, Opc::Blt, Opc::Bge];
    match k % 24 {
        0 => Instr::Alu {
            op: alu_r[r[0] as usize % alu_r.len()],
            rd: reg(1),
            rs: reg(2),
            rt: reg(3),
        },
        1 => {
            let op = alu_i[r[0] as usize % alu_i.len()];
            Instr::AluI {
                op,
                rt: reg(1),
                rs: reg(2),
                imm: if op.imm_is_shamt() { r[3] % 32 } else { r[3] },
            }
        }
        2 => Instr::Lui {
            rt: reg(1),
            imm: r[3],
        },
        3 => Instr::Lw {
            rt: reg(1),
            rs: reg(2),
            imm: r[3] as i16,
        },
        4 => Instr::Sw {
            rt: reg(1),
            rs: reg(2),
            imm: r[3] as i16,
        },
        5 => Instr::Branch {
            op: branches[r[0] as usize % 4],
            rs: reg(1),
            rt: reg(2),
            off: r[3] as i16,
        },
        6 => Instr::J { target: r[3] },
        7 => Instr::Jal {
            rt: reg(1),
            target: r[3],
        },
        8 => Instr::Jr { rs: reg(1) },
        9 => Instr::Halt,
        10 => Instr::Ldctx {
            rs: reg(1),
            set: (r[2] % 8) as u8,
            block: rowcol(r[0]),
            ctx: (r[4] % 64) as u8,
            count: r[3] % 4096,
        },
        11 => Instr::Ldfb {
            rs: reg(1),
            set: (r[0] & 1) as u8,
            bank: (r[0] >> 1 & 1) as u8,
            rfb: reg(2),
            words: r[3],
        },
        12 => Instr::Stfb {
            rs: reg(1),
            set: (r[0] & 1) as u8,
            bank: (r[0] >> 1 & 1) as u8,
            rfb: reg(2),
            words: r[3],
        },
        13 => Instr::Cbcast {
            lines: lines(r[0]),
            ctx: (r[4] % 64) as u8,
        },
        14 => Instr::Sbcb {
            lines: lines(r[0]),
            ctx: (r[4] % 64) as u8,
            fb: fb(r[1], r[3]),
            bank: (r[2] & 1) as u8,
        },
        15 => Instr::Dbcb {
            lines: lines(r[0]),
            ctx: (r[4] % 64) as u8,
            fb: fb(r[1], r[3]),
        },
        16 => Instr::Wfbi {
            line: (r[0] % 8) as u8,
            rc: rowcol(r[1]),
            set: (r[2] & 1) as u8,
            bank: (r[2] >> 1 & 1) as u8,
            addr: r[3] % 2048,
        },
        17 => Instr::Wfb {
            line: (r[0] % 8) as u8,
            rc: rowcol(r[1]),
            set: (r[2] & 1) as u8,
            bank: (r[2] >> 1 & 1) as u8,
            ra: reg(4),
        },
        18 => Instr::Rcrisc {
            rd: reg(1),
            row: (r[2] % 8) as u8,
            col: (r[3] % 8) as u8,
        },
        19 => Instr::Zclr { rs: reg(1) },
        20 => Instr::Zrdz {
            rd: reg(1),
            rs: reg(2),
        },
        21 => Instr::Zrdc {
            rd: reg(1),
            rs: reg(2),
        },
        22 => Instr::Dwait,
        _ => Instr::Rcawk { rd: reg(1) },
    }
}

fn arb_instr() -> impl Strategy<Value = Instr> {
    (0u8..24, any::<[u16; 6]>()).prop_map(|(k, r)| instr_from(k, r))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn context_round_trips(c in arb_context()) {
        prop_assert_eq!(c.validate(), Ok(()));
        let w = c.encode();
        prop_assert_eq!(Context::decode(w), Ok(c));
        let text = c.to_string();
        prop_assert_eq!(parse_context(&text).map_err(|e| e.to_string()), Ok(c), "text {}", text);
        // Lower case and aliases parse to the same context.
        let lower = text.to_ascii_lowercase();
        prop_assert_eq!(parse_context(&lower).map_err(|e| e.to_string()), Ok(c), "text {}", lower);
        let alias = text.replacen(c.op.mnemonic(), c.op.alias(), 1);
        prop_assert_eq!(parse_context(&alias).map_err(|e| e.to_string()), Ok(c), "text {}", alias);
    }

    #[test]
    fn instr_round_trips(i in arb_instr()) {
        prop_assert_eq!(i.validate(), Ok(()));
        let w = i.encode();
        prop_assert_eq!(Instr::decode(w), Ok(i));
        let text = i.to_string();
        prop_assert_eq!(parse_instr(&text).map_err(|e| e.to_string()), Ok(i), "text {}", text);
        let upper = text.to_ascii_uppercase();
        prop_assert_eq!(parse_instr(&upper).map_err(|e| e.to_string()), Ok(i), "text {}", upper);
    }

    #[test]
    fn random_words_decode_canonically(w in any::<u32>()) {
        if let Ok(c) = Context::decode(w) {
            prop_assert_eq!(c.encode(), w);
            prop_assert_eq!(parse_context(&c.to_string()).ok(), Some(c));
        }
        if let Ok(i) = Instr::decode(w) {
            prop_assert_eq!(i.encode(), w);
            prop_assert_eq!(parse_instr(&i.to_string()).ok(), Some(i));
        }
    }

    /// Words one or two bit flips away from valid ones: the near misses a decoder gets wrong.
    #[test]
    fn mutated_words_decode_canonically(c in arb_context(), i in arb_instr(), b1 in 0u32..32, b2 in 0u32..32) {
        for w in [c.encode() ^ (1 << b1), c.encode() ^ (1 << b1) ^ (1 << b2),
                  i.encode() ^ (1 << b1), i.encode() ^ (1 << b1) ^ (1 << b2)] {
            if let Ok(c) = Context::decode(w) {
                prop_assert_eq!(c.encode(), w);
                prop_assert_eq!(parse_context(&c.to_string()).ok(), Some(c));
            }
            if let Ok(i) = Instr::decode(w) {
                prop_assert_eq!(i.encode(), w);
                prop_assert_eq!(parse_instr(&i.to_string()).ok(), Some(i));
            }
        }
    }
}

/// Every combination of the upper 16 context bits (op, mux A, rd, wr, wo) with a spread of
/// lower halves (both operand-B forms, every mux B code, shifts, conditions, reserved bits).
#[test]
fn context_words_exhaustive_upper_half() {
    let mut lows: Vec<u32> = Vec::new();
    for cond in 0..8u32 {
        lows.push(cond << 13 | 1 << 12); // #0
        lows.push(cond << 13 | 1 << 12 | 0x0ff);
        lows.push(cond << 13 | 1 << 12 | 0x800); // #-2048
    }
    for mux_b in 0..32u32 {
        lows.push(mux_b << 7);
        lows.push(mux_b << 7 | 1 << 6 | 3 << 2); // <<3
        lows.push(mux_b << 7 | 5 << 2); // >>5
        lows.push(mux_b << 7 | 1 << 6); // left by 0: not canonical
        lows.push(mux_b << 7 | 1); // reserved bit
        lows.push(2 << 13 | mux_b << 7);
    }
    let mut valid = 0u32;
    for hi in 0..=0xffffu32 {
        for lo in &lows {
            let w = hi << 16 | lo;
            if let Ok(c) = Context::decode(w) {
                assert_eq!(c.encode(), w, "{w:#010x}");
                valid += 1;
                if valid.is_multiple_of(97) {
                    assert_eq!(parse_context(&c.to_string()).ok(), Some(c), "{w:#010x} {c}");
                }
            }
        }
    }
    assert!(valid > 100_000, "only {valid} valid words");
}

/// Every value of the top 12 instruction bits (MorphoSys flag, opcode, I flag, first
/// register) with a spread of low bits.
#[test]
fn instr_words_exhaustive_top_bits() {
    let mut x: u32 = 0x1234_5678;
    let mut lows: Vec<u32> = vec![0, 0xfffff, 0x00001, 0x80000];
    for _ in 0..60 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        lows.push(x & 0xfffff);
    }
    let mut seen_ops = std::collections::HashSet::new();
    for hi in 0..4096u32 {
        for lo in &lows {
            let w = hi << 20 | lo;
            if let Ok(i) = Instr::decode(w) {
                assert_eq!(i.encode(), w, "{w:#010x}");
                assert_eq!(parse_instr(&i.to_string()).ok(), Some(i), "{w:#010x} {i}");
                seen_ops.insert(i.mnemonic());
            }
        }
    }
    // Every mnemonic shows up somewhere in the sweep.
    // 23 ordinary opcodes, 9 I-form ALU names, 14 MorphoSys ops.
    assert_eq!(
        seen_ops.len(),
        Opc::ALL.len() + 9 + Mop::ALL.len(),
        "{seen_ops:?}"
    );
}
