//! Images in and out: the style exemplar (decoded, optionally rescaled, RGB in [0,1]) and the
//! texture (unused texels filled by dilation, 8-bit sRGB PNG, optional linear EXR).

use crate::error::{Error, Result};
use crate::tables::SurfaceTables;
use std::path::Path;

/// An RGB image in [0,1], row-major pixels × 3.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgb {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// Decode the style image (any format the `image` crate reads, by content) and rescale it by
/// `scale` (Catmull-Rom). Values are the image's own 8/16-bit sRGB codes over the maximum, as
/// the networks were trained on.
pub fn load_style(path: &Path, scale: f64) -> Result<Rgb> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::input(path, format!("--style-scale must be positive, got {scale}")));
    }
    let img = crate::bounded_image::decode(path, &crate::limits::Limits::from_env()?)?;
    let img = if scale != 1.0 {
        let w = ((img.width() as f64 * scale).round() as u32).max(1);
        let h = ((img.height() as f64 * scale).round() as u32).max(1);
        img.resize_exact(w, h, image::imageops::FilterType::CatmullRom)
    } else {
        img
    };
    let rgb = img.to_rgb32f();
    Ok(Rgb {
        width: rgb.width() as usize,
        height: rgb.height() as usize,
        data: rgb.into_raw().into_iter().map(|v| v.clamp(0.0, 1.0)).collect(),
    })
}

/// The full W×H texture from per-texel colours (`texels × 3`), unused texels filled by
/// dilation: ring by ring outwards from the used texels, each new pixel takes the mean of its
/// already-filled 8-neighbours, so bilinear and mip sampling never see a background colour.
/// Pixels no ring reaches (an atlas with no used texel) stay black.
pub fn dilated_texture(tables: &SurfaceTables, texels: &[f32]) -> Rgb {
    let (data, filled) = placed(tables, texels);
    dilate(tables.width as usize, tables.height as usize, data, filled)
}

/// The W×H×3 image with each used texel's colour at its pixel, and which pixels those are.
pub fn placed(tables: &SurfaceTables, texels: &[f32]) -> (Vec<f32>, Vec<bool>) {
    let (w, h) = (tables.width as usize, tables.height as usize);
    let mut data = vec![0.0f32; w * h * 3];
    let mut filled = vec![false; w * h];
    for (t, p) in tables.texel_pixel.iter().enumerate() {
        let i = p[1] as usize * w + p[0] as usize;
        data[i * 3..i * 3 + 3].copy_from_slice(&texels[t * 3..t * 3 + 3]);
        filled[i] = true;
    }
    (data, filled)
}

/// Fill every pixel that is not `filled` by dilation (the rule of [`dilated_texture`]).
pub fn dilate(w: usize, h: usize, mut data: Vec<f32>, mut filled: Vec<bool>) -> Rgb {
    let neighbours = |i: usize| {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        (-1..=1isize)
            .flat_map(move |dy| (-1..=1isize).map(move |dx| (x + dx, y + dy)))
            .filter(move |&(nx, ny)| (nx, ny) != (x, y) && nx >= 0 && ny >= 0 && nx < w as isize && ny < h as isize)
            .map(move |(nx, ny)| ny as usize * w + nx as usize)
    };
    let mut queued = filled.clone();
    let mut front: Vec<usize> = Vec::new();
    for i in 0..w * h {
        if filled[i] {
            for j in neighbours(i) {
                if !queued[j] {
                    queued[j] = true;
                    front.push(j);
                }
            }
        }
    }
    while !front.is_empty() {
        front.sort_unstable();
        let values: Vec<[f32; 3]> = front
            .iter()
            .map(|&i| {
                let (mut s, mut k) = ([0.0f32; 3], 0);
                for j in neighbours(i).filter(|&j| filled[j]) {
                    for c in 0..3 {
                        s[c] += data[j * 3 + c];
                    }
                    k += 1;
                }
                s.map(|v| v / k.max(1) as f32)
            })
            .collect();
        for (&i, v) in front.iter().zip(&values) {
            data[i * 3..i * 3 + 3].copy_from_slice(v);
            filled[i] = true;
        }
        let mut next = Vec::new();
        for &i in &front {
            for j in neighbours(i) {
                if !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            }
        }
        front = next;
    }
    Rgb { width: w, height: h, data }
}

/// 8-bit sRGB PNG bytes.
pub fn png_bytes(img: &Rgb) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let px: Vec<u8> = img.data.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&px, img.width as u32, img.height as u32, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::Internal(format!("PNG encoding failed: {e}")))?;
    Ok(out)
}

/// Linear-light float RGB EXR bytes (the texture's sRGB values decoded).
pub fn exr_bytes(img: &Rgb) -> Result<Vec<u8>> {
    use exr::prelude::*;
    let lin = |v: f32| {
        let v = v.clamp(0.0, 1.0);
        if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
    };
    let (w, data) = (img.width, &img.data);
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let i = (y * w + x) * 3;
        (lin(data[i]), lin(data[i + 1]), lin(data[i + 2]))
    });
    let mut out = std::io::Cursor::new(Vec::new());
    Image::from_channels((img.width, img.height), channels)
        .write()
        .to_buffered(&mut out)
        .map_err(|e| crate::error::Error::Internal(format!("EXR encoding failed: {e}")))?;
    Ok(out.into_inner())
}
