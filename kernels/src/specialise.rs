//! Scene-specialised kernels (docs/kernels.md §10): an analysis pass over a scene's pieces
//! decides which parts of the general kernel the scene needs, and [`Analysis::params`]
//! switches the rest off in [`gen::KernelParams`].
//!
//! Only switches that give a bit-identical image are made: a channel whose mantissas
//! (`m`, `my`) are zero in every piece has the value `hi` on every pixel of each piece in
//! the general kernel too (`⌊(hi·2^F + lo)/2^F⌋ = hi` with `0 ≤ lo < 2^F`), so loading `hi`
//! instead of interpolating changes nothing. That covers "all vertices share one colour",
//! flat shading (one colour per triangle, so "flat instead of Gouraud where that gives the
//! same image" is this switch), unlit scenes with per-vertex-constant colour, and
//! screen-parallel triangles (constant depth).

use crate::gen::KernelParams;
use crate::piece::{Half, Piece, CHANNELS};
use serde::Serialize;

/// What the scene's pieces need.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Analysis {
    pub pieces: u64,
    /// Per channel (z, R, G, B): some piece has a non-zero x or y mantissa.
    pub varies: [bool; CHANNELS],
}

impl Analysis {
    /// Account for one triangle's pieces.
    pub fn add(&mut self, pieces: &[(Half, Piece)]) {
        for (_, p) in pieces {
            self.pieces += 1;
            for c in 0..CHANNELS {
                self.varies[c] |= p.m[c] != 0 || p.my[c] != 0;
            }
        }
    }

    /// The kernel parameters for this scene: `base` with the unneeded channels switched
    /// off. An empty scene keeps the general kernel (nothing to decide on).
    pub fn params(&self, base: &KernelParams) -> KernelParams {
        let mut p = *base;
        if self.pieces > 0 {
            p.interpolate = self.varies;
        }
        p
    }

    /// The switches made, in words.
    pub fn features(&self) -> Vec<String> {
        if self.pieces == 0 {
            return Vec::new();
        }
        let mut v = Vec::new();
        if !self.varies[0] {
            v.push("constant depth per piece: no depth interpolation".to_string());
        }
        let flat: Vec<&str> = ["R", "G", "B"]
            .iter()
            .enumerate()
            .filter(|(k, _)| !self.varies[k + 1])
            .map(|(_, n)| *n)
            .collect();
        if flat.len() == 3 {
            v.push("constant colour per piece: no colour interpolation (flat)".to_string());
        } else if !flat.is_empty() {
            v.push(format!(
                "constant {} per piece: not interpolated",
                flat.join(", ")
            ));
        }
        v
    }
}

/// The specialisation of a run, for the report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Specialisation {
    /// False with `--full-kernel` (or when the scene needs the whole kernel).
    pub specialised: bool,
    /// Per channel z, R, G, B: interpolated by the kernel that ran.
    pub interpolate: [bool; CHANNELS],
    pub features: Vec<String>,
    /// Contexts (row, column) of the general kernel, for comparison with the run's.
    pub general_contexts: (usize, usize),
    /// Program words of the general kernel.
    pub general_program_words: u32,
}

/// The image (and so Z-buffer) size the kernel uses for `spec`: the scene's viewport, or
/// the fitted camera's at `size` — as `render` chooses it (front orthographic view).
pub fn scene_size(
    spec: &str,
    size: Option<(u32, u32)>,
) -> Result<(u32, u32), crate::error::KernelError> {
    let settings = scene::RenderSettings {
        size,
        ..scene::RenderSettings::default()
    };
    let camera = settings.open(spec)?.camera;
    Ok((camera.width(), camera.height()))
}
