//! The `synth` binary's arguments and body.

use super::{run, Options};
use crate::engine::LayerSet;
use crate::error::{Error, Result};
use std::path::PathBuf;

/// `synth PRECOMPUTE STYLE_IMAGE [options]`.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "synth", about = "Synthesize a texture for a precomputed mesh from a style exemplar")]
pub struct Args {
    /// The precompute file (from `precompute`).
    pub precompute: PathBuf,
    /// The style exemplar (PNG, JPEG).
    pub style: PathBuf,
    /// VGG weights (native safetensors; `make weights` writes the default).
    #[arg(long, default_value = "cache/weights/vgg16-imagenet.safetensors")]
    pub weights: PathBuf,
    /// Optimization steps (in total, counting those of a resumed checkpoint).
    #[arg(long, default_value_t = 500)]
    pub steps: usize,
    /// Adam's learning rate (halved after each of --milestones).
    #[arg(long, default_value_t = 0.1)]
    pub lr: f64,
    /// Steps after which the learning rate halves, comma-separated (empty: never).
    #[arg(long, default_value = "200,400")]
    pub milestones: String,
    /// Seed of the texture's initialization.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Layers whose Gram matrices enter the loss, comma-separated (block1_conv1, block1_pool,
    /// …); default every conv and every pool.
    #[arg(long)]
    pub layers: Option<String>,
    /// Rescale the exemplar by this factor before synthesis (one exemplar pixel ≈ one texel).
    #[arg(long, default_value_t = 1.0)]
    pub style_scale: f64,
    /// Output directory.
    #[arg(long, default_value = "out/synth")]
    pub out: PathBuf,
    /// Also write texture.exr (linear float RGB).
    #[arg(long)]
    pub exr: bool,
    /// Continue from OUT/checkpoint.safetensors if it is there (same inputs and settings).
    #[arg(long)]
    pub resume: bool,
    /// Write a checkpoint every N steps (0: only at the end).
    #[arg(long, default_value_t = 50)]
    pub checkpoint_every: usize,
    /// Worker threads (default: all cores). The texture is identical whatever the count.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Engine: auto (the GPU on a hardware adapter, else the CPU), cpu, or gpu (any adapter,
    /// lavapipe included).
    #[arg(long, value_enum, default_value_t = super::engine_choice::EngineChoice::Auto)]
    pub engine: super::engine_choice::EngineChoice,
}

pub fn main(args: Args) -> Result<serde_json::Value> {
    if let Some(t) = args.threads {
        if t == 0 {
            return Err(Error::input("--threads", "must be at least 1"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| Error::Internal(format!("thread pool: {e}")))?;
    }
    let milestones = args
        .milestones
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse::<usize>().map_err(|_| Error::input("--milestones", format!("not a step count: {s:?}"))))
        .collect::<Result<Vec<_>>>()?;
    if !(args.lr.is_finite() && args.lr > 0.0) {
        return Err(Error::input("--lr", format!("must be positive, got {}", args.lr)));
    }
    let mut opts = Options::new(args.precompute, args.style, args.weights, args.out);
    opts.steps = args.steps;
    opts.lr = args.lr;
    opts.milestones = milestones;
    opts.seed = args.seed;
    opts.layers = match args.layers {
        None => LayerSet::All,
        Some(s) => LayerSet::Named(s.split(',').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect()),
    };
    opts.style_scale = args.style_scale;
    opts.exr = args.exr;
    opts.resume = args.resume;
    opts.checkpoint_every = args.checkpoint_every;
    opts.progress = !args.quiet;
    opts.engine = args.engine;
    Ok(run(&opts)?.json())
}
