//! `morpho explore`: the machine as a design space. Each machine variant (docs/architecture.md
//! §7) renders each scene on the model, measured as `morpho stats` measures (its
//! [`measure`], so the frame bound is the same: clear + fragments/2, or the DMA's minimum),
//! next to the variant's hardware cost (flip-flops and RAM bits, given by the caller from
//! the RTL configuration); a table, JSON rows and an SVG of cycles against cost with each
//! scene's Pareto front.

use super::plot::{pareto_min, scatter, Panel, Point};
use super::stats::{measure, StatsOptions, StatsRow};
use crate::render::FrontOptions;
use crate::{KernelError, Strategy};
use model::arch::Arch;
use serde::Serialize;

/// A variant's hardware cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Cost {
    pub flip_flops: u64,
    pub ram_bits: u64,
}

impl Cost {
    /// The plot's cost axis: bits of storage, flip-flops and RAM together.
    pub fn storage_bits(&self) -> u64 {
        self.flip_flops + self.ram_bits
    }
}

/// Options of [`run_explore`].
#[derive(Clone, Debug)]
pub struct ExploreOptions {
    pub scenes: Vec<String>,
    pub archs: Vec<Arch>,
    pub size: (u32, u32),
    pub clock_mhz: f64,
    pub strategy: Strategy,
    pub front: FrontOptions,
}

/// One variant × scene.
#[derive(Clone, Debug, Serialize)]
pub struct ExploreRow {
    pub arch: String,
    pub scene: String,
    pub triangles: u64,
    pub strategy: u32,
    pub cycles: u64,
    /// The zclr's cycles in this frame (W·H/2 on the base machine).
    pub clear_cycles: u64,
    pub fps: f64,
    pub triangles_per_s: f64,
    pub fragments: u64,
    /// Fragments per cycle without the clear (as `morpho stats`).
    pub fragments_per_cycle: f64,
    pub bound_cycles: u64,
    pub cycles_over_bound: f64,
    pub contexts_row: usize,
    pub contexts_col: usize,
    pub program_words: u32,
    pub cost: Cost,
    /// On its scene's Pareto front of (fewer cycles, lower storage bits).
    pub pareto: bool,
    pub seconds: f64,
}

/// The whole exploration.
#[derive(Clone, Debug, Serialize)]
pub struct ExploreReport {
    pub width: u32,
    pub height: u32,
    pub clock_mhz: f64,
    pub rows: Vec<ExploreRow>,
}

fn row(arch: &Arch, s: StatsRow, cost: Cost) -> ExploreRow {
    ExploreRow {
        arch: arch.to_string(),
        scene: s.scene,
        triangles: s.triangles,
        strategy: s.strategy.number(),
        cycles: s.cycles,
        clear_cycles: s.clear_cycles,
        fps: s.fps,
        triangles_per_s: s.triangles_per_s,
        fragments: s.fragments,
        fragments_per_cycle: s.fragments_per_cycle,
        bound_cycles: s.bound_cycles,
        cycles_over_bound: s.cycles_over_bound,
        contexts_row: s.contexts.0,
        contexts_col: s.contexts.1,
        program_words: s.program_words,
        cost,
        pareto: false,
        seconds: s.seconds,
    }
}

/// Every variant × scene; `cost(arch)` gives a variant's hardware cost; `progress` sees
/// each row as it is measured.
pub fn run_explore(
    o: &ExploreOptions,
    cost: &dyn Fn(&Arch) -> Result<Cost, String>,
    mut progress: impl FnMut(&ExploreRow),
) -> Result<ExploreReport, KernelError> {
    let mut rows = Vec::new();
    for arch in &o.archs {
        let c = cost(arch).map_err(|e| KernelError::Unsupported(format!("{arch}: {e}")))?;
        let so = StatsOptions {
            size: o.size,
            clock_mhz: o.clock_mhz,
            front: o.front.clone(),
            arch: *arch,
            ..StatsOptions::default()
        };
        for spec in &o.scenes {
            let r = row(arch, measure(&so, spec, o.strategy)?, c);
            progress(&r);
            rows.push(r);
        }
    }
    mark_pareto(&mut rows);
    Ok(ExploreReport {
        width: o.size.0,
        height: o.size.1,
        clock_mhz: o.clock_mhz,
        rows,
    })
}

/// Mark each scene's Pareto front of (cycles, storage bits).
pub fn mark_pareto(rows: &mut [ExploreRow]) {
    let scenes = scenes(rows);
    for scene in scenes {
        let idx: Vec<usize> = (0..rows.len())
            .filter(|&i| rows[i].scene == scene)
            .collect();
        let xy: Vec<(f64, f64)> = idx
            .iter()
            .map(|&i| (rows[i].cost.storage_bits() as f64, rows[i].cycles as f64))
            .collect();
        for (i, f) in idx.iter().zip(pareto_min(&xy)) {
            rows[*i].pareto = f;
        }
    }
}

fn scenes(rows: &[ExploreRow]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in rows {
        if !v.contains(&r.scene) {
            v.push(r.scene.clone());
        }
    }
    v
}

impl ExploreReport {
    /// The table `morpho explore` prints.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = format!(
            "Machine variants at {}x{}, {} MHz (model cycles; /bound: cycles over clear + \
             fragments/2 or the DMA minimum, as morpho stats)\n\n",
            self.width, self.height, self.clock_mhz
        );
        let _ = writeln!(
            s,
            "{:<12} {:<22} {:>8} {:>11} {:>9} {:>9} {:>13} {:>8} {:>7} {:>7} {:>6} {:>8} {:>12} pareto",
            "arch", "scene", "tris", "cycles", "clear", "fps", "tris/s", "frag/cyc", "/bound",
            "ctx", "words", "FFs", "RAM bits"
        );
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{:<12} {:<22} {:>8} {:>11} {:>9} {:>9.1} {:>13.0} {:>8.3} {:>7.2} {:>7} {:>6} {:>8} {:>12} {}",
                r.arch,
                r.scene,
                r.triangles,
                r.cycles,
                r.clear_cycles,
                r.fps,
                r.triangles_per_s,
                r.fragments_per_cycle,
                r.cycles_over_bound,
                format!("{}+{}", r.contexts_row, r.contexts_col),
                r.program_words,
                r.cost.flip_flops,
                r.cost.ram_bits,
                if r.pareto { "*" } else { "" }
            );
        }
        s
    }

    /// Cycles against storage bits, one panel per scene, the Pareto front marked.
    pub fn svg(&self) -> String {
        let panels: Vec<Panel> = scenes(&self.rows)
            .into_iter()
            .map(|scene| Panel {
                title: format!("{scene} at {}×{}", self.width, self.height),
                points: self
                    .rows
                    .iter()
                    .filter(|r| r.scene == scene)
                    .map(|r| Point {
                        x: r.cost.storage_bits() as f64,
                        y: r.cycles as f64,
                        label: r.arch.clone(),
                    })
                    .collect(),
            })
            .collect();
        scatter(
            "machine variants: frame cycles against hardware cost (flip-flops + RAM bits)",
            "storage bits (flip-flops + RAM, from the RTL configuration)",
            "frame cycles (fewer = faster)",
            &panels,
        )
    }
}
