//! Packing charts into one `N×N` atlas, at one texel density for the whole mesh.
//!
//! Why not xatlas's own packer (0.1.3, the version `xatlas-rs` vendors): it scales each chart
//! by `surface area / UV area` instead of its square root, so texel density differs from chart
//! to chart (area distortion 1.5–5 on the test meshes); it "rotates" charts by swapping u and v,
//! which mirrors them; it tests placement with its own rasterization rather than our texel
//! rules; and its random placement leaves 40–60 % of a 1024² atlas used. No
//! crate packs arbitrary shapes on a texel grid (rectangle packers waste the space around
//! non-rectangular charts), so this module does it:
//!
//! 1. Each chart's parameterization (from xatlas) is scaled to world units (UV area = surface
//!    area), unmirrored if its winding is reversed, and turned a quarter (a true rotation)
//!    when taller than wide.
//! 2. For a density `d` (texels per world unit), each chart is rasterized with the touch rule of
//!    [`crate::mesh::raster`] (a superset of the texels precompute uses) into a bitmask, which is dilated by the padding `P`.
//! 3. Charts, tallest first, go where the dilated mask meets no texel of the charts already
//!    placed (so any two charts keep `P` free texels between them and never share one),
//!    upright or turned a quarter, whichever keeps the chart's lower edge higher (the first
//!    such position top to bottom, left to right).
//! 4. `d` is bisected to the largest value at which every chart fits.

use crate::error::{Error, Result};
use crate::mesh::{raster, Mesh};
use glam::DVec2;

/// One chart, in world units: its faces and their corner coordinates.
#[derive(Clone, Debug)]
pub struct Chart {
    pub faces: Vec<u32>,
    /// Per face of `faces`, the three corners in world-unit 2D coordinates (v up), with the
    /// chart's lower-left corner at the origin.
    pub corners: Vec<[DVec2; 3]>,
    /// Extent (width ≥ height after orientation) in world units.
    pub extent: DVec2,
    pub area: f64,
}

impl Chart {
    /// Build from per-face corner UVs in any similarity frame: scale to world units, fix the
    /// winding, turn to landscape, move to the origin.
    pub fn new(mesh: &Mesh, faces: Vec<u32>, mut uv: Vec<[DVec2; 3]>) -> Chart {
        let area: f64 = faces.iter().map(|&f| mesh.face_area(f as usize)).sum();
        let signed: f64 = uv.iter().map(|[a, b, c]| 0.5 * (*b - *a).perp_dot(*c - *a)).sum();
        if signed < 0.0 {
            for t in uv.iter_mut() {
                for p in t.iter_mut() {
                    p.x = -p.x;
                }
            }
        }
        let (lo, hi) = bounds(&uv);
        let ext = hi - lo;
        if ext.y > ext.x {
            // Quarter turn (x, y) → (y, −x): a rotation, so the winding is kept.
            for t in uv.iter_mut() {
                for p in t.iter_mut() {
                    *p = DVec2::new(p.y, -p.x);
                }
            }
        }
        let uv_area = signed.abs();
        let (lo, hi) = bounds(&uv);
        let scale = if uv_area > 1e-300 && uv_area.is_finite() {
            (area / uv_area).sqrt()
        } else {
            // A chart flattened to a segment or a point: give it its surface's size.
            let e = (hi - lo).max_element();
            if e > 0.0 { area.sqrt() / e } else { 1.0 }
        };
        for t in uv.iter_mut() {
            for p in t.iter_mut() {
                *p = (*p - lo) * scale;
            }
        }
        Chart { faces, corners: uv, extent: (hi - lo) * scale, area }
    }
}

impl Chart {
    /// The chart turned a quarter (a rotation: (x, y) → (y, ext.x − x)), back at the origin.
    pub fn rotated(&self) -> Chart {
        let corners = self.corners.iter().map(|t| t.map(|p| DVec2::new(p.y, self.extent.x - p.x))).collect();
        Chart { faces: self.faces.clone(), corners, extent: DVec2::new(self.extent.y, self.extent.x), area: self.area }
    }
}

fn bounds(uv: &[[DVec2; 3]]) -> (DVec2, DVec2) {
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for t in uv {
        for p in t {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    if !lo.is_finite() {
        return (DVec2::ZERO, DVec2::ZERO);
    }
    (lo, hi)
}

/// A chart rasterized at one density: raw and dilated row bitmasks.
struct Mask {
    h: usize,
    words: usize,
    rows: Vec<u64>,
    /// Dilated by P on every side: (w + 2P) × (h + 2P).
    dw: usize,
    dh: usize,
    dwords: usize,
    drows: Vec<u64>,
    /// Per dilated row, its longest run of set bits (a placement needs a free run as long).
    need: Vec<u32>,
    /// Offset of the chart's origin inside the raw mask, in texels.
    offset: DVec2,
}

fn set(rows: &mut [u64], words: usize, x: usize, y: usize) {
    rows[y * words + x / 64] |= 1u64 << (x % 64);
}

fn get(rows: &[u64], words: usize, x: usize, y: usize) -> bool {
    rows[y * words + x / 64] >> (x % 64) & 1 == 1
}

fn longest_run(row: &[u64], bits: usize, ones: bool) -> u32 {
    let (mut best, mut cur) = (0u32, 0u32);
    for x in 0..bits {
        let b = row[x / 64] >> (x % 64) & 1 == 1;
        if b == ones {
            cur += 1;
            best = best.max(cur);
        } else {
            cur = 0;
        }
    }
    best
}

impl Mask {
    fn new(chart: &Chart, d: f64, pad: usize) -> Mask {
        let e = chart.extent * d;
        // Centre the chart in the fewest whole texels that hold it; the offset is > 0 so no
        // corner lies on the mask's left or top edge.
        let wr = (e.x + 1e-9).ceil().max(1.0);
        let hr = (e.y + 1e-9).ceil().max(1.0);
        let offset = DVec2::new((wr - e.x) / 2.0, (hr - e.y) / 2.0);
        let (w, h) = (wr as usize, hr as usize);
        let words = w.div_ceil(64);
        let mut rows = vec![0u64; words * h];
        for t in &chart.corners {
            // Pixel space: x right, y down; the chart's v grows upwards.
            let px = t.map(|p| DVec2::new(offset.x + p.x * d, hr - (offset.y + p.y * d)));
            raster::for_each_texel_px(px, w as u32, h as u32, |x, y| set(&mut rows, words, x as usize, y as usize));
        }
        let (dw, dh) = (w + 2 * pad, h + 2 * pad);
        let dwords = dw.div_ceil(64);
        // Horizontal dilation into the wider rows, then vertical.
        let mut hrows = vec![0u64; dwords * h];
        for y in 0..h {
            for x in 0..w {
                if get(&rows, words, x, y) {
                    for xx in x..=x + 2 * pad {
                        set(&mut hrows, dwords, xx, y);
                    }
                }
            }
        }
        let mut drows = vec![0u64; dwords * dh];
        for y in 0..h {
            for yy in y..=y + 2 * pad {
                for k in 0..dwords {
                    drows[yy * dwords + k] |= hrows[y * dwords + k];
                }
            }
        }
        let need = (0..dh).map(|y| longest_run(&drows[y * dwords..(y + 1) * dwords], dw, true)).collect();
        Mask { h, words, rows, dw, dh, dwords, drows, need, offset }
    }
}

/// The atlas being filled: occupancy of raw chart texels on a canvas with a free margin of P
/// around the N×N atlas, so dilated masks may hang over the atlas edge.
struct Canvas {
    size: usize,
    words: usize,
    rows: Vec<u64>,
    free_run: Vec<u32>,
}

impl Canvas {
    fn new(size: usize) -> Canvas {
        let words = size.div_ceil(64) + 2;
        Canvas { size, words, rows: vec![0; words * size], free_run: vec![size as u32; size] }
    }

    /// 64 canvas bits of row `y` starting at bit `x`.
    #[inline]
    fn bits(&self, y: usize, x: usize) -> u64 {
        let i = y * self.words + x / 64;
        let s = x % 64;
        if s == 0 { self.rows[i] } else { (self.rows[i] >> s) | (self.rows[i + 1] << (64 - s)) }
    }

    fn fits(&self, m: &Mask, x: usize, y: usize) -> bool {
        // The middle row first: in a filling atlas most candidates fail there.
        let mid = m.dh / 2;
        let row_ok = |r: usize| {
            (0..m.dwords).all(|k| {
                let want = m.drows[r * m.dwords + k];
                want == 0 || self.bits(y + r, x + 64 * k) & want == 0
            })
        };
        row_ok(mid) && (0..m.dh).all(|r| r == mid || row_ok(r))
    }

    /// First position (row-major) where the dilated mask fits.
    fn find(&self, m: &Mask) -> Option<(usize, usize)> {
        if m.dw > self.size || m.dh > self.size {
            return None;
        }
        for y in 0..=self.size - m.dh {
            if (0..m.dh).any(|r| self.free_run[y + r] < m.need[r]) {
                continue;
            }
            for x in 0..=self.size - m.dw {
                if self.fits(m, x, y) {
                    return Some((x, y));
                }
            }
        }
        None
    }

    /// Mark the raw mask's texels, its origin at canvas (x, y).
    fn put(&mut self, m: &Mask, x: usize, y: usize) {
        for r in 0..m.h {
            let cy = y + r;
            for k in 0..m.words {
                let w = m.rows[r * m.words + k];
                if w == 0 {
                    continue;
                }
                let bx = x + 64 * k;
                let i = cy * self.words + bx / 64;
                let s = bx % 64;
                self.rows[i] |= w << s;
                if s > 0 {
                    self.rows[i + 1] |= w >> (64 - s);
                }
            }
            self.free_run[cy] = longest_run(&self.rows[cy * self.words..(cy + 1) * self.words], self.size, false);
        }
    }
}

/// A packing: per chart, whether it is turned and its density-scaled origin in atlas pixels.
struct Placement {
    turned: Vec<bool>,
    origin: Vec<DVec2>,
}

/// Try to pack every chart at density `d`; `None` if one does not fit. Each chart goes where
/// its lower edge stays highest (lowest y + height), trying it as is and turned a quarter.
fn try_pack(charts: &[Chart], turned: &[Chart], order: &[usize], n: usize, pad: usize, d: f64) -> Option<Placement> {
    let mut canvas = Canvas::new(n + 2 * pad);
    let mut origin = vec![DVec2::ZERO; charts.len()];
    let mut is_turned = vec![false; charts.len()];
    for &c in order {
        let a = Mask::new(&charts[c], d, pad);
        let b = Mask::new(&turned[c], d, pad);
        let pa = canvas.find(&a).map(|(x, y)| (y + a.dh, x, x, y, false));
        let pb = canvas.find(&b).map(|(x, y)| (y + b.dh, x, x, y, true));
        let (_, _, x, y, t) = match (pa, pb) {
            (Some(p), Some(q)) => if q < p { q } else { p },
            (Some(p), None) | (None, Some(p)) => p,
            (None, None) => return None,
        };
        let m = if t { &b } else { &a };
        // Dilated mask at canvas (x, y) ⇒ raw mask at canvas (x+P, y+P) = atlas (x, y).
        canvas.put(m, x + pad, y + pad);
        origin[c] = DVec2::new(x as f64 + m.offset.x, y as f64 + m.h as f64 - m.offset.y);
        is_turned[c] = t;
    }
    Some(Placement { turned: is_turned, origin })
}

/// The result of [`pack`].
pub struct Packing {
    /// Per face, its corners' UVs in [0,1]² (v up).
    pub face_uvs: Vec<[DVec2; 3]>,
    /// Texels per world unit.
    pub density: f64,
    /// Packings tried by the density search.
    pub tries: usize,
}

/// Pack `charts` of `mesh` into an `n×n` atlas with `pad` free texels between charts, at the
/// largest uniform density that fits (bisected to 0.5 %).
pub fn pack(mesh: &Mesh, charts: &[Chart], n: u32, pad: u32) -> Result<Packing> {
    let (n, pad) = (n as usize, pad as usize);
    let total: f64 = charts.iter().map(|c| c.area).sum();
    if !(total > 0.0) || charts.is_empty() {
        return Err(Error::Internal("no chart area to pack".into()));
    }
    // Tallest (then widest) first, ties by index so the result is deterministic.
    let mut order: Vec<usize> = (0..charts.len()).collect();
    order.sort_by(|&a, &b| {
        let (ea, eb) = (charts[a].extent, charts[b].extent);
        eb.y.total_cmp(&ea.y).then(eb.x.total_cmp(&ea.x)).then(a.cmp(&b))
    });
    // Density at which the charts' area alone would fill the atlas: an upper bound.
    let upper = n as f64 / total.sqrt();
    let turned: Vec<Chart> = charts.iter().map(Chart::rotated).collect();
    let mut tries = 0;
    let mut hi = upper;
    let mut lo = upper * 0.7;
    let mut best;
    // Find a density that fits.
    loop {
        tries += 1;
        if let Some(p) = try_pack(charts, &turned, &order, n, pad, lo) {
            best = Some((lo, p));
            break;
        }
        hi = lo;
        lo *= 0.7;
        if tries > 40 {
            // The input's fault (too many charts for the resolution), reported against the
            // option; unwrap's run names the input file.
            return Err(Error::input(
                "--resolution",
                format!("{} charts do not fit a {n}² atlas with padding {pad}; use a larger --resolution (e.g. {})", charts.len(), n * 2),
            ));
        }
    }
    while hi / lo > 1.005 {
        let mid = (lo * hi).sqrt();
        tries += 1;
        match try_pack(charts, &turned, &order, n, pad, mid) {
            Some(p) => {
                lo = mid;
                best = Some((mid, p));
            }
            None => hi = mid,
        }
    }
    let (d, placement) = best.expect("a fitting density was found above");
    let mut face_uvs = vec![[DVec2::ZERO; 3]; mesh.triangles.len()];
    let nf = n as f64;
    for c in 0..charts.len() {
        let chart = if placement.turned[c] { &turned[c] } else { &charts[c] };
        let o = placement.origin[c];
        for (k, &f) in chart.faces.iter().enumerate() {
            face_uvs[f as usize] = chart.corners[k].map(|p| {
                // Pixel (o.x + p.x·d, o.y − p.y·d) → uv (x/N, 1 − y/N).
                DVec2::new((o.x + p.x * d) / nf, 1.0 - (o.y - p.y * d) / nf)
            });
        }
    }
    Ok(Packing { face_uvs, density: d, tries })
}
