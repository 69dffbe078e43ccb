//! Prints a hash of the kernel's Z-buffer (depths and colours) for a few scenes, both
//! strategies: used to check that kernel changes leave images bit-identical.
use kernels::{render, RenderOptions, Strategy};
use std::hash::{Hash, Hasher};

fn main() {
    for (spec, size) in [
        ("builtin:triangle", (64, 64)),
        ("builtin:overlap", (64, 64)),
        ("builtin:fan", (96, 80)),
        ("builtin:icosphere:2", (256, 256)),
        ("builtin:icosphere:3", (200, 150)),
    ] {
        for s in [Strategy::S1, Strategy::S2] {
            let mut opts = RenderOptions::default();
            opts.front.size = Some(size);
            opts.batch.strategy = s;
            let out = render(spec, &opts).expect("render");
            let mut h = std::collections::hash_map::DefaultHasher::new();
            out.framebuffer.color.hash(&mut h);
            out.depth.hash(&mut h);
            println!(
                "{spec} {}x{} S{}: {:016x} cycles {}",
                size.0,
                size.1,
                s.number(),
                h.finish(),
                out.report.kernel.as_ref().map_or(0, |k| k.cycles)
            );
        }
    }
}
