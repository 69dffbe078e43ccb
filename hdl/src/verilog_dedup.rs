//! Merges identical modules in rust-hdl's Verilog.
//!
//! rust-hdl writes one module per *instance*, named by its path (`top$array$cells$17`), so
//! the 64 cells, their 1 600 flip-flops and the 32 frame-buffer sub-banks each get their own
//! copy of the same text. Synthesis then does the same work 64 times (Yosys on the raw
//! export takes the better part of an hour). This pass keeps one module per distinct
//! definition and points every instantiation at it. Two modules are merged only when their
//! texts are equal after renaming the module itself and the (already merged) modules they
//! instantiate, so the design is unchanged; the kept module has the name of its first
//! instance.

use std::collections::HashMap;

struct Module {
    name: String,
    lines: Vec<String>,
}

/// Splits `text` into the preamble and its modules (`module NAME(...` .. `endmodule`).
fn split(text: &str) -> (String, Vec<Module>) {
    let mut preamble = String::new();
    let mut modules: Vec<Module> = vec![];
    let mut current: Option<Module> = None;
    for line in text.lines() {
        if current.is_none() {
            if let Some(rest) = line.strip_prefix("module ") {
                let name = rest.split('(').next().unwrap_or(rest).trim().to_string();
                current = Some(Module {
                    name,
                    lines: vec![line.to_string()],
                });
            } else if modules.is_empty() {
                preamble.push_str(line);
                preamble.push('\n');
            }
            continue;
        }
        let m = current.as_mut().expect("inside a module");
        m.lines.push(line.to_string());
        if line.starts_with("endmodule") {
            modules.push(current.take().expect("inside a module"));
        }
    }
    (preamble, modules)
}

/// If `line` instantiates a module of `known` (`    KIND INSTANCE(`), the kind.
fn instantiated<'a>(line: &'a str, known: &HashMap<String, usize>) -> Option<&'a str> {
    let t = line.trim();
    let rest = t.strip_suffix('(')?;
    let mut parts = rest.split(' ');
    let (kind, inst) = (parts.next()?, parts.next()?);
    if parts.next().is_some() || inst.is_empty() || !known.contains_key(kind) {
        return None;
    }
    Some(kind)
}

/// The Verilog with identical modules merged (see the module docs).
pub fn dedup_modules(text: &str) -> String {
    let (preamble, modules) = split(text);
    let index: HashMap<String, usize> = modules
        .iter()
        .enumerate()
        .map(|(i, m)| (m.name.clone(), i))
        .collect();
    // Representative of each module, computed children first (memoised).
    let mut rep: Vec<Option<usize>> = vec![None; modules.len()];
    let mut by_key: HashMap<String, usize> = HashMap::new();
    fn resolve(
        i: usize,
        modules: &[Module],
        index: &HashMap<String, usize>,
        rep: &mut Vec<Option<usize>>,
        by_key: &mut HashMap<String, usize>,
        depth: usize,
    ) -> usize {
        if let Some(r) = rep[i] {
            return r;
        }
        let m = &modules[i];
        let mut key = String::new();
        for line in &m.lines {
            if let Some(kind) = (depth < 64).then(|| instantiated(line, index)).flatten() {
                let c = resolve(index[kind], modules, index, rep, by_key, depth + 1);
                key.push_str(&line.replacen(kind, &format!("@{c}@"), 1));
            } else {
                key.push_str(&line.replace(&m.name, "@self@"));
            }
            key.push('\n');
        }
        let r = *by_key.entry(key).or_insert(i);
        rep[i] = Some(r);
        r
    }
    for i in 0..modules.len() {
        resolve(i, &modules, &index, &mut rep, &mut by_key, 0);
    }
    let mut out = preamble;
    for (i, m) in modules.iter().enumerate() {
        if rep[i] != Some(i) {
            continue;
        }
        for line in &m.lines {
            match instantiated(line, &index) {
                Some(kind) => {
                    let r = rep[index[kind]].unwrap_or(index[kind]);
                    out.push_str(&line.replacen(kind, &modules[r].name, 1));
                }
                None => out.push_str(line),
            }
            out.push('\n');
        }
        out.push('\n');
    }
    out
}

/// Every instance under `top` as (instance path, module): the path joins instance names
/// with `$` from `top`, which is how rust-hdl named the modules before merging.
pub fn instances(text: &str, top: &str) -> Vec<(String, String)> {
    let (_, modules) = split(text);
    let index: HashMap<String, usize> = modules
        .iter()
        .enumerate()
        .map(|(i, m)| (m.name.clone(), i))
        .collect();
    let mut out = vec![];
    let mut stack = vec![(top.to_string(), top.to_string())];
    while let Some((path, module)) = stack.pop() {
        if let Some(&i) = index.get(&module) {
            for line in &modules[i].lines {
                if let Some(kind) = instantiated(line, &index) {
                    let inst = line
                        .trim()
                        .trim_end_matches('(')
                        .split(' ')
                        .nth(1)
                        .unwrap_or("");
                    stack.push((format!("{path}${inst}"), kind.to_string()));
                }
            }
        }
        out.push((path, module));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "// preamble\n\nmodule top(a);\n    top$x x(\n        .a(a)\n    );\n    top$y y(\n        .a(a)\n    );\nendmodule // top\n\nmodule top$x(a);\n    top$x$d d(\n    );\nendmodule // top$x\n\nmodule top$x$d();\nendmodule // top$x$d\n\nmodule top$y(a);\n    top$y$d d(\n    );\nendmodule // top$y\n\nmodule top$y$d();\nendmodule // top$y$d\n";

    #[test]
    fn identical_subtrees_merge() {
        let v = dedup_modules(TEXT);
        assert!(v.starts_with("// preamble"));
        assert_eq!(v.matches("\nmodule ").count(), 3, "{v}");
        assert!(v.contains("    top$x y("), "{v}");
        assert!(!v.contains("module top$y"), "{v}");
        let mut n = instances(&v, "top");
        n.sort();
        let want = [
            ("top", "top"),
            ("top$x", "top$x"),
            ("top$x$d", "top$x$d"),
            ("top$y", "top$x"),
            ("top$y$d", "top$x$d"),
        ];
        let want: Vec<(String, String)> = want
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        assert_eq!(n, want);
    }
}
