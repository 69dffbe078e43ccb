//! `morpho stats` on given meshes: matched to the source's rows by name, with the
//! machine's fps bound at the source's frame. Cost: well under a second (64² renders).

mod cli_common;
use cli_common::*;

const QUAD: &str = "ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 2
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
1 1 0.5
3 0 1 2
3 1 3 2
";

#[test]
fn a_named_mesh_is_compared_with_its_source_row() {
    let d = scratch("stats-mesh");
    let ply = d.join("bunny.ply");
    std::fs::write(&ply, QUAD).unwrap();
    let out = d.join("stats.json");
    let r = ok(&[
        "stats",
        s(&ply),
        "--size",
        "64x64",
        "--strategies",
        "1,2",
        "--json",
        s(&out),
    ]);
    assert!(r.stdout.contains("~ bunny"), "{}", r.stdout);
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    // Only the mesh (no --levels): one row per strategy.
    assert_eq!(rows.len(), 2);
    for row in rows {
        assert_eq!(row["scene"], s(&ply));
        assert_eq!(row["triangles"], 2);
        assert_eq!(row["source"][0]["mesh"], "bunny");
        // The bound is the source's 2300x2300 clear at 450 MHz, not our 64x64 frame.
        let b = row["source_fps_bound"][0].as_f64().unwrap();
        assert!((b - 450e6 / 2_645_000.0).abs() < 1e-6, "{b}");
        assert!(row["source_over_bound"][0].as_f64().unwrap() > 1.0);
        assert!(row["fragments"].as_u64().unwrap() > 0);
    }
    // With --levels, the icospheres come first.
    let r = ok(&[
        "stats",
        s(&ply),
        "--levels",
        "1",
        "--size",
        "32x32",
        "--strategies",
        "2",
    ]);
    let first = r.stdout.find("builtin:icosphere:1").expect("icosphere row");
    assert!(
        first < r.stdout.find(s(&ply)).expect("mesh row"),
        "{}",
        r.stdout
    );
}

#[test]
fn stats_input_and_usage_errors() {
    let r = morpho(&["stats", "no/such/mesh.ply", "--size", "32x32"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("no/such/mesh.ply"), "{}", r.stderr);
    let r = morpho(&["stats", "--levels", "9"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}
