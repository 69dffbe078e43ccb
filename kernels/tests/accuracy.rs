//! `kernels::accuracy` (docs/kernels.md §11): the grid, its error measures, the Pareto
//! front and the plot; S and F as parameters, unsafe values rejected. ~4 s (test profile).

use kernels::studies::accuracy::{mark_pareto, run, Grid};
use kernels::{render, KernelError, RenderOptions, SetupOptions, Strategy};
use scene::Shading;

#[test]
fn grid_rows_errors_and_front() {
    let mut base = RenderOptions::default();
    base.front.size = Some((96, 96));
    let grid = Grid {
        strategies: vec![Strategy::S2],
        subpixel_drops: vec![0, 2],
        frac_bits: vec![10, 3],
        shadings: vec![Shading::Gouraud, Shading::Flat],
        planes: vec![false, true],
    };
    let mut seen = 0;
    let rep = run(
        &["builtin:icosphere:1".to_string()],
        &base,
        &grid,
        |d, t| {
            assert!(d <= t);
            seen = d;
        },
    )
    .expect("grid runs");
    assert_eq!(rep.rows.len(), 16);
    assert_eq!(seen, 16);
    for r in &rep.rows {
        assert_eq!(r.overflow_events, 0, "{}", r.label());
        assert!(r.cycles > 0 && r.wall_seconds > 0.0);
        if r.subpixel_bits == 4 {
            // The finest S is the reference's grid: same coverage, the 1-LSB datapath.
            assert_eq!(r.error.coverage_mismatches, 0, "{}", r.label());
            if r.frac_bits == 10 {
                assert!(r.error.max_abs_error <= 1, "{}", r.label());
                // The host's planes: 2 units; the cells' (§3.3): 12.
                let bound = if r.planes == "host" { 2.0 } else { 12.0 };
                assert!(r.error.depth_max_error <= bound, "{}", r.label());
            }
        } else {
            // S = 2 snaps differently from the reference grid.
            assert!(r.error.coverage_mismatches > 0, "{}", r.label());
        }
        let e = &r.error;
        assert_eq!(e.max_abs_error, *e.max_abs_error_rgb.iter().max().unwrap());
    }
    // Flat rows ran the specialised kernel: fewer cycles than Gouraud at the same S, F.
    let find = |sh: &str| {
        rep.rows
            .iter()
            .find(|r| {
                r.shading == sh && r.subpixel_bits == 4 && r.frac_bits == 10 && r.planes == "host"
            })
            .unwrap()
    };
    assert!(find("flat").cycles < find("gouraud").cycles);
    assert!(rep.rows.iter().any(|r| r.pareto));
    // Specialisation rows: identical images, flat saves contexts.
    assert_eq!(rep.specialisation.len(), 2);
    for sv in &rep.specialisation {
        assert!(sv.identical, "{}", sv.shading);
    }
    let flat = rep
        .specialisation
        .iter()
        .find(|s| s.shading == "flat")
        .unwrap();
    assert!(flat.contexts.1 < flat.general_contexts.1 && flat.cycles < flat.general_cycles);
    let svg = rep.svg();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for needle in [
        "simulated cycles",
        "PSNR (dB",
        "Pareto front",
        "stroke-dasharray",
    ] {
        assert!(svg.contains(needle), "{needle}");
    }
    assert!(rep.table().lines().count() >= 1 + 8 + 2);
}

#[test]
fn pareto_front_is_the_non_dominated_set() {
    let mut base = RenderOptions::default();
    base.front.size = Some((64, 64));
    let grid = Grid {
        strategies: vec![Strategy::S2],
        subpixel_drops: vec![0],
        frac_bits: vec![10],
        shadings: vec![Shading::Gouraud],
        planes: vec![false],
    };
    let mut rows = run(&["builtin:triangle".to_string()], &base, &grid, |_, _| {})
        .expect("runs")
        .rows;
    let proto = rows.pop().unwrap();
    // (cycles, PSNR): a dominates c; b and a trade off; d equals a.
    let mk = |c: u64, p: f64| {
        let mut r = proto.clone();
        r.cycles = c;
        r.psnr_vs_gouraud_db = p;
        r
    };
    let mut v = vec![
        mk(100, 50.0),
        mk(80, 40.0),
        mk(120, 45.0),
        mk(100, 50.0),
        mk(90, 30.0),
    ];
    mark_pareto(&mut v);
    let front: Vec<bool> = v.iter().map(|r| r.pareto).collect();
    assert_eq!(front, [true, true, false, true, false]);
}

#[test]
fn subpixel_and_fraction_bits_are_parameters_with_safe_ranges() {
    let go = |s: Option<u32>, f: u32, size: u32| {
        render("builtin:icosphere:1", &{
            let mut o = RenderOptions {
                setup: SetupOptions {
                    frac_bits: f,
                    ..Default::default()
                },
                ..Default::default()
            };
            o.front.size = Some((size, size));
            o.front.subpixel_bits = s;
            o
        })
    };
    for (s, f) in [(1, 10), (2, 1), (3, 5), (4, 10), (4, 1)] {
        let out = go(Some(s), f, 64).unwrap_or_else(|e| panic!("S {s} F {f}: {e}"));
        let k = out.report.kernel.unwrap();
        assert_eq!(k.overflow_events, 0, "S {s} F {f}");
        assert_eq!((out.report.subpixel_bits, out.report.frac_bits), (s, f));
        // Compared at its own S: the coverage is the reference's.
        assert_eq!(
            out.report.error.unwrap().coverage_mismatches,
            0,
            "S {s} F {f}"
        );
    }
    for (s, f, size) in [
        (Some(5), 10, 64),
        (Some(0), 10, 64),
        (Some(4), 10, 2100),
        (None, 11, 64),
        (None, 0, 64),
    ] {
        match go(s, f, size) {
            Err(KernelError::Unsupported(m)) => assert!(m.contains("safe range"), "{m}"),
            Err(e) => panic!("S {s:?} F {f}: wrong error {e}"),
            Ok(_) => panic!("S {s:?} F {f} at {size}: accepted"),
        }
    }
}
