//! Throughput of the model on the synthetic MAC kernel (run with
//! `cargo test -p model --release --test sim_bench -- --nocapture`).

#[test]
fn bench_mac_kernel() {
    let cycles = if cfg!(debug_assertions) {
        200_000
    } else {
        5_000_000
    };
    let r = model::sim::bench_mac(cycles);
    println!(
        "bench_mac: {} cycles in {:.3} s = {:.2} M array-cycles/s ({} cell-contexts, {} broadcasts)",
        r.cycles,
        r.seconds,
        r.cycles_per_second / 1e6,
        r.cell_contexts,
        r.broadcasts
    );
    assert_eq!(r.cycles, cycles);
    // Nearly every cycle all 64 cells execute a context.
    assert!(r.cell_contexts > 60 * cycles * 9 / 10, "{r:?}");
}
