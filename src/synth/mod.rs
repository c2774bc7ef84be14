//! synth: optimize a texture so that the surface network's Gram matrices match the 2D
//! network's on the exemplar, and write the results.
//!
//! - [`adam`]: the optimizer and its learning-rate schedule.
//! - [`lbfgs`]: L-BFGS in the box (`--optimizer lbfgs`), one evaluation per step.
//! - [`image_io`]: the style image in, the texture (dilated PNG, EXR) out.
//! - [`plot`]: the loss curve.
//! - [`checkpoint`]: the state `--resume` continues from.
//! - [`pyramid`]: coarse-to-fine runs (`--scales`, `--pyramid`): the plan, the learning-rate
//!   rule across scales, the coarser tables through the cache.
//! - [`transfer`]: a texture from one resolution's texels to the next one's.
//! - [`memory`]: the run's memory estimate, checked before anything runs.
//!
//! Defaults follow the reference code (REFERENCE-NOTES.md): every conv and pool output, texels
//! initialized uniform in [0, 0.2] (seeded), Adam lr 0.1 halved after steps 200 and 400, 500
//! steps, clamp to [0, 1] after every step. Unused texels are not optimized (they are not in
//! the tables); the written texture fills the gutter around each chart from across the seam
//! ([`gutter_fill`]) and the rest by dilation.
//! - [`ties`]: continued border texels tied to the chart across the seam (a reparameterization
//!   of the optimized texels; exact on the CPU engine).
//! - [`content`]: style transfer (`--content`): the content texels and their outputs.

pub mod adam;
pub mod checkpoint;
pub mod cli;
pub mod content;
pub mod engine_choice;
pub mod gpu_loop;
pub mod gutter_fill;
pub mod image_io;
pub mod lbfgs;
pub mod memory;
pub mod plot;
pub mod pyramid;
pub mod transfer;
pub mod ties;
pub mod style_sampling;

use crate::atomic;
use crate::engine::{Content, CpuEngine, Domain, Engine, Gram, LayerSet, Loss, Network, Objective, Precision};
use crate::error::{Error, Result};
use crate::precompute::Precompute;
use crate::weights::Vgg;
use adam::{scheduled_lr, Adam};
use checkpoint::Checkpoint;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Everything a synth run depends on.
#[derive(Clone, Debug)]
pub struct Options {
    pub precompute: PathBuf,
    pub style: PathBuf,
    pub weights: PathBuf,
    pub steps: usize,
    pub lr: f64,
    /// Steps after which the learning rate halves; in a run of several scales, counted in the
    /// finest scale's own steps (the coarser ones keep the full rate; see [`pyramid`] and its
    /// [`pyramid::FINEST_MILESTONES`]).
    pub milestones: Vec<usize>,
    pub seed: u64,
    pub layers: LayerSet,
    pub style_scale: f64,
    pub out: PathBuf,
    pub exr: bool,
    pub resume: bool,
    /// No border ties (`--untied`; see [`ties`]): continued border texels optimized freely, and
    /// on the GPU engine the whole step on the device.
    pub untied: bool,
    /// How the style targets read the exemplar (`--style-sampling`; [`style_sampling`]).
    pub style_sampling: style_sampling::StyleSampling,
    /// Write a checkpoint every this many steps (and at the end); 0: only at the end.
    pub checkpoint_every: usize,
    /// Coarse-to-fine: resolutions and steps per scale (the last = the tables' own resolution);
    /// `None`: one scale of `steps` steps.
    pub plan: Option<pyramid::Plan>,
    /// One exemplar pixel covers this many mesh units (instead of `style_scale`): the exemplar
    /// is resampled by `style_texel_size / texel size` at every scale.
    pub style_texel_size: Option<f64>,
    /// Cache of the coarser tables (default: the one the precompute file lives in).
    pub cache_dir: Option<PathBuf>,
    /// Refuse a run whose memory estimate exceeds this many MB (default: what the system has
    /// available when the run starts).
    pub max_memory_mb: Option<f64>,
    /// Style transfer: keep this content (`--content`); `None` for plain synthesis.
    pub content: Option<ContentOptions>,
    /// Which engine runs the surface network.
    pub engine: engine_choice::EngineChoice,
    /// The optimizer of each scale (coarsest first); one entry: every scale.
    pub optimizer: Vec<Optimizer>,
    /// (s, y) pairs L-BFGS keeps (`--lbfgs-history`).
    pub lbfgs_memory: usize,
    /// Whether fewer pairs may be kept where `lbfgs_memory` would pass the default memory
    /// target (`memory::plan_default_fit`; true unless `--lbfgs-history` was given).
    pub lbfgs_fit: bool,
    /// The GPU engine's device memory budget in MiB (default: the adapter's device-local memory).
    pub gpu_memory_mb: Option<f64>,
    /// The GPU engine on its plain f32 path only (`--gpu-paths plain`), not the faster paths
    /// the adapter's capabilities allow.
    pub gpu_plain: bool,
    /// The CPU engine's conv arithmetic (`--precision`; [`check_precision`]). The final loss
    /// a run reports is the f32 engine's either way.
    pub precision: Precision,
}

/// Whether `precision` can run with `engine` on a CPU with (`cpu_has_bf16`) or without the
/// `avx512_bf16` instructions; bf16 is refused up front (input error on `--precision`, exit 2)
/// on a CPU without them and with `--engine gpu` (the GPU engine computes in f32; `auto` then
/// keeps the CPU engine).
pub fn check_precision(precision: Precision, engine: engine_choice::EngineChoice, cpu_has_bf16: bool) -> Result<()> {
    match precision {
        Precision::F32 => Ok(()),
        Precision::Bf16 if engine == engine_choice::EngineChoice::Gpu => {
            Err(Error::input("--precision", "bf16 is the CPU engine's path (the GPU engine computes in f32): use --engine cpu or auto"))
        }
        Precision::Bf16 if !cpu_has_bf16 => Err(Error::input(
            "--precision",
            "bf16 needs the CPU feature avx512_bf16 (AVX-512 BF16), which this CPU lacks: use --precision f32",
        )),
        Precision::Bf16 => Ok(()),
    }
}

/// The optimizer of a scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Optimizer {
    /// Adam with the learning-rate schedule (the reference's).
    Adam,
    /// L-BFGS in the box ([`lbfgs`]): every evaluation one step; `--lr` sizes its
    /// steepest-descent steps, the milestones do not apply.
    Lbfgs,
}

impl Optimizer {
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Adam => "adam",
            Optimizer::Lbfgs => "lbfgs",
        }
    }
}

impl Options {
    /// The optimizer of scale `k`.
    pub fn optimizer_at(&self, k: usize) -> Optimizer {
        *self.optimizer.get(k).or(self.optimizer.last()).unwrap_or(&Optimizer::Adam)
    }
}

/// Style transfer (`--content`): the content source and its term. The reference code's
/// defaults are [`crate::content::CONTENT_WEIGHT`], [`crate::content::CONTENT_LAYER`], and
/// style layers [`crate::content::STYLE_LAYERS`] (set `Options::layers` to those).
#[derive(Clone, Debug)]
pub struct ContentOptions {
    pub source: crate::content::Source,
    pub weight: f64,
    pub layers: Vec<String>,
}

impl Options {
    /// The defaults of the reference code for the three inputs.
    pub fn new(precompute: PathBuf, style: PathBuf, weights: PathBuf, out: PathBuf) -> Options {
        Options {
            precompute,
            style,
            weights,
            steps: 500,
            lr: 0.1,
            milestones: adam::REFERENCE_MILESTONES.to_vec(),
            seed: 0,
            layers: LayerSet::All,
            style_scale: 1.0,
            out,
            exr: false,
            resume: false,
            untied: false,
            style_sampling: style_sampling::StyleSampling::default(),
            checkpoint_every: 50,
            plan: None,
            style_texel_size: None,
            cache_dir: None,
            max_memory_mb: None,
            content: None,
            engine: engine_choice::EngineChoice::Auto,
            optimizer: vec![Optimizer::Adam],
            lbfgs_memory: lbfgs::DEFAULT_MEMORY,
            lbfgs_fit: true,
            gpu_memory_mb: None,
            gpu_plain: false,
            precision: Precision::F32,
        }
    }
}

/// What a run produced (also the JSON line of the binary).
#[derive(Clone, Debug)]
pub struct Outcome {
    pub texture: PathBuf,
    pub exr: Option<PathBuf>,
    pub glb: PathBuf,
    pub loss_csv: PathBuf,
    pub loss_png: PathBuf,
    pub checkpoint: PathBuf,
    pub initial_loss: f64,
    pub final_loss: f64,
    pub steps: usize,
    pub steps_run: usize,
    pub seconds: f64,
    pub seconds_per_step: f64,
    pub losses: Vec<f64>,
    /// Resolution of each scale run (one entry for a single-scale run).
    pub scales: Vec<u32>,
    /// The memory estimate the run was checked against (MB, the largest scale's).
    pub memory_estimate_mb: f64,
    /// Style transfer: source, settings and the final loss's parts (`null` otherwise).
    pub content: Option<serde_json::Value>,
    /// The seam measure of the written texture (`crate::measure::seam`); NaN where the mesh
    /// has no seam or no interior edge.
    pub seam_ratio: f64,
    /// The engine that ran ("cpu" or "gpu") and, for the GPU, its adapter.
    pub engine: String,
    /// The CPU engine's conv arithmetic ("f32" or "bf16", `--precision`).
    pub precision: String,
    pub adapter: Option<String>,
    /// Device memory the GPU engine held (MiB, the largest scale's).
    pub gpu_memory_mb: Option<f64>,
    /// The CPU engine's blocks (0 = block1) recomputed in the backward pass at the finest
    /// scale to fit the memory limit (`synth::memory::plan`).
    pub recomputed_blocks: Vec<usize>,
    /// What each scale run by this invocation cost, coarsest first (a resumed run lists the
    /// scales it ran).
    pub per_scale: Vec<ScaleTime>,
    /// The (s, y) pairs L-BFGS kept (`None` when no scale ran L-BFGS): `--lbfgs-history`, or
    /// fewer where the default would pass the default memory target.
    pub lbfgs_history: Option<usize>,
}

/// One scale's share of a run: its steps (loss and gradient evaluations) and the seconds of
/// its optimization loop, from its first step to its last (the engine's set-up and the transfer
/// to the next scale are outside), so `seconds / steps` is that resolution's cost per step.
#[derive(Clone, Debug, PartialEq)]
pub struct ScaleTime {
    pub resolution: u32,
    pub steps: usize,
    pub seconds: f64,
}

impl Outcome {
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "texture": self.texture,
            "exr": self.exr,
            "glb": self.glb,
            "loss_csv": self.loss_csv,
            "loss_png": self.loss_png,
            "checkpoint": self.checkpoint,
            "initial_loss": self.initial_loss,
            "final_loss": self.final_loss,
            "steps": self.steps,
            "steps_run": self.steps_run,
            "seconds": self.seconds,
            "seconds_per_step": self.seconds_per_step,
            "scales": self.scales,
            "memory_estimate_mb": self.memory_estimate_mb,
            "content": self.content,
            "seam_ratio": if self.seam_ratio.is_finite() { serde_json::json!(self.seam_ratio) } else { serde_json::Value::Null },
            "engine": self.engine,
            "precision": self.precision,
            "adapter": self.adapter,
            "gpu_memory_mb": self.gpu_memory_mb,
            "recomputed_blocks": self.recomputed_blocks,
            "per_scale": self.per_scale.iter().map(|t| serde_json::json!({
                "resolution": t.resolution,
                "steps": t.steps,
                "seconds": t.seconds,
                "seconds_per_step": if t.steps > 0 { t.seconds / t.steps as f64 } else { 0.0 },
            })).collect::<Vec<_>>(),
            "lbfgs_history": self.lbfgs_history,
        })
    }
}

impl crate::stage::Outcome for Outcome {
    fn json(&self) -> serde_json::Value {
        Outcome::json(self)
    }
}

/// A loss that stops being finite comes from weights whose values overflow f32 arithmetic (the
/// style is clamped to [0,1], the texels start in [0,0.2]): the weights file's fault, exit 2.
fn non_finite_loss_is_the_weights(e: Error, weights: &Path) -> Error {
    match e {
        Error::Internal(m) if m.starts_with("loss became") => Error::input(
            weights,
            format!("{m}: the weights overflow single precision (values far outside a trained network's range?)"),
        ),
        other => other,
    }
}

/// The style image as the 2D network's domain and input, checked against what the chosen
/// layers need (each pooling halves it; the deepest chosen layer needs at least one pixel).
pub fn style_targets(net: &Network, style: &Path, scale: f64) -> Result<Vec<Gram>> {
    style_targets_with(net, style, scale, 1.0)
}

/// [`style_targets`] with the 2D reading weighed by `grid_weight` against the rotated one
/// ([`style_sampling`]; [`style_sampling::StyleSampling::grid_weight`]).
pub fn style_targets_with(net: &Network, style: &Path, scale: f64, grid_weight: f64) -> Result<Vec<Gram>> {
    let img = image_io::load_style(style, scale)?;
    let need = 1usize << (net.levels_needed() - 1);
    if img.width < need || img.height < need {
        return Err(Error::input(
            style,
            format!(
                "style image is {}x{} (after --style-scale), the chosen layers need at least {need}x{need}",
                img.width, img.height
            ),
        ));
    }
    let e = grid_weight.clamp(0.0, 1.0);
    // An exemplar too small for a turned lattice is read the 2D way (`rotated_grams`: None).
    let rotated = if e < 1.0 { style_sampling::rotated_grams(net, &img)? } else { None };
    let grid = || CpuEngine::new(net, Domain::Grid { width: img.width, height: img.height })?.grams(&img.data);
    match rotated {
        None => grid(),
        Some(r) if e <= 0.0 => Ok(r),
        Some(r) => Ok(style_sampling::mix(&grid()?, &r, e)),
    }
}

/// Texels uniform in [0, 0.2] from `seed` (ChaCha8: the same on every platform).
pub fn initial_texels(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n * 3).map(|_| rng.random_range(0.0..0.2f32)).collect()
}

/// The optimization loop on any engine: `steps` total, starting from `state` (a fresh start or
/// a checkpoint). Calls `each` after every step with (step, loss).
pub fn optimize(
    engine: &mut dyn Engine,
    targets: &[Gram],
    state: &mut Checkpoint,
    steps: usize,
    lr: f64,
    milestones: &[usize],
    each: impl FnMut(&Checkpoint) -> Result<()>,
) -> Result<()> {
    optimize_with(engine, &Objective::style(targets), state, steps, |step| scheduled_lr(lr, milestones, step), each)
}

/// [`optimize`] for any objective (style transfer: with a content term, whose per-step parts go
/// to `state.loss_parts`) and any learning-rate rule (`lr_at(step)`, global step), up to global
/// step `steps`.
pub fn optimize_with(
    engine: &mut dyn Engine,
    objective: &Objective,
    state: &mut Checkpoint,
    steps: usize,
    lr_at: impl Fn(usize) -> f64,
    mut each: impl FnMut(&Checkpoint) -> Result<()>,
) -> Result<()> {
    let mut grad = vec![0.0f32; state.texels.len()];
    while state.step < steps {
        let loss = engine.loss_grad(&state.texels, objective, &mut grad)?;
        if !loss.total.is_finite() {
            return Err(Error::Internal(format!("loss became {} at step {}", loss.total, state.step)));
        }
        let lr_now = lr_at(state.step);
        state.adam.step(&mut state.texels, &grad, lr_now, 0.0, 1.0);
        record(state, objective, &loss, &mut each)?;
    }
    Ok(())
}

/// The end of every step, whichever the optimizer: the loss row (and its parts for a style
/// transfer), the step count, then the caller's `each` (progress, checkpoints).
fn record(state: &mut Checkpoint, objective: &Objective, loss: &Loss, each: &mut impl FnMut(&Checkpoint) -> Result<()>) -> Result<()> {
    state.losses.push(loss.total);
    if objective.content.is_some() {
        state.loss_parts.push([loss.style, loss.content]);
    }
    state.step += 1;
    each(state)
}

/// The L-BFGS loop ([`lbfgs`]) on any engine and objective, up to global step `steps`: one
/// evaluation per step; `lr` sizes the steepest-descent steps. `state.lbfgs` must be set.
pub fn optimize_lbfgs(
    engine: &mut dyn Engine,
    objective: &Objective,
    state: &mut Checkpoint,
    steps: usize,
    lr: f64,
    mut each: impl FnMut(&Checkpoint) -> Result<()>,
) -> Result<()> {
    let mut grad = vec![0.0f32; state.texels.len()];
    // The direction of the current line search, recomputed (the same bits) after a resume.
    let mut dir: Option<Vec<f32>> = None;
    while state.step < steps {
        let lb = state.lbfgs.as_mut().ok_or_else(|| Error::Internal("L-BFGS loop without its state".into()))?;
        let loss = if lb.needs_start() {
            let loss = engine.loss_grad(&state.texels, objective, &mut grad)?;
            if !loss.total.is_finite() {
                return Err(Error::Internal(format!("loss became {} at step {}", loss.total, state.step)));
            }
            lb.start(loss.total, &grad);
            loss
        } else {
            let d = dir.get_or_insert_with(|| lb.direction(&state.texels, lr));
            let xt = lb.trial(&state.texels, d);
            let loss = engine.loss_grad(&xt, objective, &mut grad)?;
            // A non-finite trial loss is only a rejected trial; the iterate's loss is finite.
            if lb.judge(&mut state.texels, xt, loss.total, &grad) == lbfgs::Outcome::Accepted || lb.trials == 0 {
                dir = None;
            }
            loss
        };
        record(state, objective, &loss, &mut each)?;
    }
    Ok(())
}

/// A fresh optimizer state for `state.texels` (a scale's start): Adam's zero moments, or an
/// empty L-BFGS history (and no Adam moments).
fn set_optimizer(state: &mut Checkpoint, o: Optimizer, lbfgs_memory: usize) {
    let n = state.texels.len();
    match o {
        Optimizer::Adam => {
            state.adam = Adam::new(n);
            state.lbfgs = None;
        }
        Optimizer::Lbfgs => {
            state.adam = Adam::new(0);
            state.lbfgs = Some(lbfgs::Lbfgs::new(lbfgs_memory, n));
        }
    }
}

fn fingerprint(opts: &Options, pre: &Precompute, layers: &[String], content: Option<&[f32]>) -> Result<String> {
    // The cache's key framing; the file digests are the cache's file hash (raw 32 bytes).
    let mut k = crate::cache::KeyBuilder::unstaged();
    k.str("format", checkpoint::FORMAT);
    k.str("precompute", pre.key());
    k.bytes("style", crate::cache::file_digest(&opts.style)?.as_bytes());
    k.f64("style_scale", opts.style_scale);
    k.bytes("weights", crate::cache::file_digest(&opts.weights)?.as_bytes());
    k.str("layers", &layers.join(","));
    k.u64("seed", opts.seed);
    k.f64("lr", opts.lr);
    let ms: Vec<u8> = opts.milestones.iter().flat_map(|m| (*m as u64).to_le_bytes()).collect();
    k.bytes("milestones", &ms);
    // Coarse-to-fine settings only when used, so single-scale checkpoints keep their prints.
    // The last scale's steps may grow on resume, as a single scale's may.
    if let Some(p) = opts.plan.as_ref().filter(|p| p.len() > 1) {
        let r: Vec<u8> = p.resolutions.iter().flat_map(|r| (*r as u64).to_le_bytes()).collect();
        k.bytes("scales", &r);
        let st: Vec<u8> = p.steps[..p.len() - 1].iter().flat_map(|s| (*s as u64).to_le_bytes()).collect();
        k.bytes("scale_steps", &st);
        // The learning-rate rule across scales (pyramid.rs): a checkpoint of an earlier rule
        // (scale i at lr/2^i; every scale's own milestones) is another run, refused rather than
        // continued on other rates.
        k.str("scale_lr", "finest-milestones");
    }
    if let Some(x) = opts.style_texel_size {
        k.f64("style_texel_size", x);
    }
    // L-BFGS on any scale: the optimizer of every scale and the history size (an Adam run,
    // single-scale or not, keeps its earlier print; a checkpoint of the other optimizer is
    // refused).
    let scales = opts.plan.as_ref().map_or(1, pyramid::Plan::len);
    if (0..scales).any(|k| opts.optimizer_at(k) == Optimizer::Lbfgs) {
        let names: Vec<&str> = (0..scales).map(|k| opts.optimizer_at(k).name()).collect();
        k.str("optimizer", &names.join(","));
        k.u64("lbfgs_memory", opts.lbfgs_memory as u64);
    }
    // Another arithmetic is another run: a bf16 checkpoint is not continued in f32 or back (an
    // f32 run keeps its earlier print).
    if opts.precision != Precision::F32 {
        k.str("precision", opts.precision.name());
    }
    // Free border texels optimize another function: such a run never resumes a tied one.
    if opts.untied {
        k.str("border", "free");
    }
    // Targets read another way are another objective (the reference's `grid` keeps its print;
    // `matched`'s mixture is a function of the tables, which the print already names).
    if opts.style_sampling != style_sampling::StyleSampling::Grid {
        k.str("style_sampling", opts.style_sampling.name());
    }
    // Style transfer: the content texels themselves (whatever their source) and the term.
    if let (Some(c), Some(texels)) = (&opts.content, content) {
        k.str("content_kind", c.source.kind());
        k.bytes("content", blake3::hash(bytemuck::cast_slice(texels)).as_bytes());
        k.f64("content_weight", c.weight);
        k.str("content_layers", &c.layers.join(","));
    }
    Ok(k.finish())
}


/// The exemplar's resampling factor at a scale: `style_texel_size / texel size` when the
/// exemplar's size on the surface is fixed, else `style_scale` times the scale's share of the
/// finest resolution (so the pattern keeps its size on the surface across scales).
fn style_factor(opts: &Options, pre: &Precompute, resolution: u32, finest: u32) -> Result<f64> {
    match opts.style_texel_size {
        Some(x) => {
            if !(x.is_finite() && x > 0.0) {
                return Err(Error::input("--style-texel-size", format!("must be positive, got {x}")));
            }
            Ok(x / pyramid::texel_size(pre)?)
        }
        None => Ok(opts.style_scale * resolution as f64 / finest as f64),
    }
}

/// A `synth` run, silently ([`run_with`]).
pub fn run(opts: &Options) -> Result<Outcome> {
    run_with(opts, &crate::stage::Silent)
}

/// A `synth` run: inputs checked first (nothing is written on bad input), then the loop over
/// the scales (one unless `plan` says more), then every output written atomically. The loop's
/// steps (position, loss) and status lines (engine, scale changes) go to `progress`.
pub fn run_with(opts: &Options, progress: &dyn crate::stage::Progress) -> Result<Outcome> {
    let start = Instant::now();
    check_precision(opts.precision, opts.engine, crate::engine::bf16::available())?;
    crate::cli::require_utf8("--out", &opts.out)?;
    let pre = Precompute::open(&opts.precompute)?;
    let vgg = Vgg::load(&opts.weights)?;
    let net = Network::new(&vgg, &opts.layers, "--layers")?;
    drop(vgg); // the network holds the packed copies
    let net = match &opts.content {
        Some(c) => net.with_content(&c.layers, "--content-layers")?,
        None => net,
    };
    let finest = pre.header().width;
    let plan = match &opts.plan {
        Some(p) => {
            p.check(finest, "--scales")?;
            p.clone()
        }
        None => pyramid::Plan::single(finest, opts.steps),
    };
    if opts.content.is_some() && plan.len() > 1 {
        // The content is sampled at the finest tables' texels only; a coarse-to-fine style
        // transfer would need it (and its features) at every scale.
        return Err(Error::input("--content", "style transfer runs at one scale: drop --scales/--pyramid"));
    }

    // Every scale's tables, coarsest first (the coarser ones through the cache).
    let mut pres = Vec::with_capacity(plan.len());
    if plan.len() > 1 {
        let root = pyramid::cache_root_of(&opts.precompute, opts.cache_dir.as_deref());
        for &r in &plan.resolutions[..plan.len() - 1] {
            pres.push(Precompute::open(&pyramid::tables_at(&pre, r, &root, progress)?)?);
        }
    }
    pres.push(pre);
    for p in &pres {
        let tables = p.tables();
        if tables.levels.len() < net.levels_needed() {
            return Err(Error::input(
                p.path(),
                format!(
                    "has {} texel levels, the chosen layers need {} (rerun precompute with --levels {})",
                    tables.levels.len(),
                    net.levels_needed(),
                    net.levels_needed()
                ),
            ));
        }
        if tables.levels[0].count == 0 {
            return Err(Error::input(p.path(), "has no used texels"));
        }
    }
    // Memory, before anything is computed or written: the largest scale's estimate, with the
    // engine recomputing as many blocks as the limit needs.
    let limit = memory::limit(opts.max_memory_mb);
    let states: Vec<memory::OptimizerState> = (0..plan.len())
        .map(|k| match opts.optimizer_at(k) {
            Optimizer::Adam => memory::OptimizerState::Adam,
            Optimizer::Lbfgs => memory::OptimizerState::Lbfgs(opts.lbfgs_memory),
        })
        .collect();
    let soft = opts.max_memory_mb.is_none().then_some(memory::DEFAULT_TARGET_BYTES);
    let (est, recompute, history) = memory::plan_default_fit(&net, &pres, limit.map(|l| l.0), soft, &states, opts.lbfgs_fit)?;
    memory::check(&opts.precompute, finest, &est, limit)?;
    // Fewer L-BFGS pairs where the default history would pass the default memory target; the
    // run (its fingerprint included) is then that of `--lbfgs-history` with those pairs.
    let fitted;
    let opts = match history {
        Some(m) if m != opts.lbfgs_memory => {
            progress.note(&format!(
                "synth: L-BFGS keeps {m} pairs, not {}, to stay within {:.0} MB (choose with --lbfgs-history or --max-memory)",
                opts.lbfgs_memory,
                memory::DEFAULT_TARGET_BYTES as f64 / (1 << 20) as f64
            ));
            fitted = Options { lbfgs_memory: m, lbfgs_fit: false, ..opts.clone() };
            &fitted
        }
        _ => opts,
    };
    // The engine: the device is chosen once, an engine is built per scale. Style transfer's
    // content term runs on the CPU engine only (`auto` keeps it there).
    let engine_pick = match (opts.content.is_some(), opts.engine) {
        (true, engine_choice::EngineChoice::Gpu) => {
            return Err(Error::input("--engine", "gpu: style transfer (--content) runs on the CPU engine only (use --engine cpu or auto)"))
        }
        (true, _) => engine_choice::EngineChoice::Cpu,
        // bf16 is the CPU engine's (check_precision refused `gpu`).
        (false, _) if opts.precision == Precision::Bf16 => engine_choice::EngineChoice::Cpu,
        (false, e) => e,
    };
    let mut targets = Vec::with_capacity(plan.len());
    for (p, &r) in pres.iter().zip(&plan.resolutions) {
        targets.push(style_targets_with(&net, &opts.style, style_factor(opts, p, r, finest)?, opts.style_sampling.grid_weight(&p.tables()))?);
    }
    let pre = pres.last().expect("one scale at least");
    let content = match &opts.content {
        Some(c) => Some(content::prepare(c, pre)?),
        None => None,
    };
    let print = fingerprint(opts, pre, &net.chosen_names(), content.as_ref().map(|c| &c.texels[..]))?;
    let count = |i: usize| pres[i].tables().levels[0].count;
    // The border ties of every scale (ties.rs), built once: the fresh start, each scale's loop
    // and what each scale hands on use them.
    let ties = pres.iter().map(ties::Ties::of).collect::<Result<Vec<_>>>()?;
    let total = plan.total();
    let ckpt_path = opts.out.join("checkpoint.safetensors");

    let mut state = if opts.resume && ckpt_path.exists() {
        let c = Checkpoint::read(&ckpt_path)?;
        if c.fingerprint != print || c.scale >= plan.len() || c.texels.len() != count(c.scale) * 3 {
            return Err(Error::input(
                &ckpt_path,
                "checkpoint is from another run (different precompute, style, weights, layers, seed, lr, scales or precision)",
            ));
        }
        if c.step > total {
            return Err(Error::input(&ckpt_path, format!("checkpoint is at step {}, past --steps {}", c.step, total)));
        }
        if c.step < plan.start(c.scale) || (c.step > plan.end(c.scale) && c.scale + 1 < plan.len()) {
            return Err(Error::input(&ckpt_path, format!("checkpoint is at step {} of scale {}, outside it", c.step, c.scale + 1)));
        }
        c
    } else {
        let texels = match &content {
            Some(c) => c.texels.clone(), // style transfer starts from the content
            None => initial_texels(count(0), opts.seed),
        };
        let mut texels = texels;
        ties[0].apply(&mut texels);
        let mut c = Checkpoint::fresh(texels, print);
        set_optimizer(&mut c, opts.optimizer_at(0), opts.lbfgs_memory);
        c
    };
    if state.lbfgs.is_some() != (opts.optimizer_at(state.scale) == Optimizer::Lbfgs) {
        // The fingerprint names the optimizers, so only a hand-made file gets here.
        return Err(Error::input(&ckpt_path, "checkpoint holds the state of another optimizer"));
    }
    // After every input check: probing the device loads the Vulkan drivers, which may print
    // their own lines on stderr.
    let gpu_ctx = engine_choice::context(engine_pick, opts.gpu_memory_mb, progress)?.map(|c| if opts.gpu_plain { c.plain() } else { c });
    let gpu_ctx = engine_choice::fitting(engine_pick, gpu_ctx, &net, &pre.tables(), progress)?;
    let created_out = !opts.out.exists();
    std::fs::create_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;

    // One bar over every scale.
    let first_step = state.step;
    let first_scale = state.scale;
    progress.start(total as u64, first_step as u64);
    let loop_start = Instant::now();
    let every = opts.checkpoint_every;
    let mut engine;
    let mut content_targets;
    let mut gpu_memory_mb: Option<f64> = None;
    let mut tied_texels;
    let mut per_scale = Vec::new();
    loop {
        let k = state.scale;
        let tables_k = pres[k].tables();
        engine = match engine_choice::gpu_engine(engine_pick, gpu_ctx.as_ref(), &net, &tables_k, progress)? {
            Some(g) => engine_choice::Built::Gpu(g),
            None => {
                let mut cpu = CpuEngine::new(&net, Domain::Surface(tables_k.clone()))?;
                cpu.set_recompute(&recompute[k]);
                cpu.set_precision(opts.precision)?;
                engine_choice::Built::Cpu(cpu)
            }
        };
        if k == first_scale {
            let on = match &engine {
                engine_choice::Built::Gpu(g) => format!(" on {} ({})", g.adapter_name(), g.paths()),
                engine_choice::Built::Cpu(_) => String::new(),
            };
            progress.note(&format!("synth: engine {}{on}", engine.name()));
        }
        // Content features of the (single-scale) content texels on this engine.
        content_targets = match &content {
            Some(c) => Some(engine.as_dyn().content_features(&c.texels)?),
            None => None,
        };
        let objective = Objective {
            style: &targets[k],
            content: content_targets.as_ref().zip(opts.content.as_ref()).map(|(f, c)| Content { features: f, weight: c.weight }),
        };
        let res = plan.resolutions[k];
        let each = |s: &Checkpoint| {
            let scale = if plan.len() > 1 { format!("{res}² ") } else { String::new() };
            progress.step(s.step as u64, &format!("{scale}loss {:.4e}", s.losses.last().copied().unwrap_or(f64::NAN)));
            if every > 0 && s.step % every == 0 && s.step < total {
                s.write(&ckpt_path)?;
            }
            Ok(())
        };
        let lr_at = |s: usize| plan.lr(opts.lr, &opts.milestones, s);
        // Continued border texels are tied to the chart across the seam (ties.rs): exactly, as
        // a reparameterization, on either engine, so both optimize the same function. The tie
        // is applied on the host, so a tied GPU run takes the host loop: each step sends the
        // texels and reads back the gradient (6 floats a texel, a few ms at 1024² on PCIe) and
        // Adam runs on the host, bit for bit the on-device Adam (tests/engine_gpu.rs). With
        // `--untied`, or tables without continued texels, the whole step stays on the device.
        let tie = &ties[k];
        let untied = opts.untied || tie.texel.is_empty();
        // The scale's optimizer on the host (L-BFGS always; Adam wherever the GPU's on-device
        // loop does not apply), over the engine or the tied engine.
        let opt = opts.optimizer_at(k);
        let (scale_start, scale_step) = (Instant::now(), state.step);
        let host = |e: &mut dyn Engine, state: &mut Checkpoint, each| match opt {
            Optimizer::Adam => optimize_with(e, &objective, state, plan.end(k), lr_at, each),
            Optimizer::Lbfgs => optimize_lbfgs(e, &objective, state, plan.end(k), opts.lr, each),
        };
        match &mut engine {
            engine_choice::Built::Gpu(g) => {
                let r = match (untied, opt) {
                    (true, Optimizer::Adam) => gpu_loop::optimize_with(g, objective.style, &mut state, plan.end(k), lr_at, every, each),
                    (true, Optimizer::Lbfgs) => host(&mut *g, &mut state, each),
                    (false, _) => host(&mut ties::Tied::new(&mut *g, tie), &mut state, each),
                };
                let mb = g.memory_bytes() as f64 / (1u64 << 20) as f64;
                gpu_memory_mb = Some(gpu_memory_mb.map_or(mb, |m: f64| m.max(mb)));
                r
            }
            engine_choice::Built::Cpu(c) if opts.untied => host(c, &mut state, each),
            engine_choice::Built::Cpu(c) => host(&mut ties::Tied::new(c, tie), &mut state, each),
        }
        .map_err(|e| {
            // A failed loop leaves no empty output directory it created (remove_dir removes
            // only an empty one: a checkpoint already written stays).
            if created_out {
                let _ = std::fs::remove_dir(&opts.out);
            }
            non_finite_loss_is_the_weights(e, &opts.weights)
        })?;
        per_scale.push(ScaleTime { resolution: res, steps: state.step - scale_step, seconds: scale_start.elapsed().as_secs_f64() });
        // What this scale hands on is the tied texture (the state keeps its own values, so a
        // resumed run continues exactly as a straight one).
        tied_texels = state.texels.clone();
        tie.apply(&mut tied_texels);
        if k + 1 == plan.len() {
            break;
        }
        // On to the next scale: the texture through the UV layout, fresh Adam moments.
        let (coarse, fine) = (&pres[k], &pres[k + 1]);
        let (cc, fc) = (pyramid::texel_charts(coarse)?, pyramid::texel_charts(fine)?);
        let neighbours = transfer::Neighbours::of_level0(&fine.tables().levels[0]);
        let fallback = initial_texels(count(k + 1), opts.seed);
        let (texels, st) = transfer::transfer(
            &pyramid::layout(coarse, &cc),
            &tied_texels,
            &pyramid::layout(fine, &fc),
            &neighbours,
            &fallback,
        );
        progress.note(&format!(
            "synth: {res}² -> {}² at step {}: {} texels interpolated, {} from surface neighbours, {} fresh",
            plan.resolutions[k + 1],
            state.step,
            st.interpolated,
            st.filled,
            st.unreached
        ));
        // This scale's tables are not read again: their pages go back, so the finer scales'
        // peak holds no coarser tables (`memory::plan_for` counts none).
        coarse.release_pages();
        state.texels = texels;
        state.scale = k + 1;
        set_optimizer(&mut state, opts.optimizer_at(k + 1), opts.lbfgs_memory);
    }
    let loop_seconds = loop_start.elapsed().as_secs_f64();
    progress.finish();
    let steps_run = state.step - first_step;
    let tables = pre.tables();

    // The loss of the texture actually written (the log holds the loss before each update), by
    // the f32 engine whatever `--precision` ran: runs of either precision compare by it.
    if let engine_choice::Built::Cpu(c) = &mut engine {
        c.set_precision(Precision::F32)?;
    }
    let final_targets = targets.last().expect("one scale at least");
    let (final_loss, final_parts) = match content_targets.as_ref().zip(opts.content.as_ref()) {
        Some((f, c)) => {
            let objective = Objective { style: final_targets, content: Some(Content { features: f, weight: c.weight }) };
            let mut g = vec![0.0f32; tied_texels.len()];
            let l = engine.as_dyn().loss_grad(&tied_texels, &objective, &mut g)?;
            (l.total, Some([l.style, l.content]))
        }
        None => {
            let final_grams = engine.as_dyn().grams(&tied_texels)?;
            (final_grams.iter().zip(final_targets).map(|(g, t)| g.mse(t)).sum::<f64>() / final_targets.len() as f64, None)
        }
    };
    let initial_loss = state.losses.first().copied().unwrap_or(final_loss);

    // Outputs.
    let img = gutter_fill::texture(pre, &tied_texels)?;
    let png = image_io::png_bytes(&img)?;
    let texture = atomic::write_bytes(opts.out.join("texture.png"), &png)?;
    let exr = if opts.exr { Some(atomic::write_bytes(opts.out.join("texture.exr"), &image_io::exr_bytes(&img)?)?) } else { None };
    // One row per step: the loss of the texture that step started from, its resolution, and
    // for a style transfer the loss's style and content parts.
    let parts = !state.loss_parts.is_empty();
    if parts && state.loss_parts.len() != state.losses.len() {
        return Err(Error::Internal("loss parts do not match the loss history".into()));
    }
    let loss_csv = atomic::write_with(opts.out.join("loss.csv"), |w| {
        writeln!(w, "step,loss,scale{}", if parts { ",style,content" } else { "" })?;
        for (i, l) in state.losses.iter().enumerate() {
            write!(w, "{i},{l:.9e},{}", plan.resolutions[plan.scale_of(i)])?;
            if let Some([s, c]) = state.loss_parts.get(i) {
                write!(w, ",{s:.9e},{c:.9e}")?;
            }
            writeln!(w)?;
        }
        Ok(())
    })?;
    let content_json = match (&content, &opts.content) {
        (Some(c), Some(o)) => Some(content::outputs(c, o, &tables, &opts.out, final_parts.unwrap_or_default())?),
        _ => None,
    };
    let mut curve = state.losses.clone();
    curve.push(final_loss);
    let loss_png = atomic::write_bytes(opts.out.join("loss.png"), &plot::loss_png(&curve)?)?;
    let mesh = pre.mesh();
    let seam_ratio = crate::measure::seam::measure(&mesh, &mesh.topology().links, &crate::measure::seam::quantized(&img)).ratio;
    let glb = crate::mesh::export::write_glb(&opts.out.join("mesh.glb"), &mesh, Some(&png))?;
    let checkpoint = state.write(&ckpt_path)?;
    Ok(Outcome {
        texture,
        exr,
        glb,
        loss_csv,
        loss_png,
        checkpoint,
        initial_loss,
        final_loss,
        steps: state.step,
        steps_run,
        seconds: start.elapsed().as_secs_f64(),
        seconds_per_step: if steps_run > 0 { loop_seconds / steps_run as f64 } else { 0.0 },
        losses: state.losses,
        scales: plan.resolutions.clone(),
        memory_estimate_mb: est.total_mb(),
        content: content_json,
        seam_ratio,
        engine: engine.name().to_string(),
        precision: opts.precision.name().to_string(),
        adapter: gpu_ctx.as_ref().filter(|_| engine.name() == "gpu").map(|c| c.adapter_name()),
        gpu_memory_mb,
        recomputed_blocks: recompute.last().map_or(Vec::new(), |r| (0..r.len()).filter(|&b| r[b]).collect()),
        per_scale,
        lbfgs_history: history,
    })
}
