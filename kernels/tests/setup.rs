//! Setup + cell arithmetic (software replica) against the reference rasteriser: exact
//! coverage and colour/depth accuracy, without simulating the machine.

use kernels::emu::run_piece;
use kernels::format;
use kernels::setup::{setup_triangle, SetupOptions};
use proptest::prelude::*;
use scene::raster::{self, FixedTriangle};
use scene::render::{ScreenTriangle, ScreenVertex};
use std::collections::BTreeSet;

fn tri(p: [[f64; 2]; 3], depth: [f64; 3], col: [[f64; 3]; 3], bits: u32) -> Option<ScreenTriangle> {
    let fixed = FixedTriangle::snap(p, bits)?;
    let v = std::array::from_fn(|k| ScreenVertex {
        x: p[k][0],
        y: p[k][1],
        depth: depth[k],
        color: col[k],
        world: [0.0; 3],
        normal: [0.0; 3],
        reflectance: [0.0; 3],
    });
    Some(ScreenTriangle {
        v,
        fixed,
        flat: None,
    })
}

struct Check {
    fragments: u64,
    colour_diff: u64,
    max_err: i32,
    overflows: u64,
    /// Every piece can be set up by the cells (docs/kernels.md §3.1).
    cell_ok: bool,
}

fn check(st: &ScreenTriangle, w: u32, h: u32, opts: &SetupOptions) -> Check {
    let mut want = BTreeSet::new();
    raster::scan(&st.fixed, w, h, |j, i0, i1| {
        for i in i0..i1 {
            want.insert((i as i16, j as i16));
        }
    });
    let planes = kernels::setup::Planes::of(st);
    let pieces = setup_triangle(st, w, h, opts).expect("setup");
    let mut got = BTreeSet::new();
    let mut res = Check {
        fragments: 0,
        colour_diff: 0,
        max_err: 0,
        overflows: 0,
        cell_ok: pieces.iter().all(|(_, p)| p.cell_ok),
    };
    for (_, p) in &pieces {
        // With the cells' planes, what the cells compute (docs/kernels.md §3.3).
        let p = &if opts.cell_planes {
            p.with_cell_planes()
        } else {
            *p
        };
        let cell = run_piece(p, |f| {
            assert!(
                got.insert((f.x, f.y)),
                "pixel ({}, {}) sent twice",
                f.x,
                f.y
            );
            let pl = planes.as_ref().unwrap();
            let rgb = format::unbias_colour(f.colour);
            for c in 0..3 {
                let t = pl.at(c + 1, f.x as i64, f.y as i64);
                // The reference: floor(c·255 + 0.5) of the interpolated, clamped colour.
                let want = ((t + 32768.0) / 256.0).floor().clamp(0.0, 255.0) as i32;
                let e = rgb[c] as i32 - want;
                if e != 0 {
                    res.colour_diff += 1;
                }
                res.max_err = res.max_err.max(e.abs());
            }
            let tz = pl.at(0, f.x as i64, f.y as i64);
            assert!((f.z as f64 - tz).abs() <= 4.0, "depth {} vs {tz}", f.z);
            res.fragments += 1;
        });
        res.overflows += cell.overflows;
    }
    assert_eq!(got, want, "coverage of {:?}", st.fixed);
    res
}

#[test]
fn hand_triangles() {
    let bits = 4;
    let col = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for p in [
        [[2.0, 1.0], [60.0, 10.0], [20.0, 45.0]],
        [[10.5, 0.5], [10.5, 40.5], [50.5, 20.5]],
        [[0.0, 0.0], [64.0, 0.0], [0.0, 48.0]],
        [[-30.0, -10.0], [90.0, 20.0], [10.0, 70.0]],
        [[5.0, 5.0], [6.0, 40.0], [5.5, 44.0]],
    ] {
        let st = tri(p, [0.2, 0.5, 0.9], col, bits).unwrap();
        let r = check(&st, 64, 48, &SetupOptions::default());
        assert_eq!(r.overflows, 0);
        assert!(r.max_err <= 1);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn random_triangles(
        pts in prop::array::uniform3(prop::array::uniform2(-20.0f64..100.0)),
        cols in prop::array::uniform3(prop::array::uniform3(0.0f64..1.0)),
        ds in prop::array::uniform3(0.0f64..1.0),
        mode in 0u8..3,
    ) {
        let pts = pts.map(|p| p.map(|v| (v * 4.0).round() / 4.0));
        if let Some(st) = tri(pts, ds, cols, 4) {
            // Default tiles (512 × 4 rows, taller when narrow), tiny tiles (every cut
            // path), and halves kept whole.
            let opts = match mode {
                0 => SetupOptions::default(),
                1 => SetupOptions { max_rows: 7, max_width: 9, tile_rows: 2, tile_work: 0, ..SetupOptions::default() },
                _ => SetupOptions::untiled(),
            };
            let r = check(&st, 80, 64, &opts);
            prop_assert_eq!(r.overflows, 0);
            prop_assert!(r.max_err <= 1);
            prop_assert!(r.cell_ok, "a piece the cells cannot set up");
        }
    }

    /// Triangles anywhere on a 2047 × 2047 screen (S = 4: the largest grid): the cells set
    /// up every piece, with the host's exact values (`cellsetup::run`, the model's ALU).
    #[test]
    fn the_cells_set_up_every_on_screen_triangle(
        pts in prop::array::uniform3(prop::array::uniform2(0.0f64..2047.0)),
        mode in 0u8..2,
    ) {
        let col = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        if let Some(st) = tri(pts, [0.1, 0.5, 0.9], col, 4) {
            let opts = if mode == 0 { SetupOptions::default() } else { SetupOptions::untiled() };
            for (_, p) in setup_triangle(&st, 2047, 2047, &opts).expect("setup") {
                prop_assert!(p.cell_ok, "{:?}: {p:?}", st.fixed);
            }
        }
    }
}

#[test]
fn tiles_partition_a_large_triangle() {
    // A triangle of ~150 k pixels: tiles of 64 × 4 rows, each band cut into equal
    // windows of its own extent. Every pixel of the reference's coverage is sent exactly
    // once (`check`), within 1 LSB, and the pieces are the equal tiles the packer wants.
    let st = tri(
        [[3.25, 2.5], [610.0, 40.75], [200.5, 505.0]],
        [0.1, 0.6, 0.3],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        3,
    )
    .unwrap();
    let opts = SetupOptions {
        max_width: 64,
        tile_rows: 4,
        tile_work: 0,
        ..SetupOptions::default()
    };
    let r = check(&st, 640, 512, &opts);
    assert_eq!(r.overflows, 0);
    assert!(r.max_err <= 1);
    let pieces = setup_triangle(&st, 640, 512, &opts).unwrap();
    assert!(pieces
        .iter()
        .all(|(_, p)| p.rows() <= 4 && p.xhi - p.xlo <= 64));
    // Every band of one half: its windows differ in width by at most one pixel.
    let mut bands = std::collections::BTreeMap::<(bool, i16), Vec<i16>>::new();
    for (h, p) in &pieces {
        bands
            .entry((*h == kernels::piece::Half::First, p.y_pre))
            .or_default()
            .push(p.xhi - p.xlo);
    }
    let uneven = bands
        .values()
        .filter(|w| w.iter().max().unwrap() - w.iter().min().unwrap() > 1)
        .count();
    // (Trimming drops empty end rows, not columns; a window is split further only when
    // the formats do not fit, which none does here.)
    assert_eq!(uneven, 0, "{bands:?}");
    let untiled = setup_triangle(&st, 640, 512, &SetupOptions::untiled()).unwrap();
    assert!(
        pieces.len() > 20 * untiled.len(),
        "{} vs {}",
        pieces.len(),
        untiled.len()
    );
}

/// The statistics tests' triangles: 300 random ones (xorshift, fixed seed) around a
/// 128×128 screen, with full-saturation random colours and depths.
fn random_screen_triangles() -> Vec<ScreenTriangle> {
    let mut rng = 12345u64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..300)
        .filter_map(|_| {
            let p: [[f64; 2]; 3] =
                std::array::from_fn(|_| [next() * 140.0 - 6.0, next() * 140.0 - 6.0]);
            let c: [[f64; 3]; 3] = std::array::from_fn(|_| [next(), next(), next()]);
            let d = [next(), next(), next()];
            tri(p, d, c, 4)
        })
        .collect()
}

#[test]
fn colour_accuracy_statistics() {
    // Many random triangles on a 128×128 screen: fraction of channel values that differ
    // from the reference by one LSB.
    let (mut frags, mut diff) = (0u64, 0u64);
    for st in random_screen_triangles() {
        let r = check(&st, 128, 128, &SetupOptions::default());
        assert_eq!(r.overflows, 0);
        frags += r.fragments;
        diff += r.colour_diff;
    }
    let rate = diff as f64 / (3 * frags) as f64;
    eprintln!(
        "{frags} fragments, channel mismatch rate {:.4}%",
        100.0 * rate
    );
    assert!(rate < 0.002, "mismatch rate {rate}");
}

#[test]
fn cell_planes_accuracy_statistics() {
    // The same random triangles with the cells' own planes (docs/kernels.md §3.3): how many
    // pieces get them, and the channel mismatch rate against the reference.
    let opts = SetupOptions {
        cell_planes: true,
        ..SetupOptions::default()
    };
    let (mut frags, mut diff, mut pieces, mut ok) = (0u64, 0u64, 0u64, 0u64);
    for st in random_screen_triangles() {
        let r = check(&st, 128, 128, &opts);
        assert_eq!(r.overflows, 0);
        assert!(r.max_err <= 1);
        frags += r.fragments;
        diff += r.colour_diff;
        for (_, p) in setup_triangle(&st, 128, 128, &opts).unwrap() {
            pieces += 1;
            ok += u64::from(p.planes_ok);
        }
    }
    let rate = diff as f64 / (3 * frags) as f64;
    eprintln!(
        "{frags} fragments, channel mismatch rate {:.4}%, {ok} of {pieces} pieces with the cells' planes",
        100.0 * rate
    );
    // Full-saturation random colours on small triangles are the hard case: the host keeps
    // the planes of about a sixth of the pieces (`setup::CELL_PLANES_TOLERANCE`).
    assert!(ok as f64 >= 0.75 * pieces as f64, "{ok} of {pieces}");
    assert!(rate < 0.0025, "mismatch rate {rate}");
}
