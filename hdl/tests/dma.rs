//! Dma: the exact per-cycle timing of docs/architecture.md §4.6, through the whole module
//! (command bus in, memory port and status out).

mod common;
use common::*;
use model::isa::*;
use model::sim::state::{DmaKind, DmaState};

fn busy(kind: DmaKind, fb_set: u8, remaining: u32) -> DmaState {
    DmaState {
        busy: true,
        kind,
        fb_set,
        remaining,
    }
}

#[test]
fn ldctx_one_word_per_cycle_with_set_and_context_wrap() {
    let mut r = rtl(small());
    let mut mem = Mem::new(1024);
    for k in 0..5 {
        mem.words[100 + k] = 0xc000_0000 + k as u32;
    }
    let c = cmd(
        Instr::Ldctx {
            rs: 3,
            set: 6,
            block: RowCol::Col,
            ctx: 62,
            count: 5,
        },
        100,
        0,
    );
    assert_eq!(r.dma(), DmaState::default());
    let st = step(&mut r, &c, &mut mem);
    assert!(
        !st.dma_busy,
        "status is the state at the start of the issue cycle"
    );
    // (set, ctx) of word k: set (6 + k) % 8, ctx 62 + (6 + k) / 8.
    let dest = [(6, 62), (7, 62), (0, 63), (1, 63), (2, 63)];
    for k in 0..5 {
        assert_eq!(
            r.dma(),
            busy(DmaKind::Ldctx, 0, 5 - k as u32),
            "start of cycle {}",
            1 + k
        );
        let st = step(&mut r, &nop(), &mut mem);
        assert!(st.dma_busy && !st.dma_is_fb);
        assert_eq!((st.mem_addr, st.mem_we), (100 + k as u32, false));
        let (set, ctx) = dest[k];
        assert_eq!(
            r.cm_word(1, set, ctx),
            0xc000_0000 + k as u32,
            "written at the end of cycle {}",
            1 + k
        );
        if k + 1 < 5 {
            let (s2, c2) = dest[k + 1];
            assert_eq!(r.cm_word(1, s2, c2), 0, "word {} not yet written", k + 1);
        }
    }
    assert_eq!(r.dma(), DmaState::default());
    let st = step(&mut r, &nop(), &mut mem);
    assert!(!st.dma_busy);
    assert_eq!((st.mem_addr, st.mem_we, st.mem_wdata), (0, false, 0));
    let reads: Vec<_> = mem.log.iter().map(|(c, a, we, _)| (*c, *a, *we)).collect();
    assert_eq!(
        reads,
        (0..5)
            .map(|k| (1 + k as u64, 100 + k as u32, false))
            .collect::<Vec<_>>()
    );
    assert_eq!(r.cm_word(0, 6, 62), 0, "row block untouched");
}

#[test]
fn ldfb_two_cycles_per_word_low_half_first() {
    let cfg = small();
    let depth = cfg.fb_depth as u32;
    let mut r = rtl(cfg);
    let mut mem = Mem::new(1024);
    mem.words[200] = 0x2222_1111;
    mem.words[201] = 0x4444_3333;
    // rfb = depth - 1 + depth: taken mod depth, and the second entry wraps to 0.
    let rfb = 2 * depth - 1;
    let c = cmd(
        Instr::Ldfb {
            rs: 1,
            set: 1,
            bank: 0,
            rfb: 2,
            words: 2,
        },
        200,
        rfb,
    );
    step(&mut r, &c, &mut mem);
    let entries = [depth - 1, 0, 1, 2];
    let values = [0x1111u16, 0x2222, 0x3333, 0x4444];
    for j in 0..4 {
        assert_eq!(r.dma(), busy(DmaKind::Ldfb, 1, 4 - j as u32));
        let st = step(&mut r, &nop(), &mut mem);
        assert!(st.dma_busy && st.dma_is_fb && st.dma_set == 1);
        assert_eq!((st.mem_addr, st.mem_we), (200 + j as u32 / 2, false));
        assert_eq!(
            r.fb_entry(1, 0, entries[j] as usize),
            values[j],
            "entry {j}"
        );
    }
    assert_eq!(r.dma(), DmaState::default());
    assert_eq!(r.fb_entry(1, 1, 0), 0, "other bank untouched");
    assert_eq!(r.fb_entry(0, 0, 0), 0, "other set untouched");
}

#[test]
fn stfb_writes_a_word_every_second_cycle_then_one_idle_cycle() {
    let mut r = rtl(small());
    let mut mem = Mem::new(1024);
    for e in 0..6 {
        r.design_mut().fb.poke(0, 1, 10 + e, 0x100 + e as u16);
    }
    let c = cmd(
        Instr::Stfb {
            rs: 4,
            set: 0,
            bank: 1,
            rfb: 5,
            words: 3,
        },
        300,
        10,
    );
    step(&mut r, &c, &mut mem);
    // Busy t+1 .. t+7 (2w + 1 cycles); mem[300 + m] written at the end of t+2+2m.
    for k in 0..7u32 {
        assert_eq!(r.dma(), busy(DmaKind::Stfb, 0, 7 - k));
        let st = step(&mut r, &nop(), &mut mem);
        assert!(st.dma_busy && st.dma_is_fb && st.dma_set == 0);
        if k % 2 == 1 && k < 6 {
            let m = k / 2;
            let want = ((0x100 + 2 * m + 1) << 16) | (0x100 + 2 * m);
            assert_eq!(
                (st.mem_addr, st.mem_we, st.mem_wdata),
                (300 + m, true, want),
                "cycle t+{}",
                k + 1
            );
            assert_eq!(mem.words[300 + m as usize], want);
        } else {
            assert_eq!(
                (st.mem_addr, st.mem_we, st.mem_wdata),
                (0, false, 0),
                "no access in t+{}",
                k + 1
            );
        }
    }
    assert_eq!(r.dma(), DmaState::default());
    let writes: Vec<_> = mem.log.iter().map(|(c, a, we, _)| (*c, *a, *we)).collect();
    assert_eq!(writes, vec![(2, 300, true), (4, 301, true), (6, 302, true)]);
}

#[test]
fn zero_count_and_busy_dma_ignore_commands() {
    let mut r = rtl(small());
    let mut mem = Mem::new(1024);
    let ld = |count| {
        cmd(
            Instr::Ldctx {
                rs: 1,
                set: 0,
                block: RowCol::Row,
                ctx: 0,
                count,
            },
            0,
            0,
        )
    };
    step(&mut r, &ld(0), &mut mem);
    assert_eq!(r.dma(), DmaState::default());
    step(&mut r, &ld(3), &mut mem);
    assert_eq!(r.dma().remaining, 3);
    step(&mut r, &ld(100), &mut mem); // sent while busy: ignored
    assert_eq!(r.dma().remaining, 2);
    drain(&mut r, &mut mem, 10);
    assert_eq!(mem.log.len(), 3);
}
