//! Wavefront OBJ input through `tobj` (built with `use_f64`, so coordinates are parsed straight
//! to f64 and an OBJ written by [`super::export::write_obj`] reloads bit for bit).
//!
//! Polygons are triangulated by tobj (fan from the first corner). Every object and group is
//! read; materials (`mtllib`) are ignored and never opened. `vt` are kept per corner when every
//! face has them; otherwise the UVs are discarded with a note.

use super::weld::RawMesh;
use crate::error::{Error, Result};
use glam::{DVec2, DVec3};
use std::path::Path;

/// Parse OBJ text. `path` names the input in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mut reader = std::io::BufReader::new(bytes);
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &options, |_| {
        Ok((Vec::new(), Default::default()))
    })
    .map_err(|e| Error::input(path, format!("not a readable OBJ file: {e}")))?;

    let mut raw = RawMesh::default();
    let mut uv_faces_missing = 0usize;
    let mut uv_faces = 0usize;
    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 || m.indices.len() % 3 != 0 {
            return Err(Error::input(path, "malformed OBJ data (incomplete vertex or face)"));
        }
        let base = raw.positions.len() as u32;
        let count = (m.positions.len() / 3) as u32;
        raw.positions.extend(m.positions.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])));
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= count) {
                return Err(Error::input(
                    path,
                    format!("object '{}' has a face that refers to a missing vertex", model.name),
                ));
            }
            raw.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
        let faces = m.indices.len() / 3;
        let uv_ok = !m.texcoords.is_empty()
            && m.texcoords.len() % 2 == 0
            && m.texcoord_indices.len() == m.indices.len();
        if uv_ok {
            let uv_base = raw.uvs.len() as u32;
            let uv_count = (m.texcoords.len() / 2) as u32;
            if m.texcoord_indices.iter().any(|&i| i >= uv_count) {
                return Err(Error::input(
                    path,
                    format!("object '{}' has a face that refers to a missing texture coordinate", model.name),
                ));
            }
            raw.uvs.extend(m.texcoords.chunks_exact(2).map(|t| DVec2::new(t[0], t[1])));
            raw.uv_triangles.extend(
                m.texcoord_indices.chunks_exact(3).map(|t| [uv_base + t[0], uv_base + t[1], uv_base + t[2]]),
            );
            uv_faces += faces;
        } else {
            uv_faces_missing += faces;
        }
    }
    if uv_faces_missing > 0 {
        if uv_faces > 0 {
            raw.uv_note = Some(format!(
                "{uv_faces_missing} of {} faces have no texture coordinates; UVs discarded",
                uv_faces + uv_faces_missing
            ));
        }
        raw.uvs.clear();
        raw.uv_triangles.clear();
    }
    Ok(raw)
}
