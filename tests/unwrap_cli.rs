//! The `unwrap` binary: the cache entry, its reuse and key, `resolve`, and bad input (exit 2,
//! one line naming the file).

use std::path::{Path, PathBuf};
use std::process::Command;
use surftex::unwrap::{self, UnwrapOptions};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes")
}

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

fn unwrap_bin(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_unwrap")).args(args).output().unwrap();
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

#[test]
fn entry_reuse_and_resolve() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("suzanne.obj");
    std::fs::copy(assets().join("suzanne.obj"), &mesh).unwrap();
    let cache = dir.path().join("cache");
    let args = [mesh.to_str().unwrap(), "--resolution", "128", "--padding", "1", "--cache-dir", cache.to_str().unwrap()];
    let first = unwrap_bin(&args);
    assert_eq!(first.code, 0, "{}", first.stderr);
    assert_eq!(first.stdout.lines().count(), 1);
    let j: serde_json::Value = serde_json::from_str(&first.stdout).unwrap();
    for k in ["key", "obj", "glb", "report", "charts", "utilization"] {
        assert!(j.get(k).is_some(), "stdout lacks {k}");
    }
    assert_eq!(j["reused"], false);
    let key = j["key"].as_str().unwrap().to_string();
    let entry_dir = cache.join("unwrap").join(&key);
    for f in ["mesh.obj", "mesh.glb", "report.json", "entry.json"] {
        assert!(entry_dir.join(f).is_file(), "{f} missing");
    }
    // No temporaries left in the entry.
    assert_eq!(std::fs::read_dir(&entry_dir).unwrap().count(), 4);
    // The OBJ reloads with the same faces and UVs in [0,1]².
    let m = surftex::mesh::load(Path::new(j["obj"].as_str().unwrap())).unwrap();
    assert_eq!(m.triangles.len(), 968);
    assert!(m.has_uvs());

    let second = unwrap_bin(&args);
    assert_eq!(second.code, 0);
    assert!(second.stderr.contains("reusing"), "{}", second.stderr);
    let j2: serde_json::Value = serde_json::from_str(&second.stdout).unwrap();
    assert_eq!(j2["key"], j["key"]);
    assert_eq!(j2["reused"], true);
    assert_eq!(j2["charts"], j["charts"]);

    // resolve: by obj path, entry dir, and key; all the same entry.
    let by_obj = unwrap::resolve(j["obj"].as_str().unwrap(), &cache).unwrap();
    let by_dir = unwrap::resolve(entry_dir.to_str().unwrap(), &cache).unwrap();
    let by_key = unwrap::resolve(&key, &cache).unwrap();
    assert_eq!(by_obj.key, key);
    assert_eq!(by_dir.key, key);
    assert_eq!(by_key.obj, entry_dir.join("mesh.obj"));
    assert_eq!(by_key.info.options, UnwrapOptions { resolution: 128, padding: 1, keep_uvs: false });
    assert_eq!(by_key.info.faces, 968);
    // Not an entry: the input mesh, an unknown key, a missing path.
    assert_eq!(unwrap::resolve(mesh.to_str().unwrap(), &cache).unwrap_err().exit_code(), 2);
    assert!(unwrap::resolve(&"0".repeat(64), &cache).is_err());
    assert!(unwrap::resolve("/no/such/thing", &cache).is_err());
    // A corrupt entry.json is refused.
    std::fs::write(entry_dir.join("entry.json"), "{ not json").unwrap();
    let e = unwrap::resolve(&key, &cache).unwrap_err();
    assert!(e.to_string().contains("corrupt"), "{e}");
    // ... and rebuilt by the next run.
    let third = unwrap_bin(&args);
    assert_eq!(third.code, 0, "{}", third.stderr);
    assert!(!third.stderr.contains("reusing"));
    assert!(unwrap::resolve(&key, &cache).is_ok());
}

#[test]
fn cache_key_follows_bytes_and_options() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.obj");
    let b = dir.path().join("b.obj");
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    std::fs::write(&a, text).unwrap();
    std::fs::write(&b, text).unwrap();
    let o = UnwrapOptions::default();
    let k = unwrap::cache_key(&a, &o).unwrap();
    assert_eq!(k.len(), 64);
    // Same bytes under another name: same key (the key is content-addressed).
    assert_eq!(unwrap::cache_key(&b, &o).unwrap(), k);
    // Any option changes it.
    for other in [
        UnwrapOptions { resolution: 512, ..o },
        UnwrapOptions { padding: o.padding + 1, ..o },
        UnwrapOptions { keep_uvs: !o.keep_uvs, ..o },
    ] {
        assert_ne!(unwrap::cache_key(&a, &other).unwrap(), k);
    }
    // One more byte changes it.
    std::fs::write(&b, format!("{text}\n")).unwrap();
    assert_ne!(unwrap::cache_key(&b, &o).unwrap(), k);
    // The same bytes read as another format do too.
    let g = dir.path().join("a.gltf");
    std::fs::write(&g, text).unwrap();
    assert_ne!(unwrap::cache_key(&g, &o).unwrap(), k);
}

fn assert_bad(r: &Run, path: &str, needle: &str) {
    assert_eq!(r.code, 2, "stderr: {}", r.stderr);
    assert!(r.stdout.is_empty());
    assert_eq!(r.stderr.lines().count(), 1, "one line: {}", r.stderr);
    assert!(r.stderr.starts_with(&format!("unwrap: {path}")), "{}", r.stderr);
    assert!(r.stderr.contains(needle), "{} lacks {needle}", r.stderr);
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let c = cache.to_str().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p.to_str().unwrap().to_string()
    };
    let missing = dir.path().join("missing.obj");
    let m = missing.to_str().unwrap();
    assert_bad(&unwrap_bin(&[m, "--cache-dir", c]), m, "no such file");
    let empty = write("empty.obj", b"");
    assert_bad(&unwrap_bin(&[&empty, "--cache-dir", c]), &empty, "empty");
    let nan = write("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_bad(&unwrap_bin(&[&nan, "--cache-dir", c]), &nan, "non-finite");
    let garbage = write("garbage.glb", b"glTF\x02\0\0\0\xff\xff\xff\xff junk");
    assert_bad(&unwrap_bin(&[&garbage, "--cache-dir", c]), &garbage, "glTF");
    let points = write(
        "points.gltf",
        br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0},"mode":0}]}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}],
            "bufferViews":[{"buffer":0,"byteLength":12}],
            "buffers":[{"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAA"}]}"#,
    );
    assert_bad(&unwrap_bin(&[&points, "--cache-dir", c]), &points, "no triangle primitives");
    let d = dir.path().to_str().unwrap();
    assert_bad(&unwrap_bin(&[d, "--cache-dir", c]), d, "not a regular file");
    // Failed inputs leave no entry directory behind.
    if let Ok(rd) = std::fs::read_dir(cache.join("unwrap")) {
        let dirs: Vec<_> = rd.filter_map(|e| e.ok()).filter(|e| e.path().is_dir()).collect();
        assert!(dirs.is_empty(), "{dirs:?}");
    }
    // An unwritable cache: its directory would have to be created under a regular file.
    let good = write("tri.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let blocker = write("blocker", b"x");
    let under = format!("{blocker}/cache");
    let r = unwrap_bin(&[&good, "--cache-dir", &under]);
    assert_bad(&r, &under, "cannot create cache directory");
    // Options out of range.
    let r = unwrap_bin(&[&good, "--resolution", "4", "--cache-dir", c]);
    assert_bad(&r, "--resolution", "outside");
}
