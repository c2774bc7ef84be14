//! Principal curvature directions per vertex, for aligning the smooth field
//! (`--tangent-curvature-weight`).
//!
//! At each used vertex the shape operator in the tangent plane of the area-weighted normal is
//! fitted by least squares to the normal curvatures of its edges, κ_e = 2 n·d / |d|² along the
//! projected edge direction (the circle through both ends tangent to the plane). The field is
//! pulled towards the principal direction of *least* absolute curvature (along a cylinder's
//! axis, along ridges and valleys), with a strength ∝ the squared anisotropy
//! (|κ₁| − |κ₂|)², so umbilic and flat regions exert no pull.

use crate::mesh::Mesh;
use glam::{DMat3, DVec3};

/// A principal direction: unit vector in the vertex tangent plane and the anisotropy (1/length).
#[derive(Clone, Copy, Debug)]
pub struct Principal {
    pub dir: DVec3,
    pub anisotropy: f64,
}

/// Least-curvature principal direction of every vertex (`None` where undefined: unused vertex,
/// fewer than three distinct edge directions).
pub fn principal_directions(mesh: &Mesh, face_ok: &[bool], face_normal: &[DVec3]) -> Vec<Option<Principal>> {
    let nv = mesh.positions.len();
    let mut normal = vec![DVec3::ZERO; nv];
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (f, t) in mesh.triangles.iter().enumerate() {
        if !face_ok[f] {
            continue;
        }
        let a = mesh.face_area(f);
        for c in 0..3 {
            normal[t[c] as usize] += face_normal[f] * a;
            nbrs[t[c] as usize].push(t[(c + 1) % 3]);
            nbrs[t[c] as usize].push(t[(c + 2) % 3]);
        }
    }
    (0..nv)
        .map(|v| {
            let n = normal[v].try_normalize()?;
            let e1 = n.any_orthonormal_vector();
            let e2 = n.cross(e1);
            let mut ata = DMat3::ZERO;
            let mut atb = DVec3::ZERO;
            let mut list = nbrs[v].clone();
            list.sort_unstable();
            list.dedup();
            for &w in &list {
                let d = mesh.positions[w as usize] - mesh.positions[v];
                let l2 = d.length_squared();
                let (x, y) = (d.dot(e1), d.dot(e2));
                let r = (x * x + y * y).sqrt();
                if l2 <= 0.0 || r <= 0.0 {
                    continue;
                }
                let (x, y) = (x / r, y / r);
                let kappa = 2.0 * n.dot(d) / l2;
                let row = DVec3::new(x * x, 2.0 * x * y, y * y);
                ata += DMat3::from_cols(row * row.x, row * row.y, row * row.z);
                atb += row * kappa;
            }
            if list.len() < 3 || ata.determinant().abs() < 1e-12 {
                return None;
            }
            let s = ata.inverse() * atb; // shape operator [[a, b], [b, c]]
            let (a, b, c) = (s.x, s.y, s.z);
            let mean = 0.5 * (a + c);
            let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
            let (k_max, k_min) = (mean + rad, mean - rad);
            // Direction of the eigenvalue k_max is at angle ½·atan2(2b, a − c).
            let psi = 0.5 * (2.0 * b).atan2(a - c);
            let d_max = e1 * psi.cos() + e2 * psi.sin();
            let d_min = n.cross(d_max);
            let dir = if k_max.abs() <= k_min.abs() { d_max } else { d_min };
            let anisotropy = (k_max.abs() - k_min.abs()).abs();
            anisotropy.is_finite().then_some(Principal { dir, anisotropy })
        })
        .collect()
}
