//! `synth`: optimize a texture for a precomputed mesh (see `surftex::synth`).
use clap::Parser;

fn main() {
    let args = surftex::synth::cli::Args::parse();
    surftex::cli::run("synth", move || surftex::synth::cli::main(args))
}
