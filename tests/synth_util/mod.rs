//! Helpers of the synth tests: precompute files built in a temp dir from the bundled meshes.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use surftex::mesh::Mesh;
use surftex::precompute::{self, Params, TangentRule};
use surftex::unwrap::{unwrap_mesh, UnwrapOptions};

pub fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel)
}

#[path = "../weights_present/mod.rs"]
mod weights_present;
// Not every test binary that includes this module needs the weights (engine_grad does not).
#[allow(unused_imports)]
pub use weights_present::default_weights;

/// Unwrap `mesh` at `res`² and write its precompute file (6 levels) under `dir`.
pub fn precompute_file(mesh: &Mesh, res: u32, dir: &Path) -> PathBuf {
    let un = unwrap_mesh(mesh, &UnwrapOptions { resolution: res, ..Default::default() }).unwrap();
    write_tables(&un.mesh, res, dir)
}

/// Precompute `mesh` (with UVs) at `res`² into `dir/tables.stp`.
pub fn write_tables(mesh: &Mesh, res: u32, dir: &Path) -> PathBuf {
    let params = Params { width: res, height: res, levels: 6, tangents: TangentRule::Paper };
    let c = precompute::compute(mesh, &params).unwrap();
    let dest = dir.join("tables.stp");
    precompute::file::write(&dest, "test-key", "test-upstream", &params, &c).unwrap();
    dest
}

pub fn teapot() -> Mesh {
    surftex::mesh::load(&asset("meshes/teapot.obj")).unwrap()
}
