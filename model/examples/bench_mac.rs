//! `CARGO_TARGET_DIR=/work/targets/model cargo run -p model --release --example bench_mac [CYCLES]`
fn main() {
    let cycles = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000_000u64);
    let r = model::sim::bench_mac(cycles);
    println!(
        "bench_mac: {} cycles in {:.3} s = {:.2} M array-cycles/s ({:.1} cell-contexts/cycle)",
        r.cycles,
        r.seconds,
        r.cycles_per_second / 1e6,
        r.cell_contexts as f64 / r.cycles.max(1) as f64
    );
}
