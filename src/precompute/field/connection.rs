//! The discrete connection of Knöppel, Crane, Pinkall & Schröder 2013 ("Globally optimal
//! direction fields", §6.1) on the vertices of a triangle mesh.
//!
//! Every used vertex gets an angle coordinate on its tangent space. At a *regular* vertex (its
//! good faces form one consistently oriented fan) the corner angles are accumulated
//! counter-clockwise from the first edge of the fan and, at interior vertices, scaled by
//! 2π / Θ (Θ the vertex's angle sum), so the angle defect is spread evenly over the corners and
//! the coordinate closes up after one turn; boundary vertices keep their angles unscaled (their
//! tangent space is a wedge, nothing has to close). Each face corner stores where its sector
//! starts (the angle of edge c → c+1) and how wide it is (scaled). At an *irregular* vertex
//! (non-manifold, several fans, orientation flips) the fan order is undefined, so the corner
//! sectors are the projections of the corner's two edges onto the plane of the vertex normal,
//! measured in a fixed basis of that plane: a connection with the same form (and still exact
//! Gauss–Bonnet when the projected ring does not fold over), only with an uneven distribution of
//! the defect.
//!
//! Transport from vertex a = t\[c\] to b = t\[c+1\] along face f's edge c is the rotation by
//! ρ = θ_ba + π − θ_ab (θ_xy the angle of edge x→y in x's coordinate). Vertex → face transport
//! is the rotation that maps the corner's scaled sector centre onto its real centre, so no
//! vector is distorted, only rotated. A face's holonomy is K_f = Σ_corners width − π.

use crate::mesh::{EdgeLink, Mesh};
use glam::DVec3;
use std::f64::consts::{PI, TAU};

/// Per-corner sector data of the connection (corner 3f + c belongs to vertex t\[c\]).
pub struct Connection {
    /// Angle of edge c → c+1 in the vertex's coordinate (where the corner's sector starts).
    pub start: Vec<f64>,
    /// Scaled width of the corner's sector.
    pub width: Vec<f64>,
    /// Real corner angle.
    pub alpha: Vec<f64>,
    /// Faces with a well-defined plane (the others carry no field).
    pub face_ok: Vec<bool>,
    /// Vertices with at least one good face.
    pub vertex_used: Vec<bool>,
    /// Unit normal of each good face.
    pub face_normal: Vec<DVec3>,
    /// Vertices whose sectors come from projection (not one oriented fan).
    pub irregular: usize,
    /// Corners of each vertex (CSR: `corner_offsets[v]..corner_offsets[v+1]` into `corner_list`).
    corner_offsets: Vec<u32>,
    corner_list: Vec<u32>,
}

/// Wrap an angle into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let r = a - TAU * ((a + PI) / TAU).floor();
    if r <= -PI { r + TAU } else if r > PI { r - TAU } else { r }
}

fn corner_angle(p: [DVec3; 3], c: usize) -> f64 {
    let (a, b) = (p[(c + 1) % 3] - p[c], p[(c + 2) % 3] - p[c]);
    a.cross(b).length().atan2(a.dot(b))
}

impl Connection {
    /// `face_ok` and `face_normal` come from the walking surface (the same faces the walks use).
    pub fn build(mesh: &Mesh, links: &[[EdgeLink; 3]], face_ok: Vec<bool>, face_normal: Vec<DVec3>) -> Connection {
        let nf = mesh.triangles.len();
        let nv = mesh.positions.len();
        let mut alpha = vec![0.0; 3 * nf];
        let mut corners_of: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for f in 0..nf {
            if !face_ok[f] {
                continue;
            }
            let p = mesh.corners(f);
            for c in 0..3 {
                alpha[3 * f + c] = corner_angle(p, c);
                corners_of[mesh.triangles[f][c] as usize].push((3 * f + c) as u32);
            }
        }
        let mut start = vec![0.0; 3 * nf];
        let mut width = vec![0.0; 3 * nf];
        let mut vertex_used = vec![false; nv];
        let mut irregular = 0;
        let tri = &mesh.triangles;
        // The good face across edge e of f, and that edge's index there.
        let across = |f: usize, e: usize| -> Option<(usize, usize)> {
            let (g, ge) = links[f][e].across()?;
            face_ok[g as usize].then_some((g as usize, ge as usize))
        };
        for v in 0..nv {
            let cs = &corners_of[v];
            if cs.is_empty() {
                continue;
            }
            vertex_used[v] = true;
            let fan = fan(tri, &across, cs[0] as usize, v as u32);
            let regular = fan.as_ref().is_some_and(|(order, _)| order.len() == cs.len());
            if let (true, Some((order, closed))) = (regular, fan) {
                let total: f64 = order.iter().map(|&k| alpha[k]).sum();
                let scale = if closed && total > 0.0 { TAU / total } else { 1.0 };
                let mut acc = 0.0;
                for &k in &order {
                    start[k] = acc;
                    width[k] = alpha[k] * scale;
                    acc += width[k];
                }
            } else {
                irregular += 1;
                let n: DVec3 = cs.iter().map(|&k| face_normal[k as usize / 3] * mesh.face_area(k as usize / 3)).sum();
                let n = n.try_normalize().unwrap_or(face_normal[cs[0] as usize / 3]);
                let e1 = n.any_orthonormal_vector();
                let e2 = n.cross(e1);
                let pv = mesh.positions[v];
                let ang = |w: u32| {
                    let d = mesh.positions[w as usize] - pv;
                    d.dot(e2).atan2(d.dot(e1))
                };
                for &k in cs {
                    let (f, c) = (k as usize / 3, k as usize % 3);
                    let a0 = ang(tri[f][(c + 1) % 3]);
                    let a1 = ang(tri[f][(c + 2) % 3]);
                    start[k as usize] = a0;
                    width[k as usize] = (a1 - a0).rem_euclid(TAU);
                }
            }
        }
        let mut corner_offsets = vec![0u32];
        let mut corner_list = Vec::new();
        for cs in &corners_of {
            corner_list.extend_from_slice(cs);
            corner_offsets.push(corner_list.len() as u32);
        }
        Connection { start, width, alpha, face_ok, vertex_used, face_normal, irregular, corner_offsets, corner_list }
    }

    /// Corners (3f + c) of vertex v on good faces.
    pub fn corners_of(&self, v: usize) -> &[u32] {
        &self.corner_list[self.corner_offsets[v] as usize..self.corner_offsets[v + 1] as usize]
    }

    /// Transport angle from t\[c\] to t\[c+1\] along edge c of face f.
    pub fn rho(&self, f: usize, c: usize) -> f64 {
        let (a, b) = (3 * f + c, 3 * f + (c + 1) % 3);
        // θ_ba: corner b's second edge (b → b+2 = a) ends its sector.
        (self.start[b] + self.width[b]) + PI - self.start[a]
    }

    /// Holonomy of face f (its share of the Gaussian curvature).
    pub fn face_curvature(&self, f: usize) -> f64 {
        (0..3).map(|c| self.width[3 * f + c]).sum::<f64>() - PI
    }

    /// Vertex angle `phi` at corner c of face f, as a unit vector in the face's plane.
    pub fn to_face(&self, mesh: &Mesh, f: usize, c: usize, phi: f64) -> DVec3 {
        let k = 3 * f + c;
        let beta = wrap(phi - self.start[k] - 0.5 * self.width[k]) + 0.5 * self.alpha[k];
        let t = mesh.triangles[f];
        let e = (mesh.positions[t[(c + 1) % 3] as usize] - mesh.positions[t[c] as usize]).normalize_or_zero();
        let n = self.face_normal[f];
        e * beta.cos() + n.cross(e) * beta.sin()
    }

    /// The vertex angle of a 3D direction `d` seen from corner c of face f (inverse of
    /// [`Connection::to_face`] after projecting `d` onto the face plane), with how far outside
    /// the corner's real sector it falls (0 inside).
    pub fn from_face(&self, mesh: &Mesh, f: usize, c: usize, d: DVec3) -> (f64, f64) {
        let k = 3 * f + c;
        let t = mesh.triangles[f];
        let e = (mesh.positions[t[(c + 1) % 3] as usize] - mesh.positions[t[c] as usize]).normalize_or_zero();
        let n = self.face_normal[f];
        let beta = d.dot(n.cross(e)).atan2(d.dot(e));
        let rel = wrap(beta - 0.5 * self.alpha[k]);
        let outside = (rel.abs() - 0.5 * self.alpha[k]).max(0.0);
        (rel + self.start[k] + 0.5 * self.width[k], outside)
    }
}

/// The fan of good faces around vertex v from corner `k0`: the corners in counter-clockwise
/// order and whether it closes. `None` when an orientation flip is met.
fn fan(
    tri: &[[u32; 3]],
    across: &impl Fn(usize, usize) -> Option<(usize, usize)>,
    k0: usize,
    v: u32,
) -> Option<(Vec<usize>, bool)> {
    let mut order = vec![k0];
    // Counter-clockwise: leave corner c of f through edge (c+2) (from t[c+2] to t[c]); in the
    // face across, a consistent orientation has v at the start of the shared edge.
    let (mut f, mut c) = (k0 / 3, k0 % 3);
    let limit = 4096;
    loop {
        let Some((g, ge)) = across(f, (c + 2) % 3) else { break };
        if tri[g][ge] != v {
            return None;
        }
        if 3 * g + ge == k0 {
            return Some((order, true));
        }
        order.push(3 * g + ge);
        (f, c) = (g, ge);
        if order.len() > limit {
            return None;
        }
    }
    // Open fan: walk clockwise from k0 through edge c (from t[c] to t[c+1]) and prepend.
    let mut back = Vec::new();
    let (mut f, mut c) = (k0 / 3, k0 % 3);
    while let Some((g, ge)) = across(f, c) {
        let gc = (ge + 1) % 3;
        if tri[g][gc] != v {
            return None;
        }
        if 3 * g + gc == k0 || back.len() > limit {
            return None;
        }
        back.push(3 * g + gc);
        (f, c) = (g, gc);
    }
    back.reverse();
    back.extend(order);
    Some((back, false))
}
