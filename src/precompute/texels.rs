//! Used texels: rasterizing the UV layout, the texel size s, and UV charts.
//!
//! Pixel space: X = u·W, Y = (1 − v)·H (row 0 at the top); texel (x, y) is the square
//! [x, x+1] × [y, y+1], its centre (x + ½, y + ½).
//!
//! **Used texels** follow the coverage rule of [`crate::mesh::raster`] (stated there once): a
//! texel is used when some triangle's UV footprint overlaps its square with positive area. All
//! of them are texels of the tables, border texels (below) included; unwrap's `utilization`
//! counts the same set.
//!
//! **Surface point of a texel.** The triangle containing the texel centre (lowest index on
//! ties). If none does (a *border texel*), the chart's parameterization is continued past its
//! border ([`continue_past`]): from the closest point of the nearest overlapping triangle (its
//! *home* face; barycentrics nudged to ≥ 1e-6 so the walk starts strictly inside), the surface is
//! walked straight (the exact [`trace`](super::trace) walk, unfolded across edges) along the
//! remaining pixel offset (centre − closest point) mapped to 3D through the home face's
//! pixel→world map, so direction and length follow that face's Jacobian. The walk crosses the
//! chart's border edge, which is a UV seam, into the neighbouring chart, and the texel's point
//! is where it ends. Where the walk cannot go on (a mesh boundary or non-manifold edge in the
//! way, or a degenerate face) the texel keeps the nudged closest point (the old rule; counted as
//! `border_stopped`): there is no surface past a boundary to continue onto.
//! The texel's chart (for tap lookups) stays its home face's chart.

use crate::mesh::disjoint::DisjointSets;
use super::bands;
use super::trace::{clamp_bary, Surface, SurfacePoint};
use crate::error::{Error, Result};
use crate::mesh::{raster, EdgeLink, Mesh};
use glam::{DVec2, DVec3};
use rayon::prelude::*;

/// The used texels of one resolution, in row-major pixel order.
#[derive(Clone, Debug, Default)]
pub struct Texels {
    pub pixel: Vec<[u32; 2]>,
    pub point: Vec<SurfacePoint>,
    /// Texel index at each pixel (row-major, `u32::MAX` where unused).
    pub at_pixel: Vec<u32>,
    /// Home face of each texel: the triangle its centre lies in, or the nearest overlapping one
    /// (for a border texel `point` may lie in another chart; the texel belongs to this face's).
    pub home: Vec<u32>,
    /// Border texels (centre outside every triangle): (texel, pixel offset from the home face's
    /// closest point to the centre), ascending by texel.
    pub border: Vec<(u32, DVec2)>,
}

/// How the surface point of a border texel is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BorderRule {
    /// Continue the chart's parameterization geodesically past the border (the default).
    Continue,
    /// The nudged closest point of the home face (format version 2 and earlier; kept so the
    /// seam benchmark can measure the old rule beside the new one).
    Clamp,
}

/// Border-texel figures of one rasterization.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BorderStats {
    /// Texels whose centre lies outside every triangle.
    pub border: u64,
    /// Of those, the ones whose continuation walk stopped (they keep the closest point).
    pub stopped: u64,
}

/// The point reached by continuing face `f`'s parameterization from `start` (a point of `f`)
/// along the pixel-space offset `off`: the offset is mapped to a world vector through `f`'s
/// pixel→world affine map and walked straight on the surface. `None` when `f` has no UV or
/// world area or the walk stops early (boundary, non-manifold edge, degenerate face).
pub fn continue_past(
    surf: &Surface,
    mesh: &Mesh,
    f: usize,
    start: SurfacePoint,
    off: DVec2,
    w: u32,
    h: u32,
    scratch: &mut Vec<SurfacePoint>,
) -> Option<SurfacePoint> {
    let t = pixel_corners(mesh, f, w, h);
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let d = e1.perp_dot(e2);
    if d == 0.0 || !d.is_finite() {
        return None;
    }
    // off = a·e1 + b·e2 in pixel space ↦ a·(p1 − p0) + b·(p2 − p0) in the world.
    let (a, b) = (off.perp_dot(e2) / d, e1.perp_dot(off) / d);
    let p = mesh.corners(f);
    let world = (p[1] - p[0]) * a + (p[2] - p[0]) * b;
    let len = world.length();
    if !(len > 0.0) || !len.is_finite() {
        return None;
    }
    surf.walk(start, world / len, len, 1, scratch).ok().map(|_| scratch[0])
}

/// Give every border texel its continued point (rule [`BorderRule::Continue`]); texels whose
/// walk stops keep their nudged closest point.
pub fn continue_border(surf: &Surface, mesh: &Mesh, tex: &mut Texels, w: u32, h: u32) -> BorderStats {
    let moved: Vec<Option<SurfacePoint>> = tex
        .border
        .par_iter()
        .map_init(Vec::new, |scratch, &(t, off)| {
            let home = tex.home[t as usize] as usize;
            continue_past(surf, mesh, home, tex.point[t as usize], off, w, h, scratch)
        })
        .collect();
    let mut st = BorderStats { border: tex.border.len() as u64, stopped: 0 };
    for (&(t, _), m) in tex.border.iter().zip(moved) {
        match m {
            Some(p) => tex.point[t as usize] = p,
            None => st.stopped += 1,
        }
    }
    st
}

/// How far a texel's surface point is nudged inside its triangle (barycentric floor).
const NUDGE: f64 = 1e-6;

/// Pixel-space corners of face `f`.
pub fn pixel_corners(mesh: &Mesh, f: usize, w: u32, h: u32) -> [DVec2; 3] {
    let uv = mesh.uv_corners(f);
    uv.map(|t| DVec2::new(t.x * w as f64, (1.0 - t.y) * h as f64))
}

/// Pixel-space position of surface point `p` through its own face's UVs in a W×H image (the
/// one map from barycentrics to pixels: level-0 taps, border ties, the seam measure).
pub fn pixel_of(mesh: &Mesh, p: SurfacePoint, w: f64, h: f64) -> DVec2 {
    pixel_of_uv(&mesh.uv_corners(p.face as usize), p.bary, w, h)
}

/// [`pixel_of`] from the face's UV corners `uv` and the point's barycentrics.
#[inline]
pub fn pixel_of_uv(uv: &[DVec2; 3], bary: [f64; 3], w: f64, h: f64) -> DVec2 {
    let t = uv[0] * bary[0] + uv[1] * bary[1] + uv[2] * bary[2];
    DVec2::new(t.x * w, (1.0 - t.y) * h)
}

/// The pixel→world map of face `f` in a W×H image as its two columns: the world vectors that
/// pixel steps (1, 0) and (0, 1) span on the face (`None` for a face without UV area).
pub fn pixel_jacobian(mesh: &Mesh, f: usize, w: u32, h: u32) -> Option<[DVec3; 2]> {
    let t = pixel_corners(mesh, f, w, h);
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let d = e1.perp_dot(e2);
    if d == 0.0 || !d.is_finite() {
        return None;
    }
    let p = mesh.corners(f);
    let (w1, w2) = (p[1] - p[0], p[2] - p[0]);
    let col = |o: DVec2| w1 * (o.perp_dot(e2) / d) + w2 * (e1.perp_dot(o) / d);
    Some([col(DVec2::X), col(DVec2::Y)])
}

/// The singular values σ1 ≥ σ2 of a pixel Jacobian ([`pixel_jacobian`]; world units per pixel)
/// and σ1's direction on the surface (unit, world): where one pixel step spans the most.
pub fn pixel_stretch(j: [DVec3; 2]) -> (f64, f64, DVec3) {
    // σ² are the eigenvalues of JᵀJ = [[p, r], [r, q]].
    let (p, q, r) = (j[0].length_squared(), j[1].length_squared(), j[0].dot(j[1]));
    let (mid, rad) = (0.5 * (p + q), (0.25 * (p - q) * (p - q) + r * r).sqrt());
    let (l1, l2) = (mid + rad, (mid - rad).max(0.0));
    // (r, l1 − p) is l1's eigenvector; with r = 0 the longer of the two columns.
    let v = if r.abs() > 1e-300 { j[0] * r + j[1] * (l1 - p) } else if p >= q { j[0] } else { j[1] };
    (l1.sqrt(), l2.sqrt(), v.normalize_or_zero())
}

/// Longest world length of a unit pixel step in face `f` of a W×H image: the larger singular
/// value of the face's pixel→world map (None for a face without UV area). Over the texel size
/// it is the face's texel footprint: the seam measure's breakdown and the unwrap report's
/// stretch figures.
pub fn pixel_step_length(mesh: &Mesh, f: usize, w: u32, h: u32) -> Option<f64> {
    pixel_jacobian(mesh, f, w, h).map(|j| pixel_stretch(j).0)
}

/// The texel size at level 0: per triangle sqrt(world area / UV area in pixels), median over
/// the triangles with positive areas (upper median, so it is always one triangle's value).
pub fn texel_size(mesh: &Mesh, w: u32, h: u32) -> Option<f64> {
    let mut v: Vec<f64> = (0..mesh.triangles.len())
        .filter_map(|f| {
            let [a, b, c] = pixel_corners(mesh, f, w, h);
            let uv_area = 0.5 * (b - a).perp_dot(c - a).abs();
            let area = mesh.face_area(f);
            let s = (area / uv_area).sqrt();
            (uv_area > 0.0 && area > 0.0 && s.is_finite()).then_some(s)
        })
        .collect();
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// UV charts: faces connected through edges whose two UV corners agree on both sides (same UV
/// index, or the same UV value). Numbered by lowest face.
pub fn charts(mesh: &Mesh, links: &[[EdgeLink; 3]]) -> Vec<u32> {
    let n = mesh.triangles.len();
    let mut sets = DisjointSets::new(n);
    let same_uv = |f: usize, cf: usize, g: usize, cg: usize| {
        let (a, b) = (mesh.uv_triangles[f][cf], mesh.uv_triangles[g][cg]);
        a == b || mesh.uvs[a as usize] == mesh.uvs[b as usize]
    };
    for f in 0..n {
        for e in 0..3 {
            let Some((g, ge)) = links[f][e].across() else { continue };
            let g = g as usize;
            if g < f {
                continue;
            }
            let (ge, tf, tg) = (ge as usize, mesh.triangles[f], mesh.triangles[g]);
            let (fi, fj) = (e, (e + 1) % 3);
            // Corner of g holding the vertex of f's corner fi (and fj).
            let (gi, gj) = if tg[ge] == tf[fi] { (ge, (ge + 1) % 3) } else { ((ge + 1) % 3, ge) };
            if same_uv(f, fi, g, gi) && same_uv(f, fj, g, gj) {
                sets.union(f as u32, g as u32);
            }
        }
    }
    sets.labels().0
}

/// Barycentrics of `p` in triangle `t` (2D); `None` for a degenerate triangle.
pub fn bary2(t: &[DVec2; 3], p: DVec2) -> Option<[f64; 3]> {
    let d = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    if d == 0.0 || !d.is_finite() {
        return None;
    }
    let b1 = (p - t[0]).perp_dot(t[2] - t[0]) / d;
    let b2 = (t[1] - t[0]).perp_dot(p - t[0]) / d;
    Some([1.0 - b1 - b2, b1, b2])
}

/// Closest point of triangle `t` to `p`: (squared distance, barycentrics).
pub fn closest(t: &[DVec2; 3], p: DVec2) -> (f64, [f64; 3]) {
    let mut best = (f64::INFINITY, [1.0, 0.0, 0.0]);
    for e in 0..3 {
        let (i, j) = (e, (e + 1) % 3);
        let (a, b) = (t[i], t[j]);
        let ab = b - a;
        let l2 = ab.length_squared();
        let s = if l2 > 0.0 { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
        let q = a + ab * s;
        let d2 = (p - q).length_squared();
        if d2 < best.0 {
            let mut bc = [0.0; 3];
            bc[i] = 1.0 - s;
            bc[j] = s;
            best = (d2, bc);
        }
    }
    best
}

/// Rasterize the UV layout at W×H: the used texels ([`crate::mesh::raster`]'s coverage rule),
/// each with the surface point of its centre (or its home face's closest point, for a border
/// texel).
pub fn rasterize(mesh: &Mesh, w: u32, h: u32) -> Result<Texels> {
    let nf = mesh.triangles.len();
    let tris: Vec<Option<([DVec2; 3], u32, u32, u32, u32)>> = (0..nf)
        .into_par_iter()
        .map(|f| {
            let t = pixel_corners(mesh, f, w, h);
            let [x0, x1, y0, y1] = raster::used_bounds(&t, w, h)?;
            Some((t, x0, x1, y0, y1))
        })
        .collect();
    let band_faces = bands::bin(h, tris.iter().map(|t| t.map(|(_, _, _, y0, y1)| (y0, y1))));
    let per_band: Vec<Vec<([u32; 2], SurfacePoint, u32, DVec2)>> = band_faces
        .par_iter()
        .enumerate()
        .map(|(b, faces)| {
            let (r0, r1) = bands::rows(b, h);
            // Per pixel of the band: (squared distance of the centre to the face, face, bary).
            let mut best = bands::Nearest::new(r0, r1, w);
            for &f in faces {
                let t = tris[f as usize].unwrap().0;
                raster::for_each_used_texel_px(&t, w, h, r0..r1, |x, y| {
                    let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                    let (d2, bc) = match bary2(&t, c) {
                        Some(bc) if bc.iter().all(|&v| v >= 0.0) => (0.0, bc),
                        Some(_) => closest(&t, c),
                        None => return,
                    };
                    best.offer(x, y, d2, f, bc);
                });
            }
            best.found()
                .map(|([x, y], d2, f, bc)| {
                    let bary = if d2 == 0.0 { clamp_bary(bc) } else { nudge(bc) };
                    // Offset of the centre from the closest point (zero inside the face).
                    let off = if d2 == 0.0 {
                        DVec2::ZERO
                    } else {
                        let t = &tris[f as usize].unwrap().0;
                        let q = t[0] * bc[0] + t[1] * bc[1] + t[2] * bc[2];
                        DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - q
                    };
                    ([x, y], SurfacePoint { face: f, bary }, f, off)
                })
                .collect()
        })
        .collect();
    let n: usize = per_band.iter().map(Vec::len).sum();
    if n == 0 {
        return Err(Error::Internal(format!("no texel is covered by the UV layout at {w}x{h}")));
    }
    if n > u32::MAX as usize / 64 {
        return Err(Error::Internal(format!("too many texels ({n})")));
    }
    let mut t = Texels {
        pixel: Vec::with_capacity(n),
        point: Vec::with_capacity(n),
        at_pixel: vec![u32::MAX; w as usize * h as usize],
        home: Vec::with_capacity(n),
        border: Vec::new(),
    };
    for band in per_band {
        for (p, sp, home, off) in band {
            let i = t.pixel.len() as u32;
            t.at_pixel[p[1] as usize * w as usize + p[0] as usize] = i;
            if off != DVec2::ZERO {
                t.border.push((i, off));
            }
            t.pixel.push(p);
            t.point.push(sp);
            t.home.push(home);
        }
    }
    Ok(t)
}

pub fn nudge(b: [f64; 3]) -> [f64; 3] {
    clamp_bary(b.map(|v| v.max(NUDGE)))
}
