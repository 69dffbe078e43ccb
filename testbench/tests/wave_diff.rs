//! `morpho wave-diff` on real runs: the model's and the all-RTL system's VCDs of one program
//! diff clean on every architectural signal, the TinyRISC's included, with no exclusion;
//! the RTL module's (`--engine rtl-module`, no TinyRISC of its own) with the TinyRISC
//! excluded; a changed value is reported at its signal and time.

mod cli_common;
use cli_common::*;

/// Assembles the sample kernel and runs it on the model and `rtl` with a small Z-buffer (the
/// RTL runs ~2 k cycles/s); returns (model VCD, RTL VCD).
fn sample_runs(d: &std::path::Path, rtl: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let hex = sample_image(d);
    let (m, r) = (d.join("model.vcd"), d.join(format!("{rtl}.vcd")));
    for (engine, vcd) in [("model", &m), (rtl, &r)] {
        ok(&[
            "run",
            s(&hex),
            "--engine",
            engine,
            "--zbuffer",
            "16x8",
            "--vcd",
            s(vcd),
        ]);
    }
    (m, r)
}

/// The id code of `scope`'s variable `name` in a VCD header.
fn id_of(text: &str, scope: &str, name: &str) -> String {
    let vars = text.find(&format!("$scope module {scope} $end")).unwrap();
    let line = text[vars..]
        .lines()
        .find(|l| l.starts_with("$var") && l.split_whitespace().nth(4) == Some(name))
        .unwrap();
    line.split_whitespace().nth(3).unwrap().to_string()
}

#[test]
fn model_and_rtl_waves_of_the_sample_diff_clean() {
    let d = scratch("wave-sample");
    // The all-RTL system: every signal, the TinyRISC's included, no exclusion.
    let (m, r) = sample_runs(&d, "rtl");
    let out = ok(&["wave-diff", s(&m), s(&r)]);
    let risc = 1 + 16;
    let all = risc + 1 + 4 + 64 * 25 + 4 + 18 + 2 + 6;
    assert!(
        out.stdout.contains(&format!("{all} equal, 0 differ")),
        "{}",
        out.stdout
    );
    assert!(!out.stdout.contains("only in"), "{}", out.stdout);
    // The RTL module has no TinyRISC: everything else is shared (§6).
    let (m, r) = sample_runs(&d, "rtl-module");
    let out = ok(&["wave-diff", s(&m), s(&r), "--exclude", "morpho.risc.*"]);
    let all = 1 + 4 + 64 * 25 + 4 + 18 + 2 + 6;
    assert!(
        out.stdout.contains(&format!("{all} signals compared")),
        "{}",
        out.stdout
    );
    assert!(
        out.stdout.contains(&format!("{all} equal, 0 differ")),
        "{}",
        out.stdout
    );
    // Without the exclusion the TinyRISC's signals are reported as model-only.
    let r2 = morpho(&["wave-diff", s(&m), s(&r)]);
    assert_eq!(r2.code, 1);
    assert!(
        r2.stdout.contains("morpho.risc.pc: only in A"),
        "{}",
        r2.stdout
    );

    // Change one cell register at one sample of the RTL's file.
    let text = std::fs::read_to_string(&r).unwrap();
    let id = id_of(&text, "rc_3_4", "r5");
    let (t, _) = text
        .match_indices("\n#")
        .map(|(i, _)| {
            let t: u64 = text[i + 2..].lines().next().unwrap().parse().unwrap();
            (t, i)
        })
        .find(|(t, _)| *t >= 3000)
        .unwrap();
    let stamp = format!("\n#{t}\n");
    let bad = text.replacen(&stamp, &format!("{stamp}b1010101111001101 {id}\n"), 1);
    let bad_path = d.join("rtl-bad.vcd");
    std::fs::write(&bad_path, bad).unwrap();
    let out = morpho(&[
        "wave-diff",
        s(&m),
        s(&bad_path),
        "--exclude",
        "morpho.risc.*",
        "--json",
    ]);
    assert_eq!(out.code, 1, "{}", out.stderr);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let diffs = v["differences"].as_array().unwrap();
    assert_eq!(diffs.len(), 1, "{}", out.stdout);
    assert_eq!(diffs[0]["signal"], "morpho.array.rc_3_4.r5");
    assert_eq!(diffs[0]["time_fs"].as_u64(), Some(t * 1_000_000));
    assert_eq!(diffs[0]["b"], "0xabcd");
    // The same, restricted to a window before the change: clean.
    ok(&[
        "wave-diff",
        s(&m),
        s(&bad_path),
        "--signals",
        "morpho.array.rc_3_*",
        "--to",
        &format!("{}ns", t - 10),
    ]);
}
