//! Small 3-vector helpers on `[f64; 3]`.
//!
//! Plain arrays keep the public types serialisable and dependency free; these
//! helpers are the only linear algebra the library needs.

/// A point or direction in 3D, or an RGB triple.
pub type Vec3 = [f64; 3];

/// The normal used wherever a normal is undefined (zero-area faces, vertices
/// touched by no face, zero-length interpolated normals): +z, which faces the
/// viewer of the default front view.
pub const FALLBACK_NORMAL: Vec3 = [0.0, 0.0, 1.0];

#[inline]
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
pub fn mul(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

#[inline]
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub fn length(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// Normalises `a`, or returns `None` when its length is zero or not finite.
#[inline]
pub fn try_normalize(a: Vec3) -> Option<Vec3> {
    let l = length(a);
    if l > 0.0 && l.is_finite() {
        let n = scale(a, 1.0 / l);
        if n.iter().all(|c| c.is_finite()) {
            return Some(n);
        }
    }
    None
}

/// Normalises `a`, falling back to [`FALLBACK_NORMAL`] so that no NaN escapes.
#[inline]
pub fn normalize_or_fallback(a: Vec3) -> Vec3 {
    try_normalize(a).unwrap_or(FALLBACK_NORMAL)
}

#[inline]
pub fn is_finite(a: Vec3) -> bool {
    a.iter().all(|c| c.is_finite())
}

#[inline]
pub fn lerp(a: Vec3, b: Vec3, t: f64) -> Vec3 {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}
