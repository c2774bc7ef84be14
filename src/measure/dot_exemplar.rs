//! A dense exemplar of round dots, generated (no file to ship or download): the dot benchmark's
//! style image. The bundled `dots.png` is sparse (its dots cover a quarter of it, in one
//! cluster) and its dots are two-coloured (a dark rim around a light centre), so a 128²
//! texture held 12–31 dots and the figure could not resolve a difference of 0.05 in aspect
//! (docs/measures.md). Here: equal discs of one colour on a plain ground, on a hexagonal
//! lattice with each centre jittered (so the synthesis copies no lattice direction), covering
//! about 35 % of the image.
//!
//! Deterministic: the jitter is a hash of the lattice cell and `seed` (SplitMix64), not a
//! random generator whose stream could change with a crate version; edges antialiased by 4×4
//! supersampling. Same arguments, same bytes.

use crate::synth::image_io::Rgb;

/// The dot and ground colours (RGB in [0, 1]): a dark violet on an off-white, far apart in
/// every channel, so the measure's distance-from-ground threshold separates them cleanly.
pub const DOT: [f32; 3] = [0.42, 0.16, 0.58];
pub const GROUND: [f32; 3] = [0.96, 0.95, 0.91];

/// The generator's parameters, in exemplar pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DotExemplar {
    pub size: usize,
    pub radius: f64,
    /// Distance between neighbouring lattice centres.
    pub pitch: f64,
    /// Each centre moves by up to this fraction of the pitch along x and along y.
    pub jitter: f64,
    pub seed: u64,
}

impl Default for DotExemplar {
    /// The benchmark's exemplar: 256² pixels, dots of radius 5 at pitch 16 (about 290 dots,
    /// 35 % cover), jitter 0.08 (the dots never touch: two neighbours come at most
    /// 2·√2·0.08·16 = 3.6 px closer, leaving a gap of 2.4 px or more).
    fn default() -> Self {
        DotExemplar { size: 256, radius: 5.0, pitch: 16.0, jitter: 0.08, seed: 0 }
    }
}

/// SplitMix64's finalizer: a well-mixed 64-bit hash.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in [−1, 1) from the hash of (cell, axis, seed).
fn unit(i: i64, j: i64, axis: u64, seed: u64) -> f64 {
    let h = mix(mix(mix(seed ^ axis.wrapping_mul(0x632B_E59B_D9B4_E019)) ^ i as u64) ^ j as u64);
    (h >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

impl DotExemplar {
    /// The dot centres (pixel coordinates, y down) whose discs reach into the image.
    pub fn centres(&self) -> Vec<[f64; 2]> {
        let (p, row) = (self.pitch, self.pitch * 3f64.sqrt() / 2.0);
        let reach = self.radius + self.jitter * p;
        let rows = (self.size as f64 / row).ceil() as i64 + 1;
        let cols = (self.size as f64 / p).ceil() as i64 + 1;
        let mut out = Vec::new();
        for j in -1..=rows {
            for i in -1..=cols {
                let x = (i as f64 + if j % 2 != 0 { 0.5 } else { 0.0 }) * p + self.jitter * p * unit(i, j, 0, self.seed);
                let y = j as f64 * row + self.jitter * p * unit(i, j, 1, self.seed);
                let n = self.size as f64;
                if x > -reach && x < n + reach && y > -reach && y < n + reach {
                    out.push([x, y]);
                }
            }
        }
        out
    }

    /// The exemplar image.
    pub fn image(&self) -> Rgb {
        let n = self.size;
        let mut cover = vec![0.0f32; n * n];
        let r2 = self.radius * self.radius;
        const SUB: usize = 4;
        for [cx, cy] in self.centres() {
            let (x0, x1) = (((cx - self.radius).floor().max(0.0)) as usize, ((cx + self.radius).ceil().min(n as f64)) as usize);
            let (y0, y1) = (((cy - self.radius).floor().max(0.0)) as usize, ((cy + self.radius).ceil().min(n as f64)) as usize);
            for y in y0..y1 {
                for x in x0..x1 {
                    let mut k = 0;
                    for sy in 0..SUB {
                        for sx in 0..SUB {
                            let (px, py) = (x as f64 + (sx as f64 + 0.5) / SUB as f64, y as f64 + (sy as f64 + 0.5) / SUB as f64);
                            k += ((px - cx).powi(2) + (py - cy).powi(2) <= r2) as usize;
                        }
                    }
                    let c = &mut cover[y * n + x];
                    *c = (*c + k as f32 / (SUB * SUB) as f32).min(1.0);
                }
            }
        }
        let data = cover.iter().flat_map(|&a| (0..3).map(move |c| GROUND[c] + a * (DOT[c] - GROUND[c]))).collect();
        Rgb { width: n, height: n, data }
    }
}
