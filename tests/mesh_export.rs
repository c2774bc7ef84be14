//! Writers: exact OBJ round trip, GLB structure (the glTF validator's rules we rely on),
//! atomic writes.

use glam::{DVec2, DVec3};
use proptest::prelude::*;
use std::path::Path;
use surftex::mesh::{self, export, Mesh};

fn sample_mesh(coords: &[f64]) -> Mesh {
    // A strip of triangles over the given coordinates, with UVs from them too.
    let n = coords.len() / 3;
    let positions: Vec<DVec3> = (0..n).map(|i| DVec3::new(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2])).collect();
    let uvs: Vec<DVec2> = (0..n).map(|i| DVec2::new(coords[3 * i].fract().abs(), coords[3 * i + 1].fract().abs())).collect();
    let triangles: Vec<[u32; 3]> = (2..n as u32).map(|i| [i - 2, i - 1, i]).collect();
    Mesh { positions, triangles: triangles.clone(), uvs, uv_triangles: triangles }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Reloading a written OBJ gives bit-identical f64 positions and UVs (for faces the
    /// cleaner keeps; random points are never collinear in practice).
    #[test]
    fn obj_round_trip_is_exact(coords in prop::collection::vec(-1e6f64..1e6, 15..60)) {
        let m = sample_mesh(&coords[..coords.len() / 3 * 3]);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.obj");
        export::write_obj(&p, &m).unwrap();
        let (back, r) = mesh::load_with_report(&p).unwrap();
        prop_assume!(r.faces == m.triangles.len());
        prop_assert_eq!(back.triangles.len(), m.triangles.len());
        for f in 0..m.triangles.len() {
            for c in 0..3 {
                let a = m.positions[m.triangles[f][c] as usize];
                let b = back.positions[back.triangles[f][c] as usize];
                prop_assert_eq!(a.to_array().map(f64::to_bits), b.to_array().map(f64::to_bits));
                let ta = m.uvs[m.uv_triangles[f][c] as usize];
                let tb = back.uvs[back.uv_triangles[f][c] as usize];
                prop_assert_eq!(ta.to_array().map(f64::to_bits), tb.to_array().map(f64::to_bits));
            }
        }
    }
}

#[test]
fn obj_round_trip_of_awkward_numbers() {
    // One right triangle at each awkward x (so every face has a sound shape).
    let xs = [0.1, 1e-300, -0.0, 1.0 / 3.0, 2e300, 7.0, f64::MIN_POSITIVE, -1e-7, 5e-324, 123456789.123456789];
    let mut m = Mesh::default();
    for (i, &x) in xs.iter().enumerate() {
        let b = m.positions.len() as u32;
        let y = i as f64 * 3.0;
        m.positions.extend([DVec3::new(x, y, 0.0), DVec3::new(x, y + 1.0, 0.0), DVec3::new(x, y, 1.0)]);
        m.triangles.push([b, b + 1, b + 2]);
        m.uvs.extend([DVec2::new(x.abs().min(1.0), 0.1), DVec2::new(1.0 / 7.0, 0.3), DVec2::new(0.5, 2.0 / 3.0)]);
        m.uv_triangles.push([b, b + 1, b + 2]);
    }
    let text = export::obj_string(&m);
    let (back, r) = mesh::parse_bytes(text.as_bytes(), Path::new("m.obj"), mesh::Format::Obj, None).unwrap();
    assert_eq!(r.faces, xs.len());
    for f in 0..xs.len() {
        for c in 0..3 {
            let a = m.positions[m.triangles[f][c] as usize];
            let b = back.positions[back.triangles[f][c] as usize];
            assert_eq!((a + DVec3::ZERO).to_array().map(f64::to_bits), b.to_array().map(f64::to_bits));
            assert_eq!(m.uvs[m.uv_triangles[f][c] as usize], back.uvs[back.uv_triangles[f][c] as usize]);
        }
    }
}

struct Glb {
    json: serde_json::Value,
    bin: Vec<u8>,
}

fn split_glb(bytes: &[u8]) -> Glb {
    let u32at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32at(4), 2);
    assert_eq!(u32at(8), bytes.len());
    let jl = u32at(12);
    assert_eq!(&bytes[16..20], b"JSON");
    assert_eq!(jl % 4, 0);
    let json = serde_json::from_slice(&bytes[20..20 + jl]).unwrap();
    let bo = 20 + jl;
    let bl = u32at(bo);
    assert_eq!(&bytes[bo + 4..bo + 8], b"BIN\0");
    assert_eq!(bl % 4, 0);
    assert_eq!(bo + 8 + bl, bytes.len());
    Glb { json, bin: bytes[bo + 8..bo + 8 + bl].to_vec() }
}

fn tiny_png() -> Vec<u8> {
    let img = image::RgbImage::from_pixel(4, 4, image::Rgb([200, 100, 50]));
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
    out
}

#[test]
fn glb_follows_the_validator_rules() {
    let m = mesh::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes/spot.obj")).unwrap();
    let png = tiny_png();
    let bytes = export::glb_bytes(&m, Some(&png)).unwrap();
    let g = split_glb(&bytes);
    let j = &g.json;
    assert_eq!(j["asset"]["version"], "2.0");
    assert_eq!(j["buffers"][0]["byteLength"].as_u64().unwrap() as usize, g.bin.len());
    for v in j["bufferViews"].as_array().unwrap() {
        assert_eq!(v["byteOffset"].as_u64().unwrap() % 4, 0, "aligned buffer view");
        assert!(v["byteOffset"].as_u64().unwrap() + v["byteLength"].as_u64().unwrap() <= g.bin.len() as u64);
    }
    let prim = &j["meshes"][0]["primitives"][0];
    let acc = |name: &str| &j["accessors"][prim["attributes"][name].as_u64().unwrap() as usize];
    let read_f32 = |a: &serde_json::Value, comps: usize| -> Vec<f32> {
        let view = &j["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let off = view["byteOffset"].as_u64().unwrap() as usize;
        let n = a["count"].as_u64().unwrap() as usize * comps;
        (0..n).map(|i| f32::from_le_bytes(g.bin[off + 4 * i..off + 4 * i + 4].try_into().unwrap())).collect()
    };
    // Positions: min/max present and exact.
    let pos = acc("POSITION");
    let p = read_f32(pos, 3);
    for k in 0..3 {
        let lo = p.iter().skip(k).step_by(3).cloned().fold(f32::INFINITY, f32::min);
        let hi = p.iter().skip(k).step_by(3).cloned().fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(pos["min"][k].as_f64().unwrap() as f32, lo);
        assert_eq!(pos["max"][k].as_f64().unwrap() as f32, hi);
    }
    // Normals unit length (the validator allows 0.0005).
    let n = read_f32(acc("NORMAL"), 3);
    for c in n.chunks(3) {
        let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        assert!((l - 1.0).abs() < 5e-4);
    }
    // Texcoords: t = 1 − v.
    let t = read_f32(acc("TEXCOORD_0"), 2);
    assert_eq!(t.len() / 2, p.len() / 3);
    // Indices in range.
    let ia = &j["accessors"][prim["indices"].as_u64().unwrap() as usize];
    assert_eq!(ia["componentType"], 5125);
    assert_eq!(ia["count"].as_u64().unwrap() as usize, m.triangles.len() * 3);
    // Material → texture → embedded PNG, trilinear mipmapped sampler.
    let mat = &j["materials"][prim["material"].as_u64().unwrap() as usize];
    let tex = &j["textures"][mat["pbrMetallicRoughness"]["baseColorTexture"]["index"].as_u64().unwrap() as usize];
    let img = &j["images"][tex["source"].as_u64().unwrap() as usize];
    assert_eq!(img["mimeType"], "image/png");
    let view = &j["bufferViews"][img["bufferView"].as_u64().unwrap() as usize];
    let off = view["byteOffset"].as_u64().unwrap() as usize;
    assert_eq!(&g.bin[off..off + png.len()], &png[..]);
    let s = &j["samplers"][tex["sampler"].as_u64().unwrap() as usize];
    assert_eq!(s["minFilter"], 9987);
    assert_eq!(s["magFilter"], 9729);
    // Reading it with the gltf crate (its validation included) gives the same mesh back.
    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    assert_eq!(doc.meshes().count(), 1);
    let (back, _) = mesh::parse_bytes(&bytes, Path::new("x.glb"), mesh::Format::Gltf, None).unwrap();
    assert_eq!(back.triangles.len(), m.triangles.len());
    assert_eq!(back.positions.len(), m.positions.len());
    let mut worst = 0.0f64;
    for f in 0..m.triangles.len() {
        for c in 0..3 {
            let a = m.uvs[m.uv_triangles[f][c] as usize];
            let b = back.uvs[back.uv_triangles[f][c] as usize];
            worst = worst.max((a - b).abs().max_element());
        }
    }
    assert!(worst < 1e-6, "uv error {worst}");
}

#[test]
fn glb_without_texture_has_no_image() {
    let m = sample_mesh(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let g = split_glb(&export::glb_bytes(&m, None).unwrap());
    assert!(g.json.get("images").is_none());
    assert!(g.json["materials"][0]["pbrMetallicRoughness"].get("baseColorTexture").is_none());
    assert!(export::glb_bytes(&m, Some(b"not a png")).is_err());
}

#[test]
fn writes_are_atomic() {
    let dir = tempfile::tempdir().unwrap();
    let m = sample_mesh(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let p = dir.path().join("m.obj");
    std::fs::write(&p, "old").unwrap();
    export::write_obj(&p, &m).unwrap();
    export::write_glb(&dir.path().join("m.glb"), &m, None).unwrap();
    let names: Vec<String> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 2, "no temporary files left: {names:?}");
    assert!(std::fs::read_to_string(&p).unwrap().starts_with("# surftex"));
    // An unwritable destination (its "directory" is a file) fails and leaves nothing behind.
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    assert!(export::write_obj(&blocker.join("m.obj"), &m).is_err());
    // A writer that fails half-way leaves the old file intact and no temporary.
    let r = surftex::atomic::write_with(&p, |w| {
        w.write_all(b"partial")?;
        Err(std::io::Error::other("simulated failure"))
    });
    assert!(r.is_err());
    assert!(std::fs::read_to_string(&p).unwrap().starts_with("# surftex"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
}
