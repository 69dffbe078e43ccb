//! Helpers shared by the block tests: a word memory, command builders, a stepping loop.
#![allow(dead_code)]

use hdl::harness::RtlModule;
use hdl::RtlConfig;
use model::isa::*;
use model::sim::state::{Command, Status};

/// External memory: words, with a log of the DMA's accesses (cycle, addr, we, wdata).
pub struct Mem {
    pub words: Vec<u32>,
    pub log: Vec<(u64, u32, bool, u32)>,
}

impl Mem {
    pub fn new(size: usize) -> Self {
        Mem {
            words: vec![0; size],
            log: vec![],
        }
    }
}

/// The small configuration used by most tests (fast to build and step).
pub fn small() -> RtlConfig {
    RtlConfig {
        zbuf_width: 16,
        zbuf_height: 8,
        fb_depth: 64,
        ..Default::default()
    }
}

pub fn rtl(cfg: RtlConfig) -> RtlModule {
    RtlModule::new(cfg).expect("valid config")
}

/// A command-bus beat for `i` with register values `rs`, `rt`.
pub fn cmd(i: Instr, rs: u32, rt: u32) -> Command {
    Command {
        valid: true,
        instr: i.encode(),
        rs,
        rt,
    }
}

pub fn nop() -> Command {
    Command::default()
}

/// One cycle against `mem`, logging memory accesses.
pub fn step(r: &mut RtlModule, c: &Command, mem: &mut Mem) -> Status {
    let cycle = r.cycles();
    let words = &mut mem.words;
    let log = &mut mem.log;
    r.cycle(c, &mut |addr, we, wdata| {
        log.push((cycle, addr, we, wdata));
        let a = addr as usize;
        if we {
            words[a] = wdata;
            0
        } else {
            words[a]
        }
    })
    .expect("cycle")
}

/// Runs idle cycles until the DMA is idle (at most `limit`).
pub fn drain(r: &mut RtlModule, mem: &mut Mem, limit: usize) {
    for _ in 0..limit {
        if !r.dma().busy && !r.design().zbuf.clr_active.q.val() {
            return;
        }
        step(r, &nop(), mem);
    }
    panic!("did not drain in {limit} cycles");
}

pub fn all_rows() -> Lines {
    Lines {
        rc: RowCol::Row,
        only: None,
    }
}

pub fn cbcast(lines: Lines, ctx: u8) -> Command {
    cmd(Instr::Cbcast { lines, ctx }, 0, 0)
}

/// Loads `words` as context-major images (word of (ctx k, set s) at 8k + s) into `block`
/// by ldctx from memory address `base`, and waits for the DMA.
pub fn load_contexts(r: &mut RtlModule, mem: &mut Mem, block: RowCol, base: u32, words: &[u32]) {
    mem.words[base as usize..base as usize + words.len()].copy_from_slice(words);
    let c = cmd(
        Instr::Ldctx {
            rs: 1,
            set: 0,
            block,
            ctx: 0,
            count: words.len() as u16,
        },
        base,
        0,
    );
    step(r, &c, mem);
    drain(r, mem, words.len() + 4);
}

/// Context image where every set (line) holds `ctx_words[k]` at context k.
pub fn uniform_image(ctx_words: &[u32]) -> Vec<u32> {
    ctx_words.iter().flat_map(|w| [*w; 8]).collect()
}
