//! The gutter: unused pixels around the charts that a renderer's bilinear filter and first mip
//! levels read, with where the surface continues under each of them.
//!
//! A pixel is a gutter pixel when it is unused and within [`RINGS`] pixels (Chebyshev distance,
//! i.e. rings of 8-neighbours) of a used texel. Its centre lies outside every UV triangle, so its
//! surface point is found as for a border texel ([`texels::continue_past`]): from the closest
//! point of the nearest triangle (squared pixel distance, lowest face on ties), walk the surface
//! along the remaining pixel offset mapped through that face's pixel→world map. The landing
//! point is mapped to UV through its own face and read bilinearly from the used texels of the
//! landing face's chart, exactly like a level-0 tap ([`Lookup::bilinear`]). The writer of the
//! texture gives the pixel that weighted colour; pixels whose walk stops (a mesh boundary) or
//! whose landing reads no used texel are not in the gutter and are left to dilation.
//!
//! Three rings cover bilinear filtering at level 0 (one ring) and at mip level 1: a level-1
//! texel straddling a chart's border averages level-0 pixels up to one ring out, and the
//! level-1 texel beyond it, which bilinear filtering there also reads, rings two and three.

use super::bands;
use super::taps::Lookup;
use super::texels::{self, closest, nudge, pixel_corners};
use super::trace::{Surface, SurfacePoint};
use crate::mesh::{EdgeLink, Mesh};
use crate::tables::CORNERS;
use glam::DVec2;
use rayon::prelude::*;

/// How many rings of unused pixels around the used texels get a continued value.
pub const RINGS: u32 = 3;

/// Gutter pixels in row-major order with their bilinear corners (texel index, weight; weight 0
/// and index 0 for a dropped corner, the kept weights sum to 1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Gutter {
    pub pixel: Vec<[u32; 2]>,
    pub index: Vec<[u32; CORNERS]>,
    pub weight: Vec<[f32; CORNERS]>,
}

/// Chebyshev distance (in pixels, capped at `RINGS + 1`) of every pixel to the nearest used one.
fn ring_distance(at_pixel: &[u32], w: usize, h: usize) -> Vec<u8> {
    let far = (RINGS + 1) as u8;
    let mut d: Vec<u8> = at_pixel.iter().map(|&t| if t == u32::MAX { far } else { 0 }).collect();
    // Separable Chebyshev dilation, one ring at a time: RINGS passes over the image.
    for r in 1..=RINGS as u8 {
        let prev = d.clone();
        for y in 0..h {
            for x in 0..w {
                if prev[y * w + x] < far {
                    continue;
                }
                let near = (y.saturating_sub(1)..(y + 2).min(h))
                    .any(|yy| (x.saturating_sub(1)..(x + 2).min(w)).any(|xx| prev[yy * w + xx] == r - 1));
                if near {
                    d[y * w + x] = r;
                }
            }
        }
    }
    d
}

/// The gutter of a rasterized layout. Only faces on a chart's border (an edge with no neighbour,
/// or one in another chart) are searched for the nearest triangle: the closest point of a
/// layout without overlaps to a point outside it lies on such an edge.
pub fn gutter(surf: &Surface, mesh: &Mesh, links: &[[EdgeLink; 3]], look: &Lookup, w: u32, h: u32) -> Gutter {
    let (wu, hu) = (w as usize, h as usize);
    let dist = ring_distance(look.at_pixel, wu, hu);
    let pad = RINGS as f64 + 1.0;
    let tris: Vec<Option<([DVec2; 3], [u32; 4])>> = (0..mesh.triangles.len())
        .into_par_iter()
        .map(|f| {
            let on_border = links[f].iter().any(|l| match l.across() {
                Some((g, _)) => look.face_chart[g as usize] != look.face_chart[f],
                None => true,
            });
            if !on_border {
                return None;
            }
            let t = pixel_corners(mesh, f, w, h);
            if t.iter().any(|p| !p.is_finite()) || (t[1] - t[0]).perp_dot(t[2] - t[0]) == 0.0 {
                return None;
            }
            let lo = |a: f64| a.floor() - pad;
            let hi = |a: f64| a.ceil() + pad;
            let x0 = lo(t[0].x.min(t[1].x).min(t[2].x)).max(0.0);
            let x1 = hi(t[0].x.max(t[1].x).max(t[2].x)).min(w as f64 - 1.0);
            let y0 = lo(t[0].y.min(t[1].y).min(t[2].y)).max(0.0);
            let y1 = hi(t[0].y.max(t[1].y).max(t[2].y)).min(h as f64 - 1.0);
            (x1 >= x0 && y1 >= y0).then_some((t, [x0 as u32, x1 as u32, y0 as u32, y1 as u32]))
        })
        .collect();
    let band_faces = bands::bin(h, tris.iter().map(|t| t.map(|(_, [_, _, y0, y1])| (y0, y1))));
    let per_band: Vec<Vec<([u32; 2], [u32; CORNERS], [f32; CORNERS])>> = band_faces
        .par_iter()
        .enumerate()
        .map_init(Vec::new, |scratch, (b, faces)| {
            let (r0, r1) = bands::rows(b, h);
            let mut best = bands::Nearest::new(r0, r1, w);
            for &f in faces {
                let (t, [x0, x1, y0, y1]) = tris[f as usize].unwrap();
                for y in y0.max(r0)..=y1.min(r1 - 1) {
                    for x in x0..=x1 {
                        let d = dist[y as usize * wu + x as usize];
                        if d == 0 || d as u32 > RINGS {
                            continue;
                        }
                        let (d2, bc) = closest(&t, DVec2::new(x as f64 + 0.5, y as f64 + 0.5));
                        best.offer(x, y, d2, f, bc);
                    }
                }
            }
            let mut out = Vec::new();
            for ([x, y], _, face, bc) in best.found() {
                let t = &tris[face as usize].unwrap().0;
                let q = t[0] * bc[0] + t[1] * bc[1] + t[2] * bc[2];
                let off = DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - q;
                let start = SurfacePoint { face, bary: nudge(bc) };
                let Some(p) = texels::continue_past(surf, mesh, face as usize, start, off, w, h, scratch) else { continue };
                let Some(c) = look.bilinear(p) else { continue };
                let mut idx = [0u32; CORNERS];
                let mut wt = [0f32; CORNERS];
                for (k, &(tx, cw)) in c.iter().enumerate() {
                    if tx != u32::MAX && cw > 0.0 {
                        idx[k] = tx;
                        wt[k] = cw as f32;
                    }
                }
                out.push(([x, y], idx, wt));
            }
            out
        })
        .collect();
    let mut g = Gutter::default();
    for band in per_band {
        for (p, i, wt) in band {
            g.pixel.push(p);
            g.index.push(i);
            g.weight.push(wt);
        }
    }
    g
}
