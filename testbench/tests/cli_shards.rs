//! `--shard K/N` on `stats`, `accuracy` and `fuzz-equiv`, and `morpho merge`: N shards
//! merged equal one unsharded run (but for host timings); a missing, doubled or foreign
//! shard fails. ~10 s.

mod cli_common;
use cli_common::*;
use serde_json::Value;

fn read(p: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// `args` once unsharded and as `n` shards, merged in a shuffled order: the two JSON
/// reports, with the host-timing fields `timing` removed everywhere.
fn sharded(test: &str, args: &[&str], n: usize, timing: &str) -> (Value, Value, Vec<String>) {
    let d = scratch(test);
    let full = d.join("full.json");
    ok(&[args, &["--json", s(&full)]].concat());
    let mut files = Vec::new();
    for k in 1..=n {
        let f = d.join(format!("shard{k}.json"));
        let shard = format!("{k}/{n}");
        ok(&[args, &["--shard", &shard, "--json", s(&f)]].concat());
        files.push(s(&f).to_string());
    }
    files.reverse();
    let merged = d.join("merged.json");
    let mut m = vec!["merge", "-o", s(&merged)];
    m.extend(files.iter().map(String::as_str));
    ok(&m);
    let strip = |mut v: Value| {
        fn walk(v: &mut Value, key: &str) {
            match v {
                Value::Object(o) => {
                    o.remove(key);
                    o.values_mut().for_each(|x| walk(x, key));
                }
                Value::Array(a) => a.iter_mut().for_each(|x| walk(x, key)),
                _ => {}
            }
        }
        walk(&mut v, timing);
        v
    };
    (strip(read(&full)), strip(read(&merged)), files)
}

#[test]
fn stats_shards_merge_into_the_unsharded_run() {
    let args = ["stats", "--levels", "1,2", "--size", "32x32"];
    let (full, merged, _) = sharded("shard-stats", &args, 3, "seconds");
    assert_eq!(full.as_array().unwrap().len(), 4);
    assert_eq!(full, merged);
}

#[test]
fn accuracy_shards_merge_into_the_unsharded_run_pareto_front_included() {
    let args = [
        "accuracy",
        "builtin:triangle",
        "builtin:cube",
        "--size",
        "24x24",
        "--strategies",
        "2",
        "--subpixel-drops",
        "0,1",
        "--frac-bits",
        "10,5",
    ];
    let (full, merged, _) = sharded("shard-accuracy", &args, 2, "wall_seconds");
    assert_eq!(full["rows"].as_array().unwrap().len(), 16);
    assert_eq!(full, merged);
}

#[test]
fn fuzz_equiv_shards_check_the_same_programs() {
    let args = [
        "fuzz-equiv",
        "--cases",
        "6",
        "--seed",
        "3",
        "--max-cycles",
        "3000",
    ];
    let (full, merged, _) = sharded("shard-fuzz", &args, 3, "none");
    assert_eq!(full["programs"], 6);
    assert_eq!(full, merged, "counts, cycles and coverage summed");
}

#[test]
fn merge_fails_on_a_missing_doubled_or_foreign_shard() {
    let args = [
        "stats",
        "--levels",
        "1",
        "--size",
        "32x32",
        "--strategies",
        "1,2",
    ];
    let (_, _, files) = sharded("shard-missing", &args, 2, "seconds");
    let r = morpho(&["merge", &files[0]]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr
            .contains("missing shards: 1/2 (of `morpho stats --levels 1"),
        "{}",
        r.stderr
    );
    let r = morpho(&["merge", &files[0], &files[0]]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("shard 2/2 given twice"), "{}", r.stderr);
    let d = scratch("shard-foreign");
    let other = d.join("other.json");
    ok(&[
        "stats",
        "--levels",
        "2",
        "--size",
        "32x32",
        "--strategies",
        "1,2",
        "--shard",
        "1/2",
        "--json",
        s(&other),
    ]);
    let r = morpho(&["merge", &files[0], s(&other)]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("not one campaign"), "{}", r.stderr);
    let r = morpho(&["stats", "--shard", "3/2"]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("expected K/N with 1 ≤ K ≤ N"),
        "{}",
        r.stderr
    );
}
