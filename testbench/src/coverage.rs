//! What a lockstep campaign exercised, observed on the model side cycle by cycle: the
//! model's counters (broadcasts, DMA words, Z writes, FB-interlock stalls, ...), the
//! Z-buffer cases lockstep must see to mean anything (same-pixel pairs, forwarding hits,
//! ties) and every context op and mux source executed, so a campaign can list what it
//! never reached.

use model::isa::context::Shape;
use model::isa::{Context, OperandB, RcOp, SrcA, SrcB};
use model::sim::state::{ZCycle, ZRequest};
use model::sim::{Module, RunReport};

/// Mux A sources by kind: registers, N, S, E, W, QR0..3, QC0..3, XR, XC, FBA, OUT.
pub const A_SOURCES: [&str; 17] = [
    "reg", "N", "S", "E", "W", "QR0", "QR1", "QR2", "QR3", "QC0", "QC1", "QC2", "QC3", "XR", "XC",
    "FBA", "OUT",
];
/// Mux B sources by kind, and the constant.
pub const B_SOURCES: [&str; 9] = ["reg", "N", "S", "E", "W", "FBA", "FBB", "OUT", "#imm"];
const OPS: usize = RcOp::ALL.len();

/// Counts summed over the passing programs of a campaign.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Coverage {
    pub broadcasts: u64,
    pub fb_broadcasts: u64,
    pub fb_line_writes: u64,
    pub executed: u64,
    pub predicated_off: u64,
    pub slept: u64,
    pub woken: u64,
    pub dma_words: u64,
    pub z_writes: u64,
    pub z_rejects: u64,
    pub z_clears: u64,
    /// Cycles with both Z ports on the same pixel.
    pub z_same_pixel: u64,
    /// Requests committed on a pixel the previous cycle wrote (the RTL forwards them).
    pub z_forward_hits: u64,
    /// Requests on the screen whose depth equals the stored one (a tie keeps the old).
    pub z_ties: u64,
    pub fb_interlock_stalls: u64,
    /// Executions per op (index: position in [`RcOp::ALL`]; KEEPP, word 0, is what every
    /// idle cell holds, so it is not counted), per mux A / B source kind.
    pub ops: [u64; OPS],
    pub a_sources: [u64; 17],
    pub b_sources: [u64; 9],
}

impl Coverage {
    /// Add another campaign's (or program's) counts.
    pub fn add(&mut self, o: &Coverage) {
        for (x, y) in self.scalars_mut().into_iter().zip(o.scalars()) {
            *x += y;
        }
        let sum = |a: &mut [u64], b: &[u64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        sum(&mut self.ops, &o.ops);
        sum(&mut self.a_sources, &o.a_sources);
        sum(&mut self.b_sources, &o.b_sources);
    }

    fn scalars(&self) -> [u64; 15] {
        let mut c = *self;
        c.scalars_mut().map(|x| *x)
    }

    fn scalars_mut(&mut self) -> [&mut u64; 15] {
        [
            &mut self.broadcasts,
            &mut self.fb_broadcasts,
            &mut self.fb_line_writes,
            &mut self.executed,
            &mut self.predicated_off,
            &mut self.slept,
            &mut self.woken,
            &mut self.dma_words,
            &mut self.z_writes,
            &mut self.z_rejects,
            &mut self.z_clears,
            &mut self.z_same_pixel,
            &mut self.z_forward_hits,
            &mut self.z_ties,
            &mut self.fb_interlock_stalls,
        ]
    }

    /// Ops and mux sources never executed (`op:DIVST`, `a:QR3`, `b:FBB`, ...).
    pub fn missing(&self) -> Vec<String> {
        let ops = RcOp::ALL
            .iter()
            .zip(&self.ops)
            .filter(|(o, n)| **n == 0 && **o != RcOp::Keepp)
            .map(|(o, _)| format!("op:{}", o.mnemonic()));
        let a = A_SOURCES
            .iter()
            .zip(&self.a_sources)
            .filter(|(_, n)| **n == 0)
            .map(|(s, _)| format!("a:{s}"));
        let b = B_SOURCES
            .iter()
            .zip(&self.b_sources)
            .filter(|(_, n)| **n == 0)
            .map(|(s, _)| format!("b:{s}"));
        ops.chain(a).chain(b).collect()
    }
}

impl std::fmt::Display for Coverage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "broadcasts {} ({} FB), wfb {}, cell ops {} (+{} predicated off), slept {}, woken {}, \
             DMA words {}, Z writes {} (rejects {}, same-pixel pairs {}, forwarding hits {}, \
             ties {}), zclr {}, FB interlock stalls {}",
            self.broadcasts,
            self.fb_broadcasts,
            self.fb_line_writes,
            self.executed,
            self.predicated_off,
            self.slept,
            self.woken,
            self.dma_words,
            self.z_writes,
            self.z_rejects,
            self.z_same_pixel,
            self.z_forward_hits,
            self.z_ties,
            self.z_clears,
            self.fb_interlock_stalls
        )?;
        let reached = |v: &[u64]| v.iter().filter(|n| **n > 0).count();
        write!(
            f,
            "; ops {}/{}, mux A sources {}/17, mux B sources {}/9",
            reached(&self.ops[1..]),
            OPS - 1,
            reached(&self.a_sources),
            reached(&self.b_sources)
        )?;
        let missing = self.missing();
        if !missing.is_empty() {
            write!(f, " (never executed: {})", missing.join(", "))?;
        }
        Ok(())
    }
}

/// Gathers one program's coverage: [`Observer::before`] and [`Observer::after`] around
/// each lockstep cycle, [`Observer::finish`] with the model's report.
#[derive(Clone, Debug)]
pub struct Observer {
    cov: Coverage,
    /// Depths at the start of the cycle, when a request may commit in it.
    depths: Option<Vec<u16>>,
    last: ZCycle,
}

impl Default for Observer {
    fn default() -> Self {
        Self::new()
    }
}

impl Observer {
    pub fn new() -> Self {
        Observer {
            cov: Coverage::default(),
            depths: None,
            last: ZCycle::default(),
        }
    }

    /// At the start of a cycle: the contexts the cells execute in it, and the depths the
    /// Z-buffer's requests will be tested against.
    pub fn before(&mut self, m: &Module) {
        let busy = m.status().array_busy;
        self.depths = busy.then(|| m.zbuf().depths().to_vec());
        if !busy {
            return;
        }
        for i in 0..64 {
            let c = m.cell(i);
            if c.ctx == 0 {
                continue;
            }
            if let Ok(ctx) = Context::decode(c.ctx) {
                self.executes(&ctx, c.awake, c.z, c.n);
            }
        }
    }

    fn executes(&mut self, c: &Context, awake: bool, z: bool, n: bool) {
        let shape = c.op.shape();
        let runs = match shape {
            Shape::Target => !awake,
            s if s.predicable() => awake && c.cond.holds(z, n),
            _ => awake && (c.op != RcOp::Pbran || c.cond.holds(z, n)),
        };
        if !runs {
            return;
        }
        if let Some(k) = RcOp::ALL.iter().position(|o| *o == c.op) {
            self.cov.ops[k] += 1;
        }
        if shape.uses_a() {
            self.cov.a_sources[a_kind(c.a)] += 1;
        }
        if shape.uses_b() {
            self.cov.b_sources[b_kind(c.b)] += 1;
        }
    }

    /// After the cycle: what the Z-buffer committed in it.
    pub fn after(&mut self, m: &Module) {
        let zc = m.last_zcycle();
        let z = m.zbuf();
        let (w, h) = (z.width(), z.height());
        let addr = |r: &ZRequest| {
            let (x, y) = (r.x as i16, r.y as i16);
            (x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h)
                .then(|| (y as u32 * w + x as u32) as usize)
        };
        let addrs = zc.req.map(|r| r.as_ref().and_then(addr));
        if let [Some(a), Some(b)] = zc.req {
            self.cov.z_same_pixel += ((a.x, a.y) == (b.x, b.y)) as u64;
        }
        for (p, a) in addrs.iter().enumerate() {
            let (Some(a), Some(r)) = (*a, zc.req[p]) else {
                continue;
            };
            let fwd = self
                .last
                .writes
                .iter()
                .flatten()
                .any(|w| w.addr as usize == a);
            self.cov.z_forward_hits += fwd as u64;
            // Port 1 is tested against port 0's result on the same pixel.
            let stored = match (p, zc.writes[0]) {
                (1, Some(w0)) if w0.addr as usize == a => Some(w0.depth),
                _ => self.depths.as_ref().and_then(|d| d.get(a).copied()),
            };
            self.cov.z_ties += (stored == Some(r.z)) as u64;
        }
        self.last = zc;
    }

    /// The program's coverage, with the model's counters from its report.
    pub fn finish(mut self, r: &RunReport) -> Coverage {
        let m = &r.counters.module;
        let c = &mut self.cov;
        c.broadcasts += m.broadcasts;
        c.fb_broadcasts += m.fb_broadcasts;
        c.fb_line_writes += m.fb_line_writes;
        c.executed += m.cells.executed;
        c.predicated_off += m.cells.predicated_off;
        c.slept += m.cells.slept;
        c.woken += m.cells.woken;
        c.dma_words += m.dma.ldctx_words + m.dma.ldfb_words + m.dma.stfb_words;
        c.z_writes += m.z.writes[0] + m.z.writes[1];
        c.z_rejects += m.z.rejects[0] + m.z.rejects[1];
        c.z_clears += m.z.clears;
        c.fb_interlock_stalls += r.counters.risc.stalls.fb_interlock;
        self.cov
    }
}

fn a_kind(a: SrcA) -> usize {
    match a.code() {
        c @ 16..=31 => (c - 15) as usize,
        _ => 0,
    }
}

fn b_kind(b: OperandB) -> usize {
    match b {
        OperandB::Imm(_) => 8,
        OperandB::Src(s, _) => match s {
            SrcB::Reg(_) => 0,
            s => (s.code() - 15) as usize,
        },
    }
}
