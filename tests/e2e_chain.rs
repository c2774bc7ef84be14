//! The whole chain, binary by binary, as a user runs it: unwrap → precompute → synth → render
//! on a small mesh at 64² with the real default weights, then the same chain again to check that
//! the cache entries are reused.

mod weights_present;

use serde_json::Value;
use std::path::Path;
use std::process::Command;
use weights_present::default_weights;

/// Run a binary, check it succeeded, return its JSON line and its stderr.
fn run(bin: &str, args: &[&str]) -> (Value, String) {
    let out = Command::new(bin).args(args).output().expect("spawn");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{bin} {args:?} failed: {stderr}");
    let stdout = String::from_utf8(out.stdout).expect("utf-8 stdout");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{bin} must print exactly one JSON line, got {stdout:?}");
    (serde_json::from_str(lines[0]).expect("JSON line"), stderr)
}

fn s(v: &Value, k: &str) -> String {
    v[k].as_str().unwrap_or_else(|| panic!("missing string field {k} in {v}")).to_string()
}

#[test]
fn whole_chain_on_a_small_mesh_at_64() {
    let Some(weights) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let cache = cache.to_str().unwrap();
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes/teapot.obj");
    let style = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/styles/pebbles.jpg");

    let (u, _) = run(env!("CARGO_BIN_EXE_unwrap"), &[mesh.to_str().unwrap(), "--resolution", "64", "--cache-dir", cache]);
    let obj = s(&u, "obj");
    assert!(Path::new(&obj).is_file() && Path::new(&s(&u, "glb")).is_file());

    let (p, _) = run(env!("CARGO_BIN_EXE_precompute"), &[&obj, "--resolution", "64", "--cache-dir", cache]);
    let tables = s(&p, "path");
    assert!(p["texels"].as_u64().unwrap() > 500, "{p}");

    let out = tmp.path().join("synth");
    let (sy, _) = run(
        env!("CARGO_BIN_EXE_synth"),
        &[&tables, style.to_str().unwrap(), "--weights", weights.to_str().unwrap(), "--steps", "30", "--out", out.to_str().unwrap()],
    );
    assert_eq!(sy["steps"].as_u64(), Some(30));
    let csv = std::fs::read_to_string(out.join("loss.csv")).unwrap();
    let losses: Vec<f64> = csv.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
    // One row per step (synth also logs the loss of the final texture).
    assert!((30..=31).contains(&losses.len()), "{} loss rows for 30 steps", losses.len());
    let last = *losses.last().unwrap();
    assert!(last < 0.5 * losses[0], "loss did not fall: {} -> {last}", losses[0]);
    let tex = image::open(out.join("texture.png")).unwrap();
    assert_eq!((tex.width(), tex.height()), (64, 64));

    let render_out = tmp.path().join("render");
    let (r, _) = run(
        env!("CARGO_BIN_EXE_render"),
        &[out.to_str().unwrap(), "--views", "2", "--size", "96", "--out", render_out.to_str().unwrap()],
    );
    assert!(Path::new(&s(&r, "sheet")).is_file());

    // Same mesh, same options: both upstream entries are reused, and said to be.
    let (u2, e2) = run(env!("CARGO_BIN_EXE_unwrap"), &[mesh.to_str().unwrap(), "--resolution", "64", "--cache-dir", cache]);
    assert_eq!(s(&u2, "key"), s(&u, "key"));
    assert!(e2.to_lowercase().contains("reus"), "unwrap did not say it reused: {e2}");
    let (p2, e3) = run(env!("CARGO_BIN_EXE_precompute"), &[&obj, "--resolution", "64", "--cache-dir", cache]);
    assert_eq!(s(&p2, "key"), s(&p, "key"));
    assert!(e3.to_lowercase().contains("reus"), "precompute did not say it reused: {e3}");
}
