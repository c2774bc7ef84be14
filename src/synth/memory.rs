//! How much memory a synth run needs, estimated from the shapes before anything runs, so that a
//! resolution that cannot fit is refused up front (exit 2, with the estimate) instead of
//! swapping or being killed hours in.
//!
//! The estimate adds: the engine's activation and gradient peak ([`CpuEngine::peak_bytes`],
//! which replays the engine's own allocation policy), the whole tables file (it is mapped, and
//! opening it hashes every byte, so every page is resident; the sections the engine reads are
//! [`table_bytes`], about 430 B per texel, the rest could be released after the check), the
//! per-texel optimizer state (texels, gradient, two Adam moments), the written texture, and the
//! network's packed weights.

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

/// The peak of a run at the tables `pre` with network `net` (the finest scale dominates a
/// coarse-to-fine run; callers take the maximum over scales).
pub fn estimate(net: &Network, pre: &Precompute) -> Result<Estimate> {
    let tables = pre.tables();
    let n = tables.levels[0].count;
    let (w, h) = (tables.width as usize, tables.height as usize);
    let activations = CpuEngine::new(net, Domain::Surface(tables.clone()))?.peak_bytes();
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
    let state = n * 3 * 4 * 4;
    let texture = w * h * 3 * 4 + w * h * 3;
    Ok(Estimate { activations, tables: (pre.header().file_bytes as usize).max(table_bytes(&tables)), other: state + texture + weights + weights / 2 + BASE_BYTES })
}

/// Memory the system can give a new process now (`MemAvailable`), if the platform says.
pub fn available() -> Option<usize> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Refuse a run whose estimate exceeds `limit_mb` (`--max-memory`), else what the system has
/// available; no check when neither is known.
pub fn check(tables: &Path, resolution: u32, est: &Estimate, limit_mb: Option<f64>) -> Result<()> {
    let (limit, what) = match limit_mb {
        Some(mb) => ((mb * MB) as usize, "--max-memory"),
        None => match available() {
            Some(a) => (a, "available now"),
            None => return Ok(()),
        },
    };
    if est.total() <= limit {
        return Ok(());
    }
    Err(Error::input(
        tables,
        format!(
            "a run at {resolution}x{resolution} needs about {:.0} MB ({:.0} MB activations, {:.0} MB tables, {:.0} MB other) but {:.0} MB are {what}: use a lower resolution or fewer --layers, or raise --max-memory if the estimate is too cautious",
            est.total_mb(),
            est.activations as f64 / MB,
            est.tables as f64 / MB,
            est.other as f64 / MB,
            limit as f64 / MB
        ),
    ))
}
