//! Moving a texture from one resolution's texels to another's, through the shared UV layout.
//!
//! Both resolutions come from the same unwrapped mesh, so a texel's centre has the same uv at
//! either resolution: fine texel (x, y) of a W×H texture sits at coarse pixel coordinates
//! ((x+½)·Wc/W − ½, (y+½)·Hc/H − ½). Its value is the bilinear interpolation of the four coarse
//! texels around that point, using only corners that are used texels *of the same UV chart*
//! (weights renormalized over those), so colours never leak across a seam in the atlas, where
//! neighbouring pixels can belong to far-apart parts of the surface. On a flat, fully used
//! grid this is exactly the ordinary bilinear upsampling (half-pixel centres, edges clamped, as
//! PyTorch's `interpolate(…, align_corners=False)`).
//!
//! Fine texels with no such corner (a chart border that the coarse raster missed, a chart too
//! small to have coarse texels) are filled from their surface neighbours: ring by ring over
//! the fine texel graph (the level-0 taps, which cross seams on the surface), each new texel
//! takes the mean of its already-filled neighbours. Texels no ring reaches (a component with
//! no coarse value at all) keep the caller's fallback value.
//!
//! Every output texel is computed by one task from read-only inputs, and each ring reads only
//! the previous rings, so the result is the same whatever the thread count.

use crate::tables::{Level, CENTRE, TAPS};
use rayon::prelude::*;

/// Where a resolution's used texels are: the texture size, each texel's pixel (row 0 at the
/// top) and each texel's UV chart.
#[derive(Clone, Copy, Debug)]
pub struct Layout<'a> {
    pub width: u32,
    pub height: u32,
    pub pixel: &'a [[u32; 2]],
    pub chart: &'a [u32],
}

/// Surface neighbours of each texel (CSR), the rings of the fill walk over.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Neighbours {
    pub offsets: Vec<u32>,
    pub items: Vec<u32>,
}

impl Neighbours {
    /// The texels each level-0 texel's non-centre taps read (corners of nonzero weight),
    /// ascending, without itself.
    pub fn of_level0(level: &Level) -> Neighbours {
        let per = TAPS * level.corners;
        let mut offsets = Vec::with_capacity(level.count + 1);
        offsets.push(0u32);
        let mut items = Vec::new();
        let mut row = Vec::with_capacity(per);
        for t in 0..level.count {
            row.clear();
            for tap in (0..TAPS).filter(|&k| k != CENTRE) {
                for c in 0..level.corners {
                    let slot = t * per + tap * level.corners + c;
                    let w = level.tap_weight.map_or(1.0, |w| w[slot]);
                    let j = level.tap_index[slot];
                    if w > 0.0 && j as usize != t {
                        row.push(j);
                    }
                }
            }
            row.sort_unstable();
            row.dedup();
            items.extend_from_slice(&row);
            offsets.push(items.len() as u32);
        }
        Neighbours { offsets, items }
    }

    fn row(&self, i: usize) -> &[u32] {
        &self.items[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

/// What [`transfer`] did, for the log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TransferStats {
    /// Fine texels interpolated from coarse texels of their chart.
    pub interpolated: usize,
    /// Fine texels filled from surface neighbours.
    pub filled: usize,
    /// Fine texels no ring reached (they keep the fallback).
    pub unreached: usize,
}

/// The coarse texture `rgb` (`coarse texels × 3`) on the fine texels; `fallback` (`fine texels
/// × 3`) is kept where neither interpolation nor the neighbour fill gives a value.
pub fn transfer(coarse: &Layout, rgb: &[f32], fine: &Layout, neighbours: &Neighbours, fallback: &[f32]) -> (Vec<f32>, TransferStats) {
    let (cw, ch) = (coarse.width as usize, coarse.height as usize);
    let nf = fine.pixel.len();
    assert_eq!(rgb.len(), coarse.pixel.len() * 3, "transfer: coarse texture size");
    assert_eq!(fallback.len(), nf * 3, "transfer: fallback size");
    assert_eq!(neighbours.offsets.len(), nf + 1, "transfer: neighbour table size");
    const NONE: u32 = u32::MAX;
    let mut at = vec![NONE; cw * ch];
    for (t, p) in coarse.pixel.iter().enumerate() {
        at[p[1] as usize * cw + p[0] as usize] = t as u32;
    }
    let sx = cw as f64 / fine.width as f64;
    let sy = ch as f64 / fine.height as f64;
    let mut out = fallback.to_vec();
    let mut done: Vec<bool> = out
        .par_chunks_mut(3)
        .enumerate()
        .map(|(t, o)| {
            let [x, y] = fine.pixel[t];
            let cx = (x as f64 + 0.5) * sx - 0.5;
            let cy = (y as f64 + 0.5) * sy - 0.5;
            let (x0, y0) = (cx.floor(), cy.floor());
            let (fx, fy) = (cx - x0, cy - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let mut acc = [0.0f64; 3];
            let mut wsum = 0.0f64;
            for (dy, wy) in [(0i64, 1.0 - fy), (1, fy)] {
                for (dx, wx) in [(0i64, 1.0 - fx), (1, fx)] {
                    let (px, py) = (x0 + dx, y0 + dy);
                    let w = wx * wy;
                    if w <= 0.0 || px < 0 || py < 0 || px >= cw as i64 || py >= ch as i64 {
                        continue;
                    }
                    let c = at[py as usize * cw + px as usize];
                    if c == NONE || coarse.chart[c as usize] != fine.chart[t] {
                        continue;
                    }
                    for k in 0..3 {
                        acc[k] += w * rgb[c as usize * 3 + k] as f64;
                    }
                    wsum += w;
                }
            }
            if wsum > 0.0 {
                for k in 0..3 {
                    o[k] = (acc[k] / wsum) as f32;
                }
                true
            } else {
                false
            }
        })
        .collect();
    let mut stats = TransferStats { interpolated: done.iter().filter(|&&d| d).count(), ..Default::default() };

    // The fill, ring by ring: a ring reads only texels done before it.
    loop {
        let ring: Vec<(usize, [f32; 3])> = (0..nf)
            .into_par_iter()
            .filter(|&t| !done[t])
            .filter_map(|t| {
                let mut acc = [0.0f64; 3];
                let mut n = 0usize;
                for &j in neighbours.row(t) {
                    if done[j as usize] {
                        for k in 0..3 {
                            acc[k] += out[j as usize * 3 + k] as f64;
                        }
                        n += 1;
                    }
                }
                (n > 0).then(|| (t, acc.map(|a| (a / n as f64) as f32)))
            })
            .collect();
        if ring.is_empty() {
            break;
        }
        stats.filled += ring.len();
        for (t, v) in ring {
            out[t * 3..t * 3 + 3].copy_from_slice(&v);
            done[t] = true;
        }
    }
    stats.unreached = nf - stats.interpolated - stats.filled;
    (out, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(w: u32, h: u32) -> Vec<[u32; 2]> {
        (0..h).flat_map(|y| (0..w).map(move |x| [x, y])).collect()
    }

    #[test]
    fn unreached_texels_keep_the_fallback_and_rings_fill_the_rest() {
        // Coarse 1×1 of chart 0; fine 2×1: texel 0 of chart 1 (no same-chart corner), texel 1
        // of chart 0. Texel 0 is filled from its neighbour 1; a lone texel keeps its fallback.
        let cp = grid(1, 1);
        let coarse = Layout { width: 1, height: 1, pixel: &cp, chart: &[0] };
        let fp = vec![[0, 0], [1, 0], [0, 1]];
        let fine = Layout { width: 2, height: 2, pixel: &fp, chart: &[1, 0, 2] };
        let nb = Neighbours { offsets: vec![0, 1, 2, 2], items: vec![1, 0] };
        let (out, st) = transfer(&coarse, &[0.5, 0.25, 1.0], &fine, &nb, &[9.0; 9]);
        assert_eq!(out, vec![0.5, 0.25, 1.0, 0.5, 0.25, 1.0, 9.0, 9.0, 9.0]);
        assert_eq!(st, TransferStats { interpolated: 1, filled: 1, unreached: 1 });
    }
}
