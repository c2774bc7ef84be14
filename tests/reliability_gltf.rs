//! Both glTF callers (the mesh loader behind unwrap/precompute, and render) on malformed GLBs
//! (issue 14, issue 15 item 1): every file under tests/fixtures/gltf/bad-*.glb is an input
//! error naming the file, never a panic, a hang or a silently different mesh; the ok-*.glb
//! files (indexed triangles, a strip, a fan) load in both. The fixtures come from make.py there.

use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures(prefix: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gltf");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix) && p.extension().is_some_and(|e| e == "glb"))
        .collect();
    v.sort();
    v
}

#[test]
fn malformed_glbs_are_input_errors_in_both_readers() {
    let bad = fixtures("bad-");
    assert!(bad.len() >= 18, "{} fixtures", bad.len());
    for path in &bad {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let e = surftex::mesh::load(path).err().unwrap_or_else(|| panic!("mesh::load accepted {name}"));
        assert_eq!(e.exit_code(), 2, "{name}: {e}");
        assert!(e.to_string().contains(&name), "{name}: {e}");
        assert!(!e.to_string().contains("parser gave up"), "{name}: caught only by catch_unwind: {e}");
        let e = surftex::render::scene::load_gltf(path).err().unwrap_or_else(|| panic!("render accepted {name}"));
        assert_eq!(e.exit_code(), 2, "{name}: {e}");
        assert!(e.to_string().contains(&name), "{name}: {e}");
        assert!(!e.to_string().contains("parser gave up"), "{name}: caught only by catch_unwind: {e}");
    }
}

#[test]
fn specific_refusals_say_what_is_wrong() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gltf");
    let cases = [
        ("bad-node-cycle.glb", "node depth limit"),
        ("bad-instance-bomb.glb", "SURFTEX_MAX_INSTANCES"),
        ("bad-position-u16.glb", "POSITION must be a float VEC3"),
        ("bad-indices-count-plus1.glb", "do not fit bufferView"),
        ("bad-indices-view-2g.glb", "exceeds its buffer"),
        ("bad-stride-4.glb", "byteStride 4"),
    ];
    for (name, words) in cases {
        let e = surftex::render::scene::load_gltf(&dir.join(name)).unwrap_err().to_string();
        assert!(e.contains(words), "{name}: expected {words:?} in {e}");
        let e = surftex::mesh::load(&dir.join(name)).unwrap_err().to_string();
        assert!(e.contains(words), "{name}: expected {words:?} in {e}");
    }
}

#[test]
fn triangles_strips_and_fans_load_in_both_readers() {
    for path in fixtures("ok-") {
        let m = surftex::mesh::load(&path).unwrap();
        assert_eq!(m.triangles.len(), 2, "{}", path.display());
        assert!(m.has_uvs());
        let s = surftex::render::scene::load_gltf(&path).unwrap();
        assert_eq!(s.indices.len(), 6, "{}", path.display());
        assert!(s.has_uvs);
    }
}

#[test]
fn unwrap_binary_exits_2_on_malformed_glbs() {
    let tmp = tempfile::tempdir().unwrap();
    for path in fixtures("bad-").iter().take(6) {
        let o = Command::new(env!("CARGO_BIN_EXE_unwrap"))
            .args([path.to_str().unwrap(), "--resolution", "64", "--cache-dir", tmp.path().to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", path.display());
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}

#[test]
fn a_small_glb_instancing_a_mesh_a_thousand_times_is_refused_by_the_face_limit() {
    // 1,000 triangles instanced by 1,000 nodes: 1M faces after flattening, from ~70 KB.
    let tris = 1000u32;
    let mut bin = Vec::new();
    for k in 0..tris {
        let x = k as f32;
        for p in [[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 1.0, 0.0]] {
            for c in p {
                bin.extend_from_slice(&f32::to_le_bytes(c));
            }
        }
    }
    let nodes: Vec<serde_json::Value> = (0..1000).map(|i| serde_json::json!({"mesh": 0, "translation": [0.0, 0.0, i as f64]})).collect();
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": (0..1000).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [{"buffer": 0, "byteLength": bin.len()}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": tris * 3, "type": "VEC3",
                       "min": [0.0, 0.0, 0.0], "max": [1000.0, 1.0, 0.0]}],
    });
    let mut json = serde_json::to_vec(&doc).unwrap();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((28 + json.len() + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    assert!(glb.len() < 150_000);
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("thousand.glb");
    std::fs::write(&path, &glb).unwrap();
    for e in [surftex::mesh::load(&path).unwrap_err(), surftex::render::scene::load_gltf(&path).unwrap_err()] {
        assert_eq!(e.exit_code(), 2);
        let m = e.to_string();
        assert!(m.contains("thousand.glb") && m.contains("faces limit") && m.contains("SURFTEX_MAX_FACES"), "{m}");
    }
}
