//! The `synth` binary's arguments, turned into [`super::Options`].

use super::{run_with, Options};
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
    /// Optimization steps (in total, counting those of a resumed checkpoint); with --scales one
    /// count per scale, comma-separated. Default 500 (--pyramid: 150,40,130, the finest scale
    /// cut on large tables: see --pyramid).
    #[arg(long)]
    pub steps: Option<String>,
    /// Adam's learning rate (halved after each of --milestones); L-BFGS: the largest texel
    /// change of its steepest-descent steps.
    #[arg(long, default_value_t = 0.1)]
    pub lr: f64,
    /// Steps after which the learning rate halves, comma-separated (empty: never). Default
    /// 200,400; with --scales/--pyramid the milestones count in the finest scale's own steps
    /// (the coarser scales keep the full rate), default 100. Adam only (a finest scale on
    /// L-BFGS, the multi-scale default, has no rate to decay).
    #[arg(long)]
    pub milestones: Option<String>,
    /// Optimizer: adam (the reference's, with --lr and --milestones) or lbfgs (L-BFGS in the
    /// box [0, 1] with a backtracking line search; every loss evaluation is one step, --lr
    /// sizes its steepest-descent steps, no milestones). With --scales/--pyramid one name for
    /// every scale or one per scale, comma-separated. Default adam; with --scales/--pyramid
    /// adam at the coarser scales and lbfgs at the finest (e.g. adam,adam,lbfgs).
    #[arg(long)]
    pub optimizer: Option<String>,
    /// (s, y) pairs L-BFGS keeps: each costs two vectors of 3 floats per texel (at 2048²,
    /// 2.7M texels, 65 MB a pair).
    /// Default 10; without this option, fewer where 10 would pass the default 4,000 MB target
    /// (at 2048² on a pyramid, say so on stderr).
    #[arg(long)]
    pub lbfgs_history: Option<usize>,
    /// Seed of the texture's initialization.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Layers whose Gram matrices enter the loss, comma-separated (block1_conv1, block1_pool,
    /// …); default every conv and every pool.
    #[arg(long)]
    pub layers: Option<String>,
    /// Rescale the exemplar by this factor before synthesis (one exemplar pixel ≈ one texel of
    /// the finest scale).
    #[arg(long, default_value_t = 1.0)]
    pub style_scale: f64,
    /// One exemplar pixel covers this many mesh units (e.g. 0.002): the exemplar is resampled
    /// from the tables' texel size, so the pattern has the same size on the surface at any
    /// resolution. Instead of --style-scale.
    #[arg(long, conflicts_with = "style_scale")]
    pub style_texel_size: Option<f64>,
    /// Coarse-to-fine: resolutions to optimize at, coarsest first, comma-separated; the last is
    /// the precompute's own (e.g. 128,256,512). The coarser tables of the same mesh come from
    /// the cache (computed when missing). Needs one --steps count per scale.
    #[arg(long, conflicts_with = "pyramid")]
    pub scales: Option<String>,
    /// Coarse-to-fine preset: --scales R/4,R/2,R --steps 150,40,130 --optimizer
    /// adam,adam,lbfgs (R: the precompute's resolution), the finest scale's steps cut where the
    /// plan would pass 5.75e7 texel-steps (steps × texels, every scale), but never below 60:
    /// every 512² keeps 150,40,130, the bunny at 1024² (718,734 texels) gets 150,40,60 (about
    /// 13 min on 2 Zen 3 cores). --resume --pyramid --steps 150,40,130 continues a cut run.
    #[arg(long)]
    pub pyramid: bool,
    /// Cache directory for the coarser tables of --scales/--pyramid (default: the cache the
    /// precompute file lives in, else $SURFTEX_CACHE, else ./cache).
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Fit the run in this many MB (default: the memory the system has available at the
    /// start): the CPU engine recomputes more blocks in the backward pass when needed (same
    /// results, slower); a run that cannot fit even so is refused up front with its estimate.
    #[arg(long)]
    pub max_memory: Option<f64>,
    /// Output directory.
    #[arg(long, default_value = "out/synth")]
    pub out: PathBuf,
    /// Also write texture.exr (linear float RGB).
    #[arg(long)]
    pub exr: bool,
    /// Continue from OUT/checkpoint.safetensors if it is there (same inputs and settings).
    #[arg(long)]
    pub resume: bool,
    /// Optimize continued border texels freely instead of tying them to the chart across the
    /// seam (for comparisons; on the GPU engine this keeps Adam on the device).
    #[arg(long)]
    pub untied: bool,
    /// How the style targets read the exemplar: `grid` (default: the 2D network on the
    /// pixels, the reference's), `rotated` (through the surface network on lattices turned
    /// against the exemplar, so its taps fall between pixels as on a curved chart) or
    /// `matched` (the two mixed by the tables' share of level-0 taps on a texel centre).
    #[arg(long, default_value = "grid", value_parser = ["grid", "matched", "rotated"])]
    pub style_sampling: String,
    /// Write a checkpoint every N steps (0: only at the end).
    #[arg(long, default_value_t = 50)]
    pub checkpoint_every: usize,
    /// Worker threads (default: all cores). The texture is identical whatever the count.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Style transfer: keep this content. An image in the precompute's UV layout, a textured
    /// mesh (.obj with map_Kd, .gltf/.glb with a base-colour texture), or `ao` (the mesh's
    /// ambient occlusion, also written as ao.png). Default layers become block1..5_conv1.
    #[arg(long, value_name = "SOURCE")]
    pub content: Option<String>,
    /// Weight of the content term (with --content).
    #[arg(long, default_value_t = crate::content::CONTENT_WEIGHT)]
    pub content_weight: f64,
    /// Layers whose features enter the content term, comma-separated (with --content).
    #[arg(long, default_value = crate::content::CONTENT_LAYER)]
    pub content_layers: String,
    /// Rays per texel of the AO bake (with --content ao).
    #[arg(long, default_value_t = crate::ao::AoOptions::default().rays)]
    pub ao_rays: usize,
    /// Engine: auto (the GPU on a hardware adapter, else the CPU), cpu, or gpu (any adapter,
    /// lavapipe included).
    #[arg(long, value_enum, default_value_t = EngineArg::Auto)]
    pub engine: EngineArg,
    /// Device memory (MiB) the GPU engine may use (default: the adapter's device-local memory
    /// where the backend reports it): a texture whose estimate is larger is refused up front
    /// (`gpu`) or left to the CPU engine (`auto`).
    #[arg(long)]
    pub gpu_memory: Option<f64>,
    /// GPU engine paths: auto (the faster ones the adapter's capabilities allow) or plain (the
    /// f32 reference path only, the same results; for comparisons).
    #[arg(long, value_enum, default_value_t = GpuPathsArg::Auto)]
    pub gpu_paths: GpuPathsArg,
    /// The CPU engine's conv arithmetic: f32, or bf16 (the GEMMs of the convs with 64 input
    /// channels or more on bf16 operands, accumulated in f32; needs a CPU with avx512_bf16,
    /// refused otherwise and with --engine gpu; faster where the CPU's bf16 dot product is,
    /// see docs/synth.md). The final loss is reported by the f32 engine either way.
    #[arg(long, value_enum, default_value_t = PrecisionArg::F32)]
    pub precision: PrecisionArg,
}

/// `--precision`'s values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PrecisionArg {
    F32,
    Bf16,
}

impl From<PrecisionArg> for crate::engine::Precision {
    fn from(a: PrecisionArg) -> Self {
        match a {
            PrecisionArg::F32 => Self::F32,
            PrecisionArg::Bf16 => Self::Bf16,
        }
    }
}

/// `--gpu-paths`' values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GpuPathsArg {
    Auto,
    Plain,
}

/// `--engine`'s values (the library's [`super::engine_choice::EngineChoice`] knows no clap).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EngineArg {
    /// The GPU engine on a hardware adapter, else the CPU engine.
    Auto,
    /// The native CPU engine.
    Cpu,
    /// The GPU engine on any adapter (hardware preferred, lavapipe accepted).
    Gpu,
}

impl From<EngineArg> for super::engine_choice::EngineChoice {
    fn from(a: EngineArg) -> Self {
        match a {
            EngineArg::Auto => Self::Auto,
            EngineArg::Cpu => Self::Cpu,
            EngineArg::Gpu => Self::Gpu,
        }
    }
}

/// The progress bar's template.
const BAR: &str = "synth {bar:32} {pos}/{len} [{elapsed_precise} < {eta_precise}] {msg}";

pub fn main(args: Args) -> Result<super::Outcome> {
    if let Some(t) = args.threads {
        if t == 0 {
            return Err(Error::input("--threads", "must be at least 1"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| Error::Internal(format!("thread pool: {e}")))?;
    }
    let multi = args.pyramid || args.scales.is_some();
    let milestones = match &args.milestones {
        Some(m) => m
            .split(',')
            .filter(|s| !s.trim().is_empty())
            .map(|s| s.trim().parse::<usize>().map_err(|_| Error::input("--milestones", format!("not a step count: {s:?}"))))
            .collect::<Result<Vec<_>>>()?,
        None if multi => super::pyramid::FINEST_MILESTONES.to_vec(),
        None => super::adam::REFERENCE_MILESTONES.to_vec(),
    };
    if !(args.lr.is_finite() && args.lr > 0.0) {
        return Err(Error::input("--lr", format!("must be positive, got {}", args.lr)));
    }
    let steps: Vec<usize> = match &args.steps {
        Some(s) => super::pyramid::parse_list(s, "--steps")?,
        None if args.scales.is_some() => return Err(Error::input("--steps", "--scales needs one step count per scale")),
        None => vec![500],
    };
    let mut cut_note = None;
    let plan = if multi {
        // Only the header is needed here; `run` opens and verifies the file.
        let pre = crate::precompute::Precompute::open_unverified(&args.precompute)?;
        let (finest, texels) = (pre.header().width, pre.tables().levels[0].count);
        Some(match &args.scales {
            Some(r) => super::pyramid::Plan { resolutions: super::pyramid::parse_list(r, "--scales")?, steps: steps.clone() },
            None if args.steps.is_none() => {
                let p = super::pyramid::Plan::preset(finest, texels, None);
                if p.steps[2] < super::pyramid::PRESET_STEPS[2] {
                    cut_note = Some(format!(
                        "synth: --pyramid at {finest}² ({texels} texels): {} steps, the finest scale cut from {} to keep the plan within {:.3e} texel-steps (pyramid::PRESET_WORK; --pyramid --steps sets the steps)",
                        p.steps.iter().map(ToString::to_string).collect::<Vec<_>>().join(","),
                        super::pyramid::PRESET_STEPS[2],
                        super::pyramid::PRESET_WORK
                    ));
                }
                p
            }
            None => super::pyramid::Plan::preset(finest, texels, Some(&steps)),
        })
    } else if steps.len() != 1 {
        return Err(Error::input("--steps", "several step counts need --scales"));
    } else {
        None
    };
    let scales = plan.as_ref().map_or(1, super::pyramid::Plan::len);
    let optimizer = match &args.optimizer {
        Some(o) => {
            let v = o
                .split(',')
                .map(|x| match x.trim() {
                    "adam" => Ok(super::Optimizer::Adam),
                    "lbfgs" => Ok(super::Optimizer::Lbfgs),
                    other => Err(Error::input("--optimizer", format!("unknown optimizer {other:?} (adam or lbfgs)"))),
                })
                .collect::<Result<Vec<_>>>()?;
            if v.len() != 1 && v.len() != scales {
                return Err(Error::input("--optimizer", format!("{} names for {scales} scales (give one, or one per scale)", v.len())));
            }
            v
        }
        None if multi => super::pyramid::default_optimizers(scales),
        None => vec![super::Optimizer::Adam],
    };
    if args.lbfgs_history == Some(0) {
        return Err(Error::input("--lbfgs-history", "must be at least 1"));
    }
    let mut opts = Options::new(args.precompute, args.style, args.weights, args.out);
    opts.optimizer = optimizer;
    opts.lbfgs_memory = args.lbfgs_history.unwrap_or(super::lbfgs::DEFAULT_MEMORY);
    opts.lbfgs_fit = args.lbfgs_history.is_none();
    opts.steps = plan.as_ref().map_or(steps[0], super::pyramid::Plan::total);
    opts.plan = plan;
    opts.style_texel_size = args.style_texel_size;
    opts.cache_dir = args.cache_dir;
    if let Some(m) = args.max_memory {
        if !(m.is_finite() && m > 0.0) {
            return Err(Error::input("--max-memory", format!("must be a positive number of MB, got {m}")));
        }
    }
    opts.max_memory_mb = args.max_memory;
    opts.lr = args.lr;
    opts.milestones = milestones;
    opts.seed = args.seed;
    opts.layers = match args.layers {
        None if args.content.is_some() => LayerSet::Named(crate::content::STYLE_LAYERS.map(String::from).to_vec()),
        None => LayerSet::All,
        Some(s) => LayerSet::Named(s.split(',').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect()),
    };
    opts.style_scale = args.style_scale;
    opts.exr = args.exr;
    opts.untied = args.untied;
    opts.style_sampling = super::style_sampling::StyleSampling::parse(&args.style_sampling).expect("clap checked the value");
    opts.resume = args.resume;
    opts.checkpoint_every = args.checkpoint_every;
    opts.content = args.content.as_deref().map(|s| super::ContentOptions {
        source: crate::content::Source::parse(s, crate::ao::AoOptions { rays: args.ao_rays, ..Default::default() }),
        weight: args.content_weight,
        layers: args.content_layers.split(',').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect(),
    });
    opts.engine = args.engine.into();
    if let Some(m) = args.gpu_memory {
        if !(m.is_finite() && m > 0.0) {
            return Err(Error::input("--gpu-memory", format!("must be a positive number of MiB, got {m}")));
        }
    }
    opts.gpu_memory_mb = args.gpu_memory;
    opts.gpu_plain = args.gpu_paths == GpuPathsArg::Plain;
    opts.precision = args.precision.into();
    if args.quiet {
        run_with(&opts, &crate::stage::Silent)
    } else {
        let t = crate::cli::Terminal::bar(BAR);
        if let Some(n) = &cut_note {
            crate::stage::Progress::note(&t, n);
        }
        run_with(&opts, &t)
    }
}
