//! The camera and light options shared by `render`, `stats` and `accuracy` (one clap group,
//! flattened into each), turned into the kernel front end's options. With none given, the
//! front end is exactly the default one (same camera, same light, same images).

use super::CliError;
use kernels::render::FrontOptions;
use scene::{LookAt, Projection, ViewLight};

#[derive(clap::Args, Debug, Clone)]
#[command(next_help_heading = "Camera and light (docs/scene.md)")]
pub struct SceneOpts {
    /// Projection: front|side|plan, cavalier[:VIEW], cabinet[:VIEW], oblique:L1:ANGLE[:VIEW],
    /// perspective[:FOV[:VIEW]]; fitted to the scene's bounds
    #[arg(long, default_value = "front")]
    projection: String,

    /// A perspective eye at EYE looking at TARGET (each x,y,z in world units), UP upward
    /// (default 0,1,0); instead of --projection
    #[arg(long, value_name = "EYE:TARGET[:UP]", value_parser = parse_look_at, allow_hyphen_values = true,
          conflicts_with = "projection")]
    look_at: Option<LookAt>,

    /// Turn the scene about its centre by X, then Y, then Z degrees before viewing it
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_rotate, allow_hyphen_values = true)]
    rotate: Option<[f64; 3]>,

    /// Vertical field of view in degrees, in (0, 180), of --look-at (default 40) or of a
    /// perspective projection
    #[arg(long, value_name = "DEG", value_parser = parse_fov)]
    fov: Option<f64>,

    /// Free border around the fitted scene, a fraction of its extent in [0, 10)
    #[arg(long, value_name = "M", value_parser = parse_margin)]
    margin: Option<f64>,

    /// A white directional light towards DIR = right,up,toward-viewer (kept on screen
    /// whatever the view), diffuse INTENSITY (default 0.8) and specular 0.375·INTENSITY;
    /// repeat for more lights, `none` for none. Replaces the default light, which is
    /// `-0.5,0.5,1:0.8` (upper left, in front) with --ambient 0.1
    #[arg(long, value_name = "DIR[:INTENSITY]", value_parser = parse_light, allow_hyphen_values = true)]
    light: Vec<Option<ViewLight>>,

    /// Global ambient light, ≥ 0 (default 0.1)
    #[arg(long, value_name = "A", value_parser = parse_ambient)]
    ambient: Option<f64>,

    /// Background colour: R,G,B (0..=255 each) or #RRGGBB (default black)
    #[arg(long, value_name = "RGB", value_parser = parse_rgb)]
    background: Option<[u8; 3]>,

    /// Skip triangles that wind clockwise as seen by the viewer
    #[arg(long)]
    cull_backfaces: bool,

    /// Light back faces too (normals turned towards the viewer)
    #[arg(long)]
    two_sided: bool,

    /// Show a .tri file's window at a --size of another aspect ratio without stretching it
    /// (widened or heightened about its centre)
    #[arg(long)]
    fit: bool,
}

impl SceneOpts {
    /// The front end's camera, light and background from these options.
    pub fn apply(&self, front: &mut FrontOptions) -> Result<(), CliError> {
        let mut projection =
            Projection::parse(&self.projection).map_err(|e| CliError::Usage(e.to_string()))?;
        let view = &mut front.view;
        match (self.look_at, self.fov) {
            (Some(la), fov) => {
                if self.margin.is_some() {
                    return Err(CliError::Usage(
                        "--margin fits a projection to the scene; --look-at places the eye \
                         itself"
                            .into(),
                    ));
                }
                view.look_at = Some(LookAt {
                    fov_y_deg: fov.unwrap_or(la.fov_y_deg),
                    ..la
                });
            }
            (None, Some(fov)) => match &mut projection {
                Projection::Perspective { fov_y_deg, .. } => *fov_y_deg = fov,
                _ => {
                    return Err(CliError::Usage(format!(
                        "--fov {fov}: the projection '{}' is parallel; --fov sets the field \
                         of view of --look-at or --projection perspective[:FOV[:VIEW]]",
                        self.projection
                    )))
                }
            },
            (None, None) => {}
        }
        front.projection = projection;
        view.rotate_deg = self.rotate;
        if !self.light.is_empty() {
            view.lights = Some(self.light.iter().flatten().copied().collect());
        }
        view.ambient = self.ambient;
        view.two_sided = self.two_sided;
        view.keep_aspect = self.fit;
        if let Some(m) = self.margin {
            front.margin = m;
        }
        if let Some(b) = self.background {
            front.background = b;
        }
        front.cull_backfaces = self.cull_backfaces;
        Ok(())
    }
}

/// A finite number, naming what it is in the error.
fn number(t: &str, what: &str) -> Result<f64, String> {
    t.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{what} '{t}' is not a finite number"))
}

/// `x,y,z`.
fn vec3(t: &str, what: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = t.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("{what} '{t}' must be three numbers x,y,z"));
    }
    let mut v = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        v[k] = number(p, what)?;
    }
    Ok(v)
}

fn parse_look_at(s: &str) -> Result<LookAt, String> {
    let parts: Vec<&str> = s.split(':').collect();
    if !(2..=3).contains(&parts.len()) {
        return Err(format!(
            "expected EYE:TARGET[:UP] (each x,y,z, e.g. 0,0,5:0,0,0), found '{s}'"
        ));
    }
    let up = match parts.get(2) {
        Some(u) => vec3(u, "UP")?,
        None => [0.0, 1.0, 0.0],
    };
    Ok(LookAt {
        eye: vec3(parts[0], "EYE")?,
        target: vec3(parts[1], "TARGET")?,
        up,
        fov_y_deg: 40.0,
    })
}

fn parse_rotate(s: &str) -> Result<[f64; 3], String> {
    vec3(s, "rotation")
}

fn parse_fov(s: &str) -> Result<f64, String> {
    let v = number(s, "field of view")?;
    if v > 0.0 && v < 180.0 {
        Ok(v)
    } else {
        Err(format!("field of view {v} must be in (0, 180) degrees"))
    }
}

fn parse_margin(s: &str) -> Result<f64, String> {
    let v = number(s, "margin")?;
    if (0.0..10.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("margin {v} must be in [0, 10)"))
    }
}

fn parse_ambient(s: &str) -> Result<f64, String> {
    let v = number(s, "ambient")?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("ambient {v} must be ≥ 0"))
    }
}

/// `DIR[:INTENSITY]`, or `none` (no light).
fn parse_light(s: &str) -> Result<Option<ViewLight>, String> {
    if s == "none" {
        return Ok(None);
    }
    let (dir, intensity) = match s.split_once(':') {
        Some((d, i)) => (d, number(i, "intensity")?),
        None => (s, ViewLight::DEFAULT.diffuse),
    };
    let to_light = vec3(dir, "light direction")?;
    if to_light == [0.0; 3] {
        return Err("light direction 0,0,0 has no direction".into());
    }
    if intensity < 0.0 {
        return Err(format!("intensity {intensity} must be ≥ 0"));
    }
    Ok(Some(ViewLight::new(to_light, intensity)))
}

/// `R,G,B` (0..=255 each) or `#RRGGBB`.
pub fn parse_rgb(s: &str) -> Result<[u8; 3], String> {
    let bad = || format!("expected R,G,B (0..=255 each) or #RRGGBB, found '{s}'");
    if let Some(hex) = s.strip_prefix('#') {
        if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
            return Err(bad());
        }
        let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).map_err(|_| bad());
        return Ok([byte(0)?, byte(2)?, byte(4)?]);
    }
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut c = [0u8; 3];
    for (k, p) in parts.iter().enumerate() {
        c[k] = p.trim().parse::<u8>().map_err(|_| bad())?;
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_and_name_their_range() {
        assert_eq!(parse_rgb("#102030"), Ok([16, 32, 48]));
        assert_eq!(parse_rgb("1,2,255"), Ok([1, 2, 255]));
        assert!(parse_rgb("1,2,256").is_err());
        let la = parse_look_at("0,0,5:0,0,0").unwrap();
        assert_eq!((la.eye, la.up), ([0.0, 0.0, 5.0], [0.0, 1.0, 0.0]));
        assert!(parse_fov("180").unwrap_err().contains("(0, 180)"));
        assert_eq!(parse_light("none"), Ok(None));
        assert_eq!(
            parse_light("-0.5,0.5,1").unwrap(),
            Some(ViewLight::DEFAULT),
            "the default light's own spelling is the default light"
        );
    }
}
