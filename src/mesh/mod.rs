//! The mesh model shared by every stage: welded f64 positions, triangles, an optional UV layout
//! with its own (seamed) indexing, and the welded topology that precompute walks.
//!
//! Loaders (`obj`, `gltf`) produce a [`Mesh`] already cleaned by [`weld::clean`]: positions
//! welded, degenerate faces and unreferenced vertices dropped (see that module for the rule).

pub mod topology;

pub use topology::{EdgeLink, Topology};

use glam::{DVec2, DVec3};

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
