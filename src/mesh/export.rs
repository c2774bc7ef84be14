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
//! The JSON chunk is built with the `gltf` crate's typed document (`gltf::json`) and framed by
//! its GLB writer, so every field name, enum code and chunk rule is the crate's.
//!
//! glTF has one index per vertex, so a GLB vertex is a distinct (position, uv) corner pair; the
//! welded positions come back together when the GLB is loaded (exact f32 copies weld).

use super::Mesh;
use crate::error::{Error, Result};
use glam::DVec3;
use gltf::json;
use json::accessor::{ComponentType, Type as AccessorType};
use json::mesh::Semantic;
use json::validation::{Checked::Valid, USize64};
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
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

fn pad4(buf: &mut Vec<u8>) {
    while buf.len() % 4 != 0 {
        buf.push(0);
    }
}

/// Append `bytes` to the BIN chunk as a new buffer view (4-byte aligned) and return its index.
fn push_view(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    bytes: &[u8],
    target: Option<json::buffer::Target>,
) -> json::Index<json::buffer::View> {
    pad4(bin);
    let start = bin.len();
    bin.extend_from_slice(bytes);
    root.push(json::buffer::View {
        buffer: json::Index::new(0),
        byte_length: USize64::from(bytes.len()),
        byte_offset: Some(USize64::from(start)),
        byte_stride: None,
        name: None,
        target: target.map(Valid),
        extensions: None,
        extras: Default::default(),
    })
}

/// A tightly packed accessor over a whole buffer view.
fn push_accessor(
    root: &mut json::Root,
    view: json::Index<json::buffer::View>,
    component: ComponentType,
    type_: AccessorType,
    count: usize,
    bounds: Option<([f32; 3], [f32; 3])>,
) -> json::Index<json::Accessor> {
    root.push(json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        type_: Valid(type_),
        min: bounds.map(|(lo, _)| json::Value::from(lo.to_vec())),
        max: bounds.map(|(_, hi)| json::Value::from(hi.to_vec())),
        name: None,
        normalized: false,
        sparse: None,
        extensions: None,
        extras: Default::default(),
    })
}

/// The GLB bytes of a mesh (see the module docs).
pub fn glb_bytes(mesh: &Mesh, texture_png: Option<&[u8]>) -> Result<Vec<u8>> {
    if let Some(png) = texture_png {
        if crate::sniff::magic(png, png.len() as u64) != crate::sniff::Magic::Png {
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
    let mut root = json::Root {
        asset: json::Asset { generator: Some(concat!("surftex ", env!("CARGO_PKG_VERSION")).into()), ..Default::default() },
        ..Default::default()
    };
    let mut bin: Vec<u8> = Vec::new();
    let mut attributes = BTreeMap::new();
    let vertex_data = Some(json::buffer::Target::ArrayBuffer);

    // POSITION, with the bounds the specification requires.
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    let mut bytes = Vec::with_capacity(n * 12);
    for &(p, _) in &corners {
        let q = mesh.positions[p as usize];
        let v = [q.x as f32, q.y as f32, q.z as f32];
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
            bytes.extend_from_slice(&v[k].to_le_bytes());
        }
    }
    let view = push_view(&mut root, &mut bin, &bytes, vertex_data);
    let a = push_accessor(&mut root, view, ComponentType::F32, AccessorType::Vec3, n, Some((lo, hi)));
    attributes.insert(Valid(Semantic::Positions), a);

    // NORMAL
    bytes.clear();
    for &(p, _) in &corners {
        let q = normals[p as usize];
        for x in [q.x as f32, q.y as f32, q.z as f32] {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    let view = push_view(&mut root, &mut bin, &bytes, vertex_data);
    let a = push_accessor(&mut root, view, ComponentType::F32, AccessorType::Vec3, n, None);
    attributes.insert(Valid(Semantic::Normals), a);

    // TEXCOORD_0 (v flipped to glTF's downward t)
    if uv {
        bytes.clear();
        for &(_, t) in &corners {
            let q = mesh.uvs[t as usize];
            bytes.extend_from_slice(&(q.x as f32).to_le_bytes());
            bytes.extend_from_slice(&((1.0 - q.y) as f32).to_le_bytes());
        }
        let view = push_view(&mut root, &mut bin, &bytes, vertex_data);
        let a = push_accessor(&mut root, view, ComponentType::F32, AccessorType::Vec2, n, None);
        attributes.insert(Valid(Semantic::TexCoords(0)), a);
    }

    // indices
    let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let view = push_view(&mut root, &mut bin, &bytes, Some(json::buffer::Target::ElementArrayBuffer));
    let index_accessor = push_accessor(&mut root, view, ComponentType::U32, AccessorType::Scalar, indices.len(), None);

    // The material: white, non-metallic, fully rough; the texture (with UVs only) as its base
    // colour, sampled with trilinear mipmapping and clamped to the edge.
    let mut pbr = json::material::PbrMetallicRoughness {
        base_color_factor: json::material::PbrBaseColorFactor([1.0; 4]),
        metallic_factor: json::material::StrengthFactor(0.0),
        roughness_factor: json::material::StrengthFactor(1.0),
        ..Default::default()
    };
    if let (Some(png), true) = (texture_png, uv) {
        let view = push_view(&mut root, &mut bin, png, None);
        let source = root.push(json::Image {
            buffer_view: Some(view),
            mime_type: Some(json::image::MimeType("image/png".into())),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        let sampler = root.push(json::texture::Sampler {
            mag_filter: Some(Valid(json::texture::MagFilter::Linear)),
            min_filter: Some(Valid(json::texture::MinFilter::LinearMipmapLinear)),
            wrap_s: Valid(json::texture::WrappingMode::ClampToEdge),
            wrap_t: Valid(json::texture::WrappingMode::ClampToEdge),
            ..Default::default()
        });
        let texture = root.push(json::Texture { source, sampler: Some(sampler), name: None, extensions: None, extras: Default::default() });
        pbr.base_color_texture =
            Some(json::texture::Info { index: texture, tex_coord: 0, extensions: None, extras: Default::default() });
    }
    let material = root.push(json::Material {
        name: Some("surftex".into()),
        pbr_metallic_roughness: pbr,
        double_sided: false,
        ..Default::default()
    });
    let gltf_mesh = root.push(json::Mesh {
        primitives: vec![json::mesh::Primitive {
            attributes,
            indices: Some(index_accessor),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
            extensions: None,
            extras: Default::default(),
        }],
        name: None,
        weights: None,
        extensions: None,
        extras: Default::default(),
    });
    let node = root.push(json::Node { mesh: Some(gltf_mesh), ..Default::default() });
    let scene = root.push(json::Scene { nodes: vec![node], name: None, extensions: None, extras: Default::default() });
    root.scene = Some(scene);
    pad4(&mut bin);
    root.push(json::Buffer { byte_length: USize64::from(bin.len()), name: None, uri: None, extensions: None, extras: Default::default() });

    let json_bytes = json::serialize::to_vec(&root).map_err(|e| Error::Internal(format!("glTF JSON: {e}")))?;
    // Header, the JSON chunk padded to 4 bytes and the BIN chunk (already a multiple of 4).
    let total = 12 + 8 + json_bytes.len().next_multiple_of(4) + 8 + bin.len();
    if total > u32::MAX as usize {
        return Err(Error::Internal("mesh too large for a GLB file (4 GiB)".into()));
    }
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header { magic: *b"glTF", version: 2, length: total as u32 },
        json: Cow::Owned(json_bytes),
        bin: Some(Cow::Owned(bin)),
    };
    glb.to_vec().map_err(|e| Error::Internal(format!("GLB: {e}")))
}
