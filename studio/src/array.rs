//! The array view (MuLate's): one machine — the behavioural model's by default, or the RTL's,
//! or both in lockstep ([`crate::machine::ArrayMachine`]) — stepped cycle by cycle on
//! request: by N cycles, to the next broadcast, DMA start, Z write, sleep/wake, divergence
//! (lockstep) or halt, or to a cycle; shown as the 8×8 cells, the TinyRISC, the DMA, the
//! frame buffer and the Z-buffer. The machine lives in its own thread (it owns a VCD writer,
//! which is not `Send`); requests reach it through a channel. The VCD streams into a bounded
//! buffer that the waves view reads.

use crate::http::{ApiError, Reply};
use crate::machine::{ArrayMachine, DivergenceReport, ModelMachine};
use crate::{waves, ArraySetup, EngineProvider};
use kernels::engine::{EngineOutput, KernelEngine, ModelEngine, Poll};
use kernels::{Engine, KernelError, RenderOptions};
use model::image::MemoryImage;
use model::isa::{Context, Instr};
use model::sim::Config;
use serde::Deserialize;
use std::cell::RefCell;
use std::io::Write;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// Most cycles one step request runs (and at most [`STEP_TIME`]): the server stays
/// responsive and the VCD bounded.
pub const STEP_BUDGET: u64 = 2_000_000;
const STEP_TIME: Duration = Duration::from_secs(3);
/// VCD bytes kept for the waves view; past this the VCD stops growing (marked truncated).
pub const MAX_VCD_BYTES: usize = 64 << 20;

/// What the array view runs, and on which engine (model, rtl or lockstep).
pub struct Source {
    pub engine: Engine,
    pub what: Program,
}

pub enum Program {
    /// The render kernel on a scene (a `.tri` the studio wrote), its first chunk loaded.
    Render {
        tri: PathBuf,
        opts: Box<RenderOptions>,
    },
    /// A memory image (`morpho asm` output), with the Z-buffer size.
    Image {
        name: String,
        image: MemoryImage,
        z: (u32, u32),
    },
}

/// How far a step request goes.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// `cycles` (default), `broadcast`, `dma`, `zwrite`, `sleepwake`, `divergence`, `halt`
    /// or `to`.
    #[serde(default)]
    pub until: Option<String>,
    /// Cycles for `cycles` (default 1); the target cycle for `to`.
    #[serde(default)]
    pub n: Option<u64>,
}

enum Cmd {
    Start(Source, mpsc::Sender<Result<serde_json::Value, ApiError>>),
    Step(Step, mpsc::Sender<Result<serde_json::Value, ApiError>>),
    /// A view of the machine: state JSON, images, waves.
    View(View, mpsc::Sender<Result<Reply, ApiError>>),
}

pub enum View {
    State,
    ZPng,
    FbPng,
    Vcd,
    Waves(waves::Query),
}

/// The handle the server's workers share.
pub struct Array {
    tx: std::sync::Mutex<mpsc::Sender<Cmd>>,
}

impl Array {
    /// The view's thread; `provider` builds the RTL and lockstep machines.
    pub fn spawn(provider: Option<Arc<dyn EngineProvider>>) -> Array {
        let (tx, rx) = mpsc::channel::<Cmd>();
        std::thread::spawn(move || actor(rx, provider));
        Array {
            tx: std::sync::Mutex::new(tx),
        }
    }

    fn send<T>(&self, make: impl FnOnce(mpsc::Sender<T>) -> Cmd) -> Result<T, ApiError> {
        let (rtx, rrx) = mpsc::channel();
        self.tx
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .send(make(rtx))
            .map_err(|_| ApiError::internal("the array view's thread has stopped"))?;
        rrx.recv()
            .map_err(|_| ApiError::internal("the array view's thread has stopped"))
    }

    pub fn start(&self, s: Source) -> Result<serde_json::Value, ApiError> {
        self.send(|r| Cmd::Start(s, r))?
    }
    pub fn step(&self, s: Step) -> Result<serde_json::Value, ApiError> {
        self.send(|r| Cmd::Step(s, r))?
    }
    pub fn view(&self, v: View) -> Result<Reply, ApiError> {
        self.send(|r| Cmd::View(v, r))?
    }
}

/// The VCD buffer the model's writer streams into.
#[derive(Clone, Default)]
pub struct VcdBuf(Rc<RefCell<(Vec<u8>, bool)>>);

impl Write for VcdBuf {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        let mut g = self.0.borrow_mut();
        if g.0.len() + b.len() > MAX_VCD_BYTES {
            g.1 = true;
        } else if !g.1 {
            g.0.extend_from_slice(b);
        }
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

struct Session {
    name: String,
    m: Box<dyn ArrayMachine>,
    vcd: VcdBuf,
    /// The first divergence the lockstep found (it stays shown).
    divergence: Option<DivergenceReport>,
}

fn actor(rx: mpsc::Receiver<Cmd>, provider: Option<Arc<dyn EngineProvider>>) {
    let mut session: Option<Session> = None;
    for cmd in rx {
        // A bug in one request must not take the view down: catch it, answer 500.
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match cmd {
            Cmd::Start(src, r) => {
                let res = start(src, provider.as_deref()).map(|s| {
                    let v = state(&s);
                    session = Some(s);
                    v
                });
                let _ = r.send(res);
            }
            Cmd::Step(st, r) => {
                let res = match session.as_mut() {
                    None => Err(no_session()),
                    Some(s) => step(s, &st).map(|why| {
                        let mut v = state(s);
                        v["stopped"] = why.into();
                        v
                    }),
                };
                let _ = r.send(res);
            }
            Cmd::View(v, r) => {
                let res = match session.as_ref() {
                    None => Err(no_session()),
                    Some(s) => view(s, v),
                };
                let _ = r.send(res);
            }
        }));
        if r.is_err() {
            session = None;
        }
    }
}

fn no_session() -> ApiError {
    ApiError::new(409, "no array run: start one first (POST /api/array/start)")
}

/// The kernel's first chunk as an engine is given it: the setup's image, configuration and
/// data base, and the chunk's words.
struct FirstChunk {
    image: MemoryImage,
    cfg: Config,
    base: u32,
    data: Vec<u32>,
    /// The model's machine with the chunk loaded (for the model engine).
    model: Option<model::sim::Machine>,
}

/// The kernel engine that takes the first chunk and stops there.
struct Capture {
    engine: Option<ModelEngine>,
    setup: Option<(MemoryImage, Config, u32)>,
    out: Rc<RefCell<Option<FirstChunk>>>,
}

impl KernelEngine for Capture {
    fn run_chunk(&mut self, data: &[u32], _: &mut Poll) -> Result<u64, KernelError> {
        let (mut e, (image, cfg, base)) = self
            .engine
            .take()
            .zip(self.setup.take())
            .ok_or_else(|| KernelError::Engine("one chunk only".into()))?;
        e.load(data)?;
        *self.out.borrow_mut() = Some(FirstChunk {
            image,
            cfg,
            base,
            data: data.to_vec(),
            model: Some(e.into_machine()),
        });
        Err(KernelError::Interrupted(0))
    }
    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        Err(KernelError::Interrupted(0))
    }
}

/// The render kernel on `spec`: its first chunk, loaded into a model machine, not yet run.
fn first_chunk(spec: &str, opts: &RenderOptions) -> Result<FirstChunk, ApiError> {
    let out = Rc::new(RefCell::new(None));
    let mut factory =
        |s: &kernels::engine::EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
            Ok(Box::new(Capture {
                engine: Some(ModelEngine::new(s)?),
                setup: Some((s.kernel.image.clone(), s.cfg, s.kernel.data_base)),
                out: out.clone(),
            }))
        };
    let r = kernels::render_with(spec, opts, &mut factory, &mut |_, _, _| true);
    let m = out.borrow_mut().take();
    match (r, m) {
        (_, Some(m)) => Ok(m),
        (Err(e), None) => Err(ApiError::unprocessable(e.to_string())),
        (Ok(_), None) => Err(ApiError::unprocessable(
            "the scene gave the kernel no chunk to run",
        )),
    }
}

/// The model machine of the render kernel on `spec`, its first chunk loaded, not yet run.
pub fn kernel_machine(spec: &str, opts: &RenderOptions) -> Result<model::sim::Machine, ApiError> {
    first_chunk(spec, opts)?
        .model
        .ok_or_else(|| ApiError::internal("no model machine"))
}

/// The machine of `engine` (the RTL ones from the provider).
fn machine(
    engine: Engine,
    provider: Option<&dyn EngineProvider>,
    setup: &ArraySetup,
    model: Option<model::sim::Machine>,
) -> Result<Box<dyn ArrayMachine>, ApiError> {
    let fail = |e: String| ApiError::unprocessable(e);
    match (engine, provider) {
        (Engine::Model, _) => match model {
            Some(m) => Ok(Box::new(ModelMachine(m))),
            None => Ok(Box::new(
                ModelMachine::with_image(setup.cfg, setup.image).map_err(fail)?,
            )),
        },
        (Engine::Rtl | Engine::Lockstep, Some(p)) => p.array(engine, setup).map_err(fail),
        (Engine::Rtl | Engine::Lockstep, None) => Err(ApiError::bad(
            "the RTL engines are provided by the morpho CLI (`morpho studio`)",
        )),
        (e, _) => Err(ApiError::bad(format!(
            "engine {e:?}: the array view runs model, rtl or lockstep"
        ))),
    }
}

fn start(src: Source, provider: Option<&dyn EngineProvider>) -> Result<Session, ApiError> {
    let engine = src.engine;
    let (name, mut m) = match src.what {
        Program::Image { name, image, z } => {
            let cfg = Config {
                z_width: z.0,
                z_height: z.1,
                ..Config::default()
            };
            let setup = ArraySetup {
                image: &image,
                cfg: &cfg,
                chunk: None,
            };
            let m = machine(engine, provider, &setup, None)
                .map_err(|e| ApiError::new(e.status, format!("{name}: {}", e.message)))?;
            (name, m)
        }
        Program::Render { tri, opts } => {
            let c = first_chunk(&tri.to_string_lossy(), &opts);
            let _ = std::fs::remove_file(&tri);
            let mut c = c?;
            let model = c.model.take();
            let setup = ArraySetup {
                image: &c.image,
                cfg: &c.cfg,
                chunk: Some((c.base, &c.data)),
            };
            (
                "render kernel".to_string(),
                machine(engine, provider, &setup, model)?,
            )
        }
    };
    let vcd = VcdBuf::default();
    m.open_vcd(Box::new(vcd.clone()))
        .map_err(ApiError::internal)?;
    Ok(Session {
        name,
        m,
        vcd,
        divergence: None,
    })
}

const UNTIL: &str = "cycles, to, broadcast, dma, zwrite, sleepwake, divergence or halt";

/// Whether the cycle just run is the event asked for.
fn event(until: &str, m: &dyn ArrayMachine, awake_before: u64, dma_before: bool) -> bool {
    match until {
        "broadcast" => {
            let c = m.last_command();
            c.valid
                && matches!(
                    Instr::decode(c.instr),
                    Ok(Instr::Cbcast { .. } | Instr::Sbcb { .. } | Instr::Dbcb { .. })
                )
        }
        "dma" => !dma_before && m.dma().busy,
        "zwrite" => m.zcycle().writes.iter().any(Option::is_some),
        "sleepwake" => awake_mask(m) != awake_before,
        _ => false,
    }
}

fn awake_mask(m: &dyn ArrayMachine) -> u64 {
    m.cells()
        .iter()
        .enumerate()
        .fold(0, |a, (i, c)| a | ((c.awake as u64) << i))
}

/// The cycle a step request stops at (`u64::MAX`: an event), checking the request.
fn target(s: &Session, st: &Step, until: &str) -> Result<u64, ApiError> {
    let start = s.m.cycle();
    let target = match until {
        "cycles" => start.saturating_add(st.n.unwrap_or(1)),
        "to" => {
            st.n.ok_or_else(|| ApiError::bad("until 'to' needs n, the cycle"))?
        }
        "broadcast" | "dma" | "zwrite" | "sleepwake" | "halt" => u64::MAX,
        "divergence" if s.m.engine() == "lockstep" => u64::MAX,
        "divergence" => {
            return Err(ApiError::bad(format!(
                "until 'divergence' compares two engines: start the array run with engine \
                 lockstep (this one runs {})",
                s.m.engine()
            )))
        }
        u => return Err(ApiError::bad(format!("until '{u}': {UNTIL}"))),
    };
    if target < start {
        return Err(ApiError::bad(format!(
            "cycle {target} is behind the machine (at cycle {start}); start again to go back"
        )));
    }
    if s.divergence.as_ref().is_some_and(|d| d.failed) {
        return Err(ApiError::new(
            409,
            "an engine failed in the lockstep run (see the divergence): start again",
        ));
    }
    Ok(target)
}

/// Run the step; returns why it stopped. A divergence stops any step.
fn step(s: &mut Session, st: &Step) -> Result<String, ApiError> {
    let until = st.until.as_deref().unwrap_or("cycles");
    let target = target(s, st, until)?;
    let (start, t0) = (s.m.cycle(), Instant::now());
    let watch = matches!(until, "broadcast" | "dma" | "zwrite" | "sleepwake");
    loop {
        if s.m.halted() {
            return Ok(match until {
                "divergence" => "halted: no divergence".into(),
                _ => "halted".into(),
            });
        }
        if s.m.cycle() >= target {
            return Ok("cycle".into());
        }
        let ran = s.m.cycle() - start;
        if ran >= STEP_BUDGET || t0.elapsed() > STEP_TIME {
            let none = if until == "divergence" {
                ", no divergence"
            } else {
                ""
            };
            return Ok(format!("budget: {ran} cycles per request{none}"));
        }
        let (awake, dma) = if watch {
            (awake_mask(&*s.m), s.m.dma().busy)
        } else {
            (0, false)
        };
        let div = s.m.step().map_err(ApiError::unprocessable)?;
        if let Some(d) = div {
            let why = format!("divergence in cycle {}", d.cycle);
            s.divergence.get_or_insert(d);
            return Ok(why);
        }
        if watch && event(until, &*s.m, awake, dma) {
            return Ok(until.into());
        }
    }
}

/// The machine as the page shows it.
fn state(s: &Session) -> serde_json::Value {
    let m = &*s.m;
    let risc = m.risc();
    let word = m.memory().get(risc.pc).unwrap_or(0);
    let cells: Vec<serde_json::Value> = m
        .cells()
        .iter()
        .map(|c| {
            serde_json::json!({
                "regs": c.regs, "out": c.out, "z": c.z, "n": c.n, "awake": c.awake,
                "tag": c.tag, "ctx": c.ctx,
                "ctx_text": Context::decode(c.ctx).map(|x| x.to_string())
                    .unwrap_or_else(|e| format!("invalid: {e}")),
                "fba": c.fba, "fbb": c.fbb, "dir": if c.dir { "col" } else { "row" },
            })
        })
        .collect();
    let d = m.dma();
    let st = m.status();
    let cmd = m.last_command();
    serde_json::json!({
        "name": s.name,
        "engine": m.engine(),
        "cycle": m.cycle(),
        "halted": m.halted(),
        "risc": {
            "pc": risc.pc, "regs": risc.regs(), "word": word,
            "line": model::asm::disassemble_word(word),
        },
        "last_command": {
            "valid": cmd.valid,
            "text": if cmd.valid { model::asm::disassemble_word(cmd.instr) } else { String::new() },
            "stall": m.last_stall(),
        },
        "dma": { "busy": d.busy, "kind": format!("{:?}", d.kind).to_lowercase(),
                 "fb_set": d.fb_set, "remaining": d.remaining },
        "status": { "array_busy": st.array_busy, "zclr_busy": st.zclr_busy },
        "cells": cells,
        "z": { "width": m.config().z_width, "height": m.config().z_height },
        "fb_depth": m.config().fb_depth,
        "divergence": s.divergence,
        "extra": m.extra(),
        "vcd_bytes": s.vcd.0.borrow().0.len(),
        "vcd_truncated": s.vcd.0.borrow().1,
    })
}

fn png(w: u32, h: u32, color: Vec<u8>) -> Result<Reply, ApiError> {
    let fb = scene::Framebuffer {
        width: w,
        height: h,
        depth: vec![0.0; color.len() / 3],
        color,
    };
    let mut out = Vec::new();
    fb.encode_png(&mut out)
        .map_err(|e| ApiError::internal(e.to_string()))?;
    Ok(Reply::bytes("image/png", out))
}

fn view(s: &Session, v: View) -> Result<Reply, ApiError> {
    let m = &*s.m;
    match v {
        View::State => Ok(Reply::json(&state(s))),
        View::ZPng => {
            // The stored colours (0x00RRGGBB as written by the cells).
            let color = m
                .z_colours()
                .iter()
                .flat_map(|c| [(c >> 16) as u8, (c >> 8) as u8, *c as u8])
                .collect();
            png(m.config().z_width, m.config().z_height, color)
        }
        View::FbPng => {
            // Four bands (set 0 bank 0, 0/1, 1/0, 1/1), 64 entries a row: high byte red,
            // low byte green.
            let rows = m.config().fb_depth.div_ceil(64);
            let mut color = Vec::with_capacity(4 * rows * 64 * 3);
            for set in 0..2 {
                for bank in 0..2 {
                    let b = m.fb_bank(set, bank);
                    for i in 0..rows * 64 {
                        let v = b.get(i).copied().unwrap_or(0);
                        color.extend_from_slice(&[(v >> 8) as u8, v as u8, 0x40]);
                    }
                }
            }
            png(64, (4 * rows) as u32, color)
        }
        View::Vcd => {
            let mut r = Reply::bytes("text/plain", s.vcd.0.borrow().0.clone());
            r.download = Some("studio.vcd".into());
            Ok(r)
        }
        View::Waves(q) => waves::view(&s.vcd.0.borrow().0, &q).map(|v| Reply::json(&v)),
    }
}
