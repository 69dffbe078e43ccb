//! Limits of `morpho run`: Z-buffer sizes (zero, beyond the 12-bit Z ports), memory sizes
//! and the cycle limit, on both engines; each a clear message and its exit status.

mod cli_common;
use cli_common::*;

fn halt_image(test: &str) -> String {
    let d = scratch(test);
    let (src, hex) = (d.join("h.s"), d.join("h.hex"));
    std::fs::write(&src, "loop: addi $1, $1, 1\n      j loop\n      halt\n").unwrap();
    ok(&["asm", s(&src), "-o", s(&hex), "-q"]);
    s(&hex).to_string()
}

#[test]
fn zbuffer_sizes_are_checked_with_the_limit_and_why() {
    let img = halt_image("lim-z");
    for engine in ["model", "rtl"] {
        for (size, side) in [
            ("0x64", "0"),
            ("64x0", "0"),
            ("4097x64", "4097"),
            ("64x99999", "99999"),
        ] {
            let r = morpho(&["run", &img, "--engine", engine, "--zbuffer", size]);
            assert_eq!(r.code, 2, "{engine} {size}: {}", r.stderr);
            let want = format!(
                "error: invalid value '{size}' for '--zbuffer <WxH>': {size}: a Z-buffer side \
                 of {side} pixels is out of range: each of W and H must be 1..=4096 (the Z \
                 ports carry 12-bit x and y)\n"
            );
            assert!(
                r.stderr.starts_with(&want),
                "{engine} {size}:\n{}",
                r.stderr
            );
        }
        let r = morpho(&["run", &img, "--engine", engine, "--zbuffer", "64by64"]);
        assert_eq!(r.code, 2);
        assert!(
            r.stderr
                .contains("expected WxH (e.g. 64x64), found '64by64'"),
            "{}",
            r.stderr
        );
        let r = morpho(&["run", &img, "--engine", engine, "--zbuffer", "1.5x64"]);
        assert_eq!(r.code, 2);
        assert!(
            r.stderr.contains("expected WxH with whole numbers"),
            "{}",
            r.stderr
        );
    }
}

#[test]
fn memory_size_is_checked() {
    let img = halt_image("lim-mem");
    for words in ["5", "268435457"] {
        let r = morpho(&["run", &img, "--mem-words", words]);
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert!(
            r.stderr.starts_with(&format!(
                "error: invalid configuration: external memory of {words} words is out of \
                 range: 1 Ki ..= 256 Mi words (1024..=268435456)\n"
            )),
            "{}",
            r.stderr
        );
    }
}

#[test]
fn cycle_limit_on_both_engines() {
    let img = halt_image("lim-cycles");
    for engine in ["model", "rtl"] {
        let r = morpho(&[
            "run",
            &img,
            "--engine",
            engine,
            "--max-cycles",
            "50",
            "--json",
        ]);
        assert_eq!(r.code, 1, "{engine}: {}", r.stderr);
        let rep: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        assert_eq!(rep["outcome"], "cycle_limit");
        assert_eq!(rep["cycles"], 50);
        assert_eq!(
            r.stderr,
            format!(
                "error: {img}: no halt within 50 cycles (raise --max-cycles if the program is \
                 meant to run longer)\n"
            )
        );
    }
}
