//! `inspect`: one entry point for every artifact. It sniffs the file and hands it to the stage
//! that owns the format: precompute files (by magic), weights (safetensors), or imports weights
//! from another format with `--import-to`.

use crate::error::{Error, Result};
use crate::precompute::{self, InspectOptions};
use crate::weights::{self, Arch, ImportOptions, Preprocessing};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Everything `inspect` can be asked.
#[derive(Clone, Debug, Default)]
pub struct Request {
    pub file: PathBuf,
    pub verify: bool,
    pub export: Option<PathBuf>,
    pub png: Option<PathBuf>,
    /// Import the weights in `file` into this native safetensors file.
    pub import_to: Option<PathBuf>,
    pub arch: Option<Arch>,
    /// Import options: preprocessing, provenance and licence written into the metadata.
    pub preprocessing: Option<Preprocessing>,
    pub source: Option<String>,
    pub license: Option<String>,
    /// Bake the ambient occlusion of a precompute file's texels into this PNG.
    pub ao: Option<PathBuf>,
    /// Rays per texel of that bake (default [`crate::ao::AoOptions`]'s).
    pub ao_rays: Option<usize>,
    /// For a textured output: the precompute file to measure its dots on.
    pub dots: Option<PathBuf>,
}

pub fn run(req: &Request) -> Result<serde_json::Value> {
    if let Some(dst) = &req.import_to {
        let opts = ImportOptions {
            arch: req.arch,
            preprocessing: req.preprocessing,
            source: req.source.clone(),
            license: req.license.clone(),
            ..Default::default()
        };
        return weights::import_with(&req.file, dst, &opts);
    }
    if let Some(png) = &req.ao {
        let opts = crate::ao::AoOptions { rays: req.ao_rays.unwrap_or(crate::ao::AoOptions::default().rays), ..Default::default() };
        return crate::ao::write_png(&req.file, png, &opts);
    }
    if req.file.is_dir() {
        return textured(req);
    }
    match sniff(&req.file)? {
        Kind::Gltf => textured(req),
        Kind::Precompute => precompute::inspect(
            &req.file,
            &InspectOptions { verify: req.verify, export: req.export.clone(), png: req.png.clone() },
        ),
        Kind::Safetensors => weights::describe(&req.file),
        Kind::Unknown => Err(Error::input(
            &req.file,
            "not a surftex precompute file or safetensors weights (to convert ONNX/PyTorch/Keras \
             weights use `inspect FILE --import-to OUT.safetensors`)",
        )),
    }
}

/// A synth output directory or a textured GLB: the seam measure, and with `--dots` the dot
/// measure of its texture on those tables.
fn textured(req: &Request) -> Result<serde_json::Value> {
    let mut j = crate::measure::seam_of_output(&req.file)?;
    if let Some(tables) = &req.dots {
        let pre = precompute::Precompute::open(tables)?;
        let (_, img, _) = crate::measure::load_textured(&req.file)?;
        j["dots"] = crate::measure::dots::of_texture(&pre, &img)?.json();
    }
    Ok(j)
}

enum Kind {
    Gltf,
    Precompute,
    Safetensors,
    Unknown,
}

fn sniff(path: &Path) -> Result<Kind> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
    let mut head = [0u8; 9];
    let n = read_up_to(&mut f, &mut head).map_err(|e| Error::io(path, e))?;
    if n >= 8 && &head[..8] == precompute::MAGIC {
        return Ok(Kind::Precompute);
    }
    if n >= 4 && &head[..4] == b"glTF" {
        return Ok(Kind::Gltf);
    }
    // safetensors: u64 little-endian header length, then a JSON object.
    if n == 9 && head[8] == b'{' {
        return Ok(Kind::Safetensors);
    }
    Ok(Kind::Unknown)
}

fn read_up_to(f: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}
