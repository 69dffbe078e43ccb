//! Renders a scene with the reference renderer and prints the counters.
//!
//! `cargo run -p scene --release --example render -- SPEC OUT.png [WxH] [PROJECTION] [SHADING]`
//! e.g. `builtin:icosphere:4 ball.png 1024x1024 front gouraud`. Set
//! `REPEAT=N` to render N times and report the fastest run (the machine
//! is shared, so single timings are noisy).

use scene::{render_scene, Projection, RenderSettings, Shading};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spec = args
        .first()
        .map(String::as_str)
        .unwrap_or("builtin:icosphere:4");
    let out = args.get(1).map(String::as_str).unwrap_or("render.png");
    let size = args
        .get(2)
        .and_then(|s| s.split_once('x'))
        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
        .unwrap_or((1024, 1024));
    let projection = match args.get(3) {
        Some(p) => match Projection::parse(p) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        },
        None => Projection::orthographic(scene::View::Front),
    };
    let shading = args
        .get(4)
        .and_then(|s| Shading::parse(s))
        .unwrap_or(Shading::Gouraud);
    let settings = RenderSettings {
        projection,
        size: Some(size),
        shading,
        ..Default::default()
    };
    let repeat: usize = std::env::var("REPEAT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut best: Option<scene::RenderOutput> = None;
    for _ in 0..repeat.max(1) {
        match render_scene(spec, &settings) {
            Ok(r) => {
                if best
                    .as_ref()
                    .is_none_or(|b| r.stats.render_seconds < b.stats.render_seconds)
                {
                    best = Some(r);
                }
            }
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
    }
    match best.ok_or(()) {
        Ok(r) => {
            let s = &r.stats;
            println!(
                "{spec}: {}x{} {:?} {:?}: {} triangles, {} fragments, {} pixels written, \
                 render {:.4} s, read {:.4} s: {:.1} Mpixel/s (fragments), {:.2} Mtriangles/s",
                size.0,
                size.1,
                projection,
                shading,
                s.triangles_in,
                s.fragments,
                s.pixels_written,
                s.render_seconds,
                s.read_seconds,
                s.mpixels_per_second(),
                s.mtriangles_per_second()
            );
            if let Err(e) = r.framebuffer.write_png(std::path::Path::new(out)) {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
        Err(()) => unreachable!("at least one render ran"),
    }
}
