//! Scene-specialised kernels (docs/kernels.md §10): on scenes that trigger each switch,
//! the specialised kernel's colour and depth buffers are bit-identical to the general
//! kernel's, and it uses fewer contexts and cycles. ~3 s (test profile).

use kernels::{render, RenderOptions, Strategy};
use scene::Shading;

struct Run {
    colour: Vec<u8>,
    depth: Vec<u16>,
    cycles: u64,
    contexts: (usize, usize),
    interpolate: [bool; 4],
    overflows: u64,
}

fn run(spec: &str, shading: Shading, strategy: Strategy, full: bool) -> Run {
    let out = render(spec, &options(Some((96, 96)), shading, strategy, full))
        .unwrap_or_else(|e| panic!("{spec}: {e}"));
    let k = out.report.kernel.expect("kernel stats");
    let sp = out.report.specialisation.expect("specialisation");
    if full {
        assert!(!sp.specialised && sp.interpolate == [true; 4]);
    }
    Run {
        colour: out.framebuffer.color,
        depth: out.depth.expect("depth"),
        cycles: k.cycles,
        contexts: (k.contexts_row, k.contexts_col),
        interpolate: sp.interpolate,
        overflows: k.overflow_events,
    }
}

/// Specialised vs general on one scene: identical buffers, fewer contexts and cycles; the
/// channels the specialised kernel interpolates are `want`.
fn check(spec: &str, shading: Shading, want: [bool; 4]) {
    for strategy in [Strategy::S1, Strategy::S2] {
        let g = run(spec, shading, strategy, true);
        let s = run(spec, shading, strategy, false);
        assert_eq!(s.interpolate, want, "{spec} {shading:?}: switches");
        assert!(
            s.colour == g.colour,
            "{spec} {shading:?} {strategy:?}: colours differ"
        );
        assert!(
            s.depth == g.depth,
            "{spec} {shading:?} {strategy:?}: depths differ"
        );
        assert!(g.depth.iter().any(|&z| z > 0), "{spec}: nothing drawn");
        assert!(
            s.contexts.1 < g.contexts.1,
            "{spec}: column contexts {:?} vs {:?}",
            s.contexts,
            g.contexts
        );
        assert!(
            s.cycles < g.cycles,
            "{spec}: cycles {} vs {}",
            s.cycles,
            g.cycles
        );
        assert_eq!(s.overflows + g.overflows, 0);
    }
}

/// Default options at `size`, `shading`, `strategy`, the full kernel or not, no reference.
fn options(
    size: Option<(u32, u32)>,
    shading: Shading,
    strategy: Strategy,
    full: bool,
) -> RenderOptions {
    let mut o = RenderOptions::default();
    o.front.size = size;
    o.front.shading = shading;
    o.batch.strategy = strategy;
    o.kernel.full_kernel = full;
    o.report.compare = false;
    o
}

#[test]
fn flat_shading_drops_colour_interpolation() {
    // One colour per triangle; depth still varies across the sphere.
    check(
        "builtin:icosphere:1",
        Shading::Flat,
        [true, false, false, false],
    );
}

#[test]
fn screen_parallel_flat_triangle_drops_everything() {
    // z = 0 plane, one colour per triangle: no channel is interpolated.
    check("builtin:fan", Shading::Flat, [false, false, false, false]);
}

#[test]
fn screen_parallel_gouraud_triangle_drops_depth_interpolation() {
    // z = 0 plane with red, green and blue corners: colours interpolated, depth constant.
    check(
        "builtin:triangle",
        Shading::Gouraud,
        [false, true, true, true],
    );
}

#[test]
fn specialised_kernel_with_coarse_fraction_bits() {
    // The switches do not depend on F: F = 4 flat, bit-identical to the general F = 4.
    let go = |full: bool| {
        render(
            "builtin:icosphere:1",
            &RenderOptions {
                setup: kernels::SetupOptions {
                    frac_bits: 4,
                    ..Default::default()
                },
                ..options(Some((64, 64)), Shading::Flat, Strategy::S2, full)
            },
        )
        .expect("renders")
    };
    let (s, g) = (go(false), go(true));
    assert!(s.framebuffer.color == g.framebuffer.color && s.depth == g.depth);
    assert!(s.report.specialisation.unwrap().specialised);
}

#[test]
fn gouraud_scene_that_needs_everything_keeps_the_general_kernel() {
    let s = run("builtin:triangle", Shading::Gouraud, Strategy::S2, false);
    assert_eq!(
        s.interpolate,
        [false, true, true, true],
        "z = 0 plane: depth constant"
    );
    let s = run("builtin:icosphere:1", Shading::Gouraud, Strategy::S2, false);
    assert_eq!(s.interpolate, [true; 4]);
}

#[test]
fn chunked_scene_runs_the_general_kernel() {
    // The kernel is built at the first chunk, before the later pieces are known: a scene
    // of several chunks gets the general (re-entrant) kernel, with the same image.
    let go = |chunk_batches: usize| {
        render("builtin:icosphere:2", &{
            let mut o = options(Some((64, 64)), Shading::Flat, Strategy::S2, false);
            o.batch.chunk_batches = chunk_batches;
            o
        })
        .expect("renders")
    };
    let (one, many) = (go(kernels::render::CHUNK_BATCHES), go(2));
    assert_eq!(one.report.kernel.as_ref().unwrap().chunks, 1);
    assert!(many.report.kernel.as_ref().unwrap().chunks > 1);
    let (a, b) = (
        one.report.specialisation.as_ref().unwrap(),
        many.report.specialisation.as_ref().unwrap(),
    );
    assert!(a.specialised && a.interpolate == [true, false, false, false]);
    assert!(!b.specialised && b.interpolate == [true; 4] && b.features.is_empty());
    assert!(one.framebuffer.color == many.framebuffer.color && one.depth == many.depth);
    assert!(many
        .report
        .summary()
        .contains("chunked scene: not specialised"));
}
