//! Cameras: world space → screen space (docs/scene.md, "Coordinate conventions" and "Camera
//! models"). World right-handed, y up; screen in pixels, origin top-left, y down, pixel
//! centres at +0.5; depth in [0, 1] with larger = closer (0 is the Z-buffer's clear value).
//! Orthographic, oblique (cavalier, cabinet) and perspective projections of the front, side
//! and plan views, fitted to the scene's bounds.

use crate::error::{ErrorKind, Result, SceneError};
use crate::math::{self, Vec3};
use crate::mesh::{check_image_size, Aabb, Viewport};
use serde::Serialize;

/// Which side the viewer looks from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum View {
    Front,
    Side,
    Plan,
}

impl View {
    /// (right, up, toward-viewer) unit vectors.
    pub fn basis(self) -> (Vec3, Vec3, Vec3) {
        match self {
            View::Front => ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            View::Side => ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
            View::Plan => ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
        }
    }

    /// `front`, `side` or `plan`.
    pub fn parse(s: &str) -> Option<View> {
        match s {
            "front" => Some(View::Front),
            "side" => Some(View::Side),
            "plan" | "top" => Some(View::Plan),
            _ => None,
        }
    }
}

/// A projection model; turned into a [`Camera`] by fitting it to a scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Projection {
    Orthographic {
        view: View,
    },
    Oblique {
        view: View,
        /// Foreshortening of receding lines, `1/tan α`.
        l1: f64,
        /// Angle of receding lines on screen, degrees from +x (counter-clockwise).
        angle_deg: f64,
    },
    Perspective {
        view: View,
        /// Vertical field of view in degrees, in (0, 180).
        fov_y_deg: f64,
    },
}

impl Projection {
    pub fn orthographic(view: View) -> Self {
        Projection::Orthographic { view }
    }
    /// Cavalier: tan α = 1 (L1 = 1), receding lines at 45°.
    pub fn cavalier(view: View) -> Self {
        Projection::Oblique {
            view,
            l1: 1.0,
            angle_deg: 45.0,
        }
    }
    /// Cabinet: tan α = 2 (L1 = ½), receding lines at 45°.
    pub fn cabinet(view: View) -> Self {
        Projection::Oblique {
            view,
            l1: 0.5,
            angle_deg: 45.0,
        }
    }
    /// Oblique with projectors at `alpha_deg` to the picture plane
    /// (L1 = 1/tan α; α = 90° is orthographic).
    pub fn oblique_alpha(view: View, alpha_deg: f64, angle_deg: f64) -> Self {
        Projection::Oblique {
            view,
            l1: 1.0 / alpha_deg.to_radians().tan(),
            angle_deg,
        }
    }
    pub fn perspective(view: View, fov_y_deg: f64) -> Self {
        Projection::Perspective { view, fov_y_deg }
    }

    pub fn view(&self) -> View {
        match *self {
            Projection::Orthographic { view }
            | Projection::Oblique { view, .. }
            | Projection::Perspective { view, .. } => view,
        }
    }

    /// Parses a projection spec:
    /// `front|side|plan` (orthographic), `cavalier[:VIEW]`, `cabinet[:VIEW]`,
    /// `oblique:L1:ANGLE[:VIEW]`, `perspective[:FOV[:VIEW]]` (FOV default 40).
    pub fn parse(s: &str) -> Result<Projection> {
        let err = |m: String| SceneError::general(s, ErrorKind::InvalidParameter(m));
        let parts: Vec<&str> = s.split(':').collect();
        let view_at = |i: usize| -> Result<View> {
            match parts.get(i) {
                None => Ok(View::Front),
                Some(v) => View::parse(v)
                    .ok_or_else(|| err(format!("unknown view `{v}` (front, side, plan)"))),
            }
        };
        let num = |i: usize, what: &str| -> Result<f64> {
            let t = parts.get(i).ok_or_else(|| err(format!("missing {what}")))?;
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("{what} `{t}` is not a finite number")))
        };
        let (p, used) = match parts[0] {
            v @ ("front" | "side" | "plan" | "top") => (
                Projection::orthographic(View::parse(v).unwrap_or(View::Front)),
                1,
            ),
            "cavalier" => (Projection::cavalier(view_at(1)?), 2),
            "cabinet" => (Projection::cabinet(view_at(1)?), 2),
            "oblique" => (
                Projection::Oblique {
                    l1: num(1, "L1")?,
                    angle_deg: num(2, "angle")?,
                    view: view_at(3)?,
                },
                4,
            ),
            "perspective" => {
                let fov = if parts.len() > 1 { num(1, "field of view")? } else { 40.0 };
                (Projection::perspective(view_at(2)?, fov), 3)
            }
            other => {
                return Err(err(format!(
                    "unknown projection `{other}` (front, side, plan, cavalier, cabinet, oblique:L1:ANGLE, perspective[:FOV])"
                )))
            }
        };
        if parts.len() > used {
            return Err(err(format!("too many `:` fields in `{s}`")));
        }
        p.validate().map_err(err)?;
        Ok(p)
    }

    fn validate(&self) -> std::result::Result<(), String> {
        match *self {
            Projection::Orthographic { .. } => Ok(()),
            Projection::Oblique { l1, angle_deg, .. } => {
                if !(l1.is_finite() && l1 >= 0.0 && angle_deg.is_finite()) {
                    Err(format!(
                        "oblique needs finite L1 ≥ 0 and angle (got {l1}, {angle_deg})"
                    ))
                } else {
                    Ok(())
                }
            }
            Projection::Perspective { fov_y_deg, .. } => {
                if fov_y_deg > 0.0 && fov_y_deg < 180.0 {
                    Ok(())
                } else {
                    Err(format!("field of view {fov_y_deg} not in (0, 180) degrees"))
                }
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Kind {
    Parallel {
        /// (L1·cos, L1·sin) of the oblique angle; zero for orthographic.
        shear: [f64; 2],
        sx: f64,
        sy: f64,
        ox: f64,
        oy: f64,
        c_far: f64,
        c_near: f64,
        viewer: Vec3,
    },
    Perspective {
        eye: Vec3,
        focal: f64,
        cx: f64,
        cy: f64,
        near: f64,
        far: f64,
    },
}

/// A fitted camera: maps world points to (x, y, depth) in screen space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Camera {
    width: u32,
    height: u32,
    right: Vec3,
    up: Vec3,
    toward: Vec3,
    kind: Kind,
}

fn bad(msg: String) -> SceneError {
    SceneError::general("camera", ErrorKind::InvalidParameter(msg))
}

fn check_margin(m: f64) -> Result<f64> {
    if m.is_finite() && (0.0..10.0).contains(&m) {
        Ok(m)
    } else {
        Err(bad(format!("margin {m} not in [0, 10)")))
    }
}

impl Camera {
    /// Fits `projection` to `bounds` (an empty box is treated as the unit
    /// cube) in a `width`×`height` image, leaving `margin` (fraction of the
    /// fitted extent, e.g. 0.05) free on each side.
    pub fn fit(
        projection: &Projection,
        bounds: &Aabb,
        width: u32,
        height: u32,
        margin: f64,
    ) -> Result<Camera> {
        Camera::fit_basis(
            projection,
            projection.view().basis(),
            bounds,
            (width, height),
            margin,
        )
    }

    /// As [`Camera::fit`], with the scene turned by `rotate_deg` (degrees about x, then y,
    /// then z, about its centre): the view's basis turned the other way, fitted to the
    /// projection of the scene's box in that basis (so at most a little looser).
    pub fn fit_rotated(
        projection: &Projection,
        bounds: &Aabb,
        width: u32,
        height: u32,
        margin: f64,
        rotate_deg: Vec3,
    ) -> Result<Camera> {
        let r = rotation(rotate_deg).map_err(bad)?;
        let (a, b, c) = projection.view().basis();
        let basis = (unrotate(&r, a), unrotate(&r, b), unrotate(&r, c));
        Camera::fit_basis(projection, basis, bounds, (width, height), margin)
    }

    fn fit_basis(
        projection: &Projection,
        (right, up, toward): (Vec3, Vec3, Vec3),
        bounds: &Aabb,
        (width, height): (u32, u32),
        margin: f64,
    ) -> Result<Camera> {
        check_image_size(width, height).map_err(bad)?;
        projection.validate().map_err(bad)?;
        let margin = check_margin(margin)?;
        let b = bounds.or_unit();
        let (w, h) = (width as f64, height as f64);
        match *projection {
            Projection::Orthographic { .. } | Projection::Oblique { .. } => {
                let shear = shear_of(projection);
                let (mut amin, mut amax, mut bmin, mut bmax) =
                    (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                let (mut cmin, mut cmax) = (f64::MAX, f64::MIN);
                for p in b.corners() {
                    let (a, bb, c) = (math::dot(p, right), math::dot(p, up), math::dot(p, toward));
                    let (a, bb) = (a - shear[0] * c, bb - shear[1] * c);
                    amin = amin.min(a);
                    amax = amax.max(a);
                    bmin = bmin.min(bb);
                    bmax = bmax.max(bb);
                    cmin = cmin.min(c);
                    cmax = cmax.max(c);
                }
                let (mut ea, mut eb) = (amax - amin, bmax - bmin);
                if ea.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
                    && eb.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
                {
                    ea = 1.0;
                    eb = 1.0;
                }
                let mut s = f64::INFINITY;
                if ea > 0.0 {
                    s = s.min(w / ea);
                }
                if eb > 0.0 {
                    s = s.min(h / eb);
                }
                let s = s / (1.0 + 2.0 * margin);
                let (acen, bcen) = (0.5 * (amin + amax), 0.5 * (bmin + bmax));
                let ec = cmax - cmin;
                let pad = if ec > 0.0 {
                    0.05 * ec
                } else {
                    0.05 * ea.max(eb).max(1e-300)
                };
                let cam = Camera {
                    width,
                    height,
                    right,
                    up,
                    toward,
                    kind: Kind::Parallel {
                        shear,
                        sx: s,
                        sy: s,
                        ox: 0.5 * w - s * acen,
                        oy: 0.5 * h + s * bcen,
                        c_far: cmin - pad,
                        c_near: cmax + pad,
                        viewer: viewer_dir(shear, right, up, toward),
                    },
                };
                cam.check()
            }
            Projection::Perspective { fov_y_deg, .. } => {
                let half = 0.5 * fov_y_deg.to_radians();
                let theta = (half.tan() * (w.min(h) / h)).atan();
                let r = b.radius();
                let r = if r > 0.0 { r } else { 1.0 };
                let d = r / theta.sin() * (1.0 + margin);
                let center = b.center();
                let eye = math::add(center, math::scale(toward, d));
                let near = (d - 1.01 * r).max(d * 1e-3);
                let far = d + 1.01 * r;
                let cam = Camera {
                    width,
                    height,
                    right,
                    up,
                    toward,
                    kind: Kind::Perspective {
                        eye,
                        focal: 0.5 * h / half.tan(),
                        cx: 0.5 * w,
                        cy: 0.5 * h,
                        near,
                        far,
                    },
                };
                cam.check()
            }
        }
    }

    /// A parallel camera showing exactly the `.tri` viewport window (in the
    /// view's screen-plane coordinates; for the front view that is world
    /// x/y) at the viewport's pixel size, with depth limits from `bounds`.
    /// Perspective projections ignore the window and are fitted at the
    /// viewport's size.
    pub fn with_viewport(
        projection: &Projection,
        viewport: &Viewport,
        bounds: &Aabb,
    ) -> Result<Camera> {
        viewport.validate().map_err(bad)?;
        let mut cam = Camera::fit(projection, bounds, viewport.width, viewport.height, 0.0)?;
        if let Kind::Parallel { sx, sy, ox, oy, .. } = &mut cam.kind {
            let (w, h) = (viewport.width as f64, viewport.height as f64);
            *sx = w / (viewport.xmax - viewport.xmin);
            *sy = h / (viewport.ymax - viewport.ymin);
            *ox = -*sx * viewport.xmin;
            *oy = *sy * viewport.ymax;
        }
        cam.check()
    }

    /// The policy used for rendering scenes: with a `Coordenadas` viewport
    /// and an orthographic front view, show that window (scaled to `size`
    /// if given); otherwise fit to `bounds` at `size`, else the viewport's
    /// size, else 1024×1024.
    pub fn for_scene(
        projection: &Projection,
        bounds: &Aabb,
        viewport: Option<&Viewport>,
        size: Option<(u32, u32)>,
        margin: f64,
    ) -> Result<Camera> {
        match viewport {
            Some(vp) if matches!(projection, Projection::Orthographic { view: View::Front }) => {
                let mut vp = *vp;
                if let Some((w, h)) = size {
                    vp.width = w;
                    vp.height = h;
                }
                Camera::with_viewport(projection, &vp, bounds)
            }
            _ => {
                let (w, h) = size
                    .or(viewport.map(|v| (v.width, v.height)))
                    .unwrap_or((1024, 1024));
                Camera::fit(projection, bounds, w, h, margin)
            }
        }
    }

    /// The perspective camera of a [`LookAt`] in a `width`×`height` image, its near and far
    /// planes enclosing `bounds` (near at least 1/1000 of far when the eye is inside);
    /// with `rotate_deg`, the scene is turned about its centre first (the eye, target and
    /// up turned the other way).
    pub fn for_look_at(
        la: &LookAt,
        bounds: &Aabb,
        width: u32,
        height: u32,
        rotate_deg: Option<Vec3>,
    ) -> Result<Camera> {
        let b = bounds.or_unit();
        let c = b.center();
        let (mut eye, mut target, mut up) = (la.eye, la.target, la.up);
        if let Some(deg) = rotate_deg {
            let r = rotation(deg).map_err(bad)?;
            let about = |p: Vec3| math::add(c, unrotate(&r, math::sub(p, c)));
            (eye, target, up) = (about(eye), about(target), unrotate(&r, up));
        }
        let r = b.radius().max(1e-300);
        let d = math::length(math::sub(eye, c));
        let far = d + 1.01 * r;
        let near = (d - 1.01 * r).max(far * 1e-3);
        Camera::look_at(eye, target, up, la.fov_y_deg, width, height, near, far)
    }

    /// sy/sx of a parallel camera: 1 unless a `.tri` window is shown at a size of another
    /// aspect ratio (the image stretched); 1 for perspective cameras.
    pub fn stretch(&self) -> f64 {
        match self.kind {
            Kind::Parallel { sx, sy, .. } => sy / sx,
            Kind::Perspective { .. } => 1.0,
        }
    }

    /// A perspective camera at `eye` looking at `target`.
    #[allow(clippy::too_many_arguments)]
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_y_deg: f64,
        width: u32,
        height: u32,
        near: f64,
        far: f64,
    ) -> Result<Camera> {
        check_image_size(width, height).map_err(bad)?;
        Projection::perspective(View::Front, fov_y_deg)
            .validate()
            .map_err(bad)?;
        if !(near > 0.0 && far > near && far.is_finite()) {
            return Err(bad(format!("need 0 < near < far (got {near}, {far})")));
        }
        let toward = math::try_normalize(math::sub(eye, target))
            .ok_or_else(|| bad("eye and target coincide".into()))?;
        let right = math::try_normalize(math::cross(up, toward))
            .ok_or_else(|| bad("up is parallel to the view direction".into()))?;
        let up = math::cross(toward, right);
        let h = height as f64;
        Camera {
            width,
            height,
            right,
            up,
            toward,
            kind: Kind::Perspective {
                eye,
                focal: 0.5 * h / (0.5 * fov_y_deg.to_radians()).tan(),
                cx: 0.5 * width as f64,
                cy: 0.5 * h,
                near,
                far,
            },
        }
        .check()
    }

    fn check(self) -> Result<Camera> {
        let ok = match self.kind {
            Kind::Parallel {
                sx,
                sy,
                ox,
                oy,
                c_far,
                c_near,
                ..
            } => {
                [sx, sy, ox, oy, c_far, c_near]
                    .iter()
                    .all(|v| v.is_finite())
                    && sx > 0.0
                    && sy > 0.0
                    && c_near > c_far
            }
            Kind::Perspective {
                eye,
                focal,
                near,
                far,
                ..
            } => {
                math::is_finite(eye)
                    && focal.is_finite()
                    && focal > 0.0
                    && near > 0.0
                    && far > near
                    && far.is_finite()
            }
        };
        if ok {
            Ok(self)
        } else {
            Err(bad(
                "the scene's extent cannot be represented (overflow)".into()
            ))
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }

    /// (right, up, toward-viewer) of the view.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        (self.right, self.up, self.toward)
    }

    pub fn is_perspective(&self) -> bool {
        matches!(self.kind, Kind::Perspective { .. })
    }

    /// For perspective cameras, the near-plane distance: geometry closer than
    /// this is clipped away before projection.
    pub fn near_plane(&self) -> Option<f64> {
        match self.kind {
            Kind::Perspective { near, .. } => Some(near),
            Kind::Parallel { .. } => None,
        }
    }

    /// Distance of `p` in front of the eye (perspective) or its coordinate
    /// along toward-viewer (parallel).
    pub fn view_depth(&self, p: Vec3) -> f64 {
        match self.kind {
            Kind::Perspective { eye, .. } => -math::dot(math::sub(p, eye), self.toward),
            Kind::Parallel { .. } => math::dot(p, self.toward),
        }
    }

    /// Screen (x, y, depth) of `p`; `None` if `p` is not in front of a
    /// perspective eye (clip first).
    pub fn project(&self, p: Vec3) -> Option<Vec3> {
        match self.kind {
            Kind::Parallel {
                shear,
                sx,
                sy,
                ox,
                oy,
                c_far,
                c_near,
                ..
            } => {
                let (a, b, c) = (
                    math::dot(p, self.right),
                    math::dot(p, self.up),
                    math::dot(p, self.toward),
                );
                let (a, b) = (a - shear[0] * c, b - shear[1] * c);
                Some([ox + sx * a, oy - sy * b, (c - c_far) / (c_near - c_far)])
            }
            Kind::Perspective {
                eye,
                focal,
                cx,
                cy,
                near,
                far,
            } => {
                let v = math::sub(p, eye);
                let ze = -math::dot(v, self.toward);
                if ze.is_nan() || ze <= 0.0 {
                    return None;
                }
                let (a, b) = (math::dot(v, self.right), math::dot(v, self.up));
                let depth = (1.0 / ze - 1.0 / far) / (1.0 / near - 1.0 / far);
                Some([cx + focal * a / ze, cy - focal * b / ze, depth])
            }
        }
    }

    /// Unit vector from `p` towards the viewer (the `v` of the lighting
    /// model): constant for parallel projections (along the projectors),
    /// towards the eye for perspective.
    pub fn to_viewer(&self, p: Vec3) -> Vec3 {
        match self.kind {
            Kind::Parallel { viewer, .. } => viewer,
            Kind::Perspective { eye, .. } => {
                math::try_normalize(math::sub(eye, p)).unwrap_or(self.toward)
            }
        }
    }
}

/// A free camera (`--look-at EYE:TARGET[:UP]`): a perspective eye at `eye` looking at
/// `target`, `up` upward on screen, with a vertical field of view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LookAt {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f64,
}

/// The rotation Rz·Ry·Rx of `deg` (degrees about x, then y, then z), as rows.
fn rotation(deg: Vec3) -> std::result::Result<[Vec3; 3], String> {
    if !math::is_finite(deg) {
        return Err(format!("rotation {deg:?} must be finite"));
    }
    let [x, y, z] = deg.map(f64::to_radians);
    let (sx, cx, sy, cy, sz, cz) = (x.sin(), x.cos(), y.sin(), y.cos(), z.sin(), z.cos());
    Ok([
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ])
}

/// Rᵀ·v: what `v` is before the rotation `r` (rows).
fn unrotate(r: &[Vec3; 3], v: Vec3) -> Vec3 {
    math::add(
        math::scale(r[0], v[0]),
        math::add(math::scale(r[1], v[1]), math::scale(r[2], v[2])),
    )
}

fn shear_of(p: &Projection) -> [f64; 2] {
    match *p {
        Projection::Oblique { l1, angle_deg, .. } => {
            let a = angle_deg.to_radians();
            [l1 * a.cos(), l1 * a.sin()]
        }
        _ => [0.0, 0.0],
    }
}

/// Direction of the projectors towards the viewer: moving a point by it
/// leaves its screen position unchanged.
fn viewer_dir(shear: [f64; 2], right: Vec3, up: Vec3, toward: Vec3) -> Vec3 {
    let d = math::add(
        toward,
        math::add(math::scale(right, shear[0]), math::scale(up, shear[1])),
    );
    math::normalize_or_fallback(d)
}
