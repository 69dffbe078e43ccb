//! The reflection model against hand-computed values.

use scene::lighting::{clamp_color, Light, LightKind, Lighting, Material, Shading};

const Z: [f64; 3] = [0.0, 0.0, 1.0];

fn light(kind: LightKind, a: f64, d: f64, s: f64) -> Light {
    Light {
        kind,
        ambient: [a; 3],
        diffuse: [d; 3],
        specular: [s; 3],
    }
}

fn lighting(ia: f64, lights: Vec<Light>, shininess: f64) -> Lighting {
    Lighting {
        global_ambient: [ia; 3],
        lights,
        material: Material {
            shininess,
            ..Material::default()
        },
        shading: Shading::Gouraud,
        two_sided: false,
    }
}

fn close(a: [f64; 3], b: f64) {
    for c in a {
        assert!((c - b).abs() < 1e-12, "{a:?} vs {b}");
    }
}

/// Head-on directional light: s = m = v = H, so every dot product is 1.
/// I = Ia·C + (Ika·C + Ikd·C + Ike·C) = 0.2·0.5 + 0.1·0.5 + 0.8·0.5 + 0.5·0.5 = 0.8
#[test]
fn head_on_directional() {
    let l = lighting(
        0.2,
        vec![light(
            LightKind::Directional {
                to_light: [0.0, 0.0, 3.0],
            },
            0.1,
            0.8,
            0.5,
        )],
        10.0,
    );
    l.validate().unwrap();
    close(l.shade([0.0; 3], Z, [0.5; 3], Z), 0.8);
}

/// Light at 60° from the normal, viewer along the normal:
/// s·m = cos 60° = 0.5; H = (s+v)/|s+v| = (0.5, 0, √3/2), m·H = √3/2,
/// (m·H)² = 0.75. With C = 0.5, Ikd = 0.8, Ike = 0.5, f = 2:
/// I = 0.8·0.5·0.5 + 0.5·0.5·0.75 = 0.2 + 0.1875 = 0.3875.
#[test]
fn oblique_directional_blinn() {
    let s = [3f64.sqrt() / 2.0, 0.0, 0.5];
    let l = lighting(
        0.0,
        vec![light(LightKind::Directional { to_light: s }, 0.0, 0.8, 0.5)],
        2.0,
    );
    close(l.shade([0.0; 3], Z, [0.5; 3], Z), 0.3875);
}

/// Point light at distance 2 with (kc, kl, kq) = (1, 0.5, 0.25):
/// At = 1/(1 + 1 + 1) = 1/3; diffuse 0.9, C = 1, no specular → 0.3.
#[test]
fn point_light_attenuation() {
    let p = LightKind::Point {
        position: [0.0, 0.0, 2.0],
        attenuation: [1.0, 0.5, 0.25],
    };
    let l = lighting(0.0, vec![light(p, 0.0, 0.9, 0.0)], 1.0);
    close(l.shade([0.0; 3], Z, [1.0; 3], Z), 0.3);
    // Attenuation also scales the light's ambient term: 0.6·C/3 = 0.2.
    let l = lighting(0.0, vec![light(p, 0.6, 0.0, 0.0)], 1.0);
    close(l.shade([0.0; 3], Z, [1.0; 3], Z), 0.2);
}

/// Spot at (0,0,2) pointing down, cutoff 30°, ε = 2. A point at β = 20°
/// off axis: Sp = cos²20°, s·m = cos 20°, so I = cos³20° (diffuse 1, C = 1,
/// no attenuation). At β = 45° it is outside the cone: 0.
#[test]
fn spot_cone() {
    let spot = LightKind::Spot {
        position: [0.0, 0.0, 2.0],
        direction: [0.0, 0.0, -1.0],
        cutoff_deg: 30.0,
        exponent: 2.0,
        attenuation: [1.0, 0.0, 0.0],
    };
    let l = lighting(0.0, vec![light(spot, 0.0, 1.0, 0.0)], 1.0);
    let b = 20f64.to_radians();
    let p = [2.0 * b.tan(), 0.0, 0.0];
    close(l.shade(p, Z, [1.0; 3], Z), b.cos().powi(3));
    close(l.shade([2.0, 0.0, 0.0], Z, [1.0; 3], Z), 0.0);
    close(l.shade([0.0; 3], Z, [1.0; 3], Z), 1.0);
}

/// Negative terms clamp to zero: a light behind the surface gives neither
/// diffuse nor specular, only its ambient term (and emission adds as is).
#[test]
fn clamping_and_emission() {
    let l = Lighting {
        material: Material {
            emission: [0.1, 0.2, 0.3],
            shininess: 5.0,
            ..Material::default()
        },
        ..lighting(
            0.0,
            vec![light(
                LightKind::Directional {
                    to_light: [0.0, 0.0, -1.0],
                },
                0.25,
                1.0,
                1.0,
            )],
            5.0,
        )
    };
    let c = l.shade([0.0; 3], Z, [1.0; 3], Z);
    assert_eq!(c, [0.35, 0.45, 0.55]);
    // Two-sided lighting flips the normal to face the viewer.
    let l2 = Lighting {
        two_sided: true,
        ..l.clone()
    };
    let c2 = l2.shade([0.0; 3], [0.0, 0.0, -1.0], [1.0; 3], Z);
    assert_eq!(c2, c);
    // Output clamp.
    assert_eq!(clamp_color([-0.5, 1.5, f64::NAN]), [0.0, 1.0, 0.0]);
}

/// Several lights add; fixed specular colour and material factors apply
/// per channel: Ra = ka·C, Rd = kd·C, Re = ks·specular_color.
#[test]
fn several_lights_and_material_factors() {
    let l = Lighting {
        global_ambient: [0.5; 3],
        lights: vec![
            light(LightKind::Directional { to_light: Z }, 0.0, 1.0, 0.0),
            light(LightKind::Directional { to_light: Z }, 0.0, 0.0, 1.0),
        ],
        material: Material {
            emission: [0.0; 3],
            ka: 0.5,
            kd: 0.25,
            ks: 0.5,
            specular_color: Some([1.0, 0.0, 0.0]),
            shininess: 200.0,
        },
        shading: Shading::Phong,
        two_sided: false,
    };
    l.validate().unwrap();
    let c = l.shade([0.0; 3], Z, [0.4, 0.8, 0.0], Z);
    // R: 0.5·0.5·0.4 + 0.25·0.4 + 0.5·1 = 0.1 + 0.1 + 0.5 = 0.7
    // G: 0.5·0.5·0.8 + 0.25·0.8 + 0     = 0.2 + 0.2       = 0.4
    // B: 0
    let want = [0.7, 0.4, 0.0];
    for k in 0..3 {
        assert!((c[k] - want[k]).abs() < 1e-12, "{c:?}");
    }
}

#[test]
fn degenerate_inputs_stay_finite() {
    let p = LightKind::Point {
        position: [0.0; 3],
        attenuation: [1.0, 0.0, 0.0],
    };
    let l = lighting(0.1, vec![light(p, 0.1, 1.0, 1.0)], 20.0);
    // Light at the surface, zero normal, viewer opposite to the light.
    for (n, v) in [([0.0; 3], Z), (Z, [0.0, 0.0, -1.0])] {
        let c = l.shade([0.0; 3], n, [1.0; 3], v);
        assert!(c.iter().all(|x| x.is_finite()), "{c:?}");
    }
}

#[test]
fn validation_rejects_bad_parameters() {
    let ok = lighting(0.1, vec![], 20.0);
    assert!(ok.validate().is_ok());
    for f in [0.5, 201.0, f64::NAN] {
        assert!(lighting(0.1, vec![], f).validate().is_err(), "{f}");
    }
    let bad_att = LightKind::Point {
        position: [0.0; 3],
        attenuation: [0.0, 0.0, 0.0],
    };
    assert!(lighting(0.0, vec![light(bad_att, 0.0, 1.0, 0.0)], 1.0)
        .validate()
        .is_err());
    let bad_dir = LightKind::Directional { to_light: [0.0; 3] };
    assert!(lighting(0.0, vec![light(bad_dir, 0.0, 1.0, 0.0)], 1.0)
        .validate()
        .is_err());
    let bad_spot = LightKind::Spot {
        position: [0.0; 3],
        direction: Z,
        cutoff_deg: 0.0,
        exponent: 1.0,
        attenuation: [1.0, 0.0, 0.0],
    };
    assert!(lighting(0.0, vec![light(bad_spot, 0.0, 1.0, 0.0)], 1.0)
        .validate()
        .is_err());
}
