//! The in-cell plane setup (docs/kernels.md §3.3): with `cell_planes`, the host sends each
//! piece's vertex values and a hint, and the cells compute the mantissas and row bases.
//! Checks: the cells write exactly the values of the host's replica (`cellplanes::run`,
//! kept in the piece records), with no 16-bit overflow; the image keeps the reference's
//! coverage and stays within one LSB of the host-planes image.

use kernels::machine::machine_for_triangles;
use kernels::pack::{Strategy, PLANES_FLAG};
use kernels::setup::SetupOptions;
use model::sim::Outcome;
use scene::raster::{self, FixedTriangle};
use scene::render::{ScreenTriangle, ScreenVertex};
use std::collections::BTreeSet;

const W: u32 = 64;
const H: u32 = 48;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A random triangle over the screen (and a little beyond), some with a flat edge;
    /// depths and colours varying as over a lit mesh (a few tenths across a triangle):
    /// full-range random colours on tiny triangles are the pieces the host keeps
    /// (`setup::CELL_PLANES_TOLERANCE`).
    fn triangle(&mut self) -> ScreenTriangle {
        loop {
            let mut p: [[f64; 2]; 3] = std::array::from_fn(|_| {
                [
                    self.next() * (W as f64 + 8.0) - 4.0,
                    self.next() * (H as f64 + 8.0) - 4.0,
                ]
            });
            if self.next() < 0.3 {
                p[1][1] = p[0][1];
            }
            let (d0, c0) = (
                0.1 + 0.6 * self.next(),
                [self.next(), self.next(), self.next()],
            );
            let d = [0; 3].map(|_| d0 + 0.2 * self.next());
            let c: [[f64; 3]; 3] =
                std::array::from_fn(|_| c0.map(|v| (0.8 * v + 0.2 * self.next()).min(1.0)));
            let Some(fixed) = FixedTriangle::snap(p, 4) else {
                continue;
            };
            if fixed.area2() == 0 {
                continue;
            }
            let v = std::array::from_fn(|k| ScreenVertex {
                x: p[k][0],
                y: p[k][1],
                depth: d[k],
                color: c[k],
                world: [0.0; 3],
                normal: [0.0; 3],
                reflectance: [0.0; 3],
            });
            return ScreenTriangle {
                v,
                fixed,
                flat: None,
            };
        }
    }
}

fn planes_opts() -> SetupOptions {
    SetupOptions {
        cell_planes: true,
        ..SetupOptions::default()
    }
}

#[test]
fn cells_write_the_replicas_planes() {
    // Triangles whose pieces all get the cells' planes (the others' batches keep the
    // host's, `setup::CELL_PLANES_TOLERANCE`), so that the first batch is in that mode.
    let mut r = Rng(777);
    let mut tris = Vec::new();
    while tris.len() < 60 {
        let t = r.triangle();
        let pieces = kernels::setup::setup_triangle(&t, W, H, &planes_opts()).expect("setup");
        if pieces.iter().all(|(_, p)| p.planes_ok) {
            tris.push(t);
        }
    }
    for s in [Strategy::S2, Strategy::S1] {
        let (mut m, k, batches) =
            machine_for_triangles(&tris, W, H, s, &planes_opts(), false).expect("machine");
        let batch = &batches[0];
        let mut words = Vec::new();
        kernels::pack::batch_words(batch, false, true, &mut words);
        assert_ne!(
            words[0] & PLANES_FLAG,
            0,
            "S{}: first batch not in cell-planes mode",
            s.number()
        );
        let at = k
            .labels
            .iter()
            .find(|(_, n)| n == "_planes_0")
            .expect("label")
            .0;
        while m.risc().pc != at {
            assert!(
                !m.halted() && m.cycle() < 1_000_000,
                "never reached the end of the plane setup"
            );
            m.step().expect("step");
        }
        for _ in 0..3 {
            m.step().expect("step");
        }
        let fbsnap = m.snapshot().fb;
        let depth = m.config().fb_depth;
        let mut checked = 0;
        for (cell, piece) in batch.iter().enumerate() {
            if piece.rows() == 0 {
                continue;
            }
            let piece = piece.with_cell_planes();
            let (row, col) = (cell / 8, cell % 8);
            let fb = |(sl, bank): (usize, u32)| {
                fbsnap[bank as usize * depth + 64 * sl + 8 * col + row] as i16
            };
            use kernels::cellplanes::{hi_at, lo_at, m_at, my_at};
            for c in 0..4 {
                let lo = if c == 0 { 0 } else { fb(lo_at(c)) };
                assert_eq!(
                    (fb(m_at(c)), fb(my_at(c)), fb(hi_at(c)), lo),
                    (piece.m[c], piece.my[c], piece.b0hi[c], piece.b0lo[c]),
                    "S{} cell {cell} channel {c}",
                    s.number()
                );
            }
            checked += 1;
        }
        assert!(checked >= 32, "only {checked} real pieces");
        assert_eq!(m.counters().module.cells.overflow16, 0, "16-bit overflows");
    }
}

/// A jittered grid of triangles, each vertex with its own depth and colour (smooth over
/// the screen, with a little noise): no two triangles overlap, so every pixel has one
/// owner in both images.
type MeshPoint = ([f64; 2], f64, [f64; 3]);

fn mesh(r: &mut Rng) -> Vec<ScreenTriangle> {
    let (nx, ny) = (9usize, 7usize);
    let pt: Vec<Vec<MeshPoint>> = (0..=ny)
        .map(|j| {
            (0..=nx)
                .map(|i| {
                    let jit =
                        |r: &mut Rng, edge: bool| if edge { 0.0 } else { 3.0 * (r.next() - 0.5) };
                    let x = i as f64 * W as f64 / nx as f64 + jit(r, i == 0 || i == nx);
                    let y = j as f64 * H as f64 / ny as f64 + jit(r, j == 0 || j == ny);
                    // Smooth over the screen, with a little noise per vertex.
                    let (u, v) = (x / W as f64, y / H as f64);
                    let mut n = || 0.05 * r.next();
                    let c = [0.9 * u + n(), 0.9 * v + n(), 0.9 * (1.0 - u) + n()];
                    ([x, y], 0.1 + 0.5 * u + 0.3 * v + n(), c)
                })
                .collect()
        })
        .collect();
    let mut v = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let q = [pt[j][i], pt[j][i + 1], pt[j + 1][i + 1], pt[j + 1][i]];
            for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                let Some(fixed) = FixedTriangle::snap(t.map(|p| p.0), 4) else {
                    continue;
                };
                if fixed.area2() == 0 {
                    continue;
                }
                let v3 = std::array::from_fn(|k| ScreenVertex {
                    x: t[k].0[0],
                    y: t[k].0[1],
                    depth: t[k].1,
                    color: t[k].2,
                    world: [0.0; 3],
                    normal: [0.0; 3],
                    reflectance: [0.0; 3],
                });
                v.push(ScreenTriangle {
                    v: v3,
                    fixed,
                    flat: None,
                });
            }
        }
    }
    v
}

#[test]
fn cell_planes_keep_coverage_and_stay_within_one_lsb() {
    let mut r = Rng(4242);
    let tris = mesh(&mut r);
    let covered: BTreeSet<(u32, u32)> = tris
        .iter()
        .flat_map(|t| raster::coverage(&t.fixed, W, H))
        .collect();
    for s in [Strategy::S2, Strategy::S1] {
        let render = |opts: &SetupOptions| {
            let (mut m, _, batches) =
                machine_for_triangles(&tris, W, H, s, opts, false).expect("machine");
            let run = m.run(200_000_000).expect("run");
            assert_ne!(run.outcome, Outcome::CycleLimit);
            assert_eq!(m.counters().module.cells.overflow16, 0, "16-bit overflows");
            let zb = m.module().zbuf();
            (zb.depths().to_vec(), zb.colours().to_vec(), batches)
        };
        let (hz, hc, _) = render(&SetupOptions::default());
        let (cz, cc, batches) = render(&planes_opts());
        let planes = batches
            .iter()
            .filter(|b| {
                let mut w = Vec::new();
                kernels::pack::batch_words(b, false, true, &mut w);
                w[0] & PLANES_FLAG != 0
            })
            .count();
        assert!(
            planes > 0,
            "S{}: no batch with the cells' planes",
            s.number()
        );
        let got: BTreeSet<(u32, u32)> = (0..W * H)
            .filter(|&i| cz[i as usize] > 0)
            .map(|i| (i % W, i / W))
            .collect();
        assert_eq!(got, covered, "coverage");
        let mut differ = 0;
        for i in 0..(W * H) as usize {
            if cz[i] == 0 {
                continue;
            }
            assert!(
                (cz[i] as i32 - hz[i] as i32).abs() <= 6,
                "pixel {i}: depth {} vs {}",
                cz[i],
                hz[i]
            );
            let (a, b) = (cc[i], hc[i]);
            for sh in [0, 8, 16] {
                let d = ((a >> sh) & 255) as i32 - ((b >> sh) & 255) as i32;
                assert!(d.abs() <= 1, "pixel {i}: {a:06x} vs {b:06x}");
            }
            differ += usize::from(a != b);
        }
        eprintln!(
            "S{}: {differ} of {} covered pixels differ from the host-planes image; {planes} of {} batches with the cells' planes",
            s.number(),
            covered.len(),
            batches.len()
        );
    }
}
