//! The JSON API the page uses (docs/studio.md documents it, so the same runs can be
//! scripted): the static page, scene load/upload/builtin/save, render jobs, the array
//! view and the waves. Every handler returns a [`Reply`]; failures are [`ApiError`]s.

use crate::array::{self, Program, Source};
use crate::doc::{self, Doc};
use crate::http::{ApiError, Reply, Req};
use crate::jobs::{self, RenderParams};
use crate::State;
use serde::Deserialize;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// Jobs kept for their results; older finished ones are dropped.
const KEEP_JOBS: usize = 16;
/// Renders running at once (the machine has few cores).
const MAX_RUNNING: usize = 2;

pub fn handle(st: &State, req: &Req) -> Reply {
    match route(st, req) {
        Ok(r) => r,
        Err(e) => Reply::error(&e),
    }
}

fn route(st: &State, req: &Req) -> Result<Reply, ApiError> {
    let parts: Vec<&str> = req.path.trim_start_matches('/').split('/').collect();
    let m = req.method.as_str();
    match (m, parts.as_slice()) {
        ("GET", [""] | ["index.html"]) => {
            Ok(asset("text/html; charset=utf-8", crate::assets::INDEX))
        }
        ("GET", ["studio.js"]) => Ok(asset("text/javascript", crate::assets::JS)),
        ("GET", ["studio.css"]) => Ok(asset("text/css", crate::assets::CSS)),
        ("GET", ["api", "info"]) => Ok(info(st)),
        ("GET", ["api", "files"]) => Ok(Reply::json(&serde_json::json!({
            "files": st.sandbox.list(1000) }))),
        ("POST", ["api", "open"]) => open(st, req),
        ("POST", ["api", "upload"]) => upload(st, req),
        ("POST", ["api", "builtin"]) => builtin(req),
        ("POST", ["api", "save"]) => save(st, req),
        ("POST", ["api", "render"]) => render(st, req),
        ("GET", ["api", "render", id]) => Ok(Reply::json(&job(st, id)?.status())),
        ("POST", ["api", "render", id, "cancel"]) => {
            let j = job(st, id)?;
            j.cancel.store(true, Ordering::Relaxed);
            Ok(Reply::json(&j.status()))
        }
        ("GET", ["api", "render", id, img]) => render_png(st, id, img),
        ("POST", ["api", "array", "start"]) => array_start(st, req),
        ("POST", ["api", "array", "step"]) => Ok(Reply::json(&st.array.step(req.json()?)?)),
        ("GET", ["api", "array", "state"]) => st.array.view(array::View::State),
        ("GET", ["api", "array", "z.png"]) => st.array.view(array::View::ZPng),
        ("GET", ["api", "array", "fb.png"]) => st.array.view(array::View::FbPng),
        ("POST", ["api", "waves"]) => st.array.view(array::View::Waves(req.json()?)),
        ("GET", ["api", "waves.vcd"]) => st.array.view(array::View::Vcd),
        (_, ["api", ..]) | (_, [""] | ["index.html"] | ["studio.js"] | ["studio.css"]) => Err(
            ApiError::new(405, format!("{m} {}: method not allowed", req.path)),
        ),
        _ => Err(ApiError::not_found(format!("{}: no such page", req.path))),
    }
}

fn asset(ct: &'static str, s: &'static str) -> Reply {
    Reply::bytes(ct, s.as_bytes().to_vec())
}

fn info(st: &State) -> Reply {
    let mut engines = vec!["model", "reference"];
    if st.provider.is_some() {
        engines.extend(["rtl", "lockstep"]);
    }
    Reply::json(&serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "dir": st.sandbox.root().display().to_string(),
        "builtins": doc::BUILTINS,
        "engines": engines,
        "max_upload": st.max_upload,
        "max_triangles": doc::MAX_TRIANGLES,
        "max_rtl_pixels": jobs::MAX_RTL_PIXELS,
    }))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OpenReq {
    path: String,
    /// Canvas for scenes without a `.tri` window (default 64x64).
    width: Option<u32>,
    height: Option<u32>,
}

fn size(w: Option<u32>, h: Option<u32>) -> Result<(u32, u32), ApiError> {
    let s = (w.unwrap_or(64), h.unwrap_or(64));
    if !(1..=doc::MAX_SIDE).contains(&s.0) || !(1..=doc::MAX_SIDE).contains(&s.1) {
        return Err(ApiError::bad(format!(
            "canvas {}x{}: each side 1..={}",
            s.0,
            s.1,
            doc::MAX_SIDE
        )));
    }
    Ok(s)
}

fn scene_reply(d: &Doc) -> Reply {
    Reply::json(&serde_json::json!({ "scene": d }))
}

fn open(st: &State, req: &Req) -> Result<Reply, ApiError> {
    let r: OpenReq = req.json()?;
    let bytes = st.sandbox.read(&r.path, st.max_upload)?;
    let mesh = doc::parse_scene(&r.path, &bytes)?;
    Ok(scene_reply(&Doc::from_mesh(
        &mesh,
        size(r.width, r.height)?,
    )?))
}

/// The raw body is the file; `?name=` gives its name (for the format and the errors).
fn upload(st: &State, req: &Req) -> Result<Reply, ApiError> {
    let _ = st;
    let name = req.param("name").unwrap_or("upload");
    // Only the last component: the name appears in messages, it is never a path.
    let name = name.rsplit(['/', '\\']).next().unwrap_or("upload");
    let w = req.param("width").and_then(|s| s.parse().ok());
    let h = req.param("height").and_then(|s| s.parse().ok());
    let mesh = doc::parse_scene(name, &req.body)?;
    Ok(scene_reply(&Doc::from_mesh(&mesh, size(w, h)?)?))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BuiltinReq {
    spec: String,
    width: Option<u32>,
    height: Option<u32>,
}

fn builtin(req: &Req) -> Result<Reply, ApiError> {
    let r: BuiltinReq = req.json()?;
    Ok(scene_reply(&doc::builtin(
        &r.spec,
        size(r.width, r.height)?,
    )?))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SaveReq {
    path: String,
    scene: Doc,
}

fn save(st: &State, req: &Req) -> Result<Reply, ApiError> {
    let r: SaveReq = req.json()?;
    r.scene.validate()?;
    let lower = r.path.to_ascii_lowercase();
    let bytes = if lower.ends_with(".tri") {
        r.scene.to_tri(&r.path)?
    } else if lower.ends_with(".ply") {
        r.scene.to_ply()?
    } else {
        return Err(ApiError::bad(format!(
            "{}: name it .tri or .ply (the format is chosen by the extension)",
            r.path
        )));
    };
    st.sandbox.write(&r.path, &bytes)?;
    Ok(Reply::json(&serde_json::json!({
        "path": r.path, "bytes": bytes.len(), "triangles": r.scene.triangles.len() })))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RenderReq {
    scene: Doc,
    #[serde(default)]
    params: RenderParams,
}

/// The scene as a `.tri` in the studio's scratch folder (outside `--dir`).
fn scratch_tri(st: &State, d: &Doc) -> Result<std::path::PathBuf, ApiError> {
    let n = st.next_id.fetch_add(1, Ordering::Relaxed);
    let p = st.scratch.join(format!("scene-{n}.tri"));
    std::fs::write(&p, d.to_tri("scene.tri")?)
        .map_err(|e| ApiError::internal(format!("scratch file: {e}")))?;
    Ok(p)
}

fn render(st: &State, req: &Req) -> Result<Reply, ApiError> {
    let r: RenderReq = req.json()?;
    r.scene.validate()?;
    let opts = r.params.options((r.scene.width, r.scene.height))?;
    let mut jobs = st.jobs.lock().unwrap_or_else(|p| p.into_inner());
    let running = jobs
        .iter()
        .filter(|j| {
            let g = j.inner.lock().unwrap_or_else(|p| p.into_inner());
            matches!(
                g.state,
                jobs::JobState::Running | jobs::JobState::Estimating
            )
        })
        .count();
    if running >= MAX_RUNNING {
        return Err(ApiError::busy(format!(
            "{running} renders are running: wait for one or cancel it"
        )));
    }
    let tri = scratch_tri(st, &r.scene)?;
    let id = st.next_id.fetch_add(1, Ordering::Relaxed);
    let job = jobs::spawn(id, tri, opts, st.provider.clone());
    jobs.push(job.clone());
    while jobs.len() > KEEP_JOBS {
        jobs.remove(0);
    }
    Ok(Reply::json(&job.status()))
}

fn job(st: &State, id: &str) -> Result<Arc<jobs::Job>, ApiError> {
    let n: u64 = id
        .parse()
        .map_err(|_| ApiError::bad(format!("render job '{id}': not a number")))?;
    st.jobs
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .iter()
        .find(|j| j.id == n)
        .cloned()
        .ok_or_else(|| ApiError::not_found(format!("render job {n}: none (or dropped)")))
}

fn render_png(st: &State, id: &str, img: &str) -> Result<Reply, ApiError> {
    let j = job(st, id)?;
    let name = img.strip_suffix(".png").unwrap_or(img);
    let g = j.inner.lock().unwrap_or_else(|p| p.into_inner());
    let r = g
        .result
        .as_ref()
        .ok_or_else(|| ApiError::new(409, format!("render job {id}: not finished")))?;
    let bytes = r
        .pngs
        .get(name)
        .ok_or_else(|| ApiError::not_found(format!("render job {id}: no image '{name}'")))?;
    Ok(Reply::bytes("image/png", bytes.clone()))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ArrayReq {
    /// The render kernel on this scene…
    scene: Option<Doc>,
    #[serde(default)]
    params: RenderParams,
    /// …or a memory image in --dir (hex or binary, `morpho asm` output); `params.engine`
    /// (model, rtl or lockstep) for either.
    image: Option<String>,
    z_width: Option<u32>,
    z_height: Option<u32>,
}

fn array_start(st: &State, req: &Req) -> Result<Reply, ApiError> {
    let r: ArrayReq = req.json()?;
    let engine = match r.params.engine()? {
        kernels::Engine::Reference => {
            return Err(ApiError::bad(
                "engine reference: the array view runs model, rtl or lockstep",
            ))
        }
        e => e,
    };
    if engine != kernels::Engine::Model && st.provider.is_none() {
        return Err(ApiError::bad(
            "the RTL engines are provided by the morpho CLI (`morpho studio`)",
        ));
    }
    let what = match (r.scene, r.image) {
        (Some(d), None) => {
            d.validate()?;
            let mut opts = r.params.options((d.width, d.height))?;
            opts.engine = kernels::Engine::Model;
            opts.report.compare = false;
            Program::Render {
                tri: scratch_tri(st, &d)?,
                opts: Box::new(opts),
            }
        }
        (None, Some(path)) => {
            let bytes = st.sandbox.read(&path, st.max_upload)?;
            let image = model::image::MemoryImage::from_bytes(&bytes)
                .map_err(|e| ApiError::unprocessable(e.in_file(&path)))?;
            let z = size(r.z_width, r.z_height)?;
            Program::Image {
                name: path,
                image,
                z,
            }
        }
        _ => return Err(ApiError::bad("give either `scene` or `image`")),
    };
    Ok(Reply::json(&st.array.start(Source { engine, what })?))
}
