//! glTF 2.0 input (`.gltf` with its buffers, or `.glb`) through the `gltf` crate. The one glTF
//! reader: `unwrap`/`precompute` take the triangle soup ([`parse`]), `render` also takes the
//! vertex normals and the base-colour material ([`read`]).
//!
//! Every triangle primitive (triangles, strips, fans) of every mesh instanced by the default
//! scene (else the first scene; else every mesh, untransformed) is read with its node's world
//! transform applied, so the mesh lands where a viewer shows it. A transform that mirrors
//! (negative determinant) flips the winding back. Points and lines are skipped. TEXCOORD_0 is
//! kept per corner with v flipped to the OBJ convention (`v = 1 − t`) when every primitive has
//! it.
//!
//! Untrusted input: the JSON is validated before any use, every accessor read is checked
//! against its buffer view and buffer first (the crate's readers assert or index out of
//! bounds otherwise), the node walk is bounded in depth and instances, and the flattened mesh
//! is bounded in faces and vertices ([`crate::limits`]). A primitive whose POSITION or indices
//! cannot be read is an error, never skipped or read as a non-indexed mesh.

use super::weld::RawMesh;
use crate::error::{Error, Result};
use crate::limits::Limits;
use ::gltf::mesh::Mode;
use ::gltf::texture::WrappingMode;
use glam::{DMat3, DMat4, DVec2, DVec3};
use std::path::Path;

/// Nodes visited at most while walking the scene graph, whatever the limits: a guard against
/// shared subtrees in invalid files, which would otherwise be walked exponentially often.
const MAX_NODE_VISITS: usize = 1 << 20;

/// The base-colour material of the first textured primitive (else the first primitive's factor).
#[derive(Clone, Debug)]
pub struct BaseColour {
    /// The decoded base-colour image (8-bit RGBA, row 0 at the top), if the material has one.
    pub image: Option<image::RgbaImage>,
    /// The base-colour factor (linear RGBA).
    pub factor: [f32; 4],
    /// The texture's sampler wrapping along s and t (repeat when there is none).
    pub wrap: [WrappingMode; 2],
}

impl Default for BaseColour {
    fn default() -> Self {
        BaseColour { image: None, factor: [1.0; 4], wrap: [WrappingMode::Repeat; 2] }
    }
}

/// What [`read`] returns: the triangle soup, per-vertex world normals where every primitive
/// has NORMAL, the base colour (when asked), and remarks for the user.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub raw: RawMesh,
    /// One per `raw.positions` (world space, unit or zero), when every primitive has NORMAL.
    pub normals: Option<Vec<DVec3>>,
    pub base_colour: BaseColour,
    pub notes: Vec<String>,
}

/// Parse glTF JSON or GLB bytes into a triangle soup, within the limits the environment sets.
/// External buffers are resolved relative to `base` (the file's directory); with `None`, only
/// embedded and data-URI buffers can be read.
pub fn parse(bytes: &[u8], path: &Path, base: Option<&Path>) -> Result<RawMesh> {
    read(bytes, path, base, &Limits::from_env()?, false).map(|s| s.raw)
}

/// Parse glTF JSON or GLB bytes: the soup, normals, and with `material` the base colour (its
/// image decoded within the pixel limit).
pub fn read(bytes: &[u8], path: &Path, base: Option<&Path>, limits: &Limits, material: bool) -> Result<Scene> {
    let bad = |e: &dyn std::fmt::Display| Error::input(path, format!("not a readable glTF file: {e}"));
    let gltf = ::gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| bad(&e))?;
    validate(gltf.document.as_json()).map_err(|e| bad(&e))?;
    let document = gltf.document;
    let buffers = ::gltf::import_buffers(&document, base, gltf.blob).map_err(|e| bad(&e))?;
    for (i, (json, data)) in document.buffers().zip(&buffers).enumerate() {
        if data.0.len() < json.length() {
            return Err(bad(&format!("buffer {i} holds {} bytes, less than its byteLength {}", data.0.len(), json.length())));
        }
    }

    let mut instances: Vec<(usize, DMat4)> = Vec::new();
    let scene = document.default_scene().or_else(|| document.scenes().next());
    match scene {
        Some(scene) => {
            let mut stack: Vec<(::gltf::Node, DMat4, u64)> =
                scene.nodes().map(|n| (n, DMat4::IDENTITY, 1)).collect();
            stack.reverse();
            let mut visits = 0usize;
            while let Some((node, parent, depth)) = stack.pop() {
                visits += 1;
                if depth > limits.node_depth {
                    return Err(Limits::NODE_DEPTH.exceeded(path, "scene graph depth (a cycle, or too deep)", depth, limits.node_depth));
                }
                if visits > MAX_NODE_VISITS {
                    return Err(Error::input(path, format!("the scene graph visits more than {MAX_NODE_VISITS} nodes (shared subtrees)")));
                }
                let m = node.transform().matrix();
                let local = DMat4::from_cols_array_2d(&m.map(|c| c.map(|x| x as f64)));
                let world = parent * local;
                if let Some(mesh) = node.mesh() {
                    instances.push((mesh.index(), world));
                    if instances.len() as u64 > limits.instances {
                        return Err(Limits::INSTANCES.exceeded(path, "mesh instances after flattening the scene graph", instances.len() as u64, limits.instances));
                    }
                }
                let children: Vec<_> = node.children().collect();
                for child in children.into_iter().rev() {
                    stack.push((child, world, depth + 1));
                }
            }
        }
        None => instances.extend(document.meshes().map(|m| (m.index(), DMat4::IDENTITY))),
    }

    let meshes: Vec<_> = document.meshes().collect();
    let mut out = Scene::default();
    let raw = &mut out.raw;
    let mut normals: Vec<DVec3> = Vec::new();
    let mut without_normals = 0usize;
    let mut texture: Option<usize> = None;
    let mut factor_set = false;
    let mut primitives = 0usize;
    let mut without_uv = 0usize;
    for (mesh_index, world) in instances {
        let mirror = world.determinant() < 0.0;
        let normal_m = DMat3::from_mat4(world).inverse().transpose();
        for prim in meshes[mesh_index].primitives() {
            let mode = prim.mode();
            if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                continue;
            }
            let at = |m: String| Error::input(path, format!("mesh {mesh_index}: {m}"));
            check_accessor_types(&prim).map_err(at)?;
            let accessors = [
                prim.get(&::gltf::Semantic::Positions),
                prim.indices(),
                prim.get(&::gltf::Semantic::TexCoords(0)),
                prim.get(&::gltf::Semantic::Normals),
            ];
            for a in accessors.iter().flatten() {
                check_accessor_bounds(a, &buffers).map_err(at)?;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            if prim.get(&::gltf::Semantic::Positions).is_none() {
                return Err(at("a triangle primitive has no POSITION".into()));
            }
            let pos = reader.read_positions().ok_or_else(|| at("POSITION accessor cannot be read".into()))?;
            let local: Vec<DVec3> = pos.map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
            let n = local.len() as u32;
            let indices: Vec<u32> = match prim.indices() {
                Some(_) => reader.read_indices().ok_or_else(|| at("indices accessor cannot be read".into()))?.into_u32().collect(),
                None => (0..n).collect(),
            };
            if let Some(&bad_index) = indices.iter().find(|&&i| i >= n) {
                return Err(at(format!("index {bad_index} out of range ({n} vertices)")));
            }
            let tris = assemble(mode, &indices);
            if tris.is_empty() {
                continue;
            }
            let faces = (raw.triangles.len() + tris.len()) as u64;
            if faces > limits.faces {
                return Err(Limits::FACES.exceeded(path, "triangles after flattening the scene graph", faces, limits.faces));
            }
            let vertices = (raw.positions.len() + local.len()) as u64;
            if vertices > limits.vertices {
                return Err(Limits::VERTICES.exceeded(path, "vertices after flattening the scene graph", vertices, limits.vertices));
            }
            primitives += 1;
            let base = raw.positions.len() as u32;
            raw.positions.extend(local.iter().map(|&p| world.transform_point3(p)));
            match reader.read_normals() {
                Some(ns) if prim.get(&::gltf::Semantic::Normals).is_some_and(|a| a.count() == local.len()) => {
                    normals.extend(ns.map(|v| (normal_m * DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64)).normalize_or_zero()));
                }
                _ => {
                    without_normals += 1;
                    normals.extend(std::iter::repeat_n(DVec3::ZERO, local.len()));
                }
            }
            let uv: Option<Vec<DVec2>> = reader
                .read_tex_coords(0)
                .map(|t| t.into_f32().map(|t| DVec2::new(t[0] as f64, 1.0 - t[1] as f64)).collect());
            let uv = uv.filter(|uv| uv.len() == local.len());
            if uv.is_none() {
                without_uv += 1;
            }
            let uv_base = raw.uvs.len() as u32;
            if let Some(uv) = &uv {
                raw.uvs.extend_from_slice(uv);
            }
            for t in tris {
                let t = if mirror { [t[0], t[2], t[1]] } else { t };
                raw.triangles.push(t.map(|i| base + i));
                if uv.is_some() {
                    raw.uv_triangles.push(t.map(|i| uv_base + i));
                }
            }
            if material {
                let pbr = prim.material().pbr_metallic_roughness();
                let f = pbr.base_color_factor();
                match pbr.base_color_texture() {
                    Some(info) => {
                        if info.tex_coord() != 0 {
                            out.notes.push(format!("base-colour texture uses TEXCOORD_{}; sampling TEXCOORD_0", info.tex_coord()));
                        }
                        let idx = info.texture().source().index();
                        match texture {
                            None => {
                                texture = Some(idx);
                                let sampler = info.texture().sampler();
                                out.base_colour.wrap = [sampler.wrap_s(), sampler.wrap_t()];
                                out.base_colour.factor = f;
                            }
                            Some(t) if t != idx => {
                                out.notes.push(format!("primitives use different base-colour images; rendering all with image {t}"))
                            }
                            _ => {}
                        }
                    }
                    None if texture.is_none() && !factor_set => out.base_colour.factor = f,
                    None => {}
                }
                factor_set = true;
            }
        }
    }
    if primitives == 0 {
        return Err(Error::input(path, "no triangle primitives in the scene"));
    }
    if without_normals == 0 {
        out.normals = Some(normals);
    }
    let raw = &mut out.raw;
    if without_uv > 0 {
        if without_uv < primitives {
            raw.uv_note = Some(format!(
                "{without_uv} of {primitives} primitives have no TEXCOORD_0; UVs discarded"
            ));
        }
        raw.uvs.clear();
        raw.uv_triangles.clear();
    }
    if let Some(t) = texture {
        let img = document.images().nth(t).ok_or_else(|| Error::input(path, "base-colour texture image missing"))?;
        let encoded = image_bytes(&img, base, &buffers, limits).map_err(|m| Error::input(path, format!("base-colour image {t}: {m}")))?;
        let decoded = crate::bounded_image::decode_bytes(&encoded, path, limits)?;
        out.base_colour.image = Some(decoded.to_rgba8());
    }
    Ok(out)
}

/// The encoded bytes of an image: a buffer view's slice, a data URI, or a file beside the glTF.
fn image_bytes(
    img: &::gltf::Image,
    base: Option<&Path>,
    buffers: &[::gltf::buffer::Data],
    limits: &Limits,
) -> std::result::Result<Vec<u8>, String> {
    match img.source() {
        ::gltf::image::Source::View { view, .. } => {
            let data = buffers.get(view.buffer().index()).ok_or("its buffer is missing")?;
            let end = view.offset().checked_add(view.length()).ok_or("bufferView out of range")?;
            data.0.get(view.offset()..end).map(<[u8]>::to_vec).ok_or_else(|| "bufferView out of its buffer's range".into())
        }
        ::gltf::image::Source::Uri { uri, .. } => {
            if let Some(rest) = uri.strip_prefix("data:") {
                let (_, b64) = rest.split_once(";base64,").ok_or("data URI is not base64")?;
                base64::decode(b64).map_err(|e| format!("bad base64 in data URI: {e}"))
            } else {
                let dir = base.ok_or("external image with no base directory")?;
                if uri.contains("://") {
                    return Err(format!("unsupported image URI {uri}"));
                }
                let file = dir.join(uri);
                crate::bounded_image::read_bounded(&file, limits).map_err(|e| e.to_string())
            }
        }
    }
}

/// Check that `a`'s bytes lie inside its buffer view and the view inside its buffer, with a
/// stride the crate's readers accept, so that reading cannot assert or slice out of bounds.
fn check_accessor_bounds(a: &::gltf::Accessor, buffers: &[::gltf::buffer::Data]) -> std::result::Result<(), String> {
    let i = a.index();
    let view = a.view().ok_or_else(|| format!("accessor {i} has no bufferView"))?;
    let data = buffers.get(view.buffer().index()).ok_or_else(|| format!("accessor {i}: buffer missing"))?;
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|e| e > data.0.len()) {
        return Err(format!("bufferView {} (offset {}, length {}) exceeds its buffer of {} bytes", view.index(), view.offset(), view.length(), data.0.len()));
    }
    let size = a.size();
    let component = a.data_type().size();
    let stride = view.stride().unwrap_or(size);
    if stride < size || stride % component != 0 {
        return Err(format!("accessor {i}: byteStride {stride} does not fit its {size}-byte elements"));
    }
    let need = (a.count() as u64 - 1)
        .checked_mul(stride as u64)
        .and_then(|x| x.checked_add(size as u64))
        .and_then(|x| x.checked_add(a.offset() as u64));
    if need.is_none_or(|n| n > view.length() as u64) {
        return Err(format!("accessor {i}: {} elements do not fit bufferView {} ({} bytes)", a.count(), view.index(), view.length()));
    }
    Ok(())
}

/// Triangles of one primitive from its index list, per the glTF primitive mode.
fn assemble(mode: Mode, ix: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => ix.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        // Strips alternate winding: odd triangles swap their first two corners.
        Mode::TriangleStrip => (2..ix.len())
            .map(|i| if i % 2 == 0 { [ix[i - 2], ix[i - 1], ix[i]] } else { [ix[i - 1], ix[i - 2], ix[i]] })
            .collect(),
        Mode::TriangleFan => (2..ix.len()).map(|i| [ix[0], ix[i - 1], ix[i]]).collect(),
        _ => Vec::new(),
    }
}

/// The gltf crate's validation, run here because its own indexes a primitive's POSITION
/// accessor before checking that it exists (a panic on such files, found by fuzzing).
fn validate(root: &::gltf::json::Root) -> std::result::Result<(), String> {
    use ::gltf::json::validation::{Checked, Validate};
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, accessor) in &prim.attributes {
                if accessor.value() >= root.accessors.len() {
                    let name = match semantic {
                        Checked::Valid(s) => s.to_string(),
                        Checked::Invalid => "?".into(),
                    };
                    return Err(format!("meshes[{m}].primitives[{p}].attributes[{name}]: no such accessor"));
                }
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(root, ::gltf::json::Path::new, &mut |path, error| errors.push(format!("{}: {error}", path())));
    match errors.first() {
        None => Ok(()),
        Some(first) if errors.len() == 1 => Err(format!("invalid: {first}")),
        Some(first) => Err(format!("invalid: {first} (and {} more problems)", errors.len() - 1)),
    }
}

/// The gltf crate's readers assume the component types the spec allows (and hit
/// `unreachable!` otherwise, found by fuzzing): check them first.
fn check_accessor_types(prim: &::gltf::Primitive) -> std::result::Result<(), String> {
    use ::gltf::accessor::{DataType, Dimensions};
    use ::gltf::Semantic;
    let accessors = [prim.get(&Semantic::Positions), prim.indices(), prim.get(&Semantic::TexCoords(0)), prim.get(&Semantic::Normals)];
    for a in accessors.iter().flatten() {
        if a.sparse().is_some() {
            return Err(format!("accessor {} is sparse (not supported for positions, indices, normals or texcoords)", a.index()));
        }
        if a.count() == 0 {
            return Err(format!("accessor {} is empty", a.index()));
        }
        if let Some(stride) = a.view().and_then(|v| v.stride()) {
            if stride < a.size() {
                return Err(format!("accessor {}: byteStride {stride} is below its element size {}", a.index(), a.size()));
            }
        }
    }
    if let Some(a) = prim.get(&Semantic::Positions) {
        if a.data_type() != DataType::F32 || a.dimensions() != Dimensions::Vec3 {
            return Err("POSITION must be a float VEC3 accessor".into());
        }
    }
    if let Some(a) = prim.indices() {
        if !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32) || a.dimensions() != Dimensions::Scalar {
            return Err("indices must be an unsigned integer SCALAR accessor".into());
        }
    }
    if let Some(a) = prim.get(&Semantic::Normals) {
        if a.data_type() != DataType::F32 || a.dimensions() != Dimensions::Vec3 {
            return Err("NORMAL must be a float VEC3 accessor".into());
        }
    }
    if let Some(a) = prim.get(&Semantic::TexCoords(0)) {
        if !matches!(a.data_type(), DataType::F32 | DataType::U8 | DataType::U16) || a.dimensions() != Dimensions::Vec2 {
            return Err("TEXCOORD_0 must be a float, unsigned byte or unsigned short VEC2 accessor".into());
        }
    }
    Ok(())
}
