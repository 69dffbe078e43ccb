//! `kernels::studies::accuracy`: the error of the kernel against the f64 reference, set against its
//! run time, over a grid of configurations (strategy × sub-pixel bits S × interpolation
//! fraction bits F × shading), with the Pareto front of error against cycles
//! (`morpho accuracy`, docs/kernels.md §11).
//!
//! Every configuration is compared with the reference renderer at the *finest* safe S and
//! the same shading mode (`error`: the datapath's error), so coarser grids show up as
//! coverage mismatches and colour error, and coarser F as interpolation error. The Pareto
//! front and the plot use one common target for all configurations, the Gouraud reference
//! at the finest S (`psnr_vs_gouraud_db`), so that flat shading's saving is weighed against
//! its shading error; `psnr_vs_phong_db` gives the distance to per-pixel lighting, which the
//! kernel cannot do.

use super::plot::{number_label, xml};
use crate::format;
use crate::render::{render, RenderOptions};
use crate::report::{compare, ImageError};
use crate::KernelError;
use crate::Strategy;
use scene::render::{Framebuffer, RenderOptions as SceneOptions, RenderStats};
use scene::{RenderSettings, Shading};
use serde::Serialize;
use std::time::Instant;

/// The configuration grid.
#[derive(Clone, Debug)]
pub struct Grid {
    pub strategies: Vec<Strategy>,
    /// Sub-pixel bits below the finest safe S: 0 = the finest.
    pub subpixel_drops: Vec<u32>,
    pub frac_bits: Vec<u32>,
    pub shadings: Vec<Shading>,
    /// Attribute planes set up by the host (false) or by the cells (true, §3.3).
    pub planes: Vec<bool>,
}

impl Default for Grid {
    /// 2 × 3 × 3 × 2 = 36 configurations: about 20 s for icosphere:2 at 256².
    fn default() -> Self {
        Grid {
            strategies: vec![Strategy::S1, Strategy::S2],
            subpixel_drops: vec![0, 1, 2],
            frac_bits: vec![format::F, 7, 4],
            shadings: vec![Shading::Gouraud, Shading::Flat],
            planes: vec![false],
        }
    }
}

/// One configuration's result.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub scene: String,
    pub strategy: u32,
    pub subpixel_bits: u32,
    pub frac_bits: u32,
    pub shading: String,
    /// Who set up the attribute planes: "host" or "cells" (docs/kernels.md §3.3).
    pub planes: String,
    /// Against the reference with the same shading at the finest S.
    pub error: ImageError,
    /// Against the Gouraud reference at the finest S (the plot's and the front's measure).
    pub psnr_vs_gouraud_db: f64,
    pub psnr_vs_phong_db: f64,
    pub cycles: u64,
    pub wall_seconds: f64,
    pub overflow_events: u64,
    /// On the Pareto front of (cycles, PSNR vs Gouraud) within its scene: no other configuration is
    /// at least as fast and at least as accurate, and strictly better in one.
    pub pareto: bool,
}

impl Row {
    pub fn label(&self) -> String {
        format!(
            "s{} S{} F{} {}{}",
            self.strategy,
            self.subpixel_bits,
            self.frac_bits,
            self.shading,
            if self.planes == "cells" {
                " cell-planes"
            } else {
                ""
            }
        )
    }
}

/// The kernel's (specialised) and the general kernel's cost on a scene.
#[derive(Clone, Debug, Serialize)]
pub struct Savings {
    pub scene: String,
    pub shading: String,
    pub features: Vec<String>,
    pub contexts: (usize, usize),
    pub general_contexts: (usize, usize),
    pub cycles: u64,
    pub general_cycles: u64,
    pub identical: bool,
}

/// The whole result.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub width: u32,
    pub height: u32,
    pub rows: Vec<Row>,
    /// Per scene and shading, at strategy 2, the finest S, F = 10.
    pub specialisation: Vec<Savings>,
    /// The case number of each row and of each specialisation entry (see [`run_shard`]).
    #[serde(skip)]
    pub row_cases: Vec<usize>,
    #[serde(skip)]
    pub specialisation_cases: Vec<usize>,
}

fn shading_name(s: Shading) -> &'static str {
    match s {
        Shading::Flat => "flat",
        Shading::Gouraud => "gouraud",
        Shading::Phong => "phong",
    }
}

fn reference(
    spec: &str,
    base: &RenderOptions,
    size: (u32, u32),
    bits: u32,
    shading: Shading,
) -> Result<(Framebuffer, RenderStats), KernelError> {
    let out = scene::render_scene(
        spec,
        &RenderSettings {
            size: Some(size),
            shading,
            options: SceneOptions {
                subpixel_bits: bits,
                background: base.front.background,
                cull_backfaces: base.front.cull_backfaces,
                ..SceneOptions::default()
            },
            ..base.front.settings()
        },
    )?;
    Ok((out.framebuffer, out.stats))
}

/// Run the grid on every scene. `base` gives the size, projection, background.
/// `progress` is called after each configuration with (done, total).
pub fn run(
    scenes: &[String],
    base: &RenderOptions,
    grid: &Grid,
    progress: impl FnMut(usize, usize),
) -> Result<Report, KernelError> {
    run_shard(scenes, base, grid, None, progress)
}

/// [`run`] for the cases (each configuration, then each specialisation measurement, scene
/// by scene, numbered from 0) `i` with `i % count == index` of `shard` = (index, count)
/// only (`morpho accuracy --shard`); all of them for `None`.
pub fn run_shard(
    scenes: &[String],
    base: &RenderOptions,
    grid: &Grid,
    shard: Option<(usize, usize)>,
    mut progress: impl FnMut(usize, usize),
) -> Result<Report, KernelError> {
    let total = scenes.len()
        * grid.strategies.len()
        * grid.subpixel_drops.len()
        * grid.frac_bits.len()
        * grid.shadings.len()
        * grid.planes.len();
    let mut rows = Vec::new();
    let mut savings = Vec::new();
    let mut size = (0, 0);
    let (mut case, mut row_cases, mut specialisation_cases) = (0, Vec::new(), Vec::new());
    let mut take = |cases: &mut Vec<usize>| {
        case += 1;
        let mine = shard.is_none_or(|(index, count)| (case - 1) % count == index);
        if mine {
            cases.push(case - 1);
        }
        mine
    };
    for spec in scenes {
        // The size the kernel would use (viewport or --size), from one reference run.
        let probe = render(
            spec,
            &RenderOptions {
                engine: crate::Engine::Reference,
                ..base.clone()
            },
        )?;
        let (w, h) = (probe.report.width, probe.report.height);
        size = (w, h);
        let finest = format::subpixel_bits(w, h);
        let phong = reference(spec, base, (w, h), finest, Shading::Phong)?;
        let gouraud = reference(spec, base, (w, h), finest, Shading::Gouraud)?;
        let first = rows.len();
        for &shading in &grid.shadings {
            let refr = reference(spec, base, (w, h), finest, shading)?;
            for &strategy in &grid.strategies {
                for &drop in &grid.subpixel_drops {
                    let Some(s) = finest.checked_sub(drop).filter(|&s| s >= 1) else {
                        continue;
                    };
                    for (&f, &cells) in grid
                        .frac_bits
                        .iter()
                        .flat_map(|f| grid.planes.iter().map(move |p| (f, p)))
                    {
                        if !take(&mut row_cases) {
                            continue;
                        }
                        let mut o = base.clone();
                        o.setup.cell_planes = cells;
                        o.front.size = Some((w, h));
                        o.batch.strategy = strategy;
                        o.front.shading = shading;
                        o.front.subpixel_bits = Some(s);
                        o.setup.frac_bits = f;
                        o.report.compare = false;
                        o.engine = crate::Engine::Model;
                        let t0 = Instant::now();
                        let out = render(spec, &o)?;
                        let wall = t0.elapsed().as_secs_f64();
                        let k = out.report.kernel.as_ref().expect("kernel stats");
                        let depth = out.depth.as_deref().unwrap_or(&[]);
                        let error = compare(&out.framebuffer, depth, &refr.0, &refr.1);
                        let vs_phong = compare(&out.framebuffer, depth, &phong.0, &phong.1);
                        let vs_gouraud = compare(&out.framebuffer, depth, &gouraud.0, &gouraud.1);
                        rows.push(Row {
                            scene: spec.clone(),
                            strategy: strategy.number(),
                            subpixel_bits: s,
                            frac_bits: f,
                            shading: shading_name(shading).into(),
                            planes: if cells { "cells" } else { "host" }.into(),
                            error,
                            psnr_vs_gouraud_db: vs_gouraud.psnr_db,
                            psnr_vs_phong_db: vs_phong.psnr_db,
                            cycles: k.cycles,
                            wall_seconds: wall,
                            overflow_events: k.overflow_events,
                            pareto: false,
                        });
                        progress(rows.len(), total);
                    }
                }
            }
        }
        mark_pareto(&mut rows[first..]);
        for &shading in &grid.shadings {
            if !take(&mut specialisation_cases) {
                continue;
            }
            let mut o = base.clone();
            o.front.shading = shading;
            savings.push(specialisation(spec, &o, (w, h))?);
        }
    }
    Ok(Report {
        width: size.0,
        height: size.1,
        rows,
        specialisation: savings,
        row_cases,
        specialisation_cases,
    })
}

/// Contexts and cycles of the specialised kernel against the general one.
pub fn specialisation(
    spec: &str,
    base: &RenderOptions,
    size: (u32, u32),
) -> Result<Savings, KernelError> {
    let mut o = base.clone();
    o.front.size = Some(size);
    o.report.compare = false;
    o.engine = crate::Engine::Model;
    o.kernel.full_kernel = false;
    let s = render(spec, &o)?;
    o.kernel.full_kernel = true;
    let g = render(spec, &o)?;
    let (ks, kg) = (
        s.report.kernel.expect("stats"),
        g.report.kernel.expect("stats"),
    );
    Ok(Savings {
        scene: spec.to_string(),
        shading: shading_name(base.front.shading).into(),
        features: s
            .report
            .specialisation
            .map(|x| x.features)
            .unwrap_or_default(),
        contexts: (ks.contexts_row, ks.contexts_col),
        general_contexts: (kg.contexts_row, kg.contexts_col),
        cycles: ks.cycles,
        general_cycles: kg.cycles,
        identical: s.framebuffer.color == g.framebuffer.color && s.depth == g.depth,
    })
}

/// Mark the rows on the Pareto front of (fewer cycles, higher PSNR).
pub fn mark_pareto(rows: &mut [Row]) {
    let key: Vec<(u64, f64)> = rows
        .iter()
        .map(|r| (r.cycles, r.psnr_vs_gouraud_db))
        .collect();
    for (i, r) in rows.iter_mut().enumerate() {
        let (c, p) = key[i];
        r.pareto = !key
            .iter()
            .any(|&(c2, p2)| c2 <= c && p2 >= p && (c2 < c || p2 > p));
    }
}

impl Report {
    /// The table `morpho accuracy` prints.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<22} {:>2} {:>2} {:>2} {:<7} {:<6} {:>7} {:>11} {:>7} {:>9} {:>6} {:>9} {:>9} {:>7} {:>8} {:>8} {:>4} pareto",
            "scene", "st", "S", "F", "shading", "planes", "PSNR", "max R/G/B", "%diff", "depth max", "mean", "coverage", "cycles", "wall s", "vs Gour.", "vs Phong", "ovf"
        );
        let db = |p: f64| {
            if p.is_infinite() {
                "inf".to_string()
            } else {
                format!("{p:.2}")
            }
        };
        for r in &self.rows {
            let e = &r.error;
            let _ = writeln!(
                s,
                "{:<22} {:>2} {:>2} {:>2} {:<7} {:<6} {:>7} {:>11} {:>7.3} {:>9.2} {:>6.2} {:>9} {:>9} {:>7.3} {:>8} {:>8} {:>4} {}",
                r.scene,
                r.strategy,
                r.subpixel_bits,
                r.frac_bits,
                r.shading,
                r.planes,
                db(e.psnr_db),
                format!("{}/{}/{}", e.max_abs_error_rgb[0], e.max_abs_error_rgb[1], e.max_abs_error_rgb[2]),
                e.pixels_differing_pct,
                e.depth_max_error,
                e.depth_mean_error,
                e.coverage_mismatches,
                r.cycles,
                r.wall_seconds,
                db(r.psnr_vs_gouraud_db),
                db(r.psnr_vs_phong_db),
                r.overflow_events,
                if r.pareto { "*" } else { "" }
            );
        }
        for sv in &self.specialisation {
            let _ = writeln!(
                s,
                "specialised kernel, {} {}: contexts {}+{} (general {}+{}), cycles {} (general {}, {:+.2}%), images {}; {}",
                sv.scene,
                sv.shading,
                sv.contexts.0,
                sv.contexts.1,
                sv.general_contexts.0,
                sv.general_contexts.1,
                sv.cycles,
                sv.general_cycles,
                100.0 * (sv.cycles as f64 / sv.general_cycles.max(1) as f64 - 1.0),
                if sv.identical { "identical" } else { "DIFFER" },
                if sv.features.is_empty() {
                    "nothing to switch off".to_string()
                } else {
                    sv.features.join("; ")
                }
            );
        }
        s
    }

    /// Error (PSNR) against cycles as an SVG plot, one panel per scene stacked, with the
    /// Pareto front drawn as a step line and its points labelled.
    pub fn svg(&self) -> String {
        let scenes: Vec<&str> = {
            let mut v: Vec<&str> = Vec::new();
            for r in &self.rows {
                if !v.contains(&r.scene.as_str()) {
                    v.push(&r.scene);
                }
            }
            v
        };
        let (pw, ph) = (900.0, 460.0);
        let (ml, mr, mt, mb) = (80.0, 230.0, 60.0, 60.0);
        let total_h = ph * scenes.len().max(1) as f64;
        let mut s = String::new();
        s.push_str(&format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{pw}\" height=\"{total_h}\" \
             viewBox=\"0 0 {pw} {total_h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
             <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
        ));
        for (k, scene) in scenes.iter().enumerate() {
            let rows: Vec<&Row> = self.rows.iter().filter(|r| r.scene == *scene).collect();
            let oy = k as f64 * ph;
            // PSNR of identical images is infinite: plot it at the top, marked "∞".
            let finite: Vec<f64> = rows
                .iter()
                .map(|r| r.psnr_vs_gouraud_db)
                .filter(|p| p.is_finite())
                .collect();
            let pmax_f = finite.iter().cloned().fold(f64::MIN, f64::max);
            let pmin_f = finite.iter().cloned().fold(f64::MAX, f64::min);
            let (mut ylo, mut yhi) = if finite.is_empty() {
                (0.0, 60.0)
            } else {
                (
                    ((pmin_f - 2.0) / 5.0).floor() * 5.0,
                    (pmax_f / 5.0).ceil() * 5.0 + 5.0,
                )
            };
            if yhi - ylo < 10.0 {
                ylo -= 5.0;
                yhi += 5.0;
            }
            let inf_y = yhi;
            let cmin = rows.iter().map(|r| r.cycles).min().unwrap_or(0) as f64;
            let cmax = rows.iter().map(|r| r.cycles).max().unwrap_or(1) as f64;
            let pad = ((cmax - cmin) * 0.05).max(1.0);
            let (xlo, xhi) = (cmin - pad, cmax + pad);
            let (x0, x1, y0, y1) = (ml, pw - mr, oy + ph - mb, oy + mt);
            let px = |c: f64| x0 + (c - xlo) / (xhi - xlo) * (x1 - x0);
            let py = |p: f64| {
                let p = if p.is_finite() { p } else { inf_y };
                y0 - (p - ylo) / (yhi - ylo) * (y0 - y1)
            };
            s.push_str(&format!(
                "<text x=\"{}\" y=\"{}\" font-size=\"15\" font-weight=\"bold\">{} at {}×{}: error against run time</text>\n\
                 <text x=\"{}\" y=\"{}\" font-size=\"11\">PSNR against the f64 Gouraud reference at the finest S; ∞ = identical</text>\n",
                ml, oy + 20.0, xml(scene), self.width, self.height, ml, oy + 36.0
            ));
            // Axes, grid and ticks.
            s.push_str(&format!(
                "<rect x=\"{x0}\" y=\"{y1}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
                x1 - x0,
                y0 - y1
            ));
            for i in 0..=5 {
                let c = xlo + (xhi - xlo) * i as f64 / 5.0;
                let x = px(c);
                s.push_str(&format!(
                    "<line x1=\"{x}\" y1=\"{y0}\" x2=\"{x}\" y2=\"{y1}\" stroke=\"#ddd\"/>\
                     <text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
                    y0 + 18.0,
                    number_label(c)
                ));
            }
            let mut p = ylo;
            while p <= yhi - 5.0 + 1e-9 {
                let y = py(p);
                s.push_str(&format!(
                    "<line x1=\"{x0}\" y1=\"{y}\" x2=\"{x1}\" y2=\"{y}\" stroke=\"#ddd\"/>\
                     <text x=\"{}\" y=\"{}\" text-anchor=\"end\">{p:.0}</text>\n",
                    x0 - 6.0,
                    y + 4.0
                ));
                p += 5.0;
            }
            s.push_str(&format!(
                "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">∞</text>\n",
                x0 - 6.0,
                py(f64::INFINITY) + 4.0
            ));
            s.push_str(&format!(
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">simulated cycles (fewer = faster)</text>\n\
                 <text transform=\"translate({},{}) rotate(-90)\" text-anchor=\"middle\">PSNR (dB, higher = more accurate)</text>\n",
                (x0 + x1) / 2.0,
                y0 + 40.0,
                x0 - 50.0,
                (y0 + y1) / 2.0
            ));
            // Pareto front: a step line through the front points, sorted by cycles.
            let mut front: Vec<&&Row> = rows.iter().filter(|r| r.pareto).collect();
            front.sort_by_key(|r| r.cycles);
            let mut path = String::new();
            for (i, r) in front.iter().enumerate() {
                let (x, y) = (px(r.cycles as f64), py(r.psnr_vs_gouraud_db));
                if i == 0 {
                    path.push_str(&format!("M{x:.1},{y:.1}"));
                } else {
                    path.push_str(&format!(" H{x:.1} V{y:.1}"));
                }
            }
            if !path.is_empty() {
                s.push_str(&format!(
                    "<path d=\"{path}\" fill=\"none\" stroke=\"#d62728\" stroke-width=\"2\" stroke-dasharray=\"6 3\"/>\n"
                ));
            }
            // Points: colour = S, size = F (largest drawn first, so coinciding points stay
            // visible as rings), shape = shading, outline width = strategy.
            let finest = rows.iter().map(|r| r.subpixel_bits).max().unwrap_or(0);
            let mut order: Vec<&&Row> = rows.iter().collect();
            order.sort_by_key(|r| std::cmp::Reverse(r.frac_bits));
            for r in order {
                let (x, y) = (px(r.cycles as f64), py(r.psnr_vs_gouraud_db));
                let col = s_colour(finest - r.subpixel_bits);
                let sw = if r.strategy == 1 { 2.5 } else { 1.0 };
                let ring = if r.pareto { "#d62728" } else { "black" };
                let size = 2.0 + 0.8 * r.frac_bits as f64;
                if r.shading == "flat" {
                    s.push_str(&format!(
                        "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{col}\" stroke=\"{ring}\" stroke-width=\"{sw}\"><title>{}</title></rect>\n",
                        x - size, y - size, 2.0 * size, 2.0 * size, r.label()
                    ));
                } else {
                    s.push_str(&format!(
                        "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{size:.1}\" fill=\"{col}\" stroke=\"{ring}\" stroke-width=\"{sw}\"><title>{}</title></circle>\n",
                        r.label()
                    ));
                }
            }
            // One label per front position (configurations that coincide share it).
            let mut labels: Vec<(u64, f64, Vec<String>)> = Vec::new();
            for r in &front {
                let key = (r.cycles, r.psnr_vs_gouraud_db);
                match labels.iter_mut().find(|l| (l.0, l.1) == key) {
                    Some(l) => l.2.push(format!("F{}", r.frac_bits)),
                    None => labels.push((key.0, key.1, vec![r.label()])),
                }
            }
            for (i, (c, p, names)) in labels.iter().enumerate() {
                let (x, y) = (px(*c as f64), py(*p));
                let text = if names.len() > 3 {
                    format!("{} and {} more at this point", names[0], names.len() - 1)
                } else {
                    names.join(", ")
                };
                // Above the point, or below it at the top of the panel.
                let dy = 8.0 + 12.0 * (i % 2) as f64;
                let ty = if y - dy < y1 + 12.0 {
                    y + dy + 10.0
                } else {
                    y - dy
                };
                s.push_str(&format!(
                    "<text x=\"{:.1}\" y=\"{ty:.1}\" fill=\"#d62728\" font-size=\"11\">{}</text>\n",
                    x + 12.0,
                    xml(&text)
                ));
            }
            // Legend.
            let lx = x1 + 20.0;
            let mut ly = y1 + 10.0;
            let mut line = |s: &mut String, shape: String, text: &str| {
                s.push_str(
                    &shape
                        .replace("LX", &format!("{lx}"))
                        .replace("LY", &format!("{ly}")),
                );
                s.push_str(&format!(
                    "<text x=\"{}\" y=\"{}\">{}</text>\n",
                    lx + 18.0,
                    ly + 4.0,
                    xml(text)
                ));
                ly += 20.0;
            };
            line(
                &mut s,
                "<circle cx=\"LX\" cy=\"LY\" r=\"6\" fill=\"#999\" stroke=\"black\"/>\n".into(),
                "Gouraud",
            );
            line(&mut s, "<rect x=\"LX\" y=\"LY\" width=\"12\" height=\"12\" transform=\"translate(-6,-6)\" fill=\"#999\" stroke=\"black\"/>\n".into(), "flat");
            for d in 0..3u32 {
                line(
                    &mut s,
                    format!(
                        "<circle cx=\"LX\" cy=\"LY\" r=\"6\" fill=\"{}\" stroke=\"black\"/>\n",
                        s_colour(d)
                    ),
                    &format!("S = {}", finest.saturating_sub(d)),
                );
            }
            line(&mut s, "<circle cx=\"LX\" cy=\"LY\" r=\"6\" fill=\"white\" stroke=\"black\" stroke-width=\"2.5\"/>\n".into(), "strategy 1 (thick outline)");
            line(
                &mut s,
                "<circle cx=\"LX\" cy=\"LY\" r=\"6\" fill=\"white\" stroke=\"black\"/>\n".into(),
                "strategy 2",
            );
            line(
                &mut s,
                "<circle cx=\"LX\" cy=\"LY\" r=\"4\" fill=\"white\" stroke=\"black\"/>\n".into(),
                "size: fraction bits F (2 + 0.8·F)",
            );
            line(&mut s, "<path d=\"MLX,LY h14\" transform=\"translate(-7,0)\" stroke=\"#d62728\" stroke-width=\"2\" stroke-dasharray=\"6 3\"/>\n".into(), "Pareto front (labelled)");
        }
        s.push_str("</svg>\n");
        s
    }
}

/// Colour by how many sub-pixel bits below the finest.
fn s_colour(drop: u32) -> &'static str {
    match drop {
        0 => "#1f77b4",
        1 => "#2ca02c",
        2 => "#ff7f0e",
        _ => "#9467bd",
    }
}
