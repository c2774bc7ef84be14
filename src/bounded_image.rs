//! Reading an image within bounds (style exemplars, glTF base-colour textures): a regular file
//! (not a device or a pipe, which could be read without end), at most [`Limits::style_bytes`]
//! bytes, at most [`Limits::image_pixels`] decoded pixels (checked from the header, before
//! decoding), and complete (a truncated JPEG or PNG is an error; the decoders would silently
//! fill the missing part).

use crate::error::{Error, Result};
use crate::limits::Limits;
use std::io::Read;
use std::path::Path;

/// Read and decode an image file within `limits`.
pub fn decode(path: &Path, limits: &Limits) -> Result<image::DynamicImage> {
    let bytes = read_bounded(path, limits)?;
    decode_bytes(&bytes, path, limits)
}

/// The file's bytes, if it is a regular file within the size limit.
pub fn read_bounded(path: &Path, limits: &Limits) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::input(path, format!("cannot read image: {e}")))?;
    if !meta.is_file() {
        return Err(Error::input(path, "cannot read image: not a regular file"));
    }
    let max = limits.style_bytes;
    if meta.len() > max {
        return Err(Limits::STYLE_BYTES.exceeded(path, "style image file", meta.len(), max));
    }
    let f = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot read image: {e}")))?;
    // Bounded again while reading: the file may grow after the size check.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(max + 1).read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max {
        return Err(Limits::STYLE_BYTES.exceeded(path, "style image file", bytes.len() as u64, max));
    }
    Ok(bytes)
}

/// Decode image bytes (format by content) within the pixel limit; truncated files refused.
pub fn decode_bytes(bytes: &[u8], path: &Path, limits: &Limits) -> Result<image::DynamicImage> {
    let reader = || {
        image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| Error::input(path, format!("cannot read image: {e}")))
    };
    let format = reader()?.format();
    let (w, h) = reader()?.into_dimensions().map_err(|e| Error::input(path, format!("cannot decode image: {e}")))?;
    let pixels = w as u64 * h as u64;
    if pixels > limits.image_pixels {
        return Err(Limits::IMAGE_PIXELS.exceeded(path, &format!("style image of {w}x{h}"), pixels, limits.image_pixels));
    }
    match format {
        Some(image::ImageFormat::Jpeg) if !jpeg_complete(bytes) => {
            return Err(Error::input(path, "cannot decode image: truncated JPEG (no end-of-image marker after the last scan)"));
        }
        Some(image::ImageFormat::Png) if !png_complete(bytes) => {
            return Err(Error::input(path, "cannot decode image: truncated PNG (no IEND chunk)"));
        }
        _ => {}
    }
    let mut r = reader()?;
    let mut dl = image::Limits::default();
    dl.max_image_width = Some(w);
    dl.max_image_height = Some(h);
    // The decoded image at 16 bits per channel with alpha, plus the decoder's own buffers.
    dl.max_alloc = Some(pixels.saturating_mul(8).saturating_add(64 << 20));
    r.limits(dl);
    r.decode().map_err(|e| Error::input(path, format!("cannot decode image: {e}")))
}

/// A JPEG is complete when an end-of-image marker (FF D9) follows the start of its last scan
/// (FF DA). Entropy-coded data never holds FF D9 (FF is stuffed as FF 00), so an EOI after
/// the last SOS is the real end, not a thumbnail's.
pub fn jpeg_complete(bytes: &[u8]) -> bool {
    let last_sos = bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    match last_sos {
        Some(s) => bytes[s..].windows(2).any(|w| w == [0xFF, 0xD9]),
        None => false,
    }
}

/// A PNG is complete when it holds its IEND chunk with the chunk's fixed CRC.
pub fn png_complete(bytes: &[u8]) -> bool {
    bytes.windows(8).rev().take(1 << 16).any(|w| w == b"IEND\xaeB`\x82")
}
