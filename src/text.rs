//! Text in pictures (loss plots, contact-sheet labels): the public-domain 8×8 bitmap font of
//! `font8x8`, so no font file and no glyph rasterizer are needed. Each drawer owns its pixels
//! and clipping; this module only says which pixels a string inks.

/// Horizontal advance of one character, in font pixels.
pub const ADVANCE: u32 = 8;

/// Call `ink(dx, dy)` for every image pixel of `text` drawn with its top-left corner at (0, 0),
/// each font pixel `scale`×`scale` image pixels (`scale` 0 counts as 1). Characters outside
/// printable ASCII are drawn as `?`. The caller clips.
pub fn for_each_pixel(text: &str, scale: u32, mut ink: impl FnMut(u32, u32)) {
    let scale = scale.max(1);
    for (k, ch) in text.chars().enumerate() {
        let code = if ch.is_ascii() && !ch.is_ascii_control() { ch as usize } else { b'?' as usize };
        let gx = k as u32 * ADVANCE * scale;
        for (row, bits) in font8x8::legacy::BASIC_LEGACY[code].iter().enumerate() {
            for col in 0..8u32 {
                // font8x8 stores the leftmost pixel in bit 0.
                if bits & (1 << col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        ink(gx + col * scale + dx, row as u32 * scale + dy);
                    }
                }
            }
        }
    }
}
