//! The seam measure: how much larger the colour step across UV seams is than the step between
//! equally distant spots inside a chart (1.0: seamless).
//!
//! For every manifold mesh edge (faces f and g across it, in the welded topology), spots are
//! placed along the edge at the centres of ⌈L⌉ equal pieces, L the longer of the edge's two
//! pixel-space lengths (one spot for an edge under a texel). From each spot two samples are
//! taken **0.75 texel size from the edge on the surface**, one into f and one into g (walked
//! perpendicular to the edge, unfolded across faces: [`Placement::Surface`]), each read
//! bilinearly (pixel centres at (x+½, y+½), clamped to the image) at the UV of the face it lies
//! in. The step of a spot is the Euclidean RGB distance of the two samples (values in [0, 1]).
//! An edge is a *seam* when its two faces disagree on the UV of either end (the rule that
//! separates charts in precompute), else *interior*; both kinds give pairs of samples 1.5
//! texel sizes apart on the surface, so the texture's own variation is the same for both.
//!
//! `seam_ratio` = mean step over seam spots / mean step over interior spots. Edges with a
//! zero-length or non-finite UV side, or a face with no UV or world area, are skipped, and so
//! are spots whose walk meets a mesh boundary.
//!
//! The first version placed the samples 0.75 *pixel* along each face's UV inward normal
//! ([`Placement::UvOffset`], kept for comparison): on layouts with sliver or sheared faces at
//! chart borders that put seam pairs several texel sizes apart on the surface (rocker-arm at
//! 256²: mean 3.6 s, 90th percentile 6.8 s, against 1.5 s for interior pairs), so even a
//! texture seamless by construction measured 1.2–1.3 there (docs/measures.md).

use crate::mesh::{EdgeLink, Mesh};
use crate::synth::image_io::Rgb;
use crate::precompute::texels::{nudge, pixel_of, pixel_step_length};
use crate::precompute::trace::{Surface, SurfacePoint};
use glam::{DVec2, DVec3};

/// Distance of each sample from the edge, in texels.
pub const OFFSET: f64 = 0.75;

/// The figures of one texture on one mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeamMeasure {
    /// Mean seam step / mean interior step; NaN when either kind has no spot or the interior
    /// step is 0.
    pub ratio: f64,
    pub seam_step: f64,
    pub interior_step: f64,
    pub seam_edges: usize,
    pub seam_spots: usize,
    pub interior_spots: usize,
}

impl SeamMeasure {
    pub fn json(&self) -> serde_json::Value {
        let num = |v: f64| if v.is_finite() { serde_json::json!(v) } else { serde_json::Value::Null };
        serde_json::json!({
            "seam_ratio": num(self.ratio),
            "seam_step": num(self.seam_step),
            "interior_step": num(self.interior_step),
            "seam_edges": self.seam_edges,
            "seam_spots": self.seam_spots,
            "interior_spots": self.interior_spots,
        })
    }
}

/// Bilinear sample of `img` at pixel-space point `p` (clamp to edge).
pub fn bilinear(img: &Rgb, p: DVec2) -> [f64; 3] {
    let (w, h) = (img.width as isize, img.height as isize);
    let (x, y) = (p.x - 0.5, p.y - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |xi: isize, yi: isize| {
        let (xc, yc) = (xi.clamp(0, w - 1) as usize, yi.clamp(0, h - 1) as usize);
        let i = (yc * img.width + xc) * 3;
        [img.data[i] as f64, img.data[i + 1] as f64, img.data[i + 2] as f64]
    };
    let (xi, yi) = (x0 as isize, y0 as isize);
    let (a, b, c, d) = (at(xi, yi), at(xi + 1, yi), at(xi, yi + 1), at(xi + 1, yi + 1));
    let mut out = [0.0; 3];
    for k in 0..3 {
        out[k] = (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy;
    }
    out
}

fn pixel(mesh: &Mesh, uv_index: u32, w: f64, h: f64) -> DVec2 {
    let t = mesh.uvs[uv_index as usize];
    DVec2::new(t.x * w, (1.0 - t.y) * h)
}

/// Where the two samples of a spot are placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// On the surface: from the spot, [`OFFSET`] texel sizes (the layout's median texel size
    /// s, in world units) along the surface perpendicular to the edge into each face (the
    /// exact walk, unfolded across edges), read at the UV of the face the walk lands in. Both
    /// kinds of pair are then 1.5 s apart on the surface whatever the UV layout's stretch,
    /// sliver faces or creases. The measure.
    Surface,
    /// In UV: [`OFFSET`] pixels along each face's UV inward normal of the edge (the first
    /// version of the measure, kept for comparison). Where a face is a sliver narrower than
    /// that in UV, or its UV map is sheared or stretched, the sample leaves the surface point
    /// it stands for (it may read the gutter or another chart, which no rendered pixel shows).
    UvOffset,
}

/// The seam measure of `img` (the texture at the mesh's UV layout) on `mesh` (welded: faces
/// share vertices across seams, with per-corner UVs), whose topology is `links`, samples placed
/// on the surface ([`Placement::Surface`]).
pub fn measure(mesh: &Mesh, links: &[[EdgeLink; 3]], img: &Rgb) -> SeamMeasure {
    measure_with(mesh, links, img, Placement::Surface)
}

/// [`measure`] with either placement of the samples.
pub fn measure_with(mesh: &Mesh, links: &[[EdgeLink; 3]], img: &Rgb, placement: Placement) -> SeamMeasure {
    SeamMeasure::of(&spots(mesh, links, img, placement))
}

/// One spot of the measure: its step and what it lies on (for breaking the ratio down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Mesh edge: 3·f + e for edge e of face f (f < g, the face across it).
    pub edge: u32,
    pub seam: bool,
    /// Euclidean RGB distance of the two samples.
    pub step: f64,
    /// Angle between the normals of f and g, degrees (0: flat; 90: a right-angled crease).
    pub dihedral: f64,
    /// Texel footprint: the longest world distance, in texel sizes s, that one pixel step spans
    /// in the faces the two samples lie in (1 on a chart at the layout's median density; 4: the
    /// UV map there is compressed fourfold, so a bilinear read mixes texels 4 s apart).
    pub footprint: f64,
}

impl SeamMeasure {
    /// The figures of a set of spots (in the order [`spots`] gives them: the sums, and so the
    /// bits, are those of [`measure_with`]).
    pub fn of(spots: &[Spot]) -> SeamMeasure {
        let (mut seam, mut inner) = ((0.0f64, 0usize), (0.0f64, 0usize));
        let mut seam_edges = 0;
        let mut last = None;
        for sp in spots {
            let acc = if sp.seam { &mut seam } else { &mut inner };
            acc.0 += sp.step;
            acc.1 += 1;
            if sp.seam && last != Some(sp.edge) {
                seam_edges += 1;
            }
            last = Some(sp.edge);
        }
        let mean = |a: (f64, usize)| if a.1 > 0 { a.0 / a.1 as f64 } else { f64::NAN };
        let (ms, mi) = (mean(seam), mean(inner));
        SeamMeasure {
            ratio: if mi > 0.0 { ms / mi } else { f64::NAN },
            seam_step: ms,
            interior_step: mi,
            seam_edges,
            seam_spots: seam.1,
            interior_spots: inner.1,
        }
    }
}

/// Longest world length, in units of `s`, of a unit pixel step in face `f`
/// ([`pixel_step_length`] over `s`); infinite for a face without UV area.
fn footprint(mesh: &Mesh, f: usize, w: f64, h: f64, s: f64) -> f64 {
    pixel_step_length(mesh, f, w as u32, h as u32).map_or(f64::INFINITY, |l| l / s)
}

/// Every spot of the measure, edge by edge (faces ascending), with its step and attributes.
pub fn spots(mesh: &Mesh, links: &[[EdgeLink; 3]], img: &Rgb, placement: Placement) -> Vec<Spot> {
    let (w, h) = (img.width as f64, img.height as f64);
    let surf = Surface::new(mesh, links);
    let s = crate::precompute::texels::texel_size(mesh, img.width as u32, img.height as u32).unwrap_or(f64::NAN);
    let mut scratch = Vec::new();
    let mut out = Vec::new();
    // The UV (pixel space) of a surface point, through its own face.
    let uv_of = |p: SurfacePoint| (pixel_of(mesh, p, w, h), p.face as usize);
    for f in 0..mesh.triangles.len() {
        for e in 0..3 {
            let Some((g, ge)) = links[f][e].across() else { continue };
            let g = g as usize;
            if g <= f {
                continue;
            }
            let (ge, tf, tg) = (ge as usize, mesh.triangles[f], mesh.triangles[g]);
            let (fi, fj) = (e, (e + 1) % 3);
            let (gi, gj) = if tg[ge] == tf[fi] { (ge, (ge + 1) % 3) } else { ((ge + 1) % 3, ge) };
            let (uf, ug) = (mesh.uv_triangles[f], mesh.uv_triangles[g]);
            let same = |a: u32, b: u32| a == b || mesh.uvs[a as usize] == mesh.uvs[b as usize];
            let is_seam = !(same(uf[fi], ug[gi]) && same(uf[fj], ug[gj]));
            // Each side: edge ends and the third corner, in pixel space.
            let side = |uvt: [u32; 3], i: usize, j: usize| {
                let (a, b, c) = (pixel(mesh, uvt[i], w, h), pixel(mesh, uvt[j], w, h), pixel(mesh, uvt[3 - i - j], w, h));
                let d = b - a;
                let len = d.length();
                if !(len > 0.0 && len.is_finite()) || (b - a).perp_dot(c - a) == 0.0 {
                    return None;
                }
                let mut nrm = d.perp() / len;
                if nrm.dot(c - a) < 0.0 {
                    nrm = -nrm;
                }
                Some((a, d, len, nrm))
            };
            let (Some(sf), Some(sg)) = (side(uf, fi, fj), side(ug, gi, gj)) else { continue };
            // Each side on the surface: the face's inward perpendicular of the edge (world).
            let inward = |face: usize, i: usize, j: usize| {
                let p = mesh.corners(face);
                let u = (p[j] - p[i]).normalize();
                let v = p[3 - i - j] - p[i];
                let d = v - u * v.dot(u);
                let l = d.length();
                (l > 0.0 && l.is_finite()).then(|| d / l)
            };
            let (nf, ng) = (inward(f, fi, fj), inward(g, gi, gj));
            let spots = sf.2.max(sg.2).ceil().max(1.0) as usize;
            let dihedral = surf.normal(f as u32).dot(surf.normal(g as u32)).clamp(-1.0, 1.0).acos().to_degrees();
            for k in 0..spots {
                let t = (k as f64 + 0.5) / spots as f64;
                let (pf, pg) = match placement {
                    Placement::UvOffset => ((sf.0 + sf.1 * t + sf.3 * OFFSET, f), (sg.0 + sg.1 * t + sg.3 * OFFSET, g)),
                    Placement::Surface => {
                        let (Some(nf), Some(ng)) = (nf, ng) else { break };
                        let mut go = |face: usize, i: usize, j: usize, dir: DVec3| {
                            let mut b = [0.0; 3];
                            b[i] = 1.0 - t;
                            b[j] = t;
                            let start = SurfacePoint { face: face as u32, bary: nudge(b) };
                            surf.walk(start, dir, OFFSET * s, 1, &mut scratch).ok().map(|_| uv_of(scratch[0]))
                        };
                        let (Some(a), Some(b)) = (go(f, fi, fj, nf), go(g, gi, gj, ng)) else { continue };
                        (a, b)
                    }
                };
                let (cf, cg) = (bilinear(img, pf.0), bilinear(img, pg.0));
                let step = ((cf[0] - cg[0]).powi(2) + (cf[1] - cg[1]).powi(2) + (cf[2] - cg[2]).powi(2)).sqrt();
                let footprint = footprint(mesh, pf.1, w, h, s).max(footprint(mesh, pg.1, w, h, s));
                out.push(Spot { edge: (3 * f + e) as u32, seam: is_seam, step, dihedral, footprint });
            }
        }
    }
    out
}

/// A texture as its 8-bit PNG stores it (what viewers and `inspect` read back).
pub fn quantized(img: &Rgb) -> Rgb {
    Rgb { width: img.width, height: img.height, data: img.data.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() / 255.0).collect() }
}

/// The next mip level of a texture: 2×2 box averages (an odd last row or column averages what
/// it has), as viewers build mips. The seam measure on it ([`measure`] works at any texture
/// size, UVs map to its pixels) checks what the gutter shows at the first mip level.
pub fn mip(img: &Rgb) -> Rgb {
    let (w, h) = (img.width.div_ceil(2).max(1), img.height.div_ceil(2).max(1));
    let mut data = vec![0.0f32; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let mut k = 0.0;
            for (sx, sy) in [(2 * x, 2 * y), (2 * x + 1, 2 * y), (2 * x, 2 * y + 1), (2 * x + 1, 2 * y + 1)] {
                if sx < img.width && sy < img.height {
                    for c in 0..3 {
                        data[(y * w + x) * 3 + c] += img.data[(sy * img.width + sx) * 3 + c];
                    }
                    k += 1.0;
                }
            }
            for c in 0..3 {
                data[(y * w + x) * 3 + c] /= k;
            }
        }
    }
    Rgb { width: w, height: h, data }
}
