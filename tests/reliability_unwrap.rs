//! unwrap on hostile meshes (issue 14): duplicate faces removed, extreme coordinate ranges
//! refused up front, limits checked before any work, packing failures as exit 2 naming the
//! input and the option to change. Each is a small OBJ generated here.

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

fn unwrap_bin(mesh: &Path, res: &str, cache: &Path, env: &[(&str, &str)]) -> Run {
    let mut c = Command::new(env!("CARGO_BIN_EXE_unwrap"));
    c.args([mesh.to_str().unwrap(), "--resolution", res, "--cache-dir", cache.to_str().unwrap()]);
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().unwrap();
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn expect_input_error(r: &Run, file: &str, words: &str) {
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(r.stdout, "");
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert!(r.stderr.starts_with("unwrap: ") && r.stderr.contains(file), "{}", r.stderr);
    assert!(r.stderr.contains(words), "expected {words:?} in {}", r.stderr);
}

#[test]
fn duplicate_faces_are_removed() {
    let tmp = tempfile::tempdir().unwrap();
    let mut s = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4\n");
    for k in 0..30_000 {
        // Two rotations of one triangle and its opposite winding (another face, kept once).
        s.push_str(["f 1 2 3\n", "f 2 3 1\n", "f 3 2 1\n"][k % 3]);
    }
    let mesh = tmp.path().join("copies.obj");
    std::fs::write(&mesh, s).unwrap();
    let r = unwrap_bin(&mesh, "64", &tmp.path().join("cache"), &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(j["faces"], 3);
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(j["report"].as_str().unwrap()).unwrap()).unwrap();
    assert_eq!(report["load"]["duplicate_faces"], 29_998);
}

#[test]
fn extreme_coordinates_are_refused_up_front() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let cases = [
        ("span.obj", "v 1e-26 0 0\nv 1e38 0 0\nv 0 1e38 1e-26\nf 1 2 3\n", "extent"),
        ("tiny.obj", "v 0 0 0\nv 1e-20 0 0\nv 0 1e-20 0\nf 1 2 3\n", "extent"),
        ("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nv 5.000000000001 5 5\nv 5 5.000000000001 5\nf 1 2 3\nf 4 5 6\n", "dynamic range"),
    ];
    for (name, text, words) in cases {
        let mesh = tmp.path().join(name);
        std::fs::write(&mesh, text).unwrap();
        expect_input_error(&unwrap_bin(&mesh, "64", &cache, &[]), name, words);
    }
}

#[test]
fn limits_are_checked_before_work_and_name_their_variable() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = tmp.path().join("cube.obj");
    let m = surftex::precompute::shapes::cube(3);
    let mut s = String::new();
    for p in &m.positions {
        writeln!(s, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for t in &m.triangles {
        writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    std::fs::write(&mesh, s).unwrap();
    let cache = tmp.path().join("cache");
    let r = unwrap_bin(&mesh, "64", &cache, &[("SURFTEX_MAX_FACES", "10")]);
    expect_input_error(&r, "cube.obj", "exceeds the faces limit of 10 (raise it with SURFTEX_MAX_FACES=");
    let r = unwrap_bin(&mesh, "64", &cache, &[("SURFTEX_MAX_VERTICES", "5")]);
    expect_input_error(&r, "cube.obj", "SURFTEX_MAX_VERTICES");
    let r = unwrap_bin(&mesh, "64", &cache, &[("SURFTEX_MAX_FACES", "many")]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("SURFTEX_MAX_FACES"), "{}", r.stderr);
}

#[test]
fn charts_that_do_not_fit_name_the_input_and_the_option() {
    let tmp = tempfile::tempdir().unwrap();
    // 1001 separate triangles: at least 1001 charts.
    let mut s = String::new();
    for k in 0..1001 {
        let (x, y) = ((k % 32) as f64 * 2.0, (k / 32) as f64 * 2.0);
        writeln!(s, "v {x} {y} 0\nv {} {y} 0\nv {x} {} 0", x + 1.0, y + 1.0).unwrap();
        writeln!(s, "f {} {} {}", 3 * k + 1, 3 * k + 2, 3 * k + 3).unwrap();
    }
    let mesh = tmp.path().join("confetti.obj");
    std::fs::write(&mesh, s).unwrap();
    let r = unwrap_bin(&mesh, "64", &tmp.path().join("cache"), &[]);
    expect_input_error(&r, "confetti.obj", "larger --resolution");
}
