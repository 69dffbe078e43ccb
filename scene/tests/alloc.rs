//! Forged header counts must not allocate: a counting global allocator
//! measures the peak heap use while reading files that declare billions of
//! rows but carry only a few. (One test per binary: the allocator is global.)

use std::io::Cursor;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::peak_during;

#[test]
fn forged_counts_do_not_allocate() {
    const LIMIT: usize = 1 << 20; // the reader's fixed buffers are ~64 KiB
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("binary vertex count", {
            let mut v = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 4000000000\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
            v.extend_from_slice(&[0u8; 36]);
            v
        }),
        ("ascii vertex count", b"ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty double x\nproperty double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n0 0 0 0 0 1 1 2 3\n".to_vec()),
        ("face count and list length", {
            let mut v = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 4000000000\nproperty list uint uint vertex_indices\nelement junk 4000000000\nproperty list uint double stuff\nend_header\n".to_vec();
            v.extend_from_slice(&[0u8; 36]);
            v.extend_from_slice(&65536u32.to_be_bytes());
            v.extend_from_slice(&[0u8; 64]);
            v
        }),
        ("skipped element list", {
            let mut v = b"ply\nformat binary_little_endian 1.0\nelement junk 4000000000\nproperty list uint double stuff\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
            v.extend_from_slice(&4_000_000_000u32.to_le_bytes());
            v.extend_from_slice(&[0u8; 64]);
            v
        }),
        ("tri count", b"numTriangulos 4000000000\nTriangulo 0 0 0 0 0 1 1 0 0 1 0 0 0 0 1 0 1 0 0 1 0 0 0 1 0 0 1\n".to_vec()),
    ];
    for (what, bytes) in cases {
        let mut result = None;
        let peak = peak_during(|| {
            let r = if bytes.starts_with(b"ply") {
                scene::ply::read_ply_mesh(
                    Cursor::new(&bytes[..]),
                    "forged",
                    scene::NormalWeighting::Area,
                )
                .map(|_| ())
            } else {
                scene::TriReader::new(Cursor::new(&bytes[..]), "forged")
                    .and_then(|r| r.finish().map(|_| ()))
            };
            result = Some(r.err().map(|e| e.code()));
        });
        eprintln!("{what}: peak heap {peak} bytes");
        assert!(peak < LIMIT, "{what}: peak {peak} bytes");
        let code = result.flatten();
        assert!(
            matches!(code, Some("truncated") | Some("unsupported")),
            "{what}: {code:?}"
        );
    }
    // Sanity check that the counter works: a real 4 MB allocation shows.
    let peak = peak_during(|| {
        let v = vec![1u8; 4 << 20];
        std::hint::black_box(&v);
    });
    assert!(peak >= 4 << 20);
}
