//! `precompute UNWRAPPED [--resolution N] [--levels L] [--tangents paper|vertex|smooth|direction:X,Y,Z]
//! [--tangent-curvature-weight W] [--cache-dir D]`:
//! the surface-CNN tables of an unwrapped mesh, as one file in the cache.
//! Arguments: `surftex::precompute::cli`; the run: `surftex::precompute::stage`.
use clap::Parser;

fn main() {
    let args = surftex::precompute::cli::Args::parse();
    surftex::cli::run("precompute", move || surftex::precompute::cli::main(args))
}
