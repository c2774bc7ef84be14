//! Helpers of the synth tests: precompute files built in a temp dir from the bundled meshes.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use surftex::mesh::Mesh;
use surftex::precompute::{self, Params, TangentRule};
use surftex::unwrap::{unwrap_mesh, UnwrapOptions};

pub fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel)
}

pub fn default_weights() -> Option<PathBuf> {
    let w = Path::new(env!("CARGO_MANIFEST_DIR")).join("cache/weights/vgg16-imagenet.safetensors");
    if w.is_file() {
        return Some(w);
    }
    // CI runs `make weights` first: there a missing file is a failure, not a skip.
    assert!(std::env::var_os("CI").is_none(), "CI without {}: run `make weights`", w.display());
    eprintln!("SKIPPED: {} is absent (run `make weights`)", w.display());
    None
}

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
