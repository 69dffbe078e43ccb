//! The studio's JSON API on loopback: files stay inside --dir (`..`, absolute paths and
//! links refused), bad requests get a 4xx with a message, uploads are size-limited, a long
//! render can be cancelled and does not block the server, and a bounded load (32 clients ×
//! 50 requests while a render runs, and again with clients dropping their connections
//! midway) is answered in full.

mod common;

use common::{json, request};
use std::io::Write;
use std::net::TcpStream;
use std::time::{Duration, Instant};

const TRI: &str = r#"{"width":32,"height":32,"triangles":[{"v":[
  {"x":2,"y":2,"z":0.5,"c":[1,0,0]},{"x":30,"y":4,"z":0.5,"c":[0,1,0]},
  {"x":10,"y":28,"z":0.5,"c":[0,0,1]}]}]}"#;

#[test]
fn paths_stay_inside_the_folder() {
    let dir = common::fresh_dir("paths");
    let outside = common::fresh_dir("paths-outside");
    std::fs::write(outside.join("secret.tri"), "numTriangulos 0\n").unwrap();
    std::os::unix::fs::symlink(outside.join("secret.tri"), dir.join("link.tri")).unwrap();
    std::os::unix::fs::symlink(&outside, dir.join("linkdir")).unwrap();
    let s = common::start(&dir);
    let a = s.addr;
    let save = |p: &str| {
        json(
            a,
            "POST",
            "/api/save",
            &format!(r#"{{"path":{p:?},"scene":{TRI}}}"#),
        )
    };
    let open = |p: &str| json(a, "POST", "/api/open", &format!(r#"{{"path":{p:?}}}"#));

    let (st, v) = save("ok.tri");
    assert_eq!(st, 200, "{v}");
    assert!(dir.join("ok.tri").is_file());
    for p in ["../x.tri", "a/../../x.tri", "/tmp/x.tri", "./x.tri", ""] {
        let (st, v) = save(p);
        assert!(st == 403 || st == 400, "save {p}: {st} {v}");
        let (st, v) = open(p);
        assert!(st == 403 || st == 400, "open {p}: {st} {v}");
    }
    // Links that leave the folder: not read, not written through.
    let (st, v) = open("link.tri");
    assert_eq!(st, 403, "{v}");
    let (st, v) = save("link.tri");
    assert_eq!(st, 403, "{v}");
    let (st, v) = save("linkdir/x.tri");
    assert_eq!(st, 403, "{v}");
    assert!(!outside.join("x.tri").exists());
    assert_eq!(
        std::fs::read_to_string(outside.join("secret.tri")).unwrap(),
        "numTriangulos 0\n"
    );
    let (st, v) = open("ok.tri");
    assert_eq!(st, 200, "{v}");
    assert_eq!(v["scene"]["triangles"].as_array().unwrap().len(), 1);
    // The listing leaves the links out.
    let (_, v) = json(a, "GET", "/api/files", "");
    assert_eq!(v["files"], serde_json::json!(["ok.tri"]));
    s.stop();
}

#[test]
fn bad_requests_get_a_4xx_with_a_message() {
    let dir = common::fresh_dir("bad");
    std::fs::write(dir.join("bad.tri"), "numTriangulos 1\nTriangulo 1 2\n").unwrap();
    let s = common::start(&dir);
    let a = s.addr;
    let cases: &[(&str, &str, &str, u16, &str)] = &[
        ("POST", "/api/render", "not json", 400, "request JSON"),
        (
            "POST",
            "/api/render",
            r#"{"scene":{"width":0,"height":5,"triangles":[]}}"#,
            400,
            "1..=",
        ),
        (
            "POST",
            "/api/render",
            &format!(r#"{{"scene":{TRI},"params":{{"engine":"gpu"}}}}"#),
            400,
            "engine 'gpu'",
        ),
        (
            "POST",
            "/api/render",
            &format!(r#"{{"scene":{TRI},"params":{{"strategy":3}}}}"#),
            400,
            "strategy 3",
        ),
        (
            "POST",
            "/api/render",
            &format!(r#"{{"scene":{TRI},"params":{{"bogus":1}}}}"#),
            400,
            "unknown field",
        ),
        (
            "POST",
            "/api/open",
            r#"{"path":"bad.tri"}"#,
            422,
            "bad.tri:2:",
        ),
        (
            "POST",
            "/api/open",
            r#"{"path":"none.tri"}"#,
            404,
            "none.tri",
        ),
        (
            "POST",
            "/api/builtin",
            r#"{"spec":"builtin:icosphere:9"}"#,
            400,
            "icosphere",
        ),
        (
            "POST",
            "/api/save",
            &format!(r#"{{"path":"x.obj","scene":{TRI}}}"#),
            400,
            ".tri or .ply",
        ),
        ("GET", "/api/render/99", "", 404, "render job 99"),
        ("GET", "/api/render/abc", "", 400, "not a number"),
        ("POST", "/api/array/step", r#"{"n":1}"#, 409, "no array run"),
        (
            "POST",
            "/api/waves",
            r#"{"signals":[]}"#,
            409,
            "no array run",
        ),
        ("DELETE", "/api/info", "", 405, "not allowed"),
        ("GET", "/nothing", "", 404, "no such page"),
    ];
    for (m, p, body, status, msg) in cases {
        let (st, v) = json(a, m, p, body);
        assert_eq!(st, *status, "{m} {p} {body}: {v}");
        let e = v["error"].as_str().unwrap_or_default();
        assert!(e.contains(msg), "{m} {p}: '{e}' should contain '{msg}'");
    }
    // A PLY upload with a bad header: the scene crate's own message.
    let (st, b) = request(
        a,
        "POST",
        "/api/upload?name=m.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
    );
    let v: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(
        (st, v["error"].as_str().unwrap()),
        (422, "m.ply:5:1: missing vertex property `y`")
    );
    s.stop();
}

#[test]
fn uploads_are_size_limited() {
    let dir = common::fresh_dir("limit");
    let mut cfg = studio::Config::new(&dir);
    cfg.max_upload = 1000;
    let s = studio::Studio::start(cfg).unwrap();
    let big = vec![b' '; 1_200_000];
    let (st, b) = request(s.addr, "POST", "/api/upload?name=x.tri", &big);
    assert_eq!(st, 413, "{}", String::from_utf8_lossy(&b));
    std::fs::write(dir.join("big.tri"), vec![b' '; 2000]).unwrap();
    let (st, v) = json(s.addr, "POST", "/api/open", r#"{"path":"big.tri"}"#);
    assert_eq!(st, 413, "{v}");
    s.stop();
}

/// A render large enough to run for a while (the icosphere at 1024×1024).
fn start_long_render(a: std::net::SocketAddr) -> u64 {
    let (_, ball) = json(
        a,
        "POST",
        "/api/builtin",
        r#"{"spec":"builtin:icosphere:3","width":1024,"height":1024}"#,
    );
    let body = format!(
        r#"{{"scene":{},"params":{{"max_cycles":4000000000}}}}"#,
        ball["scene"]
    );
    let (st, v) = json(a, "POST", "/api/render", &body);
    assert_eq!(st, 200, "{v}");
    v["id"].as_u64().unwrap()
}

fn wait_state(a: std::net::SocketAddr, id: u64, done: &[&str]) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (_, v) = json(a, "GET", &format!("/api/render/{id}"), "");
        if done.contains(&v["state"].as_str().unwrap()) {
            return v;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "render {id}: {v}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_long_render_is_cancelled_and_does_not_block() {
    let dir = common::fresh_dir("cancel");
    let s = common::start(&dir);
    let a = s.addr;
    let id = start_long_render(a);
    // The server answers while it runs.
    let t0 = Instant::now();
    for _ in 0..20 {
        let (st, _) = json(a, "GET", "/api/info", "");
        assert_eq!(st, 200);
    }
    assert!(t0.elapsed() < Duration::from_secs(10));
    let (st, v) = json(a, "POST", &format!("/api/render/{id}/cancel"), "");
    assert_eq!(st, 200, "{v}");
    let v = wait_state(a, id, &["cancelled", "done", "failed"]);
    assert_eq!(v["state"], "cancelled", "{v}");
    assert!(v["message"]
        .as_str()
        .unwrap()
        .starts_with("cancelled after"));
    s.stop();
}

/// Resident memory of this process (kB), from /proc.
fn rss_kb() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

/// `clients` threads × `per` API requests; with `drop_midway`, each client also opens
/// connections it abandons half-way through a request. Returns (answers, errors, seconds).
fn load(
    a: std::net::SocketAddr,
    clients: usize,
    per: usize,
    drop_midway: bool,
) -> (usize, usize, f64) {
    let t0 = Instant::now();
    let handles: Vec<_> = (0..clients)
        .map(|c| {
            std::thread::spawn(move || {
                let (mut ok, mut bad) = (0, 0);
                for i in 0..per {
                    if drop_midway && i % 5 == 0 {
                        // Half a request, then gone.
                        if let Ok(mut t) = TcpStream::connect(a) {
                            let _ = t.write_all(
                                b"POST /api/save HTTP/1.1\r\nContent-Length: 500\r\n\r\n{\"pa",
                            );
                        }
                    }
                    let (st, _) = match (c + i) % 3 {
                        0 => request(a, "GET", "/api/info", b""),
                        1 => request(a, "GET", "/api/files", b""),
                        _ => request(
                            a,
                            "POST",
                            "/api/builtin",
                            br#"{"spec":"builtin:triangle","width":16,"height":16}"#,
                        ),
                    };
                    if st == 200 {
                        ok += 1
                    } else {
                        bad += 1
                    }
                }
                (ok, bad)
            })
        })
        .collect();
    let (mut ok, mut bad) = (0, 0);
    for h in handles {
        let (o, b) = h.join().unwrap();
        ok += o;
        bad += b;
    }
    (ok, bad, t0.elapsed().as_secs_f64())
}

#[test]
fn bounded_load_while_a_render_runs() {
    let dir = common::fresh_dir("load");
    let s = common::start(&dir);
    let a = s.addr;
    let id = start_long_render(a);
    let rss0 = rss_kb();
    let (ok, bad, secs) = load(a, 32, 50, false);
    let rss1 = rss_kb();
    println!("load: 32 clients x 50 requests during a render: {ok} answered, {bad} errors, {secs:.2} s, RSS {rss0} -> {rss1} kB");
    assert_eq!((ok, bad), (1600, 0));
    let (ok, bad, secs) = load(a, 32, 50, true);
    let rss2 = rss_kb();
    println!(
        "load with dropped connections: {ok} answered, {bad} errors, {secs:.2} s, RSS -> {rss2} kB"
    );
    assert_eq!((ok, bad), (1600, 0));
    // Bounded memory: the load adds less than 200 MB (the render itself holds ~100 MB).
    assert!(rss2 < rss0 + 200_000, "RSS grew from {rss0} to {rss2} kB");
    json(a, "POST", &format!("/api/render/{id}/cancel"), "");
    wait_state(a, id, &["cancelled", "done", "failed"]);
    s.stop();
}

/// One triangle with its own normal per vertex.
fn lit_doc(normals: [[f64; 3]; 3]) -> String {
    let [a, b, c] = normals.map(|n| format!("[{},{},{}]", n[0], n[1], n[2]));
    format!(
        r#"{{"width":32,"height":32,"triangles":[{{"v":[
  {{"x":2,"y":2,"z":0.5,"n":{a},"c":[0.9,0.8,0.7]}},
  {{"x":30,"y":4,"z":0.5,"n":{b},"c":[0.9,0.8,0.7]}},
  {{"x":10,"y":28,"z":0.5,"n":{c},"c":[0.9,0.8,0.7]}}]}}]}}"#
    )
}

/// The image of a model render through the API (PNG bytes).
fn api_render_png(a: std::net::SocketAddr, doc: &str, params: &str) -> Vec<u8> {
    let (st, v) = json(
        a,
        "POST",
        "/api/render",
        &format!(r#"{{"scene":{doc},"params":{params}}}"#),
    );
    assert_eq!(st, 200, "{v}");
    let id = v["id"].as_u64().unwrap();
    let v = wait_state(a, id, &["done", "failed"]);
    assert_eq!(v["state"], "done", "{v}");
    let (st, png) = request(a, "GET", &format!("/api/render/{id}/image.png"), b"");
    assert_eq!(st, 200);
    png
}

/// Per-vertex normals are saved (PLY and .tri keep them) and, with the scene light and a
/// material, the render uses both: the studio's image is `kernels::render`'s of the saved
/// file with that material, and it changes with the normals and with the material.
#[test]
fn vertex_normals_and_the_material_reach_the_lit_render() {
    let dir = common::fresh_dir("lit");
    let s = common::start(&dir);
    let a = s.addr;
    let normals = [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [-0.48, 0.6, 0.64]];
    let doc = lit_doc(normals);
    for name in ["lit.ply", "lit.tri"] {
        let (st, v) = json(
            a,
            "POST",
            "/api/save",
            &format!(r#"{{"path":"{name}","scene":{doc}}}"#),
        );
        assert_eq!(st, 200, "{v}");
        let mesh = scene::load_scene(&dir.join(name).to_string_lossy()).unwrap();
        assert!(
            !mesh.normals_computed,
            "{name}: the normals are read, not computed"
        );
        let t = mesh.triangles().next().unwrap();
        assert_eq!(t.normal, normals, "{name}");
    }
    let params = r#"{"lighting":"default","ambient":0.2,
        "material":{"ka":0.5,"kd":0.7,"ks":0.4,"shininess":8}}"#;
    let shown = api_render_png(a, &doc, params);
    let mut opts = kernels::RenderOptions::default();
    opts.front.view.ambient = Some(0.2);
    opts.front.view.material = Some(scene::Material {
        ka: 0.5,
        kd: 0.7,
        ks: 0.4,
        shininess: 8.0,
        ..scene::Material::default()
    });
    let out = kernels::render(&dir.join("lit.tri").to_string_lossy(), &opts).unwrap();
    let mut expect = Vec::new();
    out.framebuffer.encode_png(&mut expect).unwrap();
    assert_eq!(shown, expect, "the studio's lit image is morpho render's");
    let flat = api_render_png(a, &lit_doc([[0.0, 0.0, 1.0]; 3]), params);
    assert_ne!(shown, flat, "the vertex normals change the image");
    let plain = api_render_png(a, &doc, r#"{"lighting":"default","ambient":0.2}"#);
    assert_ne!(shown, plain, "the material changes the image");
    // Out of range: the scene crate's check.
    let (st, v) = json(
        a,
        "POST",
        "/api/render",
        &format!(r#"{{"scene":{doc},"params":{{"material":{{"shininess":500}}}}}}"#),
    );
    assert_eq!(st, 400, "{v}");
    assert!(v["error"].as_str().unwrap().contains("shininess"), "{v}");
    s.stop();
}
