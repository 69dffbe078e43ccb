//! The stiff and extreme suite (docs/kernels.md §12) on the model, strategies 1 and 2:
//! per case zero 16-bit overflow events, the reference's coverage, colour within 1 LSB,
//! non-finite input rejected at load, the depth-tie winner, the host's setup only where the
//! cells cannot do it. ~3 s (test profile).

use kernels::studies::stiff::{
    cases, render_case, render_case_on, run_case, run_case_on, run_case_with, Case, Expect,
};
use kernels::Strategy;

fn get(name: &str) -> Case {
    cases()
        .into_iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no case {name}"))
}

#[test]
fn every_case_passes_with_the_cells_planes() {
    // The same checks with the cells' attribute planes (docs/kernels.md §3.3); a batch
    // whose pieces they cannot set up keeps the host's planes.
    let mut planes = 0;
    for c in cases() {
        for s in [Strategy::S1, Strategy::S2] {
            let r = run_case_with(&c, s, true).unwrap_or_else(|e| panic!("{} {s:?}: {e}", c.name));
            assert_eq!(r.overflow_events, 0, "{}: overflow events", c.name);
            assert!(r.pass, "{} {s:?}: {r:?}", c.name);
            planes += r.batches_planes;
        }
    }
    assert!(planes > 0);
}

#[test]
fn every_case_matches_the_reference_without_overflow() {
    for c in cases() {
        for s in [Strategy::S1, Strategy::S2] {
            let r = run_case(&c, s).unwrap_or_else(|e| panic!("{} {s:?}: {e}", c.name));
            assert_eq!(r.overflow_events, 0, "{}: overflow events", c.name);
            assert!(r.pass, "{} {s:?}: {r:?}", c.name);
            // The cells set up every batch but the one whose vertex lies 20 000 px off
            // screen, beyond the 16-bit grid: that one falls back to the host's setup.
            if c.name == "far-off-screen" {
                assert!(r.batches_host > 0, "{}: {r:?}", c.name);
            } else {
                assert_eq!(r.batches_host, 0, "{}: host-mode batches", c.name);
            }
            match c.expect {
                Expect::Match => {
                    assert_eq!(r.coverage_mismatches, 0, "{}", c.name);
                    assert!(r.max_abs_error <= 1, "{}: {}", c.name, r.max_abs_error);
                }
                Expect::Empty => {
                    assert_eq!((r.triangles_rasterized, r.fragments), (0, 0), "{}", c.name);
                    // An empty scene still clears to the background: identical image.
                    assert_eq!(r.max_abs_error, 0, "{}", c.name);
                }
                Expect::TieAnyWinner => {
                    assert_eq!(r.coverage_mismatches, 0, "{}", c.name);
                }
                Expect::LoadError => {
                    let e = r.error.as_deref().unwrap_or("");
                    assert!(e.contains("non-finite"), "{}: {e}", c.name);
                    // file:line:col context.
                    assert!(e.contains(".tri:3:"), "{}: {e}", c.name);
                }
            }
        }
    }
}

/// `ztie` (docs/architecture.md §7): depth ties go to the first submitted triangle, so the
/// coplanar overlap, two different triangles tied over 379 pixels, is the reference's image
/// exactly on both strategies, and every other case still passes.
#[test]
fn ztie_resolves_coplanar_ties_as_the_reference() {
    let ztie = model::arch::Arch::parse("ztie").unwrap();
    let c = get("coplanar-overlap");
    for s in [Strategy::S1, Strategy::S2] {
        let out = render_case_on(&c, s, false, ztie).expect("render");
        let r = out.reference.as_ref().expect("reference");
        assert!(
            out.framebuffer.color == r.color,
            "{s:?}: differs from the reference"
        );
        let base = render_case(&c, s).expect("base");
        assert!(
            base.framebuffer.color != r.color,
            "{s:?}: the base machine differs (the tie)"
        );
    }
    for c in cases() {
        for s in [Strategy::S1, Strategy::S2] {
            let r =
                run_case_on(&c, s, false, ztie).unwrap_or_else(|e| panic!("{} {s:?}: {e}", c.name));
            assert!(r.pass, "{} {s:?} on ztie: {r:?}", c.name);
            if c.expect == Expect::TieAnyWinner {
                assert_eq!((r.max_abs_error, r.pixels_differing), (0, 0), "{}", c.name);
            }
        }
    }
}

#[test]
fn depth_tie_first_drawn_wins_on_both_strategies() {
    let c = get("coincident");
    let a = render_case(&c, Strategy::S1).expect("s1");
    let b = render_case(&c, Strategy::S2).expect("s2");
    assert!(
        a.framebuffer.color == b.framebuffer.color,
        "strategies differ"
    );
    assert!(a.depth == b.depth);
    let r = a.reference.expect("reference");
    assert!(
        a.framebuffer.color == r.color,
        "kernel differs from reference"
    );
    // The first triangle (red) wins every tied pixel: no green pixel anywhere.
    let px = a
        .framebuffer
        .color
        .chunks(3)
        .filter(|p| p[0] > 0 || p[1] > 0);
    let (mut red, mut green) = (0, 0);
    for p in px {
        if p[0] > p[1] {
            red += 1;
        } else {
            green += 1;
        }
    }
    assert!(red > 1000 && green == 0, "red {red}, green {green}");
}

#[test]
fn huge_light_saturates_and_zero_light_is_black() {
    let out = render_case(&get("huge-light"), Strategy::S2).expect("huge");
    let depth = out.depth.as_ref().expect("depth");
    let covered: Vec<&[u8]> = out
        .framebuffer
        .color
        .chunks(3)
        .zip(depth)
        .filter(|(_, &z)| z > 0)
        .map(|(c, _)| c)
        .collect();
    assert!(!covered.is_empty());
    assert!(
        covered.iter().all(|c| c == &[255, 255, 255]),
        "not saturated"
    );
    let out = render_case(&get("zero-light"), Strategy::S2).expect("zero");
    assert!(out.framebuffer.color.iter().all(|&c| c == 0));
    assert!(out.depth.expect("depth").iter().any(|&z| z > 0), "covered");
}

#[test]
fn non_finite_ply_vertex_is_rejected_at_load() {
    let p = std::env::temp_dir().join(format!("morpho-stiff-nan-{}.ply", std::process::id()));
    std::fs::write(
        &p,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
         0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
    )
    .unwrap();
    let r = kernels::render(&p.to_string_lossy(), &kernels::RenderOptions::default());
    let _ = std::fs::remove_file(&p);
    match r {
        Err(kernels::KernelError::Scene(e)) => {
            let m = e.to_string();
            assert!(m.contains("non-finite") && m.contains(".ply:"), "{m}");
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("NaN vertex accepted"),
    }
}
