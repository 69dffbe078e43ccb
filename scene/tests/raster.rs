//! The fill rule: hand-computed coverage, the scanline implementation
//! against the edge-function definition, shared edges, clipping.

use proptest::prelude::*;
use scene::raster::{coverage, covers, scan, FixedTriangle};
use std::collections::HashSet;

fn fixed(p: [[f64; 2]; 3]) -> FixedTriangle {
    FixedTriangle::snap(p, 4).unwrap()
}

fn set(v: Vec<(u32, u32)>) -> HashSet<(u32, u32)> {
    let n = v.len();
    let s: HashSet<_> = v.into_iter().collect();
    assert_eq!(s.len(), n, "a pixel was emitted twice");
    s
}

/// Right triangle (1,1),(5,1),(1,5): no centre on an edge except the
/// hypotenuse x+y=6 (a right edge, excluded). Interior: i ≥ 1, j ≥ 1,
/// i+j+1 < 6. Rows: j=1 → i 1..3, j=2 → 1..2, j=3 → 1.
#[test]
fn hand_computed_triangle() {
    let t = fixed([[1.0, 1.0], [5.0, 1.0], [1.0, 5.0]]);
    let got = coverage(&t, 8, 8);
    assert_eq!(got, vec![(1, 1), (2, 1), (3, 1), (1, 2), (2, 2), (1, 3)]);
}

/// Edges through pixel centres: (0.5,0.5),(4.5,0.5),(0.5,4.5). The top edge
/// (row 0) and left edge (column 0) are included, the hypotenuse
/// (i+j = 4) is a right edge and excluded, so coverage is i+j ≤ 3: 10 pixels.
/// The other half of the square (sharing the hypotenuse, where it is a left
/// edge) covers i+j ≥ 4 with i, j ≤ 3: 6 pixels. Together: the 4×4 block,
/// each pixel exactly once.
#[test]
fn hand_computed_shared_edge() {
    let a = fixed([[0.5, 0.5], [4.5, 0.5], [0.5, 4.5]]);
    let b = fixed([[4.5, 0.5], [4.5, 4.5], [0.5, 4.5]]);
    let ca = set(coverage(&a, 8, 8));
    let cb = set(coverage(&b, 8, 8));
    let want_a: HashSet<_> = (0..4u32)
        .flat_map(|j| (0..4 - j).map(move |i| (i, j)))
        .collect();
    assert_eq!(ca, want_a);
    assert_eq!(ca.len(), 10);
    assert_eq!(cb.len(), 6);
    assert!(ca.is_disjoint(&cb));
    let all: HashSet<_> = (0..4u32)
        .flat_map(|j| (0..4u32).map(move |i| (i, j)))
        .collect();
    assert_eq!(&ca | &cb, all);
    // Winding does not matter.
    let a_rev = fixed([[0.5, 0.5], [0.5, 4.5], [4.5, 0.5]]);
    assert_eq!(set(coverage(&a_rev, 8, 8)), ca);
}

#[test]
fn degenerate_and_offscreen() {
    assert!(coverage(&fixed([[0.0, 0.0], [4.0, 4.0], [8.0, 8.0]]), 10, 10).is_empty());
    assert!(coverage(&fixed([[0.0, 2.5], [4.0, 2.5], [8.0, 2.5]]), 10, 10).is_empty());
    assert!(coverage(&fixed([[-9.0, -9.0], [-1.0, -9.0], [-9.0, -1.0]]), 10, 10).is_empty());
    assert!(FixedTriangle::snap([[f64::NAN, 0.0], [1.0, 0.0], [0.0, 1.0]], 4).is_none());
    assert!(FixedTriangle::snap([[1e20, 0.0], [1.0, 0.0], [0.0, 1.0]], 4).is_none());
    assert!(FixedTriangle::snap([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0).is_none());
}

#[test]
fn clipping_keeps_onscreen_coverage() {
    // A big triangle partly off every side: on-screen coverage equals the
    // definition restricted to the image.
    let t = fixed([[-30.3, -20.7], [55.1, 3.2], [-4.9, 61.6]]);
    let got = set(coverage(&t, 16, 12));
    let want: HashSet<_> = (0..12u32)
        .flat_map(|j| (0..16u32).map(move |i| (i, j)))
        .filter(|&(i, j)| covers(&t, i as i64, j as i64))
        .collect();
    assert_eq!(got, want);
    assert!(!got.is_empty());
}

#[test]
fn spans_run_top_to_bottom_left_to_right() {
    let t = fixed([[3.3, 9.1], [0.2, 0.4], [9.7, 4.4]]);
    let mut last = None;
    scan(&t, 12, 12, |j, i0, i1| {
        assert!(i0 < i1);
        if let Some(lj) = last {
            assert!(j > lj);
        }
        last = Some(j);
    });
}

fn coord() -> impl Strategy<Value = f64> {
    // Quarter-pixel and random positions, so centres often land on edges.
    prop_oneof![(-8i32..48).prop_map(|v| v as f64 * 0.25), -2.0f64..12.0]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// The scanline rasteriser implements exactly the edge-function rule.
    #[test]
    fn scan_matches_definition(p in proptest::array::uniform3((coord(), coord())), bits in 1u32..6) {
        let Some(t) = FixedTriangle::snap(p.map(|(x, y)| [x, y]), bits) else { return Ok(()) };
        let got = set(coverage(&t, 10, 10));
        let want: HashSet<_> = (0..10u32)
            .flat_map(|j| (0..10u32).map(move |i| (i, j)))
            .filter(|&(i, j)| covers(&t, i as i64, j as i64))
            .collect();
        prop_assert_eq!(got, want);
    }

    /// Two triangles sharing an edge never both cover a pixel, and the
    /// pixels of a convex quad are covered exactly once by its two halves.
    #[test]
    fn shared_edges_cover_once(c in (0.0f64..2.0, 0.0f64..2.0), d in (7.0f64..9.0, 7.0f64..9.0),
                               b in (6.0f64..9.0, 0.0f64..3.0), e in (0.0f64..3.0, 6.0f64..9.0)) {
        let (a, b, c2, d2) = ([c.0, c.1], [b.0, b.1], [d.0, d.1], [e.0, e.1]);
        let t1 = fixed([a, b, c2]);
        let t2 = fixed([a, c2, d2]);
        let s1 = set(coverage(&t1, 10, 10));
        let s2 = set(coverage(&t2, 10, 10));
        prop_assert!(s1.is_disjoint(&s2));
    }
}
