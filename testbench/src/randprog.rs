//! Random *valid* programs for lockstep: proptest strategies for contexts (every RcOp, mux
//! source, shift, constant, predicate, PBRAN/PTARG sleep and wake, ZSTOR) in both blocks,
//! and TinyRISC sequences of broadcasts in all modes, DMA transfers, FB writes, read-backs,
//! Z-buffer clears and bounded loops. Every program halts.
//!
//! A [`RandProgram`] renders to assembly (`.s` + `.ctx`) that the project's assembler
//! accepts; [`RandProgram::image`] assembles exactly that text, so a failing case written
//! out is the program that failed. Shrinking removes body operations and simplifies
//! contexts towards KEEPP.
//!
//! Memory layout (default assembler placement): contexts at 0x64 (row, then column),
//! FB source data at [`DATA`], `stfb`/`sw` scratch at [`SCRATCH`], program at [`PROGRAM`].

use model::arch::Arch;
use model::asm::{build_kernel, KernelOptions, Source};
use model::image::MemoryImage;
use model::isa::context::Shape;
use model::isa::{
    Cond, Context, Dist, FbRef, Instr, Lines, Opc, OperandB, RcOp, RowCol, Shift, SrcA, SrcB,
};
use model::sim::Config;
use proptest::prelude::*;
use std::fmt::Write as _;

pub const DATA: u32 = 0x200;
pub const SCRATCH: u32 = 0x300;
pub const PROGRAM: u32 = 0x400;
/// Words of FB source data.
pub const DATA_WORDS: usize = 32;
/// Contexts per block at most (8 sets each: 64 words per image).
pub const MAX_CONTEXTS: usize = 8;

/// The machine the programs are made for: small memories keep the RTL fast and make
/// Z-buffer hits (and same-pixel pairs) likely.
pub fn config() -> Config {
    Config {
        fb_depth: 64,
        z_width: 8,
        z_height: 8,
        mem_words: 1 << 12,
        max_cycles: 20_000,
        ..Config::default()
    }
}

/// One step of the program body (a few TinyRISC instructions each).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Op {
    Nop,
    Cbcast {
        lines: Lines,
        ctx: u8,
    },
    Sbcb {
        lines: Lines,
        ctx: u8,
        fb: FbRef,
        bank: u8,
    },
    Dbcb {
        lines: Lines,
        ctx: u8,
        fb: FbRef,
    },
    Wfbi {
        line: u8,
        rc: RowCol,
        set: u8,
        bank: u8,
        addr: u16,
    },
    /// `wfb` with the address in `$5`.
    Wfb {
        line: u8,
        rc: RowCol,
        set: u8,
        bank: u8,
        addr: u16,
    },
    /// Reload `count` context words from the images (word `start` of row+column) into
    /// (block, set, ctx).
    Ldctx {
        block: RowCol,
        set: u8,
        ctx: u8,
        start: u16,
        count: u16,
    },
    Ldfb {
        set: u8,
        bank: u8,
        entry: u16,
        off: u16,
        words: u16,
    },
    Stfb {
        set: u8,
        bank: u8,
        entry: u16,
        off: u16,
        words: u16,
    },
    Dwait,
    Rcrisc {
        rd: u8,
        row: u8,
        col: u8,
    },
    Rcawk {
        rd: u8,
    },
    Zclr {
        colour: u16,
    },
    /// zrdz (`colour` false) or zrdc at linear address `addr`.
    Zrd {
        colour: bool,
        rd: u8,
        addr: u16,
    },
    Sw {
        rt: u8,
        off: u16,
    },
    Lw {
        rt: u8,
        off: u16,
    },
    /// A TinyRISC sequence ([`crate::randrisc`]).
    Risc(crate::randrisc::RiscOp),
    /// The body `n` times (a counted loop on `$4`; bodies hold no loops).
    Loop {
        n: u8,
        body: Vec<Op>,
    },
}

/// A random program: context images, FB source data and the body.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RandProgram {
    /// `row[k][s]`: context k of set (row) s.
    pub row: Vec<[Context; 8]>,
    pub col: Vec<[Context; 8]>,
    pub data: Vec<u32>,
    pub body: Vec<Op>,
}

/// A PBRAN/PTARG label: 0..3 and 8..11, so that tags also differ in bit 3 alone.
fn tag(label: u8) -> u8 {
    label % 4 + 8 * (label / 4 % 2)
}

/// Build a context from raw choices; shrinking the choices towards 0 gives KEEPP.
#[allow(clippy::too_many_arguments)]
fn build_context(
    kind: u8,
    op: u8,
    a: u8,
    b: u8,
    rd: u8,
    sh: (u8, u8),
    imm: i16,
    cond: u8,
    dest: u8,
    label: u8,
    mask: u8,
) -> Context {
    let cond = Cond::from_code(cond as u32 % 8).unwrap_or(Cond::Al);
    let c = match kind {
        0..=9 => Context::KEEPP,
        // Small constants into the pixel registers r10..r15 (x, y inside the 8 x 8 Z-buffer).
        10..=29 => Context::db(
            RcOp::Bypsb,
            10 + rd % 6,
            OperandB::Imm(imm.rem_euclid(11) - 1),
        ),
        30..=74 => {
            let a = SrcA::from_code(a as u32 % 32).unwrap_or(SrcA::Reg(0));
            let b = if imm % 3 == 0 {
                OperandB::Imm(imm)
            } else {
                let s = SrcB::from_code(b as u32 % 23).unwrap_or(SrcB::Reg(0));
                let shift = match sh.0 % 4 {
                    1 => Shift::Left(1 + sh.1 % 15),
                    2 => Shift::Right(1 + sh.1 % 15),
                    _ => Shift::None,
                };
                OperandB::Src(s, shift)
            };
            let opc = RcOp::ALL[op as usize % RcOp::ALL.len()];
            let mut c = match opc.shape() {
                Shape::DA => Context::da(opc, rd, a),
                Shape::DB => Context::db(opc, rd, b),
                Shape::DAB => Context::dab(opc, rd, a, b),
                Shape::AB => Context::cmp(a, b),
                Shape::Branch => Context::pbran(cond, tag(label)),
                Shape::Target => Context::ptarg(tag(label)),
                Shape::Zport => Context::zstor(rd, mask),
                Shape::None => Context::KEEPP,
            };
            if opc.shape().predicable() && dest % 2 == 1 {
                c = c.when(cond);
            }
            if opc.shape().has_dest() && opc != RcOp::Divst {
                match dest / 2 % 4 {
                    1 => {
                        c.wr = false;
                        c.rd = 0;
                    }
                    2 => c.wo = false,
                    _ => {}
                }
            }
            c
        }
        // ZSTOR from the pixel registers; masks with both ports of a line, so the two
        // ports often hit the same pixel in one cycle.
        75..=86 => {
            let m = match mask % 4 {
                0 => 0x03,
                1 => 0xff,
                2 => 0x0c,
                _ => mask,
            };
            let c = Context::zstor(10, m);
            if dest % 3 == 1 {
                c.when(cond)
            } else {
                c
            }
        }
        87..=93 => Context::pbran(cond, tag(label)),
        _ => Context::ptarg(tag(label)),
    };
    if c.validate().is_ok() {
        c
    } else {
        Context::KEEPP
    }
}

/// A valid context.
pub fn context() -> impl Strategy<Value = Context> {
    (
        (0u8..100, any::<u8>(), 0u8..32, 0u8..23, 0u8..16),
        (
            (0u8..4, 0u8..15),
            -2048i16..2048,
            0u8..8,
            any::<u8>(),
            0u8..16,
        ),
        any::<u8>(),
    )
        .prop_map(
            |((kind, op, a, b, rd), (sh, imm, cond, dest, label), mask)| {
                build_context(kind, op, a, b, rd, sh, imm, cond, dest, label, mask)
            },
        )
}

fn block_contexts() -> impl Strategy<Value = Vec<[Context; 8]>> {
    prop::collection::vec(prop::array::uniform8(context()), 1..=MAX_CONTEXTS)
}

fn rowcol() -> impl Strategy<Value = RowCol> {
    prop_oneof![Just(RowCol::Row), Just(RowCol::Col)]
}

fn lines() -> impl Strategy<Value = Lines> {
    (rowcol(), prop::option::of(0u8..8)).prop_map(|(rc, only)| Lines { rc, only })
}

fn dist() -> impl Strategy<Value = Dist> {
    prop_oneof![Just(Dist::All), Just(Dist::PerLine), Just(Dist::PerCell)]
}

fn fbref() -> impl Strategy<Value = FbRef> {
    (0u8..2, 0u16..2048, dist()).prop_map(|(set, addr, dist)| FbRef { set, addr, dist })
}

/// Registers the body may overwrite with read-backs: not $1..$5, $13, $14.
fn result_reg() -> impl Strategy<Value = u8> {
    prop_oneof![6u8..13, Just(15u8)]
}

/// A body operation without loops.
pub fn leaf_op() -> impl Strategy<Value = Op> {
    prop_oneof![
        1 => Just(Op::Nop),
        12 => (lines(), 0u8..10).prop_map(|(lines, ctx)| Op::Cbcast { lines, ctx }),
        4 => (lines(), 0u8..10, fbref(), 0u8..2)
            .prop_map(|(lines, ctx, fb, bank)| Op::Sbcb { lines, ctx, fb, bank }),
        2 => (lines(), 0u8..10, fbref()).prop_map(|(lines, ctx, fb)| Op::Dbcb { lines, ctx, fb }),
        2 => (0u8..8, rowcol(), 0u8..2, 0u8..2, 0u16..2048)
            .prop_map(|(line, rc, set, bank, addr)| Op::Wfbi { line, rc, set, bank, addr }),
        2 => (0u8..8, rowcol(), 0u8..2, 0u8..2, 0u16..2048)
            .prop_map(|(line, rc, set, bank, addr)| Op::Wfb { line, rc, set, bank, addr }),
        1 => (rowcol(), 0u8..8, 0u8..MAX_CONTEXTS as u8, 0u16..128, 0u16..24).prop_map(
            |(block, set, ctx, start, count)| Op::Ldctx { block, set, ctx, start, count }
        ),
        2 => (0u8..2, 0u8..2, 0u16..128, 0u16..DATA_WORDS as u16, 0u16..12)
            .prop_map(|(set, bank, entry, off, words)| Op::Ldfb { set, bank, entry, off, words }),
        2 => (0u8..2, 0u8..2, 0u16..128, 0u16..32, 0u16..12)
            .prop_map(|(set, bank, entry, off, words)| Op::Stfb { set, bank, entry, off, words }),
        1 => Just(Op::Dwait),
        1 => (result_reg(), 0u8..8, 0u8..8).prop_map(|(rd, row, col)| Op::Rcrisc { rd, row, col }),
        1 => result_reg().prop_map(|rd| Op::Rcawk { rd }),
        1 => any::<u16>().prop_map(|c| Op::Zclr { colour: c & 0x7fff }),
        1 => (any::<bool>(), result_reg(), 0u16..72)
            .prop_map(|(colour, rd, addr)| Op::Zrd { colour, rd, addr }),
        1 => (result_reg(), 0u16..48).prop_map(|(rt, off)| Op::Sw { rt, off }),
        1 => (result_reg(), 0u16..48).prop_map(|(rt, off)| Op::Lw { rt, off }),
    ]
}

/// A body operation: mostly a leaf, sometimes (1 in 11) a short counted loop. The loop
/// count is an `Option`, so a loop shrinks to its first operation (`None`) rather than to an
/// unrelated leaf, as `prop_oneof!` would. The body comes first in the tuple: proptest
/// shrinks a tuple's elements in order and does not go back, so the loop body is already
/// minimal when dropping the loop is tried.
pub fn op() -> impl Strategy<Value = Op> {
    (
        prop::collection::vec(leaf_op(), 1..8),
        prop::option::weighted(1.0 / 11.0, 1u8..6),
    )
        .prop_map(|(mut body, n)| match n {
            Some(n) => Op::Loop { n, body },
            None => body.swap_remove(0),
        })
}

/// A whole program with a body of `ops` operations (before loops expand).
pub fn program(ops: std::ops::Range<usize>) -> impl Strategy<Value = RandProgram> {
    // The body first: proptest shrinks a tuple in order, so operations go before contexts.
    (
        prop::collection::vec(op(), ops),
        block_contexts(),
        block_contexts(),
        any::<u64>(),
    )
        .prop_map(|(body, row, col, seed)| RandProgram {
            row,
            col,
            data: data_words(seed),
            body,
        })
}

// ------------------------------------------------------------------------------------------
// Z-buffer-heavy programs
// ------------------------------------------------------------------------------------------

/// A context of a Z-buffer-heavy program from raw choices (towards 0: KEEPP): the pixel
/// registers r10..r15 (x, y, z, colour of ZSTOR r10) from small constants (x, y one off the
/// 8 x 8 screen on each side, z in 0..7 so ties are common), from the FB buses (sbcb: per
/// cell or per line) and from ramps (rising and falling depths, moving pixels); ZSTOR with
/// masks that put both ports of a line on one pixel; CMPAB on the depth to predicate them;
/// PBRAN/PTARG; and one in ten any context of [`context`].
fn build_z_context(kind: u8, sel: u8, imm: i16, cond: u8, mask: u8, any: Context) -> Context {
    let cond = Cond::from_code(cond as u32 % 8).unwrap_or(Cond::Al);
    let r = 10 + sel % 3;
    let step = |lo: i16, n: i16| OperandB::Imm(lo + imm.rem_euclid(n));
    let c = match kind {
        0..=3 => Context::KEEPP,
        4..=17 if r == 12 => Context::db(RcOp::Bypsb, r, step(0, 32)),
        4..=17 => Context::db(RcOp::Bypsb, r, step(-1, 10)),
        // Mostly rising depths; falling ones and moving pixels.
        18..=33 => match sel / 3 % 6 {
            0 => Context::da(RcOp::Incmt, r, SrcA::Reg(r)),
            1 => Context::da(RcOp::Decmt, r, SrcA::Reg(r)),
            2 => Context::dab(RcOp::Addab, r, SrcA::Reg(r), step(-3, 7)),
            3 => Context::dab(RcOp::Addab, 12, SrcA::Reg(12), step(1, 4)),
            4 => Context::da(RcOp::Incmt, 12, SrcA::Reg(12)),
            _ => Context::dab(RcOp::Subab, 12, SrcA::Reg(12), step(0, 3)),
        },
        34..=41 if sel % 2 == 0 => Context::da(RcOp::Bypas, r, SrcA::FbA),
        34..=41 => Context::db(RcOp::Bypsb, r, OperandB::Src(SrcB::FbB, Shift::None)),
        42..=45 => Context::db(RcOp::Bypsb, 13 + sel % 3, OperandB::Imm(imm)),
        46..=81 => {
            let m = match mask % 8 {
                0 => 0x03,
                1 => 0xff,
                2 => 0x0c,
                3 => 0x01,
                4 => 0x02,
                5 => 0x30,
                6 => 0xc0,
                _ => mask,
            };
            let c = Context::zstor(10, m);
            if sel % 4 == 3 {
                c.when(cond)
            } else {
                c
            }
        }
        82..=85 => Context::cmp(SrcA::Reg(12), step(0, 32)),
        // Few sleeps, more wake-ups on the same two tags (0 and 8: they differ in bit 3 alone).
        86 => Context::pbran(cond, 8 * (sel % 2)),
        87..=89 => Context::ptarg(8 * (sel % 2)),
        _ => any,
    };
    if c.validate().is_ok() {
        c
    } else {
        Context::KEEPP
    }
}

/// A valid context of a Z-buffer-heavy program.
pub fn z_context() -> impl Strategy<Value = Context> {
    (
        (0u8..100, 0u8..16, -2048i16..2048, 0u8..8, any::<u8>()),
        context(),
    )
        .prop_map(|((kind, sel, imm, cond, mask), any)| {
            build_z_context(kind, sel, imm, cond, mask, any)
        })
}

/// The 8 sets of context `k` of a Z-buffer-heavy block: 3 in 4 the context of its role
/// (k = 0, 1, 2: x, y, z from constants; 3: a depth ramp, mostly rising; 4, 5: ZSTOR;
/// 6: a moving pixel or a rising depth; 7: any [`z_context`]), so broadcasts of a few indices set a pixel, move its depth and
/// store it. Half of them are the same on every line, as a kernel's are: every cell then
/// works on one pixel, so requests meet in one cycle and in consecutive ones.
fn z_role(k: u8) -> impl Strategy<Value = [Context; 8]> {
    let one = move || {
        (
            0u8..4,
            0u8..16,
            -2048i16..2048,
            0u8..8,
            any::<u8>(),
            z_context(),
        )
            .prop_map(move |(p, sel, imm, cond, mask, any)| {
                let kind = match (p, k) {
                    (3, _) | (_, 7..) => return any,
                    (_, 0..=2) => 4,
                    (_, 3 | 6) => 18,
                    _ => 46,
                };
                // Constants: sel picks the register (10 + sel % 3); ramps: sel / 3 % 6.
                let sel = match k {
                    0..=2 => k + 3 * (sel / 3),
                    3 => [3, 4, 4, 12, 2, 5][sel as usize % 6] * 3 + sel % 3,
                    6 => [0, 2, 4, 3][sel as usize % 4] * 3 + sel % 2,
                    _ => sel,
                };
                build_z_context(kind, sel, imm, cond, mask, any)
            })
    };
    (prop::array::uniform8(one()), any::<bool>())
        .prop_map(|(s, same)| if same { [s[0]; 8] } else { s })
}

fn z_fbref() -> impl Strategy<Value = FbRef> {
    (0u8..2, 0u16..64, dist()).prop_map(|(set, addr, dist)| FbRef { set, addr, dist })
}

/// A body operation of a Z-buffer-heavy program without loops: mostly broadcasts (runs of
/// them put requests on one pixel in consecutive cycles), FB loads of coordinates followed
/// by FB broadcasts (FB-interlock stalls), clears between writes and read-backs.
pub fn z_leaf_op() -> impl Strategy<Value = Op> {
    prop_oneof![
        30 => (lines(), 0u8..MAX_CONTEXTS as u8).prop_map(|(lines, ctx)| Op::Cbcast { lines, ctx }),
        5 => (lines(), 0u8..MAX_CONTEXTS as u8, z_fbref(), 0u8..2)
            .prop_map(|(lines, ctx, fb, bank)| Op::Sbcb { lines, ctx, fb, bank }),
        2 => (lines(), 0u8..MAX_CONTEXTS as u8, z_fbref())
            .prop_map(|(lines, ctx, fb)| Op::Dbcb { lines, ctx, fb }),
        4 => (0u8..2, 0u8..2, 0u16..64, 0u16..DATA_WORDS as u16, 1u16..12)
            .prop_map(|(set, bank, entry, off, words)| Op::Ldfb { set, bank, entry, off, words }),
        1 => (0u8..2, 0u8..2, 0u16..64, 0u16..32, 1u16..8)
            .prop_map(|(set, bank, entry, off, words)| Op::Stfb { set, bank, entry, off, words }),
        3 => any::<u16>().prop_map(|c| Op::Zclr { colour: c & 0x7fff }),
        3 => (any::<bool>(), result_reg(), 0u16..66)
            .prop_map(|(colour, rd, addr)| Op::Zrd { colour, rd, addr }),
        1 => Just(Op::Dwait),
        1 => (0u8..8, rowcol(), 0u8..2, 0u8..2, 0u16..64)
            .prop_map(|(line, rc, set, bank, addr)| Op::Wfbi { line, rc, set, bank, addr }),
        1 => Just(Op::Nop),
        1 => (result_reg(), 0u8..8, 0u8..8).prop_map(|(rd, row, col)| Op::Rcrisc { rd, row, col }),
    ]
}

/// A body operation of a Z-buffer-heavy program: 7 in 20 a counted loop (as [`op`]).
pub fn z_op() -> impl Strategy<Value = Op> {
    (
        prop::collection::vec(z_leaf_op(), 1..6),
        prop::option::weighted(0.35, 1u8..9),
    )
        .prop_map(|(mut body, n)| match n {
            Some(n) => Op::Loop { n, body },
            None => body.swap_remove(0),
        })
}

/// Row context `k` of a depth-ladder program: x and y (k = 0, 1) the same constant on every
/// row, z (k = 2) rising row by row by `step` (0 gives ties on every row), ZSTOR (k = 4) on
/// both ports, on port 1, or on ports alternating row by row, PBRAN and PTARG on one tag
/// (k = 5, 6); the other indices as [`z_role`].
fn ladder_role(k: u8) -> BoxedStrategy<[Context; 8]> {
    let konst = |rd: u8, v: i16| Context::db(RcOp::Bypsb, rd, OperandB::Imm(v));
    match k {
        0 | 1 => (0i16..8).prop_map(move |v| [konst(10 + k, v); 8]).boxed(),
        2 => (1i16..8, prop_oneof![1 => Just(0i16), 4 => 1i16..3])
            .prop_map(move |(base, step)| {
                std::array::from_fn(|row| konst(12, base + step * row as i16))
            })
            .boxed(),
        // Both ports, port 1 alone, or ports alternating row by row (forwarding across them).
        4 => prop_oneof![
            Just([0xffu8; 2]),
            Just([0x02; 2]),
            Just([0x01, 0x02]),
            Just([0x02, 0x01])
        ]
        .prop_map(|m| std::array::from_fn(|row| Context::zstor(10, m[row % 2])))
        .boxed(),
        // Sleep on tag 8 where the condition holds (k = 5), and wake (k = 6): the ladder
        // ends with both, so cells sleep and wake in every ladder program.
        5 => (0u32..8)
            .prop_map(|c| [Context::pbran(Cond::from_code(c).unwrap_or(Cond::Al), 8); 8])
            .boxed(),
        6 => Just([Context::ptarg(8); 8]).boxed(),
        _ => z_role(k).boxed(),
    }
}

/// A depth ladder, `n` times: clear the Z-buffer, set x, y and z on every row, then ZSTOR row
/// after row in consecutive cycles (mostly in the order z rises: a write per row, each on
/// the pixel the cycle before wrote, which the RTL must forward; else falling: rejects),
/// then sleep the cells whose flags meet a condition and wake them.
fn ladder_op() -> impl Strategy<Value = Op> {
    (1u8..3, any::<u16>(), prop::bool::weighted(0.8)).prop_map(|(n, colour, rising)| {
        let all = |ctx| Op::Cbcast {
            lines: Lines {
                rc: RowCol::Row,
                only: None,
            },
            ctx,
        };
        let mut body = vec![
            Op::Zclr {
                colour: colour & 0x7fff,
            },
            all(0),
            all(1),
            all(2),
        ];
        body.extend((0..8u8).map(|l| Op::Cbcast {
            lines: Lines {
                rc: RowCol::Row,
                only: Some(if rising { l } else { 7 - l }),
            },
            ctx: 4,
        }));
        body.extend([all(5), all(6)]);
        Op::Loop { n, body }
    })
}

/// The 8 context blocks of a Z-buffer-heavy program (`role` gives each index's contexts),
/// the first `n` of them kept (at least `min`).
fn z_blocks(
    role: fn(u8) -> BoxedStrategy<[Context; 8]>,
    min: usize,
) -> impl Strategy<Value = Vec<[Context; 8]>> {
    (
        (role(0), role(1), role(2), role(3)),
        (role(4), role(5), role(6), role(7)),
        min..=MAX_CONTEXTS,
    )
        .prop_map(|((a, b, c, d), (e, f, g, h), n)| {
            let mut v = vec![a, b, c, d, e, f, g, h];
            v.truncate(n);
            v
        })
}

/// A Z-buffer-heavy program: [`z_context`]s, FB data of small coordinates (-1..9 in each
/// half-word) and a body of [`z_op`]s after a `dwait` (the contexts are loaded first). One in
/// two is a depth-ladder program: ladder row contexts and one body operation in three a
/// [`ladder_op`] (the campaign's source of Z writes and forwarding hits).
pub fn z_program(ops: std::ops::Range<usize>) -> impl Strategy<Value = RandProgram> {
    let plain = (
        prop::collection::vec(z_op(), ops.clone()),
        z_blocks(|k| z_role(k).boxed(), 1),
    );
    let ladder = (
        prop::collection::vec(prop_oneof![2 => z_op(), 1 => ladder_op()], ops),
        z_blocks(ladder_role, 7),
    );
    (
        prop_oneof![1 => plain, 1 => ladder],
        z_blocks(|k| z_role(k).boxed(), 1),
        any::<u64>(),
    )
        .prop_map(|((mut body, row), col, seed)| {
            body.insert(0, Op::Dwait);
            let small = |h: u32| ((h % 11) as i32 - 1) as u32 & 0xffff;
            let data = data_words(seed)
                .into_iter()
                .map(|w| {
                    if seed == 0 {
                        0
                    } else {
                        small(w & 0xffff) | small(w >> 16) << 16
                    }
                })
                .collect();
            RandProgram {
                row,
                col,
                data,
                body,
            }
        })
}

/// FB source data from one seed (splitmix64), so shrinking it is one number.
fn data_words(seed: u64) -> Vec<u32> {
    let mut x = seed;
    (0..DATA_WORDS)
        .map(|_| {
            if seed == 0 {
                return 0;
            }
            x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            (z ^ (z >> 31)) as u32
        })
        .collect()
}

fn addi(rt: u8, rs: u8, k: i32) -> Instr {
    Instr::AluI {
        op: Opc::Add,
        rt,
        rs,
        imm: k as i16 as u16,
    }
}

impl RandProgram {
    pub fn row_base(&self) -> u32 {
        model::asm::DEFAULT_CTX_BASE
    }
    pub fn col_base(&self) -> u32 {
        self.row_base() + 8 * self.row.len() as u32
    }
    fn image_words(&self) -> u32 {
        8 * (self.row.len() + self.col.len()) as u32
    }

    fn leaf(&self, op: &Op, out: &mut Vec<Instr>) {
        match *op {
            Op::Nop => out.push(addi(0, 0, 0)),
            Op::Cbcast { lines, ctx } => out.push(Instr::Cbcast { lines, ctx }),
            Op::Sbcb {
                lines,
                ctx,
                fb,
                bank,
            } => out.push(Instr::Sbcb {
                lines,
                ctx,
                fb,
                bank,
            }),
            Op::Dbcb { lines, ctx, fb } => out.push(Instr::Dbcb { lines, ctx, fb }),
            Op::Wfbi {
                line,
                rc,
                set,
                bank,
                addr,
            } => out.push(Instr::Wfbi {
                line,
                rc,
                set,
                bank,
                addr,
            }),
            Op::Wfb {
                line,
                rc,
                set,
                bank,
                addr,
            } => {
                out.push(addi(5, 0, addr as i32));
                out.push(Instr::Wfb {
                    line,
                    rc,
                    set,
                    bank,
                    ra: 5,
                });
            }
            Op::Ldctx {
                block,
                set,
                ctx,
                start,
                count,
            } => {
                // Only context words from the images, so every CM word stays valid.
                let total = self.image_words() as u16;
                let start = start % total;
                let count = count.min(total - start);
                out.push(addi(3, 13, start as i32));
                out.push(Instr::Ldctx {
                    rs: 3,
                    set,
                    block,
                    ctx,
                    count,
                });
            }
            Op::Ldfb {
                set,
                bank,
                entry,
                off,
                words,
            } => {
                let off = off % DATA_WORDS as u16;
                let words = words.min(DATA_WORDS as u16 - off);
                out.push(addi(3, 1, off as i32));
                out.push(addi(5, 0, entry as i32));
                out.push(Instr::Ldfb {
                    rs: 3,
                    set,
                    bank,
                    rfb: 5,
                    words,
                });
            }
            Op::Stfb {
                set,
                bank,
                entry,
                off,
                words,
            } => {
                out.push(addi(3, 2, off as i32));
                out.push(addi(5, 0, entry as i32));
                out.push(Instr::Stfb {
                    rs: 3,
                    set,
                    bank,
                    rfb: 5,
                    words,
                });
            }
            Op::Dwait => out.push(Instr::Dwait),
            Op::Rcrisc { rd, row, col } => out.push(Instr::Rcrisc { rd, row, col }),
            Op::Rcawk { rd } => out.push(Instr::Rcawk { rd }),
            Op::Zclr { colour } => {
                out.push(addi(5, 0, colour as i32));
                out.push(Instr::Zclr { rs: 5 });
            }
            Op::Zrd { colour, rd, addr } => {
                out.push(addi(5, 0, addr as i32));
                out.push(if colour {
                    Instr::Zrdc { rd, rs: 5 }
                } else {
                    Instr::Zrdz { rd, rs: 5 }
                });
            }
            Op::Sw { rt, off } => out.push(Instr::Sw {
                rt,
                rs: 2,
                imm: off as i16,
            }),
            Op::Lw { rt, off } => out.push(Instr::Lw {
                rt,
                rs: 2,
                imm: off as i16,
            }),
            Op::Risc(ref r) => r.emit(out),
            Op::Loop { .. } => {}
        }
    }

    /// The TinyRISC program, from [`PROGRAM`] on.
    pub fn instructions(&self) -> Vec<Instr> {
        let mut v = vec![
            addi(13, 0, self.row_base() as i32),
            addi(14, 0, self.col_base() as i32),
            addi(1, 0, DATA as i32),
            addi(2, 0, SCRATCH as i32),
            Instr::Ldctx {
                rs: 13,
                set: 0,
                block: RowCol::Row,
                ctx: 0,
                count: 8 * self.row.len() as u16,
            },
            Instr::Ldctx {
                rs: 14,
                set: 0,
                block: RowCol::Col,
                ctx: 0,
                count: 8 * self.col.len() as u16,
            },
        ];
        for op in &self.body {
            match op {
                Op::Loop { n, body } => {
                    v.push(addi(4, 0, *n as i32));
                    let top = v.len();
                    for o in body {
                        self.leaf(o, &mut v);
                    }
                    v.push(addi(4, 4, -1));
                    // Branch offsets are relative to pc + 1.
                    let off = top as i32 - (v.len() as i32 + 1);
                    v.push(Instr::Branch {
                        op: Opc::Bne,
                        rs: 4,
                        rt: 0,
                        off: off as i16,
                    });
                }
                o => self.leaf(o, &mut v),
            }
        }
        v.push(Instr::Halt);
        v
    }

    /// The `.s` text (assemble with the `.ctx` text: `morpho asm P.s --contexts P.ctx`).
    pub fn program_text(&self) -> String {
        let mut s = String::from(
            "// morpho random program (testbench/src/randprog.rs); assemble with its .ctx:\n\
             //   morpho asm P.s --contexts P.ctx -o P.hex\n",
        );
        let _ = writeln!(s, "        .org {:#x}", DATA);
        for chunk in self.data.chunks(8) {
            let words: Vec<String> = chunk.iter().map(|w| format!("{w:#010x}")).collect();
            let _ = writeln!(s, "        .word {}", words.join(", "));
        }
        let _ = writeln!(s, "        .org {:#x}\n        .entry main\nmain:", PROGRAM);
        for i in self.instructions() {
            let _ = writeln!(s, "        {i}");
        }
        s
    }

    /// The `.ctx` text: every slot written, so each image is 8 words per context.
    pub fn context_text(&self) -> String {
        let mut s = String::new();
        for (name, blk) in [("row", &self.row), ("col", &self.col)] {
            let _ = writeln!(s, ".block {name}");
            for (k, sets) in blk.iter().enumerate() {
                for (l, c) in sets.iter().enumerate() {
                    let _ = writeln!(s, "set {k},{l} {c};");
                }
            }
        }
        s
    }

    /// Assemble the rendered text.
    pub fn image(&self) -> Result<MemoryImage, String> {
        let (p, c) = (self.program_text(), self.context_text());
        build_kernel(
            Some(Source::new("random.s", &p)),
            Some(Source::new("random.ctx", &c)),
            &KernelOptions::default(),
        )
        .map(|k| k.image)
        .map_err(|e| e.to_string())
    }

    /// Write `DIR/NAME.s` and `DIR/NAME.ctx`; returns the `.s` path.
    pub fn write(&self, dir: &std::path::Path, name: &str) -> std::io::Result<std::path::PathBuf> {
        std::fs::create_dir_all(dir)?;
        let s = dir.join(format!("{name}.s"));
        std::fs::write(&s, self.program_text())?;
        std::fs::write(dir.join(format!("{name}.ctx")), self.context_text())?;
        Ok(s)
    }
}

// ------------------------------------------------------------------------------------------
// Campaigns
// ------------------------------------------------------------------------------------------

use crate::lockstep::{
    write_divergence_waves, Chunks, Divergence, Lockstep, RtlSetup, WaveOptions,
};
use crate::system_lockstep::{write_system_divergence_waves, SystemLockstep, SystemSetup};
use proptest::test_runner::{Config as PtConfig, RngAlgorithm, TestError, TestRng, TestRunner};
use std::cell::Cell;
use std::path::{Path, PathBuf};

/// Why a program failed.
#[derive(Clone, Debug)]
pub enum CaseFailure {
    Diverged(Box<Divergence>),
    /// Assembler, TinyRISC or VCD error: the generator made an invalid program, or a file
    /// could not be written (an engine's panic or run-time error is a [`Divergence`] with
    /// its `failure`).
    Error(String),
}

impl std::fmt::Display for CaseFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CaseFailure::Diverged(d) => write!(f, "{d}"),
            CaseFailure::Error(e) => write!(f, "error: {e}"),
        }
    }
}

pub use crate::coverage::Coverage;
use crate::coverage::Observer;

/// One program in lockstep: the cycles run and what they exercised, or why it failed.
pub fn check(
    prog: &RandProgram,
    max_cycles: u64,
    setup: Option<&RtlSetup>,
) -> Result<(u64, Coverage), CaseFailure> {
    check_arch(prog, Arch::BASE, max_cycles, setup)
}

/// [`config`] for the machine variant `arch`.
pub fn config_for(arch: Arch) -> Config {
    Config { arch, ..config() }
}

/// [`check`] on the machine variant `arch`.
pub fn check_arch(
    prog: &RandProgram,
    arch: Arch,
    max_cycles: u64,
    setup: Option<&RtlSetup>,
) -> Result<(u64, Coverage), CaseFailure> {
    let err = |e: String| CaseFailure::Error(e);
    let image = prog.image().map_err(|e| err(format!("assembler: {e}")))?;
    let cfg = config_for(arch);
    let mut ls = Lockstep::new(&image, &cfg, setup).map_err(|e| err(e.to_string()))?;
    let mut obs = Observer::new();
    while !ls.halted() && ls.cycle() < max_cycles {
        obs.before(ls.model());
        let div = ls.step(true).map_err(|e| err(e.to_string()))?;
        obs.after(ls.model());
        if let Some(d) = div {
            return Err(CaseFailure::Diverged(Box::new(d)));
        }
    }
    let r = ls.report(max_cycles);
    Ok((r.cycles, obs.finish(&r)))
}

/// [`check`] under the system lockstep: the model's machine against the all-RTL system
/// (the RTL TinyRISC cross-checked too).
pub fn check_system(
    prog: &RandProgram,
    max_cycles: u64,
    setup: Option<&SystemSetup>,
) -> Result<(u64, Coverage), CaseFailure> {
    check_system_arch(prog, Arch::BASE, max_cycles, setup)
}

/// [`check_system`] on the machine variant `arch`.
pub fn check_system_arch(
    prog: &RandProgram,
    arch: Arch,
    max_cycles: u64,
    setup: Option<&SystemSetup>,
) -> Result<(u64, Coverage), CaseFailure> {
    let err = |e: String| CaseFailure::Error(e);
    let image = prog.image().map_err(|e| err(format!("assembler: {e}")))?;
    let mut ls = SystemLockstep::with_setup(&image, &config_for(arch), setup)
        .map_err(|e| err(e.to_string()))?;
    let mut obs = Observer::new();
    while !ls.halted() && ls.cycle() < max_cycles {
        obs.before(ls.model().module());
        let div = ls.step(true).map_err(|e| err(e.to_string()))?;
        obs.after(ls.model().module());
        if let Some(d) = div {
            return Err(CaseFailure::Diverged(Box::new(d)));
        }
    }
    let r = ls.report(max_cycles);
    Ok((r.cycles, obs.finish(&r)))
}

/// Where a campaign's cases run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Engines {
    /// The module lockstep (the model's TinyRISC drives both modules).
    #[default]
    Module,
    /// The system lockstep (model machine against the all-RTL system), every case.
    System,
    /// Every Nth case (N - 1, 2N - 1, …) on the system, the others on the module.
    SystemEvery(usize),
}

impl Engines {
    /// Case `i` (from 0) runs on the system.
    fn system(self, i: usize) -> bool {
        match self {
            Engines::Module => false,
            Engines::System => true,
            Engines::SystemEvery(n) => n > 0 && i % n == n - 1,
        }
    }
}

/// What a campaign runs on the RTL after reset: on the module (`module`) and on the
/// system (`system`) lockstep's cases.
#[derive(Clone, Copy, Default)]
pub struct Setups<'a> {
    pub module: Option<&'a RtlSetup>,
    pub system: Option<&'a SystemSetup>,
}

/// One case on the module (`system` false) or the system lockstep.
fn check_on(
    system: bool,
    prog: &RandProgram,
    arch: Arch,
    max_cycles: u64,
    setups: Setups,
) -> Result<(u64, Coverage), CaseFailure> {
    match system {
        true => check_system_arch(prog, arch, max_cycles, setups.system),
        false => check_arch(prog, arch, max_cycles, setups.module),
    }
}

/// Which programs a campaign generates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Focus {
    /// Half [`program`], half [`z_program`].
    #[default]
    Mixed,
    /// Only [`z_program`].
    Zbuffer,
    /// Only [`crate::randrisc::risc_program`] (TinyRISC sequences among the operations).
    Risc,
}

/// The programs of a campaign with `focus`.
pub fn focused_program(focus: Focus, ops: std::ops::Range<usize>) -> BoxedStrategy<RandProgram> {
    match focus {
        Focus::Mixed => prop_oneof![1 => program(ops.clone()), 1 => z_program(ops)].boxed(),
        Focus::Zbuffer => z_program(ops).boxed(),
        Focus::Risc => crate::randrisc::risc_program(ops).boxed(),
    }
}

/// Options of a campaign.
#[derive(Clone, Debug)]
pub struct CampaignOptions {
    pub cases: u32,
    pub seed: u64,
    pub max_cycles: u64,
    /// Body operations per program.
    pub ops: std::ops::Range<usize>,
    /// Where the minimal failing program goes.
    pub out: PathBuf,
    /// Shrinking steps at most (each one is a lockstep run).
    pub max_shrink_iters: u32,
    pub focus: Focus,
    /// Check only the cases (numbered from 0) `i` with `i % count == index` of (index,
    /// count); the others are drawn, so each case is the same program as unsharded.
    pub shard: Option<(usize, usize)>,
    /// Which lockstep the cases run under.
    pub engines: Engines,
    /// The machine variant both engines are (docs/architecture.md §7).
    pub arch: Arch,
}

impl Default for CampaignOptions {
    fn default() -> Self {
        CampaignOptions {
            cases: 200,
            seed: 1,
            max_cycles: 20_000,
            // Minimum 1: proptest never shrinks a vec below its minimum length.
            ops: 1..90,
            out: PathBuf::from("waves"),
            max_shrink_iters: 256,
            focus: Focus::Mixed,
            shard: None,
            engines: Engines::Module,
            arch: Arch::BASE,
        }
    }
}

/// A failing case after shrinking.
#[derive(Clone, Debug)]
pub struct Failure {
    /// The divergence (or error) report of the minimal program.
    pub report: String,
    pub program: RandProgram,
    /// `.s` file written (its `.ctx` is next to it).
    pub file: Option<PathBuf>,
    /// The divergence of the minimal program (none for an error).
    pub divergence: Option<Box<Divergence>>,
}

/// Counts of a campaign: programs and lockstep cycles (shrinking runs included).
#[derive(Clone, Debug, Default)]
pub struct Campaign {
    pub programs: u64,
    pub cycles: u64,
    /// Summed over the passing programs.
    pub coverage: Coverage,
    pub failure: Option<Failure>,
    /// Stopped early (`should_stop` returned true).
    pub stopped: bool,
}

/// Run `opts.cases` random programs in lockstep with proptest (seeded, shrinking on
/// failure). `progress(programs, cycles)` is called after each program; `should_stop`
/// ends the campaign early (Ctrl-C).
pub fn campaign(
    opts: &CampaignOptions,
    setup: Option<&RtlSetup>,
    progress: &dyn Fn(u64, u64),
    should_stop: &dyn Fn() -> bool,
) -> Campaign {
    let setups = Setups {
        module: setup,
        system: None,
    };
    campaign_with(opts, setups, progress, should_stop)
}

/// [`campaign`] with a setup for each lockstep's RTL.
pub fn campaign_with(
    opts: &CampaignOptions,
    setups: Setups,
    progress: &dyn Fn(u64, u64),
    should_stop: &dyn Fn() -> bool,
) -> Campaign {
    let setup = setups.module;
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&opts.seed.to_le_bytes());
    let cfg = PtConfig {
        cases: opts.cases,
        max_shrink_iters: opts.max_shrink_iters,
        failure_persistence: None,
        ..PtConfig::default()
    };
    let mut runner = TestRunner::new_with_rng(cfg, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
    let (programs, cycles, stopped) = (Cell::new(0u64), Cell::new(0u64), Cell::new(false));
    let coverage = Cell::new(Coverage::default());
    let max_cycles = opts.max_cycles;
    let case = Cell::new(0usize);
    // The engine of the first failing case, kept while proptest shrinks it.
    let failing_on: Cell<Option<bool>> = Cell::new(None);
    let result = runner.run(&focused_program(opts.focus, opts.ops.clone()), |p| {
        case.set(case.get() + 1);
        if opts
            .shard
            .is_some_and(|(index, count)| (case.get() - 1) % count != index)
        {
            return Ok(());
        }
        if should_stop() {
            stopped.set(true);
            return Ok(());
        }
        let system = failing_on
            .get()
            .unwrap_or_else(|| opts.engines.system(case.get() - 1));
        let r = check_on(system, &p, opts.arch, max_cycles, setups);
        if r.is_err() && failing_on.get().is_none() {
            failing_on.set(Some(system));
        }
        programs.set(programs.get() + 1);
        if let Ok((c, cov)) = &r {
            cycles.set(cycles.get() + c);
            let mut t = coverage.get();
            t.add(cov);
            coverage.set(t);
        }
        progress(programs.get(), cycles.get());
        r.map(|_| ())
            .map_err(|e| TestCaseError::fail(e.to_string()))
    });
    let mut out = Campaign {
        programs: programs.get(),
        cycles: cycles.get(),
        coverage: coverage.get(),
        failure: None,
        stopped: stopped.get(),
    };
    match result {
        Ok(()) => {}
        Err(TestError::Fail(_, prog)) => {
            let name = format!("fuzz-equiv-seed{}", opts.seed);
            let file = prog.write(&opts.out, &name).ok();
            let mut divergence = None;
            let system = failing_on.get().unwrap_or(false);
            let report = match check_on(system, &prog, opts.arch, max_cycles, setups) {
                Err(CaseFailure::Diverged(mut d)) => {
                    let w = WaveOptions {
                        dir: opts.out.clone(),
                        name: name.clone(),
                        window: 64,
                    };
                    if let Ok(img) = prog.image() {
                        let cfg = config_for(opts.arch);
                        let waves = match system {
                            true => write_system_divergence_waves(
                                &img,
                                &cfg,
                                setups.system,
                                &Chunks::default(),
                                d.cycle,
                                &w,
                            ),
                            false => write_divergence_waves(&img, &cfg, setup, d.cycle, &w),
                        };
                        match waves {
                            Ok(p) => d.waves = p,
                            Err(e) => return failed(out, format!("{d}waves: {e}"), prog, file),
                        }
                    }
                    let text = d.to_string();
                    divergence = Some(d);
                    text
                }
                Err(e) => e.to_string(),
                Ok(_) => "the failure did not reproduce on the minimal program".into(),
            };
            out.failure = Some(Failure {
                report,
                program: prog,
                file,
                divergence,
            });
        }
        Err(TestError::Abort(why)) => {
            out.failure = Some(Failure {
                report: format!("campaign aborted: {why}"),
                program: RandProgram {
                    row: vec![],
                    col: vec![],
                    data: vec![],
                    body: vec![],
                },
                file: None,
                divergence: None,
            });
        }
    }
    out
}

fn failed(
    mut c: Campaign,
    report: String,
    program: RandProgram,
    file: Option<PathBuf>,
) -> Campaign {
    c.failure = Some(Failure {
        report,
        program,
        file,
        divergence: None,
    });
    c
}

/// Write `prog` as `DIR/NAME.s` + `.ctx` (for reproducing a failure by hand).
pub fn write_program(prog: &RandProgram, dir: &Path, name: &str) -> std::io::Result<PathBuf> {
    prog.write(dir, name)
}
