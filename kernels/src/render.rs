//! `kernels::render`: a scene through the kernel on the model (or the reference renderer),
//! with the measurements of `morpho render` (docs/kernels.md §7).

use crate::format;
use crate::gen;
use crate::gen::HEADER_WORDS;
use crate::pack::{self, Packer, Strategy};
use crate::setup::{setup_triangle, Half, Piece, SetupError, SetupOptions};
use model::image::Segment;
use model::sim::{Config, Machine, Outcome, RiscCounters, RunReport, SimError};
use scene::render::{Framebuffer, RenderOptions as SceneOptions, RenderStats, Renderer};
use scene::{Camera, Lighting, Projection, RenderSettings, SceneError, Shading, TriangleSource};
use serde::Serialize;
use std::path::PathBuf;

/// Which engine renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// The kernel on the behavioural model.
    Model,
    /// The kernel on the RTL (model TinyRISC driving the RTL module).
    Rtl,
    /// Both, compared cycle by cycle.
    Both,
    /// The scene crate's f64 renderer only.
    Reference,
}

/// Everything that can go wrong, as values.
#[derive(Debug, thiserror::Error)]
pub enum KernelError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("setup: {0}")]
    Setup(#[from] SetupError),
    #[error("kernel does not assemble (a bug in kernels::gen): {0}")]
    Asm(String),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("the kernel did not halt within {0} cycles (raise --max-cycles)")]
    CycleLimit(u64),
    #[error("{0}")]
    Unsupported(String),
    #[error("{0}")]
    NotAvailable(String),
    /// Stopped by the progress hook (Ctrl-C) after this many cycles; waves are closed.
    #[error("interrupted after {0} cycles")]
    Interrupted(u64),
    /// `--engine both`: the model and the RTL disagree.
    #[error("model and RTL differ: {0}")]
    Mismatch(String),
    /// An engine outside this crate failed (the RTL).
    #[error("{0}")]
    Engine(String),
}

/// Options of [`render`].
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub engine: Engine,
    pub strategy: Strategy,
    /// Image size (default: the scene's viewport, else 1024×1024, as the reference).
    pub size: Option<(u32, u32)>,
    pub projection: Projection,
    /// Gouraud (the kernel's) or flat; Phong needs per-pixel lighting the kernel lacks.
    pub shading: Shading,
    pub background: [u8; 3],
    /// VCD of the model run (architecture.md §6 names).
    pub vcd: Option<PathBuf>,
    pub max_cycles: u64,
    pub setup: SetupOptions,
    /// Span-loop unrolling: iterations between awake checks (1 or 2; 2 saves ~3 of 38
    /// cycles per iteration and costs up to one extra iteration per row).
    pub unroll: u32,
    /// Iterations between awake checks in batches with long spans (0: always `unroll`;
    /// default 4, docs/kernels.md §5).
    pub unroll_long: u32,
    /// When finished cells get their next row.
    pub refill: gen::Refill,
    /// Word address of the scene data (default: after the kernel image).
    pub data_base: Option<u32>,
    /// Clocks for the fps / triangles-per-second figures.
    pub clocks_mhz: Vec<f64>,
    /// Also render with the reference and report the error against it.
    pub compare: bool,
    /// Attribute cycles to program regions (labels) by sampling the pc every cycle.
    pub profile: bool,
    /// Allow kernel variants known to be incorrect (for measurements only).
    pub allow_experimental: bool,
    /// Order the triangles of each window of [`SORT_WINDOW`] by shape (rows per half, area)
    /// before packing, so that the 64 cells of a batch, which advance row by row together,
    /// have spans of similar length. Host work per triangle, O(n log n); off = the
    /// source's order (it rejected sorting as too costly for its host).
    pub sort: bool,
    /// Sub-pixel bits S of the snapping grid (default: the largest safe for the size,
    /// `format::check_subpixel_bits`). The fraction bits F are `setup.frac_bits`.
    pub subpixel_bits: Option<u32>,
    /// S of the reference the error is measured against (default: the kernel's S, so the
    /// coverage is exactly comparable; `kernels::accuracy` uses the finest safe S).
    pub reference_subpixel_bits: Option<u32>,
    /// Lights and material (default: `Lighting::default_for` the camera); the shading
    /// mode is `shading`'s.
    pub lighting: Option<Lighting>,
    /// Run the general kernel even where the scene analysis (`kernels::specialise`) would
    /// switch parts off (`--full-kernel`).
    pub full_kernel: bool,
    /// Send every batch with the host's edge setup (`--host-setup`), instead of letting the
    /// cells compute the edges from the vertices (docs/kernels.md §3.1). Same image.
    pub host_setup: bool,
    /// Batches per kernel run ([`CHUNK_BATCHES`]); a scene with more renders in chunks,
    /// the Z-buffer kept between them; at least 2.
    pub chunk_batches: usize,
}

/// Triangles sorted together (bounds host memory for huge meshes).
pub const SORT_WINDOW: usize = 16384;

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            engine: Engine::Model,
            strategy: Strategy::S2,
            size: None,
            projection: Projection::orthographic(scene::View::Front),
            shading: Shading::Gouraud,
            background: [0, 0, 0],
            vcd: None,
            max_cycles: 4_000_000_000,
            setup: SetupOptions::default(),
            unroll: 2,
            unroll_long: 4,
            refill: gen::Refill::Sync,
            data_base: None,
            clocks_mhz: vec![450.0, 100.0],
            compare: true,
            profile: false,
            allow_experimental: false,
            sort: true,
            subpixel_bits: None,
            reference_subpixel_bits: None,
            full_kernel: false,
            lighting: None,
            chunk_batches: CHUNK_BATCHES,
            host_setup: false,
        }
    }
}

/// Speed at one clock.
#[derive(Clone, Debug, Serialize)]
pub struct Speed {
    pub clock_mhz: f64,
    pub fps: f64,
    pub triangles_per_s: f64,
    /// Same figures without the Z-buffer clear (the source's numbers exclude it).
    pub fps_no_clear: f64,
    pub triangles_per_s_no_clear: f64,
}

/// The error of an image against the reference.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ImageError {
    /// Over all pixels and channels (∞ when identical).
    pub psnr_db: f64,
    pub max_abs_error: u32,
    pub pixels_differing: u64,
    pub pixels_differing_pct: f64,
    /// Pixels that differ, as a share of the pixels either image covers.
    pub covered_differing_pct: f64,
    /// Pixels covered in one image and not in the other.
    pub coverage_mismatches: u64,
    pub reference_fragments: u64,
    /// Depth error in kernel depth units (`16 + d·32735`) over the pixels both cover.
    pub depth_max_error: f64,
    pub depth_mean_error: f64,
    /// Max abs error per channel R, G, B.
    pub max_abs_error_rgb: [u32; 3],
}

/// What a kernel run measured.
#[derive(Clone, Debug, Default, Serialize)]
pub struct KernelStats {
    pub cycles: u64,
    /// Cycles of the Z-buffer clear (`zclr`: W·H/2), included in `cycles`.
    pub clear_cycles: u64,
    pub pieces: u64,
    pub batches: u64,
    /// Batches whose edges the host set up (host mode: `--host-setup`, or a piece the
    /// cells cannot set up); the others the cells set up (docs/kernels.md §3.1).
    pub batches_host_setup: u64,
    /// Batches whose attribute planes the cells set up (`--cell-planes`, docs/kernels.md
    /// §3.3); the host set up the others' planes.
    pub batches_cell_planes: u64,
    /// Kernel runs: 1, or more for scenes of over [`CHUNK_BATCHES`] batches.
    pub chunks: u64,
    /// Fragments sent to the Z-buffer and on screen (= the reference's fragment count).
    pub fragments: u64,
    pub fragments_per_cycle: f64,
    /// ... over the cycles without the clear.
    pub fragments_per_cycle_no_clear: f64,
    pub cycles_per_triangle: f64,
    pub z_requests: [u64; 2],
    pub z_writes: [u64; 2],
    pub z_conflicts: u64,
    pub z_clipped: u64,
    /// Requests per port-cycle (2 per cycle at most), without the clear.
    pub z_port_utilisation: f64,
    pub cell_cycles_executed: u64,
    pub cell_cycles_predicated_off: u64,
    pub cell_cycles_idle: u64,
    pub cell_cycles_sleeping: u64,
    pub overflow_events: u64,
    pub contexts_row: usize,
    pub contexts_col: usize,
    pub program_words: u32,
    pub dma_words: u64,
    pub stalls_fb_interlock: u64,
    pub stalls_dma: u64,
    pub stalls_drain: u64,
    pub speed: Vec<Speed>,
    /// Cycles per program region (with `profile`).
    pub profile: Vec<(String, u64)>,
}

/// The report of `morpho render` (`--json`).
#[derive(Clone, Debug, Serialize)]
pub struct RenderReport {
    pub scene: String,
    pub engine: Engine,
    pub strategy: Strategy,
    pub width: u32,
    pub height: u32,
    pub subpixel_bits: u32,
    /// Interpolation fraction bits F.
    pub frac_bits: u32,
    pub triangles: u64,
    pub triangles_rasterized: u64,
    pub kernel: Option<KernelStats>,
    pub error: Option<ImageError>,
    /// Reference render time on the host, for scale.
    pub reference_seconds: Option<f64>,
    /// The scene-specialised kernel's switches (kernel engines only).
    pub specialisation: Option<crate::specialise::Specialisation>,
    /// How triangle halves were cut into pieces (tiles, docs/kernels.md §3.2; kernel
    /// engines only).
    pub setup: Option<SetupOptions>,
}

/// The images and the report.
pub struct RenderOutput {
    pub report: RenderReport,
    /// The engine's image (the reference's for `--engine reference`).
    pub framebuffer: Framebuffer,
    pub reference: Option<Framebuffer>,
    /// The kernel's Z-buffer depths (kernel units), row-major.
    pub depth: Option<Vec<u16>>,
}

/// The viewport limit of the kernel engines (the Z-buffer of the model and the RTL).
pub fn check_viewport(w: u32, h: u32) -> Result<(), KernelError> {
    if w == 0 || h == 0 {
        return Err(KernelError::Unsupported(format!(
            "viewport {w}x{h} is empty: width and height must be 1..={MAX_VIEWPORT}"
        )));
    }
    if w > MAX_VIEWPORT || h > MAX_VIEWPORT {
        return Err(KernelError::Unsupported(format!(
            "viewport {w}x{h} is larger than the hardware supports: the Z-buffer is at most \
             {MAX_VIEWPORT}x{MAX_VIEWPORT} (width and height 1..={MAX_VIEWPORT})"
        )));
    }
    Ok(())
}

/// Camera and lighting exactly as `scene::render_scene` chooses them.
fn camera_and_lighting(
    spec: &str,
    o: &RenderOptions,
) -> Result<(scene::SceneStream, Camera, Lighting), KernelError> {
    let stream = scene::open_scene(spec)?;
    let camera = Camera::for_scene(
        &o.projection,
        &stream.bounds,
        stream.viewport.as_ref(),
        o.size,
        0.05,
    )?;
    let mut lighting = o
        .lighting
        .clone()
        .unwrap_or_else(|| Lighting::default_for(&camera));
    lighting.shading = o.shading;
    Ok((stream, camera, lighting))
}

/// Span widths of a piece at its first and last row.
fn piece_widths(p: &Piece) -> (i64, i64, i64) {
    let rows = p.rows();
    let width = |n: i64| {
        let (l, r) = p.bounds(n);
        (r.min(p.xhi as i64) - l.max(p.xlo as i64)).max(0)
    };
    (rows, width(1), width(rows.max(1)))
}

/// The sort key of a triangle: per half, its rows and its first and last span widths (a
/// batch lasts as many row steps as its tallest piece, and each row step as long as its
/// widest span), quantised so that near-equal shapes share a key.
type ShapeKey = [i64; 6];
fn shape_key(pieces: &[(Half, Piece)], strategy: Strategy) -> ShapeKey {
    let half = |h: Half| {
        pieces
            .iter()
            .filter(|p| p.0 == h)
            .map(|p| piece_widths(&p.1))
            .max()
            .unwrap_or((0, 0, 0))
    };
    // Coarse buckets: relative steps of about 12 %.
    let q = |v: i64| {
        if v < 8 {
            v
        } else {
            8 + (8.0 * (v as f64 / 8.0).log2()).round() as i64
        }
    };
    if let [(_, p)] = pieces {
        // A lone piece (a tile): exact sizes, so that the 64 consecutive tiles a batch
        // takes differ as little as possible. Either half: the packer places it anywhere.
        let (r, a, b) = piece_widths(p);
        return [r, a.max(b), a.min(b), 0, 0, 0];
    }
    let (a, b) = (half(Half::First), half(Half::Second));
    let ka = [q(a.0), q(a.1), q(a.2)];
    let kb = [q(b.0), q(b.1), q(b.2)];
    match strategy {
        // S2 runs all first halves, then all second halves: match both, first half first.
        Strategy::S2 => [ka[0], ka[1], ka[2], kb[0], kb[1], kb[2]],
        // S1 runs both halves side by side: the taller one decides.
        Strategy::S1 => {
            let (x, y) = if ka >= kb { (ka, kb) } else { (kb, ka) };
            [x[0], x[1], x[2], y[0], y[1], y[2]]
        }
    }
}

/// Render `spec` with `opts` (the model or the reference; the RTL engines need the
/// testbench crate's [`render_with`] factory, as `morpho render` does).
pub fn render(spec: &str, opts: &RenderOptions) -> Result<RenderOutput, KernelError> {
    if matches!(opts.engine, Engine::Rtl | Engine::Both) {
        return Err(KernelError::NotAvailable(
            "engine rtl/both: the RTL is driven by the testbench crate (morpho render, \
             testbench::render_rtl); kernels::render runs the model or the reference"
                .into(),
        ));
    }
    render_with(
        spec,
        opts,
        &mut |s| Ok(Box::new(ModelEngine::new(s)?)),
        &mut |_, _, _| true,
    )
}

/// Render `spec` with `opts`, the kernel on the engine `factory` builds (called once, at
/// the first chunk), `progress` polled every [`POLL_CYCLES`] cycles.
pub fn render_with(
    spec: &str,
    opts: &RenderOptions,
    factory: &mut EngineFactory,
    progress: &mut RenderPoll,
) -> Result<RenderOutput, KernelError> {
    if opts.shading == Shading::Phong && opts.engine != Engine::Reference {
        return Err(KernelError::Unsupported(
            "the kernel shades per vertex (Gouraud or flat); Phong needs per-pixel lighting".into(),
        ));
    }
    if let Some((w, h)) = opts.size {
        check_viewport(w, h)?;
    }
    let (mut stream, camera, lighting) = camera_and_lighting(spec, opts)?;
    let (w, h) = (camera.width(), camera.height());
    if opts.engine != Engine::Reference {
        check_viewport(w, h)?;
    }
    let bits =
        format::check_subpixel_bits(opts.subpixel_bits, w, h).map_err(KernelError::Unsupported)?;
    let ref_bits =
        format::check_subpixel_bits(Some(opts.reference_subpixel_bits.unwrap_or(bits)), w, h)
            .map_err(KernelError::Unsupported)?;
    format::check_frac_bits(opts.setup.frac_bits).map_err(KernelError::Unsupported)?;
    let sopts = SceneOptions {
        subpixel_bits: bits,
        background: opts.background,
        ..SceneOptions::default()
    };
    let reference = |want: bool| -> Result<Option<(Framebuffer, RenderStats)>, KernelError> {
        if !want {
            return Ok(None);
        }
        let settings = RenderSettings {
            projection: opts.projection,
            size: Some((w, h)),
            shading: opts.shading,
            lighting: Some(lighting.clone()),
            options: SceneOptions {
                subpixel_bits: ref_bits,
                ..sopts
            },
            ..RenderSettings::default()
        };
        let out = scene::render_scene(spec, &settings)?;
        Ok(Some((out.framebuffer, out.stats)))
    };
    if opts.engine == Engine::Reference {
        let (fb, stats) = reference(true)?.expect("reference");
        return Ok(RenderOutput {
            report: RenderReport {
                scene: spec.to_string(),
                engine: Engine::Reference,
                strategy: opts.strategy,
                width: w,
                height: h,
                subpixel_bits: ref_bits,
                frac_bits: opts.setup.frac_bits,
                triangles: stats.triangles_in,
                triangles_rasterized: stats.triangles_rasterized,
                kernel: None,
                error: None,
                reference_seconds: Some(stats.render_seconds),
                specialisation: None,
                setup: None,
            },
            framebuffer: fb,
            reference: None,
            depth: None,
        });
    }
    // Host side: project, light, snap (scene crate), set up pieces, pack batches, and run
    // the kernel on every CHUNK_BATCHES batches (bounded memory for any scene size).
    let renderer = Renderer::new(&camera, &lighting, sopts)?;
    let mut packer = Packer::new(opts.strategy);
    let mut rstats = RenderStats::default();
    let mut tris = Vec::new();
    let mut screen = Vec::new();
    let mut chunks = Chunker {
        opts,
        w,
        h,
        factory,
        engine: None,
        kernel: None,
        chunks: 0,
        batches: 0,
        host_batches: 0,
        planes_batches: 0,
        bits,
        triangles: 0,
        poll: progress,
        analysis: crate::specialise::Analysis::default(),
        specialisation: None,
    };
    let chunk_batches = opts.chunk_batches.max(2);
    // (shape key, pieces) of the current sort window.
    let mut window: Vec<(ShapeKey, Vec<(Half, Piece)>)> = Vec::new();
    let flush = |window: &mut Vec<(ShapeKey, Vec<(Half, Piece)>)>,
                 packer: &mut Packer,
                 chunks: &mut Chunker,
                 triangles: u64|
     -> Result<(), KernelError> {
        if opts.sort {
            window.sort_by_key(|w| w.0);
        }
        for (_, p) in window.drain(..) {
            packer.add(&p);
            if packer.batches.len() >= chunk_batches {
                chunks.triangles = triangles;
                chunks.run(&std::mem::take(&mut packer.batches), false)?;
            }
        }
        Ok(())
    };
    loop {
        tris.clear();
        if stream.next_batch(4096, &mut tris)? == 0 {
            break;
        }
        for t in &tris {
            rstats.triangles_in += 1;
            screen.clear();
            renderer.prepare(t, &mut screen, &mut rstats);
            for st in &screen {
                rstats.triangles_rasterized += 1;
                let pieces = setup_triangle(st, w, h, &opts.setup)?;
                chunks.analysis.add(&pieces);
                let firsts = pieces.iter().filter(|p| p.0 == Half::First).count();
                if firsts <= 1 && pieces.len() - firsts <= 1 {
                    window.push((shape_key(&pieces, opts.strategy), pieces));
                } else {
                    // A triangle cut into tiles: each tile is sorted (and so batched)
                    // with tiles of its own shape, so the 64 cells, which advance row
                    // by row together, get spans of equal length (docs/kernels.md §6).
                    for p in pieces {
                        let one = vec![p];
                        window.push((shape_key(&one, opts.strategy), one));
                    }
                }
                if window.len() >= SORT_WINDOW {
                    flush(&mut window, &mut packer, &mut chunks, rstats.triangles_in)?;
                }
            }
        }
    }
    flush(&mut window, &mut packer, &mut chunks, rstats.triangles_in)?;
    let (last, pieces) = packer.finish();
    chunks.triangles = rstats.triangles_in;
    if !last.is_empty() || chunks.chunks == 0 {
        chunks.run(&last, true)?;
    }
    drop(last);
    let (n_chunks, n_batches, n_host) = (chunks.chunks, chunks.batches, chunks.host_batches);
    let n_planes = chunks.planes_batches;
    let specialisation = chunks
        .specialisation
        .take()
        .expect("specialisation decided by the first chunk");
    let kernel = chunks
        .kernel
        .take()
        .expect("kernel built by the first chunk");
    let out = chunks
        .engine
        .as_mut()
        .expect("engine started by the first chunk")
        .finish()?;
    let (depth, colours) = (out.depth, out.colour);

    // The Z-buffer read back.
    let mut fb = Framebuffer::new(w, h, opts.background)?;
    for (i, c) in colours.iter().enumerate() {
        fb.color[3 * i..3 * i + 3].copy_from_slice(&format::unbias_colour(*c));
    }
    for (d, z) in fb.depth.iter_mut().zip(&depth) {
        *d = if *z == 0 {
            0.0
        } else {
            (*z as f64 - format::DEPTH_OFFSET) / format::DEPTH_SCALE
        };
    }

    let mut stats = kernel_stats(
        &out.run,
        &kernel,
        pieces,
        n_batches,
        w,
        h,
        rstats.triangles_in,
        opts,
    );
    stats.profile = out.profile;
    stats.chunks = n_chunks;
    stats.batches_host_setup = n_host;
    stats.batches_cell_planes = n_planes;
    let reference = reference(opts.compare)?;
    let error = reference.as_ref().map(|(r, s)| compare(&fb, &depth, r, s));
    Ok(RenderOutput {
        report: RenderReport {
            scene: spec.to_string(),
            engine: opts.engine,
            strategy: opts.strategy,
            width: w,
            height: h,
            subpixel_bits: bits,
            frac_bits: opts.setup.frac_bits,
            triangles: rstats.triangles_in,
            triangles_rasterized: rstats.triangles_rasterized,
            kernel: Some(stats),
            error,
            reference_seconds: reference.as_ref().map(|r| r.1.render_seconds),
            specialisation: Some(specialisation),
            setup: Some(opts.setup),
        },
        framebuffer: fb,
        reference: reference.map(|r| r.0),
        depth: Some(depth),
    })
}

/// Batches per kernel run: a scene with more is rendered in chunks of this many, the
/// Z-buffer kept between them (docs/kernels.md §7). 2048 batches are 2.4 Mi words (9 MiB)
/// of external memory, and about 64 K triangles (S2).
pub const CHUNK_BATCHES: usize = 2048;

/// Cycles between two calls of an engine's poll hook (progress, Ctrl-C).
pub const POLL_CYCLES: u64 = 1 << 14;

/// The largest viewport: the Z-buffer (model and RTL) is at most this wide and high.
pub const MAX_VIEWPORT: u32 = model::sim::ModuleConfig::MAX_Z_SIDE;

/// What an engine is given to run the kernel: the machine configuration (Z-buffer size,
/// frame-buffer depth, memory words), the kernel image (program and contexts; the scene
/// data is passed per chunk) and the run options.
pub struct EngineSetup {
    pub cfg: Config,
    pub kernel: gen::KernelSource,
    /// VCD of the whole run (all chunks), architecture.md §6 names.
    pub vcd: Option<PathBuf>,
    /// Attribute cycles to program labels (the model only).
    pub profile: bool,
}

/// An engine's result over all chunks.
pub struct EngineOutput {
    /// Cycles and counters summed over the chunks (outcome of the last).
    pub run: RunReport,
    /// The Z-buffer, row-major: depths (kernel units) and colours (biased, as stored).
    pub depth: Vec<u16>,
    pub colour: Vec<u32>,
    /// Cycles per program region (with `profile`).
    pub profile: Vec<(String, u64)>,
}

/// The poll hook an engine calls every [`POLL_CYCLES`] cycles (the model; the slower RTL
/// more often) with its name and the
/// cycles run so far (all chunks); `false` asks it to stop ([`KernelError::Interrupted`]).
pub type Poll<'a> = dyn FnMut(&str, u64) -> bool + 'a;

/// A machine that runs the kernel: the model here, the RTL in the testbench crate.
pub trait KernelEngine {
    /// Runs the kernel once, to its halt, on `data` (header and batches) written at the
    /// kernel's data base; the Z-buffer and the cycle count carry over from the previous
    /// chunk. Stops with [`KernelError::Interrupted`] (waves closed) when `poll` says so.
    /// Returns the cycles run so far, or [`KernelError::CycleLimit`] at the cycle limit.
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError>;
    /// Closes the waves and returns the summed counters and the Z-buffer.
    fn finish(&mut self) -> Result<EngineOutput, KernelError>;
}

/// Builds the engine once the first chunk is known.
pub type EngineFactory<'a> =
    dyn FnMut(&EngineSetup) -> Result<Box<dyn KernelEngine>, KernelError> + 'a;

/// The progress hook of [`render_with`]: engine name, cycles so far, triangles read so
/// far; `false` stops the render.
pub type RenderPoll<'a> = dyn FnMut(&str, u64, u64) -> bool + 'a;

struct Chunker<'a, 'b, 'c> {
    opts: &'a RenderOptions,
    w: u32,
    h: u32,
    factory: &'b mut EngineFactory<'c>,
    engine: Option<Box<dyn KernelEngine>>,
    kernel: Option<gen::KernelSource>,
    chunks: u64,
    batches: u64,
    host_batches: u64,
    /// Batches whose attribute planes the cells set up (docs/kernels.md §3.3).
    planes_batches: u64,
    /// Sub-pixel bits S (the in-cell setup computes in grid units).
    bits: u32,
    triangles: u64,
    poll: &'b mut RenderPoll<'c>,
    /// The scene's pieces so far (`kernels::specialise`), fed as they are set up.
    analysis: crate::specialise::Analysis,
    /// Decided with the kernel, at the first chunk.
    specialisation: Option<crate::specialise::Specialisation>,
}

impl Chunker<'_, '_, '_> {
    /// One kernel run over `batches` (`last`: no more follow).
    fn run(&mut self, batches: &[Box<pack::Batch>], last: bool) -> Result<(), KernelError> {
        let opts = self.opts;
        // The last call can overshoot CHUNK_BATCHES (the packer's open batches): split.
        // Batches are independent (every piece is complete in its FB record), so any
        // split point is fine.
        let step = opts.chunk_batches.max(2) + 64;
        // More than one kernel run: this call is split, or more calls follow.
        let chunked = !last || batches.len() > step;
        if self.engine.is_none() {
            // A scene of one chunk gets the plain kernel (cycles as without chunking),
            // specialised to the scene (all its pieces are known by now). A chunked scene
            // gets the general re-entrant kernel: it is built before the later chunks'
            // pieces are known (docs/kernels.md §10).
            let general = gen::KernelParams {
                data_base: 0,
                unroll: opts.unroll,
                unroll_long: opts.unroll_long,
                refill: opts.refill,
                frac_bits: opts.setup.frac_bits,
                subpixel_bits: self.bits,
                reentrant: chunked,
                cell_planes: opts.setup.cell_planes,
                ..gen::KernelParams::default()
            };
            let params = if opts.full_kernel || chunked {
                general
            } else {
                self.analysis.params(&general)
            };
            let kernel =
                gen::build(opts.data_base, &params).map_err(|e| KernelError::Asm(e.to_string()))?;
            let g = if params == general {
                kernel.clone()
            } else {
                gen::build(opts.data_base, &general).map_err(|e| KernelError::Asm(e.to_string()))?
            };
            self.specialisation = Some(crate::specialise::Specialisation {
                specialised: !params.is_general(),
                interpolate: params.interpolate,
                features: if params.is_general() {
                    Vec::new()
                } else {
                    self.analysis.features()
                },
                general_contexts: g.contexts_used,
                general_program_words: g.image.segments.first().map_or(0, |s| s.words.len() as u32),
            });
            let words = |n: usize| {
                kernel.data_base as u64 + (HEADER_WORDS + n as u32 * gen::BATCH_WORDS) as u64
            };
            // Every run's data is at most `step` batches.
            let data_end = words(if last { batches.len().min(step) } else { step });
            if data_end > 1 << 28 {
                return Err(KernelError::Unsupported(format!(
                    "scene data needs {data_end} words of external memory (the model has at most 256 Mi)"
                )));
            }
            let cfg = Config {
                z_width: self.w,
                z_height: self.h,
                mem_words: (data_end as usize).next_power_of_two().max(1 << 20),
                max_cycles: opts.max_cycles,
                fb_depth: crate::gen::FB_DEPTH,
                ..Config::default()
            };
            let setup = EngineSetup {
                cfg,
                kernel,
                vcd: opts.vcd.clone(),
                profile: opts.profile,
            };
            self.engine = Some((self.factory)(&setup)?);
            self.kernel = Some(setup.kernel);
        }
        let clear = format::clear_word(opts.background);
        let triangles = self.triangles;
        let poll = &mut *self.poll;
        let engine = self.engine.as_mut().expect("engine");
        // An empty scene is one run on no batches: the kernel still clears the Z-buffer to
        // the background (`chunks` of an empty slice would run nothing).
        let empty = batches.is_empty().then_some(batches);
        for part in batches.chunks(step).chain(empty) {
            let (mut data, host, planes) =
                pack::data_words(part, clear, opts.host_setup, opts.setup.cell_planes);
            self.host_batches += host;
            self.planes_batches += planes;
            data[2] = (self.chunks > 0) as u32;
            engine.run_chunk(&data, &mut |name: &str, c: u64| poll(name, c, triangles))?;
            self.chunks += 1;
            self.batches += part.len() as u64;
        }
        Ok(())
    }
}

/// Adds one chunk's TinyRISC counters (the TinyRISC restarts per chunk).
pub fn add_risc_counters(sum: &mut RiscCounters, c: &RiscCounters) {
    let RiscCounters {
        instructions,
        morpho_instructions,
        taken_branches,
        loads,
        stores,
        stalls,
    } = c;
    sum.instructions += instructions;
    sum.morpho_instructions += morpho_instructions;
    sum.taken_branches += taken_branches;
    sum.loads += loads;
    sum.stores += stores;
    let s = &mut sum.stalls;
    s.branch += stalls.branch;
    s.load_use += stalls.load_use;
    s.two_cycle += stalls.two_cycle;
    s.dma_busy += stalls.dma_busy;
    s.fb_interlock += stalls.fb_interlock;
    s.array_drain += stalls.array_drain;
    s.zclr += stalls.zclr;
}

/// Program labels by address and the cycles counted at each.
type Profile = (Vec<(u32, String)>, Vec<u64>);

/// The kernel on the behavioural model.
pub struct ModelEngine {
    m: Machine,
    entry: u32,
    data_base: u32,
    max_cycles: u64,
    /// TinyRISC counters of the finished chunks.
    risc: RiscCounters,
    /// With profiling: labels by address and cycles per label.
    labels: Option<Profile>,
}

impl ModelEngine {
    pub fn new(setup: &EngineSetup) -> Result<Self, KernelError> {
        let mut m = Machine::with_image(&setup.cfg, &setup.kernel.image)?;
        if let Some(p) = &setup.vcd {
            if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                let _ = std::fs::create_dir_all(dir);
            }
            m.open_vcd(p)?;
        }
        let labels = setup.profile.then(|| {
            let mut labels: Vec<(u32, String)> = setup
                .kernel
                .labels
                .iter()
                .filter(|(_, n)| !n.starts_with('_'))
                .cloned()
                .collect();
            labels.sort();
            let n = labels.len();
            (labels, vec![0u64; n])
        });
        Ok(ModelEngine {
            m,
            entry: setup.kernel.image.entry,
            data_base: setup.kernel.data_base,
            max_cycles: setup.cfg.max_cycles,
            risc: RiscCounters::default(),
            labels,
        })
    }

    fn steps(&mut self, poll: &mut Poll) -> Result<(), KernelError> {
        while !self.m.halted() && self.m.cycle() < self.max_cycles {
            let stop = (self.m.cycle() + POLL_CYCLES).min(self.max_cycles);
            match &mut self.labels {
                None => self.m.advance(stop)?,
                Some((labels, counts)) => {
                    // Attribute each cycle to the label at or below the pc.
                    while self.m.cycle() < stop && !self.m.halted() {
                        let pc = self.m.risc().pc;
                        let i = labels.partition_point(|(a, _)| *a <= pc);
                        if i > 0 {
                            counts[i - 1] += 1;
                        }
                        self.m.step()?;
                    }
                }
            }
            if !poll("model", self.m.cycle()) {
                return Err(KernelError::Interrupted(self.m.cycle()));
            }
        }
        Ok(())
    }
}

impl KernelEngine for ModelEngine {
    fn run_chunk(&mut self, data: &[u32], poll: &mut Poll) -> Result<u64, KernelError> {
        if self.m.cycle() > 0 {
            // Re-enter the program; module state (Z-buffer included) and cycles carry on.
            add_risc_counters(&mut self.risc, self.m.risc().stats());
            self.m.risc_mut().reset(self.entry);
        }
        let mem = self.m.memory_mut();
        for (i, w) in data.iter().enumerate() {
            if !mem.set(self.data_base + i as u32, *w) {
                return Err(KernelError::Unsupported(format!(
                    "chunk of {} words at {:#x} does not fit the memory ({} words)",
                    data.len(),
                    self.data_base,
                    mem.len()
                )));
            }
        }
        let mut r = self.steps(poll);
        if r.is_ok() && !self.m.halted() {
            r = Err(KernelError::CycleLimit(self.m.cycle()));
        }
        if r.is_err() {
            // Leave a valid, closed VCD behind on every exit path.
            let _ = self.m.finish_vcd();
        }
        r.map(|()| self.m.cycle())
    }

    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        self.m.finish_vcd()?;
        let mut run = self.m.report(self.max_cycles);
        add_risc_counters(&mut run.counters.risc, &self.risc);
        let mut profile = Vec::new();
        if let Some((labels, counts)) = &self.labels {
            let mut by_name: std::collections::BTreeMap<String, u64> = Default::default();
            for ((_, n), c) in labels.iter().zip(counts) {
                // Fold the per-set copies (`row_0`, `row_1`) and generated labels together.
                let base = n
                    .trim_end_matches(|ch: char| ch.is_ascii_digit())
                    .trim_end_matches('_');
                *by_name.entry(base.to_string()).or_default() += c;
            }
            profile = by_name.into_iter().filter(|(_, c)| *c > 0).collect();
        }
        let zb = self.m.module().zbuf();
        Ok(EngineOutput {
            run,
            depth: zb.depths().to_vec(),
            colour: zb.colours().to_vec(),
            profile,
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn kernel_stats(
    run: &RunReport,
    kernel: &gen::KernelSource,
    pieces: u64,
    batches: u64,
    w: u32,
    h: u32,
    triangles: u64,
    opts: &RenderOptions,
) -> KernelStats {
    let m = &run.counters.module;
    let r = &run.counters.risc;
    let cycles = run.cycles;
    let clear = (w as u64 * h as u64).div_ceil(2);
    let z = &m.z;
    let fragments = z.requests[0] + z.requests[1]
        - z.conflicts[0]
        - z.conflicts[1]
        - z.clipped[0]
        - z.clipped[1];
    let busy = cycles.saturating_sub(clear).max(1);
    let speed = opts
        .clocks_mhz
        .iter()
        .map(|&mhz| {
            let secs = cycles as f64 / (mhz * 1e6);
            let secs_nc = busy as f64 / (mhz * 1e6);
            Speed {
                clock_mhz: mhz,
                fps: 1.0 / secs,
                triangles_per_s: triangles as f64 / secs,
                fps_no_clear: 1.0 / secs_nc,
                triangles_per_s_no_clear: triangles as f64 / secs_nc,
            }
        })
        .collect();
    KernelStats {
        cycles,
        clear_cycles: clear,
        pieces,
        batches,
        batches_host_setup: 0,
        batches_cell_planes: 0,
        chunks: 1,
        fragments,
        fragments_per_cycle: fragments as f64 / cycles.max(1) as f64,
        fragments_per_cycle_no_clear: fragments as f64 / busy as f64,
        cycles_per_triangle: busy as f64 / triangles.max(1) as f64,
        z_requests: z.requests,
        z_writes: z.writes,
        z_conflicts: z.conflicts[0] + z.conflicts[1],
        z_clipped: z.clipped[0] + z.clipped[1],
        z_port_utilisation: (z.requests[0] + z.requests[1]) as f64 / (2 * busy) as f64,
        cell_cycles_executed: m.cells.executed,
        cell_cycles_predicated_off: m.cells.predicated_off,
        cell_cycles_idle: m.cells.idle,
        cell_cycles_sleeping: m.cells.sleeping,
        overflow_events: m.cells.overflow16,
        contexts_row: kernel.contexts_used.0,
        contexts_col: kernel.contexts_used.1,
        program_words: kernel
            .image
            .segments
            .first()
            .map(|s| s.words.len() as u32)
            .unwrap_or(0),
        dma_words: m.dma.ldctx_words + m.dma.ldfb_words,
        stalls_fb_interlock: r.stalls.fb_interlock,
        stalls_dma: r.stalls.dma_busy,
        stalls_drain: r.stalls.array_drain,
        speed,
        profile: Vec::new(),
    }
}

/// Compare an image (with its kernel depths) against the reference.
pub fn compare(fb: &Framebuffer, depth: &[u16], r: &Framebuffer, rs: &RenderStats) -> ImageError {
    let n = (fb.width as usize) * (fb.height as usize);
    let (mut sq, mut maxe, mut differ, mut cover_mis, mut covered) = (0u64, 0u32, 0u64, 0u64, 0u64);
    let mut max_rgb = [0u32; 3];
    let (mut dmax, mut dsum, mut both) = (0f64, 0f64, 0u64);
    for i in 0..n {
        let (a, b) = (&fb.color[3 * i..3 * i + 3], &r.color[3 * i..3 * i + 3]);
        let mut d = false;
        for c in 0..3 {
            let e = (a[c] as i32 - b[c] as i32).unsigned_abs();
            sq += (e * e) as u64;
            maxe = maxe.max(e);
            max_rgb[c] = max_rgb[c].max(e);
            d |= e != 0;
        }
        differ += d as u64;
        let (ka, kb) = (depth.get(i).is_some_and(|&z| z > 0), r.depth[i] > 0.0);
        cover_mis += (ka != kb) as u64;
        covered += (ka || kb) as u64;
        if ka && kb {
            let e = (depth[i] as f64 - format::depth_value(r.depth[i])).abs();
            dmax = dmax.max(e);
            dsum += e;
            both += 1;
        }
    }
    let mse = sq as f64 / (3 * n.max(1)) as f64;
    ImageError {
        psnr_db: if mse == 0.0 {
            f64::INFINITY
        } else {
            10.0 * (255.0f64 * 255.0 / mse).log10()
        },
        max_abs_error: maxe,
        pixels_differing: differ,
        pixels_differing_pct: 100.0 * differ as f64 / n.max(1) as f64,
        covered_differing_pct: 100.0 * differ as f64 / covered.max(1) as f64,
        coverage_mismatches: cover_mis,
        reference_fragments: rs.fragments,
        depth_max_error: dmax,
        depth_mean_error: dsum / both.max(1) as f64,
        max_abs_error_rgb: max_rgb,
    }
}

impl RenderReport {
    /// Human-readable summary (what `morpho render` prints).
    pub fn summary(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {}x{} (1/{} px grid), {} triangles ({} on screen), engine {:?}, strategy {}",
            self.scene,
            self.width,
            self.height,
            1u32 << self.subpixel_bits,
            self.triangles,
            self.triangles_rasterized,
            self.engine,
            self.strategy.number()
        );
        if let Some(k) = &self.kernel {
            let chunks = if k.chunks > 1 {
                format!(" ({} kernel runs)", k.chunks)
            } else {
                String::new()
            };
            let tiles = match &self.setup {
                Some(o) if o.tile_rows > 0 => format!(
                    " (tiles {}x{}, at least {} cycles each)",
                    o.max_width, o.tile_rows, o.tile_work
                ),
                Some(_) => " (tiles off)".to_string(),
                None => String::new(),
            };
            let _ = writeln!(
                s,
                "cycles {} (Z clear {}), {} pieces{tiles} in {} batches{chunks}, {:.1} cycles/triangle",
                k.cycles, k.clear_cycles, k.pieces, k.batches, k.cycles_per_triangle
            );
            let _ = writeln!(
                s,
                "edge setup: {} batches in the cells, {} on the host; attribute planes: {} batches in the cells, {} on the host",
                k.batches - k.batches_host_setup,
                k.batches_host_setup,
                k.batches_cell_planes,
                k.batches - k.batches_cell_planes
            );
            for sp in &k.speed {
                let _ = writeln!(
                    s,
                    "  at {:.0} MHz: {:.1} fps, {:.0} triangles/s (without clear: {:.1} fps, {:.0} triangles/s)",
                    sp.clock_mhz, sp.fps, sp.triangles_per_s, sp.fps_no_clear, sp.triangles_per_s_no_clear
                );
            }
            let cc = (k.cell_cycles_executed
                + k.cell_cycles_predicated_off
                + k.cell_cycles_idle
                + k.cell_cycles_sleeping)
                .max(1) as f64;
            let _ = writeln!(
                s,
                "fragments {} ({:.3}/cycle, {:.3}/cycle without clear); Z ports: {}/{} requests, {:.1}% utilisation, {} conflicts, {} clipped",
                k.fragments,
                k.fragments_per_cycle,
                k.fragments_per_cycle_no_clear,
                k.z_requests[0],
                k.z_requests[1],
                100.0 * k.z_port_utilisation,
                k.z_conflicts,
                k.z_clipped
            );
            let _ = writeln!(
                s,
                "cell-cycles: executed {:.1}%, predicated-off {:.1}%, idle {:.1}%, sleeping {:.1}%; 16-bit overflows {}",
                100.0 * k.cell_cycles_executed as f64 / cc,
                100.0 * k.cell_cycles_predicated_off as f64 / cc,
                100.0 * k.cell_cycles_idle as f64 / cc,
                100.0 * k.cell_cycles_sleeping as f64 / cc,
                k.overflow_events
            );
            let _ = writeln!(
                s,
                "contexts: {} row + {} column; program {} words; DMA {} words; stalls: FB interlock {}, DMA {}, drain {}",
                k.contexts_row, k.contexts_col, k.program_words, k.dma_words, k.stalls_fb_interlock, k.stalls_dma, k.stalls_drain
            );
            if let Some(sp) = &self.specialisation {
                let _ = writeln!(
                    s,
                    "kernel: {} (general kernel: {} row + {} column contexts, {} program words); F = {}",
                    if sp.specialised {
                        format!("specialised: {}", sp.features.join("; "))
                    } else if k.chunks > 1 {
                        // Built at the first chunk, before the later pieces are known.
                        "general, re-entrant (chunked scene: not specialised)".to_string()
                    } else {
                        "general".to_string()
                    },
                    sp.general_contexts.0,
                    sp.general_contexts.1,
                    sp.general_program_words,
                    self.frac_bits
                );
            }
            if !k.profile.is_empty() {
                let parts: Vec<String> = k
                    .profile
                    .iter()
                    .map(|(n, c)| format!("{n} {:.1}%", 100.0 * *c as f64 / k.cycles.max(1) as f64))
                    .collect();
                let _ = writeln!(s, "profile: {}", parts.join(", "));
            }
        }
        if let Some(e) = &self.error {
            let _ = writeln!(
                s,
                "vs reference: PSNR {:.2} dB, max abs error {}, {} pixels differ ({:.3}% of all, {:.3}% of covered), {} coverage mismatches, reference fragments {}",
                e.psnr_db, e.max_abs_error, e.pixels_differing, e.pixels_differing_pct, e.covered_differing_pct, e.coverage_mismatches, e.reference_fragments
            );
        }
        if let Some(t) = self.reference_seconds {
            let _ = writeln!(s, "reference render on the host: {:.3} s", t);
        }
        s
    }
}

/// The kernel on the model for already prepared screen triangles, in the given order (no
/// shape sort, no reference): the machine loaded with the kernel and its data, not yet run,
/// the kernel source (for its labels) and the batches. For tests.
pub fn machine_for_triangles(
    tris: &[scene::render::ScreenTriangle],
    width: u32,
    height: u32,
    strategy: Strategy,
    setup: &SetupOptions,
    host_setup: bool,
) -> Result<(Machine, gen::KernelSource, Vec<Box<pack::Batch>>), KernelError> {
    let mut packer = Packer::new(strategy);
    for st in tris {
        packer.add(&setup_triangle(st, width, height, setup)?);
    }
    let (batches, _) = packer.finish();
    let params = gen::KernelParams {
        subpixel_bits: tris.first().map_or(4, |t| t.fixed.bits),
        frac_bits: setup.frac_bits,
        cell_planes: setup.cell_planes,
        ..gen::KernelParams::default()
    };
    let kernel = gen::build(None, &params).map_err(|e| KernelError::Asm(e.to_string()))?;
    let (data, _, _) = pack::data_words(
        &batches,
        format::clear_word([0, 0, 0]),
        host_setup,
        setup.cell_planes,
    );
    let mut image = kernel.image.clone();
    let data_end = kernel.data_base as usize + data.len();
    image.segments.push(Segment {
        addr: kernel.data_base,
        words: data,
    });
    let cfg = Config {
        z_width: width,
        z_height: height,
        mem_words: data_end.next_power_of_two().max(1 << 20),
        fb_depth: gen::FB_DEPTH,
        ..Config::default()
    };
    let m = Machine::with_image(&cfg, &image)?;
    Ok((m, kernel, batches))
}

/// [`machine_for_triangles`], run to the end: the Z-buffer's depths and colours.
pub fn render_triangles(
    tris: &[scene::render::ScreenTriangle],
    width: u32,
    height: u32,
    strategy: Strategy,
    host_setup: bool,
) -> Result<(Vec<u16>, Vec<u32>), KernelError> {
    let (mut m, _, _) = machine_for_triangles(
        tris,
        width,
        height,
        strategy,
        &SetupOptions::default(),
        host_setup,
    )?;
    let run = m.run(200_000_000)?;
    if run.outcome == Outcome::CycleLimit {
        return Err(KernelError::CycleLimit(run.cycles));
    }
    let zb = m.module().zbuf();
    Ok((zb.depths().to_vec(), zb.colours().to_vec()))
}
