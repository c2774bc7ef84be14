//! Border texels tied to the surface they stand for.
//!
//! A *continued* border texel (its centre lies outside its chart; precompute gave it the point
//! reached by continuing the chart past its border, which lies in the chart across the seam;
//! docs/precompute-format.md) is not a free variable of the optimization: its value is the
//! bilinear read of the other chart's free texels at its point, so both sides of a seam read
//! one function there. Left free (as before), such texels drifted from what the other side
//! shows (fandisk at 256², 60 steps: seam ratio 1.158 free, 1.125 tied).
//!
//! The tie is a fixed linear map x = P·y from the free texels y to all texels x, applied as a
//! reparameterization: the engine sees P·y, and the gradient it returns for a tied texel is
//! handed to its corners through Pᵀ (then zeroed), so the loss and its gradient are exact for y
//! and the surface CNN is unchanged. Both passes run sequentially in tied-texel order, so the
//! sums are the same bits whatever the thread count.
//!
//! Which texels are tied, from the tables alone (no format change): texel t is continued when
//! its surface point, mapped to UV through its own face, lies outside its pixel's square (an
//! in-chart texel's point is its centre; a border texel whose walk stopped keeps its nudged
//! closest point, inside the square). Its corners are the bilinear corners of that UV position
//! that are used, not continued themselves, and in the chart of the face the point lies on (as
//! for a level-0 tap); renormalized. A continued texel with no such corner stays free.

use crate::engine::{Engine, Gram, Loss, Objective};
use crate::error::Result;
use crate::precompute::trace::SurfacePoint;
use crate::precompute::{taps, texels, Precompute};
use crate::tables::CORNERS;

/// The tie of one resolution's tables: tied texels ascending, each with its corners (texel,
/// weight; weight 0 for an unused slot, the weights sum to 1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ties {
    pub texel: Vec<u32>,
    pub corners: Vec<[(u32, f32); CORNERS]>,
}

/// Slack for "inside the pixel's square" (pixels): round-off of a barycentric point.
const SQUARE_EPS: f64 = 1e-6;

/// Pixel-space position (x right, y down; texel t's square is [px, px+1] × [py, py+1]) of
/// every texel's point, through its own face.
fn positions(pre: &Precompute) -> Result<Vec<(f64, f64)>> {
    let tables = pre.tables();
    let (w, h) = (tables.width as f64, tables.height as f64);
    let face = pre.get::<u32>("texel_triangle")?;
    let bary = pre.get::<f64>("texel_barycentric")?;
    let mesh = pre.mesh();
    if face.len() != tables.texel_pixel.len() || bary.len() != 3 * face.len() || face.iter().any(|&f| f as usize >= mesh.triangles.len()) {
        return Err(crate::error::Error::input(pre.path(), "texel sections are inconsistent"));
    }
    Ok((0..face.len())
        .map(|t| {
            let q = texels::pixel_of(&mesh, SurfacePoint { face: face[t], bary: [bary[3 * t], bary[3 * t + 1], bary[3 * t + 2]] }, w, h);
            (q.x, q.y)
        })
        .collect())
}

/// Which texels are continued border texels (their point, mapped to UV through its own face,
/// lies outside their pixel's square): they stand for surface points that the texels of the
/// chart across the seam also cover.
pub fn continued(pre: &Precompute) -> Result<Vec<bool>> {
    let pixel = pre.tables().texel_pixel;
    Ok(positions(pre)?
        .into_iter()
        .zip(pixel)
        .map(|((x, y), p)| {
            let (px, py) = (p[0] as f64, p[1] as f64);
            !(x >= px - SQUARE_EPS && x <= px + 1.0 + SQUARE_EPS && y >= py - SQUARE_EPS && y <= py + 1.0 + SQUARE_EPS)
        })
        .collect())
}

impl Ties {
    /// The ties of a precompute file's level-0 texels: each continued texel's corners are the
    /// level-0 taps' bilinear lookup ([`taps::Lookup::bilinear`]) of its point, with continued
    /// texels kept out of the corners (they are given no chart).
    pub fn of(pre: &Precompute) -> Result<Ties> {
        let tables = pre.tables();
        let (w, h) = (tables.width, tables.height);
        let face = pre.get::<u32>("texel_triangle")?;
        let bary = pre.get::<f64>("texel_barycentric")?;
        let face_chart = pre.get::<u32>("mesh_face_chart")?;
        let mesh = pre.mesh();
        let continued = continued(pre)?;
        let mut at_pixel = vec![u32::MAX; w as usize * h as usize];
        for (t, p) in tables.texel_pixel.iter().enumerate() {
            at_pixel[p[1] as usize * w as usize + p[0] as usize] = t as u32;
        }
        let texel_chart: Vec<u32> = (0..face.len()).map(|t| if continued[t] { u32::MAX } else { face_chart[face[t] as usize] }).collect();
        let look = taps::Lookup { mesh: &mesh, width: w, height: h, at_pixel: &at_pixel, face_chart: &face_chart, texel_chart: &texel_chart };
        let mut ties = Ties::default();
        for t in (0..face.len()).filter(|&t| continued[t]) {
            let point = SurfacePoint { face: face[t], bary: [bary[3 * t], bary[3 * t + 1], bary[3 * t + 2]] };
            if let Some(c) = look.bilinear(point) {
                ties.texel.push(t as u32);
                ties.corners.push(c.map(|(s, wt)| if s != u32::MAX && wt > 0.0 { (s, wt as f32) } else { (0, 0.0) }));
            }
        }
        Ok(ties)
    }

    /// x ← P·x: every tied texel takes the read of its corners (RGB, `x.len() = 3·texels`).
    pub fn apply(&self, x: &mut [f32]) {
        for (&t, c) in self.texel.iter().zip(&self.corners) {
            for ch in 0..3 {
                x[t as usize * 3 + ch] = c.iter().map(|&(s, wt)| wt * x[s as usize * 3 + ch]).sum();
            }
        }
    }

    /// g ← Pᵀ·g: every tied texel's gradient goes to its corners and is then zeroed.
    pub fn transpose(&self, g: &mut [f32]) {
        for (&t, c) in self.texel.iter().zip(&self.corners) {
            for ch in 0..3 {
                let gt = g[t as usize * 3 + ch];
                for &(s, wt) in c {
                    if wt > 0.0 {
                        g[s as usize * 3 + ch] += wt * gt;
                    }
                }
                g[t as usize * 3 + ch] = 0.0;
            }
        }
    }
}

/// An engine seen through the tie: its input is the free texels (tied ones are ignored and
/// re-derived), its gradient the gradient with respect to them.
pub struct Tied<'a, E: Engine + ?Sized> {
    pub inner: &'a mut E,
    pub ties: &'a Ties,
    buf: Vec<f32>,
}

impl<'a, E: Engine + ?Sized> Tied<'a, E> {
    pub fn new(inner: &'a mut E, ties: &'a Ties) -> Self {
        Tied { inner, ties, buf: Vec::new() }
    }

    fn tied(&mut self, rgb: &[f32]) -> Vec<f32> {
        let mut x = std::mem::take(&mut self.buf);
        x.clear();
        x.extend_from_slice(rgb);
        self.ties.apply(&mut x);
        x
    }
}

impl<E: Engine + ?Sized> Engine for Tied<'_, E> {
    fn locations(&self) -> usize {
        self.inner.locations()
    }
    fn grams(&mut self, rgb: &[f32]) -> Result<Vec<Gram>> {
        let x = self.tied(rgb);
        let r = self.inner.grams(&x);
        self.buf = x;
        r
    }
    fn content_features(&mut self, rgb: &[f32]) -> Result<Vec<Vec<f32>>> {
        let x = self.tied(rgb);
        let r = self.inner.content_features(&x);
        self.buf = x;
        r
    }
    fn loss_grad(&mut self, rgb: &[f32], objective: &Objective, grad: &mut [f32]) -> Result<Loss> {
        let x = self.tied(rgb);
        let r = self.inner.loss_grad(&x, objective, grad);
        self.buf = x;
        let r = r?;
        self.ties.transpose(grad);
        Ok(r)
    }
}
