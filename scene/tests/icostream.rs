//! `builtin:icostream:N` streams the faces of `builtin:icosphere:L` in the same order,
//! without storing them.

use scene::builtin::{icosphere, Builtin, IcoStream};
use scene::TriangleSource;

#[test]
fn icostream_is_the_icosphere_face_by_face() {
    for level in 0..=3u32 {
        let mesh = icosphere(level);
        let n = mesh.faces.len() as u64;
        let mut s = IcoStream::new(n);
        assert_eq!(s.level(), level);
        let mut out = Vec::new();
        while s.next_batch(100, &mut out).unwrap() > 0 {}
        assert_eq!(out.len() as u64, n);
        for (f, t) in mesh.faces.iter().zip(&out) {
            for (k, &v) in f.iter().enumerate() {
                let p = mesh.positions[v as usize];
                // Same midpoints up to the order of lerp's operands.
                for (a, b) in p.iter().zip(&t.pos[k]) {
                    assert!(
                        (a - b).abs() < 1e-12,
                        "level {level}: {p:?} vs {:?}",
                        t.pos[k]
                    );
                }
                assert_eq!(t.normal[k], t.pos[k]);
            }
        }
    }
}

#[test]
fn icostream_counts_and_prefixes() {
    let mut s = IcoStream::new(1000);
    assert_eq!(s.level(), 3); // 1280 faces
    let mut out = Vec::new();
    while s.next_batch(64, &mut out).unwrap() > 0 {}
    assert_eq!(out.len(), 1000);
    assert_eq!(
        Builtin::parse("builtin:icostream:10000000").unwrap(),
        Builtin::IcoStream(10_000_000)
    );
    for bad in [
        "builtin:icostream",
        "builtin:icostream:0",
        "builtin:icostream:x",
    ] {
        assert!(Builtin::parse(bad).is_err(), "{bad}");
    }
    let st = scene::open_scene("builtin:icostream:5000").unwrap();
    assert_eq!(st.triangles, Some(5000));
}
