//! The waves view: chosen signals (architecture.md §6 names, as the model's VCD writer
//! declares them) around a cycle, read back from the run's VCD with the `vcd` crate. Times
//! are cycles (the VCD's 10 ns per cycle divided out); values are hexadecimal, `x` when
//! unknown.

use crate::http::ApiError;
use serde::Deserialize;
use std::collections::HashMap;

/// Which signals and cycles.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Query {
    /// Full names (`morpho.risc.pc`); none: the names only.
    #[serde(default)]
    pub signals: Vec<String>,
    #[serde(default)]
    pub from: u64,
    /// Last cycle shown (default: from + 64).
    pub to: Option<u64>,
}

/// Most signals and cycles in one view.
const MAX_SIGNALS: usize = 32;
const MAX_SPAN: u64 = 100_000;
/// VCD time units per cycle (model/src/sim/wave.rs).
const TIME_PER_CYCLE: u64 = 10;

struct Var {
    name: String,
    width: u32,
}

/// `{names, signals: [{name, width, initial, changes: [[cycle, value]]}], from, to}`.
pub fn view(vcd_bytes: &[u8], q: &Query) -> Result<serde_json::Value, ApiError> {
    let to = q.to.unwrap_or(q.from + 64);
    if to < q.from || to - q.from > MAX_SPAN || q.signals.len() > MAX_SIGNALS {
        return Err(ApiError::bad(format!(
            "waves: at most {MAX_SIGNALS} signals over at most {MAX_SPAN} cycles, from <= to"
        )));
    }
    let mut p = vcd::Parser::new(vcd_bytes);
    let mut vars: HashMap<vcd::IdCode, Vec<usize>> = HashMap::new();
    let mut list: Vec<Var> = Vec::new();
    let mut scopes: Vec<String> = Vec::new();
    // Header.
    for cmd in p.by_ref() {
        match cmd.map_err(|e| ApiError::internal(format!("VCD: {e}")))? {
            vcd::Command::ScopeDef(_, n) => scopes.push(n),
            vcd::Command::Upscope => {
                scopes.pop();
            }
            vcd::Command::VarDef(_, width, id, name, _) => {
                let full = format!("{}.{name}", scopes.join("."));
                vars.entry(id).or_default().push(list.len());
                list.push(Var { name: full, width });
            }
            vcd::Command::Enddefinitions => break,
            _ => {}
        }
    }
    let names: Vec<&str> = list.iter().map(|v| v.name.as_str()).collect();
    let mut chosen: HashMap<usize, usize> = HashMap::new();
    for (k, s) in q.signals.iter().enumerate() {
        let i = names
            .iter()
            .position(|n| n == s)
            .ok_or_else(|| ApiError::bad(format!("waves: no signal `{s}` in the VCD")))?;
        chosen.insert(i, k);
    }
    let mut initial: Vec<String> = vec!["x".into(); q.signals.len()];
    let mut changes: Vec<Vec<(u64, String)>> = vec![Vec::new(); q.signals.len()];
    let mut cycle = 0u64;
    for cmd in p {
        let (id, value) = match cmd.map_err(|e| ApiError::internal(format!("VCD: {e}")))? {
            vcd::Command::Timestamp(t) => {
                cycle = t / TIME_PER_CYCLE;
                if cycle > to {
                    break;
                }
                continue;
            }
            vcd::Command::ChangeScalar(id, v) => (id, hex(&[v])),
            vcd::Command::ChangeVector(id, v) => (id, hex(&v.iter().collect::<Vec<_>>())),
            _ => continue,
        };
        for i in vars.get(&id).into_iter().flatten() {
            if let Some(&k) = chosen.get(i) {
                if cycle <= q.from {
                    initial[k] = value.clone();
                } else {
                    changes[k].push((cycle, value.clone()));
                }
            }
        }
    }
    let signals: Vec<serde_json::Value> = q
        .signals
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let width = list.iter().find(|v| &v.name == s).map_or(0, |v| v.width);
            serde_json::json!({ "name": s, "width": width, "initial": initial[k],
                                "changes": changes[k] })
        })
        .collect();
    Ok(serde_json::json!({ "names": names, "signals": signals, "from": q.from, "to": to }))
}

/// Bits (most significant first) as hexadecimal; any x/z bit makes the value `x`.
fn hex(bits: &[vcd::Value]) -> String {
    let mut digits = String::new();
    let mut acc = 0u32;
    let lead = (4 - bits.len() % 4) % 4;
    for (i, b) in std::iter::repeat_n(&vcd::Value::V0, lead)
        .chain(bits)
        .enumerate()
    {
        acc = acc << 1
            | match b {
                vcd::Value::V0 => 0,
                vcd::Value::V1 => 1,
                _ => return "x".into(),
            };
        if i % 4 == 3 {
            digits.push(char::from_digit(acc, 16).unwrap_or('?'));
            acc = 0;
        }
    }
    let t = digits.trim_start_matches('0');
    if t.is_empty() {
        "0".into()
    } else {
        t.into()
    }
}
