//! The hardware cost of a machine configuration, from the RTL itself: flip-flops and RAM bits
//! per block (`morpho explore`'s cost axis, docs/architecture.md §7). Flip-flops are counted
//! by walking the built system (every rust-hdl `DFF`'s width): they do not depend on the
//! memory sizes, so the walk runs on the configuration at its smallest memories. RAM bits
//! follow from the sizes by [`ram_bits`], the formula of the RAMs the blocks instantiate
//! (the tests check it against the same walk, which also reads every RAM's declaration).
//! An extension's registers and RAMs are in every build (a rust-hdl block has no optional
//! fields) but tied off when it is off (constant, never written: synthesis removes them);
//! they are not counted then ([`tied_off`]).

use crate::system_export::build_system;
use crate::{ConfigError, RtlConfig};
use rust_hdl::prelude::*;
use std::collections::BTreeMap;

/// Flip-flops and RAM bits of one block.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BlockCost {
    pub block: String,
    pub flip_flops: u64,
    pub ram_bits: u64,
}

/// The cost of a configuration: totals and per block (the system's TinyRISC, the module's
/// blocks and its own glue, `module`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct HardwareCost {
    pub flip_flops: u64,
    pub ram_bits: u64,
    pub blocks: Vec<BlockCost>,
}

/// The cost of the all-RTL system (`MorphoSystem`, what `morpho export-verilog` writes) for
/// `cfg`: flip-flops from a walk of the design, RAM bits from [`ram_bits`].
pub fn hardware_cost(cfg: &RtlConfig) -> Result<HardwareCost, ConfigError> {
    cfg.validate()?;
    let small = RtlConfig {
        zbuf_width: 1,
        zbuf_height: 1,
        fb_depth: 8,
        ..*cfg
    };
    let walk = walk(&small)?;
    debug_assert!(walk.values().all(|b| b.block != "system"));
    let rams = ram_bits(cfg);
    let mut names: Vec<String> = walk.keys().cloned().collect();
    names.extend(rams.keys().map(|k| k.to_string()));
    names.sort();
    names.dedup();
    let blocks: Vec<BlockCost> = names
        .into_iter()
        .map(|b| BlockCost {
            flip_flops: walk.get(&b).map_or(0, |c| c.flip_flops),
            ram_bits: rams.get(b.as_str()).copied().unwrap_or(0),
            block: b,
        })
        .collect();
    Ok(HardwareCost {
        flip_flops: blocks.iter().map(|b| b.flip_flops).sum(),
        ram_bits: blocks.iter().map(|b| b.ram_bits).sum(),
        blocks,
    })
}

/// RAM bits per block for `cfg`, as the blocks build them:
/// - context memory: 2 blocks × 8 sets × 64 contexts × 32 bits;
/// - frame buffer: 2 sets × 2 banks × `fb_depth` × 16 bits (32 sub-banks);
/// - Z-buffer: `R = ⌈W·H/2⌉` rows; depth 2 banks × 2 parities × 2 read copies × 16 bits,
///   colour 2 banks × 2 parities × 24 bits, tags (`fastclear` only) banked like the depth,
///   `TAG_BITS` each, order keys (`ztie` only) banked like the depth, 16 bits each.
pub fn ram_bits(cfg: &RtlConfig) -> BTreeMap<&'static str, u64> {
    let rows = (cfg.zbuf_width as u64 * cfg.zbuf_height as u64).div_ceil(2);
    let tag_rows = if cfg.arch.fastclear { rows } else { 0 };
    let tag = crate::zbuffer::TAG_BITS as u64;
    let key_rows = if cfg.arch.ztie { rows } else { 0 };
    BTreeMap::from([
        ("context_memory", 2 * 8 * 64 * 32),
        ("frame_buffer", 2 * 2 * cfg.fb_depth as u64 * 16),
        (
            "zbuffer",
            8 * rows * 16 + 4 * rows * 24 + 8 * tag_rows * tag + 8 * key_rows * 16,
        ),
    ])
}

/// Flip-flop bits and declared RAM bits per block of the system built for `cfg` (but
/// [`tied_off`] parts).
pub fn walk(cfg: &RtlConfig) -> Result<BTreeMap<String, BlockCost>, ConfigError> {
    let sys = build_system(cfg)?;
    let mut w = Walker {
        arch: cfg.arch,
        ..Walker::default()
    };
    sys.accept("top", &mut w);
    Ok(w.blocks)
}

/// A part of the design (scope path from the top) that exists only for an extension the
/// configuration does not have: `fastclear`'s epoch, forwarded tags and tag RAMs; `ztie`'s
/// key registers in the cells, latched and forwarded keys and key RAMs.
pub fn tied_off(arch: &model::arch::Arch, path: &[String]) -> bool {
    let zbuf = path.len() >= 4 && path[1] == "rm" && path[2] == "zbuf";
    let part = path.get(3).map(String::as_str).unwrap_or("");
    let fastclear_part = matches!(part, "epoch" | "fwd0_t" | "fwd1_t")
        || part.starts_with("t0$")
        || part.starts_with("t1$");
    let ztie_zbuf = matches!(part, "req0_key" | "req1_key" | "fwd0_k" | "fwd1_k")
        || part.starts_with("k0$")
        || part.starts_with("k1$");
    // A cell's key register: `…/array/<cell>/key`.
    let array = path.len() >= 3 && path[1] == "rm" && path[2] == "array";
    let cell_key = array && path.iter().skip(3).any(|p| p == "key");
    (zbuf && fastclear_part && !arch.fastclear) || ((zbuf && ztie_zbuf || cell_key) && !arch.ztie)
}

/// The block a scope path belongs to: `tiny_risc`, a module block, or `module` (its glue).
fn block_of(path: &[String]) -> String {
    match path.get(1).map(String::as_str) {
        Some("risc") => "tiny_risc".into(),
        Some("rm") => match path.get(2).map(String::as_str) {
            Some("array") => "rc_array".into(),
            Some("cm") => "context_memory".into(),
            Some("fb") => "frame_buffer".into(),
            Some("dma") => "dma".into(),
            Some("zbuf") => "zbuffer".into(),
            _ => "module".into(),
        },
        _ => "system".into(),
    }
}

#[derive(Default)]
struct Walker {
    arch: model::arch::Arch,
    /// Scope names from the top, and whether each is a `DFF`.
    path: Vec<String>,
    dff: Vec<bool>,
    blocks: BTreeMap<String, BlockCost>,
}

impl Walker {
    fn entry(&mut self) -> &mut BlockCost {
        let b = block_of(&self.path);
        self.blocks.entry(b.clone()).or_insert(BlockCost {
            block: b,
            ..Default::default()
        })
    }
}

/// `reg [MSB:0] mem [0:LAST];` in a RAM's Verilog: its bits.
fn declared_ram_bits(v: &str) -> Option<u64> {
    let decl = &v[v.find("reg [")? + 5..];
    let msb: u64 = decl[..decl.find(':')?].trim().parse().ok()?;
    let rest = &decl[decl.find("mem [0:")? + 7..];
    let last: u64 = rest[..rest.find(']')?].trim().parse().ok()?;
    Some((msb + 1) * (last + 1))
}

impl Probe for Walker {
    fn visit_start_scope(&mut self, name: &str, node: &dyn Block) {
        self.path.push(name.to_string());
        self.dff.push(node.timing().iter().any(|t| t.name == "dff"));
        if tied_off(&self.arch, &self.path) {
            return;
        }
        let code = match node.hdl() {
            Verilog::Custom(v) => Some(v),
            Verilog::Wrapper(w) => Some(w.code),
            _ => None,
        };
        if let Some(bits) = code.as_deref().and_then(declared_ram_bits) {
            self.entry().ram_bits += bits;
        }
    }
    fn visit_atom(&mut self, name: &str, signal: &dyn Atom) {
        if name == "q" && self.dff.last() == Some(&true) && !tied_off(&self.arch, &self.path) {
            self.entry().flip_flops += signal.bits() as u64;
        }
    }
    fn visit_end_scope(&mut self, _name: &str, _node: &dyn Block) {
        self.path.pop();
        self.dff.pop();
    }
}
