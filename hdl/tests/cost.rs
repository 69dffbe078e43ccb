//! hdl::cost: the RAM-bit formula matches the RAMs the built design declares, the flip-flop
//! count does not depend on the memory sizes, and `fastclear` costs what architecture.md §7
//! says (its tags, 12 flip-flops), `ztie` its keys (1 088 flip-flops: a key register per
//! cell, two latched and two forwarded keys), the base machine nothing of either.

use hdl::cost::{hardware_cost, ram_bits, walk};
use hdl::RtlConfig;
use model::arch::Arch;

fn cfg(w: usize, h: usize, fb: usize, arch: Arch) -> RtlConfig {
    RtlConfig {
        zbuf_width: w,
        zbuf_height: h,
        fb_depth: fb,
        arch,
        ..Default::default()
    }
}

#[test]
fn ram_formula_and_flip_flops_match_the_built_design() {
    let fast = Arch::parse("fastclear").unwrap();
    let tie = Arch::parse("ztie").unwrap();
    for arch in [
        Arch::BASE,
        fast,
        tie,
        Arch::parse("fastclear+ztie").unwrap(),
    ] {
        let mut ffs = None;
        for (w, h, fb) in [(1, 1, 8), (5, 3, 16), (16, 8, 64)] {
            let c = cfg(w, h, fb, arch);
            let walked = walk(&c).unwrap();
            for (block, bits) in ram_bits(&c) {
                let got = walked.get(block).map_or(0, |b| b.ram_bits);
                assert_eq!(got, bits, "{arch} {w}x{h} fb {fb}: {block}");
            }
            let total_ram: u64 = walked.values().map(|b| b.ram_bits).sum();
            assert_eq!(
                total_ram,
                ram_bits(&c).values().sum::<u64>(),
                "no other RAM"
            );
            let ff: u64 = walked.values().map(|b| b.flip_flops).sum();
            assert_eq!(
                *ffs.get_or_insert(ff),
                ff,
                "{arch}: flip-flops independent of sizes"
            );
            let cost = hardware_cost(&c).unwrap();
            assert_eq!((cost.flip_flops, cost.ram_bits), (ff, total_ram));
        }
    }
    let (b, f) = (
        hardware_cost(&cfg(64, 64, 1024, Arch::BASE)).unwrap(),
        hardware_cost(&cfg(64, 64, 1024, fast)).unwrap(),
    );
    assert_eq!(
        f.flip_flops - b.flip_flops,
        12,
        "epoch and two forwarded tags"
    );
    assert_eq!(
        f.ram_bits - b.ram_bits,
        8 * (64 * 64 / 2) * 4,
        "tags banked like depth"
    );
    let t = hardware_cost(&cfg(64, 64, 1024, tie)).unwrap();
    assert_eq!(
        t.flip_flops - b.flip_flops,
        64 * 16 + 4 * 16,
        "cell keys, latched, forwarded"
    );
    assert_eq!(
        t.ram_bits - b.ram_bits,
        8 * (64 * 64 / 2) * 16,
        "keys banked like depth"
    );
    assert!(b.flip_flops > 10_000, "the whole system: {b:?}");
    assert!(b
        .blocks
        .iter()
        .any(|x| x.block == "tiny_risc" && x.flip_flops > 0));
    assert!(hardware_cost(&cfg(0, 1, 8, Arch::BASE)).is_err());
}
