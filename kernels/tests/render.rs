//! The kernel on the model against the reference renderer: both strategies, the built-in
//! scenes at small sizes. Coverage must be identical, ≥ 99.5 % of covered pixels identical
//! and the rest within 1 LSB, no 16-bit overflow, no Z-port conflict.

use kernels::{render, Engine, RenderOptions, Strategy};

fn run(spec: &str, size: (u32, u32), strategy: Strategy) -> kernels::RenderOutput {
    let mut opts = RenderOptions::default();
    opts.front.size = Some(size);
    opts.batch.strategy = strategy;
    render(spec, &opts).unwrap_or_else(|e| panic!("{spec}: {e}"))
}

fn check(spec: &str, size: (u32, u32), strategy: Strategy) -> kernels::RenderOutput {
    let out = run(spec, size, strategy);
    let r = &out.report;
    let k = r.kernel.as_ref().expect("kernel stats");
    let e = r.error.as_ref().expect("comparison");
    let tag = format!("{spec} {}x{} S{}", size.0, size.1, strategy.number());
    assert_eq!(e.coverage_mismatches, 0, "{tag}: coverage");
    assert_eq!(k.fragments, e.reference_fragments, "{tag}: fragments");
    assert!(e.max_abs_error <= 1, "{tag}: max error {}", e.max_abs_error);
    assert!(
        e.covered_differing_pct <= 0.5,
        "{tag}: {:.3}% of covered pixels differ",
        e.covered_differing_pct
    );
    assert_eq!(k.overflow_events, 0, "{tag}: 16-bit overflows");
    assert_eq!(k.z_conflicts, 0, "{tag}: Z-port conflicts");
    assert_eq!(k.z_clipped, 0, "{tag}: fragments sent off screen");
    out
}

#[test]
fn triangle_both_strategies() {
    for s in [Strategy::S2, Strategy::S1] {
        check("builtin:triangle", (64, 64), s);
        check("builtin:triangle", (96, 40), s);
    }
}

#[test]
fn overlap_keeps_the_closer_triangle() {
    for s in [Strategy::S2, Strategy::S1] {
        let out = check("builtin:overlap", (64, 64), s);
        // The green triangle (z = +0.5) is drawn first and closer: where the two overlap the
        // pixel is green; the image equality with the reference checks every pixel, this
        // checks that the overlap exists and went the right way.
        let fb = &out.framebuffer;
        let green = fb.color.chunks(3).filter(|p| p[1] > p[0]).count();
        let red = fb.color.chunks(3).filter(|p| p[0] > p[1]).count();
        assert!(green > 0 && red > 0, "green {green}, red {red}");
        let e = out.report.error.as_ref().unwrap();
        assert_eq!(e.pixels_differing, 0, "Z-test: overlap image differs");
    }
}

#[test]
fn fan_shares_edges_exactly() {
    for s in [Strategy::S2, Strategy::S1] {
        check("builtin:fan", (64, 64), s);
    }
}

#[test]
fn icosphere_both_strategies() {
    for s in [Strategy::S2, Strategy::S1] {
        check("builtin:icosphere:2", (64, 64), s);
        check("builtin:icosphere:2", (80, 48), s);
    }
}

#[test]
fn strategies_render_the_same_image() {
    // Both strategies send the same fragments (in a different order); with no depth ties
    // the Z-buffers agree exactly.
    let a = run("builtin:icosphere:2", (48, 48), Strategy::S2);
    let b = run("builtin:icosphere:2", (48, 48), Strategy::S1);
    assert_eq!(a.framebuffer.color, b.framebuffer.color);
    assert_eq!(a.depth, b.depth);
}

#[test]
fn machine_matches_the_software_replica() {
    // The model's Z-buffer equals a software Z-buffer fed by the bit-exact replica of the
    // cell arithmetic (kernels::emu), fragment by fragment.
    use kernels::setup::{setup_triangle, SetupOptions};
    let (w, h) = (64u32, 64u32);
    let out = run("builtin:icosphere:2", (w, h), Strategy::S2);
    let mesh = scene::load_scene("builtin:icosphere:2").unwrap();
    let stream = scene::open_scene("builtin:icosphere:2").unwrap();
    let cam = scene::Camera::for_scene(
        &scene::Projection::orthographic(scene::View::Front),
        &stream.bounds,
        None,
        Some((w, h)),
        0.05,
    )
    .unwrap();
    let light = scene::Lighting::default_for(&cam);
    let bits = kernels::format::subpixel_bits(w, h);
    let r = scene::Renderer::new(
        &cam,
        &light,
        scene::RenderOptions {
            subpixel_bits: bits,
            ..Default::default()
        },
    )
    .unwrap();
    let mut z = vec![0u16; (w * h) as usize];
    let mut c = vec![kernels::format::clear_word([0, 0, 0]); (w * h) as usize];
    let (mut st, mut stats) = (Vec::new(), Default::default());
    for t in mesh.triangles() {
        st.clear();
        r.prepare(&t, &mut st, &mut stats);
        for s in &st {
            for (_, p) in setup_triangle(s, w, h, &SetupOptions::default()).unwrap() {
                kernels::emu::run_piece(&p, |f| {
                    let i = f.y as usize * w as usize + f.x as usize;
                    if f.z > z[i] {
                        z[i] = f.z;
                        c[i] = f.colour;
                    }
                });
            }
        }
    }
    assert_eq!(out.depth.as_deref(), Some(&z[..]));
    let rgb: Vec<u8> = c
        .iter()
        .flat_map(|&w| kernels::format::unbias_colour(w))
        .collect();
    assert_eq!(out.framebuffer.color, rgb);
}

#[test]
fn reference_engine_and_errors() {
    let mut opts = RenderOptions {
        engine: Engine::Reference,
        ..RenderOptions::default()
    };
    opts.front.size = Some((32, 32));
    let out = render("builtin:triangle", &opts).unwrap();
    assert!(out.report.kernel.is_none());
    let bad = render("builtin:nope", &RenderOptions::default());
    assert!(matches!(bad, Err(kernels::KernelError::Scene(_))));
    let mut phong = RenderOptions::default();
    phong.front.shading = scene::Shading::Phong;
    assert!(matches!(
        render("builtin:triangle", &phong),
        Err(kernels::KernelError::Unsupported(_))
    ));
}

#[test]
fn asynchronous_refill_renders_the_same() {
    // Parking active cells (PBRAN L3) while finished ones take their row step must not
    // disturb them: the row step only reads the frame buffer.
    use kernels::gen::Refill;
    let base = run("builtin:icosphere:2", (64, 64), Strategy::S2);
    for (s, k) in [(Strategy::S2, 1), (Strategy::S1, 2), (Strategy::S2, 3)] {
        let mut opts = RenderOptions::default();
        opts.front.size = Some((64, 64));
        opts.batch.strategy = s;
        opts.kernel.refill = Refill::Async(k);
        let out = render("builtin:icosphere:2", &opts).unwrap();
        let e = out.report.error.as_ref().unwrap();
        assert_eq!(e.coverage_mismatches, 0);
        assert_eq!(out.report.kernel.as_ref().unwrap().overflow_events, 0);
        assert_eq!(out.depth, base.depth, "async:{k} S{}", s.number());
    }
}
