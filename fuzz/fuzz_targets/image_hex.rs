//! Any bytes through the memory-image readers (hex text and `MPHO` binary, sniffed); what
//! reads must survive write → read in both forms.
#![no_main]

use libfuzzer_sys::fuzz_target;
use model::image::{ImageFormat, MemoryImage};

fuzz_target!(|data: &[u8]| {
    if let Ok(img) = MemoryImage::from_bytes(data) {
        for f in [ImageFormat::Hex, ImageFormat::Bin] {
            let back = MemoryImage::from_bytes(&img.encode(f))
                .unwrap_or_else(|e| panic!("{f:?} re-read failed: {e}"));
            // Empty segments are dropped by the writers.
            let mut want = img.clone();
            want.segments.retain(|s| !s.words.is_empty());
            assert_eq!(back, want, "{f:?} round trip");
        }
    }
});
