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
//! - [`TangentRule::Smooth`]: the smoothest vertex field of [`super::field::smooth`], each
//!   texel's T blended inside its face by [`super::field::VertexField::tangent_at`] (no flips
//!   inside a face). Faces without a plane take the paper's tangent.
//! - [`TangentRule::Direction`]: the user's world direction d projected into the face plane,
//!   with the continuous fallback of [`direction_tangent`].

use super::field::{blend, connection::Connection, smooth::smooth_field, VertexField};
use super::trace::{Surface, SurfacePoint};
use super::TangentRule;
use crate::mesh::{EdgeLink, Mesh};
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

/// Below this length of d's projection onto the tangent plane, |d − (d·N)N| = sin∠(d, N), the
/// direction rule blends in its fallback.
pub const DIRECTION_FALLBACK_SIN: f64 = 0.25;

/// The fixed unit vector ⟂ `d` the direction rule falls back to: the world axis least aligned
/// with d, Gram–Schmidt against d.
pub fn direction_fallback_axis(d: DVec3) -> DVec3 {
    let a = d.abs();
    let axis = if a.x <= a.y && a.x <= a.z { DVec3::X } else if a.y <= a.z { DVec3::Y } else { DVec3::Z };
    (axis - d * axis.dot(d)).normalize()
}

/// The direction rule at unit normal `n` for unit world direction `d`:
/// T = normalize(p + w(s)·q), p = d − (d·N)N with s = |p| = sin∠(d, N), q the projection of the
/// fallback axis a ⟂ d ([`direction_fallback_axis`]), w(s) = (1 − s/s₀)² below
/// s₀ = [`DIRECTION_FALLBACK_SIN`] (about 14.5° from the normal), else 0. Exactly d's projection
/// wherever d is at least ~14.5° away from the normal; continuous in N everywhere the sum does not
/// vanish, i.e. except at the isolated singular points that topology forces (near where N = ±d,
/// p and q are nearly orthogonal, so the sum vanishes only at single points); there, and at
/// exact zeros, the fallback's projection q (or the paper's tangent) is used.
pub fn direction_tangent(n: DVec3, d: DVec3, a: DVec3) -> DVec3 {
    let p = d - n * d.dot(n);
    let q = a - n * a.dot(n);
    let s = p.length();
    let w = if s < DIRECTION_FALLBACK_SIN { (1.0 - s / DIRECTION_FALLBACK_SIN).powi(2) } else { 0.0 };
    let t = p + q * w;
    if t.length() > 1e-9 {
        return t.normalize();
    }
    q.try_normalize().unwrap_or_else(|| paper_tangent(n))
}

/// The `vertex` rule's vector at every vertex (zero where no good face meets it).
fn vertex_tangents(mesh: &Mesh, surf: &Surface) -> Vec<DVec3> {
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

/// The smooth rule's vertex field of `mesh`.
pub fn smooth_vertex_field(mesh: &Mesh, surf: &Surface, links: &[[EdgeLink; 3]], curvature_weight: f64) -> VertexField {
    let nf = mesh.triangles.len();
    let face_ok: Vec<bool> = (0..nf).map(|f| surf.face_ok(f as u32)).collect();
    let face_normal: Vec<DVec3> = (0..nf).map(|f| surf.normal(f as u32)).collect();
    let conn = Connection::build(mesh, links, face_ok, face_normal);
    let vt = vertex_tangents(mesh, surf);
    smooth_field(mesh, conn, curvature_weight, &|v| vt[v])
}

/// Frames for every texel point: rows T, B, N (see [`frames_with_report`]).
pub fn frames(mesh: &Mesh, surf: &Surface, points: &[SurfacePoint], rule: TangentRule) -> Vec<[DVec3; 3]> {
    let topo = mesh.topology();
    frames_with_report(mesh, surf, &topo.links, points, rule).0
}

/// Frames for every texel point (rows T, B, N) and, for the smooth rule, the solver's report.
pub fn frames_with_report(
    mesh: &Mesh,
    surf: &Surface,
    links: &[[EdgeLink; 3]],
    points: &[SurfacePoint],
    rule: TangentRule,
) -> (Vec<[DVec3; 3]>, serde_json::Value) {
    let mut report = serde_json::Value::Null;
    let field = match rule {
        TangentRule::Smooth { curvature_weight } => {
            let f = smooth_vertex_field(mesh, surf, links, curvature_weight);
            report = f.report.clone();
            let sing = f.singularities(mesh);
            report["vertex_field_singularities"] = serde_json::json!(sing.len());
            report["vertex_field_index_sum"] = serde_json::json!(sing.iter().map(|s| s.index as i64).sum::<i64>());
            Some(f)
        }
        _ => None,
    };
    // The smooth rule's corner vectors, once per face (texels only blend them).
    let corner_vectors: Vec<Option<[DVec3; 3]>> = match &field {
        Some(f) => (0..mesh.triangles.len()).into_par_iter().map(|k| f.corner_vectors(mesh, k)).collect(),
        None => Vec::new(),
    };
    let fallback_axis = match rule {
        TangentRule::Direction(d) => direction_fallback_axis(DVec3::from_array(d)),
        _ => DVec3::ZERO,
    };
    let vertex_t: Vec<DVec3> = match rule {
        TangentRule::Vertex => vertex_tangents(mesh, surf),
        _ => Vec::new(),
    };
    let out = points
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
                TangentRule::Smooth { .. } => corner_vectors[p.face as usize]
                    .map(|v| blend(&v, p.bary))
                    .map(|t| (t - n * t.dot(n)).normalize_or_zero())
                    .filter(|t| *t != DVec3::ZERO)
                    .unwrap_or(face_t),
                TangentRule::Direction(d) => direction_tangent(n, DVec3::from_array(d), fallback_axis),
            };
            [t, n.cross(t), n]
        })
        .collect();
    (out, report)
}
