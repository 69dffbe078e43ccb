//! Any bytes through every PLY entry point: whole-mesh reads, streaming face batches and
//! re-encoding. Errors are fine; a panic, hang or unbounded allocation is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scene::mesh::NormalWeighting;
use scene::ply::{self, PlyFormat, PlyReader};
use std::io::Cursor;

fuzz_target!(|data: &[u8]| {
    let _ = ply::read_ply_mesh(Cursor::new(data), "f.ply", NormalWeighting::Area);
    let mut sink = Vec::new();
    let _ = ply::convert_ply_stream(
        Cursor::new(data),
        "f.ply",
        &mut sink,
        "o.ply",
        PlyFormat::BinaryBigEndian,
    );
    if let Ok(mut r) = PlyReader::new(Cursor::new(data), "f.ply") {
        if r.read_vertices().is_ok() {
            let mut v = Vec::new();
            while let Ok(n) = r.next_faces(7, &mut v) {
                if n == 0 {
                    break;
                }
                v.clear();
            }
            let _ = r.rewind_faces();
            let _ = r.finish();
        }
    }
});
