//! `inspect FILE`: summary of a precompute file or weights; `--verify`, `--export DIR` (.npy),
//! `--png DIR` (pictures on the UV layout); `--import-to OUT` converts weights; `--ao OUT.png`
//! bakes a precompute's ambient occlusion; a synth output directory or a textured GLB: its seam
//! measure (`--dots TABLES`: and its dot measure). Arguments: `surftex::inspect::cli`.
use clap::Parser;

fn main() {
    let args = surftex::inspect::cli::Args::parse();
    surftex::cli::run("inspect", move || surftex::inspect::cli::main(args))
}
