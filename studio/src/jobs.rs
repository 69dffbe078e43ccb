//! Render jobs: the kernel on the current scene in a worker thread, so that the server
//! never blocks; progress (cycles) as it runs, cancel through an `AtomicBool` polled by the
//! engine. For the RTL engines the model runs first and its cycle count gives the time the
//! RTL run will take, shown before it starts.

use crate::http::ApiError;
use crate::EngineProvider;
use kernels::engine::{EngineSetup, KernelEngine, ModelEngine};
use kernels::{Engine, KernelError, RenderOptions, Strategy};
use scene::{Lighting, Material, Projection, Shading};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// The page's render settings (every field optional; defaults as `morpho render`).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderParams {
    /// model (default), rtl, lockstep or reference.
    pub engine: Option<String>,
    /// 1 or 2 (default 2).
    pub strategy: Option<u32>,
    /// Image size (default: the canvas).
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// As `--projection` (default: front).
    pub projection: Option<String>,
    /// gouraud (default) or flat.
    pub shading: Option<String>,
    /// `default` (the scene light) or `unlit` (colours as set: ambient 1, no lights).
    pub lighting: Option<String>,
    /// The surface constants (`scene::Material`, shared by every vertex; the vertex colour
    /// is the reflectance): default ka = kd = ks = 1, shininess 20, no emission.
    pub material: Option<MaterialParams>,
    /// Global ambient with `lighting: default` (default 0.1).
    pub ambient: Option<f64>,
    pub full_kernel: bool,
    pub host_setup: bool,
    pub cell_planes: bool,
    pub subpixel_bits: Option<u32>,
    pub frac_bits: Option<u32>,
    pub max_cycles: Option<u64>,
}

/// `scene::Material`'s constants, each optional (default: the source's convention).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaterialParams {
    pub ka: Option<f64>,
    pub kd: Option<f64>,
    pub ks: Option<f64>,
    /// Phong exponent, 1..=200.
    pub shininess: Option<f64>,
    /// Emitted colour, RGB.
    pub emission: Option<[f64; 3]>,
}

impl MaterialParams {
    /// The material, checked as the scene crate checks a lighting.
    pub fn material(&self) -> Result<Material, ApiError> {
        let d = Material::default();
        let m = Material {
            emission: self.emission.unwrap_or(d.emission),
            ka: self.ka.unwrap_or(d.ka),
            kd: self.kd.unwrap_or(d.kd),
            ks: self.ks.unwrap_or(d.ks),
            specular_color: None,
            shininess: self.shininess.unwrap_or(d.shininess),
        };
        let l = Lighting {
            material: m,
            ..Lighting::unlit()
        };
        l.validate()
            .map_err(|e| ApiError::bad(format!("material: {e}")))?;
        Ok(m)
    }
}

/// Largest image the RTL engines render here (they run thousands of cycles per second).
pub const MAX_RTL_PIXELS: u32 = 128 * 128;
/// Measured speeds (README, docs/performance.md), for the time estimate.
const RTL_CYCLES_PER_S: f64 = 7_000.0;
const LOCKSTEP_CYCLES_PER_S: f64 = 3_000.0;

impl RenderParams {
    pub fn engine(&self) -> Result<Engine, ApiError> {
        Ok(match self.engine.as_deref().unwrap_or("model") {
            "model" => Engine::Model,
            "rtl" => Engine::Rtl,
            "lockstep" => Engine::Lockstep,
            "reference" => Engine::Reference,
            e => {
                return Err(ApiError::bad(format!(
                    "engine '{e}': model, rtl, lockstep or reference"
                )))
            }
        })
    }

    /// The kernel's options, as `morpho render` builds them from the same settings.
    pub fn options(&self, canvas: (u32, u32)) -> Result<RenderOptions, ApiError> {
        let mut o = RenderOptions::default();
        o.engine = self.engine()?;
        o.batch.strategy = match self.strategy.unwrap_or(2) {
            1 => Strategy::S1,
            2 => Strategy::S2,
            s => return Err(ApiError::bad(format!("strategy {s}: 1 or 2"))),
        };
        let size = (
            self.width.unwrap_or(canvas.0),
            self.height.unwrap_or(canvas.1),
        );
        kernels::render::check_viewport(size.0, size.1)
            .map_err(|e| ApiError::bad(e.to_string()))?;
        o.front.size = Some(size);
        if let Some(p) = &self.projection {
            o.front.projection = Projection::parse(p).map_err(|e| ApiError::bad(e.to_string()))?;
        }
        o.front.shading = match self.shading.as_deref().unwrap_or("gouraud") {
            "gouraud" => Shading::Gouraud,
            "flat" => Shading::Flat,
            s => return Err(ApiError::bad(format!("shading '{s}': gouraud or flat"))),
        };
        let material = match &self.material {
            Some(m) => m.material()?,
            None => Material::default(),
        };
        match self.lighting.as_deref().unwrap_or("default") {
            "default" => {
                if let Some(a) = self.ambient {
                    if !(a.is_finite() && a >= 0.0) {
                        return Err(ApiError::bad(format!("ambient {a}: finite and ≥ 0")));
                    }
                }
                o.front.view.ambient = self.ambient;
                o.front.view.material = Some(material);
            }
            "unlit" if self.ambient.is_some() => {
                return Err(ApiError::bad(
                    "ambient: `unlit` is ambient 1 and no lights; give `lighting: default`",
                ))
            }
            "unlit" => {
                o.front.lighting = Some(Lighting {
                    global_ambient: [1.0; 3],
                    lights: Vec::new(),
                    material,
                    shading: o.front.shading,
                    two_sided: false,
                })
            }
            l => return Err(ApiError::bad(format!("lighting '{l}': default or unlit"))),
        }
        o.kernel.full_kernel = self.full_kernel;
        o.batch.host_setup = self.host_setup;
        o.setup.cell_planes = self.cell_planes;
        if let Some(f) = self.frac_bits {
            kernels::format::check_frac_bits(f).map_err(ApiError::bad)?;
            o.setup.frac_bits = f;
        }
        kernels::format::check_subpixel_bits(self.subpixel_bits, size.0, size.1)
            .map_err(ApiError::bad)?;
        o.front.subpixel_bits = self.subpixel_bits;
        o.run.max_cycles = self.max_cycles.unwrap_or(200_000_000);
        if matches!(o.engine, Engine::Rtl | Engine::Lockstep) && size.0 * size.1 > MAX_RTL_PIXELS {
            return Err(ApiError::bad(format!(
                "the RTL engines render here up to {MAX_RTL_PIXELS} pixels (128x128): \
                 {}x{} would take too long; use `morpho render` for it",
                size.0, size.1
            )));
        }
        Ok(o)
    }
}

/// What a finished job produced.
pub struct JobResult {
    pub report: serde_json::Value,
    pub summary: String,
    /// PNGs by name: image, reference, diff, depth.
    pub pngs: BTreeMap<&'static str, Vec<u8>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    Estimating,
    Running,
    Done,
    Failed,
    Cancelled,
}

/// One render, shared between its thread and the requests that look at it.
pub struct Job {
    pub id: u64,
    pub engine: Engine,
    pub cancel: AtomicBool,
    pub cycles: AtomicU64,
    pub inner: Mutex<JobInner>,
}

pub struct JobInner {
    pub state: JobState,
    pub message: String,
    /// Seconds the RTL run is expected to take (from the model's cycle count).
    pub estimate_s: Option<f64>,
    pub estimate_cycles: Option<u64>,
    pub result: Option<JobResult>,
}

impl Job {
    /// The job's status as the API returns it.
    pub fn status(&self) -> serde_json::Value {
        let g = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        let images: Vec<String> = g
            .result
            .iter()
            .flat_map(|r| r.pngs.keys())
            .map(|k| format!("/api/render/{}/{k}.png", self.id))
            .collect();
        serde_json::json!({
            "id": self.id,
            "engine": self.engine,
            "state": g.state,
            "cycles": self.cycles.load(Ordering::Relaxed),
            "message": g.message,
            "estimate_s": g.estimate_s,
            "estimate_cycles": g.estimate_cycles,
            "images": images,
            "summary": g.result.as_ref().map(|r| r.summary.clone()),
            "report": g.result.as_ref().map(|r| r.report.clone()),
        })
    }

    fn set(&self, state: JobState, message: impl Into<String>) {
        let mut g = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        g.state = state;
        g.message = message.into();
    }
}

/// The render of `tri` (a `.tri` file the studio wrote) with `opts`, in a new thread.
pub fn spawn(
    id: u64,
    tri: PathBuf,
    opts: RenderOptions,
    provider: Option<Arc<dyn EngineProvider>>,
) -> Arc<Job> {
    let job = Arc::new(Job {
        id,
        engine: opts.engine,
        cancel: AtomicBool::new(false),
        cycles: AtomicU64::new(0),
        inner: Mutex::new(JobInner {
            state: JobState::Running,
            message: String::new(),
            estimate_s: None,
            estimate_cycles: None,
            result: None,
        }),
    });
    let j = job.clone();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run(&j, &tri, &opts, provider.as_deref())
        }));
        match r {
            Ok(Ok(result)) => {
                j.inner.lock().unwrap_or_else(|p| p.into_inner()).result = Some(result);
                j.set(JobState::Done, "");
            }
            Ok(Err(KernelError::Interrupted(c))) => {
                j.set(JobState::Cancelled, format!("cancelled after {c} cycles"))
            }
            Ok(Err(e)) => j.set(JobState::Failed, e.to_string()),
            Err(_) => j.set(JobState::Failed, "internal error (a bug in morpho studio)"),
        }
        let _ = std::fs::remove_file(&tri);
    });
    job
}

/// The model's cycle count first for the RTL engines (the estimate), then the render.
fn run(
    job: &Job,
    tri: &std::path::Path,
    opts: &RenderOptions,
    provider: Option<&dyn EngineProvider>,
) -> Result<JobResult, KernelError> {
    let spec = tri.to_string_lossy().into_owned();
    let speed = match opts.engine {
        Engine::Rtl => Some(RTL_CYCLES_PER_S),
        Engine::Lockstep => Some(LOCKSTEP_CYCLES_PER_S),
        _ => None,
    };
    if let Some(speed) = speed {
        job.set(JobState::Estimating, "running the model for the estimate");
        let mut model = opts.clone();
        model.engine = Engine::Model;
        model.report.compare = false;
        let out = render(job, &spec, &model, None)?;
        let cycles = out.report.kernel.as_ref().map_or(0, |k| k.cycles);
        {
            let mut g = job.inner.lock().unwrap_or_else(|p| p.into_inner());
            g.estimate_cycles = Some(cycles);
            g.estimate_s = Some(cycles as f64 / speed);
        }
        job.set(JobState::Running, "");
    }
    let out = render(job, &spec, opts, provider)?;
    results(out)
}

fn render(
    job: &Job,
    spec: &str,
    opts: &RenderOptions,
    provider: Option<&dyn EngineProvider>,
) -> Result<kernels::RenderOutput, KernelError> {
    let engine = opts.engine;
    let mut factory = |s: &EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
        match (engine, provider) {
            (Engine::Model | Engine::Reference, _) => Ok(Box::new(ModelEngine::new(s)?)),
            (_, Some(p)) => p.build(engine, s),
            (_, None) => Err(KernelError::NotAvailable(
                "the RTL engines are provided by the morpho CLI (`morpho studio`)".into(),
            )),
        }
    };
    let mut poll = |_: &str, cycles: u64, _: u64| {
        job.cycles.store(cycles, Ordering::Relaxed);
        !job.cancel.load(Ordering::Relaxed)
    };
    kernels::render_with(spec, opts, &mut factory, &mut poll)
}

/// The report and the images: the engine's, the reference's, their difference (×8) and the
/// depth buffer.
fn results(mut out: kernels::RenderOutput) -> Result<JobResult, KernelError> {
    // The scene is a scratch file outside --dir: its name alone says what it is.
    if let Some(name) = std::path::Path::new(&out.report.scene).file_name() {
        out.report.scene = name.to_string_lossy().into_owned();
    }
    let png = |fb: &scene::Framebuffer| -> Result<Vec<u8>, KernelError> {
        let mut v = Vec::new();
        fb.encode_png(&mut v)
            .map_err(|e| KernelError::Engine(e.to_string()))?;
        Ok(v)
    };
    let mut pngs = BTreeMap::new();
    pngs.insert("image", png(&out.framebuffer)?);
    if let Some(r) = &out.reference {
        pngs.insert("reference", png(r)?);
        let mut d = out.framebuffer.clone();
        for (o, (a, b)) in d
            .color
            .iter_mut()
            .zip(out.framebuffer.color.iter().zip(&r.color))
        {
            *o = (a.abs_diff(*b) as u32 * 8).min(255) as u8;
        }
        pngs.insert("diff", png(&d)?);
    }
    let mut depth = Vec::new();
    out.framebuffer
        .encode_depth_png(&mut depth)
        .map_err(|e| KernelError::Engine(e.to_string()))?;
    pngs.insert("depth", depth);
    Ok(JobResult {
        report: serde_json::to_value(&out.report).unwrap_or_default(),
        summary: out.report.summary(),
        pngs,
    })
}
