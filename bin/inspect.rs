//! `inspect FILE`: summary of a precompute file or weights; `--verify`, `--export DIR` (.npy),
//! `--png DIR` (pictures on the UV layout); `--import-to OUT` converts weights; `--ao OUT.png`
//! bakes a precompute's ambient occlusion.
//! `--png DIR` (pictures on the UV layout); `--import-to OUT` converts weights; a synth output
//! directory or a textured GLB: its seam measure (`--dots TABLES`: and its dot measure).
use clap::Parser;
use std::path::PathBuf;
use surftex::weights::{Arch, Preprocessing};

#[derive(Parser)]
#[command(about = "Summarize, verify, export or convert a surftex artifact")]
struct Args {
    /// A precompute file, native weights (.safetensors), or weights to import.
    file: PathBuf,
    /// Re-hash the payload and compare with the stored hash.
    #[arg(long)]
    verify: bool,
    /// Write NumPy .npy arrays of a precompute file into DIR.
    #[arg(long, value_name = "DIR")]
    export: Option<PathBuf>,
    /// Write debug pictures on the UV layout into DIR.
    #[arg(long, value_name = "DIR")]
    png: Option<PathBuf>,
    /// Import weights (ONNX, PyTorch .pth/.pt, timm .safetensors, Keras .h5) into OUT.
    #[arg(long, value_name = "OUT")]
    import_to: Option<PathBuf>,
    /// Architecture of imported weights when the file does not say (vgg16, vgg19).
    #[arg(long, value_parser = parse_arch)]
    arch: Option<Arch>,
    /// Preprocessing of imported weights (caffe-bgr, torch-rgb) when the importer's guess is wrong.
    #[arg(long, value_parser = parse_preprocessing)]
    preprocessing: Option<Preprocessing>,
    /// Provenance written into imported weights' metadata.
    #[arg(long)]
    source: Option<String>,
    /// Licence written into imported weights' metadata.
    #[arg(long)]
    license: Option<String>,
    /// Bake the ambient occlusion of a precompute file's used texels into OUT (PNG, grey).
    #[arg(long, value_name = "OUT")]
    ao: Option<PathBuf>,
    /// Rays per texel of the AO bake (default 32).
    #[arg(long, value_name = "N")]
    ao_rays: Option<usize>,
    /// For a textured output (a synth output directory or a GLB): also measure the dots of its
    /// texture on this precompute file's texels (the tables the texture was synthesized on).
    #[arg(long, value_name = "TABLES")]
    dots: Option<PathBuf>,
}

fn parse_preprocessing(s: &str) -> Result<Preprocessing, String> {
    Preprocessing::parse(s).ok_or_else(|| format!("unknown preprocessing {s:?} (caffe-bgr, torch-rgb)"))
}

fn parse_arch(s: &str) -> Result<Arch, String> {
    match s {
        "vgg16" => Ok(Arch::Vgg16),
        "vgg19" => Ok(Arch::Vgg19),
        _ => Err(format!("unknown architecture {s:?} (vgg16, vgg19)")),
    }
}

fn main() {
    let a = Args::parse();
    let req = surftex::inspect::Request {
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
    };
    surftex::cli::run("inspect", move || surftex::inspect::run(&req));
}
