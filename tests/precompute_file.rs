//! The precompute file: round trip through the mapping, refusal of damaged files, determinism
//! across thread counts, the binary's cache entry and JSON line, `inspect` on the file.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use surftex::mesh::Mesh;
use surftex::precompute::{compute, file, shapes, stage, Params, Precompute, TangentRule};

fn params(res: u32, levels: usize) -> Params {
    Params { width: res, height: res, levels, tangents: TangentRule::Paper }
}

fn write_file(dir: &Path, mesh: &Mesh, p: &Params) -> PathBuf {
    let c = compute(mesh, p).unwrap();
    let path = dir.join("t.stp");
    file::write(&path, &"ab".repeat(32), &"cd".repeat(32), p, &c).unwrap();
    path
}

#[test]
fn round_trip_gives_the_same_tables_and_mesh() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = shapes::prism(10, 3, 0.5, 1.0);
    let p = params(48, 4);
    let c = compute(&mesh, &p).unwrap();
    let path = tmp.path().join("t.stp");
    file::write(&path, &"ab".repeat(32), &"cd".repeat(32), &p, &c).unwrap();
    let f = Precompute::open(&path).unwrap();
    assert_eq!(f.key(), "ab".repeat(32));
    let (a, b) = (f.tables(), c.tables.view());
    assert_eq!(a.texel_pixel, b.texel_pixel);
    assert_eq!(a.levels.len(), b.levels.len());
    for (x, y) in a.levels.iter().zip(&b.levels) {
        assert_eq!((x.count, x.corners, x.tap_index, x.tap_weight, x.back_offsets, x.back_slots), (y.count, y.corners, y.tap_index, y.tap_weight, y.back_offsets, y.back_slots));
    }
    for (x, y) in a.poolings.iter().zip(&b.poolings) {
        assert_eq!((x.offsets, x.members, x.group_of), (y.offsets, y.members, y.group_of));
    }
    assert_eq!(f.mesh(), mesh);
    assert_eq!(f.stats(), c.stats);
    // Zero copy: the views point into the mapping.
    let bytes = f.bytes("level0_tap_index").unwrap();
    assert_eq!(a.levels[0].tap_index.as_ptr() as *const u8, bytes.as_ptr());
}

#[test]
fn damaged_files_are_refused_with_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let path = write_file(tmp.path(), &shapes::cube(2), &params(32, 3));
    let good = std::fs::read(&path).unwrap();
    let try_bytes = |b: &[u8]| {
        let p = tmp.path().join("bad.stp");
        std::fs::write(&p, b).unwrap();
        Precompute::open(&p).err().map(|e| e.to_string())
    };
    assert!(try_bytes(&good).is_none());
    for cut in [0, 10, 255, 256, 300, good.len() / 2, good.len() - 1] {
        let e = try_bytes(&good[..cut]).unwrap_or_else(|| panic!("truncated at {cut} accepted"));
        assert!(e.contains("bad.stp"), "{e}");
    }
    // Every single flipped byte is caught: in the header by its checksum, in the payload by
    // the hash.
    for at in (0..good.len()).step_by(good.len() / 97 + 1).chain([8, 12, 40, 300, good.len() - 1]) {
        let mut b = good.clone();
        b[at] ^= 0x41;
        assert!(try_bytes(&b).is_some(), "flipped byte {at} accepted");
    }
    let mut b = good.clone();
    b[8] = 99;
    let e = try_bytes(&b).unwrap();
    assert!(e.contains("version 99"), "{e}");
    let mut b = good.clone();
    b[0] = b'X';
    assert!(try_bytes(&b).unwrap().contains("not a surftex precompute file"));
}

#[test]
fn same_inputs_give_the_same_bytes_whatever_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = shapes::cube(5);
    let p = params(96, 5);
    let run = |threads: usize, name: &str| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let c = pool.install(|| compute(&mesh, &p)).unwrap();
        let path = tmp.path().join(name);
        pool.install(|| file::write(&path, &"ab".repeat(32), &"cd".repeat(32), &p, &c)).unwrap();
        std::fs::read(path).unwrap()
    };
    let (a, b, c) = (run(1, "a"), run(2, "b"), run(3, "c"));
    assert!(a == b && b == c);
}

/// The streaming writer (each piece hashed then written, header written last over reserved
/// zeros, writes split into bounded calls) writes exactly the plain serialization
/// (`file::to_bytes`: hash everything, then header, table and payload in a row). At 512² the
/// level-0 sections are several MiB, so pieces and write chunks split them.
#[test]
fn the_streaming_writer_writes_the_plain_serialization() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = shapes::cube(6);
    let p = Params { width: 512, height: 512, levels: 3, tangents: TangentRule::Smooth { curvature_weight: 0.0 } };
    let c = compute(&mesh, &p).unwrap();
    let (key, upstream) = ("ef".repeat(32), "01".repeat(32));
    let path = file::write(&tmp.path().join("s.stp"), &key, &upstream, &p, &c).unwrap();
    let written = std::fs::read(&path).unwrap();
    let plain = file::to_bytes(&key, &upstream, &p, &c);
    let level0 = c.tables.levels[0].tap_index.len() * 4;
    assert!(level0 > 4 << 20, "level 0 too small to split: {level0} bytes");
    assert_eq!(written.len(), plain.len());
    assert!(written == plain, "first difference at byte {:?}", written.iter().zip(&plain).position(|(a, b)| a != b));
    let f = Precompute::open(&path).unwrap();
    assert_eq!(f.tables().levels[0].tap_index, &c.tables.levels[0].tap_index[..]);
}

#[test]
fn every_parameter_changes_the_key() {
    let base = Params { width: 64, height: 64, levels: 6, tangents: TangentRule::Paper };
    let k = stage::key("u", &base);
    let others = [
        stage::key("v", &base),
        stage::key("u", &Params { width: 65, ..base.clone() }),
        stage::key("u", &Params { height: 65, ..base.clone() }),
        stage::key("u", &Params { levels: 5, ..base.clone() }),
        stage::key("u", &Params { tangents: TangentRule::Vertex, ..base.clone() }),
    ];
    for o in &others {
        assert_ne!(&k, o);
    }
    assert_eq!(k, stage::key("u", &base));
}

/// The key's encoding as `docs/precompute-format.md` states it (issue 15 item 9), rebuilt with
/// the BLAKE3 crate alone: a reader can recompute a key without surftex's `KeyBuilder`.
#[test]
fn the_key_is_recomputable_from_the_documented_encoding() {
    fn key(fields: &[(&str, &[u8])]) -> String {
        let mut h = blake3::Hasher::new();
        for (label, value) in fields {
            h.update(&(label.len() as u64).to_le_bytes());
            h.update(label.as_bytes());
            h.update(&(value.len() as u64).to_le_bytes());
            h.update(value);
        }
        h.finalize().to_hex().to_string()
    }
    let up = "cd".repeat(32);
    let u64le = |v: u64| v.to_le_bytes();
    for (rule, spec) in [("paper", "paper"), ("smooth:curvature=2", "smooth:curvature=2"), ("direction:0,1,1", "direction:0,0.7071067811865475,0.7071067811865475")] {
        let p = Params { width: 96, height: 80, levels: 5, tangents: TangentRule::parse(rule).unwrap() };
        let want = key(&[
            ("stage", b"precompute"),
            ("format_version", &u64le(surftex::precompute::FORMAT_VERSION as u64)),
            ("upstream", up.as_bytes()),
            ("width", &u64le(96)),
            ("height", &u64le(80)),
            ("levels", &u64le(5)),
            ("tangents", spec.as_bytes()),
        ]);
        assert_eq!(stage::key(&up, &p), want, "{rule}");
    }
}

fn write_obj(path: &Path, m: &Mesh) {
    let mut f = std::fs::File::create(path).unwrap();
    for p in &m.positions {
        writeln!(f, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for t in &m.uvs {
        writeln!(f, "vt {} {}", t.x, t.y).unwrap();
    }
    for (t, u) in m.triangles.iter().zip(&m.uv_triangles) {
        writeln!(f, "f {}/{} {}/{} {}/{}", t[0] + 1, u[0] + 1, t[1] + 1, u[1] + 1, t[2] + 1, u[2] + 1).unwrap();
    }
}

fn run(bin: &str, args: &[&str]) -> (i32, String, String) {
    let o = Command::new(bin).args(args).output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8(o.stdout).unwrap(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn binary_writes_one_cache_entry_reuses_it_and_inspect_reads_it() {
    let tmp = tempfile::tempdir().unwrap();
    let obj = tmp.path().join("slab.obj");
    write_obj(&obj, &shapes::cube(3));
    let cache = tmp.path().join("cache");
    let args = [obj.to_str().unwrap(), "--resolution", "48", "--levels", "4", "--cache-dir", cache.to_str().unwrap()];
    let (code, out, err) = run(env!("CARGO_BIN_EXE_precompute"), &args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let key = v["key"].as_str().unwrap();
    let path = PathBuf::from(v["path"].as_str().unwrap());
    assert!(path.starts_with(cache.join("precompute").join(key)));
    assert!(v["texels"].as_u64().unwrap() > 500);
    assert_eq!(v["groups"].as_array().unwrap().len(), 4);
    assert!(v["seconds"].as_f64().is_some());
    assert_eq!(v["reused"], false);
    let (code, out2, err2) = run(env!("CARGO_BIN_EXE_precompute"), &args);
    assert_eq!(code, 0);
    let v2: serde_json::Value = serde_json::from_str(&out2).unwrap();
    assert_eq!(v2["key"], v["key"]);
    assert!(err2.contains("reusing"), "{err2}");
    // Another resolution: another entry.
    let (_, out3, _) = run(env!("CARGO_BIN_EXE_precompute"), &[args[0], "--resolution", "40", "--levels", "4", "--cache-dir", args[6]]);
    let v3: serde_json::Value = serde_json::from_str(&out3).unwrap();
    assert_ne!(v3["key"], v["key"]);

    // inspect: summary, verify, export, pictures.
    let p = path.to_str().unwrap();
    let (code, out, err) = run(env!("CARGO_BIN_EXE_inspect"), &[p]);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(s["texels"], v["texels"]);
    assert_eq!(s["groups"], v["groups"]);
    let exp = tmp.path().join("npy");
    let png = tmp.path().join("png");
    let (code, _, err) = run(env!("CARGO_BIN_EXE_inspect"), &[p, "--verify", "--export", exp.to_str().unwrap(), "--png", png.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for name in [
        "mesh_positions", "mesh_triangles", "texel_pixel", "texel_triangle", "texel_barycentric", "texel_position", "texel_frame",
        "texel_size", "level0_landing", "level0_taps", "level0_weights", "level1_taps", "level3_taps", "level0_pool_offsets",
        "level0_pool_members", "level2_pool_offsets", "level2_pool_members",
    ] {
        let b = std::fs::read(exp.join(format!("{name}.npy"))).unwrap_or_else(|_| panic!("{name}.npy missing"));
        assert_eq!(&b[..6], b"\x93NUMPY");
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
    }
    assert!(!exp.join("level3_pool_offsets.npy").exists());
    let n = v["texels"].as_u64().unwrap() as usize;
    let land = std::fs::read(exp.join("level0_landing.npy")).unwrap();
    let hl = u16::from_le_bytes([land[8], land[9]]) as usize;
    assert!(String::from_utf8_lossy(&land[10..10 + hl]).contains(&format!("'shape': ({n}, 8, 3)")));
    assert_eq!(land.len() - 10 - hl, n * 8 * 3 * 4);
    for name in ["used.png", "tangent.png", "invalid_taps.png", "groups_level1.png", "groups_level3.png"] {
        assert!(png.join(name).is_file(), "{name}");
    }

    // Bad inputs: exit status 2, one line naming the file.
    let missing = tmp.path().join("nope.obj");
    let (code, out, err) = run(env!("CARGO_BIN_EXE_precompute"), &[missing.to_str().unwrap(), "--cache-dir", args[6]]);
    assert_eq!((code, out.as_str()), (2, ""));
    assert!(err.contains("nope.obj") && err.lines().count() == 1, "{err}");
    let corrupt = tmp.path().join("corrupt.stp");
    let mut b = std::fs::read(&path).unwrap();
    b.truncate(b.len() - 100);
    std::fs::write(&corrupt, b).unwrap();
    let (code, _, err) = run(env!("CARGO_BIN_EXE_inspect"), &[corrupt.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("corrupt.stp"), "{err}");
    // A non-zero byte in the gap before the payload, which neither hash covers: refused by
    // the summary too (issue 15 item 9), one line naming the file and the byte.
    let f = Precompute::open(&path).unwrap();
    let table_end = f.header().header_bytes as usize;
    assert!(table_end % 64 != 0, "51 sections leave a gap before the payload");
    let mut b = std::fs::read(&path).unwrap();
    b[table_end + 1] = 7;
    std::fs::write(&corrupt, b).unwrap();
    let (code, out, err) = run(env!("CARGO_BIN_EXE_inspect"), &[corrupt.to_str().unwrap()]);
    assert_eq!((code, out.as_str()), (2, ""), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("corrupt.stp") && err.contains(&format!("non-zero byte at {} in the gap", table_end + 1)), "{err}");
}
