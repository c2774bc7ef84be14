//! Convolution neighbourhoods: the 8 walks of a 3×3 kernel from each item, mapped back to the
//! texture (bilinear at level 0, nearest deeper), with failure replacement.
//!
//! Tap k = 3·(dy+1) + (dx+1) walks direction dx·T − dy·B (see DEVELOPERS.md) for s·|(dx, dy)|.
//! A landing point is mapped to UV through its own face's UV corners (so a walk that crossed a
//! seam reads the other chart), then to the 4 texel centres around it. Corners that are off the
//! image, unused, or used by another UV chart than the landing face's (texels merely near in
//! UV) are dropped and the rest renormalized; fractional positions within 1e-7 px of a texel
//! centre are snapped to it so that round-off never leaves 1e-13 weights behind (the whole
//! weight then sits on corner 0).

use super::trace::{Surface, SurfacePoint};
use crate::mesh::Mesh;
use crate::tables::{CENTRE, CORNERS, TAPS};
use glam::{DVec2, DVec3};

/// Grid offsets (dy, dx) of tap k.
pub fn tap_offset(k: usize) -> (i32, i32) {
    (k as i32 / 3 - 1, k as i32 % 3 - 1)
}

/// The mirrored tap of k (the opposite direction).
pub fn mirror(k: usize) -> usize {
    TAPS - 1 - k
}

/// Direction of tap k in frame (T, B) and its length factor (1 or √2).
pub fn tap_direction(k: usize, t: DVec3, b: DVec3) -> (DVec3, f64) {
    let (dy, dx) = tap_offset(k);
    let d = t * dx as f64 - b * dy as f64;
    let l = ((dx * dx + dy * dy) as f64).sqrt();
    (d / l, l)
}

/// Maps surface points to texels.
pub struct Lookup<'a> {
    pub mesh: &'a Mesh,
    pub width: u32,
    pub height: u32,
    pub at_pixel: &'a [u32],
    /// UV chart of every face.
    pub face_chart: &'a [u32],
    /// UV chart of every texel (its face's).
    pub texel_chart: &'a [u32],
}

const SNAP: f64 = 1e-7;

/// `v.floor()` for finite `v`, exact, without the libm call the baseline target makes of it
/// (no SSE4.1 `roundsd`): truncation through i64 is exact below 2^52, where every f64 with a
/// fraction lies, and the sign is copied so that −0 stays −0 as with `floor`.
#[inline]
fn floor(v: f64) -> f64 {
    if !(v.abs() < 4_503_599_627_370_496.0) {
        return v;
    }
    let t = v as i64 as f64;
    (if t > v { t - 1.0 } else { t }).copysign(v)
}

/// `v.round()` (half away from zero) for finite `v`, exact, likewise: the fraction v − trunc(v)
/// is exact in f64.
#[inline]
fn round(v: f64) -> f64 {
    if !(v.abs() < 4_503_599_627_370_496.0) {
        return v;
    }
    let t = (v as i64 as f64).copysign(v);
    if (v - t).abs() >= 0.5 { t + 1f64.copysign(v) } else { t }
}

/// The bilinear lookup of a landing point at pixel position `q` whose face is in UV chart
/// `chart`; `at(x, y)` gives the (texel, chart) at a pixel inside the image. The one
/// implementation behind [`Lookup::bilinear`] and [`Prepared::bilinear`].
#[inline]
fn bilinear_at(q: DVec2, chart: u32, width: u32, height: u32, at: impl Fn(usize, usize) -> (u32, u32)) -> Option<[(u32, f64); CORNERS]> {
    let (px, py) = (q.x - 0.5, q.y - 0.5);
    if !px.is_finite() || !py.is_finite() {
        return None;
    }
    // Snap near-integer positions onto the texel centre, so an exact landing puts all its
    // weight on corner 0 whatever the round-off side.
    let snap = |v: f64| if (v - round(v)).abs() < SNAP { round(v) } else { v };
    let (px, py) = (snap(px), snap(py));
    let (x0, y0) = (floor(px), floor(py));
    let (fx, fy) = (px - x0, py - y0);
    let mut out = [(u32::MAX, 0.0); CORNERS];
    let mut sum = 0.0;
    for (c, (ox, oy, w)) in [(0.0, 0.0, (1.0 - fx) * (1.0 - fy)), (1.0, 0.0, fx * (1.0 - fy)), (0.0, 1.0, (1.0 - fx) * fy), (1.0, 1.0, fx * fy)]
        .into_iter()
        .enumerate()
    {
        let (x, y) = (x0 + ox, y0 + oy);
        if w <= 0.0 || x < 0.0 || y < 0.0 || x >= width as f64 || y >= height as f64 {
            continue;
        }
        let (t, tc) = at(x as usize, y as usize);
        if t == u32::MAX || tc != chart {
            continue;
        }
        out[c] = (t, w);
        sum += w;
    }
    if sum <= 0.0 {
        return None;
    }
    for c in &mut out {
        c.1 /= sum;
    }
    Some(out)
}

/// The kept corner of largest weight (first on ties).
#[inline]
fn largest(c: &[(u32, f64); CORNERS]) -> Option<u32> {
    let mut best = (u32::MAX, 0.0);
    for &(t, w) in c {
        if t != u32::MAX && w > best.1 {
            best = (t, w);
        }
    }
    (best.0 != u32::MAX).then_some(best.0)
}

impl Lookup<'_> {
    /// Bilinear corners (texel, weight) of a landing point, renormalized over the kept ones;
    /// `None` when no corner is kept. Corner order: (x0,y0), (x0+1,y0), (x0,y0+1), (x0+1,y0+1).
    pub fn bilinear(&self, p: SurfacePoint) -> Option<[(u32, f64); CORNERS]> {
        let q = super::texels::pixel_of(self.mesh, p, self.width as f64, self.height as f64);
        let chart = self.face_chart[p.face as usize];
        bilinear_at(q, chart, self.width, self.height, |x, y| {
            let t = self.at_pixel[y * self.width as usize + x];
            (t, if t == u32::MAX { u32::MAX } else { self.texel_chart[t as usize] })
        })
    }

    /// The texel of a point under nearest interpolation: the kept bilinear corner of largest
    /// weight (first on ties).
    pub fn nearest(&self, p: SurfacePoint) -> Option<u32> {
        largest(&self.bilinear(p)?)
    }

    /// This lookup with its data laid out for many lookups ([`Prepared`]).
    pub fn prepared(&self) -> Prepared {
        let face = (0..self.mesh.triangles.len()).map(|f| (self.mesh.uv_corners(f), self.face_chart[f])).collect();
        let pixel = self.at_pixel.iter().map(|&t| [t, if t == u32::MAX { u32::MAX } else { self.texel_chart[t as usize] }]).collect();
        Prepared { width: self.width, height: self.height, face, pixel }
    }
}

/// A [`Lookup`] whose answers are the same bit for bit, with what one lookup reads gathered:
/// each face's UV corners beside its chart (one record instead of the UV triangle and three UV
/// vertices), and each pixel's texel beside that texel's chart (one entry instead of two arrays).
/// The walks of every level make millions of lookups, most of them missing the cache.
pub struct Prepared {
    width: u32,
    height: u32,
    face: Vec<([DVec2; 3], u32)>,
    pixel: Vec<[u32; 2]>,
}

impl Prepared {
    /// [`Lookup::bilinear`].
    #[inline]
    pub fn bilinear(&self, p: SurfacePoint) -> Option<[(u32, f64); CORNERS]> {
        let (uv, chart) = &self.face[p.face as usize];
        let q = super::texels::pixel_of_uv(uv, p.bary, self.width as f64, self.height as f64);
        bilinear_at(q, *chart, self.width, self.height, |x, y| {
            let e = self.pixel[y * self.width as usize + x];
            (e[0], e[1])
        })
    }

    /// [`Lookup::nearest`].
    #[inline]
    pub fn nearest(&self, p: SurfacePoint) -> Option<u32> {
        largest(&self.bilinear(p)?)
    }
}

/// Level-0 taps of one texel: (indices, weights) laid out [tap][corner], the world landing
/// point of each non-centre tap (`None` where the walk or the lookup failed), and whether each
/// tap was valid before replacement.
pub struct Level0Texel {
    pub index: [u32; TAPS * CORNERS],
    pub weight: [f32; TAPS * CORNERS],
    pub landing: [Option<DVec3>; TAPS],
    pub valid: [bool; TAPS],
}

/// Compute one texel's level-0 taps.
pub fn level0_texel(surf: &Surface, look: &Prepared, me: u32, start: SurfacePoint, frame: &[DVec3; 3], s: f64, scratch: &mut Vec<SurfacePoint>) -> Level0Texel {
    let mut corners: [Option<[(u32, f64); CORNERS]>; TAPS] = [None; TAPS];
    let mut landing = [None; TAPS];
    for k in 0..TAPS {
        if k == CENTRE {
            continue;
        }
        let (d, l) = tap_direction(k, frame[0], frame[1]);
        if surf.walk(start, d, s * l, 1, scratch).is_ok() {
            let end = scratch[0];
            landing[k] = Some(surf.position(end));
            corners[k] = look.bilinear(end);
            if corners[k].is_none() {
                landing[k] = None;
            }
        }
    }
    let mut out = Level0Texel { index: [me; TAPS * CORNERS], weight: [0.0; TAPS * CORNERS], landing, valid: [false; TAPS] };
    out.valid[CENTRE] = true;
    out.weight[CENTRE * CORNERS] = 1.0;
    for k in 0..TAPS {
        if k == CENTRE {
            continue;
        }
        out.valid[k] = corners[k].is_some();
        // Failed: the mirrored tap if it succeeded, else the centre (left as initialized).
        if let Some(c) = corners[k].or(corners[mirror(k)]) {
            for (ci, &(t, w)) in c.iter().enumerate() {
                if t != u32::MAX && w > 0.0 {
                    out.index[k * CORNERS + ci] = t;
                    out.weight[k * CORNERS + ci] = w as f32;
                }
            }
        } else {
            out.weight[k * CORNERS] = 1.0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{floor, round};

    /// The libm-free floor and round are std's bit for bit (signed zeros, halves, the edge of
    /// the exact-integer range), since the taps' weights must not change by a bit.
    #[test]
    fn floor_and_round_equal_std_bit_for_bit() {
        let mut v = vec![0.0, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 0.49999999999999994, -0.49999999999999994, 1e-300, -1e-300, 1023.5, -1e-7, 4503599627370495.5, -4503599627370495.5, 4503599627370496.0, 9007199254740993.0, -9007199254740993.0, 1e300, -1e300];
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..100_000 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let scale = [1.0, 1e3, 1e-3, 1e15, 4.0][(x >> 60) as usize % 5];
            v.push(((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * scale);
        }
        for &a in &v {
            assert_eq!(floor(a).to_bits(), a.floor().to_bits(), "floor({a:e})");
            assert_eq!(round(a).to_bits(), a.round().to_bits(), "round({a:e})");
        }
    }
}
