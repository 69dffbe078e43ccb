//! `kernels::render`: a scene through the kernel on the model (or the reference renderer),
//! with the measurements of `morpho render` (docs/kernels.md §7). The pipeline is a chain
//! of stages, each a function of its own module that the studies, tests and bench call too:
//! scene → projected, lit, snapped triangles (`scene::RenderSettings::open`,
//! `Renderer::prepare_source`) → pieces and batches ([`crate::batch`]) → machine run
//! ([`crate::machine`]) → image and report ([`crate::report`]).

use crate::batch::{BatchOptions, Batcher};
pub use crate::engine::Engine;
use crate::engine::{EngineFactory, ModelEngine};
use crate::error::KernelError;
use crate::format;
use crate::machine::{KernelOptions, MachineOutput, MachinePlan, RenderPoll, RunOptions, Runner};
use crate::pack::Strategy;
use crate::report::{self, RenderReport};
use crate::setup::SetupOptions;
use scene::render::{Framebuffer, RenderOptions as SceneOptions, RenderStats, Renderer};
use scene::{Camera, Lighting, Projection, RenderSettings, SceneStream, Shading};
use std::time::Instant;

/// The front end's options: camera, lighting and the snapping grid.
#[derive(Clone, Debug)]
pub struct FrontOptions {
    /// Image size (default: the scene's viewport, else 1024×1024, as the reference).
    pub size: Option<(u32, u32)>,
    pub projection: Projection,
    /// Gouraud (the kernel's) or flat; Phong needs per-pixel lighting the kernel lacks.
    pub shading: Shading,
    /// Lights and material (default: `Lighting::default_for` the camera); the shading
    /// mode is `shading`'s.
    pub lighting: Option<Lighting>,
    pub background: [u8; 3],
    /// Sub-pixel bits S of the snapping grid (default: the largest safe for the size,
    /// `format::check_subpixel_bits`). The fraction bits F are `setup.frac_bits`.
    pub subpixel_bits: Option<u32>,
    /// Free border when fitting (fraction of the extent).
    pub margin: f64,
    /// Free camera, rotation, viewer-frame lights (docs/scene.md).
    pub view: scene::ViewSettings,
    /// Skip triangles that wind clockwise as seen by the viewer (host side, before setup).
    pub cull_backfaces: bool,
}

impl FrontOptions {
    /// The scene crate's settings for these options (the kernel's front end and the
    /// reference renderer of the studies open scenes alike).
    pub fn settings(&self) -> RenderSettings {
        RenderSettings {
            projection: self.projection,
            size: self.size,
            margin: self.margin,
            lighting: self.lighting.clone(),
            shading: self.shading,
            view: self.view.clone(),
            ..RenderSettings::default()
        }
    }
}

impl Default for FrontOptions {
    fn default() -> Self {
        FrontOptions {
            size: None,
            projection: Projection::orthographic(scene::View::Front),
            shading: Shading::Gouraud,
            lighting: None,
            background: [0, 0, 0],
            subpixel_bits: None,
            margin: RenderSettings::default().margin,
            view: scene::ViewSettings::default(),
            cull_backfaces: false,
        }
    }
}

/// The report's options: the comparison with the reference and the clocks.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// Also render with the reference and report the error against it.
    pub compare: bool,
    /// S of the reference the error is measured against (default: the kernel's S, so the
    /// coverage is exactly comparable; `kernels::studies::accuracy` uses the finest safe S).
    pub reference_subpixel_bits: Option<u32>,
    /// Clocks for the fps / triangles-per-second figures.
    pub clocks_mhz: Vec<f64>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            compare: true,
            reference_subpixel_bits: None,
            clocks_mhz: vec![450.0, 100.0],
        }
    }
}

/// Options of [`render`], by stage.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub engine: Engine,
    /// Scene → snapped triangles.
    pub front: FrontOptions,
    /// Triangles → pieces (tiles, F, cell planes).
    pub setup: SetupOptions,
    /// Pieces → batches → chunks.
    pub batch: BatchOptions,
    /// The kernel generated.
    pub kernel: KernelOptions,
    /// The machine run.
    pub run: RunOptions,
    /// The report.
    pub report: ReportOptions,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            engine: Engine::Model,
            front: FrontOptions::default(),
            setup: SetupOptions::default(),
            batch: BatchOptions {
                strategy: Strategy::S2,
                sort: true,
                chunk_batches: CHUNK_BATCHES,
                host_setup: false,
            },
            kernel: KernelOptions::default(),
            run: RunOptions::default(),
            report: ReportOptions::default(),
        }
    }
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

/// Render `spec` with `opts` (the model or the reference; the RTL engines need the
/// testbench crate's [`render_with`] factory, as `morpho render` does).
pub fn render(spec: &str, opts: &RenderOptions) -> Result<RenderOutput, KernelError> {
    if !matches!(opts.engine, Engine::Model | Engine::Reference) {
        return Err(KernelError::NotAvailable(
            "the RTL engines: the RTL is driven by the testbench crate (morpho render, \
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
/// the first chunk), `progress` polled every [`crate::engine::POLL_CYCLES`] cycles.
pub fn render_with(
    spec: &str,
    opts: &RenderOptions,
    factory: &mut EngineFactory,
    progress: &mut RenderPoll,
) -> Result<RenderOutput, KernelError> {
    let front = open_front(spec, opts)?;
    let stretch = front.camera.stretch();
    let mut out = match opts.engine {
        Engine::Reference => reference_only(spec, opts, front),
        _ => kernel_render(spec, opts, front, factory, progress),
    }?;
    out.report.warnings = warnings(&out, stretch);
    Ok(out)
}

/// What a user would not see from the numbers alone: an image with nothing drawn, a `.tri`
/// window stretched to a size of another aspect ratio.
fn warnings(out: &RenderOutput, stretch: f64) -> Vec<String> {
    let r = &out.report;
    let mut w = Vec::new();
    if !out.framebuffer.depth.iter().any(|d| *d > 0.0) {
        w.push(if r.triangles == 0 {
            "nothing was drawn: the scene has no triangles (a point cloud, or every face \
             skipped)"
                .to_string()
        } else {
            format!(
                "nothing was drawn: {} triangles read, {} on screen{}, none covering a pixel \
                 centre",
                r.triangles,
                r.triangles_rasterized,
                r.skipped.text()
            )
        });
    }
    if (stretch - 1.0).abs() > 1e-6 {
        w.push(format!(
            "the scene's .tri window is shown at {}x{}, another aspect ratio: the image is \
             stretched {stretch:.3}x vertically (--fit keeps the aspect ratio)",
            r.width, r.height
        ));
    }
    w
}

/// The kernel's render of an opened front end (the reference alongside when comparing).
fn kernel_render(
    spec: &str,
    opts: &RenderOptions,
    front: Front,
    factory: &mut EngineFactory,
    progress: &mut RenderPoll,
) -> Result<RenderOutput, KernelError> {
    let Front {
        mut stream,
        camera,
        lighting,
        size,
        bits,
        ref_bits,
    } = front;
    let renderer = Renderer::new(&camera, &lighting, scene_options(opts, bits))?;
    // The reference draws the same triangles as they are read: the scene is read once.
    let mut reference = match opts.report.compare {
        true => Some(Renderer::new(
            &camera,
            &lighting,
            scene_options(opts, ref_bits),
        )?),
        false => None,
    };
    // A machine with `ztie` gets the kernel and the records with order keys (§12).
    let kernel_opts = KernelOptions {
        order_keys: opts.run.arch.ztie,
        ..opts.kernel
    };
    let plan = MachinePlan {
        kernel: &kernel_opts,
        run: &opts.run,
        setup: opts.setup,
        batch: opts.batch,
        background: opts.front.background,
        size,
        bits,
    };
    let mut runner = Runner::new(plan, factory, progress);
    let mut batcher = Batcher::new(opts.batch, opts.setup, size);
    batcher.order_keys = opts.run.arch.ztie;
    let (mut rstats, mut ref_seconds) = (RenderStats::default(), 0.0);
    let fed = renderer.prepare_source(&mut stream, &mut rstats, |t, screen| {
        if let Some(r) = reference.as_mut() {
            let t0 = Instant::now();
            r.draw(t);
            ref_seconds += t0.elapsed().as_secs_f64();
        }
        runner.triangles += 1;
        for st in screen {
            batcher.add(st, &mut |b| runner.run(b))?;
        }
        Ok::<(), KernelError>(())
    });
    let mut pieces = 0;
    let ran = fed
        .and_then(|()| batcher.finish(&mut |b| runner.run(b)))
        .and_then(|(last, analysis)| {
            pieces = last.pieces;
            runner.finish(last.batches, &analysis)
        });
    // At the cycle limit: the image and counts as they stand, marked partial.
    let (machine, partial) = match ran {
        Err(KernelError::CycleLimit(c)) => match runner.partial() {
            Some(m) => (m?, Some(c)),
            None => return Err(KernelError::CycleLimit(c)),
        },
        r => (r?, None),
    };
    let reference = reference.map(|r| {
        let (fb, mut stats) = r.finish();
        stats.render_seconds = ref_seconds;
        (fb, stats)
    });
    let mut out = kernel_output(spec, opts, (size, bits), rstats, pieces, machine, reference)?;
    out.report.partial = partial.map(|cycles| report::Partial {
        cycle_limit: cycles,
        triangles_read: out.report.triangles,
    });
    Ok(out)
}

/// The front end, opened: the scene stream with its camera and lighting, the image size
/// and the sub-pixel bits of the kernel and of the reference.
struct Front {
    stream: SceneStream,
    camera: Camera,
    lighting: Lighting,
    size: (u32, u32),
    bits: u32,
    ref_bits: u32,
}

/// Checks the options against the kernel's limits and opens the scene (once per render).
fn open_front(spec: &str, opts: &RenderOptions) -> Result<Front, KernelError> {
    let f = &opts.front;
    if f.shading == Shading::Phong && opts.engine != Engine::Reference {
        return Err(KernelError::Unsupported(
            "the kernel shades per vertex (Gouraud or flat); Phong needs per-pixel lighting".into(),
        ));
    }
    if let Some((w, h)) = f.size {
        check_viewport(w, h)?;
    }
    let settings = f.settings();
    let scene::PreparedScene {
        stream,
        camera,
        lighting,
    } = settings.open(spec)?;
    let (w, h) = (camera.width(), camera.height());
    if opts.engine != Engine::Reference {
        check_viewport(w, h)?;
    }
    let bits =
        format::check_subpixel_bits(f.subpixel_bits, w, h).map_err(KernelError::Unsupported)?;
    let ref_bits = opts.report.reference_subpixel_bits.unwrap_or(bits);
    let ref_bits =
        format::check_subpixel_bits(Some(ref_bits), w, h).map_err(KernelError::Unsupported)?;
    format::check_frac_bits(opts.setup.frac_bits).map_err(KernelError::Unsupported)?;
    Ok(Front {
        stream,
        camera,
        lighting,
        size: (w, h),
        bits,
        ref_bits,
    })
}

/// The scene renderer's options at sub-pixel bits `bits`.
fn scene_options(opts: &RenderOptions, bits: u32) -> SceneOptions {
    SceneOptions {
        subpixel_bits: bits,
        background: opts.front.background,
        cull_backfaces: opts.front.cull_backfaces,
        ..SceneOptions::default()
    }
}

/// The report's common part (no kernel, no error).
fn base_report(
    spec: &str,
    opts: &RenderOptions,
    (w, h): (u32, u32),
    bits: u32,
    stats: &RenderStats,
) -> RenderReport {
    RenderReport {
        scene: spec.to_string(),
        engine: opts.engine,
        strategy: opts.batch.strategy,
        width: w,
        height: h,
        subpixel_bits: bits,
        frac_bits: opts.setup.frac_bits,
        triangles: stats.triangles_in,
        triangles_rasterized: stats.triangles_rasterized,
        kernel: None,
        error: None,
        reference_seconds: None,
        specialisation: None,
        setup: None,
        skipped: report::Skipped::of(stats),
        warnings: Vec::new(),
        partial: None,
    }
}

/// `--engine reference`: the reference renderer alone.
fn reference_only(
    spec: &str,
    opts: &RenderOptions,
    mut front: Front,
) -> Result<RenderOutput, KernelError> {
    let sopts = scene_options(opts, front.ref_bits);
    let (fb, stats) =
        scene::render::render(&mut front.stream, &front.camera, &front.lighting, sopts)?;
    Ok(RenderOutput {
        report: RenderReport {
            reference_seconds: Some(stats.render_seconds),
            ..base_report(spec, opts, front.size, front.ref_bits, &stats)
        },
        framebuffer: fb,
        reference: None,
        depth: None,
    })
}

/// The image and report of a kernel run, with the error against the reference if drawn.
fn kernel_output(
    spec: &str,
    opts: &RenderOptions,
    (size, bits): ((u32, u32), u32),
    rstats: RenderStats,
    pieces: u64,
    machine: MachineOutput,
    reference: Option<(Framebuffer, RenderStats)>,
) -> Result<RenderOutput, KernelError> {
    let (depth, colours) = (&machine.engine.depth, &machine.engine.colour);
    let fb = report::image_from_zbuffer(size, opts.front.background, depth, colours)?;
    let error = reference
        .as_ref()
        .map(|(r, s)| report::compare(&fb, depth, r, s));
    let stats = report::kernel_stats(
        &machine,
        pieces,
        size,
        rstats.triangles_in,
        &opts.report.clocks_mhz,
    );
    Ok(RenderOutput {
        report: RenderReport {
            kernel: Some(stats),
            error,
            reference_seconds: reference.as_ref().map(|r| r.1.render_seconds),
            specialisation: Some(machine.specialisation),
            setup: Some(opts.setup),
            ..base_report(spec, opts, size, bits, &rstats)
        },
        framebuffer: fb,
        reference: reference.map(|r| r.0),
        depth: Some(machine.engine.depth),
    })
}

/// Batches per kernel run: a scene with more is rendered in chunks of this many, the
/// Z-buffer kept between them (docs/kernels.md §7). 2048 batches are 2.4 Mi words (9 MiB)
/// of external memory, and about 64 K triangles (S2).
pub const CHUNK_BATCHES: usize = 2048;

/// The largest viewport: the Z-buffer (model and RTL) is at most this wide and high.
pub const MAX_VIEWPORT: u32 = model::sim::ModuleConfig::MAX_Z_SIDE;
