//! The mesh model shared by every stage: welded f64 positions, triangles, an optional UV layout
//! with its own (seamed) indexing, and the welded topology that precompute walks.
//!
//! Loaders (`obj`, `gltf`) produce a [`Mesh`] already cleaned by [`weld::clean`]: positions
//! welded, degenerate faces and unreferenced vertices dropped (see that module for the rule).

pub mod export;
pub mod gltf;
pub mod obj;
pub mod raster;
pub mod disjoint;
pub mod topology;
pub mod weld;

pub use topology::{EdgeLink, Topology};
pub use weld::{LoadReport, RawMesh};

use crate::error::{Error, Result};
use glam::{DVec2, DVec3};
use std::path::Path;

/// Input formats the loaders read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Obj,
    Gltf,
}

impl Format {
    /// From the extension (`.obj`, `.gltf`, `.glb`, any case); otherwise sniffed from the bytes
    /// (GLB magic or a JSON object means glTF, anything else is tried as OBJ).
    pub fn detect(path: &Path, bytes: &[u8]) -> Format {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("obj") => Format::Obj,
            Some("gltf") | Some("glb") => Format::Gltf,
            _ => {
                let head = bytes.iter().copied().find(|b| !b.is_ascii_whitespace());
                if crate::sniff::magic(bytes, bytes.len() as u64) == crate::sniff::Magic::Glb || head == Some(b'{') {
                    Format::Gltf
                } else {
                    Format::Obj
                }
            }
        }
    }
}

/// Load and clean a mesh file (OBJ, glTF or GLB). See [`load_with_report`].
pub fn load(path: &Path) -> Result<Mesh> {
    load_with_report(path).map(|(m, _)| m)
}

/// Load a mesh file and clean it ([`weld::clean`]); the report says what cleaning did.
/// Every failure is an [`Error::input`] naming `path`.
pub fn load_with_report(path: &Path) -> Result<(Mesh, LoadReport)> {
    let bytes = std::fs::read(path).map_err(|e| Error::input(path, format!("cannot read mesh: {e}")))?;
    let base = path.parent().map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p });
    parse_bytes(&bytes, path, Format::detect(path, &bytes), base)
}

/// Parse and clean mesh bytes of a known format. `base` resolves a `.gltf`'s external buffers.
pub fn parse_bytes(bytes: &[u8], path: &Path, format: Format, base: Option<&Path>) -> Result<(Mesh, LoadReport)> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::input(path, "empty mesh: the file is empty"));
    }
    // The parsers are third-party code fed untrusted bytes: a panic inside one is a malformed
    // file to us, reported as such rather than as an internal error.
    let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match format {
        Format::Obj => obj::parse(bytes, path),
        Format::Gltf => gltf::parse(bytes, path, base),
    }));
    let raw = match parsed {
        Ok(r) => r?,
        Err(_) => return Err(Error::input(path, "malformed mesh file (the parser gave up)")),
    };
    // Limits before any per-face work (glTF checks them while flattening already).
    let limits = crate::limits::Limits::from_env()?;
    let (faces, vertices) = (raw.triangles.len() as u64, raw.positions.len() as u64);
    if faces > limits.faces {
        return Err(crate::limits::Limits::FACES.exceeded(path, "triangles", faces, limits.faces));
    }
    if vertices > limits.vertices {
        return Err(crate::limits::Limits::VERTICES.exceeded(path, "vertices", vertices, limits.vertices));
    }
    weld::clean(raw, path)
}

/// A triangle mesh. Positions are welded: two corners at the same point share one index, even
/// across UV seams, so that adjacency follows the surface, not the UV layout.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Welded vertex positions.
    pub positions: Vec<DVec3>,
    /// Triangles as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// UV coordinates (v up, [0,1]² for a packed atlas); empty when the mesh has none.
    pub uvs: Vec<DVec2>,
    /// Per-triangle indices into `uvs`, corner for corner with `triangles`; empty or
    /// `triangles.len()` long.
    pub uv_triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn has_uvs(&self) -> bool {
        !self.uv_triangles.is_empty() && self.uv_triangles.len() == self.triangles.len()
    }

    /// Corner positions of triangle `f`.
    pub fn corners(&self, f: usize) -> [DVec3; 3] {
        let t = self.triangles[f];
        [self.positions[t[0] as usize], self.positions[t[1] as usize], self.positions[t[2] as usize]]
    }

    /// Corner UVs of triangle `f` (panics if the mesh has none).
    pub fn uv_corners(&self, f: usize) -> [DVec2; 3] {
        let t = self.uv_triangles[f];
        [self.uvs[t[0] as usize], self.uvs[t[1] as usize], self.uvs[t[2] as usize]]
    }

    /// Unnormalized face normal (twice the area in length).
    pub fn face_normal_raw(&self, f: usize) -> DVec3 {
        let [a, b, c] = self.corners(f);
        (b - a).cross(c - a)
    }

    pub fn face_area(&self, f: usize) -> f64 {
        0.5 * self.face_normal_raw(f).length()
    }

    /// Axis-aligned bounds (min, max); `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))))
    }

    /// The welded topology (edge adjacency, boundary loops, non-manifold edges).
    pub fn topology(&self) -> Topology {
        Topology::build(self.positions.len(), &self.triangles)
    }
}
