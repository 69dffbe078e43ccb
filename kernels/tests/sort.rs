//! The in-cell setup (docs/kernels.md §3.1): the host sends each triangle's vertices in
//! input order, the cells sort them by y (predicated compare-swaps) and compute both edge
//! walkers the row step uses. Checks: every vertex order renders the same Z-buffer, with
//! the reference's coverage, and the same as with the host's setup; the cells write
//! exactly the host setup's values.

use kernels::cellsetup::{LONG, SHORT};
use kernels::machine::{machine_for_triangles, render_triangles};
use kernels::pack::SetupMode;
use kernels::pack::Strategy;
use kernels::setup::SetupOptions;
use scene::raster::{self, FixedTriangle};
use scene::render::{ScreenTriangle, ScreenVertex};
use std::collections::BTreeSet;

const PERMS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];
const BITS: u32 = 4;
const W: u32 = 64;
const H: u32 = 48;

fn tri(p: [[f64; 2]; 3], depth: [f64; 3], col: [[f64; 3]; 3]) -> Option<ScreenTriangle> {
    let fixed = FixedTriangle::snap(p, BITS)?;
    if fixed.area2() == 0 {
        return None;
    }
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

/// The same triangle with its vertices (and all their attributes) in order `p`.
fn permuted(t: &ScreenTriangle, p: [usize; 3]) -> ScreenTriangle {
    ScreenTriangle {
        v: p.map(|k| t.v[k]),
        fixed: FixedTriangle {
            x: p.map(|k| t.fixed.x[k]),
            y: p.map(|k| t.fixed.y[k]),
            bits: t.fixed.bits,
        },
        flat: t.flat,
    }
}

/// xorshift: deterministic random triangles, some with shared y (flat tops/bottoms).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn triangle(&mut self) -> ScreenTriangle {
        loop {
            let mut p: [[f64; 2]; 3] = std::array::from_fn(|_| {
                [
                    self.next() * (W as f64 + 8.0) - 4.0,
                    self.next() * (H as f64 + 8.0) - 4.0,
                ]
            });
            if self.next() < 0.3 {
                p[1][1] = p[0][1]; // a flat edge: equal y, the stable sort's tie
            }
            let d = [self.next(), self.next(), self.next()];
            let c: [[f64; 3]; 3] = std::array::from_fn(|_| [self.next(), self.next(), self.next()]);
            if let Some(t) = tri(p, d, c) {
                return t;
            }
        }
    }
}

fn scenes() -> Vec<Vec<ScreenTriangle>> {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15);
    let fixed = tri(
        [[5.3, 3.1], [50.2, 20.7], [17.9, 44.6]],
        [0.2, 0.7, 0.9],
        [[1.0, 0.0, 0.2], [0.1, 0.9, 0.3], [0.2, 0.4, 1.0]],
    )
    .unwrap();
    let flat_top = tri(
        [[3.0, 4.25], [60.5, 4.25], [30.0, 40.0]],
        [0.5, 0.5, 0.8],
        [[0.5, 0.5, 0.5], [0.9, 0.1, 0.1], [0.1, 0.1, 0.9]],
    )
    .unwrap();
    let mut v = vec![vec![fixed], vec![flat_top]];
    v.push((0..12).map(|_| r.triangle()).collect());
    v.push((0..70).map(|_| r.triangle()).collect());
    v
}

#[test]
fn every_vertex_order_renders_the_same_zbuffer_with_the_reference_coverage() {
    for (n, scene) in scenes().iter().enumerate() {
        let covered: BTreeSet<(u32, u32)> = scene
            .iter()
            .flat_map(|t| raster::coverage(&t.fixed, W, H))
            .collect();
        for s in [Strategy::S2, Strategy::S1] {
            let host = render_triangles(scene, W, H, s, true).expect("render");
            let mut first: Option<(Vec<u16>, Vec<u32>)> = None;
            for p in PERMS {
                let tris: Vec<_> = scene.iter().map(|t| permuted(t, p)).collect();
                let z = render_triangles(&tris, W, H, s, false).expect("render");
                assert!(
                    z == host,
                    "scene {n} S{} order {p:?}: differs from the host's setup",
                    s.number()
                );
                let got: BTreeSet<(u32, u32)> = (0..W * H)
                    .filter(|&i| z.0[i as usize] > 0)
                    .map(|i| (i % W, i / W))
                    .collect();
                assert_eq!(
                    got,
                    covered,
                    "scene {n} S{} order {p:?}: coverage",
                    s.number()
                );
                match &first {
                    None => first = Some(z),
                    Some(f) => assert!(
                        *f == z,
                        "scene {n} S{} order {p:?}: Z-buffer differs from order [0, 1, 2]",
                        s.number()
                    ),
                }
            }
        }
    }
}

#[test]
fn cells_set_up_like_the_host() {
    // 64 cells' worth of triangles: random ones in all vertex orders, so the first batch
    // holds every permutation class and ties.
    let mut r = Rng(12345);
    let mut tris = Vec::new();
    while tris.len() < 60 {
        let t = r.triangle();
        for p in PERMS {
            tris.push(permuted(&t, p));
        }
    }
    for s in [Strategy::S2, Strategy::S1] {
        let (mut m, k, batches) =
            machine_for_triangles(&tris, W, H, s, &SetupOptions::default(), false)
                .expect("machine");
        let batch = &batches[0];
        assert_eq!(kernels::pack::setup_mode(batch, false), SetupMode::Cells);
        let at = k
            .labels
            .iter()
            .find(|(_, n)| n == "_setup_0")
            .expect("label")
            .0;
        while m.risc().pc != at {
            assert!(
                !m.halted() && m.cycle() < 1_000_000,
                "never reached the end of the setup"
            );
            m.step().expect("step");
        }
        // The last wfbi commits at the end of its second cycle: the FB a little later.
        for _ in 0..3 {
            m.step().expect("step");
        }
        let fbsnap = m.snapshot().fb;
        let depth = m.config().fb_depth;
        let mut checked = 0;
        for (cell, piece) in batch.iter().enumerate() {
            let (row, col) = (cell / 8, cell % 8);
            let fb = |(sl, bank): (usize, u32)| {
                fbsnap[bank as usize * depth + 64 * sl + 8 * col + row] as i16
            };
            let got = [LONG, SHORT].map(|e| (fb(e.d), fb(e.rr), fb(e.k), fb(e.q), fb(e.b0)));
            if piece.rows() > 0 {
                // A real piece: the host setup's own values, long edge then short edge.
                assert_eq!(
                    got,
                    [
                        (piece.dl, piece.rrl, piece.kl, piece.ql, piece.b0l),
                        (piece.dr, piece.rrr, piece.kr, piece.qr, piece.b0r)
                    ],
                    "S{} cell {cell}",
                    s.number()
                );
                checked += 1;
            }
        }
        assert!(
            checked >= 32,
            "only {checked} real pieces in the first batch"
        );
        assert_eq!(m.counters().module.cells.overflow16, 0, "16-bit overflows");
        // The host does not send the edge values: those entries hold the setup's inputs or
        // 0, never a computed value.
        let mut words = Vec::new();
        kernels::pack::batch_words(batch, false, false, &mut words);
        assert_eq!(words[0] & 1, SetupMode::Cells as u32);
        let mut host = Vec::new();
        kernels::pack::batch_words(batch, true, false, &mut host);
        assert_eq!(host[0] & 1, SetupMode::Host as u32);
        assert_eq!(words[0] >> 1, host[0] >> 1, "the same window flag");
        assert_ne!(words[1..], host[1..]);
        // Bank 1's first 256 entries, the D and b0 the cells write, come last and are not
        // even loaded in cell mode: all 0.
        assert!(words[1 + 512 + 384..].iter().all(|&w| w == 0));
    }
}
