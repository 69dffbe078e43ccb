//! Built-in scenes: counts, outward normals, spec parsing.

use scene::math::{cross, dot, length, sub};
use scene::mesh::{compute_vertex_normals, NormalWeighting};
use scene::{Builtin, Mesh};

fn outward(m: &Mesh) {
    for f in &m.faces {
        let [a, b, c] = f.map(|i| m.positions[i as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let centroid = [
            (a[0] + b[0] + c[0]) / 3.0,
            (a[1] + b[1] + c[1]) / 3.0,
            (a[2] + b[2] + c[2]) / 3.0,
        ];
        assert!(dot(n, centroid) > 0.0, "face {f:?} winds inward");
        for &i in f {
            assert!(
                dot(m.normals[i as usize], n) > 0.0,
                "vertex normal disagrees with face"
            );
        }
    }
}

#[test]
fn icosphere_counts_and_normals() {
    for (level, faces, verts) in [
        (0, 20, 12),
        (1, 80, 42),
        (2, 320, 162),
        (3, 1280, 642),
        (4, 5120, 2562),
    ] {
        let m = Builtin::Icosphere(level).mesh();
        assert_eq!(
            (m.faces.len(), m.positions.len()),
            (faces, verts),
            "level {level}"
        );
        m.validate("ico").unwrap();
        outward(&m);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!((length(*p) - 1.0).abs() < 1e-12);
            assert_eq!(p, n);
        }
        // Computed normals (area weighted) also point outward, close to radial.
        let computed = compute_vertex_normals(&m.positions, &m.faces, NormalWeighting::Area);
        for (p, n) in m.positions.iter().zip(&computed) {
            assert!(dot(*p, *n) > 0.98, "level {level}");
        }
        let uniform = compute_vertex_normals(&m.positions, &m.faces, NormalWeighting::Uniform);
        for (p, n) in m.positions.iter().zip(&uniform) {
            assert!(dot(*p, *n) > 0.98);
        }
    }
}

#[test]
fn other_builtins() {
    let cube = Builtin::Cube.mesh();
    assert_eq!((cube.faces.len(), cube.positions.len()), (12, 24));
    outward(&cube);
    let t = Builtin::Triangle.mesh();
    assert_eq!(t.faces.len(), 1);
    let o = Builtin::Overlap.mesh();
    assert_eq!(o.faces.len(), 2);
    let fan = Builtin::Fan.mesh();
    assert_eq!((fan.faces.len(), fan.positions.len()), (12, 13));
    for m in [&t, &o, &fan] {
        m.validate("b").unwrap();
        for f in &m.faces {
            let [a, b, c] = f.map(|i| m.positions[i as usize]);
            assert!(cross(sub(b, a), sub(c, a))[2] > 0.0, "CCW seen from +z");
        }
    }
}

#[test]
fn degenerate_faces_get_the_fallback_normal() {
    let pos = vec![
        [0.0, 0.0, 0.0],
        [1.0, 1.0, 1.0],
        [2.0, 2.0, 2.0],
        [5.0, 5.0, 5.0],
    ];
    let n = compute_vertex_normals(&pos, &[[0, 1, 2], [0, 0, 0]], NormalWeighting::Area);
    assert!(n.iter().all(|v| *v == [0.0, 0.0, 1.0]));
    let n = compute_vertex_normals(&pos, &[[0, 1, 2]], NormalWeighting::Uniform);
    assert!(n.iter().all(|v| *v == [0.0, 0.0, 1.0]));
    // Out-of-range faces are ignored, not a panic.
    let n = compute_vertex_normals(&pos, &[[0, 1, 99]], NormalWeighting::Area);
    assert_eq!(n.len(), 4);
}

#[test]
fn spec_parsing() {
    assert_eq!(
        Builtin::parse("builtin:icosphere:2").unwrap(),
        Builtin::Icosphere(2)
    );
    assert_eq!(
        Builtin::parse("builtin:icosphere").unwrap(),
        Builtin::Icosphere(2)
    );
    assert_eq!(Builtin::parse("builtin:cube").unwrap(), Builtin::Cube);
    assert_eq!(Builtin::parse("builtin:fan").unwrap().spec(), "builtin:fan");
    for bad in [
        "builtin:icosphere:9",
        "builtin:icosphere:-1",
        "builtin:icosphere:x",
        "builtin:cube:3",
        "builtin:teapot",
        "builtin:",
        "builtin:icosphere:1:2",
    ] {
        let e = Builtin::parse(bad).unwrap_err();
        assert_eq!(e.code(), "unknown_spec", "{bad}");
        assert_eq!(&*e.file, bad);
    }
    let e = Builtin::parse("builtin:teapot").unwrap_err().to_string();
    assert!(
        e.contains("builtin:icosphere:N") && e.contains("builtin:cube"),
        "{e}"
    );
}
