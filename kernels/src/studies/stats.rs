//! `morpho stats`: the source's results table (SOURCE.md §6) next to ours, measured on
//! icospheres whose triangle counts match the source's meshes, and on any meshes given.

use crate::batch::BatchOptions;
use crate::gen::Refill;
use crate::machine::{KernelOptions, RunOptions};
use crate::render::{render, Engine, FrontOptions, RenderOptions, ReportOptions};
use crate::KernelError;
use crate::Strategy;
use serde::Serialize;

/// One row of SOURCE.md §6 (2300 × 2300 pixels, 450 MHz).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SourceRow {
    pub mesh: &'static str,
    pub triangles: u64,
    pub s1_fps: f64,
    pub s1_tris: f64,
    pub s2_fps: f64,
    pub s2_tris: f64,
}

impl SourceRow {
    /// The source's (fps, triangles/s) for `strategy`.
    pub fn figures(&self, strategy: Strategy) -> (f64, f64) {
        match strategy {
            Strategy::S1 => (self.s1_fps, self.s1_tris),
            Strategy::S2 => (self.s2_fps, self.s2_tris),
        }
    }
}

const fn row(
    mesh: &'static str,
    triangles: u64,
    s1_fps: f64,
    s1_tris: f64,
    s2_fps: f64,
    s2_tris: f64,
) -> SourceRow {
    SourceRow {
        mesh,
        triangles,
        s1_fps,
        s1_tris,
        s2_fps,
        s2_tris,
    }
}

/// The frame size and clock the source's table assumes.
pub const SOURCE_SIZE: (u32, u32) = (2300, 2300);
pub const SOURCE_CLOCK_MHZ: f64 = 450.0;

/// The source's table.
pub const SOURCE: [SourceRow; 9] = [
    row("ball", 320, 5251.0, 1_680_320.0, 4918.0, 1_573_760.0),
    row("bunny", 69_451, 516.0, 35_836_716.0, 447.0, 31_044_597.0),
    row("teapot", 2_256, 2156.0, 4_863_936.0, 1855.0, 4_184_880.0),
    row("horse", 96_966, 657.0, 63_706_662.0, 596.0, 57_791_736.0),
    row(
        "happy buddha",
        1_087_716,
        133.0,
        144_666_228.0,
        124.0,
        134_876_784.0,
    ),
    row(
        "foot bones",
        124_018,
        1013.0,
        125_630_234.0,
        939.0,
        116_452_902.0,
    ),
    row("femur", 29_331, 1802.0, 52_854_462.0, 1585.0, 46_489_635.0),
    row(
        "thorax and hip",
        1_136_745,
        73.0,
        82_982_385.0,
        67.0,
        76_161_915.0,
    ),
    row("hand", 654_666, 128.0, 83_797_248.0, 111.0, 72_797_776.0),
];

/// The source meshes an icosphere level stands in for (same triangle-count class).
pub fn matched(level: u32) -> Vec<SourceRow> {
    matched_count(20u64 << (2 * level))
}

/// The source rows a scene is compared with: the source mesh it names (its file name
/// holds the mesh's name, e.g. `bunny.ply`, `happy_buddha.tri`, `thorax-hip.ply`), else the
/// meshes of its triangle-count class.
pub fn matched_scene(spec: &str, triangles: u64) -> Vec<SourceRow> {
    let stem = std::path::Path::new(spec)
        .file_stem()
        .map(|s| s.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let words: Vec<&str> = stem
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .collect();
    let named: Vec<SourceRow> = SOURCE
        .iter()
        .copied()
        .filter(|r| {
            // Every word of the mesh's name but "and" ("thorax and hip": thorax, hip;
            // "happy buddha": buddha alone is enough).
            let key: Vec<&str> = r.mesh.split(' ').filter(|w| *w != "and").collect();
            let last = key.last().copied().unwrap_or_default();
            words.contains(&last) || key.iter().all(|k| words.contains(k))
        })
        .collect();
    if !spec.starts_with("builtin:") && !named.is_empty() {
        named
    } else {
        matched_count(triangles)
    }
}

/// The source meshes of the triangle-count class of `tris`.
pub fn matched_count(tris: u64) -> Vec<SourceRow> {
    let class = |t: u64| match t {
        0..=1_000 => 0,
        1_001..=10_000 => 1,
        10_001..=200_000 => 2,
        200_001..=800_000 => 3,
        _ => 4,
    };
    SOURCE
        .iter()
        .copied()
        .filter(|r| class(r.triangles) == class(tris) && (r.triangles as f64 / tris as f64) > 0.25)
        .filter(|r| (r.triangles as f64 / tris as f64) < 4.0)
        .collect()
}

/// DMA cycles per triangle at the least: 3 vertices × (x, y, z, R, G, B), 16 bits each,
/// one FB entry per DMA cycle (architecture.md §4.6), with no vertex shared.
pub const DMA_CYCLES_PER_TRIANGLE: u64 = 18;

/// The most frames per second *any* kernel on this machine can render of a frame of
/// `triangles` at `size`: the Z-buffer clear takes W·H/2 cycles of the two ports, and the
/// triangles' data takes [`DMA_CYCLES_PER_TRIANGLE`] each; neither depends on the mesh's
/// coverage, so the bound holds for the source's meshes as well as for ours. (Counting
/// the clear and the DMA as if they overlapped, which they cannot fully, keeps it an
/// upper bound.)
pub fn fps_bound(triangles: u64, size: (u32, u32), clock_mhz: f64) -> f64 {
    let clear = (size.0 as u64 * size.1 as u64).div_ceil(2);
    let cycles = clear.max(triangles * DMA_CYCLES_PER_TRIANGLE).max(1);
    clock_mhz * 1e6 / cycles as f64
}

/// Options of [`run_stats`].
#[derive(Clone, Debug)]
pub struct StatsOptions {
    pub size: (u32, u32),
    pub clock_mhz: f64,
    /// Icosphere levels (2 = the ball's 320 triangles; 6 = 81 920, the bunny/horse class;
    /// 8 = 1 310 720, the buddha/thorax class).
    pub levels: Vec<u32>,
    /// Scenes measured too (PLY, .tri, builtin:…), after the icospheres: each is compared
    /// with the source mesh its file name names, else with its triangle-count class.
    pub meshes: Vec<String>,
    pub strategies: Vec<Strategy>,
    pub sort: bool,
    pub refill: Refill,
    pub max_cycles: u64,
    /// Let the cells set up the attribute planes too (docs/kernels.md §3.3).
    pub cell_planes: bool,
    /// Camera and light (`size` is the one above).
    pub front: FrontOptions,
    /// Measure only the cases (scene × strategy, in order, numbered from 0) `i` with
    /// `i % count == index` (`morpho stats --shard`).
    pub shard: Option<(usize, usize)>,
    /// The machine variant (docs/architecture.md §7).
    pub arch: model::arch::Arch,
}

impl Default for StatsOptions {
    fn default() -> Self {
        StatsOptions {
            size: (2300, 2300),
            clock_mhz: 450.0,
            levels: vec![2, 6],
            meshes: Vec::new(),
            strategies: vec![Strategy::S1, Strategy::S2],
            sort: true,
            refill: Refill::Sync,
            max_cycles: 20_000_000_000,
            cell_planes: false,
            front: FrontOptions::default(),
            shard: None,
            arch: model::arch::Arch::BASE,
        }
    }
}

/// One measurement.
#[derive(Clone, Debug, Serialize)]
pub struct StatsRow {
    pub scene: String,
    pub triangles: u64,
    pub strategy: Strategy,
    pub cycles: u64,
    pub clear_cycles: u64,
    pub fps: f64,
    pub triangles_per_s: f64,
    pub fps_no_clear: f64,
    pub triangles_per_s_no_clear: f64,
    pub fragments: u64,
    pub fragments_per_cycle: f64,
    pub cycles_per_triangle: f64,
    pub z_port_utilisation: f64,
    /// Source meshes of the same triangle-count class.
    pub source: Vec<SourceRow>,
    /// Our triangles/s over the source's, per matched mesh (same strategy).
    pub speedup: Vec<f64>,
    /// Per matched mesh: its [`fps_bound`] (the most any kernel could reach), and the
    /// source's fps over it (> 1: the source's figure is not physically reachable).
    pub source_fps_bound: Vec<f64>,
    pub source_over_bound: Vec<f64>,
    /// This frame's own bound: clear plus two fragments per cycle, or the DMA's
    /// minimum, whichever is longer; and our cycles over it.
    pub bound_cycles: u64,
    pub cycles_over_bound: f64,
    /// Contexts of the kernel that ran (row block, column block) and its program words.
    pub contexts: (usize, usize),
    pub program_words: u32,
    /// Host seconds for this measurement.
    pub seconds: f64,
}

/// Measure every level and mesh × strategy.
pub fn run_stats(
    o: &StatsOptions,
    mut progress: impl FnMut(&StatsRow),
) -> Result<Vec<StatsRow>, KernelError> {
    let mut rows = Vec::new();
    let scenes = o
        .levels
        .iter()
        .map(|l| format!("builtin:icosphere:{l}"))
        .chain(o.meshes.iter().cloned());
    let mut case = 0;
    for spec in scenes {
        for &strategy in &o.strategies {
            case += 1;
            if o.shard
                .is_some_and(|(index, count)| (case - 1) % count != index)
            {
                continue;
            }
            let row = measure(o, &spec, strategy)?;
            progress(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}

/// One scene with one strategy on the model (`o`'s size, clock, machine variant and
/// options; its levels, meshes and strategies are not looked at).
pub fn measure(o: &StatsOptions, spec: &str, strategy: Strategy) -> Result<StatsRow, KernelError> {
    let d = RenderOptions::default();
    let opts = RenderOptions {
        engine: Engine::Model,
        front: FrontOptions {
            size: Some(o.size),
            ..o.front.clone()
        },
        setup: crate::setup::SetupOptions {
            cell_planes: o.cell_planes,
            ..Default::default()
        },
        batch: BatchOptions {
            strategy,
            sort: o.sort,
            ..d.batch
        },
        kernel: KernelOptions {
            refill: o.refill,
            ..d.kernel
        },
        run: RunOptions {
            max_cycles: o.max_cycles,
            arch: o.arch,
            ..d.run
        },
        report: ReportOptions {
            compare: false,
            clocks_mhz: vec![o.clock_mhz],
            ..d.report
        },
    };
    let t = std::time::Instant::now();
    let out = render(spec, &opts)?;
    let k = out.report.kernel.expect("kernel stats");
    let sp = &k.speed[0];
    let source = matched_scene(spec, out.report.triangles);
    let speedup = source
        .iter()
        // Same scale: per triangle-count class, so compare per-triangle rates.
        .map(|s| sp.triangles_per_s / s.figures(strategy).1)
        .collect();
    // At the source's own frame size and clock, whatever ours are.
    let bounds: Vec<f64> = source
        .iter()
        .map(|s| fps_bound(s.triangles, SOURCE_SIZE, SOURCE_CLOCK_MHZ))
        .collect();
    let over = source
        .iter()
        .zip(&bounds)
        .map(|(s, b)| s.figures(strategy).0 / b)
        .collect();
    let bound_cycles = (k.clear_cycles + k.fragments.div_ceil(2))
        .max(out.report.triangles_rasterized * DMA_CYCLES_PER_TRIANGLE);
    Ok(StatsRow {
        scene: spec.to_string(),
        triangles: out.report.triangles,
        strategy,
        cycles: k.cycles,
        clear_cycles: k.clear_cycles,
        fps: sp.fps,
        triangles_per_s: sp.triangles_per_s,
        fps_no_clear: sp.fps_no_clear,
        triangles_per_s_no_clear: sp.triangles_per_s_no_clear,
        fragments: k.fragments,
        fragments_per_cycle: k.fragments_per_cycle_no_clear,
        cycles_per_triangle: k.cycles_per_triangle,
        z_port_utilisation: k.z_port_utilisation,
        source,
        speedup,
        source_fps_bound: bounds,
        source_over_bound: over,
        bound_cycles,
        cycles_over_bound: k.cycles as f64 / bound_cycles.max(1) as f64,
        contexts: (k.contexts_row, k.contexts_col),
        program_words: k.program_words,
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// The side-by-side table.
pub fn table(rows: &[StatsRow], o: &StatsOptions) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let machine = match o.arch.is_base() {
        true => String::new(),
        false => format!(", machine {} (docs/architecture.md §7)", o.arch),
    };
    let _ = writeln!(
        s,
        "Source (SOURCE.md §6, 2300x2300, 450 MHz) next to ours ({}x{}, {} MHz, model cycles{machine};\n\
         fps include the Z-buffer clear of W*H/2 cycles, 'nc' columns exclude it).\n",
        o.size.0, o.size.1, o.clock_mhz
    );
    let _ = writeln!(
        s,
        "{:<22} {:>9} {:>3} | {:>9} {:>13} {:>9} {:>7} | {:>9} {:>13} {:>9} {:>13} {:>8} {:>9} {:>6} {:>7}",
        "scene / source mesh",
        "tris",
        "S",
        "src fps",
        "src tris/s",
        "max fps",
        "src/max",
        "fps",
        "tris/s",
        "fps nc",
        "tris/s nc",
        "frag/cyc",
        "cyc/tri",
        "x src",
        "/bound"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<22} {:>9} {:>3} | {:>9} {:>13} {:>9} {:>7} | {:>9.1} {:>13.0} {:>9.1} {:>13.0} {:>8.3} {:>9.1} {:>6} {:>7.2}",
            r.scene,
            r.triangles,
            r.strategy.number(),
            "",
            "",
            "",
            "",
            r.fps,
            r.triangles_per_s,
            r.fps_no_clear,
            r.triangles_per_s_no_clear,
            r.fragments_per_cycle,
            r.cycles_per_triangle,
            "",
            r.cycles_over_bound
        );
        for (((src, x), b), ob) in r
            .source
            .iter()
            .zip(&r.speedup)
            .zip(&r.source_fps_bound)
            .zip(&r.source_over_bound)
        {
            let (fps, tris) = src.figures(r.strategy);
            let _ = writeln!(
                s,
                "{:<22} {:>9} {:>3} | {:>9.0} {:>13.0} {:>9.1} {:>7.1} | {:>9} {:>13} {:>9} {:>13} {:>8} {:>9} {:>6.3} {:>7}",
                format!("  ~ {}", src.mesh),
                src.triangles,
                r.strategy.number(),
                fps,
                tris,
                b,
                ob,
                "",
                "",
                "",
                "",
                "",
                "",
                x,
                ""
            );
        }
    }
    let _ = writeln!(
        s,
        "\n'max fps' is the most any kernel on this machine could reach for the source's mesh\n\
         (at the source's 2300x2300 and 450 MHz):\n\
         the Z-buffer clear needs W*H/2 cycles of the two ports and the DMA at least {} cycles\n\
         per triangle (3 unshared vertices of 6 16-bit values, one FB entry per cycle), whatever\n\
         the mesh covers. 'src/max' > 1: the source's figure exceeds it, so 1.5x the source is\n\
         out of reach for any kernel. '/bound': our cycles over this frame's own bound (clear +\n\
         fragments/2, or the DMA minimum). Fragments/cycle and cycles/triangle are the honest\n\
         measures of the kernel.",
        DMA_CYCLES_PER_TRIANGLE
    );
    s
}

/// Fill-bound frames: a few triangles that cover most of the screen, so that the frame's
/// cost is its pixels (each triangle ≥ 100 k fragments at 2300²). The fill-rate target
/// (≥ 1.6 fragments/cycle without the clear; the two Z ports allow 2) is measured on these.
pub const FILL_FRAMES: [&str; 4] = [
    "builtin:triangle",
    "builtin:overlap",
    "builtin:cube",
    "builtin:fan",
];

/// Frames reported next to the fill-bound ones for scale (not fill-bound: the ball's
/// triangles are ~21 k fragments at 2300², and its row steps weigh more).
pub const FILL_CONTEXT_FRAMES: [&str; 1] = ["builtin:icosphere:2"];

/// The fill-rate target, fragments per cycle without the clear.
pub const FILL_TARGET: f64 = 1.6;

/// One fill-rate measurement.
#[derive(Clone, Debug, Serialize)]
pub struct FillRow {
    pub scene: String,
    /// Whether the frame counts towards the target ([`FILL_FRAMES`]).
    pub fill_bound: bool,
    pub strategy: Strategy,
    pub triangles: u64,
    pub pieces: u64,
    pub batches: u64,
    pub cycles: u64,
    pub clear_cycles: u64,
    pub fragments: u64,
    pub fragments_per_cycle_no_clear: f64,
    /// The same frame with `--tile off` (halves whole, the source's layout).
    pub untiled_fragments_per_cycle_no_clear: f64,
    pub meets_target: bool,
    pub seconds: f64,
}

/// Options of [`run_fill`].
#[derive(Clone, Debug)]
pub struct FillOptions {
    pub size: (u32, u32),
    pub strategies: Vec<Strategy>,
}

impl Default for FillOptions {
    fn default() -> Self {
        FillOptions {
            size: (2300, 2300),
            strategies: vec![Strategy::S1, Strategy::S2],
        }
    }
}

/// Render every fill frame (and the context frames) on the model, tiled (the default)
/// and untiled, both strategies.
pub fn run_fill(
    o: &FillOptions,
    mut progress: impl FnMut(&FillRow),
) -> Result<Vec<FillRow>, KernelError> {
    let mut rows = Vec::new();
    let frames = FILL_FRAMES
        .iter()
        .map(|f| (f, true))
        .chain(FILL_CONTEXT_FRAMES.iter().map(|f| (f, false)));
    for (spec, fill_bound) in frames {
        for &strategy in &o.strategies {
            let go = |setup: crate::SetupOptions| {
                let mut opts = RenderOptions {
                    engine: Engine::Model,
                    setup,
                    ..RenderOptions::default()
                };
                opts.batch.strategy = strategy;
                opts.front.size = Some(o.size);
                opts.report.compare = false;
                render(spec, &opts)
            };
            let t = std::time::Instant::now();
            let tiled = go(crate::SetupOptions::default())?;
            let seconds = t.elapsed().as_secs_f64();
            let untiled = go(crate::SetupOptions::untiled())?;
            let k = tiled.report.kernel.expect("kernel stats");
            let u = untiled.report.kernel.expect("kernel stats");
            let row = FillRow {
                scene: spec.to_string(),
                fill_bound,
                strategy,
                triangles: tiled.report.triangles,
                pieces: k.pieces,
                batches: k.batches,
                cycles: k.cycles,
                clear_cycles: k.clear_cycles,
                fragments: k.fragments,
                fragments_per_cycle_no_clear: k.fragments_per_cycle_no_clear,
                untiled_fragments_per_cycle_no_clear: u.fragments_per_cycle_no_clear,
                meets_target: k.fragments_per_cycle_no_clear >= FILL_TARGET,
                seconds,
            };
            progress(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}

/// The fill-rate table.
pub fn fill_table(rows: &[FillRow], o: &FillOptions) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Fill rate at {}x{} (model cycles; fragments/cycle without the Z-buffer clear; \
         target >= {FILL_TARGET} on fill-bound frames, the two Z ports allow 2)\n",
        o.size.0, o.size.1
    );
    let _ = writeln!(
        s,
        "{:<22} {:>2} {:>5} {:>7} {:>7} {:>11} {:>10} {:>9} {:>9} {:>7}",
        "scene",
        "S",
        "tris",
        "pieces",
        "batches",
        "cycles",
        "fragments",
        "frag/cyc",
        "untiled",
        "target"
    );
    for r in rows {
        let verdict = match (r.fill_bound, r.meets_target) {
            (false, _) => "(n/a)",
            (true, true) => "met",
            (true, false) => "MISSED",
        };
        let _ = writeln!(
            s,
            "{:<22} {:>2} {:>5} {:>7} {:>7} {:>11} {:>10} {:>9.3} {:>9.3} {:>7}",
            r.scene,
            r.strategy.number(),
            r.triangles,
            r.pieces,
            r.batches,
            r.cycles,
            r.fragments,
            r.fragments_per_cycle_no_clear,
            r.untiled_fragments_per_cycle_no_clear,
            verdict
        );
    }
    let fill: Vec<_> = rows.iter().filter(|r| r.fill_bound).collect();
    let met = fill.iter().filter(|r| r.meets_target).count();
    let _ = writeln!(
        s,
        "\nfill-bound frames meeting the target: {met} of {}; 'untiled' = the same frame with \
         --tile off (halves whole)",
        fill.len()
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes() {
        assert_eq!(
            matched(2).iter().map(|r| r.mesh).collect::<Vec<_>>(),
            ["ball"]
        );
        let six: Vec<_> = matched(6).iter().map(|r| r.mesh).collect();
        assert!(six.contains(&"bunny") && six.contains(&"horse"), "{six:?}");
        let eight: Vec<_> = matched(8).iter().map(|r| r.mesh).collect();
        assert!(eight.contains(&"happy buddha"), "{eight:?}");
    }

    #[test]
    fn meshes_match_by_name_then_by_class() {
        let names = |spec: &str, t: u64| -> Vec<&str> {
            matched_scene(spec, t).iter().map(|r| r.mesh).collect()
        };
        assert_eq!(names("scenes/bunny.ply", 5), ["bunny"]);
        assert_eq!(names("/x/Happy_Buddha.tri", 5), ["happy buddha"]);
        assert_eq!(names("buddha.ply", 5), ["happy buddha"]);
        assert_eq!(names("thorax-hip.ply", 5), ["thorax and hip"]);
        assert_eq!(names("foot_bones.ply", 5), ["foot bones"]);
        // No name: the triangle-count class, as for the icospheres.
        assert_eq!(names("scan.ply", 320), ["ball"]);
        assert_eq!(names("builtin:icosphere:2", 320), ["ball"]);
        assert!(names("thing.ply", 81_920).contains(&"bunny"));
    }

    #[test]
    fn bound_is_the_clear_or_the_dma() {
        // 2300x2300 clear = 2 645 000 cycles: 170.1 fps at 450 MHz, for small meshes.
        let small = fps_bound(320, (2300, 2300), 450.0);
        assert!((small - 450e6 / 2_645_000.0).abs() < 1e-6, "{small}");
        // 1 087 716 triangles x 18 cycles = 19.6 M cycles > the clear: 22.98 fps.
        let buddha = fps_bound(1_087_716, (2300, 2300), 450.0);
        assert!(
            (buddha - 450e6 / (1_087_716.0 * 18.0)).abs() < 1e-9,
            "{buddha}"
        );
        // Every row of the source's table exceeds its bound (SOURCE.md §6).
        for r in SOURCE {
            let b = fps_bound(r.triangles, SOURCE_SIZE, SOURCE_CLOCK_MHZ);
            assert!(r.s1_fps > b && r.s2_fps > b, "{}: {b}", r.mesh);
        }
    }
}
