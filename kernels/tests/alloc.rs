//! Chunked rendering keeps the heap bounded: a counting global allocator measures the peak
//! heap use of renders of a streamed scene 10x apart in size (docs/kernels.md §7). One test
//! per binary: the allocator is global. Cost: about 10 s (three model renders of 0.1–0.3 M triangles).

use kernels::{render, Engine, RenderOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = CURRENT.fetch_add(l.size(), Ordering::SeqCst) + l.size();
            PEAK.fetch_max(now, Ordering::SeqCst);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        CURRENT.fetch_sub(l.size(), Ordering::SeqCst);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            if new >= l.size() {
                let now = CURRENT.fetch_add(new - l.size(), Ordering::SeqCst) + (new - l.size());
                PEAK.fetch_max(now, Ordering::SeqCst);
            } else {
                CURRENT.fetch_sub(l.size() - new, Ordering::SeqCst);
            }
        }
        q
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Peak heap growth (bytes) while rendering `n` streamed triangles; the batch count.
fn peak_render(n: u64, chunk_batches: usize) -> (usize, u64) {
    let opts = RenderOptions {
        engine: Engine::Model,
        size: Some((512, 512)),
        compare: false,
        chunk_batches,
        ..RenderOptions::default()
    };
    let base = CURRENT.load(Ordering::SeqCst);
    PEAK.store(base, Ordering::SeqCst);
    let out = render(&format!("builtin:icostream:{n}"), &opts).expect("render");
    let peak = PEAK.load(Ordering::SeqCst) - base;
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
