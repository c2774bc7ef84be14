//! Cleaning a loaded triangle soup into a [`Mesh`]: refuse non-finite numbers, weld positions,
//! drop degenerate and zero-area faces, drop unreferenced vertices and UVs.
//!
//! **Weld rule.** Two vertices are merged when their three coordinates are *bitwise equal* as
//! f64 after mapping −0.0 to +0.0. No tolerance: the duplicates every real exporter writes (one
//! copy of a position per UV seam, normal seam, glTF primitive or OBJ group) are exact copies of
//! the same number, while a tolerance would fuse distinct nearby vertices (thin ears, fins,
//! folded-over flaps) and change the surface. Welding never looks at UVs: a seam splits UVs,
//! not positions, so adjacency follows the surface.
//!
//! **Dropped faces.** After welding, a face is *degenerate* when two of its corners are the same
//! vertex, and *zero-area* when `|(b−a)×(c−a)| ≤ 1e-12·L²` with `L` its longest edge, i.e. its
//! height is below 1e-12 of its longest edge (a scale-free test: collinear corners computed in
//! floating point rarely give an exact zero). Neither has a tangent plane or a UV footprint.
//! A *duplicate* face has the same three welded vertices in the same winding (any rotation) as
//! an earlier kept face; only the first is kept (copies add nothing to the surface, and
//! thousands of them made xatlas run for minutes). The opposite winding is another face (the
//! back of a two-sided sheet) and is kept.
//!
//! **Scale.** Coordinates are kept as they are (no normalisation): later stages work in the
//! input's own units, and every length they derive (texel size) is relative.

use super::Mesh;
use crate::error::{Error, Result};
use glam::{DVec2, DVec3};
use std::collections::HashMap;
use std::path::Path;

/// A triangle soup as a loader reads it, before cleaning. UVs, when present, have their own
/// indexing, corner for corner with `triangles`.
#[derive(Clone, Debug, Default)]
pub struct RawMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub uvs: Vec<DVec2>,
    pub uv_triangles: Vec<[u32; 3]>,
    /// Why UVs were discarded, if the input had some but not for every face.
    pub uv_note: Option<String>,
}

/// What cleaning did, for the user (stderr) and for `report.json`.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LoadReport {
    /// Vertices and faces as read (after triangulation).
    pub input_vertices: usize,
    pub input_faces: usize,
    /// Vertices merged into another by the weld rule.
    pub welded_vertices: usize,
    /// Faces dropped because two corners are one vertex (after welding).
    pub degenerate_faces: usize,
    /// Faces dropped because their area is zero (relative test, see the module docs).
    pub zero_area_faces: usize,
    /// Faces dropped because an earlier face has the same three vertices in the same winding.
    #[serde(default)]
    pub duplicate_faces: usize,
    /// Vertices no kept face refers to.
    pub unreferenced_vertices: usize,
    /// What is left.
    pub vertices: usize,
    pub faces: usize,
    /// Whether the mesh carries UVs.
    pub has_uvs: bool,
    /// Remarks worth a line on stderr (e.g. UVs discarded).
    pub notes: Vec<String>,
}

impl LoadReport {
    /// One human line summarizing the cleaning.
    pub fn summary(&self) -> String {
        format!(
            "{} vertices, {} faces ({} vertices welded, {} degenerate, {} zero-area and {} duplicate faces, {} unreferenced vertices dropped){}",
            self.vertices,
            self.faces,
            self.welded_vertices,
            self.degenerate_faces,
            self.zero_area_faces,
            self.duplicate_faces,
            self.unreferenced_vertices,
            if self.has_uvs { ", with UVs" } else { "" }
        )
    }
}

/// Relative area threshold of the zero-area test (see the module docs).
pub const ZERO_AREA_REL: f64 = 1e-12;

fn key(p: DVec3) -> [u64; 3] {
    // +0.0 folds −0.0 into +0.0; every other finite value keeps its bits.
    [(p.x + 0.0).to_bits(), (p.y + 0.0).to_bits(), (p.z + 0.0).to_bits()]
}

/// Clean a raw mesh into a [`Mesh`] (see the module docs for the rules). `path` names the input
/// in errors.
pub fn clean(raw: RawMesh, path: &Path) -> Result<(Mesh, LoadReport)> {
    let mut report = LoadReport {
        input_vertices: raw.positions.len(),
        input_faces: raw.triangles.len(),
        ..Default::default()
    };
    if let Some(note) = &raw.uv_note {
        report.notes.push(note.clone());
    }
    for (i, p) in raw.positions.iter().enumerate() {
        if !p.is_finite() {
            return Err(Error::input(
                path,
                format!("vertex {} has a non-finite coordinate ({}, {}, {})", i + 1, p.x, p.y, p.z),
            ));
        }
    }
    let mut has_uvs = !raw.uv_triangles.is_empty() && raw.uv_triangles.len() == raw.triangles.len();
    if has_uvs {
        if let Some(i) = raw.uvs.iter().position(|t| !t.is_finite()) {
            return Err(Error::input(path, format!("texture coordinate {} is not finite", i + 1)));
        }
    }
    let nv = raw.positions.len();
    for (f, t) in raw.triangles.iter().enumerate() {
        if t.iter().any(|&i| i as usize >= nv) {
            return Err(Error::input(path, format!("face {} refers to a missing vertex", f + 1)));
        }
    }
    if has_uvs {
        let nt = raw.uvs.len();
        if raw.uv_triangles.iter().any(|t| t.iter().any(|&i| i as usize >= nt)) {
            report.notes.push("texture coordinates refer to missing entries; UVs discarded".into());
            has_uvs = false;
        }
    }

    // Weld: first occurrence of each position is its representative (deterministic order).
    let mut first: HashMap<[u64; 3], u32> = HashMap::with_capacity(nv);
    let mut weld_to = Vec::with_capacity(nv);
    let mut welded_positions: Vec<DVec3> = Vec::with_capacity(nv);
    for p in &raw.positions {
        let id = *first.entry(key(*p)).or_insert_with(|| {
            welded_positions.push(*p + DVec3::ZERO);
            (welded_positions.len() - 1) as u32
        });
        weld_to.push(id);
    }
    report.welded_vertices = nv - welded_positions.len();

    // Faces.
    let mut triangles = Vec::with_capacity(raw.triangles.len());
    let mut uv_triangles = Vec::new();
    let mut seen: std::collections::HashSet<[u32; 3]> = std::collections::HashSet::with_capacity(raw.triangles.len());
    for (f, t) in raw.triangles.iter().enumerate() {
        let w = [weld_to[t[0] as usize], weld_to[t[1] as usize], weld_to[t[2] as usize]];
        if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] {
            report.degenerate_faces += 1;
            continue;
        }
        let [a, b, c] = w.map(|i| welded_positions[i as usize]);
        // Scaled by the longest edge first, so tiny (or huge) coordinates neither underflow
        // nor overflow the products.
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let rel = ((b - a) / longest).cross((c - a) / longest).length();
        if !(rel > ZERO_AREA_REL) {
            report.zero_area_faces += 1;
            continue;
        }
        // Rotated to start at the smallest index: the same key for every rotation of one
        // winding, another for the opposite winding.
        let r = (0..3).min_by_key(|&k| w[k]).unwrap_or(0);
        if !seen.insert([w[r], w[(r + 1) % 3], w[(r + 2) % 3]]) {
            report.duplicate_faces += 1;
            continue;
        }
        triangles.push(w);
        if has_uvs {
            uv_triangles.push(raw.uv_triangles[f]);
        }
    }
    if triangles.is_empty() {
        let why = if raw.triangles.is_empty() {
            "no triangles".to_string()
        } else {
            format!("no triangles left after dropping {} degenerate or zero-area faces", raw.triangles.len())
        };
        return Err(Error::input(path, format!("empty mesh: {why}")));
    }

    // Compact vertices and UVs in first-use order.
    let mut remap = vec![u32::MAX; welded_positions.len()];
    let mut positions = Vec::new();
    for t in triangles.iter_mut() {
        for i in t.iter_mut() {
            if remap[*i as usize] == u32::MAX {
                remap[*i as usize] = positions.len() as u32;
                positions.push(welded_positions[*i as usize]);
            }
            *i = remap[*i as usize];
        }
    }
    report.unreferenced_vertices = welded_positions.len() - positions.len();
    let mut uvs = Vec::new();
    if has_uvs {
        let mut uv_remap = vec![u32::MAX; raw.uvs.len()];
        for t in uv_triangles.iter_mut() {
            for i in t.iter_mut() {
                if uv_remap[*i as usize] == u32::MAX {
                    uv_remap[*i as usize] = uvs.len() as u32;
                    uvs.push(raw.uvs[*i as usize]);
                }
                *i = uv_remap[*i as usize];
            }
        }
    }
    report.vertices = positions.len();
    report.faces = triangles.len();
    report.has_uvs = has_uvs;
    Ok((Mesh { positions, triangles, uvs, uv_triangles }, report))
}
