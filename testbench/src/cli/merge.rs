//! Campaigns across machines: `--shard K/N` on `fuzz-equiv`, `accuracy` and `stats` runs
//! the cases `i` (numbered from 0 in the unsharded run's order) with `i % N == K − 1`, and
//! writes its JSON in an envelope naming the shard and its cases; `morpho merge` checks
//! that every shard of one campaign is there once and puts the cases back in order, giving
//! the unsharded run's JSON (docs/verification.md, "Campaigns across machines").

use super::{read_text, write_output, CliError};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

/// `--shard K/N`: the K-th of N shards, K in 1..=N.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// (index from 0, count), as the studies take it.
    pub fn split(&self) -> (usize, usize) {
        (self.index - 1, self.count)
    }
    /// Whether case `i` (from 0) is this shard's.
    pub fn takes(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}

pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let bad = || format!("expected K/N with 1 ≤ K ≤ N (e.g. 2/8), found '{s}'");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n) = (
        k.trim().parse::<usize>().map_err(|_| bad())?,
        n.trim().parse::<usize>().map_err(|_| bad())?,
    );
    if !(1..=n).contains(&k) || n > 1 << 20 {
        return Err(bad());
    }
    Ok(Shard { index: k, count: n })
}

/// The campaign a shard belongs to: its command line without `--shard` and the output
/// options (`--json`, `--svg`, `--out`, with their values), so that shards of different
/// campaigns are not merged.
pub fn campaign_key() -> String {
    let mut out = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--shard" | "--json" | "--svg" | "--out" => {
                args.next();
            }
            _ if ["--shard=", "--json=", "--svg=", "--out="]
                .iter()
                .any(|p| a.starts_with(p)) => {}
            _ => out.push(a),
        }
    }
    out.join(" ")
}

/// A shard's JSON: its place in the campaign, the case number of every entry of each list
/// in `cases` (the list's key in `result`), and the result for those cases.
pub fn envelope(command: &str, shard: Shard, cases: &[(&str, &[usize])], result: Value) -> Value {
    let cases: Map<String, Value> = cases
        .iter()
        .map(|(k, v)| (k.to_string(), json!(v)))
        .collect();
    json!({
        "shard": {
            "command": command,
            "index": shard.index,
            "count": shard.count,
            "campaign": campaign_key(),
            "cases": cases,
        },
        "result": result,
    })
}

/// Merge the JSON of a campaign's `--shard K/N` runs into the unsharded run's JSON.
///
/// Combines every shard of one `fuzz-equiv`, `accuracy` or `stats` campaign.
/// Fails (exit 1) when a shard is missing or given twice, or when the files are of
/// different campaigns (command, shard count or options).
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:
  morpho stats --levels 2,4,6 --shard 1/3 --json s1.json   # … 2/3, 3/3, on any machines
  morpho merge s1.json s2.json s3.json -o stats.json")]
pub struct Args {
    /// The shards' JSON files (`--json` of runs with `--shard K/N`), in any order
    #[arg(required = true, value_name = "FILE")]
    files: Vec<PathBuf>,

    /// Write the merged JSON to FILE (default and `-`: stdout)
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let shards = args
        .files
        .iter()
        .map(|p| read_shard(p))
        .collect::<Result<Vec<_>, _>>()?;
    let (command, count) = check_complete(&args.files, &shards)?;
    let merged = match command.as_str() {
        "stats" => merge_lists(&shards, None)?,
        "accuracy" => {
            let mut m = merge_lists(&shards, Some(&["width", "height"]))?;
            mark_pareto(&mut m);
            m
        }
        "fuzz-equiv" => merge_sums(&shards),
        other => return Err(CliError::input(format!("unknown shard command '{other}'"))),
    };
    let text = serde_json::to_string_pretty(&merged)
        .map_err(|e| CliError::Internal(format!("JSON: {e}")))?;
    write_output(args.output.as_deref(), (text + "\n").as_bytes())?;
    eprintln!("merged {count} shards of a {command} campaign");
    Ok(())
}

/// One shard file: its envelope and result.
struct ShardFile {
    command: String,
    index: usize,
    count: usize,
    campaign: String,
    cases: Map<String, Value>,
    result: Value,
}

fn read_shard(p: &Path) -> Result<ShardFile, CliError> {
    let bad = |m: &str| CliError::input(format!("{}: {m}", p.display()));
    let v: Value =
        serde_json::from_str(&read_text(p)?).map_err(|e| bad(&format!("not JSON: {e}")))?;
    let s = v
        .get("shard")
        .ok_or_else(|| bad("not a shard's JSON (no \"shard\" envelope: run with --shard K/N)"))?;
    let num = |k: &str| s.get(k).and_then(Value::as_u64).map(|n| n as usize);
    let text = |k: &str| s.get(k).and_then(Value::as_str).map(str::to_string);
    Ok(ShardFile {
        command: text("command").ok_or_else(|| bad("shard without command"))?,
        index: num("index").ok_or_else(|| bad("shard without index"))?,
        count: num("count").ok_or_else(|| bad("shard without count"))?,
        campaign: text("campaign").unwrap_or_default(),
        cases: s
            .get("cases")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default(),
        result: v
            .get("result")
            .cloned()
            .ok_or_else(|| bad("shard without result"))?,
    })
}

/// Every shard 1..=N of one campaign, each once: (command, N).
fn check_complete(files: &[PathBuf], shards: &[ShardFile]) -> Result<(String, usize), CliError> {
    let first = &shards[0];
    let mut seen = vec![None; first.count];
    for (f, s) in files.iter().zip(shards) {
        if (s.command.as_str(), s.count, s.campaign.as_str())
            != (first.command.as_str(), first.count, first.campaign.as_str())
        {
            return Err(CliError::input(format!(
                "{}: shard {}/{} of `morpho {}`, but {} is {}/{} of `morpho {}`: not one \
                 campaign",
                f.display(),
                s.index,
                s.count,
                s.campaign,
                files[0].display(),
                first.index,
                first.count,
                first.campaign
            )));
        }
        match seen.get_mut(s.index.wrapping_sub(1)) {
            Some(Some(other)) => {
                return Err(CliError::input(format!(
                    "{}: shard {}/{} given twice (also {})",
                    f.display(),
                    s.index,
                    s.count,
                    other
                )))
            }
            Some(slot) => *slot = Some(f.display().to_string()),
            None => return Err(CliError::input(format!("{}: bad shard index", f.display()))),
        }
    }
    let missing: Vec<String> = (1..=first.count)
        .filter(|k| seen[k - 1].is_none())
        .map(|k| format!("{k}/{}", first.count))
        .collect();
    if !missing.is_empty() {
        return Err(CliError::input(format!(
            "missing shards: {} (of `morpho {}`)",
            missing.join(", "),
            first.campaign
        )));
    }
    Ok((first.command.clone(), first.count))
}

/// The entries of a list result (the result itself, key ""), or of each list named in the
/// shards' `cases`, put back in case order; `same` keys are copied from the first shard.
fn merge_lists(shards: &[ShardFile], same: Option<&[&str]>) -> Result<Value, CliError> {
    let keys: Vec<String> = shards[0].cases.keys().cloned().collect();
    let mut out = Map::new();
    for k in same.unwrap_or(&[]) {
        out.insert(k.to_string(), shards[0].result[*k].clone());
    }
    for key in &keys {
        let mut entries: Vec<(u64, Value)> = Vec::new();
        for s in shards {
            let list = if key.is_empty() {
                &s.result
            } else {
                &s.result[key.as_str()]
            };
            let list = list.as_array().cloned().unwrap_or_default();
            let cases = s.cases[key.as_str()]
                .as_array()
                .cloned()
                .unwrap_or_default();
            if cases.len() != list.len() {
                return Err(CliError::input(format!(
                    "shard {}/{}: {} entries of `{key}` but {} case numbers",
                    s.index,
                    s.count,
                    list.len(),
                    cases.len()
                )));
            }
            entries.extend(
                cases
                    .iter()
                    .map(|c| c.as_u64().unwrap_or(u64::MAX))
                    .zip(list),
            );
        }
        entries.sort_by_key(|e| e.0);
        let list = Value::Array(entries.into_iter().map(|e| e.1).collect());
        if key.is_empty() {
            return Ok(list);
        }
        out.insert(key.clone(), list);
    }
    Ok(Value::Object(out))
}

/// `accuracy`: the Pareto front of (fewer cycles, higher PSNR vs Gouraud) per scene, over
/// all shards' rows (JSON has no ∞: a null PSNR is an identical image's).
fn mark_pareto(report: &mut Value) {
    let Some(rows) = report.get_mut("rows").and_then(Value::as_array_mut) else {
        return;
    };
    let key = |r: &Value| {
        (
            r["scene"].as_str().unwrap_or_default().to_string(),
            r["cycles"].as_u64().unwrap_or(u64::MAX),
            r["psnr_vs_gouraud_db"].as_f64().unwrap_or(f64::INFINITY),
        )
    };
    let keys: Vec<_> = rows.iter().map(key).collect();
    for (r, (scene, c, p)) in rows.iter_mut().zip(&keys) {
        let dominated = keys
            .iter()
            .any(|(s2, c2, p2)| s2 == scene && c2 <= c && p2 >= p && (c2 < c || p2 > p));
        r["pareto"] = json!(!dominated);
    }
}

/// `fuzz-equiv`: counts and coverage summed, failures listed, `stopped` if any stopped.
fn merge_sums(shards: &[ShardFile]) -> Value {
    let mut out = shards[0].result.clone();
    for s in &shards[1..] {
        add_numbers(&mut out, &s.result);
    }
    out
}

fn add_numbers(a: &mut Value, b: &Value) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            if let (Some(x0), Some(y0)) = (x.as_u64(), y.as_u64()) {
                *x = (x0 + y0).into();
            }
        }
        (Value::Bool(x), Value::Bool(y)) => *x |= *y,
        (Value::Array(x), Value::Array(y))
            if !x.is_empty() && x.iter().chain(y).all(Value::is_number) =>
        {
            for (xi, yi) in x.iter_mut().zip(y) {
                add_numbers(xi, yi);
            }
        }
        (Value::Array(x), Value::Array(y)) => x.extend(y.iter().cloned()),
        (Value::Object(x), Value::Object(y)) => {
            for (k, yv) in y {
                if let Some(xv) = x.get_mut(k) {
                    if k != "seed" {
                        add_numbers(xv, yv);
                    }
                }
            }
        }
        _ => {}
    }
}
