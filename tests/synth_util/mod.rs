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

/// Run one of the crate's binaries, which must succeed: its stdout's JSON line and its stderr.
pub fn run(bin: &str, args: &[&str]) -> (serde_json::Value, String) {
    let o = std::process::Command::new(bin).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{bin} {args:?} failed: {err}");
    (serde_json::from_slice(&o.stdout).unwrap(), err)
}

/// The teapot unwrapped and precomputed at 64² into `cache` with the binaries (as a user
/// would, so the tables' key is precompute's own); its tables path.
pub fn cached_tables(cache: &Path) -> PathBuf {
    let c = cache.to_str().unwrap();
    let mesh = asset("meshes/teapot.obj");
    let (u, _) = run(env!("CARGO_BIN_EXE_unwrap"), &[mesh.to_str().unwrap(), "--resolution", "64", "--cache-dir", c]);
    let obj = u["obj"].as_str().unwrap().to_string();
    let (p, _) = run(env!("CARGO_BIN_EXE_precompute"), &[&obj, "--resolution", "64", "--levels", "6", "--cache-dir", c]);
    PathBuf::from(p["path"].as_str().unwrap())
}

/// Run synth on `tables` and pebbles with `extra`: it must refuse, exit status 2; its stderr.
pub fn refused(tables: &Path, w: &Path, extra: &[&str]) -> String {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_synth"))
        .args([tables.to_str().unwrap(), asset("styles/pebbles.jpg").to_str().unwrap(), "--weights", w.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    err
}
