//! `morpho stats`: the source's results table (SOURCE.md §6) next to ours, measured on
//! icospheres whose triangle counts match the source's meshes.

use crate::gen::Refill;
use crate::render::{render, Engine, KernelError, RenderOptions};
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
    let tris = 20u64 << (2 * level);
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

/// Options of [`run_stats`].
#[derive(Clone, Debug)]
pub struct StatsOptions {
    pub size: (u32, u32),
    pub clock_mhz: f64,
    /// Icosphere levels (2 = the ball's 320 triangles; 6 = 81 920, the bunny/horse class;
    /// 8 = 1 310 720, the buddha/thorax class).
    pub levels: Vec<u32>,
    pub strategies: Vec<Strategy>,
    pub sort: bool,
    pub refill: Refill,
    pub max_cycles: u64,
}

impl Default for StatsOptions {
    fn default() -> Self {
        StatsOptions {
            size: (2300, 2300),
            clock_mhz: 450.0,
            levels: vec![2, 6],
            strategies: vec![Strategy::S1, Strategy::S2],
            sort: true,
            refill: Refill::Sync,
            max_cycles: 20_000_000_000,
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
    /// Host seconds for this measurement.
    pub seconds: f64,
}

/// Measure every level × strategy.
pub fn run_stats(
    o: &StatsOptions,
    mut progress: impl FnMut(&StatsRow),
) -> Result<Vec<StatsRow>, KernelError> {
    let mut rows = Vec::new();
    for &level in &o.levels {
        for &strategy in &o.strategies {
            let spec = format!("builtin:icosphere:{level}");
            let opts = RenderOptions {
                engine: Engine::Model,
                strategy,
                size: Some(o.size),
                clocks_mhz: vec![o.clock_mhz],
                sort: o.sort,
                refill: o.refill,
                max_cycles: o.max_cycles,
                compare: false,
                ..RenderOptions::default()
            };
            let t = std::time::Instant::now();
            let out = render(&spec, &opts)?;
            let k = out.report.kernel.expect("kernel stats");
            let sp = &k.speed[0];
            let source = matched(level);
            let speedup = source
                .iter()
                .map(|s| {
                    let theirs = match strategy {
                        Strategy::S1 => s.s1_tris,
                        Strategy::S2 => s.s2_tris,
                    };
                    // Same scale: per triangle-count class, so compare per-triangle rates.
                    sp.triangles_per_s / theirs
                })
                .collect();
            let row = StatsRow {
                scene: spec,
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
                seconds: t.elapsed().as_secs_f64(),
            };
            progress(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}

/// The side-by-side table.
pub fn table(rows: &[StatsRow], o: &StatsOptions) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Source (SOURCE.md §6, 2300x2300, 450 MHz) next to ours ({}x{}, {} MHz, model cycles;\n\
         fps include the Z-buffer clear of W*H/2 cycles, 'nc' columns exclude it).\n",
        o.size.0, o.size.1, o.clock_mhz
    );
    let _ = writeln!(
        s,
        "{:<22} {:>9} {:>3} | {:>9} {:>13} | {:>9} {:>13} {:>9} {:>13} {:>8} {:>9} {:>6}",
        "scene / source mesh",
        "tris",
        "S",
        "src fps",
        "src tris/s",
        "fps",
        "tris/s",
        "fps nc",
        "tris/s nc",
        "frag/cyc",
        "cyc/tri",
        "x src"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<22} {:>9} {:>3} | {:>9} {:>13} | {:>9.1} {:>13.0} {:>9.1} {:>13.0} {:>8.3} {:>9.1} {:>6}",
            r.scene,
            r.triangles,
            r.strategy.number(),
            "",
            "",
            r.fps,
            r.triangles_per_s,
            r.fps_no_clear,
            r.triangles_per_s_no_clear,
            r.fragments_per_cycle,
            r.cycles_per_triangle,
            ""
        );
        for (src, x) in r.source.iter().zip(&r.speedup) {
            let (fps, tris) = match r.strategy {
                Strategy::S1 => (src.s1_fps, src.s1_tris),
                Strategy::S2 => (src.s2_fps, src.s2_tris),
            };
            let _ = writeln!(
                s,
                "{:<22} {:>9} {:>3} | {:>9.0} {:>13.0} | {:>9} {:>13} {:>9} {:>13} {:>8} {:>9} {:>6.3}",
                format!("  ~ {}", src.mesh),
                src.triangles,
                r.strategy.number(),
                fps,
                tris,
                "",
                "",
                "",
                "",
                "",
                "",
                x
            );
        }
    }
    let _ = writeln!(
        s,
        "\nThe source's rates imply far more than the 2 fragments/cycle its two Z-buffer ports\n\
         allow (the 2300x2300 ball has about 6.7 M fragments: at most 134 fps at 450 MHz);\n\
         fragments/cycle and cycles/triangle are the honest measures of the kernel."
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
}
