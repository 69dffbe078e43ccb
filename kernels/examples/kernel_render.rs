//! `cargo run -p kernels --release --example kernel_render -- SPEC WxH [1|2] [out.png]`
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let spec = a.get(1).map(String::as_str).unwrap_or("builtin:triangle");
    let size = a
        .get(2)
        .and_then(|s| s.split_once('x'))
        .map(|(w, h)| (w.parse().unwrap(), h.parse().unwrap()));
    let strategy = match a.get(3).map(String::as_str) {
        Some("1") => kernels::Strategy::S1,
        _ => kernels::Strategy::S2,
    };
    let refill = match std::env::var("REFILL").ok().as_deref() {
        Some("sync") => kernels::gen::Refill::Sync,
        Some(k) => kernels::gen::Refill::Async(k.parse().unwrap()),
        None => kernels::gen::Refill::Sync,
    };
    let mut opts = kernels::RenderOptions::default();
    opts.front.size = size;
    opts.batch.strategy = strategy;
    opts.kernel.refill = refill;
    opts.run.profile = std::env::var("PROFILE").is_ok();
    opts.kernel.unroll = std::env::var("UNROLL")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    opts.batch.sort = std::env::var("NOSORT")
        .map(|v| v.is_empty())
        .unwrap_or(true);
    let t = std::time::Instant::now();
    match kernels::render(spec, &opts) {
        Ok(out) => {
            print!("{}", out.report.summary());
            eprintln!("host time {:.2} s", t.elapsed().as_secs_f64());
            if let Some(p) = a.get(4) {
                out.framebuffer.write_png(std::path::Path::new(p)).unwrap();
                if let Some(r) = &out.reference {
                    r.write_png(std::path::Path::new(&format!("{p}.ref.png")))
                        .unwrap();
                }
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
