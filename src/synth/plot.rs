//! The loss curve as a PNG: log-scale y with a line per decade (labelled 1eN with the 8×8 bitmap
//! font of [`crate::text`], so no font file is needed), linear x over the steps.

use crate::error::Result;
use super::image_io::{png_bytes, Rgb};

const W: usize = 800;
const H: usize = 480;
const LEFT: usize = 56;
const RIGHT: usize = 16;
const TOP: usize = 16;
const BOTTOM: usize = 32;

struct Canvas {
    px: Vec<f32>,
}

impl Canvas {
    fn set(&mut self, x: i64, y: i64, c: [f32; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < W && (y as usize) < H {
            let i = (y as usize * W + x as usize) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }
    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [f32; 3]) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
            self.set(x.round() as i64, y.round() as i64, c);
            self.set(x.round() as i64, y.round() as i64 + 1, c);
        }
    }
    /// Draw `s` in black with its top-left corner at (x, y), one image pixel per font pixel
    /// ([`crate::text`], the font the render sheets use).
    fn text(&mut self, x: usize, y: usize, s: &str) {
        crate::text::for_each_pixel(s, 1, |dx, dy| self.set((x + dx as usize) as i64, (y + dy as usize) as i64, [0.0; 3]));
    }
}

/// PNG bytes of the curve of `losses` (one per step). Values that are not finite and positive
/// (NaN, ±∞, zero, negative: no logarithm to plot) are skipped: they set no decade line, and
/// the curve joins the values on either side of them; the x axis still spans every step.
pub fn loss_png(losses: &[f64]) -> Result<Vec<u8>> {
    let mut cv = Canvas { px: vec![1.0; W * H * 3] };
    let pos: Vec<(usize, f64)> = losses.iter().copied().enumerate().filter(|(_, v)| *v > 0.0 && v.is_finite()).collect();
    let (pw, ph) = ((W - LEFT - RIGHT) as f64, (H - TOP - BOTTOM) as f64);
    let axis = [0.0f32; 3];
    cv.line((LEFT as f64, TOP as f64), (LEFT as f64, (H - BOTTOM) as f64), axis);
    cv.line((LEFT as f64, (H - BOTTOM) as f64), ((W - RIGHT) as f64, (H - BOTTOM) as f64), axis);
    if !pos.is_empty() {
        let lo = pos.iter().map(|p| p.1.log10()).fold(f64::INFINITY, f64::min).floor();
        let hi = pos.iter().map(|p| p.1.log10()).fold(f64::NEG_INFINITY, f64::max).ceil().max(lo + 1.0);
        let steps = losses.len().max(2) - 1;
        let to_px = |i: usize, v: f64| {
            (LEFT as f64 + pw * i as f64 / steps as f64, TOP as f64 + ph * (hi - v.log10()) / (hi - lo))
        };
        let mut d = lo;
        while d <= hi {
            let y = TOP as f64 + ph * (hi - d) / (hi - lo);
            cv.line((LEFT as f64, y), ((W - RIGHT) as f64, y), [0.85; 3]);
            cv.text(4, (y as usize).saturating_sub(5), &format!("1e{}", d as i64));
            d += 1.0;
        }
        cv.text(LEFT, H - BOTTOM + 8, "0");
        let last = format!("{steps}");
        cv.text(W - RIGHT - last.len() * crate::text::ADVANCE as usize, H - BOTTOM + 8, &last);
        for w in pos.windows(2) {
            cv.line(to_px(w[0].0, w[0].1), to_px(w[1].0, w[1].1), [0.8, 0.1, 0.1]);
        }
    }
    png_bytes(&Rgb { width: W, height: H, data: cv.px })
}

#[cfg(test)]
mod tests {
    use super::loss_png;

    #[test]
    fn values_without_a_logarithm_are_skipped() {
        let skipped = loss_png(&[1.0, 0.5, -1.0, 0.1]).unwrap();
        assert_eq!(loss_png(&[1.0, 0.5, f64::NAN, 0.1]).unwrap(), skipped);
        assert_eq!(loss_png(&[1.0, 0.5, f64::INFINITY, 0.1]).unwrap(), skipped);
        assert_ne!(loss_png(&[1.0, 0.5, 0.2, 0.1]).unwrap(), skipped);
    }
}
