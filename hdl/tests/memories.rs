//! ContextMemory and FrameBuffer against directed vectors.

use hdl::context_memory::{ContextMemory, CONTEXTS};
use hdl::frame_buffer::FrameBuffer;
use rust_hdl::prelude::*;

fn tick<B: Block>(b: &mut B, clock: impl Fn(&mut B, bool)) {
    clock(b, false);
    assert!(simulate(b, 100));
    clock(b, true);
    assert!(simulate(b, 100));
}

fn settle<B: Block>(b: &mut B, clock: impl Fn(&mut B, bool)) {
    clock(b, false);
    assert!(simulate(b, 100));
}

// ------------------------------------------------------------------ context memory -------

fn cm_clock(m: &mut ContextMemory, c: bool) {
    m.clock.next = c.into();
}

fn cm_write(m: &mut ContextMemory, block: bool, set: u64, ctx: u64, data: u64) {
    m.write_enable.next = true;
    m.write_block.next = block;
    m.write_set.next = set.into();
    m.write_ctx.next = ctx.into();
    m.write_data.next = data.into();
}

fn word(block: bool, set: u64, ctx: u64) -> u64 {
    0x8000_0000 | (block as u64) << 20 | set << 8 | ctx
}

#[test]
fn context_memory_blocks_sets_and_read_during_write() {
    let mut m = Box::new(ContextMemory::default());
    m.connect_all();
    // Fill every entry of both blocks through the write port.
    for block in [false, true] {
        for set in 0..8 {
            for ctx in 0..CONTEXTS as u64 {
                cm_write(&mut m, block, set, ctx, word(block, set, ctx));
                tick(&mut *m, cm_clock);
            }
        }
    }
    m.write_enable.next = false;
    // Each read returns one word per set of the chosen block.
    for block in [false, true] {
        for ctx in [0u64, 1, 39, 63] {
            m.read_block.next = block;
            m.read_ctx.next = ctx.into();
            settle(&mut *m, cm_clock);
            for l in 0..8 {
                assert_eq!(m.words[l].val().to_u64(), word(block, l as u64, ctx));
            }
        }
    }
    // Reading the entry being written returns the old word during the cycle.
    m.read_block.next = true;
    m.read_ctx.next = 5.into();
    cm_write(&mut m, true, 2, 5, 0x1234);
    settle(&mut *m, cm_clock);
    assert_eq!(m.words[2].val().to_u64(), word(true, 2, 5));
    tick(&mut *m, cm_clock);
    m.write_enable.next = false;
    settle(&mut *m, cm_clock);
    assert_eq!(m.words[2].val().to_u64(), 0x1234);
    assert_eq!(m.peek(1, 2, 5), 0x1234);
    assert_eq!(m.peek(0, 2, 5) as u64, word(false, 2, 5));
}

// ------------------------------------------------------------------ frame buffer ---------

fn fb_clock(f: &mut FrameBuffer, c: bool) {
    f.clock.next = c.into();
}

fn value(set: usize, bank: usize, e: usize) -> u16 {
    ((set << 15) | (bank << 14) | e) as u16
}

fn fb(depth: usize) -> Box<FrameBuffer> {
    let mut f = Box::new(FrameBuffer::new(depth));
    f.connect_all();
    for set in 0..2 {
        for bank in 0..2 {
            for e in 0..depth {
                f.poke(set, bank, e, value(set, bank, e));
            }
        }
    }
    settle(&mut *f, fb_clock);
    f
}

fn quiet(f: &mut FrameBuffer) {
    f.bc_read.next = false;
    f.wr_en.next = false;
    f.dma_read.next = false;
    f.dma_write.next = false;
}

#[test]
fn broadcast_reads_8_entries_at_any_alignment() {
    let depth = 64;
    let mut f = fb(depth);
    for set in 0..2 {
        // Every alignment, including wrap-around and addresses >= depth (taken mod depth).
        for a in (0..depth + 9).chain([2047]) {
            quiet(&mut f);
            f.bc_read.next = true;
            f.bc_set.next = set == 1;
            f.bc_addr.next = (a as u64).into();
            tick(&mut *f, fb_clock);
            quiet(&mut f);
            settle(&mut *f, fb_clock);
            for k in 0..8 {
                let e = (a + k) % depth;
                assert_eq!(
                    f.bus_a[k].val().to_u16(),
                    value(set, 0, e),
                    "set {set} addr {a} k {k}"
                );
                assert_eq!(f.bus_b[k].val().to_u16(), value(set, 1, e));
            }
        }
    }
    // Without a read the buses are 0.
    tick(&mut *f, fb_clock);
    settle(&mut *f, fb_clock);
    assert!((0..8).all(|k| f.bus_a[k].val().to_u16() == 0));
}

#[test]
fn wfb_writes_8_entries_of_one_bank() {
    let depth = 64;
    for a in [0usize, 3, 7, 8, 60, 63, 64 + 5] {
        let mut f = fb(depth);
        quiet(&mut f);
        f.wr_en.next = true;
        f.wr_set.next = true;
        f.wr_bank.next = false;
        f.wr_addr.next = (a as u64).into();
        for p in 0..8 {
            f.wr_data[p].next = (0x7000 + p as u64).into();
        }
        tick(&mut *f, fb_clock);
        for e in 0..depth {
            let p = (e + depth - a % depth) % depth;
            let want = if p < 8 {
                0x7000 + p as u16
            } else {
                value(1, 0, e)
            };
            assert_eq!(f.peek(1, 0, e), want, "addr {a} entry {e}");
            assert_eq!(f.peek(1, 1, e), value(1, 1, e));
            assert_eq!(f.peek(0, 0, e), value(0, 0, e));
        }
    }
}

#[test]
fn dma_port_one_entry() {
    let depth = 128;
    let mut f = fb(depth);
    quiet(&mut f);
    // Read: data the next cycle.
    for (set, bank, e) in [(0, 0, 0), (1, 1, 127), (0, 1, 77), (1, 0, 8)] {
        f.dma_read.next = true;
        f.dma_set.next = set == 1;
        f.dma_bank.next = bank == 1;
        f.dma_addr.next = (e as u64).into();
        tick(&mut *f, fb_clock);
        f.dma_read.next = false;
        settle(&mut *f, fb_clock);
        assert_eq!(f.dma_rdata.val().to_u16(), value(set, bank, e));
    }
    // Write one entry while a broadcast reads the other set in the same cycle.
    f.dma_write.next = true;
    f.dma_set.next = true;
    f.dma_bank.next = false;
    f.dma_addr.next = 9.into();
    f.dma_wdata.next = 0xbeef.into();
    f.bc_read.next = true;
    f.bc_set.next = false;
    f.bc_addr.next = 5.into();
    tick(&mut *f, fb_clock);
    quiet(&mut f);
    settle(&mut *f, fb_clock);
    assert_eq!(f.peek(1, 0, 9), 0xbeef);
    assert_eq!(f.peek(1, 0, 8), value(1, 0, 8));
    assert_eq!(f.peek(1, 1, 9), value(1, 1, 9));
    assert_eq!(f.bus_a[4].val().to_u16(), value(0, 0, 9));
}
