//! `render`: headless views of a textured mesh (see `surftex::render`).
use clap::Parser;

fn main() {
    let args = surftex::render::cli::Args::parse();
    surftex::cli::run("render", move || surftex::render::cli::main(args))
}
