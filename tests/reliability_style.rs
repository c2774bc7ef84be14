//! Style images within bounds (issue 14): non-regular files, file size and decoded pixel
//! limits (exit-2 errors naming the limit and its variable), truncated JPEG/PNG refused.

use std::path::Path;
use surftex::limits::Limits;
use surftex::bounded_image::{decode, decode_bytes};

fn noise_rgb(w: u32, h: u32) -> image::RgbImage {
    let mut s = 0x1234_5678u32;
    image::RgbImage::from_fn(w, h, |_, _| {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        image::Rgb([s as u8, (s >> 8) as u8, (s >> 16) as u8])
    })
}

fn encode(img: &image::RgbImage, format: image::ImageFormat) -> Vec<u8> {
    let mut v = std::io::Cursor::new(Vec::new());
    img.write_to(&mut v, format).unwrap();
    v.into_inner()
}

#[test]
fn devices_and_oversized_files_are_refused_naming_the_limit() {
    let e = decode(Path::new("/dev/zero"), &Limits::DEFAULT).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("/dev/zero") && e.to_string().contains("not a regular file"), "{e}");

    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("a.png");
    std::fs::write(&png, encode(&noise_rgb(40, 30), image::ImageFormat::Png)).unwrap();
    assert_eq!(decode(&png, &Limits::DEFAULT).unwrap().width(), 40);
    let small = Limits { style_bytes: 100, ..Limits::DEFAULT };
    let e = decode(&png, &small).unwrap_err().to_string();
    assert!(e.contains("style file size") && e.contains("SURFTEX_MAX_STYLE_BYTES"), "{e}");
    let few = Limits { image_pixels: 1000, ..Limits::DEFAULT };
    let e = decode(&png, &few).unwrap_err().to_string();
    assert!(e.contains("image pixels") && e.contains("SURFTEX_MAX_IMAGE_PIXELS") && e.contains("40x30"), "{e}");

    // A valid 5000² PNG (compresses to almost nothing) is refused by the default limit from its
    // header, before any pixel is decoded.
    let big = image::GrayImage::new(5000, 5000);
    let mut v = std::io::Cursor::new(Vec::new());
    big.write_to(&mut v, image::ImageFormat::Png).unwrap();
    let e = decode_bytes(v.get_ref(), Path::new("big.png"), &Limits::DEFAULT).unwrap_err().to_string();
    assert!(e.contains("big.png") && e.contains("25000000 exceeds the image pixels limit"), "{e}");
}

#[test]
fn truncated_jpeg_and_png_are_errors() {
    for format in [image::ImageFormat::Jpeg, image::ImageFormat::Png] {
        let bytes = encode(&noise_rgb(64, 48), format);
        assert!(decode_bytes(&bytes, Path::new("whole"), &Limits::DEFAULT).is_ok(), "{format:?}");
        for frac in [0.1, 0.3, 0.5, 0.9, 0.99] {
            let cut = (bytes.len() as f64 * frac) as usize;
            let r = decode_bytes(&bytes[..cut], Path::new("cut"), &Limits::DEFAULT);
            let e = r.err().unwrap_or_else(|| panic!("{format:?} truncated to {cut} of {} bytes accepted", bytes.len()));
            assert_eq!(e.exit_code(), 2);
        }
        // Only the last byte missing.
        assert!(decode_bytes(&bytes[..bytes.len() - 1], Path::new("cut"), &Limits::DEFAULT).is_err(), "{format:?}");
    }
}
