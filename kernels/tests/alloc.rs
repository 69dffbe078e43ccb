//! Chunked rendering keeps the heap bounded: a counting global allocator measures the peak
//! heap use of renders of a streamed scene 10x apart in size (docs/kernels.md §7). One test
//! per binary: the allocator is global. Cost: about 10 s (three model renders of 0.1–0.3 M triangles).

use kernels::{render, Engine, RenderOptions};

// The scene crate's counting allocator (installs itself as this binary's global allocator).
#[path = "../../scene/tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::peak_during;

/// Peak heap growth (bytes) while rendering `n` streamed triangles; the batch count.
fn peak_render(n: u64, chunk_batches: usize) -> (usize, u64) {
    let mut opts = RenderOptions {
        engine: Engine::Model,
        ..RenderOptions::default()
    };
    opts.front.size = Some((512, 512));
    opts.report.compare = false;
    opts.batch.chunk_batches = chunk_batches;
    let mut out = None;
    let peak = peak_during(|| out = Some(render(&format!("builtin:icostream:{n}"), &opts)));
    let out = out.expect("ran").expect("render");
    let k = out.report.kernel.expect("kernel stats");
    assert_eq!(out.report.triangles, n);
    (peak, k.batches)
}

#[test]
fn chunked_render_heap_does_not_grow_with_the_scene() {
    const CHUNK: usize = 64;
    // Both prefixes of the level-7 icosphere (327 680 faces): triangles of the same size.
    let (small, b_small) = peak_render(90_000, CHUNK);
    let (large, b_large) = peak_render(320_000, CHUNK);
    eprintln!("peak heap: {small} B for {b_small} batches, {large} B for {b_large} batches");
    assert!(
        b_large > 4 * CHUNK as u64 && b_large > 2 * b_small,
        "{b_small} {b_large}"
    );
    // The fixed part (measured 29 MB): 4 MiB of model memory, the sort window of 16 K
    // triangles' pieces, one chunk's data, the model's Z-buffer, the image.
    assert!(large < 40 << 20, "peak {large} B");
    assert!(large < small + small / 4, "{small} B → {large} B");
    // Unchunked, the scene data (1152 words per batch) would be held whole.
    let (whole, _) = peak_render(90_000, 1 << 20);
    assert!(
        whole > small + (b_small as usize * 1152 * 4) / 2,
        "unchunked {whole} B vs chunked {small} B"
    );
}
