//! `precompute UNWRAPPED [--resolution N] [--levels L] [--tangents paper|vertex] [--cache-dir D]`:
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
    /// Tangent frames: the paper's fixed-vector rule, or per-vertex smoothed.
    #[arg(long, default_value = "paper", value_parser = parse_rule)]
    tangents: TangentRule,
    /// Cache directory (default $SURFTEX_CACHE, else ./cache).
    #[arg(long)]
    cache_dir: Option<PathBuf>,
    /// Internal: place border texels by the old clamped rule, without a gutter (format 2's
    /// placement), for the seam benchmark's before/after.
    #[arg(long, hide = true)]
    old_border_rule: bool,
}

fn parse_rule(s: &str) -> Result<TangentRule, String> {
    TangentRule::parse(s).ok_or_else(|| format!("unknown tangent rule {s:?} (paper, vertex)"))
}

fn main() {
    let a = Args::parse();
    let req = cli::Request {
        unwrapped: a.unwrapped,
        resolution: a.resolution,
        levels: a.levels,
        tangents: a.tangents,
        cache_dir: a.cache_dir,
        border_rule: if a.old_border_rule { BorderRule::Clamp } else { BorderRule::Continue },
    };
    surftex::cli::run("precompute", move || cli::run(&req));
}
