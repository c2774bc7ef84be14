//! Tangent vector fields on the mesh's vertices, for `precompute --tangents smooth`, and the
//! measures `inspect` reports on any tables file (roughness, singular points).
//!
//! - [`connection`]: the discrete connection (per-vertex angle coordinates, transport angles);
//! - [`smooth`]: the smoothest unit field (Knöppel et al. 2013, n = 1), optionally pulled towards
//!   the least-curvature directions of [`curvature`];
//! - [`measure`]: roughness and singular points of the texel field stored in a tables file.
//!
//! The field lives on vertices as one angle per vertex in its angle coordinate; texel frames are
//! interpolated inside each face by [`VertexField::tangent_at`].

pub mod connection;
pub mod curvature;
pub mod measure;
pub mod smooth;

use crate::mesh::Mesh;
use connection::{wrap, Connection};
use glam::DVec3;
use std::f64::consts::TAU;

/// A unit tangent field given by one angle per vertex.
pub struct VertexField {
    pub conn: Connection,
    /// Field angle per vertex in the vertex's coordinate (NaN on unused vertices).
    pub angle: Vec<f64>,
    /// How the field was obtained (components, iterations, fallbacks), for the log and meta.
    pub report: serde_json::Value,
}

/// A face whose boundary the field winds around: its index (+1 source/sink/centre, −1 saddle, …).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Singularity {
    pub face: u32,
    pub index: i32,
    pub position: DVec3,
}

impl VertexField {
    /// Unit tangent in face `f`'s plane at barycentrics `bary`: the three vertex vectors are
    /// transported into the face plane (a rotation per corner, [`Connection::to_face`]) and blended
    /// by the barycentrics, then normalized. For n = 1 there is no symmetry to resolve (a line or
    /// cross field would first align each vector with a representative); the blend is continuous
    /// inside the face and vanishes only at a singular point, where the largest-weight corner's
    /// vector is used. `None` for a face that carries no field (degenerate).
    pub fn tangent_at(&self, mesh: &Mesh, f: usize, bary: [f64; 3]) -> Option<DVec3> {
        self.corner_vectors(mesh, f).map(|v| blend(&v, bary))
    }

    /// The three vertex vectors of face f transported into its plane (what [`Self::tangent_at`]
    /// blends; computed once per face by callers that sample many points).
    pub fn corner_vectors(&self, mesh: &Mesh, f: usize) -> Option<[DVec3; 3]> {
        if !self.conn.face_ok[f] {
            return None;
        }
        let t = mesh.triangles[f];
        Some(std::array::from_fn(|c| self.conn.to_face(mesh, f, c, self.angle[t[c] as usize])))
    }

    /// Index of every face the field winds around (Σ over its edges of the field's turn against
    /// transport, plus the face's holonomy, over 2π). On a closed mesh the indices sum to the
    /// Euler characteristic whatever the field (Poincaré–Hopf); a smooth field has few.
    pub fn singularities(&self, mesh: &Mesh) -> Vec<Singularity> {
        let mut out = Vec::new();
        for (f, t) in mesh.triangles.iter().enumerate() {
            if !self.conn.face_ok[f] {
                continue;
            }
            let mut turn = self.conn.face_curvature(f);
            for c in 0..3 {
                let (a, b) = (self.angle[t[c] as usize], self.angle[t[(c + 1) % 3] as usize]);
                turn += wrap(b - a - self.conn.rho(f, c));
            }
            let index = (turn / TAU).round() as i32;
            if index != 0 {
                let p = mesh.corners(f);
                out.push(Singularity { face: f as u32, index, position: (p[0] + p[1] + p[2]) / 3.0 });
            }
        }
        out
    }
}

/// Barycentric blend of a face's three corner vectors, normalized (see
/// [`VertexField::tangent_at`]).
pub fn blend(v: &[DVec3; 3], bary: [f64; 3]) -> DVec3 {
    let b = v[0] * bary[0] + v[1] * bary[1] + v[2] * bary[2];
    if b.length() > 1e-9 {
        return b.normalize();
    }
    let c = (0..3).max_by(|&x, &y| bary[x].total_cmp(&bary[y])).unwrap_or(0);
    v[c]
}
