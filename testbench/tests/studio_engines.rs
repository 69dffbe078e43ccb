//! `morpho studio` with this crate's RTL engines plugged in (`StudioEngines`), over its
//! JSON API on loopback: the render of a small scene on the RTL and in lockstep gives the
//! model's image; the array view on the RTL alone matches the model cycle for cycle; the
//! array view in lockstep steps `until: divergence` to the halt with none, and with a
//! design bug armed (hdl feature `fault-injection`, a dev-dependency here) stops at the
//! lockstep's own divergence report.

#[path = "../../studio/tests/common/mod.rs"]
mod common;

use hdl::fault::Fault;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};
use studio::{Config, Studio};
use testbench::lockstep::RtlSetup;
use testbench::studio_engines::StudioEngines;

fn start(engines: StudioEngines, name: &str) -> (Studio, std::path::PathBuf) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("studio-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut cfg = Config::new(&dir);
    cfg.provider = Some(Arc::new(engines));
    (Studio::start(cfg).expect("the studio starts"), dir)
}

/// One request (a connection each): the status and the body (the studio tests' client).
fn request(addr: SocketAddr, method: &str, path: &str, body: &str) -> (u16, Vec<u8>) {
    common::request(addr, method, path, body.as_bytes())
}

fn json(addr: SocketAddr, method: &str, path: &str, body: serde_json::Value) -> serde_json::Value {
    let text = if body.is_null() {
        String::new()
    } else {
        body.to_string()
    };
    let (status, b) = request(addr, method, path, &text);
    let v: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(status, 200, "{method} {path}: {v}");
    v
}

fn overlap(addr: SocketAddr) -> serde_json::Value {
    let body = serde_json::json!({"spec": "builtin:overlap", "width": 32, "height": 32});
    json(addr, "POST", "/api/builtin", body)["scene"].clone()
}

/// The decoded RGB of a PNG.
fn rgb(png_bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut r = png::Decoder::new(std::io::Cursor::new(png_bytes))
        .read_info()
        .unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Render `scene` on `engine` through the API; the shown image's pixels and the status.
fn render(
    addr: SocketAddr,
    scene: &serde_json::Value,
    engine: &str,
) -> (Vec<u8>, serde_json::Value) {
    let body = serde_json::json!({"scene": scene, "params": {"engine": engine}});
    let id = json(addr, "POST", "/api/render", body)["id"]
        .as_u64()
        .unwrap();
    let t0 = Instant::now();
    let st = loop {
        let st = json(
            addr,
            "GET",
            &format!("/api/render/{id}"),
            serde_json::Value::Null,
        );
        match st["state"].as_str().unwrap() {
            "running" | "estimating" => {}
            "done" => break st,
            s => panic!("{engine}: render {s}: {}", st["message"]),
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "{engine}: render too slow"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let (status, png) = request(addr, "GET", &format!("/api/render/{id}/image.png"), "");
    assert_eq!(status, 200);
    let (w, h, px) = rgb(&png);
    assert_eq!((w, h), (32, 32), "{engine}");
    (px, st)
}

#[test]
fn rtl_and_lockstep_renders_through_the_studio_equal_the_model() {
    let (s, dir) = start(StudioEngines::default(), "render");
    let scene = overlap(s.addr);
    let (model, _) = render(s.addr, &scene, "model");
    assert!(model.iter().any(|&c| c != 0), "the model draws something");
    for engine in ["rtl", "lockstep"] {
        let (img, st) = render(s.addr, &scene, engine);
        assert_eq!(img, model, "{engine}: the image is the model's");
        // The time it would take was shown first: the model's cycle count.
        assert!(st["estimate_cycles"].as_u64().unwrap() > 0, "{st}");
        assert_eq!(st["engine"], engine);
    }
    s.stop();
    let _ = std::fs::remove_dir_all(dir);
}

/// Step the array view (`until`, `n`) and return the state.
fn step(addr: SocketAddr, until: &str, n: Option<u64>) -> serde_json::Value {
    json(
        addr,
        "POST",
        "/api/array/step",
        serde_json::json!({"until": until, "n": n}),
    )
}

fn array_start(addr: SocketAddr, scene: &serde_json::Value, engine: &str) -> serde_json::Value {
    let body = serde_json::json!({"scene": scene, "params": {"engine": engine}});
    json(addr, "POST", "/api/array/start", body)
}

fn regs(state: &serde_json::Value) -> Vec<serde_json::Value> {
    let cells = state["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 64);
    cells.iter().map(|c| c["regs"].clone()).collect()
}

/// The RTL's array view (its cells read back from the RTL's registers) shows what the
/// model's does, cycle for cycle.
#[test]
fn array_view_on_the_rtl_shows_the_models_cells() {
    let (s, dir) = start(StudioEngines::default(), "rtl-array");
    let scene = overlap(s.addr);
    let mut shown = Vec::new();
    for engine in ["model", "rtl"] {
        let st = array_start(s.addr, &scene, engine);
        assert_eq!(st["engine"], engine);
        let a = step(s.addr, "cycles", Some(10));
        let b = step(s.addr, "to", Some(4000));
        assert_eq!(b["cycle"], 4000, "{engine}: {}", b["stopped"]);
        shown.push((regs(&a), regs(&b), b["risc"].clone(), b["dma"].clone()));
    }
    assert_eq!(
        shown[0], shown[1],
        "the RTL's cells, TinyRISC and DMA are the model's"
    );
    let nonzero = shown[1]
        .1
        .iter()
        .flat_map(|r| r.as_array().unwrap())
        .any(|v| v != 0);
    assert!(nonzero, "by cycle 4000 the cells hold data");
    // Waves come from the RTL's own §6 VCD.
    let w = json(
        s.addr,
        "POST",
        "/api/waves",
        serde_json::json!({"signals": ["morpho.dma.busy"], "from": 0, "to": 4000}),
    );
    assert!(
        !w["signals"][0]["changes"].as_array().unwrap().is_empty(),
        "{w}"
    );
    s.stop();
    let _ = std::fs::remove_dir_all(dir);
}

/// The kernel's first chunk in lockstep: `until: divergence` runs to the halt and finds none.
#[test]
fn lockstep_array_steps_to_the_halt_without_divergence() {
    let (s, dir) = start(StudioEngines::default(), "lockstep-array");
    let scene = overlap(s.addr);
    let st = array_start(s.addr, &scene, "lockstep");
    assert_eq!(st["engine"], "lockstep");
    let t0 = Instant::now();
    let last = loop {
        let st = step(s.addr, "divergence", None);
        let why = st["stopped"].as_str().unwrap().to_string();
        assert!(st["divergence"].is_null(), "{}", st["divergence"]);
        if why == "halted: no divergence" {
            break st;
        }
        assert!(
            why.starts_with("budget: ") && why.ends_with(", no divergence"),
            "{why}"
        );
        assert!(t0.elapsed() < Duration::from_secs(300), "too slow");
    };
    assert!(last["cycle"].as_u64().unwrap() > 1000, "{}", last["cycle"]);
    assert_eq!(last["extra"]["rtl_cells_differ"], serde_json::json!([]));
    // The model engine cannot look for a divergence.
    array_start(s.addr, &scene, "model");
    let (status, body) = request(
        s.addr,
        "POST",
        "/api/array/step",
        r#"{"until": "divergence"}"#,
    );
    assert_eq!(status, 400, "{}", String::from_utf8_lossy(&body));
    s.stop();
    let _ = std::fs::remove_dir_all(dir);
}

/// A design bug (ldfb busy one cycle short) armed on the RTL: the lockstep array view stops
/// at the divergence and shows the lockstep's report of it (cycle, block, signal, both
/// values), the same as `LockstepEngine` reports for the same run.
#[test]
fn lockstep_array_stops_at_an_injected_faults_divergence() {
    let arm: RtlSetup = Arc::new(|rtl| rtl.inject(Fault::LdfbCountShort, 0));
    let engines = StudioEngines {
        rtl_setup: Some(arm),
        waves: None,
    };
    let (s, dir) = start(engines, "lockstep-fault");
    let scene = overlap(s.addr);
    array_start(s.addr, &scene, "lockstep");
    let t0 = Instant::now();
    let st = loop {
        let st = step(s.addr, "divergence", None);
        if st["stopped"].as_str().unwrap().starts_with("divergence") {
            break st;
        }
        assert!(st["halted"] == false, "halted without a divergence");
        assert!(t0.elapsed() < Duration::from_secs(120), "too slow");
    };
    let d = &st["divergence"];
    let cycle = d["cycle"].as_u64().unwrap();
    assert_eq!(
        st["stopped"].as_str().unwrap(),
        format!("divergence in cycle {cycle}")
    );
    assert_eq!(d["block"], "dma", "{d}");
    assert_eq!(d["signal"], "remaining", "{d}");
    assert_ne!(d["model"], d["rtl"], "{d}");
    let text = d["text"].as_str().unwrap();
    assert!(
        text.starts_with(&format!("lockstep divergence in cycle {cycle} ")),
        "{text}"
    );
    // The lockstep render with the same bug reports the same divergence.
    let body = serde_json::json!({"scene": scene, "params": {"engine": "lockstep"}});
    let id = json(s.addr, "POST", "/api/render", body)["id"]
        .as_u64()
        .unwrap();
    let st = loop {
        let st = json(
            s.addr,
            "GET",
            &format!("/api/render/{id}"),
            serde_json::Value::Null,
        );
        if !matches!(st["state"].as_str(), Some("running" | "estimating")) {
            break st;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(st["state"], "failed", "{st}");
    let first = text.lines().next().unwrap();
    assert!(
        st["message"].as_str().unwrap().starts_with(first),
        "render: {}\narray: {first}",
        st["message"]
    );
    s.stop();
    let _ = std::fs::remove_dir_all(dir);
}
