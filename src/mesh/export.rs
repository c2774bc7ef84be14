//! Writers for the unwrapped / textured mesh: Wavefront OBJ (`v`/`vt`/`f`) and binary glTF.
//! Both are written atomically ([`crate::atomic`]).
//!
//! OBJ numbers use Rust's shortest round-trip formatting, so reloading the file with
//! [`super::load`] gives back identical f64 positions and UVs.
//!
//! GLB follows the glTF 2.0 rules the Khronos validator checks: one buffer in the BIN chunk,
//! 4-byte aligned buffer views with targets, POSITION accessor with min/max, unit per-vertex
//! NORMALs, TEXCOORD_0 with v flipped (`t = 1 − v`), u32 indices, and when a PNG is given a
//! material whose baseColorTexture is that image, sampled with trilinear mipmapping and
//! clamp-to-edge wrapping (an atlas must not wrap around).
//!
//! glTF has one index per vertex, so a GLB vertex is a distinct (position, uv) corner pair; the
//! welded positions come back together when the GLB is loaded (exact f32 copies weld).

use super::Mesh;
use crate::error::{Error, Result};
use glam::DVec3;
use serde_json::json;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The OBJ text of a mesh (with `vt` and `f v/vt` when it has UVs).
pub fn obj_string(mesh: &Mesh) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(mesh.positions.len() * 40 + mesh.triangles.len() * 30);
    let _ = writeln!(s, "# surftex: {} vertices, {} faces", mesh.positions.len(), mesh.triangles.len());
    for p in &mesh.positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    let uv = mesh.has_uvs();
    if uv {
        for t in &mesh.uvs {
            let _ = writeln!(s, "vt {} {}", t.x, t.y);
        }
    }
    for (f, t) in mesh.triangles.iter().enumerate() {
        if uv {
            let u = mesh.uv_triangles[f];
            let _ = writeln!(s, "f {}/{} {}/{} {}/{}", t[0] + 1, u[0] + 1, t[1] + 1, u[1] + 1, t[2] + 1, u[2] + 1);
        } else {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
    }
    s
}

/// Write `mesh` as OBJ to `path`, atomically.
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<PathBuf> {
    let text = obj_string(mesh);
    crate::atomic::write_bytes(path, text.as_bytes())
}

/// Write `mesh` as GLB to `path`, atomically; `texture_png` (PNG bytes) becomes the material's
/// base colour texture.
pub fn write_glb(path: &Path, mesh: &Mesh, texture_png: Option<&[u8]>) -> Result<PathBuf> {
    let bytes = glb_bytes(mesh, texture_png)?;
    let mut f = crate::atomic::AtomicFile::create(path)?;
    f.write_all(&bytes).map_err(|e| Error::io(path, e))?;
    f.commit()
}

/// Area-weighted vertex normals over the welded positions (unit length; +Z where undefined).
pub fn vertex_normals(mesh: &Mesh) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; mesh.positions.len()];
    for (f, t) in mesh.triangles.iter().enumerate() {
        let fn_ = mesh.face_normal_raw(f);
        for &i in t {
            n[i as usize] += fn_;
        }
    }
    n.into_iter().map(|v| v.try_normalize().unwrap_or(DVec3::Z)).collect()
}

fn pad4(buf: &mut Vec<u8>, byte: u8) {
    while buf.len() % 4 != 0 {
        buf.push(byte);
    }
}

/// The GLB bytes of a mesh (see the module docs).
pub fn glb_bytes(mesh: &Mesh, texture_png: Option<&[u8]>) -> Result<Vec<u8>> {
    if let Some(png) = texture_png {
        if !png.starts_with(b"\x89PNG\r\n\x1a\n") {
            return Err(Error::Internal("write_glb: the texture is not PNG data".into()));
        }
    }
    let uv = mesh.has_uvs();
    let normals = vertex_normals(mesh);
    // Split corners into glTF vertices: one per distinct (position, uv) pair.
    let mut vertex_of: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.positions.len() * 2);
    let mut corners: Vec<(u32, u32)> = Vec::new();
    let mut indices: Vec<u32> = Vec::with_capacity(mesh.triangles.len() * 3);
    for (f, t) in mesh.triangles.iter().enumerate() {
        for c in 0..3 {
            let key = (t[c], if uv { mesh.uv_triangles[f][c] } else { 0 });
            let id = *vertex_of.entry(key).or_insert_with(|| {
                corners.push(key);
                (corners.len() - 1) as u32
            });
            indices.push(id);
        }
    }
    let n = corners.len();
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut attributes = serde_json::Map::new();

    // POSITION
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    let start = bin.len();
    for &(p, _) in &corners {
        let q = mesh.positions[p as usize];
        let v = [q.x as f32, q.y as f32, q.z as f32];
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
            bin.extend_from_slice(&v[k].to_le_bytes());
        }
    }
    views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start, "target": 34962}));
    accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": n, "type": "VEC3",
        "min": lo, "max": hi}));
    attributes.insert("POSITION".into(), json!(accessors.len() - 1));

    // NORMAL
    let start = bin.len();
    for &(p, _) in &corners {
        let q = normals[p as usize];
        for x in [q.x as f32, q.y as f32, q.z as f32] {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start, "target": 34962}));
    accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": n, "type": "VEC3"}));
    attributes.insert("NORMAL".into(), json!(accessors.len() - 1));

    // TEXCOORD_0 (v flipped to glTF's downward t)
    if uv {
        let start = bin.len();
        for &(_, t) in &corners {
            let q = mesh.uvs[t as usize];
            bin.extend_from_slice(&(q.x as f32).to_le_bytes());
            bin.extend_from_slice(&((1.0 - q.y) as f32).to_le_bytes());
        }
        views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start, "target": 34962}));
        accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5126, "count": n, "type": "VEC2"}));
        attributes.insert("TEXCOORD_0".into(), json!(accessors.len() - 1));
    }

    // indices
    let start = bin.len();
    for i in &indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start, "target": 34963}));
    accessors.push(json!({"bufferView": views.len() - 1, "componentType": 5125, "count": indices.len(), "type": "SCALAR"}));
    let index_accessor = accessors.len() - 1;

    let mut root = json!({
        "asset": {"version": "2.0", "generator": concat!("surftex ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": attributes, "indices": index_accessor, "material": 0, "mode": 4}]}],
        "materials": [{
            "name": "surftex",
            "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "doubleSided": false
        }],
    });
    if let (Some(png), true) = (texture_png, uv) {
        pad4(&mut bin, 0);
        let start = bin.len();
        bin.extend_from_slice(png);
        views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": png.len()}));
        root["images"] = json!([{"bufferView": views.len() - 1, "mimeType": "image/png"}]);
        // 9729 LINEAR, 9987 LINEAR_MIPMAP_LINEAR, 33071 CLAMP_TO_EDGE.
        root["samplers"] = json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}]);
        root["textures"] = json!([{"source": 0, "sampler": 0}]);
        root["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0, "texCoord": 0});
    }
    pad4(&mut bin, 0);
    root["bufferViews"] = json!(views);
    root["accessors"] = json!(accessors);
    root["buffers"] = json!([{"byteLength": bin.len()}]);

    let mut json_bytes = serde_json::to_vec(&root).map_err(|e| Error::Internal(format!("glTF JSON: {e}")))?;
    pad4(&mut json_bytes, b' ');
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    if total > u32::MAX as usize {
        return Err(Error::Internal("mesh too large for a GLB file (4 GiB)".into()));
    }
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}
