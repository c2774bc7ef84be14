//! Quality figures of a UV layout: utilisation at the target resolution and the distortion of
//! the map from the surface to the atlas.
//!
//! Distortion is measured per face from the singular values σ₁ ≥ σ₂ of the Jacobian of the
//! surface→UV map, after scaling UV space so that total UV area equals total surface area
//! (so a uniform scale is no distortion). Figures are weighted by surface area:
//! - area distortion: `max(σ₁σ₂, 1/(σ₁σ₂))` (1 = equal-area),
//! - angle distortion: `σ₁/σ₂` (1 = conformal),
//! - L² stretch (Sander et al. 2001) of the texture→surface map, whose singular values are
//!   1/σ₂ ≥ 1/σ₁: `sqrt(Σ A·(σ₁⁻²+σ₂⁻²)/2 / Σ A)` (1 = isometric; it grows where texels are
//!   stretched over much surface, which is what a texture shows as blur).

use crate::mesh::Mesh;
use crate::precompute::texels::{pixel_step_length, texel_size};
use glam::{DVec2, DVec3};

/// Area-weighted summary of a per-face figure.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spread {
    pub mean: f64,
    pub median: f64,
    pub p95: f64,
    pub max: f64,
}

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Distortion {
    pub area: Spread,
    pub angle: Spread,
    pub stretch_l2: f64,
    /// Faces whose UV image is mirrored relative to the majority winding.
    pub flipped_faces: usize,
    /// Faces whose UV image has (numerically) zero area.
    pub zero_uv_area_faces: usize,
    /// Texel footprint per face ([`footprint`]): how far one texel step reaches on the surface.
    pub footprint: Footprint,
}

/// Texel footprint of a layout: per face, the longest world length of a unit UV step (the
/// larger singular value 1/σ₂ of the UV→surface map) over the layout's median texel size (the
/// median over faces of sqrt(surface area / UV area), as `precompute::texels::texel_size` and
/// the seam measure take it). 1 on a chart at the median density; 4 where the UV map is
/// compressed fourfold in some direction, so that a bilinear read mixes texels 4 texel sizes
/// apart on the surface and no texture can be continuous there at the texel scale. Counts are
/// of faces; `area_*` fractions are of surface area. Faces without UV area are left out.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Footprint {
    pub median: f64,
    pub p95: f64,
    pub max: f64,
    pub faces_over_2: usize,
    pub faces_over_4: usize,
    pub area_over_2: f64,
    pub area_over_4: f64,
}

fn spread(mut v: Vec<(f64, f64)>) -> Spread {
    // (value, weight); finite values only.
    v.retain(|(x, w)| x.is_finite() && *w > 0.0);
    if v.is_empty() {
        return Spread::default();
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = v.iter().map(|p| p.1).sum();
    let mean = v.iter().map(|(x, w)| x * w).sum::<f64>() / total;
    let quantile = |q: f64| {
        let mut acc = 0.0;
        for &(x, w) in &v {
            acc += w;
            if acc >= q * total {
                return x;
            }
        }
        v.last().unwrap().0
    };
    Spread { mean, median: quantile(0.5), p95: quantile(0.95), max: v.last().unwrap().0 }
}

/// Singular values (σ₁ ≥ σ₂) and the sign of det of the map from face `f`'s plane to UV.
fn jacobian_sv(p: [DVec3; 3], t: [DVec2; 3]) -> Option<(f64, f64, f64)> {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let l1 = e1.length();
    let n = e1.cross(e2).length();
    if l1 == 0.0 || n == 0.0 {
        return None;
    }
    // Local 2D frame of the face: x along e1.
    let x1 = DVec2::new(l1, 0.0);
    let x2 = DVec2::new(e2.dot(e1) / l1, n / l1);
    let u1 = t[1] - t[0];
    let u2 = t[2] - t[0];
    // J · [x1 x2] = [u1 u2]  →  J = [u1 u2] · [x1 x2]⁻¹.
    let det_x = x1.x * x2.y - x2.x * x1.y;
    let inv = [[x2.y / det_x, -x2.x / det_x], [-x1.y / det_x, x1.x / det_x]];
    // Columns of J: J = U · inv, U = [u1 u2] (columns).
    let a = u1.x * inv[0][0] + u2.x * inv[1][0];
    let b = u1.x * inv[0][1] + u2.x * inv[1][1];
    let c = u1.y * inv[0][0] + u2.y * inv[1][0];
    let d = u1.y * inv[0][1] + u2.y * inv[1][1];
    let det = a * d - b * c;
    let fro = a * a + b * b + c * c + d * d;
    let disc = (fro * fro - 4.0 * det * det).max(0.0).sqrt();
    let s1 = ((fro + disc) / 2.0).sqrt();
    let s2 = ((fro - disc) / 2.0).max(0.0).sqrt();
    Some((s1, s2, det))
}

/// Distortion figures of a mesh with UVs.
pub fn distortion(mesh: &Mesh) -> Distortion {
    let nf = mesh.triangles.len();
    let mut area3 = 0.0;
    let mut area_uv = 0.0;
    let mut signed_total = 0.0;
    for f in 0..nf {
        area3 += mesh.face_area(f);
        let [a, b, c] = mesh.uv_corners(f);
        let s = 0.5 * (b - a).perp_dot(c - a);
        area_uv += s.abs();
        signed_total += s;
    }
    let scale = if area_uv > 0.0 { (area3 / area_uv).sqrt() } else { 1.0 };
    let majority = if signed_total >= 0.0 { 1.0 } else { -1.0 };
    let mut out = Distortion::default();
    let mut areas = Vec::with_capacity(nf);
    let mut angles = Vec::with_capacity(nf);
    let mut stretch = 0.0;
    for f in 0..nf {
        let w = mesh.face_area(f);
        let t = mesh.uv_corners(f).map(|q| q * scale);
        match jacobian_sv(mesh.corners(f), t) {
            Some((s1, s2, det)) if s2 > 1e-12 * s1.max(1e-300) => {
                let ar = s1 * s2;
                areas.push((ar.max(1.0 / ar), w));
                angles.push((s1 / s2, w));
                stretch += w * (1.0 / (s1 * s1) + 1.0 / (s2 * s2)) / 2.0;
                if det * majority < 0.0 {
                    out.flipped_faces += 1;
                }
            }
            _ => out.zero_uv_area_faces += 1,
        }
    }
    out.area = spread(areas);
    out.angle = spread(angles);
    out.stretch_l2 = if area3 > 0.0 { (stretch / area3).sqrt() } else { 0.0 };
    out.footprint = footprint(mesh);
    out
}

/// Per face, its texel footprint ([`Footprint`]) in units of the median texel size; `None` for a
/// face without UV or surface area. UV scale is free (any uniform scale gives the same values).
pub fn face_footprints(mesh: &Mesh) -> Vec<Option<f64>> {
    // In UV units (a 1×1 image): the longest world length of a unit UV step over the median
    // sqrt(area / UV area).
    let Some(median) = texel_size(mesh, 1, 1) else { return vec![None; mesh.triangles.len()] };
    (0..mesh.triangles.len()).map(|f| pixel_step_length(mesh, f, 1, 1).filter(|_| mesh.face_area(f) > 0.0).map(|l| l / median)).collect()
}

/// The [`Footprint`] figures of a mesh with UVs.
pub fn footprint(mesh: &Mesh) -> Footprint {
    let mut v: Vec<(f64, f64)> = face_footprints(mesh).iter().enumerate().filter_map(|(f, o)| o.map(|x| (x, mesh.face_area(f)))).collect();
    let total: f64 = v.iter().map(|p| p.1).sum();
    // (`+ 0.0`: an empty f64 sum is −0.0.)
    let over = |v: &[(f64, f64)], t: f64| (v.iter().filter(|p| p.0 >= t).count(), if total > 0.0 { v.iter().filter(|p| p.0 >= t).map(|p| p.1).sum::<f64>() / total + 0.0 } else { 0.0 });
    let ((faces_over_2, area_over_2), (faces_over_4, area_over_4)) = (over(&v, 2.0), over(&v, 4.0));
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q = |p: f64| v.get(((v.len() as f64 * p) as usize).min(v.len().saturating_sub(1))).map_or(0.0, |x| x.0);
    Footprint { median: q(0.5), p95: q(0.95), max: v.last().map_or(0.0, |x| x.0), faces_over_2, faces_over_4, area_over_2, area_over_4 }
}

/// Fraction of the texture's texels the layout uses (the coverage rule of
/// [`crate::mesh::raster`]: exactly the texels precompute makes at this resolution), and the UV
/// area fraction of [0,1]².
pub fn utilization(mesh: &Mesh, resolution: u32) -> (f64, f64) {
    let used = crate::mesh::raster::used_mask(mesh, resolution, resolution);
    let covered = used.iter().filter(|&&u| u).count() as f64;
    let mut uv_area = 0.0;
    for f in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.uv_corners(f);
        uv_area += 0.5 * (b - a).perp_dot(c - a).abs();
    }
    (covered / (resolution as f64 * resolution as f64), uv_area)
}
