//! The `precompute` binary's arguments, turned into [`super::stage::Options`].

use super::stage::{self, Outcome};
use super::{texels::BorderRule, TangentRule};
use crate::error::{Error, Result};
use std::path::PathBuf;

/// `precompute UNWRAPPED [--resolution N] [--levels L] [--tangents RULE]
/// [--tangent-curvature-weight W] [--cache-dir D]`.
#[derive(clap::Parser, Debug, Clone)]
#[command(
    name = "precompute",
    about = "Compute the surface-CNN tables (texels, frames, geodesic taps, pooling groups) of an unwrapped mesh"
)]
pub struct Args {
    /// The `obj` path that `unwrap` printed, its cache entry directory, or its key.
    pub unwrapped: String,
    /// Texture resolution (square), in texels.
    #[arg(long, default_value_t = 1024)]
    pub resolution: u32,
    /// Texel levels (VGG with 5 poolings needs 6).
    #[arg(long, default_value_t = 6)]
    pub levels: usize,
    /// Tangent frames: `smooth` (the default: the smoothest field, Knöppel et al. 2013),
    /// `paper` (the paper's fixed-vector rule), `vertex` (per-vertex smoothed) or
    /// `direction:X,Y,Z` (a world direction projected into each tangent plane).
    #[arg(long, default_value = "smooth", value_parser = parse_rule)]
    pub tangents: TangentRule,
    /// With `--tangents smooth`: pull the field towards the least-curvature principal
    /// directions with this weight (0: the smoothest field; 1–10: noticeable; larger: follows
    /// curvature wherever the surface is anisotropic).
    #[arg(long)]
    pub tangent_curvature_weight: Option<f64>,
    /// Cache directory (default $SURFTEX_CACHE, else ./cache).
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Internal: place border texels by the old clamped rule, without a gutter (format 2's
    /// placement), for the seam benchmark's before/after.
    #[arg(long, hide = true)]
    pub old_border_rule: bool,
}

fn parse_rule(s: &str) -> std::result::Result<TangentRule, String> {
    TangentRule::parse_spec(s)
}

/// The stage's options from the arguments.
pub fn options(a: Args) -> Result<stage::Options> {
    let tangents = match (a.tangents, a.tangent_curvature_weight) {
        (TangentRule::Smooth { .. }, Some(w)) => TangentRule::parse_spec(&format!("smooth:curvature={w}")),
        (_, Some(_)) => Err("--tangent-curvature-weight needs --tangents smooth".to_string()),
        (r, None) => Ok(r),
    }
    .map_err(|m| Error::input("precompute", m))?;
    Ok(stage::Options {
        unwrapped: a.unwrapped,
        resolution: a.resolution,
        levels: a.levels,
        tangents,
        cache_dir: a.cache_dir,
        border_rule: if a.old_border_rule { BorderRule::Clamp } else { BorderRule::Continue },
    })
}

pub fn main(args: Args) -> Result<Outcome> {
    keep_freed_memory();
    stage::run(&options(args)?, &crate::cli::Terminal::notes())
}

/// The `precompute` binary's allocations all from the heap, and freed memory kept there: a run
/// builds and drops many tables of 10–200 MB (forward taps, transposes, graph parts), and with
/// glibc's defaults each is a mapping of its own, page-faulted and zeroed by the kernel again at
/// every allocation. Kept, the later tables reuse the pages of the dropped ones (bunny 1024²,
/// single thread, 5 runs each: 246,000 minor faults → 186,000, about the peak's pages; system
/// time 0.49–0.58 s → 0.39–0.48 s). The process ends after one run, so the memory it keeps is
/// its peak, which is unchanged (748 MB against 762 MB). Only the binary sets this (the library's callers keep their malloc).
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes malloc parameters; it takes the allocator's own lock.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}
