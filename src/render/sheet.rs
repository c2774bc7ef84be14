//! Contact sheets: views side by side, and comparison sheets with one labelled row per texture.
//! Labels use the 8×8 bitmap font of [`crate::text`] (no font files, no rasterizer).

use image::{Rgb, RgbImage};

/// Columns of a plain sheet: up to four views per row.
pub fn grid_columns(views: usize) -> usize {
    views.clamp(1, 4)
}

/// All views in a grid of [`grid_columns`], row-major, on the background colour.
pub fn grid(views: &[RgbImage], background: [u8; 3]) -> RgbImage {
    let (w, h) = views[0].dimensions();
    let cols = grid_columns(views.len());
    let rows = views.len().div_ceil(cols);
    let mut sheet = RgbImage::from_pixel(w * cols as u32, h * rows as u32, Rgb(background));
    for (i, v) in views.iter().enumerate() {
        image::imageops::replace(&mut sheet, v, ((i % cols) as u32 * w) as i64, ((i / cols) as u32 * h) as i64);
    }
    sheet
}

/// Pixel scale of label text for tiles of `tile` pixels.
fn label_scale(tile: u32) -> u32 {
    (tile / 128).clamp(1, 4)
}

/// One row per entry (label, views): a label strip above the row's views.
pub fn compare(rows: &[(String, Vec<RgbImage>)], background: [u8; 3]) -> RgbImage {
    let (w, h) = rows[0].1[0].dimensions();
    let cols = rows.iter().map(|r| r.1.len()).max().unwrap_or(1) as u32;
    let scale = label_scale(w);
    let strip = 8 * scale + 4 * scale;
    let mut sheet = RgbImage::from_pixel(w * cols, (h + strip) * rows.len() as u32, Rgb(background));
    let ink = contrast_ink(background);
    for (r, (label, views)) in rows.iter().enumerate() {
        let top = r as u32 * (h + strip);
        let fit = ((w * cols).saturating_sub(4 * scale) / (8 * scale)) as usize;
        draw_text(&mut sheet, &fit_label(label, fit), 2 * scale, top + 2 * scale, scale, ink);
        for (c, v) in views.iter().enumerate() {
            image::imageops::replace(&mut sheet, v, (c as u32 * w) as i64, (top + strip) as i64);
        }
    }
    sheet
}

/// `label` if it has at most `max` characters, else its end behind "...": the end of a path
/// is the part that tells compared entries apart.
pub fn fit_label(label: &str, max: usize) -> String {
    let n = label.chars().count();
    if n <= max {
        return label.to_string();
    }
    let keep = max.saturating_sub(3);
    let tail: String = label.chars().skip(n - keep).collect();
    format!("...{tail}")
}

/// Black on light backgrounds, white on dark ones.
fn contrast_ink(bg: [u8; 3]) -> [u8; 3] {
    let luma = 0.2126 * bg[0] as f32 + 0.7152 * bg[1] as f32 + 0.0722 * bg[2] as f32;
    if luma > 127.0 { [0, 0, 0] } else { [255, 255, 255] }
}

/// Draw `text` with its top-left corner at (x, y), each font pixel `scale`² image pixels;
/// clipped at the image edge, characters outside printable ASCII drawn as `?` ([`crate::text`]).
pub fn draw_text(img: &mut RgbImage, text: &str, x: u32, y: u32, scale: u32, ink: [u8; 3]) {
    let (iw, ih) = img.dimensions();
    crate::text::for_each_pixel(text, scale, |dx, dy| {
        let (px, py) = (x.saturating_add(dx), y.saturating_add(dy));
        if px < iw && py < ih {
            img.put_pixel(px, py, Rgb(ink));
        }
    });
}
