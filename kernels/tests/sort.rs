//! The in-cell vertex sort (docs/kernels.md §3.1): the host sends each triangle's vertices
//! in input order, the cells sort them by y (predicated compare-swaps) and derive the edge
//! denominators the row step uses. Checks: every vertex order renders the same Z-buffer,
//! with the reference's coverage; the cells' sorted values equal a host sort.

use kernels::pack::Strategy;
use kernels::render::{machine_for_triangles, render_triangles};
use kernels::setup::{cell_sort, slot, SetupOptions};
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
            let mut first: Option<(Vec<u16>, Vec<u32>)> = None;
            for p in PERMS {
                let tris: Vec<_> = scene.iter().map(|t| permuted(t, p)).collect();
                let z = render_triangles(&tris, W, H, s).expect("render");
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
fn cells_sort_like_the_host() {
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
            machine_for_triangles(&tris, W, H, s, &SetupOptions::default()).expect("machine");
        let at = k
            .labels
            .iter()
            .find(|(_, n)| n == "_sorted_0")
            .expect("label")
            .0;
        while m.risc().pc != at {
            assert!(
                !m.halted() && m.cycle() < 1_000_000,
                "never reached the sort"
            );
            m.step().expect("step");
        }
        let snap = m.snapshot();
        // The last wfbi commits at the end of its second cycle: the FB a little later.
        for _ in 0..3 {
            m.step().expect("step");
        }
        let fbsnap = m.snapshot().fb;
        let depth = m.config().fb_depth;
        let batch = &batches[0];
        let mut checked = 0;
        for (cell, piece) in batch.iter().enumerate() {
            let c = &snap.cells[cell];
            let (row, col) = (cell / 8, cell % 8);
            let (ys, f, (dl, dr)) = cell_sort(piece.vy, piece.vflags);
            // The host's own sort (a stable sort by y) gives the same values.
            let mut host = piece.vy;
            host.sort();
            assert_eq!(ys, host, "cell {cell}: cell_sort");
            let regs: Vec<i16> = [0, 1, 2, 3, 6, 7]
                .iter()
                .map(|&r| c.regs[r] as i16)
                .collect();
            assert_eq!(
                regs,
                vec![host[0], host[1], host[2], f, dl, dr],
                "S{} cell {cell}",
                s.number()
            );
            // What the row step reads: the cells' D over the unsent FB entries.
            let fb = |sl: usize| fbsnap[depth + 64 * sl + 8 * col + row] as i16;
            assert_eq!(
                (fb(slot::RRL_DL), fb(slot::KL_DR)),
                (dl, dr),
                "cell {cell}: FB"
            );
            if piece.vflags != 0 {
                // A real piece: the host setup's own denominators.
                assert_eq!((dl, dr), (piece.dl, piece.dr), "cell {cell}: piece D");
                checked += 1;
            }
        }
        assert!(
            checked >= 32,
            "only {checked} real pieces in the first batch"
        );
        // The host does not send D: those entries of the batch's words are 0.
        let mut words = Vec::new();
        kernels::pack::batch_words(batch, &mut words);
        for sl in [slot::RRL_DL, slot::KL_DR] {
            for e in 64 * sl..64 * sl + 64 {
                assert_eq!(
                    words[512 + e / 2] >> (16 * (e % 2)) & 0xffff,
                    0,
                    "entry {e}"
                );
            }
        }
    }
}
