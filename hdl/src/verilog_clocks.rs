//! Wires every flip-flop and sub-block to its module's `clock` directly.
//!
//! rust-hdl passes the clock to each child through the parent's `always @(*)` block
//! (`x$clock = clock;`, then `.clock(x$clock)`), so every flip-flop of the export has its
//! own clock net: Verilator (without gate optimisation, which Debian's 5.006 gets wrong on
//! these exports) then computes and tests one trigger per net, 2 406 of them on the whole
//! system, every evaluation, and simulators see the flip-flops of different depths clocked
//! in different delta cycles. This pass connects `clock` itself where the copy is
//! unconditional and used for nothing else; the design is otherwise unchanged.

/// The copies `    NAME$clock = clock;` of one module whose net is only declared,
/// assigned and connected to instances (else the module is left as it is).
fn direct_copies(lines: &[String]) -> Vec<String> {
    let mut names = Vec::new();
    for l in lines {
        if let Some(n) = l.trim().strip_suffix("$clock = clock;") {
            if !n.is_empty() && !n.contains(char::is_whitespace) {
                names.push(format!("{n}$clock"));
            }
        }
    }
    names.retain(|net| {
        let decl = format!("reg  {net};");
        let copy = format!("{net} = clock;");
        let conn = format!("({net})");
        lines.iter().all(|l| {
            let t = l.trim();
            !contains_ident(t, net)
                || t == decl
                || t == copy
                || (t.starts_with('.') && t.trim_end_matches(',').ends_with(&conn))
        })
    });
    names
}

/// Whether `net` occurs in `line` as a whole identifier.
fn contains_ident(line: &str, net: &str) -> bool {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '$';
    line.match_indices(net).any(|(i, _)| {
        let before = line[..i].chars().next_back();
        let after = line[i + net.len()..].chars().next();
        !before.is_some_and(ident) && !after.is_some_and(ident)
    })
}

/// The Verilog with the clock copies of every module replaced by `clock` (module docs).
pub fn direct_clocks(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut module: Vec<String> = Vec::new();
    let flush = |module: &mut Vec<String>, out: &mut String| {
        let nets = direct_copies(module);
        for l in module.drain(..) {
            let t = l.trim();
            let net = nets.iter().find(|n| contains_ident(t, n));
            match net {
                Some(n) if t.starts_with('.') => {
                    out.push_str(&l.replace(&format!("({n})"), "(clock)"));
                    out.push('\n');
                }
                Some(_) => {}
                None => {
                    out.push_str(&l);
                    out.push('\n');
                }
            }
        }
    };
    for line in text.lines() {
        if line.starts_with("module ") {
            flush(&mut module, &mut out);
        }
        module.push(line.to_string());
        if line.starts_with("endmodule") {
            flush(&mut module, &mut out);
        }
    }
    flush(&mut module, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "module p(clock,a,q);
    input wire  clock;
    reg  r$clock;
    reg  g$clock;
    top$r r(
        .d(r$d),
        .clock(r$clock)
    );
    top$g g(
        .clock(g$clock)
    );
    always @(*) begin
        r$clock = clock;
        g$clock = clock;
        if (a) begin
            g$clock = 1'b0;
        end
    end
endmodule // p
";

    #[test]
    fn an_unconditional_copy_is_replaced_and_a_gated_one_kept() {
        let v = direct_clocks(TEXT);
        assert!(v.contains(".clock(clock)\n"), "{v}");
        assert!(!v.contains("r$clock"), "{v}");
        assert_eq!(v.matches("g$clock").count(), 4, "{v}");
        assert_eq!(v.lines().count(), TEXT.lines().count() - 2);
    }
}
