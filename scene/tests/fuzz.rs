//! No input panics: random bytes and mutated valid files through every
//! reader, and random geometry through the renderer.

mod common;

use proptest::prelude::*;
use scene::camera::{Camera, Projection, View};
use scene::lighting::{Lighting, Shading};
use scene::mesh::{Aabb, NormalWeighting, SliceSource, Triangle, TriangleSource};
use scene::ply::{self, PlyFormat, PlyReader, ScalarType};
use scene::render::{render, RenderOptions};
use scene::tri::TriReader;
use std::io::Cursor;

fn all_readers(bytes: &[u8]) {
    let _ = ply::read_ply_mesh(Cursor::new(bytes.to_vec()), "f", NormalWeighting::Area);
    let _ = ply::read_ply_mesh(Cursor::new(bytes.to_vec()), "f", NormalWeighting::Uniform);
    let mut sink = Vec::new();
    let _ = ply::convert_ply_stream(
        Cursor::new(bytes.to_vec()),
        "f",
        &mut sink,
        "o",
        PlyFormat::Ascii,
    );
    let _ = ply::convert_ply_stream(
        Cursor::new(bytes.to_vec()),
        "f",
        &mut sink,
        "o",
        PlyFormat::BinaryBigEndian,
    );
    if let Ok(mut r) = PlyReader::new(Cursor::new(bytes.to_vec()), "f") {
        let _ = r.ignored();
        if r.read_vertices().is_ok() {
            let mut v = Vec::new();
            while let Ok(n) = r.next_faces(3, &mut v) {
                if n == 0 {
                    break;
                }
            }
            let _ = r.rewind_faces();
            let _ = r.finish();
        }
    }
    if let Ok(mut r) = TriReader::new(Cursor::new(bytes.to_vec()), "f") {
        let mut v = Vec::new();
        while let Ok(n) = r.next_batch(5, &mut v) {
            if n == 0 {
                break;
            }
        }
        let _ = r.rewind();
        let _ = r.finish();
    }
}

fn seeds() -> Vec<Vec<u8>> {
    let mesh = scene::Builtin::Cube.mesh();
    let mut out = vec![common::ASCII_QUAD.as_bytes().to_vec()];
    for f in [
        PlyFormat::Ascii,
        PlyFormat::BinaryLittleEndian,
        PlyFormat::BinaryBigEndian,
    ] {
        let mut v = Vec::new();
        ply::write_mesh_ply(&mesh, &mut v, f, ScalarType::Float32, &["c".into()]).unwrap();
        out.push(v);
    }
    let mut w = scene::TriWriter::new(Vec::new(), "t", None, 12).unwrap();
    for t in mesh.triangles() {
        w.write(&t).unwrap();
    }
    out.push(w.finish().unwrap());
    out
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Token(usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(i, v)| Mutation::Insert(i, v)),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (
            any::<usize>(),
            prop_oneof![
                Just(" 4294967295"),
                Just(" -1"),
                Just(" nan"),
                Just(" 1e999"),
                Just("\n"),
                Just(" 255"),
                Just("element vertex 4000000000\n"),
                Just("property list uint uint vertex_indices\n"),
                Just(" 99999999999999999999"),
                Just("\r\n"),
                Just("end_header\n"),
                Just(" 0")
            ]
        )
            .prop_map(|(i, t)| Mutation::Token(i, t)),
    ]
}

fn apply(mut v: Vec<u8>, muts: &[Mutation]) -> Vec<u8> {
    for m in muts {
        let n = v.len().max(1);
        match m {
            Mutation::Flip(i, b) => {
                if !v.is_empty() {
                    let k = i % v.len();
                    v[k] ^= b | 1;
                }
            }
            Mutation::Truncate(i) => v.truncate(i % n),
            Mutation::Insert(i, bytes) => {
                let k = i % n;
                let k = k.min(v.len());
                v.splice(k..k, bytes.iter().copied());
            }
            Mutation::Delete(i, len) => {
                let k = (i % n).min(v.len());
                let e = (k + len).min(v.len());
                v.drain(k..e);
            }
            Mutation::Token(i, t) => {
                let k = (i % n).min(v.len());
                v.splice(k..k, t.bytes());
            }
        }
    }
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        all_readers(&bytes);
        let mut with_magic = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        with_magic.extend_from_slice(&bytes);
        all_readers(&with_magic);
        let mut ascii = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        ascii.extend_from_slice(&bytes);
        all_readers(&ascii);
        let mut tri = b"numTriangulos 2\nTriangulo ".to_vec();
        tri.extend_from_slice(&bytes);
        all_readers(&tri);
    }

    #[test]
    fn mutated_valid_files_never_panic(seed in 0usize..5, muts in proptest::collection::vec(mutation(), 1..5)) {
        let s = &seeds()[seed];
        all_readers(&apply(s.clone(), &muts));
    }

    #[test]
    fn random_geometry_never_panics(
        coords in proptest::collection::vec(prop_oneof![
            -3.0f64..3.0, Just(f64::NAN), Just(f64::INFINITY), Just(1e300), Just(-1e-300), Just(0.0)
        ], 27 * 4),
        proj in 0usize..6,
        shading in 0usize..3,
        bits in 1u32..17,
        cull in any::<bool>(),
    ) {
        let tris: Vec<Triangle> = coords.chunks(27).map(|c| Triangle {
            pos: [[c[0], c[1], c[2]], [c[3], c[4], c[5]], [c[6], c[7], c[8]]],
            normal: [[c[9], c[10], c[11]], [c[12], c[13], c[14]], [c[15], c[16], c[17]]],
            color: [[c[18], c[19], c[20]], [c[21], c[22], c[23]], [c[24], c[25], c[26]]],
        }).collect();
        let projection = [
            Projection::orthographic(View::Front), Projection::orthographic(View::Side),
            Projection::cavalier(View::Plan), Projection::cabinet(View::Front),
            Projection::perspective(View::Front, 60.0), Projection::perspective(View::Side, 120.0),
        ][proj];
        let b = Aabb { min: [-1.0; 3], max: [1.0; 3] };
        let cam = Camera::fit(&projection, &b, 24, 16, 0.05).unwrap();
        let mut l = Lighting::default_for(&cam);
        l.shading = [Shading::Flat, Shading::Gouraud, Shading::Phong][shading];
        let opts = RenderOptions { subpixel_bits: bits, cull_backfaces: cull, batch: 2, ..Default::default() };
        let (fb, st) = render(&mut SliceSource::new(&tris), &cam, &l, opts).unwrap();
        prop_assert_eq!(st.triangles_in, 4);
        prop_assert!(fb.depth.iter().all(|d| (0.0..=1.0).contains(d)));
        prop_assert!(st.pixels_written <= st.fragments);
        // Finite triangles' own bounds: also through a mesh source.
        let mut src = SliceSource::new(&tris);
        let mut v = Vec::new();
        while src.next_batch(3, &mut v).unwrap() > 0 {}
        prop_assert_eq!(v.len(), 4);
    }
}
