//! The array view (MuLate's): one machine of the behavioural model, stepped cycle by cycle
//! on request — by N cycles, to the next broadcast, DMA start, Z write, sleep/wake or halt,
//! or to a cycle — and shown as the 8×8 cells, the TinyRISC, the DMA, the frame buffer and
//! the Z-buffer. The machine lives in its own thread (it owns a VCD writer, which is not
//! `Send`); requests reach it through a channel. The model's VCD writer streams into a
//! bounded buffer that the waves view reads.

use crate::http::{ApiError, Reply};
use crate::waves;
use kernels::engine::{EngineOutput, KernelEngine, ModelEngine, Poll};
use kernels::{KernelError, RenderOptions};
use model::image::MemoryImage;
use model::isa::{Context, Instr};
use model::sim::{Config, Machine};
use serde::Deserialize;
use std::cell::RefCell;
use std::io::Write;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Most cycles one step request runs (and at most [`STEP_TIME`]): the server stays
/// responsive and the VCD bounded.
pub const STEP_BUDGET: u64 = 2_000_000;
const STEP_TIME: Duration = Duration::from_secs(3);
/// VCD bytes kept for the waves view; past this the VCD stops growing (marked truncated).
pub const MAX_VCD_BYTES: usize = 64 << 20;

/// What the array view runs.
pub enum Source {
    /// The render kernel on a scene (a `.tri` the studio wrote), its first chunk loaded.
    Render { tri: PathBuf, opts: RenderOptions },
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
    /// `cycles` (default), `broadcast`, `dma`, `zwrite`, `sleepwake`, `halt` or `to`.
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
    pub fn spawn() -> Array {
        let (tx, rx) = mpsc::channel::<Cmd>();
        std::thread::spawn(move || actor(rx));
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
    m: Machine,
    vcd: VcdBuf,
}

fn actor(rx: mpsc::Receiver<Cmd>) {
    let mut session: Option<Session> = None;
    for cmd in rx {
        // A bug in one request must not take the view down: catch it, answer 500.
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match cmd {
            Cmd::Start(src, r) => {
                let res = start(src).map(|s| {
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

/// The kernel engine that loads the first chunk into a model machine and stops there.
struct Capture {
    engine: Option<ModelEngine>,
    out: Rc<RefCell<Option<Machine>>>,
}

impl KernelEngine for Capture {
    fn run_chunk(&mut self, data: &[u32], _: &mut Poll) -> Result<u64, KernelError> {
        let mut e = self
            .engine
            .take()
            .ok_or_else(|| KernelError::Engine("one chunk only".into()))?;
        e.load(data)?;
        *self.out.borrow_mut() = Some(e.into_machine());
        Err(KernelError::Interrupted(0))
    }
    fn finish(&mut self) -> Result<EngineOutput, KernelError> {
        Err(KernelError::Interrupted(0))
    }
}

/// The model machine of the render kernel on `spec`, its first chunk loaded, not yet run.
pub fn kernel_machine(spec: &str, opts: &RenderOptions) -> Result<Machine, ApiError> {
    let out = Rc::new(RefCell::new(None));
    let mut factory =
        |s: &kernels::engine::EngineSetup| -> Result<Box<dyn KernelEngine>, KernelError> {
            Ok(Box::new(Capture {
                engine: Some(ModelEngine::new(s)?),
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

fn start(src: Source) -> Result<Session, ApiError> {
    let (name, mut m) = match src {
        Source::Image { name, image, z } => {
            let cfg = Config {
                z_width: z.0,
                z_height: z.1,
                ..Config::default()
            };
            let m = Machine::with_image(&cfg, &image)
                .map_err(|e| ApiError::unprocessable(format!("{name}: {e}")))?;
            (name, m)
        }
        Source::Render { tri, opts } => {
            let m = kernel_machine(&tri.to_string_lossy(), &opts);
            let _ = std::fs::remove_file(&tri);
            ("render kernel".to_string(), m?)
        }
    };
    let vcd = VcdBuf::default();
    m.open_vcd_writer(Box::new(vcd.clone()))
        .map_err(|e| ApiError::internal(e.to_string()))?;
    Ok(Session { name, m, vcd })
}

/// Whether the cycle just run is the event asked for.
fn event(until: &str, m: &Machine, awake_before: u64, dma_before: bool) -> Result<bool, ApiError> {
    Ok(match until {
        "broadcast" => {
            let c = m.last_command();
            c.valid
                && matches!(
                    Instr::decode(c.instr),
                    Ok(Instr::Cbcast { .. } | Instr::Sbcb { .. } | Instr::Dbcb { .. })
                )
        }
        "dma" => !dma_before && m.module().dma().busy,
        "zwrite" => m.module().last_zcycle().writes.iter().any(Option::is_some),
        "sleepwake" => awake_mask(m) != awake_before,
        "halt" => false,
        u => {
            return Err(ApiError::bad(format!(
                "until '{u}': cycles, to, broadcast, dma, zwrite, sleepwake or halt"
            )))
        }
    })
}

fn awake_mask(m: &Machine) -> u64 {
    (0..64).fold(0, |a, i| a | ((m.module().cell(i).awake as u64) << i))
}

/// Run the step; returns why it stopped.
fn step(s: &mut Session, st: &Step) -> Result<String, ApiError> {
    let until = st.until.as_deref().unwrap_or("cycles");
    let start = s.m.cycle();
    let target = match until {
        "cycles" => start.saturating_add(st.n.unwrap_or(1)),
        "to" => {
            st.n.ok_or_else(|| ApiError::bad("until 'to' needs n, the cycle"))?
        }
        _ => u64::MAX,
    };
    if target < start {
        return Err(ApiError::bad(format!(
            "cycle {target} is behind the machine (at cycle {start}); start again to go back"
        )));
    }
    let t0 = Instant::now();
    loop {
        if s.m.halted() {
            return Ok("halted".into());
        }
        if s.m.cycle() >= target {
            return Ok("cycle".into());
        }
        if s.m.cycle() - start >= STEP_BUDGET || t0.elapsed() > STEP_TIME {
            return Ok(format!(
                "budget: {} cycles per request",
                s.m.cycle() - start
            ));
        }
        let (awake, dma) = (awake_mask(&s.m), s.m.module().dma().busy);
        s.m.step()
            .map_err(|e| ApiError::unprocessable(format!("simulation: {e}")))?;
        if !matches!(until, "cycles" | "to") && event(until, &s.m, awake, dma)? {
            return Ok(until.into());
        }
    }
}

/// The machine as the page shows it.
fn state(s: &Session) -> serde_json::Value {
    let m = &s.m;
    let risc = m.risc();
    let word = m.memory().get(risc.pc).unwrap_or(0);
    let cells: Vec<serde_json::Value> = (0..64)
        .map(|i| {
            let c = m.module().cell(i);
            serde_json::json!({
                "regs": c.regs, "out": c.out, "z": c.z, "n": c.n, "awake": c.awake,
                "tag": c.tag, "ctx": c.ctx,
                "ctx_text": Context::decode(c.ctx).map(|x| x.to_string())
                    .unwrap_or_else(|e| format!("invalid: {e}")),
                "fba": c.fba, "fbb": c.fbb, "dir": if c.dir { "col" } else { "row" },
            })
        })
        .collect();
    let d = m.module().dma();
    let st = m.module().last_status();
    serde_json::json!({
        "name": s.name,
        "cycle": m.cycle(),
        "halted": m.halted(),
        "risc": {
            "pc": risc.pc, "regs": risc.regs(), "word": word,
            "line": model::asm::disassemble_word(word),
        },
        "last_command": {
            "valid": m.last_command().valid,
            "text": if m.last_command().valid {
                model::asm::disassemble_word(m.last_command().instr) } else { String::new() },
            "stall": m.last_stall(),
        },
        "dma": { "busy": d.busy, "kind": format!("{:?}", d.kind).to_lowercase(),
                 "fb_set": d.fb_set, "remaining": d.remaining },
        "status": { "array_busy": st.array_busy, "zclr_busy": st.zclr_busy },
        "cells": cells,
        "z": { "width": m.config().z_width, "height": m.config().z_height },
        "fb_depth": m.config().fb_depth,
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
    let m = &s.m;
    match v {
        View::State => Ok(Reply::json(&state(s))),
        View::ZPng => {
            // The stored colours (0x00RRGGBB as written by the cells).
            let zb = m.module().zbuf();
            let color = zb
                .colours()
                .iter()
                .flat_map(|c| [(c >> 16) as u8, (c >> 8) as u8, *c as u8])
                .collect();
            png(zb.width(), zb.height(), color)
        }
        View::FbPng => {
            // Four bands (set 0 bank 0, 0/1, 1/0, 1/1), 64 entries a row: high byte red,
            // low byte green.
            let fb = m.module().fb();
            let depth = fb.depth();
            let rows = depth.div_ceil(64);
            let mut color = Vec::with_capacity(4 * rows * 64 * 3);
            for set in 0..2 {
                for bank in 0..2 {
                    let b = fb.bank(set, bank);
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
