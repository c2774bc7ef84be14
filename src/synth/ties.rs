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
use crate::precompute::Precompute;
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

/// Which texels are continued border texels (their point, mapped to UV through its own face,
/// lies outside their pixel's square): they stand for surface points that the texels of the
/// chart across the seam also cover.
pub fn continued(pre: &Precompute) -> Result<Vec<bool>> {
    let tables = pre.tables();
    let (w, h) = (tables.width as f64, tables.height as f64);
    let face = pre.get::<u32>("texel_triangle")?;
    let bary = pre.get::<f64>("texel_barycentric")?;
    let mesh = pre.mesh();
    if face.len() != tables.texel_pixel.len() || bary.len() != 3 * face.len() || face.iter().any(|&f| f as usize >= mesh.triangles.len()) {
        return Err(crate::error::Error::input(pre.path(), "texel sections are inconsistent"));
    }
    Ok(tables
        .texel_pixel
        .iter()
        .enumerate()
        .map(|(t, p)| {
            let uv = mesh.uv_corners(face[t] as usize);
            let b = &bary[3 * t..3 * t + 3];
            let x = (uv[0].x * b[0] + uv[1].x * b[1] + uv[2].x * b[2]) * w;
            let y = (1.0 - (uv[0].y * b[0] + uv[1].y * b[1] + uv[2].y * b[2])) * h;
            let (px, py) = (p[0] as f64, p[1] as f64);
            !(x >= px - SQUARE_EPS && x <= px + 1.0 + SQUARE_EPS && y >= py - SQUARE_EPS && y <= py + 1.0 + SQUARE_EPS)
        })
        .collect())
}

impl Ties {
    /// The ties of a precompute file's level-0 texels.
    pub fn of(pre: &Precompute) -> Result<Ties> {
        let tables = pre.tables();
        let (w, h) = (tables.width as usize, tables.height as usize);
        let pixel = tables.texel_pixel;
        let n = pixel.len();
        let face = pre.get::<u32>("texel_triangle")?;
        let bary = pre.get::<f64>("texel_barycentric")?;
        let chart = pre.get::<u32>("mesh_face_chart")?;
        let mesh = pre.mesh();
        let mut at_pixel = vec![u32::MAX; w * h];
        for (t, p) in pixel.iter().enumerate() {
            at_pixel[p[1] as usize * w + p[0] as usize] = t as u32;
        }
        // Pixel-space position of each texel's point through its own face.
        let pos = |t: usize| {
            let uv = mesh.uv_corners(face[t] as usize);
            let b = &bary[3 * t..3 * t + 3];
            let u = uv[0].x * b[0] + uv[1].x * b[1] + uv[2].x * b[2];
            let v = uv[0].y * b[0] + uv[1].y * b[1] + uv[2].y * b[2];
            (u * w as f64, (1.0 - v) * h as f64)
        };
        let continued = continued(pre)?;
        let mut ties = Ties::default();
        for t in (0..n).filter(|&t| continued[t]) {
            let (x, y) = pos(t);
            let (x, y) = (x - 0.5, y - 0.5);
            if !x.is_finite() || !y.is_finite() {
                continue;
            }
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let want = chart[face[t] as usize];
            let mut c = [(0u32, 0f64); CORNERS];
            let mut sum = 0.0;
            for (k, (ox, oy, wt)) in [(0.0, 0.0, (1.0 - fx) * (1.0 - fy)), (1.0, 0.0, fx * (1.0 - fy)), (0.0, 1.0, (1.0 - fx) * fy), (1.0, 1.0, fx * fy)]
                .into_iter()
                .enumerate()
            {
                let (cx, cy) = (x0 + ox, y0 + oy);
                if wt <= 0.0 || cx < 0.0 || cy < 0.0 || cx >= w as f64 || cy >= h as f64 {
                    continue;
                }
                let s = at_pixel[cy as usize * w + cx as usize];
                if s == u32::MAX || continued[s as usize] || chart[face[s as usize] as usize] != want {
                    continue;
                }
                c[k] = (s, wt);
                sum += wt;
            }
            if sum > 0.0 {
                ties.texel.push(t as u32);
                ties.corners.push(c.map(|(s, wt)| if wt > 0.0 { (s, (wt / sum) as f32) } else { (0, 0.0) }));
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
