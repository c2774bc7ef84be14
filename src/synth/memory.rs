//! How much memory a synth run needs, estimated from the shapes before anything runs, so that a
//! resolution that cannot fit is refused up front (exit 2, with the estimate) instead of
//! swapping or being killed hours in.
//!
//! The estimate adds: the engine's activation and gradient peak ([`CpuEngine::peak_bytes`],
//! which replays the engine's own allocation policy), the table sections the engine and synth
//! read ([`table_bytes`], about 430 B per texel at level 0: opening a file hashes every byte,
//! then gives its pages back, [`Precompute::release_pages`], so only what is read again stays
//! resident; in a coarse-to-fine run the coarser scales' sections too), the per-texel optimizer
//! state (texels, gradient, two Adam moments; or with L-BFGS its history of `2·memory` vectors,
//! the gradient at the iterate, the direction, the trial point and the judged step's two
//! vectors: [`state_bytes`]; checkpoints are streamed from the state, no copy), the written
//! texture, and the network's packed weights.
//!
//! Bounded by design: when that estimate exceeds the limit (`--max-memory`, else the memory
//! available at the start), the engine is told to recompute more of its blocks in the
//! backward pass instead of keeping their outputs ([`CpuEngine::fit_peak`], largest block
//! first; bit-identical results, one more forward pass of each such block); only a run that
//! does not fit with every block recomputed is refused.

use crate::engine::network::Stage;
use crate::engine::{CpuEngine, Domain, Network};
use crate::error::{Error, Result};
use crate::precompute::Precompute;
use crate::tables::SurfaceTables;
use std::path::Path;

const MB: f64 = 1024.0 * 1024.0;
/// The process itself: code, libraries, allocator slack, the exemplar's 2D network.
const BASE_BYTES: usize = 32 << 20;

/// A run's estimated peak, in bytes, by part.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Estimate {
    pub activations: usize,
    pub tables: usize,
    pub other: usize,
}

impl Estimate {
    pub fn total(&self) -> usize {
        self.activations + self.tables + self.other
    }
    pub fn total_mb(&self) -> f64 {
        self.total() as f64 / MB
    }
}

/// Bytes of the table sections an engine reads.
pub fn table_bytes(t: &SurfaceTables) -> usize {
    let levels: usize = t
        .levels
        .iter()
        .map(|l| l.tap_index.len() + l.tap_weight.map_or(0, <[f32]>::len) + l.back_offsets.len() + l.back_slots.len())
        .sum();
    let pools: usize = t.poolings.iter().map(|p| p.offsets.len() + p.members.len() + p.group_of.len()).sum();
    (levels + pools + t.texel_pixel.len() * 2) * 4
}

/// The peak of a run at the tables `pre` with network `net` and the engine's recompute plan
/// `recompute` ([`CpuEngine::set_recompute`]); `coarser` adds the table sections of the
/// coarser scales of a coarse-to-fine run, still resident from their own scales.
pub fn estimate(net: &Network, pre: &Precompute, recompute: &[bool], coarser: usize) -> Result<Estimate> {
    let tables = pre.tables();
    let mut engine = CpuEngine::new(net, Domain::Surface(tables.clone()))?;
    engine.set_recompute(recompute);
    Ok(parts(net, pre, engine.peak_bytes(), coarser))
}

/// The optimizer state of one scale for the estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptimizerState {
    Adam,
    /// L-BFGS keeping this many (s, y) pairs.
    Lbfgs(usize),
}

/// Bytes of the per-texel optimizer state at `texels` texels: the texels and the engine's
/// gradient, and Adam's two moments, or L-BFGS's state ([`crate::synth::lbfgs::Lbfgs::bytes`]:
/// at 2048² and 10 pairs, about 0.85 GB against Adam's 65 MB of moments).
pub fn state_bytes(texels: usize, optimizer: OptimizerState) -> usize {
    let v = texels * 3 * 4;
    match optimizer {
        OptimizerState::Adam => 4 * v,
        OptimizerState::Lbfgs(m) => 2 * v + crate::synth::lbfgs::Lbfgs::bytes(texels * 3, m),
    }
}

fn parts(net: &Network, pre: &Precompute, activations: usize, coarser: usize) -> Estimate {
    parts_for(net, pre, activations, coarser, OptimizerState::Adam)
}

fn parts_for(net: &Network, pre: &Precompute, activations: usize, coarser: usize, optimizer: OptimizerState) -> Estimate {
    let tables = pre.tables();
    let n = tables.levels[0].count;
    let (w, h) = (tables.width as usize, tables.height as usize);
    let weights: usize = net
        .stages
        .iter()
        .map(|s| match s {
            Stage::Conv { conv, .. } => (conv.forward.len() + conv.backward.len() + conv.bias.len()) * 4,
            Stage::Pool { .. } => 0,
        })
        .sum();
    // Texels, gradient, Adam m and v (f32 × 3 each); the dilated texture (f32 × 3) and its PNG;
    // the packed weights (forward and backward layouts) and, while packing, the loaded ones.
    let state = state_bytes(n, optimizer);
    let texture = w * h * 3 * 4 + w * h * 3;
    let tables_resident = table_bytes(&tables) + coarser;
    // Allocator slack (freed gather tiles kept in the threads' arenas, fragmentation) and the
    // sections read at the end (seam measure, mesh): 3% of the big parts, from the measured
    // peak RSS at 2048² (bunny: 55 MB above the estimate without it).
    let slack = (activations + tables_resident) * 3 / 100;
    Estimate { activations, tables: tables_resident, other: state + texture + weights + weights / 2 + BASE_BYTES + slack }
}

/// The plan of a run over the scales `pres` (coarsest first) within `limit` bytes (none: no
/// limit): per scale, the engine's recompute plan (the engine's default where the run fits,
/// else more blocks recomputed until it does, [`CpuEngine::fit_peak`]), and the estimate of
/// the scale that needs the most. Callers refuse the run when that estimate exceeds the limit
/// ([`check`]).
pub fn plan(net: &Network, pres: &[Precompute], limit: Option<usize>) -> Result<(Estimate, Vec<Vec<bool>>)> {
    plan_for(net, pres, limit, &[OptimizerState::Adam])
}

/// [`plan`] with the optimizer state of each scale (`optimizers[i]`, the last entry for the
/// scales past the list's end).
pub fn plan_for(net: &Network, pres: &[Precompute], limit: Option<usize>, optimizers: &[OptimizerState]) -> Result<(Estimate, Vec<Vec<bool>>)> {
    plan_from(net, pres, limit, optimizers, false)
}

/// [`plan_for`], starting from every block kept instead of the engine's default (`keep_all`):
/// with a limit, the plan recomputes blocks only where keeping them all would not fit it.
fn plan_from(net: &Network, pres: &[Precompute], limit: Option<usize>, optimizers: &[OptimizerState], keep_all: bool) -> Result<(Estimate, Vec<Vec<bool>>)> {
    let opt_at = |i: usize| *optimizers.get(i).or(optimizers.last()).unwrap_or(&OptimizerState::Adam);
    let mut worst = Estimate::default();
    let mut plans = Vec::with_capacity(pres.len());
    for (i, pre) in pres.iter().enumerate() {
        let tables = pre.tables();
        let mut engine = CpuEngine::new(net, Domain::Surface(tables.clone()))?;
        // No coarser tables: synth gives each scale's pages back once its texture is handed on
        // (`Precompute::release_pages`), before the next scale's first step.
        let fixed = parts_for(net, pre, 0, 0, opt_at(i));
        // Kept where the whole estimate fits (fit_peak's budget, below, keeps a margin for
        // the slack, so it would recompute a block the estimate does not need).
        let fits_kept = keep_all && {
            engine.set_recompute(&[]);
            limit.is_none_or(|l| parts_for(net, pre, engine.peak_bytes(), 0, opt_at(i)).total() <= l)
        };
        if let (Some(limit), false) = (limit, fits_kept) {
            // What the activations may take, their share of the slack included.
            engine.fit_peak(limit.saturating_sub(fixed.total()) / 103 * 100);
        }
        let e = parts_for(net, pre, engine.peak_bytes(), 0, opt_at(i));
        if e.total() > worst.total() {
            worst = e;
        }
        plans.push(engine.recompute().to_vec());
    }
    Ok((worst, plans))
}

/// What a run keeps to without `--max-memory` when it can (bytes): a laptop's share, so that
/// a 2048² texture runs within 4 GB by default (issue 16). A run whose default plan fits it
/// is unchanged; a bigger one recomputes more blocks (the same bytes, a few % more time); one
/// that cannot fit it even then runs with the plan that fits what the system has available.
pub const DEFAULT_TARGET_BYTES: usize = 4000 * MB as usize;

/// With `soft_target` (synth passes [`DEFAULT_TARGET_BYTES`] when no `--max-memory` is
/// given): the plan within it (and `limit`) that recomputes the fewest blocks, every block kept
/// where that fits, if one fits. Else (or without a target) [`plan`] within `limit`, and where
/// its estimate passes `soft_target`, the plan within that target instead if one fits it.
pub fn plan_default(net: &Network, pres: &[Precompute], limit: Option<usize>, soft_target: Option<usize>) -> Result<(Estimate, Vec<Vec<bool>>)> {
    plan_default_for(net, pres, limit, soft_target, &[OptimizerState::Adam])
}

/// [`plan_default`] with the optimizer state of each scale ([`plan_for`]).
pub fn plan_default_for(
    net: &Network,
    pres: &[Precompute],
    limit: Option<usize>,
    soft_target: Option<usize>,
    optimizers: &[OptimizerState],
) -> Result<(Estimate, Vec<Vec<bool>>)> {
    let plan = |limit: Option<usize>| plan_for(net, pres, limit, optimizers);
    if let Some(t) = soft_target {
        // Every block kept where the run fits the target so, else blocks recomputed, the
        // largest first, until it does (block 1 first, as the engine's default would, so the
        // same plan wherever the default was not enough). Keeping block 1 where the engine's
        // default recomputes it (from 64 Mi floats: bunny 1024², 1,373 → 1,734 MiB estimated)
        // saves its three extra conv passes at level 0 every step.
        let target = limit.map_or(t, |l| l.min(t));
        let (kept, kept_plans) = plan_from(net, pres, Some(target), optimizers, true)?;
        if kept.total() <= target {
            return Ok((kept, kept_plans));
        }
    }
    let (est, plans) = plan(limit)?;
    if let Some(t) = soft_target {
        let target = limit.map_or(t, |l| l.min(t));
        if est.total() > target {
            let (soft, soft_plans) = plan(Some(target))?;
            if soft.total() <= target {
                return Ok((soft, soft_plans));
            }
        }
    }
    Ok((est, plans))
}

/// The fewest (s, y) pairs [`plan_default_fit`] lets L-BFGS keep to meet the soft target.
pub const MIN_FIT_HISTORY: usize = 3;

/// [`plan_default_for`] where the L-BFGS history may also shrink (`shrink`: the user did not
/// choose `--lbfgs-history`): when the plan with `states`' pairs passes `soft_target` even with
/// every block recomputed, the most pairs (at least [`MIN_FIT_HISTORY`]) with which it fits,
/// every L-BFGS scale alike. Returns the plan and the pairs kept (those of `states` when
/// nothing shrank, or when no history fits: then the plan is [`plan_default_for`]'s). Why:
/// at 2048² ten pairs are 650 MB, enough to push a pyramid's finest scale past 4 GB, while
/// fewer pairs cost little (bunny 128², 300 evaluations: 5 pairs 2.720e7, 10 pairs 2.744e7).
pub fn plan_default_fit(
    net: &Network,
    pres: &[Precompute],
    limit: Option<usize>,
    soft_target: Option<usize>,
    states: &[OptimizerState],
    shrink: bool,
) -> Result<(Estimate, Vec<Vec<bool>>, Option<usize>)> {
    let history = states.iter().find_map(|s| match s {
        OptimizerState::Lbfgs(m) => Some(*m),
        OptimizerState::Adam => None,
    });
    let (est, plans) = plan_default_for(net, pres, limit, soft_target, states)?;
    let (Some(m), Some(t), true) = (history, soft_target, shrink) else { return Ok((est, plans, history)) };
    let target = limit.map_or(t, |l| l.min(t));
    if est.total() <= target {
        return Ok((est, plans, history));
    }
    for fewer in (MIN_FIT_HISTORY..m).rev() {
        let shrunk: Vec<OptimizerState> = states
            .iter()
            .map(|s| match s {
                OptimizerState::Lbfgs(_) => OptimizerState::Lbfgs(fewer),
                OptimizerState::Adam => OptimizerState::Adam,
            })
            .collect();
        let (e, p) = plan_for(net, pres, Some(target), &shrunk)?;
        if e.total() <= target {
            return Ok((e, p, Some(fewer)));
        }
    }
    Ok((est, plans, history))
}

/// The limit a run must fit: `--max-memory` MB, else what the system has available now
/// (none when the platform does not say), with the words that name it.
pub fn limit(limit_mb: Option<f64>) -> Option<(usize, &'static str)> {
    match limit_mb {
        Some(mb) => Some(((mb * MB) as usize, "--max-memory")),
        None => available().map(|a| (a, "available now")),
    }
}

/// Memory the system can give a new process now (`MemAvailable`), if the platform says.
pub fn available() -> Option<usize> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Refuse a run whose estimate exceeds `limit` ([`limit`]); no check without one.
pub fn check(tables: &Path, resolution: u32, est: &Estimate, limit: Option<(usize, &str)>) -> Result<()> {
    let Some((limit, what)) = limit else { return Ok(()) };
    if est.total() <= limit {
        return Ok(());
    }
    Err(Error::input(
        tables,
        format!(
            "a run at {resolution}x{resolution} needs about {:.0} MB ({:.0} MB activations with every block recomputed, {:.0} MB tables, {:.0} MB other) but {:.0} MB are {what}: use a lower resolution or fewer --layers, or raise --max-memory if the estimate is too cautious",
            est.total_mb(),
            est.activations as f64 / MB,
            est.tables as f64 / MB,
            est.other as f64 / MB,
            limit as f64 / MB
        ),
    ))
}
