//! Tiles (docs/kernels.md §3.2): `render --tile`, and `bench fill`. Cost: a few seconds
//! (model renders at 160² and 128²).

mod cli_common;
use cli_common::*;

fn json(path: &std::path::Path) -> serde_json::Value {
    let t = std::fs::read_to_string(path).unwrap();
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{e}: {t}"))
}

#[test]
fn tiled_and_untiled_renders_match_the_reference() {
    // The same coverage (0 mismatches against the reference) and error within 1 LSB,
    // with small tiles, the default, and halves whole; small tiles make many more
    // pieces and more batches.
    let d = scratch("tiles");
    let mut pieces = Vec::new();
    for (name, tile) in [
        ("small", Some("16x2")),
        ("default", None),
        ("off", Some("off")),
    ] {
        let out = d.join(format!("{name}.json"));
        let mut args = vec![
            "render",
            "builtin:overlap",
            "--size",
            "160x160",
            "--json",
            s(&out),
        ];
        if let Some(t) = tile {
            args.extend(["--tile", t]);
        }
        let text = ok(&args).stdout;
        let r = json(&out);
        // The report says how the halves were cut.
        let said = match name {
            "small" => "(tiles 16x2, at least 8192 cycles each)",
            "default" => "(tiles 512x4, at least 8192 cycles each)",
            _ => "(tiles off)",
        };
        assert!(text.contains(said), "{name}: {text}");
        let rows = if name == "off" {
            0
        } else if name == "small" {
            2
        } else {
            4
        };
        assert_eq!(r["setup"]["tile_rows"], rows, "{name}: {}", r["setup"]);
        let e = &r["error"];
        assert_eq!(e["coverage_mismatches"], 0, "{name}: {e}");
        assert!(e["max_abs_error"].as_u64().unwrap() <= 1, "{name}: {e}");
        assert_eq!(
            r["kernel"]["fragments"], e["reference_fragments"],
            "{name}: every covered pixel sent once"
        );
        assert_eq!(r["kernel"]["overflow_events"], 0, "{name}");
        pieces.push(r["kernel"]["pieces"].as_u64().unwrap());
    }
    assert!(
        pieces[0] > 10 * pieces[2],
        "pieces small/default/off: {pieces:?}"
    );
    assert!(
        pieces[1] >= pieces[2],
        "pieces small/default/off: {pieces:?}"
    );
}

#[test]
fn bad_tile_sizes_are_usage_errors() {
    for bad in ["0x4", "15x4", "16x0", "4096x4", "16x4096", "4", "axb", "on"] {
        let r = morpho(&[
            "render",
            "builtin:triangle",
            "--size",
            "16x16",
            "--tile",
            bad,
        ]);
        assert_eq!(r.code, 2, "--tile {bad}: {}", r.stderr);
        assert!(r.stderr.contains("tile"), "--tile {bad}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    }
}

#[test]
fn bench_fill_reports_every_frame() {
    let d = scratch("bench-fill");
    let r = ok(&["bench", "fill", "--size", "128x128", "--json"]);
    let _ = d;
    let rows: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON");
    let rows = rows.as_array().expect("rows");
    // 4 fill-bound frames and the ball, each on both strategies.
    assert_eq!(rows.len(), 10);
    assert_eq!(rows.iter().filter(|r| r["fill_bound"] == true).count(), 8);
    for r in rows {
        let f = r["fragments_per_cycle_no_clear"].as_f64().unwrap();
        assert!(f > 0.0 && f <= 2.0, "{r}");
        assert_eq!(
            r["meets_target"].as_bool().unwrap(),
            f >= 1.6,
            "verdict matches the figure: {r}"
        );
        assert!(r["untiled_fragments_per_cycle_no_clear"].as_f64().unwrap() > 0.0);
    }
    // The two strategies draw the same fragments.
    for pair in rows.chunks(2) {
        assert_eq!(pair[0]["scene"], pair[1]["scene"]);
        assert_eq!(pair[0]["fragments"], pair[1]["fragments"]);
    }
    let text = ok(&["bench", "fill", "--size", "64x64"]).stdout;
    assert!(
        text.contains("fill-bound frames meeting the target:"),
        "{text}"
    );
    let r = morpho(&["bench", "fill", "--size", "5000x5000"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}
