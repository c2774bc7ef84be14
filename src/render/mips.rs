//! The mip chain of a base-colour texture, built on the CPU in linear light.
//!
//! Why by hand rather than `image::imageops::resize`: resize filters the sRGB-encoded bytes,
//! which darkens every high-contrast texture as it shrinks (a black/white checker goes to 0.5
//! encoded, i.e. 21 % grey, instead of 50 % grey). Averaging in linear light is the correct
//! box filter and takes a few lines.

use image::RgbaImage;

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

pub fn linear_to_srgb(l: f32) -> u8 {
    let l = l.clamp(0.0, 1.0);
    let c = if l <= 0.0031308 { l * 12.92 } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 };
    (c * 255.0 + 0.5).floor() as u8
}

/// Lookup table: sRGB byte to linear value.
pub fn srgb_table() -> [f32; 256] {
    let mut t = [0.0; 256];
    for (i, v) in t.iter_mut().enumerate() {
        *v = srgb_to_linear(i as u8);
    }
    t
}

/// Halve an image (each side rounded down, at least 1): every output texel averages the 2×2
/// (or, at an odd edge, 2×1 / 1×2 / 1×1) block it covers. RGB in linear light, alpha linearly.
pub fn downsample(img: &RgbaImage, lut: &[f32; 256]) -> RgbaImage {
    let (w, h) = img.dimensions();
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let mut out = RgbaImage::new(nw, nh);
    for y in 0..nh {
        for x in 0..nw {
            let xs = [(2 * x).min(w - 1), (2 * x + 1).min(w - 1)];
            let ys = [(2 * y).min(h - 1), (2 * y + 1).min(h - 1)];
            let mut acc = [0.0f32; 4];
            for &sy in &ys {
                for &sx in &xs {
                    let p = img.get_pixel(sx, sy).0;
                    for c in 0..3 {
                        acc[c] += lut[p[c] as usize];
                    }
                    acc[3] += p[3] as f32 / 255.0;
                }
            }
            let px = [
                linear_to_srgb(acc[0] / 4.0),
                linear_to_srgb(acc[1] / 4.0),
                linear_to_srgb(acc[2] / 4.0),
                (acc[3] / 4.0 * 255.0 + 0.5).floor() as u8,
            ];
            out.put_pixel(x, y, image::Rgba(px));
        }
    }
    out
}

/// The full chain down to 1×1, level 0 first; levels wider or taller than `max_dim` are
/// dropped (the device cannot hold them), so level 0 is the largest that fits.
pub fn chain(img: &RgbaImage, max_dim: u32) -> Vec<RgbaImage> {
    let lut = srgb_table();
    let mut levels = vec![img.clone()];
    loop {
        let last = levels.last().expect("non-empty");
        if last.width() == 1 && last.height() == 1 {
            break;
        }
        let next = downsample(last, &lut);
        levels.push(next);
    }
    let first = levels.iter().position(|l| l.width() <= max_dim && l.height() <= max_dim).unwrap_or(levels.len() - 1);
    levels.drain(..first);
    levels
}
