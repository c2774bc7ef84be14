//! Where a network runs. A [`Domain`] knows, per level, how many locations there are, how to
//! gather a tile of 3×3 neighbourhoods (forward) and of transposed neighbourhoods (backward),
//! and how to pool to the next level and back. The engine does the arithmetic; the domain only
//! moves rows.
//!
//! Gathered tiles are row-major `rows × (TAPS · channels)`, tap-major inside a row: entry
//! `(r, t·C + c)` is channel c of tap t of location `r0 + r`. Taps follow the 3×3 kernel's
//! row-major (dy, dx) order, so tap t pairs with weight `w[o, i, t / 3, t % 3]`.

use crate::tables::{SurfaceTables, TAPS};

/// Run a gather body compiled for AVX-512F where the CPU has it, else for AVX2 where it has
/// that (checked at run time, cached by std), else as built (x86-64's baseline is SSE2, 4
/// floats a vector). AVX-512 took ~6% off the gathers' samples at 1024² (`perf record`, one
/// step, beside the AVX2 build). AVX-512F brings FMA along, but nothing is fused unless asked. The gathers' inner
/// loops are elementwise over a row's channels: each element is the same products and sums in
/// the same order whatever the vector width, and Rust never contracts `a * b + c` into a fused
/// multiply-add, so the results are the same bits on every path (the engine's tests compare
/// whole steps across thread counts and against the reference). `$f` is an associated fn of
/// [`Domain`] marked `#[inline(always)]`, so that its whole body is compiled inside the
/// `target_feature` wrapper.
macro_rules! simd {
    ($f:path; $d:expr, $level:expr, $x:expr, $c:expr, $r0:expr, $out:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f")]
            unsafe fn avx512(d: &Domain, level: usize, x: &[f32], c: usize, r0: usize, out: &mut [f32]) {
                $f(d, level, x, c, r0, out)
            }
            #[target_feature(enable = "avx2")]
            unsafe fn avx2(d: &Domain, level: usize, x: &[f32], c: usize, r0: usize, out: &mut [f32]) {
                $f(d, level, x, c, r0, out)
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F (checked just above).
                return unsafe { avx512($d, $level, $x, $c, $r0, $out) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { avx2($d, $level, $x, $c, $r0, $out) };
            }
        }
        $f($d, $level, $x, $c, $r0, $out)
    }};
}

/// A network's domain: the surface tables, or a dense `width × height` image.
#[derive(Clone, Debug)]
pub enum Domain<'a> {
    Surface(SurfaceTables<'a>),
    /// A dense image, row-major pixels (index y·width + x); each pooling halves both sides
    /// (rounding down, as 2×2 average pooling does).
    Grid { width: usize, height: usize },
}

impl Domain<'_> {
    /// Levels available (a network with p poolings needs p+1).
    pub fn levels(&self) -> usize {
        match self {
            Domain::Surface(t) => t.levels.len(),
            Domain::Grid { width, height } => {
                let (mut w, mut h, mut l) = (*width, *height, 0);
                while w >= 1 && h >= 1 {
                    l += 1;
                    w /= 2;
                    h /= 2;
                }
                l
            }
        }
    }

    /// Locations at `level`.
    pub fn count(&self, level: usize) -> usize {
        match self {
            Domain::Surface(t) => t.levels[level].count,
            Domain::Grid { .. } => {
                let (w, h) = self.grid_size(level);
                w * h
            }
        }
    }

    /// Fill `out` with the forward neighbourhoods of locations `r0..r0 + out.len() / (9c)` of
    /// the level-`level` features `x` (`count × c`). Compiled for AVX2 where the CPU has it
    /// (the same bits, see `simd!`), as are the two gathers below.
    pub fn gather_forward(&self, level: usize, x: &[f32], c: usize, r0: usize, out: &mut [f32]) {
        simd!(Domain::gather_forward_body; self, level, x, c, r0, out)
    }

    /// The transpose of [`Domain::gather_forward`]: for sources `r0..`, entry `(r, t·c + ch)` is
    /// the weighted sum of `dz[target, ch]` over every (target, tap t) whose forward
    /// neighbourhood reads that source. Then `dX = tile · Wᵀ`-per-tap is the exact gradient.
    pub fn gather_backward(&self, level: usize, dz: &[f32], c: usize, r0: usize, out: &mut [f32]) {
        simd!(Domain::gather_backward_body; self, level, dz, c, r0, out)
    }

    /// The transposed gather of per-tap products, for a conv whose input is narrower than its
    /// taps' products are wide: for sources `r0..` (`out` is `rows × c`), row `r` is the sum,
    /// over every (target, tap t, corner) whose forward neighbourhood reads the source, in slot
    /// order, of the corner's weight times `t_prod[target, t·c..(t+1)·c]`, where `t_prod`
    /// (`count × TAPS·c`) holds each target's gradient already multiplied by tap t's weights.
    /// That is the conv's input gradient itself, with `c` floats moved per slot instead of the
    /// output's channels (see `CpuEngine::conv_backward_taps`).
    pub fn gather_backward_taps(&self, level: usize, t_prod: &[f32], c: usize, r0: usize, out: &mut [f32]) {
        simd!(Domain::gather_backward_taps_body; self, level, t_prod, c, r0, out)
    }

    fn grid_size(&self, level: usize) -> (usize, usize) {
        match self {
            Domain::Grid { width, height } => (width >> level, height >> level),
            Domain::Surface(_) => unreachable!("grid_size on a surface"),
        }
    }

    /// The body of [`Domain::gather_forward`].
    #[inline(always)]
    fn gather_forward_body(&self, level: usize, x: &[f32], c: usize, r0: usize, out: &mut [f32]) {
        let rows = out.len() / (TAPS * c);
        match self {
            Domain::Surface(t) => {
                let lv = &t.levels[level];
                let k = lv.corners;
                for r in 0..rows {
                    let i = r0 + r;
                    let orow = &mut out[r * TAPS * c..(r + 1) * TAPS * c];
                    for tap in 0..TAPS {
                        let dst = &mut orow[tap * c..(tap + 1) * c];
                        let base = (i * TAPS + tap) * k;
                        let idx = &lv.tap_index[base..base + k];
                        match lv.tap_weight {
                            None => {
                                let s = idx[0] as usize * c;
                                dst.copy_from_slice(&x[s..s + c]);
                                // Nearest levels have one corner by contract; more would be a
                                // sum of unit weights.
                                for &j in &idx[1..] {
                                    let s = j as usize * c;
                                    for (d, v) in dst.iter_mut().zip(&x[s..s + c]) {
                                        *d += v;
                                    }
                                }
                            }
                            Some(w) => {
                                let w = &w[base..base + k];
                                if k == 4 {
                                    let (a, b) = (idx[0] as usize * c, idx[1] as usize * c);
                                    let (e, f) = (idx[2] as usize * c, idx[3] as usize * c);
                                    let (xa, xb) = (&x[a..a + c], &x[b..b + c]);
                                    let (xe, xf) = (&x[e..e + c], &x[f..f + c]);
                                    for j in 0..c {
                                        dst[j] = w[0] * xa[j] + w[1] * xb[j] + w[2] * xe[j] + w[3] * xf[j];
                                    }
                                } else {
                                    dst.fill(0.0);
                                    for (&j, &wj) in idx.iter().zip(w) {
                                        let s = j as usize * c;
                                        for (d, v) in dst.iter_mut().zip(&x[s..s + c]) {
                                            *d += wj * v;
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
            Domain::Grid { .. } => {
                let (w, h) = self.grid_size(level);
                grid_gather(x, (w, h), c, r0, 1, out);
            }
        }
    }

    /// The body of [`Domain::gather_backward`].
    #[inline(always)]
    fn gather_backward_body(&self, level: usize, dz: &[f32], c: usize, r0: usize, out: &mut [f32]) {
        let rows = out.len() / (TAPS * c);
        match self {
            Domain::Surface(t) => {
                let lv = &t.levels[level];
                let k = lv.corners;
                for r in 0..rows {
                    let s = r0 + r;
                    let orow = &mut out[r * TAPS * c..(r + 1) * TAPS * c];
                    let slots = &lv.back_slots[lv.back_offsets[s] as usize..lv.back_offsets[s + 1] as usize];
                    // A tap's first contribution is written, later ones added, taps that no
                    // slot reaches zeroed: no separate zero-fill pass over the tile. The sum
                    // is the same, in the same (slot) order, as 0 + v₁ + v₂ + …
                    let mut written = [false; TAPS];
                    for &slot in slots {
                        let slot = slot as usize;
                        let target = slot / (TAPS * k);
                        let tap = (slot / k) % TAPS;
                        let src = &dz[target * c..(target + 1) * c];
                        let dst = &mut orow[tap * c..(tap + 1) * c];
                        let first = !std::mem::replace(&mut written[tap], true);
                        match (lv.tap_weight, first) {
                            (None, true) => dst.copy_from_slice(src),
                            (None, false) => {
                                for (d, v) in dst.iter_mut().zip(src) {
                                    *d += v;
                                }
                            }
                            (Some(w), true) => {
                                let wt = w[slot];
                                for (d, v) in dst.iter_mut().zip(src) {
                                    *d = wt * v;
                                }
                            }
                            (Some(w), false) => {
                                let wt = w[slot];
                                for (d, v) in dst.iter_mut().zip(src) {
                                    *d += wt * v;
                                }
                            }
                        }
                    }
                    for (tap, _) in written.iter().enumerate().filter(|(_, &w)| !w) {
                        orow[tap * c..(tap + 1) * c].fill(0.0);
                    }
                }
            }
            Domain::Grid { .. } => {
                // Target p reads source p + (dx, dy) at a tap, so the transpose reads p − (dx, dy).
                let (w, h) = self.grid_size(level);
                grid_gather(dz, (w, h), c, r0, -1, out);
            }
        }
    }

    /// The body of [`Domain::gather_backward_taps`].
    #[inline(always)]
    fn gather_backward_taps_body(&self, level: usize, t_prod: &[f32], c: usize, r0: usize, out: &mut [f32]) {
        let rows = out.len() / c;
        let kt = TAPS * c;
        match self {
            Domain::Surface(t) => {
                let lv = &t.levels[level];
                let k = lv.corners;
                for r in 0..rows {
                    let s = r0 + r;
                    let orow = &mut out[r * c..(r + 1) * c];
                    orow.fill(0.0);
                    for &slot in &lv.back_slots[lv.back_offsets[s] as usize..lv.back_offsets[s + 1] as usize] {
                        let slot = slot as usize;
                        let (target, tap) = (slot / (TAPS * k), (slot / k) % TAPS);
                        let src = &t_prod[target * kt + tap * c..target * kt + (tap + 1) * c];
                        let wt = lv.tap_weight.map_or(1.0, |w| w[slot]);
                        for (d, v) in orow.iter_mut().zip(src) {
                            *d += wt * v;
                        }
                    }
                }
            }
            Domain::Grid { .. } => {
                let (w, h) = self.grid_size(level);
                for r in 0..rows {
                    let i = r0 + r;
                    let (px, py) = ((i % w) as isize, (i / w) as isize);
                    let orow = &mut out[r * c..(r + 1) * c];
                    orow.fill(0.0);
                    for tap in 0..TAPS {
                        // Target q reads p at tap (dy, dx) when q + (dx, dy) = p.
                        let (dy, dx) = (tap as isize / 3 - 1, tap as isize % 3 - 1);
                        let (qx, qy) = (px - dx, py - dy);
                        if qx >= 0 && qy >= 0 && (qx as usize) < w && (qy as usize) < h {
                            let q = qy as usize * w + qx as usize;
                            for (d, v) in orow.iter_mut().zip(&t_prod[q * kt + tap * c..q * kt + (tap + 1) * c]) {
                                *d += v;
                            }
                        }
                    }
                }
            }
        }
    }

    /// Average pooling from `level` to `level + 1`: `y` is `count(level+1) × c`.
    pub fn pool_forward(&self, level: usize, x: &[f32], c: usize, y: &mut [f32]) {
        use rayon::prelude::*;
        match self {
            Domain::Surface(t) => {
                let p = &t.poolings[level];
                y.par_chunks_mut(c).enumerate().for_each(|(g, yr)| {
                    let m = &p.members[p.offsets[g] as usize..p.offsets[g + 1] as usize];
                    yr.fill(0.0);
                    for &i in m {
                        for (d, v) in yr.iter_mut().zip(&x[i as usize * c..(i as usize + 1) * c]) {
                            *d += v;
                        }
                    }
                    let inv = 1.0 / m.len() as f32;
                    yr.iter_mut().for_each(|v| *v *= inv);
                });
            }
            Domain::Grid { .. } => {
                let (w, _) = self.grid_size(level);
                let (w2, _) = self.grid_size(level + 1);
                y.par_chunks_mut(c).enumerate().for_each(|(g, yr)| {
                    let (gx, gy) = (g % w2, g / w2);
                    let at = |x0: usize, y0: usize| (y0 * w + x0) * c;
                    let (a, b) = (at(2 * gx, 2 * gy), at(2 * gx + 1, 2 * gy));
                    let (e, f) = (at(2 * gx, 2 * gy + 1), at(2 * gx + 1, 2 * gy + 1));
                    for j in 0..c {
                        yr[j] = 0.25 * (x[a + j] + x[b + j] + x[e + j] + x[f + j]);
                    }
                });
            }
        }
    }

    /// The gradient of [`Domain::pool_forward`]: `dx` (`count(level) × c`) from `dy`.
    pub fn pool_backward(&self, level: usize, dy: &[f32], c: usize, dx: &mut [f32]) {
        use rayon::prelude::*;
        match self {
            Domain::Surface(t) => {
                let p = &t.poolings[level];
                dx.par_chunks_mut(c).enumerate().for_each(|(i, dr)| {
                    let g = p.group_of[i] as usize;
                    let inv = 1.0 / (p.offsets[g + 1] - p.offsets[g]) as f32;
                    for (d, v) in dr.iter_mut().zip(&dy[g * c..(g + 1) * c]) {
                        *d = inv * v;
                    }
                });
            }
            Domain::Grid { .. } => {
                let (w, _) = self.grid_size(level);
                let (w2, h2) = self.grid_size(level + 1);
                dx.par_chunks_mut(c).enumerate().for_each(|(i, dr)| {
                    let (gx, gy) = ((i % w) / 2, (i / w) / 2);
                    if gx < w2 && gy < h2 {
                        let g = gy * w2 + gx;
                        for (d, v) in dr.iter_mut().zip(&dy[g * c..(g + 1) * c]) {
                            *d = 0.25 * v;
                        }
                    } else {
                        // Rows and columns that 2×2 pooling drops (odd sizes) get no gradient.
                        dr.fill(0.0);
                    }
                });
            }
        }
    }
}

/// The 2D 3×3 gather with zero padding on a `w × h` row-major grid: for rows `r0..`, tap
/// (dy, dx) of row p copies `x` at p + sign·(dx, dy) (sign 1: the forward neighbourhood;
/// −1: its transpose, for the backward pass).
#[inline(always)]
fn grid_gather(x: &[f32], (w, h): (usize, usize), c: usize, r0: usize, sign: isize, out: &mut [f32]) {
    let rows = out.len() / (TAPS * c);
    for r in 0..rows {
        let i = r0 + r;
        let (px, py) = ((i % w) as isize, (i / w) as isize);
        let orow = &mut out[r * TAPS * c..(r + 1) * TAPS * c];
        for tap in 0..TAPS {
            let (dy, dx) = (tap as isize / 3 - 1, tap as isize % 3 - 1);
            let (nx, ny) = (px + sign * dx, py + sign * dy);
            let dst = &mut orow[tap * c..(tap + 1) * c];
            if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                let s = (ny as usize * w + nx as usize) * c;
                dst.copy_from_slice(&x[s..s + c]);
            } else {
                dst.fill(0.0);
            }
        }
    }
}
