//! Exact triangle coverage: the fill rule shared by the reference renderer and the
//! fixed-point kernel (docs/scene.md, "Rasterisation"). Vertices snap to a 1/2^S pixel
//! grid; a pixel is covered iff its centre is strictly inside the snapped triangle or on a
//! top or left edge, so a gapless mesh covers every pixel once. [`covers`] states the rule
//! with edge functions, [`scan`] implements it by scanlines with exact 128-bit ceilings
//! (what the kernel's integer DDA reproduces); clipping never changes coverage.

use serde::Serialize;

/// Default sub-pixel precision (1/16 pixel).
pub const DEFAULT_SUBPIXEL_BITS: u32 = 4;
/// Highest accepted sub-pixel precision.
pub const MAX_SUBPIXEL_BITS: u32 = 16;
/// Largest |coordinate| in pixels a triangle may have; larger ones are
/// rejected (they cannot be snapped without overflow).
pub const MAX_COORD_PIXELS: f64 = (1u64 << 40) as f64;

/// A triangle snapped to the sub-pixel grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FixedTriangle {
    pub x: [i64; 3],
    pub y: [i64; 3],
    /// Sub-pixel bits S: coordinates are in units of 1/2^S pixel.
    pub bits: u32,
}

impl FixedTriangle {
    /// Snaps pixel coordinates. `None` if any is non-finite or beyond
    /// [`MAX_COORD_PIXELS`], or `bits` is not in 1..=16.
    pub fn snap(pts: [[f64; 2]; 3], bits: u32) -> Option<FixedTriangle> {
        if !(1..=MAX_SUBPIXEL_BITS).contains(&bits) {
            return None;
        }
        let one = (1u64 << bits) as f64;
        let mut t = FixedTriangle {
            x: [0; 3],
            y: [0; 3],
            bits,
        };
        for (k, p) in pts.iter().enumerate() {
            for (c, v) in p.iter().enumerate() {
                if !(v.is_finite() && v.abs() <= MAX_COORD_PIXELS) {
                    return None;
                }
                let s = (v * one).round() as i64;
                if c == 0 {
                    t.x[k] = s;
                } else {
                    t.y[k] = s;
                }
            }
        }
        Some(t)
    }

    /// Twice the signed area in grid units², (v1−v0)×(v2−v0) with y down:
    /// negative for triangles that wind counter-clockwise in world space as
    /// seen by the viewer (front faces).
    pub fn area2(&self) -> i128 {
        let (x, y) = (self.x.map(i128::from), self.y.map(i128::from));
        (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0])
    }

    /// Vertex `k` in pixels.
    pub fn vertex(&self, k: usize) -> [f64; 2] {
        let one = (1u64 << self.bits) as f64;
        [self.x[k] as f64 / one, self.y[k] as f64 / one]
    }

    /// Conservative pixel bounding box (x0, y0, x1, y1), inclusive.
    pub fn pixel_bounds(&self) -> [i64; 4] {
        let s = self.bits;
        let minx = *self.x.iter().min().unwrap_or(&0);
        let maxx = *self.x.iter().max().unwrap_or(&0);
        let miny = *self.y.iter().min().unwrap_or(&0);
        let maxy = *self.y.iter().max().unwrap_or(&0);
        [minx >> s, miny >> s, maxx >> s, maxy >> s]
    }
}

/// The fill rule by edge functions (the definition; slow, for tests and
/// cross-checks): is the centre of pixel (i, j) covered?
pub fn covers(t: &FixedTriangle, i: i64, j: i64) -> bool {
    let one = 1i128 << t.bits;
    let half = one / 2;
    let px = i as i128 * one + half;
    let py = j as i128 * one + half;
    let mut x = t.x.map(i128::from);
    let mut y = t.y.map(i128::from);
    let a = t.area2();
    if a == 0 {
        return false;
    }
    if a < 0 {
        x.swap(1, 2);
        y.swap(1, 2);
    }
    // Now (v1−v0)×(v2−v0) > 0: in y-down coordinates the interior is where
    // every edge function below is positive.
    for k in 0..3 {
        let (ax, ay, bx, by) = (x[k], y[k], x[(k + 1) % 3], y[(k + 1) % 3]);
        let (dx, dy) = (bx - ax, by - ay);
        let e = dx * (py - ay) - dy * (px - ax);
        let top_left = dy < 0 || (dy == 0 && dx > 0);
        if e < 0 || (e == 0 && !top_left) {
            return false;
        }
    }
    true
}

/// Calls `span(j, i0, i1)` for every non-empty span of covered pixels
/// i0..i1 (exclusive) on row j inside a `width`×`height` image, rows in
/// increasing j (lower half, then upper half), as described in the module
/// documentation.
pub fn scan(t: &FixedTriangle, width: u32, height: u32, span: impl FnMut(u32, u32, u32)) {
    if t.area2() == 0 || !(1..=MAX_SUBPIXEL_BITS).contains(&t.bits) {
        return;
    }
    // With |coordinates| < 2^29 grid units every difference is below 2^30
    // and every product and sum below 2^62, so 64-bit arithmetic is exact;
    // otherwise use 128 bits.
    let small = t.x.iter().chain(&t.y).all(|v| v.unsigned_abs() < 1 << 29);
    if small {
        scan_i64(t, width, height, span)
    } else {
        scan_i128(t, width, height, span)
    }
}

macro_rules! scan_impl {
    ($name:ident, $t:ty) => {
        fn $name(t: &FixedTriangle, width: u32, height: u32, mut span: impl FnMut(u32, u32, u32)) {
            #[inline]
            fn ceil_div(p: $t, q: $t) -> $t {
                // q > 0
                -((-p).div_euclid(q))
            }
            let one: $t = 1 << t.bits;
            let half = one / 2;
            let mut v = [0usize, 1, 2];
            v.sort_by_key(|&k| t.y[k]);
            let px = v.map(|k| t.x[k] as $t);
            let py = v.map(|k| t.y[k] as $t);
            // Middle vertex right of the long edge v0→v2?
            let cross = (px[1] - px[0]) * (py[2] - py[0]) - (py[1] - py[0]) * (px[2] - px[0]);
            let mid_right = cross > 0;
            // Rows whose centre Yc satisfies Y0 ≤ Yc < Y2.
            let row_of = |y: $t| ceil_div(y - half, one);
            let j0 = row_of(py[0]).max(0);
            let j2 = row_of(py[2]).min(height as $t);
            // Pixel index bound for an edge at row centre yc: ceil(x − ½).
            let edge_bound = |a: usize, b: usize, yc: $t| -> $t {
                let d = py[b] - py[a];
                let n = px[a] * d + (yc - py[a]) * (px[b] - px[a]);
                ceil_div(n - half * d, one * d)
            };
            let w = width as $t;
            let mut j = j0;
            while j < j2 {
                let yc = j * one + half;
                let (sa, sb) = if yc < py[1] { (0, 1) } else { (1, 2) };
                let short = edge_bound(sa, sb, yc);
                let long = edge_bound(0, 2, yc);
                let (l, r) = if mid_right {
                    (long, short)
                } else {
                    (short, long)
                };
                let (l, r) = (l.max(0), r.min(w));
                if l < r {
                    span(j as u32, l as u32, r as u32);
                }
                j += 1;
            }
        }
    };
}

scan_impl!(scan_i64, i64);
scan_impl!(scan_i128, i128);

/// All covered pixels, row by row (for tests and kernel cross-checks).
pub fn coverage(t: &FixedTriangle, width: u32, height: u32) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    scan(t, width, height, |j, i0, i1| {
        out.extend((i0..i1).map(|i| (i, j)));
    });
    out
}
