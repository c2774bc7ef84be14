//! The `render` binary's arguments, turned into a [`super::stage::Request`].

use super::stage::{self, Outcome};
use super::{Lighting, Options};
use crate::error::{Error, Result};
use std::path::PathBuf;

/// `render INPUT [options]`.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "render", about = "Headless views of a textured mesh and a contact sheet")]
pub struct Args {
    /// A synth output directory (mesh.glb, texture.png), a .glb/.gltf, or an .obj with UVs.
    /// With --compare it may be left out: the mesh is then the first compared entry's.
    #[arg(required_unless_present = "compare")]
    pub input: Option<PathBuf>,
    /// Texture to put on the mesh (PNG/JPEG, a synth output directory, or a GLB's embedded one);
    /// overrides the input's own.
    #[arg(long)]
    pub texture: Option<PathBuf>,
    /// Render each of these textures on the mesh, one labelled row each, into one sheet (images,
    /// synth output directories or GLBs, whose texture is taken).
    #[arg(long, num_args = 1.., value_name = "TEXTURE")]
    pub compare: Vec<PathBuf>,
    /// Number of views, evenly around the vertical axis.
    #[arg(long, default_value_t = 8)]
    pub views: u32,
    /// Pixels per side of each view.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Camera elevation above the horizon, degrees.
    #[arg(long, default_value_t = 20.0, allow_hyphen_values = true)]
    pub elevation: f32,
    #[arg(long, value_enum, default_value_t = LightingArg::Lambert)]
    pub lighting: LightingArg,
    /// Background colour: RRGGBB (hex, optional #) or R,G,B (0-255).
    #[arg(long, default_value = "ffffff")]
    pub background: String,
    /// Supersampling factor per axis (antialiasing), 1 to 4.
    #[arg(long, default_value_t = 2)]
    pub supersample: u32,
    /// Output directory (default: INPUT/views for a synth directory, else ./<stem>-views).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn parse_background(s: &str) -> Result<[u8; 3]> {
    let bad = || Error::input("--background", format!("'{s}' is not a colour; use RRGGBB or R,G,B"));
    if s.contains(',') {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(bad());
        }
        let mut c = [0u8; 3];
        for (k, p) in parts.iter().enumerate() {
            c[k] = p.parse().map_err(|_| bad())?;
        }
        return Ok(c);
    }
    let h = s.trim_start_matches('#');
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return Err(bad());
    }
    let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).map_err(|_| bad());
    Ok([byte(0)?, byte(2)?, byte(4)?])
}

/// The stage's request from the arguments.
pub fn request(args: Args) -> Result<stage::Request> {
    let options = Options {
        views: args.views,
        size: args.size,
        elevation_deg: args.elevation,
        lighting: args.lighting.into(),
        background: parse_background(&args.background)?,
        supersample: args.supersample,
    };
    Ok(stage::Request { input: args.input, texture: args.texture, compare: args.compare, out: args.out, options })
}

pub fn main(args: Args) -> Result<Outcome> {
    stage::run(&request(args)?, &crate::cli::Terminal::notes())
}

/// `--lighting`'s values (the library's [`Lighting`] knows no clap).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LightingArg {
    /// The texture colour as is: what the atlas holds, judged without shading.
    Unlit,
    /// Diffuse headlight plus ambient: the shape reads, the texture stays recognizable.
    Lambert,
}

impl From<LightingArg> for Lighting {
    fn from(a: LightingArg) -> Self {
        match a {
            LightingArg::Unlit => Lighting::Unlit,
            LightingArg::Lambert => Lighting::Lambert,
        }
    }
}
