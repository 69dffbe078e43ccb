//! `morpho accuracy`, `morpho stiff`, the S/F/--full-kernel render options and
//! `export-verilog --scene` (docs/kernels.md §10–§12). ~10 s (test profile).

mod cli_common;
use cli_common::*;

#[test]
fn stiff_suite_passes_with_a_row_per_case() {
    let d = scratch("stiff");
    let j = d.join("stiff.json");
    let r = ok(&["stiff", "--json", s(&j)]);
    for case in [
        "zero-area",
        "sliver-vertical",
        "coincident",
        "nan-position",
        "huge-light",
    ] {
        assert!(r.stdout.contains(case), "{case}: {}", r.stdout);
    }
    assert!(!r.stdout.contains("FAIL"), "{}", r.stdout);
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert!(rows.len() >= 40);
    assert!(rows
        .iter()
        .all(|r| r["pass"] == true && r["overflow_events"] == 0));
}

#[test]
fn accuracy_writes_table_json_and_svg() {
    let d = scratch("accuracy");
    let (j, p) = (d.join("a.json"), d.join("plot/a.svg"));
    let r = ok(&[
        "accuracy",
        "builtin:triangle",
        "--size",
        "48x48",
        "--strategies",
        "2",
        "--subpixel-drops",
        "0,1",
        "--frac-bits",
        "10,5",
        "--json",
        s(&j),
        "--svg",
        s(&p),
    ]);
    assert!(
        r.stdout.contains("pareto") && r.stdout.contains("specialised kernel"),
        "{}",
        r.stdout
    );
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    assert_eq!(rep["rows"].as_array().unwrap().len(), 2 * 2 * 2);
    let svg = std::fs::read_to_string(&p).unwrap();
    assert!(svg.contains("<svg") && svg.contains("Pareto front"));
    let r = morpho(&["accuracy", "builtin:triangle", "--frac-bits", "12"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = morpho(&["accuracy", "builtin:triangle", "--shading", "phong"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn render_formats_and_full_kernel() {
    let r = ok(&[
        "render",
        "builtin:fan",
        "--size",
        "48x48",
        "--shading",
        "flat",
    ]);
    assert!(r.stdout.contains("kernel: specialised"), "{}", r.stdout);
    let r = ok(&[
        "render",
        "builtin:fan",
        "--size",
        "48x48",
        "--shading",
        "flat",
        "--full-kernel",
    ]);
    assert!(r.stdout.contains("kernel: general"), "{}", r.stdout);
    let r = ok(&[
        "render",
        "builtin:fan",
        "--size",
        "48x48",
        "--subpixel-bits",
        "2",
        "--frac-bits",
        "6",
    ]);
    assert!(
        r.stdout.contains("1/4 px grid") && r.stdout.contains("F = 6"),
        "{}",
        r.stdout
    );
    let r = morpho(&["render", "builtin:fan", "--frac-bits", "11"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = morpho(&[
        "render",
        "builtin:fan",
        "--size",
        "48x48",
        "--subpixel-bits",
        "5",
    ]);
    // An option out of range for the size is a usage error (issue: exit codes).
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("safe range 1..=4"), "{}", r.stderr);
}

#[test]
fn export_verilog_sizes_the_zbuffer_to_the_scene() {
    let d = scratch("export-scene");
    let (t, v) = (d.join("s.tri"), d.join("s.v"));
    std::fs::write(
        &t,
        "Coordenadas 0 12 0 8 12 8\nnumTriangulos 1\n\
         Triangulo 1 1 0 0 0 1 1 0 0 10 2 0 0 0 1 0 1 0 5 7 0 0 0 1 0 0 1\n",
    )
    .unwrap();
    let r = ok(&[
        "export-verilog",
        "--scene",
        s(&t),
        "--fb-depth",
        "64",
        "-o",
        s(&v),
    ]);
    assert!(r.stdout.contains("Z-buffer 12x8"), "{}", r.stdout);
    let text = std::fs::read_to_string(&v).unwrap();
    assert!(text.contains("width = 16'hc;") && text.contains("height = 16'h8;"));
    let r = morpho(&["export-verilog", "--scene", s(&t), "--zbuffer", "8x8"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = morpho(&["export-verilog", "--scene", "missing.tri", "-o", s(&v)]);
    assert_eq!(r.code, 1, "{}", r.stderr);
}
