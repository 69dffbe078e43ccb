//! The VCD reader on malformed input (every error a value with line:col and byte offset,
//! naming what was expected; the CLI exits 1 and never panics), a bit-flip / random-bytes
//! fuzz of the reader, and the diff semantics on small hand-written files.

mod cli_common;
use cli_common::*;
use proptest::prelude::*;
use testbench::wavediff::{diff, read_vcd, DiffOptions, Difference, Glob, Pos};

const GOOD: &str = "$date today $end
$version test $end
$timescale 1 ns $end
$scope module top $end
$var wire 1 ! clk $end
$var wire 8 \" data [7:0] $end
$scope module sub $end
$var wire 8 \" alias $end
$var reg 4 # st $end
$upscope $end
$upscope $end
$enddefinitions $end
#0
$dumpvars
0!
b0 \"
bx #
$end
#5
1!
b101 \"
b1 #
#10
0!
#15
1!
b11111111 \"
#20
";

/// (name, file text, expected line, col, message fragment)
fn corpus() -> Vec<(&'static str, String, u64, u64, &'static str)> {
    let good = GOOD.to_string();
    vec![
        (
            "empty file",
            String::new(),
            1,
            1,
            "empty file: expected a VCD header",
        ),
        (
            "truncated header",
            good[..good.find("$var reg").unwrap() + 10].to_string(),
            9,
            10,
            "unexpected end of file in the header",
        ),
        (
            "bad timescale unit",
            good.replace("1 ns", "1 qs"),
            3,
            14,
            "expected s, ms, us, ns, ps or fs",
        ),
        (
            "bad timescale quantity",
            good.replace("1 ns", "7 ns"),
            3,
            1,
            "timescale 7 ns: expected 1, 10 or 100 units",
        ),
        (
            "unknown id code",
            good.replace("b1 #\n", "b1 %\n"),
            22,
            4,
            "unknown id code `%`: expected one declared by a `$var`",
        ),
        (
            "bad value character",
            good.replace("b101 \"", "b1q1 \""),
            21,
            1,
            "expected 0, 1, x or z",
        ),
        (
            "width mismatch",
            good.replace("b1 #\n", "b10101 #\n"),
            22,
            1,
            "value of 5 bits for id code `#`, declared 4 bits wide",
        ),
        (
            "missing $enddefinitions",
            good.replace("$enddefinitions $end\n", ""),
            12,
            1,
            "time `#0` in the header: expected `$enddefinitions` first",
        ),
        (
            "time going backwards",
            good.replace("#15", "#3"),
            25,
            1,
            "time goes backwards: #3 after #10",
        ),
        (
            "binary garbage",
            "\u{7f}ELF\u{1}\u{1}\u{0}".to_string(),
            1,
            1,
            "unexpected character: expected `$command`, `#time` or a value change",
        ),
        (
            "scope left open",
            good.replace("$upscope $end\n$upscope $end\n", "$upscope $end\n"),
            11,
            1,
            "`$enddefinitions` with scope `top` still open: expected `$upscope`",
        ),
        (
            "missing $end",
            good.replace("$var wire 1 ! clk $end", "$var wire 1 ! clk $upscope"),
            5,
            19,
            "expected `$end`",
        ),
        (
            "unknown command",
            good.replace("$dumpvars", "$dumpfoo"),
            14,
            1,
            "unknown `$` command",
        ),
        (
            "bad time",
            good.replace("#10", "#1x0"),
            23,
            1,
            "expected a decimal number",
        ),
    ]
}

#[test]
fn good_file_reads() {
    let w = read_vcd(GOOD.as_bytes()).unwrap();
    assert_eq!(w.timescale_fs, Some(1_000_000));
    assert_eq!(w.end_fs, 20_000_000);
    // Aliased id: two names, one trace.
    assert_eq!(
        w.signals["top.data"].trace,
        w.signals["top.sub.alias"].trace
    );
    use testbench::wavediff::Val;
    assert_eq!(w.value_at("top.data", 7_000_000), Some(&Val::Bits(5)));
    assert_eq!(w.value_at("top.sub.st", 0), Some(&Val::Text("xxxx".into())));
    assert_eq!(w.value_at("top.sub.st", 5_000_000), Some(&Val::Bits(1)));
    assert_eq!(w.value_at("top.clk", 12_000_000), Some(&Val::Bits(0)));
}

#[test]
fn malformed_corpus_gives_positions_and_expectations() {
    let mut wrong = vec![];
    for (what, text, line, col, msg) in corpus() {
        let e = read_vcd(text.as_bytes()).expect_err(what);
        let pos: Pos = e.pos.unwrap_or_else(|| panic!("{what}: no position"));
        if !e.message.contains(msg) || (pos.line, pos.col) != (line, col) {
            wrong.push(format!("{what}: want {line}:{col} `{msg}`, got `{e}`"));
            continue;
        }
        // The byte offset agrees with line:col.
        let off = pos.offset as usize;
        if !text.is_empty() {
            let before = &text.as_bytes()[..off];
            let l = before.iter().filter(|b| **b == b'\n').count() as u64 + 1;
            let c = (off
                - before
                    .iter()
                    .rposition(|b| *b == b'\n')
                    .map_or(0, |i| i + 1)) as u64
                + 1;
            assert_eq!((l, c), (line, col), "{what}: offset {off}");
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn cli_reports_malformed_files_with_exit_1() {
    let d = scratch("wave-malformed");
    let good = d.join("good.vcd");
    std::fs::write(&good, GOOD).unwrap();
    for (i, (what, text, line, col, msg)) in corpus().into_iter().enumerate() {
        let bad = d.join(format!("bad{i}.vcd"));
        std::fs::write(&bad, &text).unwrap();
        let r = morpho(&["wave-diff", s(&good), s(&bad)]);
        assert_eq!(r.code, 1, "{what}: {}", r.stderr);
        let want = format!("bad{i}.vcd: {line}:{col} (byte ");
        assert!(r.stderr.contains(&want), "{what}: {}", r.stderr);
        assert!(r.stderr.contains(msg), "{what}: {}", r.stderr);
    }
    let r = morpho(&["wave-diff", s(&good), s(&d.join("missing.vcd"))]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.contains("missing.vcd: cannot open"),
        "{}",
        r.stderr
    );
    let r = morpho(&["wave-diff", s(&good), s(&good), "--signals", "a[b"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = morpho(&["wave-diff", s(&good), s(&good), "--from", "5 parsecs"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = morpho(&[
        "wave-diff",
        s(&good),
        s(&good),
        "--from",
        "10ns",
        "--to",
        "5",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = morpho(&["wave-diff", s(&good), s(&good), "--map", "nomap"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = morpho(&["wave-diff", s(&good), s(&good), "--signals", "nothing.*"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("no signal"), "{}", r.stderr);
    let r = ok(&["wave-diff", s(&good), s(&good)]);
    assert!(r.stdout.contains("4 signals compared"), "{}", r.stdout);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Flipping bits, cutting and splicing a valid file: a value or an error, never a panic.
    #[test]
    fn reader_never_panics_on_mutations(
        flips in prop::collection::vec((0usize..GOOD.len(), 0u8..8), 0..6),
        cut in 0usize..=GOOD.len(),
        insert in prop::collection::vec(any::<u8>(), 0..8),
        at in 0usize..GOOD.len(),
    ) {
        let mut b = GOOD.as_bytes().to_vec();
        for (i, bit) in flips {
            b[i] ^= 1 << bit;
        }
        let at = at.min(b.len());
        b.splice(at..at, insert);
        b.truncate(cut.max(1));
        if let Err(e) = read_vcd(b.as_slice()) {
            let p = e.pos.expect("a position");
            prop_assert!(p.offset as usize <= b.len());
            prop_assert!(!e.message.is_empty());
        }
    }

    #[test]
    fn reader_never_panics_on_random_bytes(b in prop::collection::vec(any::<u8>(), 0..300)) {
        let _ = read_vcd(b.as_slice());
    }

    #[test]
    fn reader_never_panics_on_vcd_like_tokens(
        toks in prop::collection::vec(prop::sample::select(vec![
            "$scope", "module", "m", "$var", "wire", "3", "!", "x", "$end", "$upscope",
            "$enddefinitions", "#1", "#0", "b101", "1!", "x!", "r1.5", "s", "$dumpvars",
            "$timescale", "10", "ps", "[2:0]", "[1]", "$comment", "\n", "18446744073709551615",
        ]), 0..40)
    ) {
        let _ = read_vcd(toks.join(" ").as_bytes());
    }
}

fn two(a: &str, b: &str, opt: &DiffOptions) -> testbench::wavediff::DiffReport {
    diff(
        &read_vcd(a.as_bytes()).unwrap(),
        &read_vcd(b.as_bytes()).unwrap(),
        opt,
    )
    .unwrap()
}

#[test]
fn timescales_are_normalised_and_glitches_ignored() {
    // The same waveform in ps with a same-time glitch and a redundant change.
    let b = "$timescale 100 ps $end
$scope module top $end
$var wire 1 a clk $end
$var wire 8 b data $end
$var wire 8 b2 copy $end
$scope module sub $end
$var wire 8 b alias $end
$var reg 4 c st $end
$upscope $end
$upscope $end
$enddefinitions $end
#0
0a
b0 b
b0 b2
bxxxx c
#50
1a
b111 b
b101 b
b1 c
#100
0a
b1 c
#150
1a
b11111111 b
#200
";
    let r = two(GOOD, b, &DiffOptions::default());
    assert_eq!(r.compared, 4, "{r}");
    assert_eq!(
        r.differences,
        vec![Difference::Missing {
            signal: "top.copy".into(),
            side: "B".into()
        }],
        "{r}"
    );
}

#[test]
fn first_difference_time_maps_windows_and_widths() {
    let b = GOOD
        .replace("module top", "module tb $end $scope module dut")
        .replace(
            "$upscope $end\n$upscope $end",
            "$upscope $end\n$upscope $end\n$upscope $end",
        )
        .replace("#15\n1!\nb11111111", "#15\n1!\nb11111110")
        .replace("$var reg 4 # st", "$var reg 5 # st");
    let opt = DiffOptions {
        maps: vec![("top".into(), "tb.dut".into())],
        ..Default::default()
    };
    let r = two(GOOD, &b, &opt);
    assert_eq!(r.compared, 3, "{r}");
    assert!(r.differences.contains(&Difference::Width {
        signal: "tb.dut.sub.st".into(),
        a: 4,
        b: 5
    }));
    let data_diff = |name: &str| Difference::Value {
        signal: name.into(),
        time_fs: 15_000_000,
        a: Some("0xff".into()),
        b: Some("0xfe".into()),
    };
    assert!(r.differences.contains(&data_diff("tb.dut.data")), "{r}");
    assert!(
        r.differences.contains(&data_diff("tb.dut.sub.alias")),
        "{r}"
    );
    assert!(
        r.to_string()
            .contains("tb.dut.data: first difference at 15 ns: A = 0xff, B = 0xfe"),
        "{r}"
    );
    // A window that ends before the change, a selection without st: clean.
    let opt = DiffOptions {
        maps: vec![("top".into(), "tb.dut".into())],
        signals: vec![Glob::new("tb.dut.*").unwrap()],
        exclude: vec![Glob::new("*.st").unwrap()],
        to_fs: Some(14_000_000),
        ..Default::default()
    };
    let r = two(GOOD, &b, &opt);
    assert!(r.is_clean(), "{r}");
    assert_eq!(r.compared, 3);
    // A run that stops early is a difference.
    let short = GOOD.replace("#20\n", "");
    let r = two(GOOD, &short, &DiffOptions::default());
    assert_eq!(
        r.differences,
        vec![Difference::Span {
            a_end_fs: 20_000_000,
            b_end_fs: 15_000_000
        }]
    );
}
