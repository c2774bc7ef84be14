//! Content textures for style transfer (`synth --content SOURCE`): the colour of every used
//! texel of a precompute, from one of three sources.
//!
//! - an image in the precompute's own UV layout (same width × height; e.g. the painted texture
//!   of a model unwrapped with `unwrap --keep-uvs`), read at each used texel's pixel;
//! - a textured mesh (OBJ + MTL `map_Kd`, glTF/GLB base-colour texture), transferred by each
//!   texel's surface point: the closest point on the source surface ([`transfer`]), so a
//!   re-unwrapped model keeps its paint;
//! - `ao`: the ambient occlusion of the precompute's own mesh ([`crate::ao`]), grey.
//!
//! Values are RGB in [0,1] as the networks see the exemplar (8/16-bit sRGB codes over the
//! maximum), `texels × 3` in texel order.

pub mod transfer;

use crate::ao::{self, AoOptions};
use crate::error::{Error, Result};
use crate::precompute::Precompute;
use std::path::{Path, PathBuf};

/// The style layers of the reference code's style transfer: block1_conv1 … block5_conv1,
/// weighted equally.
pub const STYLE_LAYERS: [&str; 5] = ["block1_conv1", "block2_conv1", "block3_conv1", "block4_conv1", "block5_conv1"];
/// Its content layer.
pub const CONTENT_LAYER: &str = "block4_conv2";
/// Its content weight.
pub const CONTENT_WEIGHT: f64 = 1e3;

/// Where the content comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// An image in the precompute's UV layout.
    Layout(PathBuf),
    /// A textured mesh (OBJ + MTL, glTF, GLB).
    Mesh(PathBuf),
    /// The precompute's own ambient occlusion.
    Ao(AoOptions),
}

impl Source {
    /// `ao` is the AO bake (a file of that name is `./ao`); `.obj`, `.gltf`, `.glb` are meshes;
    /// anything else is an image.
    pub fn parse(s: &str, ao: AoOptions) -> Source {
        let p = PathBuf::from(s);
        let ext = p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match (s, ext.as_deref()) {
            ("ao", _) => Source::Ao(ao),
            (_, Some("obj" | "gltf" | "glb")) => Source::Mesh(p),
            _ => Source::Layout(p),
        }
    }

    /// A short label of the kind, for the JSON line and the fingerprint.
    pub fn kind(&self) -> &'static str {
        match self {
            Source::Layout(_) => "layout-image",
            Source::Mesh(_) => "mesh",
            Source::Ao(_) => "ao",
        }
    }
}

/// The content of every used texel of `pre`. `Error::input` naming the offending file for a
/// missing or undecodable image, a layout image of the wrong size, a mesh without a texture.
pub fn texels(source: &Source, pre: &Precompute) -> Result<Vec<f32>> {
    match source {
        Source::Layout(path) => layout_texels(path, pre),
        Source::Mesh(path) => transfer::texels(path, pre),
        Source::Ao(opts) => Ok(ao::bake_precompute(pre, opts)?.into_iter().flat_map(|a| [a, a, a]).collect()),
    }
}

/// Decode an image file to RGB in [0,1] (any format the `image` crate reads, by content).
pub fn load_image(path: &Path) -> Result<image::Rgb32FImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::input(path, format!("cannot read image: {e}")))?;
    let img = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::input(path, format!("cannot read image: {e}")))?
        .decode()
        .map_err(|e| Error::input(path, format!("cannot decode image: {e}")))?;
    let mut rgb = img.to_rgb32f();
    for v in rgb.iter_mut() {
        *v = v.clamp(0.0, 1.0);
    }
    Ok(rgb)
}

/// An image in the precompute's UV layout, read at each used texel's pixel (texel centres are
/// pixel centres, so no resampling).
fn layout_texels(path: &Path, pre: &Precompute) -> Result<Vec<f32>> {
    let tables = pre.tables();
    let img = load_image(path)?;
    if (img.width(), img.height()) != (tables.width, tables.height) {
        return Err(Error::input(
            path,
            format!(
                "content image is {}x{}, the precompute's UV layout is {}x{} (an image in the layout of {} is expected)",
                img.width(),
                img.height(),
                tables.width,
                tables.height,
                pre.path().display()
            ),
        ));
    }
    Ok(tables.texel_pixel.iter().flat_map(|&[x, y]| img.get_pixel(x, y).0).collect())
}
