//! Built-in scenes, addressable as `builtin:NAME` wherever a scene file is accepted
//! (`icosphere:N`, `icostream:N`, `cube`, `triangle`, `overlap`, `fan`: docs/scene.md,
//! "Scene specs"). They need no files, so tests, benchmarks and the hardware testbench agree
//! on exact geometry. All faces wind counter-clockwise seen from outside.

use crate::error::{ErrorKind, Result, SceneError};
use crate::math::{self, Vec3};
use crate::mesh::{Mesh, DEFAULT_COLOR};
use serde::Serialize;
use std::collections::HashMap;

/// Highest icosphere level accepted (level 8: 1,310,720 faces).
pub const MAX_ICOSPHERE_LEVEL: u32 = 8;

/// A built-in scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Builtin {
    Icosphere(u32),
    Cube,
    Triangle,
    Overlap,
    Fan,
    /// N triangles streamed by [`IcoStream`].
    IcoStream(u64),
}

/// Names accepted after `builtin:` (for help texts).
pub const BUILTIN_NAMES: &[&str] = &[
    "icosphere:N",
    "icostream:N",
    "cube",
    "triangle",
    "overlap",
    "fan",
];

/// Most triangles of `builtin:icostream:N`.
pub const MAX_ICOSTREAM: u64 = 1 << 32;

impl Builtin {
    /// Parses `builtin:NAME[:ARG]` (the `builtin:` prefix is optional).
    pub fn parse(spec: &str) -> Result<Builtin> {
        let body = spec.strip_prefix("builtin:").unwrap_or(spec);
        let err = |msg: String| SceneError::general(spec, ErrorKind::UnknownSpec(msg));
        let mut parts = body.split(':');
        let name = parts.next().unwrap_or("");
        let arg = parts.next();
        if parts.next().is_some() {
            return Err(err(format!("too many `:` in `{spec}`")));
        }
        let no_arg = |b: Builtin| match arg {
            None => Ok(b),
            Some(a) => Err(err(format!(
                "`builtin:{name}` takes no argument (got `{a}`)"
            ))),
        };
        match name {
            "icosphere" => {
                let level = match arg {
                    None => 2,
                    Some(a) => a.parse::<u32>().map_err(|_| {
                        err(format!(
                            "icosphere level `{a}` is not a non-negative integer"
                        ))
                    })?,
                };
                if level > MAX_ICOSPHERE_LEVEL {
                    return Err(err(format!(
                        "icosphere level {level} too large (0..={MAX_ICOSPHERE_LEVEL})"
                    )));
                }
                Ok(Builtin::Icosphere(level))
            }
            "icostream" => {
                let n = arg
                    .and_then(|a| a.parse::<u64>().ok())
                    .filter(|n| (1..=MAX_ICOSTREAM).contains(n))
                    .ok_or_else(|| {
                        err(format!(
                            "`builtin:icostream:N` needs a triangle count N in 1..={MAX_ICOSTREAM}"
                        ))
                    })?;
                Ok(Builtin::IcoStream(n))
            }
            "cube" => no_arg(Builtin::Cube),
            "triangle" => no_arg(Builtin::Triangle),
            "overlap" => no_arg(Builtin::Overlap),
            "fan" => no_arg(Builtin::Fan),
            _ => Err(err(format!(
                "unknown built-in scene `{name}`; known: {}",
                BUILTIN_NAMES
                    .iter()
                    .map(|n| format!("builtin:{n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    /// The canonical spec string, e.g. `builtin:icosphere:2`.
    pub fn spec(&self) -> String {
        match self {
            Builtin::Icosphere(n) => format!("builtin:icosphere:{n}"),
            Builtin::Cube => "builtin:cube".into(),
            Builtin::Triangle => "builtin:triangle".into(),
            Builtin::Overlap => "builtin:overlap".into(),
            Builtin::Fan => "builtin:fan".into(),
            Builtin::IcoStream(n) => format!("builtin:icostream:{n}"),
        }
    }

    /// Builds the mesh (`icostream` materialised: stream it with [`IcoStream`] instead).
    pub fn mesh(&self) -> Mesh {
        match *self {
            Builtin::IcoStream(n) => {
                let mut s = IcoStream::new(n);
                let (mut positions, mut faces) = (Vec::new(), Vec::new());
                while let Some(t) = s.next_triangle() {
                    let k = positions.len() as u32;
                    positions.extend_from_slice(&t.pos);
                    faces.push([k, k + 1, k + 2]);
                }
                let n = positions.len();
                Mesh {
                    normals: positions.clone(),
                    positions,
                    colors: vec![DEFAULT_COLOR; n],
                    faces,
                    viewport: None,
                    normals_computed: false,
                    colors_defaulted: true,
                }
            }
            Builtin::Icosphere(n) => icosphere(n),
            Builtin::Cube => cube(),
            Builtin::Triangle => flat(
                vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]],
                vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                vec![[0, 1, 2]],
            ),
            Builtin::Overlap => {
                let (g, r) = ([0.1, 0.9, 0.1], [0.9, 0.1, 0.1]);
                flat(
                    vec![
                        [-0.6, -0.8, 0.5],
                        [1.0, -0.8, 0.5],
                        [0.2, 1.0, 0.5],
                        [-1.0, -1.0, -0.5],
                        [0.6, -1.0, -0.5],
                        [-0.2, 0.8, -0.5],
                    ],
                    vec![g, g, g, r, r, r],
                    vec![[0, 1, 2], [3, 4, 5]],
                )
            }
            Builtin::Fan => {
                let n = 12u32;
                let mut pos = vec![[0.0, 0.0, 0.0]];
                let mut col = vec![[1.0, 1.0, 1.0]];
                for i in 0..n {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    pos.push([a.cos(), a.sin(), 0.0]);
                    col.push(hue(i as f64 / n as f64));
                }
                let faces = (0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect();
                flat(pos, col, faces)
            }
        }
    }
}

fn flat(positions: Vec<Vec3>, colors: Vec<Vec3>, faces: Vec<[u32; 3]>) -> Mesh {
    let n = positions.len();
    Mesh {
        positions,
        normals: vec![[0.0, 0.0, 1.0]; n],
        colors,
        faces,
        viewport: None,
        normals_computed: false,
        colors_defaulted: false,
    }
}

/// Fully saturated colour for hue `h` in 0..1.
fn hue(h: f64) -> Vec3 {
    let h6 = h.rem_euclid(1.0) * 6.0;
    let x = 1.0 - (h6 % 2.0 - 1.0).abs();
    match h6 as u32 {
        0 => [1.0, x, 0.0],
        1 => [x, 1.0, 0.0],
        2 => [0.0, 1.0, x],
        3 => [0.0, x, 1.0],
        4 => [x, 0.0, 1.0],
        _ => [1.0, 0.0, x],
    }
}

/// The icosahedron's vertices (on the unit sphere) and faces.
fn icosahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let pos = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| math::normalize_or_fallback(p))
    .collect();
    let faces = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (pos, faces)
}

/// The faces of an icosphere generated depth first, one at a time, in the order of
/// [`icosphere`] (face i of a level splits into faces 4i..4i+3 of the next); memory is
/// O(level), whatever the count.
pub struct IcoStream {
    base: (Vec<Vec3>, Vec<[u32; 3]>),
    level: u32,
    next_base: usize,
    /// Pending triangles and their level, the next one on top.
    stack: Vec<([Vec3; 3], u32)>,
    remaining: u64,
}

impl IcoStream {
    /// The first `n` faces of the lowest-level icosphere with at least `n` faces.
    pub fn new(n: u64) -> IcoStream {
        let mut level = 0;
        while 20u64 << (2 * level) < n {
            level += 1;
        }
        IcoStream {
            base: icosahedron(),
            level,
            next_base: 0,
            stack: Vec::with_capacity(4 * level as usize + 4),
            remaining: n,
        }
    }

    /// Subdivision level of the sphere.
    pub fn level(&self) -> u32 {
        self.level
    }

    pub fn next_triangle(&mut self) -> Option<crate::mesh::Triangle> {
        if self.remaining == 0 {
            return None;
        }
        loop {
            let Some((t, l)) = self.stack.pop() else {
                let (pos, faces) = &self.base;
                let f = faces.get(self.next_base)?;
                self.next_base += 1;
                self.stack.push((f.map(|i| pos[i as usize]), 0));
                continue;
            };
            if l == self.level {
                self.remaining -= 1;
                return Some(crate::mesh::Triangle {
                    pos: t,
                    normal: t,
                    color: [DEFAULT_COLOR; 3],
                });
            }
            let mid = |a: Vec3, b: Vec3| math::normalize_or_fallback(math::lerp(a, b, 0.5));
            let [a, b, c] = t;
            let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
            // Pushed in reverse so that they pop in icosphere()'s order.
            for child in [[ab, bc, ca], [c, ca, bc], [b, bc, ab], [a, ab, ca]] {
                self.stack.push((child, l + 1));
            }
        }
    }
}

impl crate::mesh::TriangleSource for IcoStream {
    fn next_batch(&mut self, max: usize, out: &mut Vec<crate::mesh::Triangle>) -> Result<usize> {
        let mut n = 0;
        while n < max {
            match self.next_triangle() {
                Some(t) => out.push(t),
                None => break,
            }
            n += 1;
        }
        Ok(n)
    }
}

/// Unit icosphere: an icosahedron whose faces are split into 4 `level`
/// times, new vertices pushed onto the sphere. Normals equal positions.
pub fn icosphere(level: u32) -> Mesh {
    let level = level.min(MAX_ICOSPHERE_LEVEL);
    let (mut pos, mut faces) = icosahedron();
    for _ in 0..level {
        let mut cache: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, pos: &mut Vec<Vec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *cache.entry(key).or_insert_with(|| {
                let m = math::lerp(pos[a as usize], pos[b as usize], 0.5);
                pos.push(math::normalize_or_fallback(m));
                (pos.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for &[a, b, c] in &faces {
            let ab = mid(a, b, &mut pos);
            let bc = mid(b, c, &mut pos);
            let ca = mid(c, a, &mut pos);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    let n = pos.len();
    Mesh {
        normals: pos.clone(),
        positions: pos,
        colors: vec![DEFAULT_COLOR; n],
        faces,
        viewport: None,
        normals_computed: false,
        colors_defaulted: true,
    }
}

/// Cube [-1,1]³ with flat-shaded sides (4 vertices per side).
pub fn cube() -> Mesh {
    // (normal, u, v) with u × v = normal, so quads wind outward.
    let sides: [(Vec3, Vec3, Vec3, Vec3); 6] = [
        (
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.9, 0.2, 0.2],
        ),
        (
            [-1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [0.2, 0.9, 0.9],
        ),
        (
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.2, 0.9, 0.2],
        ),
        (
            [0.0, -1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.9, 0.2, 0.9],
        ),
        (
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.2, 0.2, 0.9],
        ),
        (
            [0.0, 0.0, -1.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.9, 0.9, 0.2],
        ),
    ];
    let mut m = Mesh {
        positions: Vec::new(),
        normals: Vec::new(),
        colors: Vec::new(),
        faces: Vec::new(),
        viewport: None,
        normals_computed: false,
        colors_defaulted: false,
    };
    for (n, u, v, c) in sides {
        let base = m.positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.positions.push(math::add(
                n,
                math::add(math::scale(u, su), math::scale(v, sv)),
            ));
            m.normals.push(n);
            m.colors.push(c);
        }
        m.faces.push([base, base + 1, base + 2]);
        m.faces.push([base, base + 2, base + 3]);
    }
    m
}
