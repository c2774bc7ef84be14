//! The exemplar's statistics read the way the surface network reads a texture.
//!
//! The style targets are Gram matrices of the exemplar. Read by the 2D network (`grid`, the
//! reference's way), every 3×3 tap lands exactly on a pixel. The surface network's level-0 taps
//! land wherever the texel's frame points (precompute's `taps`), which on a curved chart is
//! almost never a texel centre: on spot at 128² the largest bilinear corner weight of a tap is
//! below 0.95 for 97 % of the taps, while on the axis-aligned flat grid (the dot figure's
//! baseline) every tap lands on a centre. Bilinear reads low-pass what the network sees, so to
//! reach the exemplar's (unfiltered) statistics the optimization over-sharpens the texture:
//! dots with coloured rims, white halos and broken edges on the curved meshes, against clean
//! dots on the flat grid (docs/measures.md, stop 15).
//!
//! `rotated` reads the exemplar through the same kind of sampling: for each of
//! [`ANGLES`] frame angles θ (odd multiples of 45°/ANGLES, so none lies on the pixel axes) the
//! exemplar is resampled (Catmull–Rom) onto a square lattice turned by θ against it, that
//! lattice is a flat mesh precomputed like any surface with the frame turned back by θ
//! (`--tangents direction:cos θ,sin θ,0`), and the surface network reads it: the pattern stands
//! upright in the frame, as on the surface, but the taps fall between texels, and the deeper
//! levels' nearest taps between groups. The targets are the mean of the angles' Grams (each a
//! mean over its own locations). `grid` keeps the 2D network's reading.
//!
//! `matched` mixes the two as the tables do: with e the share of the tables'
//! level-0 taps (centre excluded) that land on a texel centre (largest corner weight ≥
//! [`EXACT`]), the targets are e·grid + (1 − e)·rotated, each reading skipped where its share
//! is 0 (an axis-aligned flat grid has e = 1 and keeps the reference's targets exactly; spot at
//! 128² has e = 0.0006, cheburashka 0.0019).

use crate::engine::{CpuEngine, Engine, Gram, Network};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::precompute::{compute, Params, TangentRule};
use super::image_io::Rgb;
use glam::{DVec2, DVec3};

/// Frame angles the rotated reading averages over.
pub const ANGLES: usize = 4;

/// Pixels kept clear of the exemplar's edge by the rotated lattice (Catmull–Rom reads two
/// pixels on either side).
const MARGIN: f64 = 2.0;

/// A level-0 tap lands on a texel centre when its largest corner weight is at least this.
pub const EXACT: f32 = 0.999;

/// How the style targets read the exemplar.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StyleSampling {
    /// Grid and rotated mixed by the tables' share of taps on texel centres (module docs).
    Matched,
    /// Through the surface network on lattices turned against the exemplar (module docs).
    Rotated,
    /// The 2D network on the exemplar's pixels (the reference's reading; the default: the
    /// others lower the dots' excess on curved meshes but raise the seam ratio, because the
    /// texture inside a chart gets smoother; docs/measures.md, stop 15).
    #[default]
    Grid,
}

impl StyleSampling {
    pub fn name(self) -> &'static str {
        match self {
            StyleSampling::Matched => "matched",
            StyleSampling::Rotated => "rotated",
            StyleSampling::Grid => "grid",
        }
    }
    /// The weight of the 2D reading in the targets at `tables`: 1 for `grid`, 0 for `rotated`,
    /// [`exact_share`] for `matched` (only then: it is a pass over level 0's tap weights).
    pub fn grid_weight(self, tables: &crate::tables::SurfaceTables) -> f64 {
        match self {
            StyleSampling::Grid => 1.0,
            StyleSampling::Rotated => 0.0,
            StyleSampling::Matched => exact_share(tables),
        }
    }
    pub fn parse(s: &str) -> Option<StyleSampling> {
        match s {
            "matched" => Some(StyleSampling::Matched),
            "rotated" => Some(StyleSampling::Rotated),
            "grid" => Some(StyleSampling::Grid),
            _ => None,
        }
    }
}

/// The share of level-0 taps (centre excluded) of `tables` whose largest corner weight is at
/// least [`EXACT`]: taps that read one texel, as the 2D network's do. 1 for tables without
/// weights (nearest taps) or without taps.
pub fn exact_share(tables: &crate::tables::SurfaceTables) -> f64 {
    use crate::tables::{CENTRE, TAPS};
    let l0 = &tables.levels[0];
    let Some(w) = l0.tap_weight else { return 1.0 };
    let c = l0.corners;
    let (mut exact, mut all) = (0u64, 0u64);
    for t in 0..l0.count {
        for k in (0..TAPS).filter(|&k| k != CENTRE) {
            let slot = &w[(t * TAPS + k) * c..][..c];
            all += 1;
            exact += (slot.iter().fold(0.0f32, |m, &v| m.max(v)) >= EXACT) as u64;
        }
    }
    if all == 0 {
        1.0
    } else {
        exact as f64 / all as f64
    }
}

/// `e·a + (1 − e)·b`, Gram by Gram.
pub fn mix(a: &[Gram], b: &[Gram], e: f64) -> Vec<Gram> {
    a.iter()
        .zip(b)
        .map(|(x, y)| Gram { channels: x.channels, data: x.data.iter().zip(&y.data).map(|(u, v)| (e * *u as f64 + (1.0 - e) * *v as f64) as f32).collect() })
        .collect()
}

/// The angle of lattice k of [`ANGLES`]: (2k + 1)·45°/ANGLES.
pub fn angle(k: usize) -> f64 {
    (2 * k + 1) as f64 * std::f64::consts::FRAC_PI_4 / ANGLES as f64
}

/// One Catmull–Rom weight.
fn cubic(t: f64) -> [f64; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [(-t3 + 2.0 * t2 - t) * 0.5, (3.0 * t3 - 5.0 * t2 + 2.0) * 0.5, (-3.0 * t3 + 4.0 * t2 + t) * 0.5, (t3 - t2) * 0.5]
}

/// The exemplar at image point `p` (pixel units, y down, pixel centres at +½), Catmull–Rom,
/// clamped to [0, 1].
fn sample(img: &Rgb, p: DVec2) -> [f32; 3] {
    let (x, y) = (p.x - 0.5, p.y - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (wx, wy) = (cubic(x - x0), cubic(y - y0));
    let mut out = [0.0f64; 3];
    for (j, wyj) in wy.iter().enumerate() {
        let yy = (y0 as i64 - 1 + j as i64).clamp(0, img.height as i64 - 1) as usize;
        for (i, wxi) in wx.iter().enumerate() {
            let xx = (x0 as i64 - 1 + i as i64).clamp(0, img.width as i64 - 1) as usize;
            let px = &img.data[(yy * img.width + xx) * 3..][..3];
            for c in 0..3 {
                out[c] += wyj * wxi * px[c] as f64;
            }
        }
    }
    out.map(|v| v.clamp(0.0, 1.0) as f32)
}

/// The largest lattice (width, height) of the exemplar's aspect that, turned by `theta` about
/// the exemplar's centre, stays [`MARGIN`] pixels inside it.
pub fn lattice_size(w: usize, h: usize, theta: f64) -> (usize, usize) {
    let (c, s) = (theta.cos().abs(), theta.sin().abs());
    let (wa, ha) = (w as f64 - 2.0 * MARGIN, h as f64 - 2.0 * MARGIN);
    let k = (wa / (w as f64 * c + h as f64 * s)).min(ha / (w as f64 * s + h as f64 * c));
    (((w as f64 * k).floor().max(0.0)) as usize, ((h as f64 * k).floor().max(0.0)) as usize)
}

/// A flat `w`×`h` rectangle in z = 0 (one world unit per texel at `w`×`h`), UV = xy / size.
fn rectangle(w: f64, h: f64) -> Mesh {
    let mut m = Mesh::default();
    for (x, y) in [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)] {
        m.positions.push(DVec3::new(x, y, 0.0));
        m.uvs.push(DVec2::new(x / w, y / h));
    }
    for t in [[0, 1, 2], [0, 2, 3]] {
        m.triangles.push(t);
        m.uv_triangles.push(t);
    }
    m
}

/// The exemplar resampled onto lattice θ: texel (x, y) (row-major, y down) reads the image at
/// centre + R(θ)·((x + ½, y + ½) − lattice centre), R turning image axes (y down).
pub fn turned(img: &Rgb, theta: f64, lw: usize, lh: usize) -> Rgb {
    let (c, s) = (theta.cos(), theta.sin());
    let (ci, cg) = (DVec2::new(img.width as f64, img.height as f64) * 0.5, DVec2::new(lw as f64, lh as f64) * 0.5);
    let mut data = Vec::with_capacity(lw * lh * 3);
    for y in 0..lh {
        for x in 0..lw {
            let g = DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - cg;
            data.extend_from_slice(&sample(img, ci + DVec2::new(c * g.x - s * g.y, s * g.x + c * g.y)));
        }
    }
    Rgb { width: lw, height: lh, data }
}

/// The style targets of `img` read by `net` on the turned lattices: the mean of their Grams.
/// `None` when a turned lattice would be smaller than the chosen layers need (an exemplar
/// barely larger than that; the caller reads it the 2D way).
pub fn rotated_grams(net: &Network, img: &Rgb) -> Result<Option<Vec<Gram>>> {
    let levels = net.levels_needed();
    let need = (1usize << (levels - 1)).max(3);
    let mut sum: Vec<Gram> = Vec::new();
    for k in 0..ANGLES {
        let theta = angle(k);
        let (lw, lh) = lattice_size(img.width, img.height, theta);
        if lw < need || lh < need {
            return Ok(None);
        }
        let lattice = turned(img, theta, lw, lh);
        // In the world (y up) the image's x axis runs along (cos θ, sin θ): the frame's T.
        let params = Params { width: lw as u32, height: lh as u32, levels, tangents: TangentRule::Direction([theta.cos(), theta.sin(), 0.0]) };
        let tables = compute(&rectangle(lw as f64, lh as f64), &params)?.tables;
        if tables.levels[0].count != lw * lh {
            return Err(Error::Internal(format!("turned lattice {lw}x{lh} has {} texels", tables.levels[0].count)));
        }
        let mut engine = CpuEngine::new(net, crate::engine::Domain::Surface(tables.view()))?;
        let g = engine.grams(&lattice.data)?;
        if sum.is_empty() {
            sum = g;
        } else {
            for (a, b) in sum.iter_mut().zip(&g) {
                a.data.iter_mut().zip(&b.data).for_each(|(x, y)| *x += y);
            }
        }
    }
    let inv = 1.0 / ANGLES as f32;
    for g in &mut sum {
        g.data.iter_mut().for_each(|x| *x *= inv);
    }
    Ok(Some(sum))
}
