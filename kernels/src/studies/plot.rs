//! SVG helpers shared by the studies' plots: the Pareto front of points that minimise both
//! coordinates, number labels, XML escaping, and a panel-per-group scatter plot with the
//! front drawn as a step line (the style of `morpho accuracy`'s plot, used by
//! `morpho explore`).

/// One point of a [`scatter`] panel.
#[derive(Clone, Debug)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// One panel: a title and its points.
#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    pub points: Vec<Point>,
}

/// For each point, whether no other point is at most as large in both coordinates and
/// smaller in one (the front of "less x, less y").
pub fn pareto_min(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(x, y)| {
            !points
                .iter()
                .any(|&(x2, y2)| x2 <= x && y2 <= y && (x2 < x || y2 < y))
        })
        .collect()
}

/// `1.23 M`, `4.5 k`, `12`.
pub fn number_label(c: f64) -> String {
    if c.abs() >= 1e6 {
        format!("{:.2} M", c / 1e6)
    } else if c.abs() >= 1e3 {
        format!("{:.1} k", c / 1e3)
    } else {
        format!("{c:.0}")
    }
}

pub fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// An SVG of the panels stacked, x and y axes labelled `x_label`, `y_label`, each panel's
/// Pareto front ([`pareto_min`]) as a dashed red step line with its points ringed red and
/// labelled; every point carries its label as a tooltip.
pub fn scatter(title: &str, x_label: &str, y_label: &str, panels: &[Panel]) -> String {
    let (pw, ph) = (900.0, 420.0);
    let (ml, mr, mt, mb) = (90.0, 60.0, 60.0, 60.0);
    let total_h = ph * panels.len().max(1) as f64;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{pw}\" height=\"{total_h}\" \
         viewBox=\"0 0 {pw} {total_h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    for (k, panel) in panels.iter().enumerate() {
        let oy = k as f64 * ph;
        let range = |v: Vec<f64>| {
            let lo = v.iter().cloned().fold(f64::MAX, f64::min).min(f64::MAX);
            let hi = v.iter().cloned().fold(f64::MIN, f64::max);
            let (lo, hi) = if v.is_empty() { (0.0, 1.0) } else { (lo, hi) };
            let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.02).max(1.0);
            (lo - pad, hi + pad)
        };
        let (xlo, xhi) = range(panel.points.iter().map(|p| p.x).collect());
        let (ylo, yhi) = range(panel.points.iter().map(|p| p.y).collect());
        let (x0, x1, y0, y1) = (ml, pw - mr, oy + ph - mb, oy + mt);
        let px = |x: f64| x0 + (x - xlo) / (xhi - xlo) * (x1 - x0);
        let py = |y: f64| y0 - (y - ylo) / (yhi - ylo) * (y0 - y1);
        s.push_str(&format!(
            "<text x=\"{ml}\" y=\"{}\" font-size=\"15\" font-weight=\"bold\">{}</text>\n\
             <text x=\"{ml}\" y=\"{}\" font-size=\"11\">{}</text>\n\
             <rect x=\"{x0}\" y=\"{y1}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
            oy + 20.0,
            xml(&panel.title),
            oy + 36.0,
            xml(title),
            x1 - x0,
            y0 - y1
        ));
        for i in 0..=5 {
            let (x, y) = (
                px(xlo + (xhi - xlo) * i as f64 / 5.0),
                py(ylo + (yhi - ylo) * i as f64 / 5.0),
            );
            s.push_str(&format!(
                "<line x1=\"{x:.1}\" y1=\"{y0}\" x2=\"{x:.1}\" y2=\"{y1}\" stroke=\"#ddd\"/>\
                 <text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n\
                 <line x1=\"{x0}\" y1=\"{y:.1}\" x2=\"{x1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
                 <text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n",
                y0 + 18.0,
                number_label(xlo + (xhi - xlo) * i as f64 / 5.0),
                x0 - 6.0,
                y + 4.0,
                number_label(ylo + (yhi - ylo) * i as f64 / 5.0)
            ));
        }
        s.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n\
             <text transform=\"translate({},{}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
            (x0 + x1) / 2.0,
            y0 + 40.0,
            xml(x_label),
            x0 - 70.0,
            (y0 + y1) / 2.0,
            xml(y_label)
        ));
        let xy: Vec<(f64, f64)> = panel.points.iter().map(|p| (p.x, p.y)).collect();
        let front = pareto_min(&xy);
        let mut on: Vec<&Point> = (panel.points.iter().zip(&front))
            .filter(|(_, f)| **f)
            .map(|(p, _)| p)
            .collect();
        on.sort_by(|a, b| a.x.total_cmp(&b.x));
        let mut path = String::new();
        for (i, p) in on.iter().enumerate() {
            let (x, y) = (px(p.x), py(p.y));
            path.push_str(&match i {
                0 => format!("M{x:.1},{y:.1}"),
                _ => format!(" H{x:.1} V{y:.1}"),
            });
        }
        if !path.is_empty() {
            s.push_str(&format!(
                "<path class=\"pareto\" d=\"{path}\" fill=\"none\" stroke=\"#d62728\" \
                 stroke-width=\"2\" stroke-dasharray=\"6 3\"/>\n"
            ));
        }
        for (p, f) in panel.points.iter().zip(&front) {
            let (x, y) = (px(p.x), py(p.y));
            let ring = if *f { "#d62728" } else { "black" };
            s.push_str(&format!(
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"6\" fill=\"#1f77b4\" stroke=\"{ring}\" \
                 stroke-width=\"2\"><title>{}</title></circle>\n\
                 <text x=\"{:.1}\" y=\"{:.1}\" fill=\"{ring}\" font-size=\"11\">{}{}</text>\n",
                xml(&p.label),
                x + 9.0,
                y - 8.0,
                xml(&p.label),
                if *f { " (Pareto)" } else { "" }
            ));
        }
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_keeps_the_points_nothing_beats() {
        let f = pareto_min(&[(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (1.0, 5.0), (4.0, 1.0)]);
        assert_eq!(f, vec![true, true, false, true, true]);
        let svg = scatter(
            "t",
            "cost",
            "cycles",
            &[Panel {
                title: "a <b>".into(),
                points: vec![
                    Point {
                        x: 1.0,
                        y: 2.0,
                        label: "base".into(),
                    },
                    Point {
                        x: 2.0,
                        y: 3.0,
                        label: "worse".into(),
                    },
                ],
            }],
        );
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("a &lt;b&gt;") && svg.contains("base (Pareto)"));
        assert!(svg.contains(">worse<") && svg.contains("class=\"pareto\""));
    }
}
