//! The `inspect` binary's arguments, turned into a [`super::Request`].

use super::{run, Request};
use crate::error::Result;
use crate::weights::{Arch, Preprocessing};
use std::path::PathBuf;

/// `inspect FILE [options]`.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "inspect", about = "Summarize, verify, export or convert a surftex artifact")]
pub struct Args {
    /// A precompute file, native weights (.safetensors), or weights to import.
    pub file: PathBuf,
    /// Re-hash the payload and compare with the stored hash.
    #[arg(long)]
    pub verify: bool,
    /// Write NumPy .npy arrays of a precompute file into DIR.
    #[arg(long, value_name = "DIR")]
    pub export: Option<PathBuf>,
    /// Write debug pictures on the UV layout into DIR.
    #[arg(long, value_name = "DIR")]
    pub png: Option<PathBuf>,
    /// Import weights (ONNX, PyTorch .pth/.pt, timm .safetensors, Keras .h5) into OUT.
    #[arg(long, value_name = "OUT")]
    pub import_to: Option<PathBuf>,
    /// Architecture of imported weights when the file does not say (vgg16, vgg19).
    #[arg(long, value_parser = parse_arch)]
    pub arch: Option<Arch>,
    /// Preprocessing of imported weights (caffe-bgr, torch-rgb) when the importer's guess is wrong.
    #[arg(long, value_parser = parse_preprocessing)]
    pub preprocessing: Option<Preprocessing>,
    /// Provenance written into imported weights' metadata.
    #[arg(long)]
    pub source: Option<String>,
    /// Licence written into imported weights' metadata.
    #[arg(long)]
    pub license: Option<String>,
    /// Bake the ambient occlusion of a precompute file's used texels into OUT (PNG, grey).
    #[arg(long, value_name = "OUT")]
    pub ao: Option<PathBuf>,
    /// Rays per texel of the AO bake (default 32).
    #[arg(long, value_name = "N")]
    pub ao_rays: Option<usize>,
    /// For a textured output (a synth output directory or a GLB): also measure the dots of its
    /// texture on this precompute file's texels (the tables the texture was synthesized on).
    #[arg(long, value_name = "TABLES")]
    pub dots: Option<PathBuf>,
}

fn parse_preprocessing(s: &str) -> std::result::Result<Preprocessing, String> {
    Preprocessing::parse(s).ok_or_else(|| format!("unknown preprocessing {s:?} (caffe-bgr, torch-rgb)"))
}

fn parse_arch(s: &str) -> std::result::Result<Arch, String> {
    match s {
        "vgg16" => Ok(Arch::Vgg16),
        "vgg19" => Ok(Arch::Vgg19),
        _ => Err(format!("unknown architecture {s:?} (vgg16, vgg19)")),
    }
}

/// The request from the arguments.
pub fn request(a: Args) -> Request {
    Request {
        file: a.file,
        verify: a.verify,
        export: a.export,
        png: a.png,
        import_to: a.import_to,
        arch: a.arch,
        preprocessing: a.preprocessing,
        source: a.source,
        license: a.license,
        ao: a.ao,
        ao_rays: a.ao_rays,
        dots: a.dots,
    }
}

pub fn main(args: Args) -> Result<serde_json::Value> {
    run(&request(args), &crate::cli::Terminal::notes())
}
