//! The `render` stage's run: resolve the input (synth output directory, GLB/glTF, OBJ +
//! texture), render, write the PNGs atomically, return what was written (the binary's
//! arguments: [`super::cli`]).

use super::{scene, sheet, Gpu, Lighting, Options, Prepared, Scene};
use crate::error::{Error, Result};
use crate::stage::Progress;
use image::{RgbImage, RgbaImage};
use serde_json::json;
use std::path::{Path, PathBuf};

/// What to render.
#[derive(Clone, Debug)]
pub struct Request {
    /// A synth output directory, a .glb/.gltf, or an .obj with UVs; `None`: the first compared
    /// entry's mesh.
    pub input: Option<PathBuf>,
    /// Texture to put on the mesh instead of the input's own.
    pub texture: Option<PathBuf>,
    /// Textures to render one labelled row each into one sheet.
    pub compare: Vec<PathBuf>,
    /// Output directory (default: INPUT/views for a synth directory, else ./<stem>-views).
    pub out: Option<PathBuf>,
    pub options: Options,
}

/// What a render run wrote.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The view PNGs: a list, or with `compare` one list per row.
    pub views: serde_json::Value,
    pub sheet: PathBuf,
    pub size: u32,
    pub lighting: Lighting,
    pub triangles: usize,
    pub adapter: String,
    pub render_seconds: f64,
}

impl crate::stage::Outcome for Outcome {
    fn json(&self) -> serde_json::Value {
        json!({
            "views": self.views,
            "sheet": self.sheet,
            "size": self.size,
            "lighting": self.lighting,
            "triangles": self.triangles,
            "adapter": self.adapter,
            "render_seconds": self.render_seconds,
        })
    }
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
/// The texture of `path` (an image, a GLB/glTF's base colour, or an output directory's
/// texture.png or mesh.glb); what the glTF reader noticed goes to `progress`.
pub fn load_texture(path: &Path, progress: &dyn Progress) -> Result<RgbaImage> {
    if path.is_dir() {
        let png = path.join("texture.png");
        if png.is_file() {
            return load_image(&png);
        }
        let glb = path.join("mesh.glb");
        if glb.is_file() {
            return load_texture(&glb, progress);
        }
        return Err(Error::input(path, "directory has neither texture.png nor mesh.glb"));
    }
    match extension(path).as_str() {
        "glb" | "gltf" => {
            let scene = scene::load_gltf(path)?;
            tell_notes(&scene, progress);
            scene.texture.ok_or_else(|| Error::input(path, "has no base-colour texture"))
        }
        _ => load_image(path),
    }
}

/// The reader's notes about a loaded scene, as status lines.
fn tell_notes(scene: &Scene, progress: &dyn Progress) {
    for note in &scene.notes {
        progress.note(&format!("render: {note}"));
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

pub fn run(args: &Request, progress: &dyn Progress) -> Result<Outcome> {
    let opts = args.options.clone();
    super::check_options(&opts)?;
    let input = match (&args.input, args.compare.first()) {
        (Some(i), _) => i.clone(),
        (None, Some(first)) => first.clone(),
        (None, None) => return Err(Error::input("render", "no INPUT mesh given")),
    };
    let scene = load_input(&input)?;
    tell_notes(&scene, progress);
    let mut textures: Vec<(String, RgbaImage)> = Vec::new();
    for t in &args.compare {
        textures.push((t.display().to_string(), load_texture(t, progress)?));
    }
    let own = match &args.texture {
        Some(t) => Some(load_texture(t, progress)?),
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
    progress.note(&format!("render: {} triangles on {}", scene.indices.len() / 3, gpu.describe()));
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
    progress.note(&format!("render: {} views in {render_seconds:.3} s", rows.iter().map(|r| r.1.len()).sum::<usize>()));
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
    Ok(Outcome {
        views: view_paths,
        sheet: sheet_path,
        size: opts.size,
        lighting: opts.lighting,
        triangles: scene.indices.len() / 3,
        adapter: gpu.describe(),
        render_seconds,
    })
}
