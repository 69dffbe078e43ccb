//! Reference renderer: exact images for small scenes, the Z-test and its
//! tie rule, shading modes, clipping, stats, PNG output.

mod common;

use scene::camera::{Camera, Projection, View};
use scene::lighting::{Lighting, Shading};
use scene::mesh::{Aabb, SliceSource, Triangle, Viewport};
use scene::render::{render, RenderOptions, Renderer};
use scene::Builtin;

/// A camera where world (x, y) maps to pixel (x, H − y): world units are
/// pixels, y up.
fn pixel_camera(w: u32, h: u32) -> Camera {
    let vp = Viewport {
        xmin: 0.0,
        xmax: w as f64,
        ymin: 0.0,
        ymax: h as f64,
        width: w,
        height: h,
    };
    let b = Aabb {
        min: [0.0, 0.0, -1.0],
        max: [w as f64, h as f64, 1.0],
    };
    Camera::with_viewport(&Projection::orthographic(View::Front), &vp, &b).unwrap()
}

fn flat_tri(p: [[f64; 2]; 3], z: f64, color: [f64; 3]) -> Triangle {
    Triangle {
        pos: p.map(|q| [q[0], q[1], z]),
        normal: [[0.0, 0.0, 1.0]; 3],
        color: [color; 3],
    }
}

fn mask(fb: &scene::Framebuffer) -> Vec<String> {
    (0..fb.height)
        .map(|y| {
            (0..fb.width)
                .map(|x| {
                    if fb.pixel(x, y).unwrap() == [0, 0, 0] {
                        '.'
                    } else {
                        '#'
                    }
                })
                .collect()
        })
        .collect()
}

#[test]
fn single_triangle_exact_pixels() {
    // World (0.5,7.5),(4.5,7.5),(0.5,3.5) in an 8×8 image = screen
    // (0.5,0.5),(4.5,0.5),(0.5,4.5): the 10 pixels i+j ≤ 3 (see raster.rs).
    let cam = pixel_camera(8, 8);
    let t = flat_tri([[0.5, 7.5], [4.5, 7.5], [0.5, 3.5]], 0.0, [1.0, 1.0, 1.0]);
    let (fb, st) = render(
        &mut SliceSource::new(&[t]),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    assert_eq!(
        mask(&fb),
        [
            "####....", "###.....", "##......", "#.......", "........", "........", "........",
            "........"
        ]
    );
    assert_eq!(
        (st.fragments, st.pixels_written, st.triangles_rasterized),
        (10, 10, 1)
    );
    assert_eq!(fb.pixel(0, 0), Some([255, 255, 255]));
}

#[test]
fn shared_edge_pixels_written_once() {
    let cam = pixel_camera(8, 8);
    let a = flat_tri([[0.5, 7.5], [4.5, 7.5], [0.5, 3.5]], 0.0, [1.0, 0.0, 0.0]);
    let b = flat_tri([[4.5, 7.5], [4.5, 3.5], [0.5, 3.5]], 0.0, [0.0, 1.0, 0.0]);
    let (fb, st) = render(
        &mut SliceSource::new(&[a, b]),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    assert_eq!(st.fragments, 16, "each pixel of the 4×4 block once");
    assert_eq!(st.pixels_written, 16);
    assert_eq!(fb.pixel(0, 3), Some([255, 0, 0]));
    assert_eq!(fb.pixel(1, 3), Some([0, 255, 0])); // on the diagonal: left edge of b
    assert_eq!(fb.pixel(3, 3), Some([0, 255, 0]));
    assert_eq!(fb.pixel(4, 0), Some([0, 0, 0]));
}

#[test]
fn fan_covers_each_pixel_once() {
    let mesh = Builtin::Fan.mesh();
    let cam = Camera::fit(
        &Projection::orthographic(View::Front),
        &mesh.bounds(),
        97,
        61,
        0.05,
    )
    .unwrap();
    let tris: Vec<_> = mesh.triangles().collect();
    let (_, st) = render(
        &mut SliceSource::new(&tris),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    assert_eq!(st.fragments, st.pixels_written, "no pixel tested twice");
}

#[test]
fn z_test_keeps_the_closer_triangle_in_any_order() {
    let mesh = Builtin::Overlap.mesh();
    let cam = Camera::fit(
        &Projection::orthographic(View::Front),
        &mesh.bounds(),
        64,
        64,
        0.05,
    )
    .unwrap();
    let tris: Vec<_> = mesh.triangles().collect();
    let probe = cam.project([0.0, -0.3, 0.0]).unwrap();
    let (px, py) = (probe[0] as u32, probe[1] as u32);
    for order in [[0, 1], [1, 0]] {
        let ts = [tris[order[0]], tris[order[1]]];
        let (fb, st) = render(
            &mut SliceSource::new(&ts),
            &cam,
            &Lighting::unlit(),
            RenderOptions::default(),
        )
        .unwrap();
        assert_eq!(
            fb.pixel(px, py),
            Some([26, 230, 26]),
            "green (z=+0.5) is closer; order {order:?}"
        );
        if order[0] == 0 {
            assert!(
                st.pixels_written < st.fragments,
                "red behind green is rejected"
            );
        } else {
            assert_eq!(st.pixels_written, st.fragments, "green overwrites red");
        }
        // Depth: larger = closer, in (0, 1].
        let d = fb.depth_at(px, py).unwrap();
        assert!(d > 0.5 && d <= 1.0, "{d}");
    }
    // The side view sees the triangles edge-on; the plan view from +y.
    let cam = Camera::fit(
        &Projection::orthographic(View::Plan),
        &mesh.bounds(),
        64,
        64,
        0.05,
    )
    .unwrap();
    let (_, st) = render(
        &mut SliceSource::new(&tris),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    assert_eq!(st.triangles_degenerate, 2);
}

#[test]
fn depth_ties_first_drawn_wins() {
    let cam = pixel_camera(8, 8);
    let a = flat_tri([[0.0, 8.0], [8.0, 8.0], [0.0, 0.0]], 0.0, [1.0, 0.0, 0.0]);
    let b = flat_tri([[0.0, 8.0], [8.0, 8.0], [0.0, 0.0]], 0.0, [0.0, 0.0, 1.0]);
    let (fb, st) = render(
        &mut SliceSource::new(&[a, b]),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    assert_eq!(fb.pixel(1, 1), Some([255, 0, 0]));
    assert_eq!(st.pixels_written * 2, st.fragments);
}

#[test]
fn gouraud_interpolates_linearly() {
    // Colour ramps 0 → 1 in x across a 10-wide square: pixel centre i+0.5
    // gets (i+0.5)/10, quantised with floor(c·255+0.5).
    let cam = pixel_camera(10, 2);
    let mk = |p: [[f64; 2]; 3]| Triangle {
        pos: p.map(|q| [q[0], q[1], 0.0]),
        normal: [[0.0, 0.0, 1.0]; 3],
        color: p.map(|q| [q[0] / 10.0, 0.0, 0.0]),
    };
    let t = [
        mk([[0.0, 0.0], [10.0, 0.0], [10.0, 2.0]]),
        mk([[0.0, 0.0], [10.0, 2.0], [0.0, 2.0]]),
    ];
    let (fb, _) = render(
        &mut SliceSource::new(&t),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    for i in 0..10 {
        let want = (((i as f64 + 0.5) / 10.0) * 255.0 + 0.5).floor() as u8;
        assert_eq!(fb.pixel(i, 0).unwrap()[0], want, "pixel {i}");
        assert_eq!(fb.pixel(i, 1).unwrap()[0], want);
    }
}

#[test]
fn shading_modes_and_projections_render_the_ball() {
    let mesh = Builtin::Icosphere(2).mesh();
    let tris: Vec<_> = mesh.triangles().collect();
    let projections = [
        Projection::orthographic(View::Front),
        Projection::orthographic(View::Side),
        Projection::orthographic(View::Plan),
        Projection::cavalier(View::Front),
        Projection::cabinet(View::Side),
        Projection::oblique_alpha(View::Front, 60.0, 30.0),
        Projection::perspective(View::Front, 40.0),
        Projection::perspective(View::Plan, 90.0),
    ];
    for proj in projections {
        let cam = Camera::fit(&proj, &mesh.bounds(), 96, 64, 0.05).unwrap();
        let mut counts = Vec::new();
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            let mut l = Lighting::default_for(&cam);
            l.shading = shading;
            let (fb, st) = render(
                &mut SliceSource::new(&tris),
                &cam,
                &l,
                RenderOptions::default(),
            )
            .unwrap();
            // The centre pixel is lit and the corners are background.
            let c = fb.pixel(48, 32).unwrap();
            assert!(c[0] > 100, "{proj:?} {shading:?}: centre {c:?}");
            assert_eq!(fb.pixel(0, 0), Some([0, 0, 0]));
            counts.push((st.fragments, st.pixels_written));
            assert!(fb.depth.iter().all(|d| (0.0..=1.0).contains(d)));
        }
        // Coverage does not depend on the shading mode.
        assert!(counts.windows(2).all(|w| w[0] == w[1]), "{proj:?}");
    }
}

#[test]
fn backface_culling_halves_a_closed_mesh() {
    let mesh = Builtin::Icosphere(3).mesh();
    let tris: Vec<_> = mesh.triangles().collect();
    let cam = Camera::fit(
        &Projection::orthographic(View::Front),
        &mesh.bounds(),
        128,
        128,
        0.05,
    )
    .unwrap();
    let l = Lighting::default_for(&cam);
    let opts = RenderOptions {
        cull_backfaces: true,
        ..RenderOptions::default()
    };
    let (fb1, s1) = render(&mut SliceSource::new(&tris), &cam, &l, opts).unwrap();
    let (fb2, s2) = render(
        &mut SliceSource::new(&tris),
        &cam,
        &l,
        RenderOptions::default(),
    )
    .unwrap();
    assert!(
        s1.triangles_culled > 500 && s1.triangles_culled < 780,
        "{}",
        s1.triangles_culled
    );
    assert_eq!(
        fb1.color, fb2.color,
        "culling back faces of a closed mesh changes nothing"
    );
    assert_eq!(s1.pixels_written, s1.fragments);
    assert!(s2.fragments > s1.fragments);
}

#[test]
fn perspective_near_plane_clipping() {
    // A floor crossing the eye plane: near-clipped pieces drawn, nothing NaN.
    let eye = [0.0, 1.0, 5.0];
    let cam = Camera::look_at(
        eye,
        [0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        60.0,
        64,
        48,
        0.5,
        50.0,
    )
    .unwrap();
    let floor = [
        flat_tri([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0]], 0.0, [1.0; 3]),
        flat_tri([[-10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]], 0.0, [1.0; 3]),
    ]
    .map(|mut t| {
        for p in &mut t.pos {
            *p = [p[0], 0.0, p[1]]; // y = 0 plane, z from −10 to 10 (behind the eye at z=5 too)
        }
        t.normal = [[0.0, 1.0, 0.0]; 3];
        t
    });
    let behind = flat_tri([[-1.0, -1.0], [1.0, -1.0], [0.0, 1.0]], 9.0, [1.0; 3]);
    let tris = [floor[0], floor[1], behind];
    let (fb, st) = render(
        &mut SliceSource::new(&tris),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    assert_eq!(st.triangles_behind, 1);
    assert_eq!(st.triangles_near_clipped, 2);
    assert!(st.pixels_written > 0);
    assert_eq!(
        fb.pixel(32, 47),
        Some([255, 255, 255]),
        "floor fills the bottom row"
    );
    assert_eq!(fb.pixel(32, 0), Some([0, 0, 0]), "sky");
}

#[test]
fn hostile_triangles_are_counted_not_drawn() {
    let cam = pixel_camera(8, 8);
    let mut nan = flat_tri([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 0.0, [1.0; 3]);
    nan.pos[1][0] = f64::NAN;
    let huge = flat_tri([[0.0, 0.0], [1e300, 0.0], [0.0, 1e300]], 0.0, [1.0; 3]);
    let off = flat_tri(
        [[100.0, 100.0], [101.0, 100.0], [100.0, 101.0]],
        0.0,
        [1.0; 3],
    );
    let (_, st) = render(
        &mut SliceSource::new(&[nan, huge, off]),
        &cam,
        &Lighting::unlit(),
        RenderOptions::default(),
    )
    .unwrap();
    assert_eq!(st.triangles_in, 3);
    assert_eq!(st.triangles_rejected, 2);
    assert_eq!(st.triangles_offscreen, 1);
    assert_eq!(st.fragments, 0);
}

#[test]
fn batches_and_invalid_options() {
    let mesh = Builtin::Icosphere(2).mesh();
    let tris: Vec<_> = mesh.triangles().collect();
    let cam = Camera::fit(
        &Projection::orthographic(View::Front),
        &mesh.bounds(),
        32,
        32,
        0.05,
    )
    .unwrap();
    let l = Lighting::default_for(&cam);
    let (_, st) = render(
        &mut SliceSource::new(&tris),
        &cam,
        &l,
        RenderOptions {
            batch: 7,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(st.batches, 46); // ceil(320 / 7)
    assert_eq!(st.triangles_in, 320);
    for bad in [
        RenderOptions {
            batch: 0,
            ..Default::default()
        },
        RenderOptions {
            subpixel_bits: 0,
            ..Default::default()
        },
        RenderOptions {
            subpixel_bits: 17,
            ..Default::default()
        },
    ] {
        assert_eq!(
            Renderer::new(&cam, &l, bad).err().unwrap().code(),
            "invalid_parameter"
        );
    }
    let mut l2 = l.clone();
    l2.material.shininess = 500.0;
    assert!(Renderer::new(&cam, &l2, RenderOptions::default()).is_err());
}

#[test]
fn png_output_decodes() {
    let dir = common::scratch("png");
    let out = scene::render_scene(
        "builtin:cube",
        &scene::RenderSettings {
            projection: Projection::cavalier(View::Front),
            size: Some((40, 30)),
            ..Default::default()
        },
    )
    .unwrap();
    let path = dir.join("cube.png");
    out.framebuffer.write_png(&path).unwrap();
    let dec = png::Decoder::new(std::fs::File::open(&path).unwrap());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (40, 30));
    assert_eq!(&buf[..info.buffer_size()], &out.framebuffer.color[..]);
    assert_eq!(
        out.framebuffer
            .write_png(&dir.join("no/such/dir.png"))
            .unwrap_err()
            .code(),
        "io"
    );
}
