//! The model's fast paths against its reference paths: random context memories, random cell
//! states and random command streams run through two modules, one with
//! `set_reference_path(true)` (every line through the line-by-line spec code), and every
//! cell state, counter, Z-buffer request and status must agree after every cycle.
//! (`sim_array.rs::per_line_and_64_lane_paths_agree` checks single contexts directly.)

mod sim_util;
use sim_util::*;

/// A small deterministic generator (no external randomness in tests).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) as u32
    }
    fn below(&mut self, n: u32) -> u32 {
        self.next() % n
    }
    fn chance(&mut self, one_in: u32) -> bool {
        self.below(one_in) == 0
    }
}

/// A random valid context word of any op (PBRAN/PTARG/ZSTOR included): random fields, each
/// zeroed with probability 1/2 so that the canonical forms come up, until one decodes.
fn random_word(g: &mut Lcg) -> u32 {
    // (shift, width) of op, mux_a, rd, wr, wo, cond, I, imm12 / mux_b+shift.
    const FIELDS: [(u32, u32); 8] = [
        (27, 5),
        (22, 5),
        (18, 4),
        (17, 1),
        (16, 1),
        (13, 3),
        (12, 1),
        (2, 10),
    ];
    loop {
        let mut w = 0u32;
        for (i, &(sh, width)) in FIELDS.iter().enumerate() {
            let mut v = g.next() & ((1 << width) - 1);
            if i == 0 {
                v = g.below(27);
            } else if i == 7 && g.chance(2) {
                // An immediate (ZSTOR masks, constants) rather than mux B + shift.
                w |= if g.chance(2) {
                    g.below(256)
                } else {
                    g.below(4096)
                };
                continue;
            }
            if i != 0 && g.chance(2) {
                v = 0;
            }
            w |= v << sh;
        }
        if g.chance(3) {
            // Small labels so that PTARG finds sleepers with its tag.
            w = (w & !0xfff) | g.below(4);
        }
        if Context::decode(w).is_ok() {
            return w;
        }
    }
}

/// An invalid context word (reserved bits set).
fn invalid_word(g: &mut Lcg) -> u32 {
    loop {
        let w = g.next() | 1;
        if Context::decode(w).is_err() {
            return w;
        }
    }
}

/// The 8 words of one (block, ctx) slot: uniform, two distinct, all random, or KEEPP.
fn random_slot(g: &mut Lcg, allow_invalid: bool) -> [u32; 8] {
    let a = random_word(g);
    let b = random_word(g);
    let mut s = match g.below(7) {
        0 | 1 => [a; 8],
        2 => std::array::from_fn(|_| if g.chance(2) { a } else { b }),
        3 => std::array::from_fn(|_| random_word(g)),
        4 => {
            // An ALU op with cond AL on every line: the plain SIMD case.
            let mut w = a;
            while matches!(w >> 27, 0 | 24..=26) {
                w = random_word(g);
            }
            [w & !(7 << 13); 8]
        }
        5 => [0; 8],
        _ => {
            // The render kernel's MIMD shape (docs/kernels.md §5): mostly KEEPP lines, a
            // ZSTOR line, and a few ordinary lines sharing two or three contexts (the
            // fast path's per-context plan groups them; more than two groups run per line).
            let c = [a, b, random_word(g)];
            let mut s = [0u32; 8];
            for w in s.iter_mut() {
                if g.chance(2) {
                    *w = c[g.below(3) as usize];
                }
            }
            s[g.below(8) as usize] = Context::zstor(g.below(11) as u8, g.below(256) as u8).encode();
            s
        }
    };
    if allow_invalid && g.chance(40) {
        s[g.below(8) as usize] = invalid_word(g);
    }
    s
}

/// A random cell; it sleeps with probability 1 / `sleep_one_in`.
fn random_cell(g: &mut Lcg, sleep_one_in: u32) -> CellState {
    let mut s = CellState::reset();
    for r in s.regs.iter_mut() {
        *r = match g.below(4) {
            0 => g.below(16) as u16,
            1 => 0,
            _ => g.next() as u16,
        };
    }
    s.out = if g.chance(3) { g.below(4) } else { g.next() };
    s.z = g.chance(2);
    s.n = g.chance(2);
    s.awake = !g.chance(sleep_one_in);
    s.tag = g.below(4) as u8;
    s
}

fn random_lines(g: &mut Lcg) -> Lines {
    Lines {
        rc: if g.chance(2) {
            RowCol::Row
        } else {
            RowCol::Col
        },
        only: if g.chance(4) {
            Some(g.below(8) as u8)
        } else {
            None
        },
    }
}

fn random_fb(g: &mut Lcg) -> FbRef {
    FbRef {
        set: g.below(2) as u8,
        addr: g.below(2048) as u16,
        dist: match g.below(3) {
            0 => Dist::All,
            1 => Dist::PerLine,
            _ => Dist::PerCell,
        },
    }
}

const CTXS: u32 = 12;
/// Words of the rigs' external memory (`Rig::new`).
const MEM_WORDS: u32 = 4096;

/// One cycle's command and how many idle beats must follow it (issue rules of §4.1).
fn random_command(g: &mut Lcg) -> (Command, usize) {
    let ctx = g.below(CTXS) as u8;
    match g.below(20) {
        0..=10 => (
            cmd(
                Instr::Cbcast {
                    lines: random_lines(g),
                    ctx,
                },
                0,
                0,
            ),
            0,
        ),
        11..=12 => (
            cmd(
                Instr::Sbcb {
                    lines: random_lines(g),
                    ctx,
                    fb: random_fb(g),
                    bank: g.below(2) as u8,
                },
                0,
                0,
            ),
            1,
        ),
        13 => (
            cmd(
                Instr::Dbcb {
                    lines: random_lines(g),
                    ctx,
                    fb: random_fb(g),
                },
                0,
                0,
            ),
            1,
        ),
        14 => (cmd(Instr::Rcawk { rd: 1 }, 0, 0), 0),
        // DMA transfers, so that quiet cycles run with the DMA busy (a transfer issued
        // while one is busy is ignored, on both paths alike).
        15 => (
            cmd(
                Instr::Ldctx {
                    rs: 1,
                    set: g.below(8) as u8,
                    block: if g.chance(2) {
                        RowCol::Row
                    } else {
                        RowCol::Col
                    },
                    ctx,
                    count: 1 + g.below(24) as u16,
                },
                g.below(MEM_WORDS - 32),
                0,
            ),
            0,
        ),
        k @ (16 | 17) => {
            let (set, bank) = (g.below(2) as u8, g.below(2) as u8);
            let (rs, rfb) = (1, 2);
            let i = if k == 16 {
                ldfb(rs, set, bank, rfb, 1 + g.below(16) as u16)
            } else {
                let words = 1 + g.below(8) as u16;
                Instr::Stfb {
                    rs,
                    set,
                    bank,
                    rfb,
                    words,
                }
            };
            (cmd(i, g.below(MEM_WORDS - 32), g.below(1024)), 0)
        }
        // A Z clear now and then (32 cycles on the rigs' 8 x 8 Z-buffer, colour on cmd_rs),
        // with broadcasts, Z requests and DMA going on around it.
        18 if g.chance(6) => (cmd(Instr::Zclr { rs: 1 }, g.next(), 0), 0),
        _ => (Command::default(), 0),
    }
}

fn assert_same(fast: &Rig, refr: &Rig, what: &str) {
    assert_eq!(fast.m.cells(), refr.m.cells(), "cells, {what}");
    assert_eq!(fast.m.stats(), refr.m.stats(), "counters, {what}");
    assert_eq!(fast.m.z_pending(), refr.m.z_pending(), "Z requests, {what}");
    assert_eq!(
        fast.m.last_zcycle(),
        refr.m.last_zcycle(),
        "Z cycle, {what}"
    );
    assert_eq!(
        fast.m.zbuf().depths(),
        refr.m.zbuf().depths(),
        "Z depths, {what}"
    );
    assert_eq!(
        fast.m.zbuf().colours(),
        refr.m.zbuf().colours(),
        "Z colours, {what}"
    );
    assert_eq!(fast.m.cm().words(), refr.m.cm().words(), "CM, {what}");
    for (set, bank) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        assert_eq!(
            fast.m.fb().bank(set, bank),
            refr.m.fb().bank(set, bank),
            "FB set {set} bank {bank}, {what}"
        );
    }
    assert_eq!(fast.mem.words(), refr.mem.words(), "memory, {what}");
}

fn random_stream(seed: u64, cycles: usize, allow_invalid: bool) {
    let mut g = Lcg(seed);
    let mut fast = Rig::new();
    let mut refr = Rig::new();
    refr.m.set_reference_path(true);
    assert!(refr.m.reference_path() && !fast.m.reference_path());
    let mut pokes: Vec<(usize, usize, usize, u32)> = vec![];
    for block in 0..2 {
        for ctx in 0..CTXS as usize {
            for (set, w) in random_slot(&mut g, allow_invalid).into_iter().enumerate() {
                pokes.push((block, set, ctx, w));
            }
        }
    }
    // By seed: mostly awake, half asleep, or mostly asleep (whole lines asleep).
    let cells: Vec<CellState> = (0..64)
        .map(|_| {
            let sleep_one_in = match seed % 3 {
                0 => 6,
                1 => 2,
                _ if g.chance(5) => u32::MAX,
                _ => 1,
            };
            random_cell(&mut g, sleep_one_in)
        })
        .collect();
    let fb: Vec<u16> = (0..4 * 1024).map(|_| g.next() as u16).collect();
    // External memory holds context words, valid or not as the CM (ldctx loads them).
    let mem: Vec<u32> = (0..MEM_WORDS)
        .map(|_| {
            if allow_invalid && g.chance(40) {
                invalid_word(&mut g)
            } else {
                random_word(&mut g)
            }
        })
        .collect();
    for rig in [&mut fast, &mut refr] {
        assert_eq!(rig.mem.len(), MEM_WORDS as usize);
        rig.mem.words_mut().copy_from_slice(&mem);
        for &(b, s, c, w) in &pokes {
            rig.m.poke_cm(b, s, c, w);
        }
        for (i, s) in cells.iter().enumerate() {
            rig.m.poke_cell(i, s);
        }
        for (i, &v) in fb.iter().enumerate() {
            rig.m.poke_fb(i / 2048, (i / 1024) % 2, i % 1024, v);
        }
    }
    assert_same(&fast, &refr, "after set-up");
    let mut t = 0;
    while t < cycles {
        // Now and then the CM changes under the broadcasts (as ldctx would).
        if g.chance(16) {
            let (b, s, c) = (g.below(2) as usize, g.below(8) as usize, g.below(CTXS));
            let w = random_word(&mut g);
            fast.m.poke_cm(b, s, c as usize, w);
            refr.m.poke_cm(b, s, c as usize, w);
        }
        let (c, idle) = random_command(&mut g);
        for beat in std::iter::once(c).chain(std::iter::repeat_n(Command::default(), idle)) {
            let a = fast.m.cycle(&beat, &mut fast.mem);
            let b = refr.m.cycle(&beat, &mut refr.mem);
            let what = format!("seed {seed} cycle {t} command {beat:x?}");
            assert_eq!(a, b, "cycle result, {what}");
            assert_same(&fast, &refr, &what);
            if a.is_err() {
                return;
            }
            t += 1;
        }
    }
}

#[test]
fn fast_and_reference_paths_agree_on_random_streams() {
    for seed in 0..60 {
        random_stream(seed, 400, false);
    }
}

#[test]
fn fast_and_reference_paths_agree_up_to_an_invalid_context() {
    for seed in 1000..1060 {
        random_stream(seed, 400, true);
    }
}

/// The same through the whole machine: TinyRISC programs of random broadcasts.
#[test]
fn fast_and_reference_machines_agree() {
    for seed in 0..8u64 {
        let mut g = Lcg(seed ^ 0xabcdef);
        let mut entries = vec![];
        for ctx in 0..CTXS as u8 {
            let slot = random_slot(&mut g, false);
            for (set, w) in slot.into_iter().enumerate() {
                entries.push((ctx, set as u8, Context::decode(w).unwrap()));
            }
        }
        let mut b = ImageBuilder::new();
        b.li(1, 0x800);
        b.op(ldctx(1, 0, RowCol::Row, 0, 8 * CTXS as u16));
        b.op(Instr::Dwait);
        for _ in 0..300 {
            let ctx = g.below(CTXS) as u8;
            match g.below(8) {
                0 => b.op(NOP),
                1 => b.op(cbcast_line(RowCol::Row, g.below(8) as u8, ctx)),
                2 => b.op(Instr::Rcawk { rd: 2 }),
                _ => b.op(cbcast_all(RowCol::Row, ctx)),
            };
        }
        b.op(Instr::Halt);
        b.contexts(0x800, &entries);
        let img = b.build();
        let cfg = small_cfg();
        let mut fast = Machine::with_image(&cfg, &img).unwrap();
        let mut refr = Machine::with_image(&cfg, &img).unwrap();
        refr.module_mut().set_reference_path(true);
        let cells: Vec<CellState> = (0..64)
            .map(|_| random_cell(&mut g, [6, 2][seed as usize % 2]))
            .collect();
        for m in [&mut fast, &mut refr] {
            for (i, s) in cells.iter().enumerate() {
                m.module_mut().poke_cell(i, s);
            }
        }
        loop {
            let a = fast.step().unwrap();
            let b = refr.step().unwrap();
            assert_eq!(a, b);
            assert_eq!(fast.module().cells(), refr.module().cells(), "seed {seed}");
            assert_eq!(fast.counters(), refr.counters(), "seed {seed}");
            assert_eq!(fast.risc().regs(), refr.risc().regs(), "seed {seed}");
            if !a {
                break;
            }
        }
    }
}
