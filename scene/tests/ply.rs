//! PLY reader/writer: formats, types, lists, skipping, colours, normals,
//! fan triangulation, streaming, round trips and every error kind.

mod common;

use common::*;
use scene::mesh::{MeshSource, NormalWeighting, TriangleSource};
use scene::ply::{self, PlyFormat, PlyReader, ScalarType};
use std::io::Cursor;

fn read(bytes: &[u8]) -> scene::Result<(scene::Mesh, ply::PlyReport)> {
    ply::read_ply_mesh(Cursor::new(bytes.to_vec()), "t.ply", NormalWeighting::Area)
}

fn err(bytes: &[u8]) -> scene::SceneError {
    match read(bytes) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

#[test]
fn ascii_quad_fan_and_skipping() {
    let (m, rep) = read(ASCII_QUAD.as_bytes()).unwrap();
    assert_eq!(m.positions.len(), 5);
    assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]]);
    assert_eq!(rep.faces.faces, 2);
    assert_eq!(rep.faces.triangles, 3);
    assert_eq!(rep.faces.polygons, 1);
    assert_eq!(rep.header.comments, vec!["made by hand"]);
    assert_eq!(rep.header.obj_info, vec!["test object"]);
    assert!(rep.had_colors && !rep.had_normals);
    assert_eq!(m.colors[0], [1.0, 0.0, 0.0]);
    assert_eq!(m.colors[3], [1.0, 1.0, 1.0]);
    assert!(rep.ignored.contains(&"vertex.confidence".to_string()));
    assert!(rep.ignored.contains(&"edge".to_string()));
    // Computed normals of the flat square point +z (CCW from +z).
    for i in 0..4 {
        let n = m.normals[i];
        assert!((n[2] - 1.0).abs() < 1e-12 || i == 0 || i == 1, "{i}: {n:?}");
    }
    assert!(m.normals_computed && !m.colors_defaulted);
}

#[test]
fn big_polygon_fan_counts() {
    // A 7-gon gives 5 triangles; a 2-vertex face is skipped.
    let mut s = String::from(
        "ply\nformat ascii 1.0\nelement vertex 7\nproperty double x\nproperty double y\nproperty double z\nelement face 3\nproperty list uchar uint vertex_indices\nend_header\n",
    );
    for i in 0..7 {
        let a = i as f64 * std::f64::consts::TAU / 7.0;
        s += &format!("{} {} 0\n", a.cos(), a.sin());
    }
    s += "7 0 1 2 3 4 5 6\n2 0 1\n3 6 5 4\n";
    let (m, rep) = read(s.as_bytes()).unwrap();
    assert_eq!(rep.faces.faces, 3);
    assert_eq!(rep.faces.triangles, 6);
    assert_eq!(rep.faces.polygons, 1);
    assert_eq!(rep.faces.skipped, 1);
    assert_eq!(
        m.faces[..5],
        [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [0, 5, 6]]
    );
    assert_eq!(m.faces[5], [6, 5, 4]);
}

#[test]
fn all_scalar_types_both_spellings_and_endianness() {
    let types = [
        ("char", "int8", -5i64),
        ("uchar", "uint8", 200),
        ("short", "int16", -30000),
        ("ushort", "uint16", 60000),
        ("int", "int32", -2_000_000_000),
        ("uint", "uint32", 4_000_000_000),
    ];
    for le in [true, false] {
        for spelling in 0..2 {
            let mut hdr = String::from("element vertex 1\n");
            for (i, t) in types.iter().enumerate() {
                hdr += &format!("property {} p{i}\n", if spelling == 0 { t.0 } else { t.1 });
            }
            let f32n = if spelling == 0 { "float" } else { "float32" };
            let f64n = if spelling == 0 { "double" } else { "float64" };
            hdr += &format!("property {f32n} x\nproperty {f64n} y\nproperty {f32n} z\n");
            hdr += "property list int16 uint8 junk\n";
            let bytes = binary_ply(le, &hdr, |b| {
                macro_rules! put {
                    ($v:expr) => {
                        if le {
                            b.extend_from_slice(&$v.to_le_bytes())
                        } else {
                            b.extend_from_slice(&$v.to_be_bytes())
                        }
                    };
                }
                put!(-5i8);
                put!(200u8);
                put!(-30000i16);
                put!(60000u16);
                put!(-2_000_000_000i32);
                put!(4_000_000_000u32);
                put!(1.5f32);
                put!(-2.25f64);
                put!(3.0f32);
                put!(3i16);
                b.extend_from_slice(&[1, 2, 3]);
            });
            let (m, _) = read(&bytes).unwrap();
            assert_eq!(
                m.positions,
                vec![[1.5, -2.25, 3.0]],
                "le={le} spelling={spelling}"
            );
            // Re-encode to ASCII and check every value survived.
            let mut out = Vec::new();
            ply::convert_ply_stream(
                Cursor::new(bytes.clone()),
                "in",
                &mut out,
                "out",
                PlyFormat::Ascii,
            )
            .unwrap();
            let text = String::from_utf8(out).unwrap();
            let body = text.split("end_header\n").nth(1).unwrap();
            let want: Vec<String> = types
                .iter()
                .map(|t| t.2.to_string())
                .chain(["1.5", "-2.25", "3.0", "3", "1", "2", "3"].map(String::from))
                .collect();
            assert_eq!(body.trim().split(' ').collect::<Vec<_>>(), want);
        }
    }
}

#[test]
fn ascii_binary_round_trips_are_lossless() {
    let src = ASCII_QUAD.as_bytes().to_vec();
    let (m0, _) = read(&src).unwrap();
    for fmt in [PlyFormat::BinaryLittleEndian, PlyFormat::BinaryBigEndian] {
        let mut bin = Vec::new();
        ply::convert_ply_stream(Cursor::new(src.clone()), "a", &mut bin, "b", fmt).unwrap();
        let (m1, r1) = read(&bin).unwrap();
        assert_eq!(r1.header.format, fmt);
        assert_eq!(m0, m1);
        let mut back = Vec::new();
        ply::convert_ply_stream(
            Cursor::new(bin.clone()),
            "b",
            &mut back,
            "a",
            PlyFormat::Ascii,
        )
        .unwrap();
        let (m2, r2) = read(&back).unwrap();
        assert_eq!(m0, m2, "ascii→bin→ascii keeps the mesh");
        assert_eq!(r2.header.comments, vec!["made by hand"]);
        // ... and every byte of the binary file.
        let mut bin2 = Vec::new();
        ply::convert_ply_stream(Cursor::new(back), "a", &mut bin2, "b", fmt).unwrap();
        assert_eq!(bin, bin2);
    }
}

#[test]
fn mesh_writer_round_trip_all_formats() {
    let mesh = scene::Builtin::Icosphere(1).mesh();
    for fmt in [
        PlyFormat::Ascii,
        PlyFormat::BinaryLittleEndian,
        PlyFormat::BinaryBigEndian,
    ] {
        let mut buf = Vec::new();
        ply::write_mesh_ply(&mesh, &mut buf, fmt, ScalarType::Float64, &[]).unwrap();
        let (m, rep) = read(&buf).unwrap();
        assert!(rep.had_normals && rep.had_colors);
        assert_eq!(m.positions, mesh.positions, "{fmt:?}");
        assert_eq!(m.faces, mesh.faces);
        for (a, b) in m.normals.iter().zip(&mesh.normals) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-15);
            }
        }
        assert_eq!(m.colors[0], [204.0 / 255.0; 3]); // 0.8 quantised to uchar
    }
}

#[test]
fn float_colours_normals_and_crlf() {
    let s = "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n\
property float nx\r\nproperty float ny\r\nproperty float nz\r\nproperty float red\r\nproperty float green\r\nproperty float blue\r\n\
element face 1\r\nproperty list uchar int vertex_index\r\nend_header\r\n\
0 0 0 0 0 2 0.25 0.5 1.5\r\n1 0 0 0 0 0 0 0 0\r\n0 1 0 0 3 4 1 1 1\r\n3 0 1 2\r\n\r\n";
    let (m, rep) = read(s.as_bytes()).unwrap();
    assert!(rep.had_normals && !m.normals_computed);
    assert_eq!(m.normals[0], [0.0, 0.0, 1.0]); // normalised
    assert_eq!(m.normals[1], [0.0, 0.0, 1.0]); // zero normal → +z fallback
    let n = m.normals[2];
    assert!(n[0] == 0.0 && (n[1] - 0.6).abs() < 1e-15 && (n[2] - 0.8).abs() < 1e-15);
    assert_eq!(m.colors[0], [0.25, 0.5, 1.0]); // clamped
}

#[test]
fn streaming_batches_and_rewind() {
    let mesh = scene::Builtin::Icosphere(2).mesh();
    let mut buf = Vec::new();
    ply::write_mesh_ply(
        &mesh,
        &mut buf,
        PlyFormat::BinaryLittleEndian,
        ScalarType::Float32,
        &[],
    )
    .unwrap();
    let mut r = PlyReader::new(Cursor::new(buf), "ball.ply").unwrap();
    r.read_vertices().unwrap();
    let mut sizes = Vec::new();
    let mut all = Vec::new();
    loop {
        let mut b = Vec::new();
        let n = r.next_faces(100, &mut b).unwrap();
        if n == 0 {
            break;
        }
        assert_eq!(n, b.len());
        sizes.push(n);
        all.extend(b);
    }
    assert_eq!(sizes, vec![100, 100, 100, 20]);
    assert_eq!(all, mesh.faces);
    r.rewind_faces().unwrap();
    let mut again = Vec::new();
    while r.next_faces(64, &mut again).unwrap() > 0 {}
    assert_eq!(again, mesh.faces);
    let stats = r.finish().unwrap();
    assert_eq!(stats.triangles, 320);
}

#[test]
fn polygon_fan_respects_batch_size() {
    // One 10-gon = 8 triangles, batches of 3.
    let mut s = String::from("ply\nformat ascii 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n");
    for i in 0..10 {
        s += &format!("{i} {} 0\n", i * i);
    }
    s += "10 0 1 2 3 4 5 6 7 8 9\n";
    let mut r = PlyReader::new(Cursor::new(s.into_bytes()), "p").unwrap();
    r.read_vertices().unwrap();
    let mut sizes = Vec::new();
    loop {
        let mut b = Vec::new();
        let n = r.next_faces(3, &mut b).unwrap();
        if n == 0 {
            break;
        }
        sizes.push(n);
    }
    assert_eq!(sizes, vec![3, 3, 2]);
}

#[test]
fn point_cloud_without_faces() {
    let s = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n";
    let (m, rep) = read(s.as_bytes()).unwrap();
    assert_eq!(m.positions.len(), 2);
    assert!(m.faces.is_empty());
    assert_eq!(rep.faces.triangles, 0);
}

#[test]
fn mesh_source_streams() {
    let mesh = scene::Builtin::Cube.mesh();
    let mut s = MeshSource::new(mesh);
    let mut out = Vec::new();
    assert_eq!(s.next_batch(5, &mut out).unwrap(), 5);
    assert_eq!(s.next_batch(50, &mut out).unwrap(), 7);
    assert_eq!(s.next_batch(50, &mut out).unwrap(), 0);
}

// ---------------------------------------------------------------- errors

const HDR: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

#[test]
fn error_truncated_ascii() {
    let e = err(format!("{HDR}0 0 0\n1 0 0\n").as_bytes());
    assert_eq!(e.code(), "truncated");
    let s = e.to_string();
    assert!(s.starts_with("t.ply:12:1: element `vertex` row 2"), "{s}");
}

#[test]
fn error_truncated_mid_row() {
    let e = err(format!("{HDR}0 0 0\n1 0 0\n0 1 0\n3 0 1").as_bytes());
    assert_eq!(e.code(), "truncated");
    let c = e.context.as_ref().unwrap();
    assert_eq!((c.element.as_str(), c.row), ("face", 0));
}

#[test]
fn error_truncated_binary_names_offset() {
    let bytes = binary_ply(
        true,
        "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n",
        |b| {
            for v in [0f32, 1.0, 2.0, 3.0, 4.0] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&[0, 0]); // half a float
        },
    );
    let hdr_len = bytes.len() - 22;
    let e = err(&bytes);
    assert_eq!(e.code(), "truncated");
    assert_eq!(
        e.location,
        scene::Location::Byte {
            offset: (hdr_len + 20) as u64
        }
    );
    let c = e.context.as_ref().unwrap();
    assert_eq!(
        (c.element.as_str(), c.row, c.property.as_deref()),
        ("vertex", 1, Some("z"))
    );
}

#[test]
fn error_index_out_of_range() {
    for idx in ["3", "-1", "99999999999"] {
        let e = err(format!("{HDR}0 0 0\n1 0 0\n0 1 0\n3 0 1 {idx}\n").as_bytes());
        if idx == "99999999999" {
            assert_eq!(e.code(), "bad_number", "out of int range");
        } else {
            assert_eq!(e.code(), "index_out_of_range");
            assert_eq!(
                e.location,
                scene::Location::Line {
                    line: 13,
                    column: 7
                }
            );
            assert!(e
                .to_string()
                .contains("element `face` row 0 property `vertex_indices`"));
        }
    }
    // Binary, uint index.
    let bytes = binary_ply(false, "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\n", |b| {
        b.extend_from_slice(&[0; 12]);
        b.push(3);
        for i in [0u32, 0, 7] {
            b.extend_from_slice(&i.to_be_bytes());
        }
    });
    let e = err(&bytes);
    assert!(matches!(
        e.kind,
        scene::ErrorKind::IndexOutOfRange { index: 7, count: 1 }
    ));
}

#[test]
fn error_nan_and_inf_coordinates() {
    for bad in ["nan", "inf", "-inf", "NaN"] {
        let e = err(format!("{HDR}0 0 0\n1 {bad} 0\n0 1 0\n3 0 1 2\n").as_bytes());
        assert_eq!(e.code(), "non_finite", "{bad}");
        assert_eq!(
            e.location,
            scene::Location::Line {
                line: 11,
                column: 3
            }
        );
        let c = e.context.as_ref().unwrap();
        assert_eq!((c.row, c.property.as_deref()), (1, Some("y")));
    }
    let bytes = binary_ply(
        true,
        "element vertex 1\nproperty double x\nproperty double y\nproperty double z\n",
        |b| {
            for v in [0f64, 0.0, f64::NAN] {
                b.extend_from_slice(&v.to_le_bytes());
            }
        },
    );
    assert_eq!(err(&bytes).code(), "non_finite");
}

#[test]
fn error_count_mismatches() {
    // Too few values on a row.
    let e = err(format!("{HDR}0 0\n1 0 0\n0 1 0\n3 0 1 2\n").as_bytes());
    assert_eq!(e.code(), "count_mismatch");
    assert_eq!(
        e.location,
        scene::Location::Line {
            line: 10,
            column: 4
        }
    );
    // Too many values on a row.
    let e = err(format!("{HDR}0 0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").as_bytes());
    assert_eq!(e.code(), "count_mismatch");
    // More rows than declared.
    let e = err(format!("{HDR}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n").as_bytes());
    assert_eq!(e.code(), "count_mismatch");
    assert_eq!(
        e.location,
        scene::Location::Line {
            line: 14,
            column: 1
        }
    );
    // List shorter than its count.
    let e = err(format!("{HDR}0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n").as_bytes());
    assert_eq!(e.code(), "count_mismatch");
    // Binary with trailing garbage.
    let bytes = binary_ply(
        true,
        "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n",
        |b| {
            b.extend_from_slice(&[0; 12]);
            b.extend_from_slice(b"xx");
        },
    );
    let e = err(&bytes);
    assert_eq!(e.code(), "count_mismatch");
    assert!(matches!(e.location, scene::Location::Byte { .. }));
    // ...but trailing whitespace is tolerated.
    let bytes = binary_ply(
        true,
        "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n",
        |b| {
            b.extend_from_slice(&[0; 12]);
            b.extend_from_slice(b"\n");
        },
    );
    assert!(read(&bytes).is_ok());
}

#[test]
fn error_unknown_format_and_version() {
    let e = err(b"ply\nformat binary_middle_endian 1.0\nend_header\n");
    assert_eq!(e.code(), "unknown_format");
    assert_eq!(e.location, scene::Location::Line { line: 2, column: 8 });
    let e = err(b"ply\nformat ascii 2.0\nend_header\n");
    assert_eq!(e.code(), "unsupported_version");
    assert_eq!(err(b"PLY\nformat ascii 1.0\n").code(), "not_ply");
    assert_eq!(err(b"").code(), "not_ply");
    assert_eq!(err(b"\x00\x01binary junk").code(), "not_ply");
}

#[test]
fn error_bad_header_lines() {
    let cases: &[(&str, &str)] = &[
        ("ply\nformat ascii 1.0\nelement vertex\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nproperty float x\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nbogus line\nend_header\n", "bad_header"),
        ("ply\nelement vertex 1\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n", "bad_header"),
        ("ply\nformat ascii 1.0\nelement vertex 1\n", "truncated"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n", "missing"),
        ("ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n", "unsupported"),
        ("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar float vertex_indices\nend_header\n", "bad_header"),
    ];
    for (text, code) in cases {
        let e = err(text.as_bytes());
        assert_eq!(e.code(), *code, "{text:?}: {e}");
    }
    let e = err(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n");
    assert_eq!(
        e.location,
        scene::Location::Line {
            line: 5,
            column: 16
        }
    );
}

#[test]
fn error_bad_numbers() {
    let e = err(format!("{HDR}0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n").as_bytes());
    assert_eq!(e.code(), "bad_number");
    let e = err(format!("{HDR}0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n").as_bytes());
    assert_eq!(e.code(), "bad_number"); // 300 does not fit uchar
    let e = err(format!("{HDR}0 0 0\n1 0 0\n0 1 0\n3 0 1 2.0\n").as_bytes());
    assert_eq!(e.code(), "bad_number");
}

#[test]
fn error_forged_counts_fail_fast() {
    // A forged huge vertex count on a tiny file: truncation, not allocation
    // (tests/alloc.rs measures the allocation).
    let s = "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n";
    assert_eq!(err(s.as_bytes()).code(), "truncated");
    // More vertices than 32-bit indices can address.
    let s = "ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    assert_eq!(err(s.as_bytes()).code(), "unsupported");
    // A forged list length.
    let bytes = binary_ply(true, "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\n", |b| {
        b.extend_from_slice(&[0; 12]);
        b.extend_from_slice(&4_000_000_000u32.to_le_bytes());
    });
    assert_eq!(err(&bytes).code(), "unsupported");
}

#[test]
fn api_misuse_is_an_error_not_a_panic() {
    let mut r = PlyReader::new(Cursor::new(ASCII_QUAD.as_bytes().to_vec()), "q").unwrap();
    let mut v = Vec::new();
    assert_eq!(
        r.next_faces(10, &mut v).unwrap_err().code(),
        "invalid_parameter"
    );
    r.read_vertices().unwrap();
    assert_eq!(r.read_vertices().unwrap_err().code(), "invalid_parameter");
}
