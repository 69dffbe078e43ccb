//! The `.tri` format: write → read round trip, streaming, errors with
//! file:line:column.

use scene::mesh::{Triangle, TriangleSource, Viewport};
use scene::tri::{TriReader, TriWriter};
use std::io::Cursor;

fn tri(seed: f64) -> Triangle {
    Triangle {
        pos: [
            [seed, 0.1, -3.5],
            [1.0 / 3.0, 2e-300, 7.25],
            [-1e300, 0.0, 1.0],
        ],
        normal: [[0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [1.0, 0.0, 0.0]],
        color: [[0.8, 0.8, 0.8], [1.0, 0.0, 0.5], [0.123456789, 0.0, 1.0]],
    }
}

fn read_all(bytes: &[u8]) -> scene::Result<(Option<Viewport>, Vec<Triangle>)> {
    let mut r = TriReader::new(Cursor::new(bytes.to_vec()), "t.tri")?;
    let mut out = Vec::new();
    while r.next_batch(2, &mut out)? > 0 {}
    Ok((r.viewport(), out))
}

#[test]
fn write_read_round_trip_is_exact() {
    let vp = Viewport {
        xmin: -512.732,
        xmax: 512.732,
        ymin: -350.0,
        ymax: 350.0,
        width: 1024,
        height: 699,
    };
    let tris: Vec<Triangle> = (0..5).map(|i| tri(i as f64 * 0.1)).collect();
    let mut w = TriWriter::new(Vec::new(), "t.tri", Some(&vp), 5).unwrap();
    for t in &tris {
        w.write(t).unwrap();
    }
    let bytes = w.finish().unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(text.starts_with("Coordenadas -512.732 512.732 -350.0 350.0 1024 699\nnumTriangulos 5\nTriangulo 0.0 0.1 -3.5 "));
    let (v, back) = read_all(&bytes).unwrap();
    assert_eq!(v, Some(vp));
    assert_eq!(back, tris);
}

#[test]
fn source_format_example_reads() {
    let s = "Coordenadas -1 1 -1 1 10 10\nnumTriangulos 1\n\nTriangulo 0 0 0 0 0 1 1 0 0  1 0 0 0 0 1 0 1 0  0 1 0 0 0 1 0 0 1\n";
    let (v, t) = read_all(s.as_bytes()).unwrap();
    assert_eq!(v.unwrap().width, 10);
    assert_eq!(t[0].color[1], [0.0, 1.0, 0.0]);
    // Coordenadas is optional.
    let s = "numTriangulos 0\n";
    assert_eq!(read_all(s.as_bytes()).unwrap(), (None, vec![]));
}

#[test]
fn writer_checks_count() {
    let mut w = TriWriter::new(Vec::new(), "w", None, 1).unwrap();
    w.write(&tri(0.0)).unwrap();
    assert_eq!(w.write(&tri(0.0)).unwrap_err().code(), "count_mismatch");
    let w = TriWriter::new(Vec::new(), "w", None, 2).unwrap();
    assert_eq!(w.finish().unwrap_err().code(), "count_mismatch");
}

const LINE: &str = "Triangulo 0 0 0 0 0 1 1 0 0 1 0 0 0 0 1 0 1 0 0 1 0 0 0 1 0 0 1";

fn err(s: &str) -> scene::SceneError {
    read_all(s.as_bytes()).unwrap_err()
}

fn at(e: &scene::SceneError) -> (u64, u64) {
    match e.location {
        scene::Location::Line { line, column } => (line, column),
        other => panic!("{other:?}"),
    }
}

#[test]
fn errors_carry_line_and_column() {
    // Truncated: fewer lines than declared.
    let e = err(&format!("numTriangulos 2\n{LINE}\n"));
    assert_eq!((e.code(), at(&e)), ("truncated", (3, 1)));
    // Too many lines.
    let e = err(&format!("numTriangulos 1\n{LINE}\n{LINE}\n"));
    assert_eq!((e.code(), at(&e)), ("count_mismatch", (3, 1)));
    // A short record.
    let short = &LINE[..LINE.len() - 2];
    let e = err(&format!("numTriangulos 1\n{short}\n"));
    assert_eq!(e.code(), "count_mismatch");
    assert_eq!(at(&e), (2, short.len() as u64 + 1));
    assert!(e.to_string().contains("Rb2"), "{e}");
    // Extra number.
    let e = err(&format!("numTriangulos 1\n{LINE} 5\n"));
    assert_eq!(e.code(), "count_mismatch");
    // Bad number, with its column.
    let bad = LINE.replacen(" 1 0 0 1", " 1 0 x 1", 1);
    let e = err(&format!("numTriangulos 1\n{bad}\n"));
    assert_eq!(e.code(), "bad_number");
    assert_eq!(at(&e).1, bad.find(" x").unwrap() as u64 + 2);
    // NaN and infinity.
    let e = err(&format!(
        "numTriangulos 1\n{}\n",
        LINE.replacen("Triangulo 0", "Triangulo nan", 1)
    ));
    assert_eq!((e.code(), at(&e)), ("non_finite", (2, 11)));
    let e = err(&format!(
        "numTriangulos 1\n{}\n",
        LINE.replacen("Triangulo 0", "Triangulo -inf", 1)
    ));
    assert_eq!(e.code(), "non_finite");
    // Wrong keywords.
    let e = err("numTriangulos 1\nTriangle 1 2 3\n");
    assert_eq!((e.code(), at(&e)), ("syntax", (2, 1)));
    let e = err("Coordenadas 0 1 0 1 10 10\nnumTriangles 1\n");
    assert_eq!((e.code(), at(&e)), ("syntax", (2, 1)));
    let e = err("hello\n");
    assert_eq!(e.code(), "syntax");
    let e = err("");
    assert_eq!(e.code(), "syntax");
    // Bad counts and viewports.
    assert_eq!(err("numTriangulos -1\n").code(), "bad_number");
    assert_eq!(err("numTriangulos\n").code(), "count_mismatch");
    assert_eq!(
        err("Coordenadas 1 0 0 1 10 10\nnumTriangulos 0\n").code(),
        "invalid_parameter"
    );
    assert_eq!(
        err("Coordenadas 0 1 0 1 0 10\nnumTriangulos 0\n").code(),
        "invalid_parameter"
    );
    assert_eq!(
        err("Coordenadas 0 1 0 1 10\nnumTriangulos 0\n").code(),
        "count_mismatch"
    );
}

#[test]
fn forged_count_streams_without_allocating() {
    // 4e9 declared, 1 present: one triangle read, then a truncation error.
    let s = format!("numTriangulos 4000000000\n{LINE}\n");
    let mut r = TriReader::new(Cursor::new(s.into_bytes()), "f.tri").unwrap();
    let mut out = Vec::new();
    let e = r.next_batch(1000, &mut out).unwrap_err();
    assert_eq!(e.code(), "truncated");
    assert_eq!(out.len(), 1);
}
