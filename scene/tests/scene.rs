//! Spec dispatch, info, conversion and streaming entry points.

mod common;

use common::*;
use scene::mesh::TriangleSource;
use scene::ply::{PlyFormat, ScalarType};
use scene::{convert, load_scene, open_scene, parse_spec, scene_info, ConvertOptions, SceneSpec};
use std::fs;

#[test]
fn dispatch_on_spec() {
    let dir = scratch("dispatch");
    let ply = dir.join("quad.PLY");
    fs::write(&ply, ASCII_QUAD).unwrap();
    let noext = dir.join("quad");
    fs::write(&noext, ASCII_QUAD).unwrap();
    let tri = dir.join("t.dat");
    fs::write(&tri, "numTriangulos 0\n").unwrap();
    let junk = dir.join("junk.bin");
    fs::write(&junk, "hello").unwrap();
    let p = |x: &std::path::Path| x.to_str().unwrap().to_string();
    assert!(matches!(parse_spec(&p(&ply)).unwrap(), SceneSpec::Ply(_)));
    assert!(matches!(parse_spec(&p(&noext)).unwrap(), SceneSpec::Ply(_)));
    assert!(matches!(parse_spec(&p(&tri)).unwrap(), SceneSpec::Tri(_)));
    assert!(matches!(
        parse_spec("builtin:cube").unwrap(),
        SceneSpec::Builtin(_)
    ));
    assert_eq!(parse_spec(&p(&junk)).unwrap_err().code(), "unknown_spec");
    assert_eq!(parse_spec("").unwrap_err().code(), "unknown_spec");
    assert_eq!(
        parse_spec("builtin:nope").unwrap_err().code(),
        "unknown_spec"
    );
    let e = load_scene(&p(&dir.join("missing.ply"))).unwrap_err();
    assert_eq!(e.code(), "io");
    assert!(e.to_string().contains("missing.ply"));
    assert_eq!(load_scene(&p(&ply)).unwrap().faces.len(), 3);
    assert_eq!(load_scene("builtin:icosphere:2").unwrap().faces.len(), 320);
}

#[test]
fn info_for_every_kind() {
    let dir = scratch("info");
    let ply = dir.join("quad.ply");
    fs::write(&ply, ASCII_QUAD).unwrap();
    let i = scene_info(ply.to_str().unwrap()).unwrap();
    assert_eq!(i.format, "ply ascii");
    assert_eq!(
        (i.vertices, i.faces, i.triangles, i.polygons_triangulated),
        (5, 2, 3, 1)
    );
    assert!(!i.has_normals && i.has_colors);
    assert_eq!(i.elements.len(), 3);
    assert_eq!(
        i.elements[1].properties,
        vec!["list uchar int vertex_indices"]
    );
    assert!(i.ignored.contains(&"edge".to_string()));
    assert_eq!(i.bounds.unwrap().max, [1.0, 1.0, 1.0]);
    assert_eq!(i.file_bytes, Some(ASCII_QUAD.len() as u64));
    let json: serde_json::Value = serde_json::from_str(&i.to_json()).unwrap();
    assert_eq!(json["triangles"], 3);
    assert_eq!(json["comments"][0], "made by hand");
    let text = i.to_string();
    assert!(
        text.contains("triangles:  3 (1 polygons fan-triangulated"),
        "{text}"
    );

    let b = scene_info("builtin:icosphere:2").unwrap();
    assert_eq!(
        (
            b.format.as_str(),
            b.vertices,
            b.triangles,
            b.degenerate_triangles
        ),
        ("builtin", 162, 320, 0)
    );

    let tri = dir.join("ball.tri");
    convert("builtin:icosphere:1", &tri, &ConvertOptions::default()).unwrap();
    let t = scene_info(tri.to_str().unwrap()).unwrap();
    assert_eq!(
        (t.format.as_str(), t.triangles, t.vertices),
        ("tri", 80, 240)
    );
    assert!(t.viewport.is_some());
    // info validates the whole file.
    let bad = dir.join("bad.ply");
    fs::write(&bad, ASCII_QUAD.replace("3 0 1 4", "3 0 1 9")).unwrap();
    assert_eq!(
        scene_info(bad.to_str().unwrap()).unwrap_err().code(),
        "index_out_of_range"
    );
}

#[test]
fn convert_ply_to_tri_and_back() {
    let dir = scratch("convert");
    let src = dir.join("quad.ply");
    fs::write(&src, ASCII_QUAD).unwrap();
    let tri = dir.join("quad.tri");
    let opts = ConvertOptions {
        width: 200,
        ..Default::default()
    };
    let rep = convert(src.to_str().unwrap(), &tri, &opts).unwrap();
    assert_eq!(
        (rep.triangles, rep.vertices, rep.polygons_triangulated),
        (3, 5, 1)
    );
    assert!(rep.normals_computed && !rep.colors_defaulted);
    let vp = rep.viewport.unwrap();
    assert_eq!((vp.width, vp.height), (200, 200));
    let text = fs::read_to_string(&tri).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("Coordenadas "));
    assert_eq!(lines.next(), Some("numTriangulos 3"));
    assert_eq!(
        text.lines().filter(|l| l.starts_with("Triangulo ")).count(),
        3
    );
    // The .tri triangles equal the PLY mesh's.
    let m_ply = load_scene(src.to_str().unwrap()).unwrap();
    let m_tri = load_scene(tri.to_str().unwrap()).unwrap();
    let a: Vec<_> = m_ply.triangles().collect();
    let b: Vec<_> = m_tri.triangles().collect();
    assert_eq!(a, b);
    assert_eq!(m_tri.viewport, Some(vp));
    // .tri → binary PLY → info
    let back = dir.join("back.ply");
    let opts = ConvertOptions {
        ply_format: PlyFormat::BinaryBigEndian,
        ply_coord: ScalarType::Float64,
        ..Default::default()
    };
    convert(tri.to_str().unwrap(), &back, &opts).unwrap();
    let m_back = load_scene(back.to_str().unwrap()).unwrap();
    assert_eq!(m_back.positions.len(), 9);
    let c: Vec<_> = m_back.triangles().map(|t| t.pos).collect();
    assert_eq!(c, a.iter().map(|t| t.pos).collect::<Vec<_>>());
    // .tri → .tri keeps everything.
    let again = dir.join("again.tri");
    convert(tri.to_str().unwrap(), &again, &ConvertOptions::default()).unwrap();
    assert_eq!(fs::read_to_string(&again).unwrap(), text);
}

#[test]
fn convert_binary_ply_to_ascii_in_place_and_failures() {
    let dir = scratch("convert2");
    let bin = dir.join("ball.ply");
    let opts = ConvertOptions {
        ply_format: PlyFormat::BinaryLittleEndian,
        ..Default::default()
    };
    convert("builtin:icosphere:2", &bin, &opts).unwrap();
    let before = load_scene(bin.to_str().unwrap()).unwrap();
    // Binary → ASCII onto itself: safe because of the temporary file.
    let rep = convert(bin.to_str().unwrap(), &bin, &ConvertOptions::default()).unwrap();
    assert_eq!(rep.output_format, "ply ascii");
    assert!(fs::read_to_string(&bin)
        .unwrap()
        .contains("format ascii 1.0"));
    assert_eq!(load_scene(bin.to_str().unwrap()).unwrap(), before);
    // A failing conversion leaves no output and no temporary file.
    let bad = dir.join("bad.ply");
    fs::write(&bad, ASCII_QUAD.replace("0 1\n", "")).unwrap();
    let out = dir.join("out.tri");
    assert_eq!(
        convert(bad.to_str().unwrap(), &out, &ConvertOptions::default())
            .unwrap_err()
            .code(),
        "truncated"
    );
    let out2 = dir.join("out.ply");
    assert!(convert(bad.to_str().unwrap(), &out2, &ConvertOptions::default()).is_err());
    let left: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
    // Unknown output type.
    assert_eq!(
        convert(
            "builtin:cube",
            &dir.join("x.obj"),
            &ConvertOptions::default()
        )
        .unwrap_err()
        .code(),
        "unknown_spec"
    );
}

#[test]
fn streaming_open_scene() {
    let dir = scratch("stream");
    // Binary PLY with normals: one pass, batches bounded by the request.
    let src = dir.join("ico.ply");
    let m = scene::Builtin::Icosphere(3).mesh();
    let mut v = Vec::new();
    scene::ply::write_mesh_ply(
        &m,
        &mut v,
        PlyFormat::BinaryLittleEndian,
        ScalarType::Float64,
        &[],
    )
    .unwrap();
    fs::write(&src, v).unwrap();
    let s = src.to_str().unwrap();
    let mut st = open_scene(s).unwrap();
    assert_eq!(st.bounds.max.map(|v| (v * 1e6).round()), [1e6; 3]);
    let mut n = 0;
    let mut out = Vec::new();
    loop {
        out.clear();
        let k = st.next_batch(1000, &mut out).unwrap();
        if k == 0 {
            break;
        }
        assert!(k <= 1000);
        n += k;
    }
    assert_eq!(n, 1280);
    // PLY without normals: two passes, same triangles as the in-memory load.
    let q = dir.join("q.ply");
    fs::write(&q, ASCII_QUAD).unwrap();
    let mut st = open_scene(q.to_str().unwrap()).unwrap();
    assert_eq!(st.triangles, Some(3));
    let mut out = Vec::new();
    while st.next_batch(2, &mut out).unwrap() > 0 {}
    let mem: Vec<_> = load_scene(q.to_str().unwrap())
        .unwrap()
        .triangles()
        .collect();
    assert_eq!(out, mem);
    // Errors surface from the stream too (trailing data found at the end).
    let bad = dir.join("bad.ply");
    fs::write(&bad, format!("{ASCII_QUAD}1 2\n")).unwrap();
    assert_eq!(
        open_scene(bad.to_str().unwrap()).err().unwrap().code(),
        "count_mismatch"
    );
}

#[test]
fn render_scene_uses_file_viewport() {
    let dir = scratch("vp");
    let tri = dir.join("ball.tri");
    convert(
        "builtin:icosphere:2",
        &tri,
        &ConvertOptions {
            width: 90,
            height: Some(60),
            ..Default::default()
        },
    )
    .unwrap();
    let out =
        scene::render_scene(tri.to_str().unwrap(), &scene::RenderSettings::default()).unwrap();
    assert_eq!((out.framebuffer.width, out.framebuffer.height), (90, 60));
    assert_eq!(out.stats.triangles_in, 320);
    assert!(out.stats.pixels_written > 1000);
    // Builtin and .tri of the same ball give the same image at the same window.
    let direct = scene::render_scene(
        "builtin:icosphere:2",
        &scene::RenderSettings {
            size: Some((90, 60)),
            ..Default::default()
        },
    )
    .unwrap();
    let diff = direct
        .framebuffer
        .color
        .iter()
        .zip(&out.framebuffer.color)
        .filter(|(a, b)| a != b)
        .count();
    assert!(diff < 60, "{diff} differing channels");
}

#[test]
fn stream_is_send() {
    fn is_send<T: Send>(_: &T) {}
    let s = open_scene("builtin:triangle").unwrap();
    is_send(&s);
}
