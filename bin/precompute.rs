//! `precompute UNWRAPPED [--resolution N] [--levels L] [--tangents paper|vertex|smooth|direction:X,Y,Z]
//! [--tangent-curvature-weight W] [--cache-dir D]`:
//! the surface-CNN tables of an unwrapped mesh, as one file in the cache.
use clap::Parser;
use std::path::PathBuf;
use surftex::precompute::{cli, texels::BorderRule, TangentRule};

#[derive(Parser)]
#[command(about = "Compute the surface-CNN tables (texels, frames, geodesic taps, pooling groups) of an unwrapped mesh")]
struct Args {
    /// The `obj` path that `unwrap` printed, its cache entry directory, or its key.
    unwrapped: String,
    /// Texture resolution (square), in texels.
    #[arg(long, default_value_t = 1024)]
    resolution: u32,
    /// Texel levels (VGG with 5 poolings needs 6).
    #[arg(long, default_value_t = 6)]
    levels: usize,
    /// Tangent frames: `paper` (the paper's fixed-vector rule), `vertex` (per-vertex smoothed),
    /// `smooth` (the smoothest field, Knöppel et al. 2013) or `direction:X,Y,Z` (a world
    /// direction projected into each tangent plane).
    #[arg(long, default_value = "paper", value_parser = parse_rule)]
    tangents: TangentRule,
    /// With `--tangents smooth`: pull the field towards the least-curvature principal
    /// directions with this weight (0: the smoothest field; 1–10: noticeable; larger: follows
    /// curvature wherever the surface is anisotropic).
    #[arg(long)]
    tangent_curvature_weight: Option<f64>,
    /// Cache directory (default $SURFTEX_CACHE, else ./cache).
    #[arg(long)]
    cache_dir: Option<PathBuf>,
    /// Internal: place border texels by the old clamped rule, without a gutter (format 2's
    /// placement), for the seam benchmark's before/after.
    #[arg(long, hide = true)]
    old_border_rule: bool,
}

fn parse_rule(s: &str) -> Result<TangentRule, String> {
    TangentRule::parse_spec(s)
}

fn main() {
    let a = Args::parse();
    let tangents = match (a.tangents, a.tangent_curvature_weight) {
        (TangentRule::Smooth { .. }, Some(w)) => TangentRule::parse_spec(&format!("smooth:curvature={w}")),
        (_, Some(_)) => Err("--tangent-curvature-weight needs --tangents smooth".to_string()),
        (r, None) => Ok(r),
    };
    let req = tangents.map(|tangents| cli::Request {
        unwrapped: a.unwrapped,
        resolution: a.resolution,
        levels: a.levels,
        tangents,
        cache_dir: a.cache_dir,
        border_rule: if a.old_border_rule { BorderRule::Clamp } else { BorderRule::Continue },
    });
    surftex::cli::run("precompute", move || cli::run(&req.map_err(|m| surftex::error::Error::input("precompute", m))?));
}
