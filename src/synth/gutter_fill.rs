//! The written texture's gutter: unused pixels around each chart get the colour the surface
//! shows under them (the precompute file's `gutter_*` sections: the geodesic continuation of the
//! pixel's UV position past its chart's border, read bilinearly from the used texels across the
//! seam; see `docs/precompute-format.md`); every pixel beyond is filled by dilation as before.
//! So bilinear filtering and the first mip levels of any viewer read, at a seam, what lies on
//! the other side of it instead of a smear of the border texels.

use super::image_io::{dilate, placed, Rgb};
use crate::error::{Error, Result};
use crate::precompute::Precompute;
use crate::tables::CORNERS;

/// The W×H texture from per-texel colours: used texels, then the gutter, then dilation. A file
/// without gutter sections (or with empty ones) gives the plain dilated texture.
pub fn texture(pre: &Precompute, texels: &[f32]) -> Result<Rgb> {
    let tables = pre.tables();
    let (w, h) = (tables.width as usize, tables.height as usize);
    let n = tables.levels.first().map_or(0, |l| l.count);
    let (mut data, mut filled) = placed(&tables, texels);
    if let (Ok(px), Ok(ix), Ok(wt)) = (pre.get::<u32>("gutter_pixel"), pre.get::<u32>("gutter_tap_index"), pre.get::<f32>("gutter_tap_weight")) {
        let g = px.len() / 2;
        if px.len() != 2 * g || ix.len() != CORNERS * g || wt.len() != CORNERS * g {
            return Err(Error::input(pre.path(), "gutter sections have inconsistent lengths"));
        }
        for k in 0..g {
            let (x, y) = (px[2 * k] as usize, px[2 * k + 1] as usize);
            if x >= w || y >= h || filled[y * w + x] {
                return Err(Error::input(pre.path(), format!("gutter pixel ({x}, {y}) is off the image or a used texel")));
            }
            let mut c = [0.0f32; 3];
            for j in 0..CORNERS {
                let (t, cw) = (ix[CORNERS * k + j] as usize, wt[CORNERS * k + j]);
                if cw == 0.0 {
                    continue;
                }
                if t >= n || !(cw > 0.0 && cw <= 1.0) {
                    return Err(Error::input(pre.path(), format!("gutter pixel ({x}, {y}) reads texel {t} with weight {cw}")));
                }
                for ch in 0..3 {
                    c[ch] += cw * texels[t * 3 + ch];
                }
            }
            let i = y * w + x;
            data[i * 3..i * 3 + 3].copy_from_slice(&c);
            filled[i] = true;
        }
    }
    Ok(dilate(w, h, data, filled))
}
