//! Any bytes through the streaming `.tri` reader, batch by batch, then a rewind.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scene::mesh::TriangleSource;
use scene::tri::TriReader;
use std::io::Cursor;

fuzz_target!(|data: &[u8]| {
    if let Ok(mut r) = TriReader::new(Cursor::new(data), "f.tri") {
        let mut v = Vec::new();
        while let Ok(n) = r.next_batch(5, &mut v) {
            if n == 0 {
                break;
            }
            v.clear();
        }
        let _ = r.rewind();
        let _ = r.finish();
    }
});
