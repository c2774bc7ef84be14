//! `unwrap MESH [--resolution N] [--padding P] [--keep-uvs] [--cache-dir D]`: UV-unwrap a mesh
//! into the cache and print one JSON line (key, obj, glb, report, charts, utilization, ...).
//! Arguments and body: `surftex::unwrap::cli`.
use clap::Parser;

fn main() {
    let args = surftex::unwrap::cli::Args::parse();
    surftex::cli::run("unwrap", move || surftex::unwrap::cli::main(args))
}
