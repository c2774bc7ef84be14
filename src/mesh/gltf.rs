//! glTF 2.0 input (`.gltf` with its buffers, or `.glb`) through the `gltf` crate.
//!
//! Every triangle primitive (triangles, strips, fans) of every mesh instanced by the default
//! scene (else the first scene; else every mesh, untransformed) is read with its node's world
//! transform applied, so the mesh lands where a viewer shows it. A transform that mirrors
//! (negative determinant) flips the winding back. Points and lines are skipped. TEXCOORD_0 is
//! kept per corner with v flipped to the OBJ convention (`v = 1 − t`) when every primitive has
//! it. Images are not decoded.

use super::weld::RawMesh;
use crate::error::{Error, Result};
use ::gltf::mesh::Mode;
use glam::{DMat4, DVec2, DVec3};
use std::path::Path;

/// Nodes visited at most while walking the scene graph: a guard against cycles and shared
/// subtrees in invalid files, which would otherwise recurse without end.
const MAX_NODE_VISITS: usize = 1 << 20;
const MAX_DEPTH: usize = 512;

/// Parse glTF JSON or GLB bytes. External buffers are resolved relative to `base` (the file's
/// directory); with `None`, only embedded and data-URI buffers can be read.
pub fn parse(bytes: &[u8], path: &Path, base: Option<&Path>) -> Result<RawMesh> {
    let bad = |e: &dyn std::fmt::Display| Error::input(path, format!("not a readable glTF file: {e}"));
    let gltf = ::gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| bad(&e))?;
    validate(gltf.document.as_json()).map_err(|e| bad(&e))?;
    let document = gltf.document;
    let buffers = ::gltf::import_buffers(&document, base, gltf.blob).map_err(|e| bad(&e))?;

    let mut instances: Vec<(usize, DMat4)> = Vec::new();
    let scene = document.default_scene().or_else(|| document.scenes().next());
    match scene {
        Some(scene) => {
            let mut stack: Vec<(::gltf::Node, DMat4, usize)> =
                scene.nodes().map(|n| (n, DMat4::IDENTITY, 0)).collect();
            stack.reverse();
            let mut visits = 0usize;
            while let Some((node, parent, depth)) = stack.pop() {
                visits += 1;
                if visits > MAX_NODE_VISITS || depth > MAX_DEPTH {
                    return Err(Error::input(path, "the scene graph has a cycle or is too deep"));
                }
                let m = node.transform().matrix();
                let local = DMat4::from_cols_array_2d(&m.map(|c| c.map(|x| x as f64)));
                let world = parent * local;
                if let Some(mesh) = node.mesh() {
                    instances.push((mesh.index(), world));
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
    let mut raw = RawMesh::default();
    let mut primitives = 0usize;
    let mut without_uv = 0usize;
    for (mesh_index, world) in instances {
        let mirror = world.determinant() < 0.0;
        for prim in meshes[mesh_index].primitives() {
            let mode = prim.mode();
            if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                continue;
            }
            check_accessor_types(&prim).map_err(|m| Error::input(path, format!("mesh {mesh_index}: {m}")))?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(pos) = reader.read_positions() else { continue };
            let local: Vec<DVec3> = pos.map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
            let n = local.len() as u32;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(ix) => ix.into_u32().collect(),
                None => (0..n).collect(),
            };
            if let Some(&bad_index) = indices.iter().find(|&&i| i >= n) {
                return Err(Error::input(
                    path,
                    format!("mesh {mesh_index}: index {bad_index} out of range ({n} vertices)"),
                ));
            }
            let tris = assemble(mode, &indices);
            if tris.is_empty() {
                continue;
            }
            primitives += 1;
            let base = raw.positions.len() as u32;
            raw.positions.extend(local.iter().map(|&p| world.transform_point3(p)));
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
        }
    }
    if primitives == 0 {
        return Err(Error::input(path, "no triangle primitives in the scene"));
    }
    if without_uv > 0 {
        if without_uv < primitives {
            raw.uv_note = Some(format!(
                "{without_uv} of {primitives} primitives have no TEXCOORD_0; UVs discarded"
            ));
        }
        raw.uvs.clear();
        raw.uv_triangles.clear();
    }
    Ok(raw)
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
    let accessors = [prim.get(&Semantic::Positions), prim.indices(), prim.get(&Semantic::TexCoords(0))];
    for a in accessors.iter().flatten() {
        if a.sparse().is_some() {
            return Err(format!("accessor {} is sparse (not supported for positions, indices or texcoords)", a.index()));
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
    if let Some(a) = prim.get(&Semantic::TexCoords(0)) {
        if !matches!(a.data_type(), DataType::F32 | DataType::U8 | DataType::U16) || a.dimensions() != Dimensions::Vec2 {
            return Err("TEXCOORD_0 must be a float, unsigned byte or unsigned short VEC2 accessor".into());
        }
    }
    Ok(())
}
