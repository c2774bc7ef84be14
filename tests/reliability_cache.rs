//! Cache entries are verified on reuse and leave nothing behind (issue 14): a damaged unwrap
//! entry is recomputed (saying so), precompute refuses one naming the file, stale temporaries of
//! dead processes are removed, and no lock file is left after a run, failed or not.

use std::io::Write;
use std::path::Path;
use std::process::Command;

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

fn run(bin: &str, args: &[&str]) -> Run {
    let out = Command::new(bin).args(args).output().unwrap();
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {s:?}"))
}

fn write_obj(path: &Path, m: &surftex::mesh::Mesh) {
    let mut f = std::fs::File::create(path).unwrap();
    for p in &m.positions {
        writeln!(f, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for t in &m.triangles {
        writeln!(f, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
}

fn locks(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    for stage in ["unwrap", "precompute"] {
        if let Ok(rd) = std::fs::read_dir(dir.join(stage)) {
            v.extend(rd.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".lock")));
        }
    }
    v
}

#[test]
fn damaged_unwrap_entry_is_recomputed_and_leftovers_are_cleaned() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = tmp.path().join("cube.obj");
    write_obj(&mesh, &surftex::precompute::shapes::cube(2));
    let cache = tmp.path().join("cache");
    let c = cache.to_str().unwrap();
    let args = [mesh.to_str().unwrap(), "--resolution", "64", "--cache-dir", c];
    let first = run(env!("CARGO_BIN_EXE_unwrap"), &args);
    assert_eq!(first.code, 0, "{}", first.stderr);
    let j = json(&first.stdout);
    let obj = j["obj"].as_str().unwrap().to_string();
    let good = std::fs::read(&obj).unwrap();
    assert!(locks(&cache).is_empty(), "{:?}", locks(&cache));

    // One vertex edited: not reused, recomputed with a message, restored.
    let text = String::from_utf8(good.clone()).unwrap();
    let line = text.lines().find(|l| l.starts_with("v ")).unwrap();
    std::fs::write(&obj, text.replacen(line, "v 0.123 0.456 0.789", 1)).unwrap();
    let precompute = [obj.as_str(), "--resolution", "64", "--levels", "3", "--cache-dir", c];
    let p = run(env!("CARGO_BIN_EXE_precompute"), &precompute);
    assert_eq!(p.code, 2, "precompute on a damaged entry: {}", p.stderr);
    assert!(p.stderr.contains("mesh.obj") && p.stderr.contains("damaged"), "{}", p.stderr);
    let again = run(env!("CARGO_BIN_EXE_unwrap"), &args);
    assert_eq!(again.code, 0, "{}", again.stderr);
    assert_eq!(json(&again.stdout)["reused"], false);
    assert!(again.stderr.contains("recomputing"), "{}", again.stderr);
    assert_eq!(std::fs::read(&obj).unwrap(), good);

    // Truncated: the same, and precompute works again afterwards.
    std::fs::write(&obj, &good[..good.len() / 2]).unwrap();
    let again = run(env!("CARGO_BIN_EXE_unwrap"), &args);
    assert_eq!(json(&again.stdout)["reused"], false, "{}", again.stderr);
    assert_eq!(std::fs::read(&obj).unwrap(), good);
    let p = run(env!("CARGO_BIN_EXE_precompute"), &precompute);
    assert_eq!(p.code, 0, "{}", p.stderr);
    let path = json(&p.stdout)["path"].as_str().unwrap().to_string();

    // A reused entry is still verified: the third run reuses.
    let third = run(env!("CARGO_BIN_EXE_unwrap"), &args);
    assert_eq!(json(&third.stdout)["reused"], true);

    // A temporary that a killed precompute left (pid that cannot be alive) is removed by the
    // next run on that entry; one of a live process (ours) is kept.
    let entry = Path::new(&path).parent().unwrap().to_path_buf();
    let dead = entry.join(".tmp-4194304999-17-tables.stp");
    let live = entry.join(format!(".tmp-{}-1-tables.stp", std::process::id()));
    std::fs::write(&dead, b"partial").unwrap();
    std::fs::write(&live, b"partial").unwrap();
    let p = run(env!("CARGO_BIN_EXE_precompute"), &precompute);
    assert_eq!(p.code, 0, "{}", p.stderr);
    assert!(!dead.exists(), "stale temporary kept");
    assert!(live.exists(), "a live process's temporary removed");
    std::fs::remove_file(&live).unwrap();

    // A failed unwrap leaves neither a lock nor an entry directory.
    let bad = tmp.path().join("nan.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n").unwrap();
    let r = run(env!("CARGO_BIN_EXE_unwrap"), &[bad.to_str().unwrap(), "--resolution", "64", "--cache-dir", c]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(locks(&cache).is_empty(), "{:?}", locks(&cache));
    let entries = std::fs::read_dir(cache.join("unwrap")).unwrap().count();
    assert_eq!(entries, 1, "only the cube's entry");
}
