//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// A fresh scratch directory under the system temp dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("morpho-scene-{}-{}", name, std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small valid ASCII PLY: a unit square (quad, fan-split into 2 triangles)
/// plus a triangle, with colours, an unknown vertex property and an
/// unknown element.
pub const ASCII_QUAD: &str = "ply\n\
format ascii 1.0\n\
comment made by hand\n\
obj_info test object\n\
element vertex 5\n\
property float x\n\
property float y\n\
property float z\n\
property float confidence\n\
property uchar red\n\
property uchar green\n\
property uchar blue\n\
element face 2\n\
property list uchar int vertex_indices\n\
element edge 1\n\
property int vertex1\n\
property int vertex2\n\
end_header\n\
0 0 0 0.5 255 0 0\n\
1 0 0 0.5 0 255 0\n\
1 1 0 0.5 0 0 255\n\
0 1 0 0.5 255 255 255\n\
0.5 0.5 1 1 0 0 0\n\
4 0 1 2 3\n\
3 0 1 4\n\
0 1\n";

/// Binary PLY bytes from a header (without the format line) and a body
/// writer.
pub fn binary_ply(le: bool, header_rest: &str, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut v = format!(
        "ply\nformat {} 1.0\n{}end_header\n",
        if le {
            "binary_little_endian"
        } else {
            "binary_big_endian"
        },
        header_rest
    )
    .into_bytes();
    body(&mut v);
    v
}
