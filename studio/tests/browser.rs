//! The studio in a real browser: Debian's Chromium, headless, driven over the DevTools
//! protocol (headless_chrome, no download feature). One browser start, a few seconds of
//! work: draw two overlapping triangles with the mouse, pan the view and give a vertex a
//! normal (picked with the mouse), save them as `.tri` and check the
//! file, render and compare the shown image with `morpho render` of that file (the library
//! call), load a malformed PLY and see its error, step the array view 10 cycles and more
//! and check the cells against the model's, show the waves. Screenshots of each page go
//! to the test's scratch folder, or to `$MORPHO_SCREENSHOTS` when set (the docs' pictures:
//! `MORPHO_SCREENSHOTS=docs cargo test -p studio --test browser`).

mod common;

use headless_chrome::protocol::cdp::Page::CaptureScreenshotFormatOption;
use headless_chrome::{Browser, LaunchOptions, Tab};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";

fn browser(profile: &Path) -> Browser {
    assert!(
        Path::new(CHROMIUM).exists(),
        "{CHROMIUM} not found: install it with scripts/install-tools.sh (apt-get install chromium)"
    );
    let args: Vec<&OsStr> = [
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
    ]
    .iter()
    .map(OsStr::new)
    .collect();
    let opts = LaunchOptions::default_builder()
        .path(Some(PathBuf::from(CHROMIUM)))
        .headless(true)
        .sandbox(false)
        .window_size(Some((1400, 900)))
        .user_data_dir(Some(profile.to_path_buf()))
        .args(args)
        .idle_browser_timeout(Duration::from_secs(120))
        .build()
        .expect("launch options");
    Browser::new(opts).expect("chromium starts")
}

/// Evaluate a JS expression (promises awaited) to JSON.
fn eval(tab: &Tab, js: &str) -> serde_json::Value {
    // Through JSON text: arrays and objects come back by value.
    let wrapped =
        format!("Promise.resolve({js}).then(v => JSON.stringify(v === undefined ? null : v))");
    let r = tab
        .evaluate(&wrapped, true)
        .unwrap_or_else(|e| panic!("{js}: {e}"));
    let text = r.value.and_then(|v| v.as_str().map(String::from));
    serde_json::from_str(&text.unwrap_or_else(|| "null".into())).unwrap()
}

/// Wait (30 s at most) until `js` is true.
fn wait(tab: &Tab, js: &str) {
    let t0 = Instant::now();
    while eval(tab, js) != serde_json::Value::Bool(true) {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "timed out waiting for {js}; status: {}",
            eval(tab, "document.getElementById('status').textContent")
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn set_value(tab: &Tab, id: &str, v: &str) {
    eval(
        tab,
        &format!(
            "(() => {{ const e = document.getElementById('{id}'); e.value = {v:?}; \
             e.dispatchEvent(new Event('input')); e.dispatchEvent(new Event('change')); }})()"
        ),
    );
}

fn click(tab: &Tab, id: &str) {
    tab.find_element(&format!("#{id}"))
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .click()
        .unwrap();
}

/// Click canvas pixel (x, y) with the mouse (the page's zoom and pan taken into account).
fn click_canvas(tab: &Tab, x: f64, y: f64) {
    let r = eval(tab, &format!("window.studio.toScreen({x}, {y})"));
    let p = headless_chrome::browser::tab::point::Point {
        x: r[0].as_f64().unwrap(),
        y: r[1].as_f64().unwrap(),
    };
    tab.click_point(p).unwrap();
}

/// Pan the editor's view by dragging with the middle button (the page's own handlers).
fn pan_by(tab: &Tab, dx: f64, dy: f64) {
    eval(
        tab,
        &format!(
            "(() => {{ const c = document.getElementById('canvas'), r = c.getBoundingClientRect(); \
             const at = (x, y) => ({{ clientX: r.left + x, clientY: r.top + y, button: 1, bubbles: true }}); \
             c.dispatchEvent(new MouseEvent('mousedown', at(100, 100))); \
             window.dispatchEvent(new MouseEvent('mousemove', at(100 + {dx}, 100 + {dy}))); \
             window.dispatchEvent(new MouseEvent('mouseup', at(100 + {dx}, 100 + {dy}))); }})()"
        ),
    );
}

/// The red triangle's first vertex gets the normal (0.6, 0, 0.8), picked with the mouse in
/// select mode after panning the view; *fit* brings the view back.
const TILTED: [f64; 3] = [0.6, 0.0, 0.8];

fn edit_vertex_normal(tab: &Tab) {
    let pan0 = eval(tab, "window.studio.S.pan");
    pan_by(tab, 40.0, -24.0);
    let pan1 = eval(tab, "window.studio.S.pan");
    let f = |v: &serde_json::Value, i: usize| v[i].as_f64().unwrap();
    assert_eq!(
        (f(&pan1, 0) - f(&pan0, 0), f(&pan1, 1) - f(&pan0, 1)),
        (40.0, -24.0)
    );
    set_value(tab, "mode", "select");
    let (x, y) = RED.0[0];
    click_canvas(tab, x, y);
    assert_eq!(eval(tab, "window.studio.S.sel"), serde_json::json!([0, 0]));
    assert_eq!(
        eval(
            tab,
            "[document.getElementById('v-color').value, +document.getElementById('v-depth').value]"
        ),
        serde_json::json!([RED.1, RED.2]),
        "the vertex panel shows the picked vertex"
    );
    for (id, v) in ["v-nx", "v-ny", "v-nz"].iter().zip(TILTED) {
        set_value(tab, id, &v.to_string());
    }
    let n: Vec<f64> = eval(tab, "window.studio.S.doc.triangles[0].v[0].n")
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(n, TILTED);
    click(tab, "fit");
    assert_eq!(
        eval(tab, "window.studio.S.pan"),
        pan0,
        "fit centres the scene again"
    );
    set_value(tab, "mode", "draw");
}

fn screenshot(tab: &Tab, name: &str) {
    let png = tab
        .capture_screenshot(CaptureScreenshotFormatOption::Png, None, None, true)
        .unwrap();
    assert!(
        png.starts_with(b"\x89PNG"),
        "{name}: the screenshot is not a PNG"
    );
    let dir = match std::env::var_os("MORPHO_SCREENSHOTS") {
        // Relative to the workspace root, where the docs are.
        Some(d) => Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(d),
        None => Path::new(env!("CARGO_TARGET_TMPDIR")).to_path_buf(),
    };
    std::fs::write(dir.join(format!("studio-{name}.png")), png).unwrap();
}

/// The two triangles drawn: (pixel x, y) per vertex, colour, depth.
const RED: ([(f64, f64); 3], &str, f64) = ([(2.0, 2.0), (28.0, 4.0), (6.0, 26.0)], "#ff0000", 0.3);
const GREEN: ([(f64, f64); 3], &str, f64) =
    ([(10.0, 8.0), (30.0, 12.0), (14.0, 30.0)], "#00ff00", 0.7);

fn draw_triangles(tab: &Tab) {
    set_value(tab, "doc-w", "32");
    set_value(tab, "doc-h", "32");
    click(tab, "clear");
    for (pts, colour, depth) in [RED, GREEN] {
        set_value(tab, "color", colour);
        set_value(tab, "depth", &depth.to_string());
        for (x, y) in pts {
            click_canvas(tab, x, y);
        }
    }
    assert_eq!(eval(tab, "window.studio.S.doc.triangles.length"), 2);
    // Undo takes the green one away, redo brings it back.
    click(tab, "undo");
    assert_eq!(eval(tab, "window.studio.S.doc.triangles.length"), 1);
    click(tab, "redo");
    assert_eq!(eval(tab, "window.studio.S.doc.triangles.length"), 2);
}

/// The saved `.tri`: the window, and each vertex as clicked (world y = 32 − pixel y).
fn check_tri(path: &Path) {
    let mesh = scene::load_scene(&path.to_string_lossy()).expect("the saved file reads back");
    let vp = mesh.viewport.expect("Coordenadas written");
    assert_eq!((vp.xmin, vp.xmax, vp.ymin, vp.ymax), (0.0, 32.0, 0.0, 32.0));
    assert_eq!((vp.width, vp.height), (32, 32));
    let tris: Vec<_> = mesh.triangles().collect();
    assert_eq!(tris.len(), 2);
    for (t, (pts, colour, depth)) in tris.iter().zip([RED, GREEN]) {
        let rgb =
            [1, 3, 5].map(|i| u8::from_str_radix(&colour[i..i + 2], 16).unwrap() as f64 / 255.0);
        for k in 0..3 {
            assert_eq!(t.pos[k], [pts[k].0, 32.0 - pts[k].1, depth], "vertex {k}");
            assert_eq!(t.color[k], rgb);
            let n = if (colour, k) == (RED.1, 0) {
                TILTED
            } else {
                [0.0, 0.0, 1.0]
            };
            assert_eq!(t.normal[k], n, "vertex {k}'s normal");
        }
    }
}

/// The shown kernel image, pixel for pixel, against `morpho render FILE` (library call).
fn check_render(tab: &Tab, path: &Path) {
    click(tab, "tab-render");
    click(tab, "render");
    wait(tab, "document.body.dataset.render === 'done'");
    let shown = eval(tab, "window.studio.imagePixels('img-image')");
    let out = kernels::render(&path.to_string_lossy(), &kernels::RenderOptions::default())
        .expect("morpho render of the saved file");
    let fb = &out.framebuffer;
    assert_eq!(
        (shown["width"].as_u64(), shown["height"].as_u64()),
        (Some(32), Some(32))
    );
    let rgb: Vec<u8> = shown["rgb"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as u8)
        .collect();
    assert_eq!(rgb, fb.color, "the shown image is the kernel's");
    // The overlap shows the nearer (green, depth 0.7) triangle: green dominant at (14, 14).
    let p = fb.pixel(14, 14).unwrap();
    assert!(
        p[1] > 0 && p[0] == 0,
        "overlap pixel {p:?} should be the green triangle's"
    );
    let report = eval(tab, "document.getElementById('report').textContent");
    assert!(
        report.as_str().unwrap().contains("cycles"),
        "report: {report}"
    );
}

fn check_malformed_ply(tab: &Tab, dir: &Path) {
    click(tab, "tab-editor");
    let bad = dir.join("bad.ply");
    std::fs::write(
        &bad,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n3\n",
    )
    .unwrap();
    let input = tab.find_element("#upload").unwrap();
    input.set_input_files(&[&bad.to_string_lossy()]).unwrap();
    wait(
        tab,
        "document.getElementById('status').className === 'error' && \
         document.getElementById('status').textContent.includes('bad.ply:5:1')",
    );
    let msg = eval(tab, "document.getElementById('status').textContent");
    assert_eq!(msg, "bad.ply:5:1: missing vertex property `y`");
    // The scene on the canvas is unchanged.
    assert_eq!(eval(tab, "window.studio.S.doc.triangles.length"), 2);
}

/// Step the array view 10 cycles, then to cycle 4000; every cell against the model's own
/// machine stepped as far.
fn check_array(tab: &Tab, path: &Path) {
    click(tab, "tab-array");
    click(tab, "a-start");
    wait(tab, "document.body.dataset.cycle === '0'");
    set_value(tab, "a-n", "10");
    click(tab, "a-stepn");
    wait(tab, "document.body.dataset.cycle === '10'");
    let mut opts = kernels::RenderOptions::default();
    opts.report.compare = false;
    let mut m = studio::array::kernel_machine(&path.to_string_lossy(), &opts).unwrap();
    let cells_match = |tab: &Tab, m: &model::sim::Machine| {
        let shown = eval(tab, "window.studio.S.array.cells.map(c => c.regs)");
        for i in 0..64 {
            let regs: Vec<u16> = shown[i]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap() as u16)
                .collect();
            assert_eq!(
                regs,
                m.module().cell(i).regs,
                "cell {i} at cycle {}",
                m.cycle()
            );
        }
    };
    for _ in 0..10 {
        m.step().unwrap();
    }
    cells_match(tab, &m);
    assert_eq!(eval(tab, "window.studio.S.array.risc.pc"), m.risc().pc);
    set_value(tab, "a-cycle", "4000");
    click(tab, "a-to");
    wait(tab, "document.body.dataset.cycle === '4000'");
    while m.cycle() < 4000 {
        m.step().unwrap();
    }
    cells_match(tab, &m);
    assert!(
        (0..64).any(|i| m.module().cell(i).regs.iter().any(|r| *r != 0)),
        "by cycle 4000 the cells hold data (the check is not of zeros)"
    );
    // The panel of cell 0 shows its registers as the model has them.
    let panel = eval(tab, "document.getElementById('a-cell').textContent");
    let r0 = format!("r0 = {}", m.module().cell(0).regs[0]);
    assert!(panel.as_str().unwrap().contains(&r0), "{panel}");
}

fn check_waves(tab: &Tab) {
    click(tab, "tab-waves");
    wait(
        tab,
        "document.getElementById('w-signals').options.length > 100",
    );
    click(tab, "w-show");
    wait(tab, "document.body.dataset.waves === 'shown'");
    let texts = eval(
        tab,
        "[...document.querySelectorAll('#waves svg text')].map(t => t.textContent).join(' ')",
    );
    assert!(
        texts.as_str().unwrap().contains("morpho.risc.pc"),
        "{texts}"
    );
    let vcd = eval(
        tab,
        "fetch('/api/waves.vcd').then(r => r.text()).then(t => t.slice(0, 400))",
    );
    assert!(vcd.as_str().unwrap().contains("$timescale"), "{vcd}");
}

#[test]
fn studio_in_chromium() {
    let dir = common::fresh_dir("browser");
    let profile = common::fresh_dir("chromium-profile");
    let s = common::start(&dir);
    let b = browser(&profile);
    let tab = b.new_tab().unwrap();
    tab.navigate_to(&s.url())
        .unwrap()
        .wait_until_navigated()
        .unwrap();
    wait(&tab, "document.body.dataset.ready === '1'");

    draw_triangles(&tab);
    edit_vertex_normal(&tab);
    set_value(&tab, "path", "two.tri");
    click(&tab, "save");
    wait(
        &tab,
        "document.getElementById('status').textContent.startsWith('saved two.tri')",
    );
    let path = dir.join("two.tri");
    check_tri(&path);
    screenshot(&tab, "editor");

    check_render(&tab, &path);
    screenshot(&tab, "render");
    check_malformed_ply(&tab, &dir);
    check_array(&tab, &path);
    screenshot(&tab, "array");
    check_waves(&tab);
    screenshot(&tab, "waves");

    drop(tab);
    drop(b);
    s.stop();
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&profile);
}
