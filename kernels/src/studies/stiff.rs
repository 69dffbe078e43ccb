//! The stiff and extreme suite (`morpho stiff`, `tests/stiff.rs`, docs/kernels.md §12):
//! degenerate, tiny, huge, off-screen, coincident and badly lit triangles, and non-finite
//! input, each rendered by the kernel on the model and compared with the f64 reference.
//!
//! Cases are data ([`cases`]): triangles in pixel coordinates (x right, y down, z larger =
//! closer) written as a `.tri` file whose `Coordenadas` window equals the screen, so the
//! front orthographic camera maps them 1:1 onto pixels.

use crate::render::{render, RenderOptions, RenderOutput};
use crate::KernelError;
use crate::Strategy;
use scene::{Lighting, Shading};
use serde::Serialize;
use std::fmt::Write as _;

/// One vertex: pixel position (x, y down, z), normal, RGB reflectance. Any value may be
/// non-finite (the NaN/inf cases).
#[derive(Clone, Copy, Debug)]
pub struct V {
    pub p: [f64; 3],
    pub n: [f64; 3],
    pub c: [f64; 3],
}

/// A vertex facing the viewer.
pub fn v(x: f64, y: f64, z: f64, c: [f64; 3]) -> V {
    V {
        p: [x, y, z],
        n: [0.0, 0.0, 1.0],
        c,
    }
}

const RED: [f64; 3] = [0.9, 0.1, 0.1];
const GREEN: [f64; 3] = [0.1, 0.8, 0.2];
const BLUE: [f64; 3] = [0.1, 0.2, 0.9];
const GREY: [f64; 3] = [0.7, 0.7, 0.7];

/// What a case must show.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Expect {
    /// Same coverage as the reference, colour within 1 LSB, no overflow event.
    Match,
    /// As `Match`, and nothing rasterized (degenerate or wholly off-screen: rejected).
    Empty,
    /// Depth ties between *different* coplanar triangles: the kernel rasterizes up to 64
    /// triangles at once, so which tied fragment reaches the Z-buffer first depends on
    /// span positions, not on scene order. Same coverage and no overflow; every pixel has
    /// the colour of one of the tied triangles (some pixels the other one than the
    /// reference's first-drawn winner). Documented edge case (docs/kernels.md §12). On a
    /// machine with `ztie` ties follow submission order: the case must match exactly.
    TieAnyWinner,
    /// The scene is rejected at load with an error naming a non-finite value.
    LoadError,
}

/// The lighting of a case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// `Lighting::default_for` the camera.
    Default,
    /// Default, with the material's specular exponent (shininess).
    Shininess(f64),
    /// Default with every light's and the ambient intensity scaled.
    Intensity(f64),
}

/// One stiff case.
#[derive(Clone, Debug)]
pub struct Case {
    pub name: &'static str,
    pub checks: &'static str,
    pub size: (u32, u32),
    pub tris: Vec<[V; 3]>,
    pub light: Light,
    pub expect: Expect,
}

/// A case on a 64 × 64 screen, default lighting, expected to match the reference; the
/// builder methods below change that.
fn case(name: &'static str, checks: &'static str, tris: Vec<[V; 3]>) -> Case {
    Case {
        name,
        checks,
        size: (64, 64),
        tris,
        light: Light::Default,
        expect: Expect::Match,
    }
}

impl Case {
    fn size(self, w: u32, h: u32) -> Case {
        Case {
            size: (w, h),
            ..self
        }
    }

    fn expect(self, expect: Expect) -> Case {
        Case { expect, ..self }
    }

    fn light(self, light: Light) -> Case {
        Case { light, ..self }
    }
}

/// A triangle facing the viewer at depth 0 with red, green and blue corners.
fn rgb([a, b, c]: [[f64; 2]; 3]) -> [V; 3] {
    [
        v(a[0], a[1], 0.0, RED),
        v(b[0], b[1], 0.0, GREEN),
        v(c[0], c[1], 0.0, BLUE),
    ]
}

/// A triangle facing the viewer in one colour.
fn flat(p: [[f64; 3]; 3], c: [f64; 3]) -> [V; 3] {
    p.map(|[x, y, z]| v(x, y, z, c))
}

/// A vertex with its own normal.
fn vn(p: [f64; 3], n: [f64; 3], c: [f64; 3]) -> V {
    V { p, n, c }
}

/// A reference triangle so that an image is never empty by accident.
fn anchor(w: f64, h: f64) -> [V; 3] {
    flat(
        [[2.0, 2.0, 0.0], [w * 0.3, 3.0, 0.0], [3.0, h * 0.3, 0.0]],
        GREY,
    )
}

/// The triangle most lighting and non-finite cases use (red, green, blue corners).
const LIT: [[f64; 2]; 3] = [[5.0, 5.0], [60.0, 8.0], [20.0, 58.0]];

/// The suite.
pub fn cases() -> Vec<Case> {
    let (w, h) = (64.0, 64.0);
    let mut v_ = vec![
        case(
            "zero-area",
            "repeated vertex: zero area, rejected before setup, covers nothing",
            vec![rgb([[10.0, 10.0], [10.0, 10.0], [40.0, 50.0]])],
        )
        .expect(Expect::Empty),
        case(
            "collinear",
            "three distinct collinear vertices: zero area, covers nothing",
            vec![rgb([[5.0, 5.0], [20.0, 20.0], [50.0, 50.0]])],
        )
        .expect(Expect::Empty),
        case(
            "one-pixel",
            "a triangle covering exactly one pixel centre (30.5, 20.5)",
            vec![
                rgb([[30.2, 20.2], [30.9, 20.3], [30.4, 20.9]]),
                anchor(w, h),
            ],
        ),
        case(
            "sub-pixel",
            "a triangle inside one pixel that covers no centre: no fragment",
            vec![
                rgb([[30.0, 20.0], [30.3, 20.0], [30.0, 20.3]]),
                anchor(w, h),
            ],
        ),
        case(
            "sliver-vertical",
            "a 1 × 2000 px sliver (piece cuts by rows, one-pixel spans)",
            vec![rgb([[7.0, 0.0], [8.0, 0.0], [7.5, 2000.0]])],
        )
        .size(16, 2000),
        case(
            "sliver-horizontal",
            "a 2000 × 1 px sliver (one-row pieces, window cuts)",
            vec![rgb([[0.0, 7.0], [0.0, 8.0], [2000.0, 7.5]])],
        )
        .size(2000, 16),
        case(
            "near-horizontal",
            "an edge rising 1 px over 1000 (q = 0, rr ≪ D)",
            vec![rgb([[0.0, 10.0], [1000.0, 11.0], [10.0, 25.0]])],
        )
        .size(1024, 32),
        case(
            "near-vertical",
            "an edge moving 1 px over 1000 rows (|q| large on the other edge)",
            vec![rgb([[10.0, 0.0], [11.0, 1000.0], [25.0, 10.0]])],
        )
        .size(32, 1024),
        case(
            "max-coordinate",
            "vertices at 2047, the largest coordinate with S = 4 (D, E in 16 bits)",
            vec![
                rgb([[2047.0, 2047.0], [2000.0, 2047.0], [2047.0, 1990.0]]),
                [
                    v(0.0, 0.0, 0.0, GREEN),
                    v(2047.0, 0.0, 0.0, RED),
                    v(0.0, 6.0, 0.0, BLUE),
                ],
            ],
        )
        .size(2047, 2047),
        case(
            "partly-off-screen",
            "vertices beyond every side: clipped by the row range and the x window",
            vec![rgb([[-40.0, 30.0], [100.0, -20.0], [50.0, 120.0]])],
        ),
        case(
            "far-off-screen",
            "a vertex 20 000 px off screen: cut into pieces that fit, clipped",
            vec![rgb([[-20000.0, 30.0], [60.0, 5.0], [50.0, 60.0]])],
        ),
        case(
            "wholly-off-screen",
            "a triangle entirely right of the screen: rejected on the host (off-screen)",
            vec![rgb([[70.0, 10.0], [90.0, 10.0], [80.0, 30.0]])],
        )
        .expect(Expect::Empty),
        case(
            "coincident",
            "two identical triangles, red then green: depth tie, the first drawn (red) wins",
            vec![
                flat([[5.0, 5.0, 0.0], [60.0, 8.0, 0.0], [20.0, 58.0, 0.0]], RED),
                flat(
                    [[5.0, 5.0, 0.0], [60.0, 8.0, 0.0], [20.0, 58.0, 0.0]],
                    GREEN,
                ),
            ],
        ),
        case(
            "coplanar-overlap",
            "two different coplanar triangles overlapping: a tie won by either (edge case)",
            vec![
                flat([[2.0, 2.0, 0.0], [62.0, 10.0, 0.0], [20.0, 62.0, 0.0]], RED),
                flat(
                    [[10.0, 60.0, 0.0], [60.0, 40.0, 0.0], [30.0, 5.0, 0.0]],
                    GREEN,
                ),
            ],
        )
        .expect(Expect::TieAnyWinner),
        case(
            "depth-extremes",
            "depths 0 and 1 (the scene's far and near limits) and a triangle spanning both",
            vec![
                flat(
                    [[2.0, 2.0, -1.0], [62.0, 2.0, -1.0], [2.0, 62.0, -1.0]],
                    RED,
                ),
                flat(
                    [[62.0, 62.0, 1.0], [2.0, 62.0, 1.0], [62.0, 2.0, 1.0]],
                    GREEN,
                ),
                flat(
                    [[10.0, 30.0, -1.0], [54.0, 20.0, 1.0], [30.0, 50.0, 0.0]],
                    BLUE,
                ),
            ],
        ),
        case(
            "specular-200",
            "specular exponent 200: a sharp highlight on curved normals",
            vec![[
                vn([2.0, 2.0, 0.0], [-0.6, 0.6, 0.5], GREY),
                vn([62.0, 4.0, 0.0], [0.6, 0.6, 0.5], GREY),
                vn([30.0, 62.0, 0.0], [0.0, -0.7, 0.7], GREY),
            ]],
        )
        .light(Light::Shininess(200.0)),
        case(
            "zero-light",
            "no light and no ambient: black triangles (covered, colour 0)",
            vec![rgb(LIT)],
        )
        .light(Light::Intensity(0.0)),
        case(
            "huge-light",
            "light intensity ×1000: every channel saturates at 255 on the host",
            vec![rgb(LIT)],
        )
        .light(Light::Intensity(1000.0)),
        case(
            "zero-normal",
            "zero-length normals: replaced by +z (scene crate), lit like a front face",
            vec![rgb(LIT).map(|x| V { n: [0.0; 3], ..x })],
        ),
        case(
            "nan-position",
            "a NaN coordinate: rejected at load (non-finite value, with line:column)",
            vec![rgb([[f64::NAN, 5.0], LIT[1], LIT[2]])],
        )
        .expect(Expect::LoadError),
        case(
            "inf-colour",
            "an infinite colour: rejected at load",
            vec![[
                v(5.0, 5.0, 0.0, [f64::INFINITY, 0.0, 0.0]),
                v(60.0, 8.0, 0.0, GREEN),
                v(20.0, 58.0, 0.0, BLUE),
            ]],
        )
        .expect(Expect::LoadError),
        case(
            "inf-normal",
            "an infinite normal: rejected at load",
            vec![[
                vn([5.0, 5.0, 0.0], [0.0, f64::NEG_INFINITY, 1.0], RED),
                v(60.0, 8.0, 0.0, GREEN),
                v(20.0, 58.0, 0.0, BLUE),
            ]],
        )
        .expect(Expect::LoadError),
    ];
    v_.shrink_to_fit();
    v_
}

/// The case as a `.tri` file (`Coordenadas` = the screen, world y up).
pub fn tri_text(c: &Case) -> String {
    let (w, h) = c.size;
    let mut s = format!(
        "Coordenadas 0 {w} 0 {h} {w} {h}\nnumTriangulos {}\n",
        c.tris.len()
    );
    for t in &c.tris {
        s.push_str("Triangulo");
        for v in t {
            let p = [v.p[0], h as f64 - v.p[1], v.p[2]];
            for x in p.iter().chain(&v.n).chain(&v.c) {
                let _ = write!(s, " {x:?}");
            }
            s.push(' ');
        }
        s.push('\n');
    }
    s
}

/// A case's result (a `morpho stiff` row).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub case: String,
    pub checks: String,
    pub strategy: u32,
    pub expect: Expect,
    pub triangles_in: u64,
    pub triangles_rasterized: u64,
    pub fragments: u64,
    pub coverage_mismatches: u64,
    pub max_abs_error: u32,
    pub overflow_events: u64,
    /// Batches set up in the cells and by the host (docs/kernels.md §3.1): a case whose
    /// coordinates leave the 16-bit grid sends its batches in host mode.
    pub batches_cells: u64,
    pub batches_host: u64,
    /// Batches whose attribute planes the cells set up (with `cell_planes`, §3.3).
    pub batches_planes: u64,
    /// Covered pixels whose colour differs from the reference's (the tie cases' measure).
    pub pixels_differing: u64,
    /// The load error's message (LoadError cases).
    pub error: Option<String>,
    pub pass: bool,
}

/// Render one case with one strategy (through a temporary `.tri` file), compared with
/// the reference.
pub fn render_case(c: &Case, strategy: Strategy) -> Result<RenderOutput, KernelError> {
    render_case_with(c, strategy, false)
}

/// [`render_case`], with the cells' attribute planes if `cell_planes` (docs/kernels.md §3.3).
pub fn render_case_with(
    c: &Case,
    strategy: Strategy,
    cell_planes: bool,
) -> Result<RenderOutput, KernelError> {
    render_case_on(c, strategy, cell_planes, model::arch::Arch::BASE)
}

/// [`render_case_with`] on the machine variant `arch` (docs/architecture.md §7).
pub fn render_case_on(
    c: &Case,
    strategy: Strategy,
    cell_planes: bool,
    arch: model::arch::Arch,
) -> Result<RenderOutput, KernelError> {
    // A name unique to the process and call: tests render cases in parallel.
    static SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let seq = SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!(
        "morpho-stiff-{}-{seq}-{}-{}.tri",
        std::process::id(),
        c.name,
        strategy.number()
    ));
    std::fs::write(&path, tri_text(c))
        .map_err(|e| KernelError::Unsupported(format!("{}: {e}", path.display())))?;
    let lighting = match c.light {
        Light::Default => None,
        Light::Shininess(e) => {
            let mut l = default_lighting();
            l.material.shininess = e;
            Some(l)
        }
        Light::Intensity(k) => {
            let mut l = default_lighting();
            let sc = |v: [f64; 3]| v.map(|x| x * k);
            l.global_ambient = sc(l.global_ambient);
            for li in &mut l.lights {
                li.diffuse = sc(li.diffuse);
                li.specular = sc(li.specular);
                li.ambient = sc(li.ambient);
            }
            Some(l)
        }
    };
    let mut opts = RenderOptions {
        setup: crate::setup::SetupOptions {
            cell_planes,
            ..Default::default()
        },
        ..RenderOptions::default()
    };
    opts.batch.strategy = strategy;
    opts.run.arch = arch;
    opts.front.lighting = lighting;
    opts.front.shading = Shading::Gouraud;
    let out = render(&path.to_string_lossy(), &opts);
    let _ = std::fs::remove_file(&path);
    out
}

/// Render one case with one strategy: its row.
pub fn run_case(c: &Case, strategy: Strategy) -> Result<Row, KernelError> {
    run_case_with(c, strategy, false)
}

/// [`run_case`], with the cells' attribute planes if `cell_planes`.
pub fn run_case_with(c: &Case, strategy: Strategy, cell_planes: bool) -> Result<Row, KernelError> {
    run_case_on(c, strategy, cell_planes, model::arch::Arch::BASE)
}

/// [`run_case_with`] on the machine variant `arch`. With `ztie` depth ties go to the first
/// submitted triangle as in the reference, so a [`Expect::TieAnyWinner`] case must match
/// like any other.
pub fn run_case_on(
    c: &Case,
    strategy: Strategy,
    cell_planes: bool,
    arch: model::arch::Arch,
) -> Result<Row, KernelError> {
    let out = render_case_on(c, strategy, cell_planes, arch);
    let mut row = Row {
        case: c.name.into(),
        checks: c.checks.into(),
        strategy: strategy.number(),
        expect: c.expect,
        triangles_in: c.tris.len() as u64,
        triangles_rasterized: 0,
        fragments: 0,
        coverage_mismatches: 0,
        max_abs_error: 0,
        overflow_events: 0,
        batches_cells: 0,
        batches_host: 0,
        batches_planes: 0,
        pixels_differing: 0,
        error: None,
        pass: false,
    };
    match out {
        Err(KernelError::Scene(e)) if c.expect == Expect::LoadError => {
            let msg = e.to_string();
            row.pass = msg.contains("non-finite");
            row.error = Some(msg);
            Ok(row)
        }
        Err(e) => Err(e),
        Ok(_) if c.expect == Expect::LoadError => Ok(row),
        Ok(out) => {
            let r = &out.report;
            let k = r.kernel.as_ref().expect("kernel stats");
            let e = r.error.as_ref().expect("compared");
            row.triangles_in = r.triangles;
            row.triangles_rasterized = r.triangles_rasterized;
            row.fragments = k.fragments;
            row.coverage_mismatches = e.coverage_mismatches;
            row.max_abs_error = e.max_abs_error;
            row.overflow_events = k.overflow_events;
            row.batches_cells = k.batches - k.batches_host_setup;
            row.batches_host = k.batches_host_setup;
            row.batches_planes = k.batches_cell_planes;
            row.pixels_differing = e.pixels_differing;
            if c.expect == Expect::TieAnyWinner && !arch.ztie {
                // Every covered pixel has a colour the reference has somewhere (one of
                // the tied triangles' constant colours), within 1 LSB.
                let refc = out.reference.as_ref().expect("compared");
                let depth = out.depth.as_deref().unwrap_or(&[]);
                let mut colours: Vec<&[u8]> = Vec::new();
                for (px, d) in refc.color.chunks(3).zip(&refc.depth) {
                    if *d > 0.0 && !colours.contains(&px) {
                        colours.push(px);
                    }
                }
                let near = |a: &[u8], b: &[u8]| a.iter().zip(b).all(|(x, y)| x.abs_diff(*y) <= 1);
                let all_known = out
                    .framebuffer
                    .color
                    .chunks(3)
                    .zip(depth)
                    .filter(|(_, &z)| z > 0)
                    .all(|(px, _)| colours.iter().any(|c| near(c, px)));
                row.pass = all_known
                    && colours.len() == 2
                    && e.coverage_mismatches == 0
                    && k.overflow_events == 0;
                return Ok(row);
            }
            row.pass = e.coverage_mismatches == 0
                && e.max_abs_error <= 1
                && k.overflow_events == 0
                && k.fragments == e.reference_fragments
                && (c.expect != Expect::Empty || (r.triangles_rasterized == 0 && k.fragments == 0));
            Ok(row)
        }
    }
}

/// A directional light toward the viewer, as `Lighting::default_for` the front view.
fn default_lighting() -> Lighting {
    let camera = scene::Camera::with_viewport(
        &scene::Projection::orthographic(scene::View::Front),
        &scene::Viewport {
            xmin: 0.0,
            xmax: 1.0,
            ymin: 0.0,
            ymax: 1.0,
            width: 1,
            height: 1,
        },
        &scene::Aabb {
            min: [0.0, 0.0, -1.0],
            max: [1.0, 1.0, 1.0],
        },
    );
    match camera {
        Ok(c) => Lighting::default_for(&c),
        Err(_) => Lighting::unlit(),
    }
}

/// Every case with both strategies.
pub fn run_all() -> Result<Vec<Row>, KernelError> {
    run_all_with(false)
}

/// [`run_all`], with the cells' attribute planes if `cell_planes` (`morpho stiff
/// --cell-planes`).
pub fn run_all_with(cell_planes: bool) -> Result<Vec<Row>, KernelError> {
    run_all_on(cell_planes, model::arch::Arch::BASE)
}

/// [`run_all_with`] on the machine variant `arch` (`morpho stiff --arch`).
pub fn run_all_on(cell_planes: bool, arch: model::arch::Arch) -> Result<Vec<Row>, KernelError> {
    let mut rows = Vec::new();
    for c in cases() {
        for s in [Strategy::S1, Strategy::S2] {
            rows.push(run_case_on(&c, s, cell_planes, arch)?);
        }
    }
    Ok(rows)
}

/// The table of `morpho stiff`.
pub fn table(rows: &[Row]) -> String {
    let mut s = format!(
        "{:<18} {:>2} {:>5} {:>5} {:>7} {:>8} {:>7} {:>6} {:>8} {:>10} {:>6} {:<7} {}\n",
        "case",
        "st",
        "in",
        "rast",
        "frags",
        "coverage",
        "max err",
        "differ",
        "overflow",
        "cells/host",
        "planes",
        "verdict",
        "checks"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<18} {:>2} {:>5} {:>5} {:>7} {:>8} {:>7} {:>6} {:>8} {:>10} {:>6} {:<7} {}{}",
            r.case,
            r.strategy,
            r.triangles_in,
            r.triangles_rasterized,
            r.fragments,
            r.coverage_mismatches,
            r.max_abs_error,
            r.pixels_differing,
            r.overflow_events,
            format!("{}/{}", r.batches_cells, r.batches_host),
            r.batches_planes,
            if r.pass { "pass" } else { "FAIL" },
            r.checks,
            r.error
                .as_ref()
                .map(|e| format!(" [{e}]"))
                .unwrap_or_default()
        );
    }
    s
}
