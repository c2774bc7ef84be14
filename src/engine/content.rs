//! The content term of the style-transfer objective (Gatys et al.; the paper's Sec. 4): the
//! mean squared difference between a layer's features on the optimized texture and fixed
//! features of the content texture, and its gradient w.r.t. those features.
//!
//! Like [`super::gram`], reductions run over fixed-size chunks summed in chunk order (f64), so
//! the value is the same whatever the thread count.

use rayon::prelude::*;

/// Entries per partial sum. Fixed, so the reduction order never depends on threads.
const CHUNK: usize = 1 << 16;

/// mean((f − p)²) over all entries (`f` and `p` of equal length).
pub fn mse(f: &[f32], p: &[f32]) -> f64 {
    debug_assert_eq!(f.len(), p.len());
    let partials: Vec<f64> = f
        .par_chunks(CHUNK)
        .zip(p.par_chunks(CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum())
        .collect();
    partials.iter().sum::<f64>() / f.len().max(1) as f64
}

/// Add to `df` the gradient of `scale · mean((f − p)²)` w.r.t. `f`: `2·scale/len · (f − p)`.
pub fn add_gradient(f: &[f32], p: &[f32], scale: f64, df: &mut [f32]) {
    let coef = (2.0 * scale / f.len().max(1) as f64) as f32;
    df[..f.len()].par_chunks_mut(CHUNK).zip(f.par_chunks(CHUNK).zip(p.par_chunks(CHUNK))).for_each(|(d, (a, b))| {
        for ((d, x), y) in d.iter_mut().zip(a).zip(b) {
            *d += coef * (x - y);
        }
    });
}
