//! The Phong reflection model of the source (SOURCE.md §4), evaluated in f64: emission,
//! ambient, and per light diffuse and Blinn specular with attenuation and spot cone; the
//! formula and its edge cases (negative terms, lights behind the surface, zero normals,
//! two-sided lighting) are in docs/scene.md, "Lighting". The sum is returned unclamped;
//! it is clamped per channel when it becomes a pixel or a Gouraud vertex colour.

use crate::camera::Camera;
use crate::math::{self, Vec3};
use serde::Serialize;

/// How colour varies across a triangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Shading {
    /// One colour per triangle, lit at the centroid with the face normal
    /// (oriented to agree with the vertex normals) and the mean reflectance.
    Flat,
    /// Lit per vertex, colour clamped per vertex then interpolated (source's choice).
    #[default]
    Gouraud,
    /// Normal, position and reflectance interpolated, lit per pixel.
    Phong,
}

impl Shading {
    pub fn parse(s: &str) -> Option<Shading> {
        match s {
            "flat" => Some(Shading::Flat),
            "gouraud" => Some(Shading::Gouraud),
            "phong" => Some(Shading::Phong),
            _ => None,
        }
    }
}

/// A white directional light in the viewer's frame (`--light DIR[:INTENSITY]`): `to_light`
/// is (right, up, toward the viewer), so it keeps its place on screen whatever the view;
/// no ambient term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewLight {
    pub to_light: Vec3,
    pub diffuse: f64,
    pub specular: f64,
}

impl ViewLight {
    /// The default scene light: from the viewer's upper left and a little in front,
    /// (−0.5, 0.5, 1), diffuse 0.8, specular 0.3.
    pub const DEFAULT: ViewLight = ViewLight {
        to_light: [-0.5, 0.5, 1.0],
        diffuse: 0.8,
        specular: 0.3,
    };

    /// A light of `intensity`: diffuse `intensity`, specular in the default's proportion
    /// (0.375·`intensity`; exactly the default's 0.3 at 0.8).
    pub fn new(to_light: Vec3, intensity: f64) -> ViewLight {
        let specular = if intensity == Self::DEFAULT.diffuse {
            Self::DEFAULT.specular
        } else {
            0.375 * intensity
        };
        ViewLight {
            to_light,
            diffuse: intensity,
            specular,
        }
    }
}

/// Light geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LightKind {
    /// Light from infinitely far away; `to_light` points from the scene
    /// towards the light (need not be unit length). No attenuation.
    Directional { to_light: Vec3 },
    /// Omnidirectional local light with attenuation `[kc, kl, kq]`.
    Point {
        position: Vec3,
        attenuation: [f64; 3],
    },
    /// Local light emitting a cone around `direction` (pointing away from
    /// the light), half-angle `cutoff_deg`, falloff `cos^exponent`.
    Spot {
        position: Vec3,
        direction: Vec3,
        cutoff_deg: f64,
        exponent: f64,
        attenuation: [f64; 3],
    },
}

/// One light with its ambient, diffuse and specular intensities (RGB).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Light {
    pub kind: LightKind,
    pub ambient: Vec3,
    pub diffuse: Vec3,
    pub specular: Vec3,
}

/// Surface constants shared by every vertex; the vertex colour supplies the
/// reflectance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Material {
    /// Em.
    pub emission: Vec3,
    /// Ra = ka·C.
    pub ka: f64,
    /// Rd = kd·C.
    pub kd: f64,
    /// Re = ks·(specular_color or C).
    pub ks: f64,
    /// A fixed specular colour (e.g. white highlights) instead of C.
    pub specular_color: Option<Vec3>,
    /// Phong exponent f, 1..=200.
    pub shininess: f64,
}

impl Default for Material {
    /// The source's convention: Ra = Rd = Re = C, no emission; f = 20.
    fn default() -> Self {
        Material {
            emission: [0.0; 3],
            ka: 1.0,
            kd: 1.0,
            ks: 1.0,
            specular_color: None,
            shininess: 20.0,
        }
    }
}

/// Lights, material and shading mode for a render.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lighting {
    /// Ia.
    pub global_ambient: Vec3,
    pub lights: Vec<Light>,
    pub material: Material,
    pub shading: Shading,
    /// Flip normals that face away from the viewer (for open meshes with
    /// inconsistent winding).
    pub two_sided: bool,
}

impl Lighting {
    /// The default scene light: global ambient 0.1, one white directional
    /// light from the viewer's upper left (diffuse 0.8, specular 0.3,
    /// ambient 0), Gouraud shading, f = 20.
    pub fn default_for(camera: &Camera) -> Lighting {
        let (right, up, toward) = camera.basis();
        let dir = math::add(
            math::scale(toward, 1.0),
            math::add(math::scale(up, 0.5), math::scale(right, -0.5)),
        );
        Lighting {
            global_ambient: [0.1; 3],
            lights: vec![Light {
                kind: LightKind::Directional { to_light: dir },
                ambient: [0.0; 3],
                diffuse: [0.8; 3],
                specular: [0.3; 3],
            }],
            material: Material::default(),
            shading: Shading::Gouraud,
            two_sided: false,
        }
    }

    /// White directional lights given in the viewer's frame ([`ViewLight`]), global
    /// ambient `ambient`, otherwise as [`Lighting::default_for`]: `default_for` is
    /// `from_view(camera, &[ViewLight::DEFAULT], 0.1)`.
    pub fn from_view(camera: &Camera, lights: &[ViewLight], ambient: f64) -> Lighting {
        let (right, up, toward) = camera.basis();
        let light = |l: &ViewLight| {
            let [x, y, z] = l.to_light;
            let dir = math::add(
                math::scale(toward, z),
                math::add(math::scale(up, y), math::scale(right, x)),
            );
            Light {
                kind: LightKind::Directional { to_light: dir },
                ambient: [0.0; 3],
                diffuse: [l.diffuse; 3],
                specular: [l.specular; 3],
            }
        };
        Lighting {
            global_ambient: [ambient; 3],
            lights: lights.iter().map(light).collect(),
            ..Lighting::default_for(camera)
        }
    }

    /// No lights, global ambient 1: every pixel shows its reflectance
    /// (interpolated vertex colour). Useful for coverage tests.
    pub fn unlit() -> Lighting {
        Lighting {
            global_ambient: [1.0; 3],
            lights: Vec::new(),
            material: Material::default(),
            shading: Shading::Gouraud,
            two_sided: false,
        }
    }

    /// Checks the parameters are in range (shininess 1..=200, attenuation
    /// coefficients ≥ 0 and not all zero, finite colours and directions…).
    pub fn validate(&self) -> Result<(), String> {
        let fin = |v: Vec3, what: &str| {
            if math::is_finite(v) {
                Ok(())
            } else {
                Err(format!("{what} must be finite"))
            }
        };
        fin(self.global_ambient, "global ambient")?;
        let m = &self.material;
        fin(m.emission, "emission")?;
        if let Some(c) = m.specular_color {
            fin(c, "specular colour")?;
        }
        for (k, name) in [(m.ka, "ka"), (m.kd, "kd"), (m.ks, "ks")] {
            if !(k.is_finite() && k >= 0.0) {
                return Err(format!("{name} = {k} must be finite and ≥ 0"));
            }
        }
        if !(1.0..=200.0).contains(&m.shininess) {
            return Err(format!("shininess {} not in 1..=200", m.shininess));
        }
        let att_ok = |a: [f64; 3]| {
            a.iter().all(|c| c.is_finite() && *c >= 0.0) && a.iter().sum::<f64>() > 0.0
        };
        for (i, l) in self.lights.iter().enumerate() {
            fin(l.ambient, "light ambient")?;
            fin(l.diffuse, "light diffuse")?;
            fin(l.specular, "light specular")?;
            match l.kind {
                LightKind::Directional { to_light } => {
                    if math::try_normalize(to_light).is_none() {
                        return Err(format!("light {i}: direction must be non-zero and finite"));
                    }
                }
                LightKind::Point {
                    position,
                    attenuation,
                } => {
                    fin(position, "light position")?;
                    if !att_ok(attenuation) {
                        return Err(format!("light {i}: attenuation must be ≥ 0, not all zero"));
                    }
                }
                LightKind::Spot {
                    position,
                    direction,
                    cutoff_deg,
                    exponent,
                    attenuation,
                } => {
                    fin(position, "light position")?;
                    if math::try_normalize(direction).is_none() {
                        return Err(format!("light {i}: spot direction must be non-zero"));
                    }
                    if !(cutoff_deg > 0.0 && cutoff_deg <= 180.0) {
                        return Err(format!("light {i}: cutoff {cutoff_deg} not in (0, 180]"));
                    }
                    if !(exponent.is_finite() && exponent >= 0.0) {
                        return Err(format!("light {i}: spot exponent must be ≥ 0"));
                    }
                    if !att_ok(attenuation) {
                        return Err(format!("light {i}: attenuation must be ≥ 0, not all zero"));
                    }
                }
            }
        }
        Ok(())
    }

    /// Evaluates the reflection model (unclamped). `normal` need not be unit
    /// length; `to_viewer` must be a unit vector.
    pub fn shade(&self, p: Vec3, normal: Vec3, reflectance: Vec3, to_viewer: Vec3) -> Vec3 {
        let m = &self.material;
        let mut n = math::normalize_or_fallback(normal);
        if self.two_sided && math::dot(n, to_viewer) < 0.0 {
            n = math::scale(n, -1.0);
        }
        let ra = math::scale(reflectance, m.ka);
        let rd = math::scale(reflectance, m.kd);
        let re = math::scale(m.specular_color.unwrap_or(reflectance), m.ks);
        let mut out = math::add(m.emission, math::mul(self.global_ambient, ra));
        for l in &self.lights {
            let (s, att, spot) = match l.kind {
                LightKind::Directional { to_light } => {
                    (math::normalize_or_fallback(to_light), 1.0, 1.0)
                }
                LightKind::Point {
                    position,
                    attenuation,
                } => {
                    let (s, d) = to_local(position, p, n);
                    (s, attenuate(attenuation, d), 1.0)
                }
                LightKind::Spot {
                    position,
                    direction,
                    cutoff_deg,
                    exponent,
                    attenuation,
                } => {
                    let (s, d) = to_local(position, p, n);
                    let axis = math::normalize_or_fallback(direction);
                    let cos_b = -math::dot(s, axis);
                    let spot = if cos_b >= cutoff_deg.to_radians().cos() {
                        cos_b.max(0.0).powf(exponent)
                    } else {
                        0.0
                    };
                    (s, attenuate(attenuation, d), spot)
                }
            };
            let k = att * spot;
            if k.is_nan() || k <= 0.0 {
                continue;
            }
            let sm = math::dot(s, n);
            let diff = sm.max(0.0);
            let spec = if sm > 0.0 {
                match math::try_normalize(math::add(s, to_viewer)) {
                    Some(h) => math::dot(n, h).max(0.0).powf(m.shininess),
                    None => 0.0,
                }
            } else {
                0.0
            };
            let term = math::add(
                math::mul(l.ambient, ra),
                math::add(
                    math::scale(math::mul(l.diffuse, rd), diff),
                    math::scale(math::mul(l.specular, re), spec),
                ),
            );
            out = math::add(out, math::scale(term, k));
        }
        out
    }
}

/// (unit vector from p to the light, distance). A light exactly at the
/// surface shines along the normal.
fn to_local(light: Vec3, p: Vec3, n: Vec3) -> (Vec3, f64) {
    let d = math::sub(light, p);
    let dist = math::length(d);
    (math::try_normalize(d).unwrap_or(n), dist)
}

fn attenuate(a: [f64; 3], d: f64) -> f64 {
    let den = a[0] + a[1] * d + a[2] * d * d;
    if den > 0.0 && den.is_finite() {
        1.0 / den
    } else {
        0.0
    }
}

/// Clamps each channel to [0, 1] (NaN → 0).
pub fn clamp_color(c: Vec3) -> Vec3 {
    c.map(|v| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) })
}
