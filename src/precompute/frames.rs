//! Tangent frames (T, B, N) per texel, with B = N × T and N the unit normal of the texel's face
//! (the plane its walks start in).
//!
//! - [`TangentRule::Paper`]: T = Gram–Schmidt of the fixed w = (1, 0, 0) against N; where N is
//!   within ~0.06° of ±w (|w − (w·N)N| < 1e-3) the fixed w' = (0, 1, 0) ⟂ w is used instead.
//!   On a flat chart in the z = 0 plane with u = x, v = y this gives T = +u, B = +v.
//! - [`TangentRule::Vertex`]: the face tangents of the paper's rule, accumulated per (welded)
//!   vertex weighted by face area and normalized, blended at the texel by its barycentrics and
//!   projected onto the face plane: a smoother field with the same orientation convention (the
//!   reference code builds its face tangents as N × w, a quarter turn from this; keeping the
//!   paper's orientation makes both rules agree on flat, UV-aligned charts). Where the blend
//!   vanishes the face tangent is used.

use super::trace::{Surface, SurfacePoint};
use super::TangentRule;
use crate::mesh::Mesh;
use glam::DVec3;
use rayon::prelude::*;

pub const W: DVec3 = DVec3::X;
pub const W_ALT: DVec3 = DVec3::Y;

/// The paper's tangent for unit normal `n`.
pub fn paper_tangent(n: DVec3) -> DVec3 {
    let t = W - n * W.dot(n);
    if t.length() >= 1e-3 {
        return t.normalize();
    }
    (W_ALT - n * W_ALT.dot(n)).normalize()
}

/// Frames for every texel point: rows T, B, N.
pub fn frames(mesh: &Mesh, surf: &Surface, points: &[SurfacePoint], rule: TangentRule) -> Vec<[DVec3; 3]> {
    let vertex_t: Vec<DVec3> = match rule {
        TangentRule::Paper => Vec::new(),
        TangentRule::Vertex => {
            let mut acc = vec![DVec3::ZERO; mesh.positions.len()];
            for (f, t) in mesh.triangles.iter().enumerate() {
                if !surf.face_ok(f as u32) {
                    continue;
                }
                let ft = paper_tangent(surf.normal(f as u32)) * mesh.face_area(f);
                for &v in t {
                    acc[v as usize] += ft;
                }
            }
            acc.into_iter().map(|a| a.normalize_or_zero()).collect()
        }
    };
    points
        .par_iter()
        .map(|p| {
            let n = surf.normal(p.face);
            let face_t = paper_tangent(n);
            let t = match rule {
                TangentRule::Paper => face_t,
                TangentRule::Vertex => {
                    let tri = mesh.triangles[p.face as usize];
                    let blend: DVec3 = (0..3).map(|i| vertex_t[tri[i] as usize] * p.bary[i]).sum();
                    let proj = blend - n * blend.dot(n);
                    if proj.length() > 1e-6 {
                        proj.normalize()
                    } else {
                        face_t
                    }
                }
            };
            [t, n.cross(t), n]
        })
        .collect()
}
