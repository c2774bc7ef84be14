//! Headless views of a textured mesh through wgpu: N views evenly around the vertical axis,
//! framing the bounding sphere, depth-tested, trilinear-filtered from a linear-light mip chain,
//! both faces drawn (back faces lit with the flipped normal), supersampled and box-filtered on
//! the CPU so that the same input gives the same bytes on the same machine.
//!
//! - [`scene`]: GLB/glTF and OBJ into a vertex/index list (+ embedded base-colour texture).
//! - [`mips`]: the texture's mip chain in linear light.
//! - [`camera`]: orbit cameras around the bounding sphere.
//! - [`gpu`]: device, pipeline, draw and read-back.
//! - [`sheet`]: contact and comparison sheets, labels.
//! - [`cli`]: the `render` binary's body.

pub mod camera;
pub mod cli;
pub mod gpu;
pub mod mips;
pub mod scene;
pub mod sheet;
pub mod stage;

use crate::error::{Error, Result};
use image::{RgbImage, RgbaImage};

pub use gpu::Gpu;
pub use scene::Scene;

/// Shading of the views.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Lighting {
    /// The texture colour as is: what the atlas holds, judged without shading.
    Unlit,
    /// Diffuse headlight plus ambient: the shape reads, the texture stays recognizable.
    Lambert,
}

/// Fraction of the albedo that Lambert lighting keeps on faces turned away from the light.
pub const AMBIENT: f32 = 0.3;

/// How to render.
#[derive(Clone, Debug)]
pub struct Options {
    pub views: u32,
    /// Output pixels per side of each view.
    pub size: u32,
    pub elevation_deg: f32,
    pub lighting: Lighting,
    /// sRGB background.
    pub background: [u8; 3],
    /// Rendered pixels per output pixel along each axis (antialiasing).
    pub supersample: u32,
}

impl Default for Options {
    fn default() -> Self {
        Options { views: 8, size: 512, elevation_deg: 20.0, lighting: Lighting::Lambert, background: [255; 3], supersample: 2 }
    }
}

/// A mesh on the device, ready to be drawn with any texture.
pub struct Prepared<'g> {
    gpu: &'g Gpu,
    mesh: gpu::GpuMesh,
    cameras: Vec<camera::Camera>,
    base_color: [f32; 3],
    wrap: [scene::Wrap; 2],
}

impl<'g> Prepared<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene, opts: &Options) -> Prepared<'g> {
        let (c, r) = scene.bounding_sphere();
        Prepared {
            gpu,
            mesh: gpu.upload_mesh(scene),
            cameras: camera::orbit(c, r, opts.views, opts.elevation_deg),
            base_color: scene.base_color,
            wrap: scene.wrap,
        }
    }

    pub fn cameras(&self) -> &[camera::Camera] {
        &self.cameras
    }

    /// The views with `texture` (white when `None`), each `opts.size`² sRGB.
    pub fn render(&self, texture: Option<&RgbaImage>, opts: &Options) -> Result<Vec<RgbImage>> {
        let white = RgbaImage::from_pixel(1, 1, image::Rgba([255; 4]));
        let levels = mips::chain(texture.unwrap_or(&white), self.gpu.max_texture_dim);
        let tex = self.gpu.upload_texture(&levels, self.wrap);
        let ss = opts.supersample.max(1);
        let lut = mips::srgb_table();
        let bg = opts.background.map(|c| lut[c as usize] as f64);
        let settings = gpu::DrawSettings {
            size: opts.size * ss,
            lambert: opts.lighting == Lighting::Lambert,
            ambient: AMBIENT,
            background: bg,
        };
        let mut views = Vec::with_capacity(self.cameras.len());
        self.gpu.draw(&self.mesh, &tex, self.base_color, &self.cameras, &settings, |img| views.push(resolve(&img, ss, &lut)))?;
        Ok(views)
    }
}

/// Render `scene` with its own texture (or `texture` when given).
pub fn render_scene(gpu: &Gpu, scene: &Scene, texture: Option<&RgbaImage>, opts: &Options) -> Result<Vec<RgbImage>> {
    check_options(opts)?;
    Prepared::new(gpu, scene, opts).render(texture.or(scene.texture.as_ref()), opts)
}

/// Reject options that cannot give a picture.
pub fn check_options(opts: &Options) -> Result<()> {
    if opts.views == 0 || opts.views > 360 {
        return Err(Error::input("--views", format!("{} views; expected 1 to 360", opts.views)));
    }
    if opts.size < 8 || opts.size > 8192 {
        return Err(Error::input("--size", format!("{} pixels; expected 8 to 8192", opts.size)));
    }
    if !(opts.elevation_deg.is_finite() && (-90.0..=90.0).contains(&opts.elevation_deg)) {
        return Err(Error::input("--elevation", format!("{} degrees; expected -90 to 90", opts.elevation_deg)));
    }
    if opts.supersample == 0 || opts.supersample > 4 {
        return Err(Error::input("--supersample", format!("{}; expected 1 to 4", opts.supersample)));
    }
    Ok(())
}

/// Average each `ss`×`ss` block in linear light: the antialiasing filter (deterministic,
/// unlike MSAA resolves that differ between drivers).
pub fn resolve(img: &RgbaImage, ss: u32, lut: &[f32; 256]) -> RgbImage {
    let (w, h) = (img.width() / ss, img.height() / ss);
    let n = (ss * ss) as f32;
    RgbImage::from_fn(w, h, |x, y| {
        let mut acc = [0.0f32; 3];
        for dy in 0..ss {
            for dx in 0..ss {
                let p = img.get_pixel(x * ss + dx, y * ss + dy).0;
                for c in 0..3 {
                    acc[c] += lut[p[c] as usize];
                }
            }
        }
        image::Rgb(acc.map(|a| mips::linear_to_srgb(a / n)))
    })
}
