//! synth: optimize a texture so that the surface network's Gram matrices match the 2D
//! network's on the exemplar, and write the results.
//!
//! - [`adam`]: the optimizer and its learning-rate schedule.
//! - [`image_io`]: the style image in, the texture (dilated PNG, EXR) out.
//! - [`plot`]: the loss curve.
//! - [`checkpoint`]: the state `--resume` continues from.
//!
//! Defaults follow the reference code (REFERENCE-NOTES.md): every conv and pool output, texels
//! initialized uniform in [0, 0.2] (seeded), Adam lr 0.1 halved after steps 200 and 400, 500
//! steps, clamp to [0, 1] after every step. Unused texels are not optimized (they are not in
//! the tables); the written texture fills them by dilation.

pub mod adam;
pub mod checkpoint;
pub mod engine_choice;
pub mod gpu_loop;
pub mod cli;
pub mod image_io;
pub mod plot;

use crate::atomic;
use crate::engine::{CpuEngine, Domain, Engine, Gram, LayerSet, Network};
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
    /// Steps after which the learning rate halves.
    pub milestones: Vec<usize>,
    pub seed: u64,
    pub layers: LayerSet,
    pub style_scale: f64,
    pub out: PathBuf,
    pub exr: bool,
    pub resume: bool,
    /// Write a checkpoint every this many steps (and at the end); 0: only at the end.
    pub checkpoint_every: usize,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Which engine runs the surface network.
    pub engine: engine_choice::EngineChoice,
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
            milestones: vec![200, 400],
            seed: 0,
            layers: LayerSet::All,
            style_scale: 1.0,
            out,
            exr: false,
            resume: false,
            checkpoint_every: 50,
            progress: true,
            engine: engine_choice::EngineChoice::Auto,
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
    /// The engine that ran ("cpu" or "gpu") and, for the GPU, its adapter.
    pub engine: String,
    pub adapter: Option<String>,
    /// Device memory the GPU engine held (MiB).
    pub gpu_memory_mb: Option<f64>,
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
            "engine": self.engine,
            "adapter": self.adapter,
            "gpu_memory_mb": self.gpu_memory_mb,
        })
    }
}

/// The style image as the 2D network's domain and input, checked against what the chosen
/// layers need (each pooling halves it; the deepest chosen layer needs at least one pixel).
pub fn style_targets(net: &Network, style: &Path, scale: f64) -> Result<Vec<Gram>> {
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
    let mut engine = CpuEngine::new(net, Domain::Grid { width: img.width, height: img.height })?;
    engine.grams(&img.data)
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
    mut each: impl FnMut(&Checkpoint) -> Result<()>,
) -> Result<()> {
    let mut grad = vec![0.0f32; state.texels.len()];
    while state.step < steps {
        let loss = engine.loss_grad(&state.texels, targets, &mut grad)?;
        if !loss.total.is_finite() {
            return Err(Error::Internal(format!("loss became {} at step {}", loss.total, state.step)));
        }
        let lr_now = scheduled_lr(lr, milestones, state.step);
        state.adam.step(&mut state.texels, &grad, lr_now, 0.0, 1.0);
        state.losses.push(loss.total);
        state.step += 1;
        each(state)?;
    }
    Ok(())
}

fn fingerprint(opts: &Options, pre: &Precompute, layers: &[String]) -> Result<String> {
    let mut h = blake3::Hasher::new();
    let mut field = |label: &str, bytes: &[u8]| {
        h.update(&(label.len() as u64).to_le_bytes());
        h.update(label.as_bytes());
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    };
    field("format", checkpoint::FORMAT.as_bytes());
    field("precompute", pre.key().as_bytes());
    let style = std::fs::read(&opts.style).map_err(|e| Error::io(&opts.style, e))?;
    field("style", blake3::hash(&style).as_bytes());
    field("style_scale", &opts.style_scale.to_le_bytes());
    let weights = std::fs::read(&opts.weights).map_err(|e| Error::io(&opts.weights, e))?;
    field("weights", blake3::hash(&weights).as_bytes());
    field("layers", layers.join(",").as_bytes());
    field("seed", &opts.seed.to_le_bytes());
    field("lr", &opts.lr.to_le_bytes());
    let ms: Vec<u8> = opts.milestones.iter().flat_map(|m| (*m as u64).to_le_bytes()).collect();
    field("milestones", &ms);
    Ok(h.finalize().to_hex().to_string())
}

/// A `synth` run: inputs checked first (nothing is written on bad input), then the loop, then
/// every output written atomically.
pub fn run(opts: &Options) -> Result<Outcome> {
    let start = Instant::now();
    let pre = Precompute::open(&opts.precompute)?;
    let tables = pre.tables();
    let vgg = Vgg::load(&opts.weights)?;
    let net = Network::new(&vgg, &opts.layers, "--layers")?;
    drop(vgg); // the network holds the packed copies
    if tables.levels.len() < net.levels_needed() {
        return Err(Error::input(
            &opts.precompute,
            format!(
                "has {} texel levels, the chosen layers need {} (rerun precompute with --levels {})",
                tables.levels.len(),
                net.levels_needed(),
                net.levels_needed()
            ),
        ));
    }
    if tables.levels[0].count == 0 {
        return Err(Error::input(&opts.precompute, "has no used texels"));
    }
    let targets = style_targets(&net, &opts.style, opts.style_scale)?;
    let print = fingerprint(opts, &pre, &net.chosen_names())?;
    let n = tables.levels[0].count;
    let ckpt_path = opts.out.join("checkpoint.safetensors");

    let mut state = if opts.resume && ckpt_path.exists() {
        let c = Checkpoint::read(&ckpt_path)?;
        if c.fingerprint != print || c.texels.len() != n * 3 {
            return Err(Error::input(
                &ckpt_path,
                "checkpoint is from another run (different precompute, style, weights, layers, seed or lr)",
            ));
        }
        if c.step > opts.steps {
            return Err(Error::input(&ckpt_path, format!("checkpoint is at step {}, past --steps {}", c.step, opts.steps)));
        }
        c
    } else {
        Checkpoint { step: 0, texels: initial_texels(n, opts.seed), adam: Adam::new(n * 3), losses: Vec::new(), fingerprint: print }
    };
    std::fs::create_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;

    let mut gpu = engine_choice::gpu_engine(opts.engine, &net, &tables)?;
    let mut cpu = if gpu.is_none() { Some(CpuEngine::new(&net, Domain::Surface(tables.clone()))?) } else { None };
    let adapter = gpu.as_ref().map(|g| g.adapter_name());
    let engine_name = if gpu.is_some() { "gpu" } else { "cpu" };
    eprintln!("synth: engine {engine_name}{}", adapter.as_ref().map_or(String::new(), |a| format!(" on {a}")));
    let first_step = state.step;
    let bar = if opts.progress { indicatif::ProgressBar::new(opts.steps as u64) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("synth {bar:32} {pos}/{len} [{elapsed_precise} < {eta_precise}] {msg}")
            .map_err(|e| Error::Internal(e.to_string()))?,
    );
    bar.set_position(first_step as u64);
    let loop_start = Instant::now();
    let every = opts.checkpoint_every;
    let mut each = |s: &Checkpoint| {
        bar.set_position(s.step as u64);
        bar.set_message(format!("loss {:.4e}", s.losses.last().copied().unwrap_or(f64::NAN)));
        if every > 0 && s.step % every == 0 && s.step < opts.steps {
            atomic::write_bytes(&ckpt_path, &s.to_bytes()?)?;
        }
        Ok(())
    };
    let mut gpu_memory_mb = None;
    let engine: &mut dyn Engine = match (gpu.as_mut(), cpu.as_mut()) {
        (Some(g), _) => {
            gpu_loop::optimize(g, &targets, &mut state, opts.steps, opts.lr, &opts.milestones, every, &mut each)?;
            gpu_memory_mb = Some(g.memory_bytes() as f64 / (1u64 << 20) as f64);
            g
        }
        (None, Some(c)) => {
            optimize(c, &targets, &mut state, opts.steps, opts.lr, &opts.milestones, &mut each)?;
            c
        }
        (None, None) => unreachable!("one engine is built"),
    };
    let loop_seconds = loop_start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let steps_run = state.step - first_step;

    // The loss of the texture actually written (the log holds the loss before each update).
    let final_grams = engine.grams(&state.texels)?;
    let final_loss: f64 = final_grams.iter().zip(&targets).map(|(g, t)| g.mse(t)).sum::<f64>() / targets.len() as f64;
    let initial_loss = state.losses.first().copied().unwrap_or(final_loss);

    // Outputs.
    let img = image_io::dilated_texture(&tables, &state.texels);
    let png = image_io::png_bytes(&img)?;
    let texture = atomic::write_bytes(opts.out.join("texture.png"), &png)?;
    let exr = if opts.exr { Some(atomic::write_bytes(opts.out.join("texture.exr"), &image_io::exr_bytes(&img)?)?) } else { None };
    // One row per step: the loss of the texture that step started from.
    let loss_csv = atomic::write_with(opts.out.join("loss.csv"), |w| {
        writeln!(w, "step,loss")?;
        for (i, l) in state.losses.iter().enumerate() {
            writeln!(w, "{i},{l:.9e}")?;
        }
        Ok(())
    })?;
    let mut curve = state.losses.clone();
    curve.push(final_loss);
    let loss_png = atomic::write_bytes(opts.out.join("loss.png"), &plot::loss_png(&curve)?)?;
    let glb = crate::mesh::export::write_glb(&opts.out.join("mesh.glb"), &pre.mesh(), Some(&png))?;
    let checkpoint = atomic::write_bytes(&ckpt_path, &state.to_bytes()?)?;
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
        engine: engine_name.to_string(),
        adapter,
        gpu_memory_mb,
    })
}


