//! The `render` binary's body: resolve the input (synth output directory, GLB/glTF, OBJ +
//! texture), render, write the PNGs atomically, return the JSON summary.

use super::{scene, sheet, Gpu, Lighting, Options, Prepared, Scene};
use crate::error::{Error, Result};
use image::{RgbImage, RgbaImage};
use serde_json::json;
use std::path::{Path, PathBuf};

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
    #[arg(long, value_enum, default_value_t = Lighting::Lambert)]
    pub lighting: Lighting,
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

/// The mesh of an input, with the texture that comes with it (embedded or the synth
/// directory's `texture.png`).
pub fn load_input(path: &Path) -> Result<Scene> {
    if path.is_dir() {
        let glb = path.join("mesh.glb");
        if !glb.is_file() {
            return Err(Error::input(path, "not a synth output directory (no mesh.glb in it)"));
        }
        let mut s = scene::load_gltf(&glb)?;
        let png = path.join("texture.png");
        if s.texture.is_none() && png.is_file() {
            s.texture = Some(load_image(&png)?);
        }
        return Ok(s);
    }
    if !path.exists() {
        return Err(Error::input(path, "no such file or directory"));
    }
    match extension(path).as_str() {
        "glb" | "gltf" => scene::load_gltf(path),
        "obj" => scene::load_obj(path),
        _ => Err(Error::input(path, "unknown mesh format (expected .glb, .gltf, .obj or a synth output directory)")),
    }
}

/// A texture argument: an image file, a synth output directory, or a GLB/glTF's embedded one.
pub fn load_texture(path: &Path) -> Result<RgbaImage> {
    if path.is_dir() {
        let png = path.join("texture.png");
        if png.is_file() {
            return load_image(&png);
        }
        let glb = path.join("mesh.glb");
        if glb.is_file() {
            return load_texture(&glb);
        }
        return Err(Error::input(path, "directory has neither texture.png nor mesh.glb"));
    }
    match extension(path).as_str() {
        "glb" | "gltf" => scene::load_gltf(path)?
            .texture
            .ok_or_else(|| Error::input(path, "has no base-colour texture")),
        _ => load_image(path),
    }
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

pub fn load_image(path: &Path) -> Result<RgbaImage> {
    let img = image::ImageReader::open(path)
        .map_err(|e| Error::io(path, e))?
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?
        .decode()
        .map_err(|e| Error::input(path, format!("cannot decode image: {e}")))?;
    Ok(img.to_rgba8())
}

fn default_out(input: &Path) -> PathBuf {
    if input.is_dir() {
        input.join("views")
    } else {
        let stem = input.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "render".into());
        PathBuf::from(format!("{stem}-views"))
    }
}

/// Encode a PNG and write it atomically.
pub fn write_png(path: &Path, img: &RgbImage) -> Result<PathBuf> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| Error::Internal(format!("PNG encoding failed: {e}")))?;
    crate::atomic::write_bytes(path, &bytes)
}

pub fn main(args: Args) -> Result<serde_json::Value> {
    let opts = Options {
        views: args.views,
        size: args.size,
        elevation_deg: args.elevation,
        lighting: args.lighting,
        background: parse_background(&args.background)?,
        supersample: args.supersample,
    };
    super::check_options(&opts)?;
    let input = match (&args.input, args.compare.first()) {
        (Some(i), _) => i.clone(),
        (None, Some(first)) => first.clone(),
        (None, None) => return Err(Error::input("render", "no INPUT mesh given")),
    };
    let scene = load_input(&input)?;
    let mut textures: Vec<(String, RgbaImage)> = Vec::new();
    for t in &args.compare {
        textures.push((t.display().to_string(), load_texture(t)?));
    }
    let own = match &args.texture {
        Some(t) => Some(load_texture(t)?),
        None => scene.texture.clone(),
    };
    if args.compare.is_empty() {
        if own.is_none() && extension(&input) == "obj" {
            return Err(Error::input(&input, "an OBJ carries no texture; pass --texture IMAGE"));
        }
    }
    let needs_uvs = if args.compare.is_empty() { own.is_some() } else { true };
    if needs_uvs && !scene.has_uvs {
        return Err(Error::input(&input, "mesh has no texture coordinates (UVs); unwrap it first"));
    }
    let out = args.out.clone().unwrap_or_else(|| default_out(&input));
    crate::cli::require_utf8("--out", &out)?;
    std::fs::create_dir_all(&out).map_err(|e| Error::io(&out, e))?;

    let gpu = Gpu::new()?;
    eprintln!("render: {} triangles on {}", scene.indices.len() / 3, gpu.describe());
    let t0 = std::time::Instant::now();
    let prepared = Prepared::new(&gpu, &scene, &opts);
    // Render everything first, then write: `render_seconds` is the drawing alone.
    let rows: Vec<(String, Vec<RgbImage>)> = if args.compare.is_empty() {
        vec![(String::new(), prepared.render(own.as_ref(), &opts)?)]
    } else {
        let mut rows = Vec::new();
        for (label, tex) in &textures {
            rows.push((label.clone(), prepared.render(Some(tex), &opts)?));
        }
        rows
    };
    let render_seconds = t0.elapsed().as_secs_f64();
    eprintln!("render: {} views in {render_seconds:.3} s", rows.iter().map(|r| r.1.len()).sum::<usize>());
    let (view_paths, sheet_img) = if args.compare.is_empty() {
        let views = &rows[0].1;
        let mut paths = Vec::new();
        for (i, v) in views.iter().enumerate() {
            paths.push(write_png(&out.join(format!("view_{i:02}.png")), v)?);
        }
        (json!(paths), sheet::grid(views, opts.background))
    } else {
        let mut paths = Vec::new();
        for (r, (_, views)) in rows.iter().enumerate() {
            let mut row_paths = Vec::new();
            for (i, v) in views.iter().enumerate() {
                row_paths.push(write_png(&out.join(format!("row_{r:02}_view_{i:02}.png")), v)?);
            }
            paths.push(row_paths);
        }
        (json!(paths), sheet::compare(&rows, opts.background))
    };
    let sheet_path = write_png(&out.join("sheet.png"), &sheet_img)?;
    Ok(json!({
        "views": view_paths,
        "sheet": sheet_path,
        "size": opts.size,
        "lighting": opts.lighting,
        "triangles": scene.indices.len() / 3,
        "adapter": gpu.describe(),
        "render_seconds": render_seconds,
    }))
}
