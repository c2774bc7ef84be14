//! Gram matrices (FᵀF / locations), the style loss and its gradient w.r.t. the features.
//!
//! Reductions over locations are split into fixed-size chunks whose partial Grams are summed in
//! chunk order, so the result is parallel and identical whatever the thread count.

use super::gemm;
use rayon::prelude::*;

/// Rows per partial Gram. Fixed, so that the reduction order never depends on threads.
const CHUNK: usize = 4096;

/// A C×C Gram matrix, normalized by the number of locations.
#[derive(Clone, Debug, PartialEq)]
pub struct Gram {
    pub channels: usize,
    pub data: Vec<f32>,
}

impl Gram {
    /// Gram of features `f` (`n × c` row-major).
    pub fn of(f: &[f32], n: usize, c: usize) -> Gram {
        let chunks = n.div_ceil(CHUNK).max(1);
        // Deep levels have one chunk: cut its columns too, or one worker does it alone (and
        // compute only the upper triangle).
        let blocks = gemm::col_blocks(chunks, c);
        let partials: Vec<Vec<f32>> = (0..chunks)
            .into_par_iter()
            .map(|k| {
                let (r0, r1) = (k * CHUNK, ((k + 1) * CHUNK).min(n));
                let mut g = vec![0.0f32; c * c];
                gemm::gram_sym(c, r1 - r0, &f[r0 * c..r1 * c], &mut g, blocks);
                g
            })
            .collect();
        let mut data = vec![0.0f64; c * c];
        for p in &partials {
            for (d, v) in data.iter_mut().zip(p) {
                *d += *v as f64;
            }
        }
        let inv = 1.0 / n.max(1) as f64;
        Gram { channels: c, data: data.into_iter().map(|v| (v * inv) as f32).collect() }
    }

    /// mean((self − target)²) over the C² entries.
    pub fn mse(&self, target: &Gram) -> f64 {
        let s: f64 = self.data.iter().zip(&target.data).map(|(a, b)| ((a - b) as f64).powi(2)).sum();
        s / self.data.len().max(1) as f64
    }
}

/// Add to `df` (`n × c`) the gradient of `scale · mean((G − T)²)` w.r.t. the features `f`,
/// where G = FᵀF/n: `df += f · (4·scale / (c²·n)) (G − T)` (G − T is symmetric).
pub fn add_gradient(f: &[f32], n: usize, c: usize, g: &Gram, t: &Gram, scale: f64, df: &mut [f32]) {
    add_gradient_then(f, n, c, g, t, scale, df, false)
}

/// [`add_gradient`], then the ReLU's mask of a conv output `f`: `df = 0` where `f <= 0`, on
/// each chunk of rows right after its product, while the chunk is still in cache, instead of
/// one more pass over both buffers (at 1024² a level-0 conv output is 184 MB). The same
/// element operations as the product followed by a separate mask, so the same bits.
pub fn add_gradient_masked(f: &[f32], n: usize, c: usize, g: &Gram, t: &Gram, scale: f64, df: &mut [f32]) {
    add_gradient_then(f, n, c, g, t, scale, df, true)
}

#[allow(clippy::too_many_arguments)]
fn add_gradient_then(f: &[f32], n: usize, c: usize, g: &Gram, t: &Gram, scale: f64, df: &mut [f32], mask: bool) {
    let coef = 4.0 * scale / ((c * c) as f64 * n.max(1) as f64);
    let d: Vec<f32> = g.data.iter().zip(&t.data).map(|(a, b)| ((a - b) as f64 * coef) as f32).collect();
    let rows = 1024;
    let blocks = gemm::col_blocks(n.div_ceil(rows), c);
    df[..n * c].par_chunks_mut(rows * c).zip(f[..n * c].par_chunks(rows * c)).for_each(|(dst, src)| {
        let m = src.len() / c;
        gemm::matmul_col_blocks(m, c, c, src, &d, dst, true, blocks);
        if mask {
            relu_mask(dst, src);
        }
    });
}

/// The ReLU's backward on a gradient `d` of the conv output `y`: `d = 0` where `y <= 0`. A
/// select, not a product: the same bits wherever it runs.
pub fn relu_mask(d: &mut [f32], y: &[f32]) {
    for (d, &y) in d.iter_mut().zip(y) {
        *d = if y <= 0.0 { 0.0 } else { *d };
    }
}
