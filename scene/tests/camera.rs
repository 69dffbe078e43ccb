//! Cameras: view conventions, depth direction, oblique shear, viewport fit.

use scene::camera::{Camera, Projection, View};
use scene::mesh::{Aabb, Viewport};

fn unit() -> Aabb {
    Aabb {
        min: [-1.0; 3],
        max: [1.0; 3],
    }
}

fn close(a: [f64; 3], b: [f64; 3]) {
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() < 1e-9, "{a:?} vs {b:?}");
    }
}

#[test]
fn views_and_depth_direction() {
    // Front: +x right, +y up (screen y down), +z closer.
    let c = Camera::fit(
        &Projection::orthographic(View::Front),
        &unit(),
        100,
        100,
        0.0,
    )
    .unwrap();
    let o = c.project([0.0; 3]).unwrap();
    close(o, [50.0, 50.0, 0.5]);
    assert!(c.project([1.0, 0.0, 0.0]).unwrap()[0] > 50.0);
    assert!(c.project([0.0, 1.0, 0.0]).unwrap()[1] < 50.0);
    assert!(c.project([0.0, 0.0, 1.0]).unwrap()[2] > 0.5);
    // Depth limits: 5 % beyond the box, so the box spans [1/22, 21/22].
    close(c.project([1.0, 1.0, 1.0]).unwrap(), [100.0, 0.0, 2.1 / 2.2]);
    // Side: viewer at +x, screen right = −z.
    let c = Camera::fit(
        &Projection::orthographic(View::Side),
        &unit(),
        100,
        100,
        0.0,
    )
    .unwrap();
    assert!(c.project([0.0, 0.0, -1.0]).unwrap()[0] > 50.0);
    assert!(c.project([1.0, 0.0, 0.0]).unwrap()[2] > 0.5);
    // Plan: viewer at +y, screen up = −z.
    let c = Camera::fit(
        &Projection::orthographic(View::Plan),
        &unit(),
        100,
        100,
        0.0,
    )
    .unwrap();
    assert!(c.project([0.0, 0.0, -1.0]).unwrap()[1] < 50.0);
    assert!(c.project([0.0, 1.0, 0.0]).unwrap()[2] > 0.5);
    assert_eq!(c.to_viewer([5.0, 5.0, 5.0]), [0.0, 1.0, 0.0]);
}

#[test]
fn oblique_shear() {
    // Cavalier, 45°: a point 1 unit further back moves (cos45, sin45)·1
    // in world units (up-right on screen).
    let cav = Camera::fit(&Projection::cavalier(View::Front), &unit(), 200, 200, 0.0).unwrap();
    let a = cav.project([0.0, 0.0, 0.0]).unwrap();
    let b = cav.project([0.0, 0.0, -1.0]).unwrap();
    let s = cav.project([1.0, 0.0, 0.0]).unwrap()[0] - a[0]; // pixels per unit
    let h = 45f64.to_radians();
    close(
        [b[0] - a[0], b[1] - a[1], 0.0],
        [s * h.cos(), -s * h.sin(), 0.0],
    );
    // Cabinet halves the receding length; α = 90° is orthographic.
    let cab = Camera::fit(&Projection::cabinet(View::Front), &unit(), 200, 200, 0.0).unwrap();
    let a = cab.project([0.0; 3]).unwrap();
    let b = cab.project([0.0, 0.0, -1.0]).unwrap();
    let s = cab.project([1.0, 0.0, 0.0]).unwrap()[0] - a[0];
    assert!(((b[0] - a[0]) - 0.5 * s * h.cos()).abs() < 1e-9);
    match Projection::oblique_alpha(View::Front, 90.0, 45.0) {
        Projection::Oblique { l1, .. } => assert!(l1.abs() < 1e-15),
        _ => unreachable!(),
    }
    // Points along a projector share a pixel; the viewer vector is that projector.
    let v = cav.to_viewer([0.0; 3]);
    let p = cav.project([0.3, 0.2, 0.1]).unwrap();
    let q = cav
        .project([0.3 + 0.5 * v[0], 0.2 + 0.5 * v[1], 0.1 + 0.5 * v[2]])
        .unwrap();
    assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9 && q[2] > p[2]);
}

#[test]
fn perspective_depth_and_fit() {
    let c = Camera::fit(
        &Projection::perspective(View::Front, 40.0),
        &unit(),
        100,
        50,
        0.0,
    )
    .unwrap();
    let near = c.project([0.0, 0.0, 1.0]).unwrap();
    let far = c.project([0.0, 0.0, -1.0]).unwrap();
    assert!(near[2] > far[2] && near[2] <= 1.0 && far[2] >= 0.0);
    close([near[0], near[1], 0.0], [50.0, 25.0, 0.0]);
    // The bounding sphere fits the smaller side.
    let r = 3f64.sqrt();
    let top = c.project([0.0, r, 0.0]).unwrap();
    assert!(top[1] >= 0.0 && top[1] < 5.0, "{top:?}");
    // Behind the eye: no projection.
    let (_, _, toward) = c.basis();
    assert!(c
        .project([toward[0] * 100.0, toward[1] * 100.0, toward[2] * 100.0])
        .is_none());
}

#[test]
fn viewport_window() {
    let vp = Viewport {
        xmin: -512.732,
        xmax: 512.732,
        ymin: -350.0,
        ymax: 350.0,
        width: 1024,
        height: 699,
    };
    let b = Aabb {
        min: [-500.0, -300.0, -10.0],
        max: [500.0, 300.0, 10.0],
    };
    let c = Camera::for_scene(
        &Projection::orthographic(View::Front),
        &b,
        Some(&vp),
        None,
        0.05,
    )
    .unwrap();
    close(c.project([-512.732, 350.0, 0.0]).unwrap(), [0.0, 0.0, 0.5]);
    close(
        c.project([512.732, -350.0, 0.0]).unwrap(),
        [1024.0, 699.0, 0.5],
    );
    // A size override rescales the same window.
    let c = Camera::for_scene(
        &Projection::orthographic(View::Front),
        &b,
        Some(&vp),
        Some((512, 350)),
        0.05,
    )
    .unwrap();
    close(
        c.project([512.732, -350.0, 0.0]).unwrap(),
        [512.0, 350.0, 0.5],
    );
    // Other projections fit at the viewport's size.
    let c = Camera::for_scene(
        &Projection::cavalier(View::Front),
        &b,
        Some(&vp),
        None,
        0.05,
    )
    .unwrap();
    assert_eq!((c.width(), c.height()), (1024, 699));
    // Viewport::fit keeps square pixels.
    let f = Viewport::fit(&b, 1000, None, 0.0);
    assert_eq!((f.width, f.height), (1000, 600));
    let f = Viewport::fit(&b, 1000, Some(1000), 0.0);
    assert!(((f.xmax - f.xmin) - (f.ymax - f.ymin)).abs() < 1e-9);
}

#[test]
fn degenerate_bounds_and_bad_parameters() {
    // A flat or empty scene still gives a usable camera.
    let flat = Aabb {
        min: [0.0, 0.0, 0.0],
        max: [1.0, 1.0, 0.0],
    };
    for p in [
        Projection::orthographic(View::Front),
        Projection::orthographic(View::Side),
        Projection::perspective(View::Front, 30.0),
    ] {
        let c = Camera::fit(&p, &flat, 64, 64, 0.05).unwrap();
        assert!(c
            .project([0.5, 0.5, 0.0])
            .unwrap()
            .iter()
            .all(|v| v.is_finite()));
        Camera::fit(&p, &Aabb::EMPTY, 64, 64, 0.05).unwrap();
    }
    let p = Projection::orthographic(View::Front);
    assert_eq!(
        Camera::fit(&p, &flat, 0, 64, 0.0).unwrap_err().code(),
        "invalid_parameter"
    );
    assert!(Camera::fit(&p, &flat, 100_000, 64, 0.0).is_err());
    assert!(Camera::fit(&p, &flat, 64, 64, f64::NAN).is_err());
    assert!(Camera::fit(
        &Projection::perspective(View::Front, 180.0),
        &flat,
        64,
        64,
        0.0
    )
    .is_err());
    let huge = Aabb {
        min: [-1e308; 3],
        max: [1e308; 3],
    };
    assert!(
        Camera::fit(&p, &huge, 64, 64, 0.0).is_err(),
        "overflow is an error, not NaN"
    );
    assert!(Camera::look_at([0.0; 3], [0.0; 3], [0.0, 1.0, 0.0], 40.0, 8, 8, 0.1, 10.0).is_err());
    assert!(Camera::look_at(
        [0.0, 0.0, 1.0],
        [0.0; 3],
        [0.0, 0.0, 1.0],
        40.0,
        8,
        8,
        0.1,
        10.0
    )
    .is_err());
}

#[test]
fn projection_specs() {
    assert_eq!(
        Projection::parse("front").unwrap(),
        Projection::orthographic(View::Front)
    );
    assert_eq!(
        Projection::parse("plan").unwrap(),
        Projection::orthographic(View::Plan)
    );
    assert_eq!(
        Projection::parse("cavalier:side").unwrap(),
        Projection::cavalier(View::Side)
    );
    assert_eq!(
        Projection::parse("cabinet").unwrap(),
        Projection::cabinet(View::Front)
    );
    assert_eq!(
        Projection::parse("oblique:0.75:30:plan").unwrap(),
        Projection::Oblique {
            view: View::Plan,
            l1: 0.75,
            angle_deg: 30.0
        }
    );
    assert_eq!(
        Projection::parse("perspective").unwrap(),
        Projection::perspective(View::Front, 40.0)
    );
    assert_eq!(
        Projection::parse("perspective:60:side").unwrap(),
        Projection::perspective(View::Side, 60.0)
    );
    for bad in [
        "fish",
        "oblique:1",
        "oblique:-1:45",
        "perspective:0",
        "perspective:nan",
        "cavalier:back",
        "front:x",
    ] {
        assert!(Projection::parse(bad).is_err(), "{bad}");
    }
}
