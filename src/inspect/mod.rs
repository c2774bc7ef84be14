//! `inspect`: one entry point for every artifact. It sniffs the file and hands it to the stage
//! that owns the format: precompute files (by magic), weights (safetensors), or imports weights
//! from another format with `--import-to`.

pub mod cli;

use crate::error::{Error, Result};
use crate::precompute::{self, InspectOptions};
use crate::weights::{self, Arch, ImportOptions, Preprocessing};
use crate::sniff::{self, Magic};
use std::path::PathBuf;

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

/// What `inspect` finds (the JSON line); the summary in words goes to `progress`.
pub fn run(req: &Request, progress: &dyn crate::stage::Progress) -> Result<serde_json::Value> {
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
    match sniff::file(&req.file)? {
        Magic::Glb => textured(req),
        Magic::Precompute => precompute::inspect_with(
            &req.file,
            &InspectOptions { verify: req.verify, export: req.export.clone(), png: req.png.clone() },
            progress,
        ),
        Magic::Safetensors => weights::describe(&req.file),
        _ => Err(Error::input(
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
