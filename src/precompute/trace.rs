//! The geodesic walk ("exponential map") on the piecewise-flat surface.
//!
//! A walk starts at a surface point (face + barycentrics) in a direction of the face's plane and
//! goes straight: inside a face it is a segment; at an edge it is unfolded into the next face's
//! plane (the angle with the edge is kept), which is exact on a piecewise-flat surface. Faces
//! are crossed through the welded topology, so UV seams are crossed like any other edge; a
//! boundary or non-manifold edge stops the walk as failed.
//!
//! Positions are barycentric in the current face, directions barycentric deltas per unit of
//! world length, all in f64. Degenerate cases:
//! - the line through a vertex: the crossing point is kept a hair (1e-9 of the edge) inside
//!   the chosen edge, so the walk passes beside the vertex on a definite side instead of having
//!   to pick among the vertex's fan (the limit of nearby straight lines, continuous from one
//!   side);
//! - the line along an edge: the entry edge of a face is never an exit candidate (a straight
//!   line cannot leave a convex triangle through the edge it entered), so rounding cannot make
//!   the walk ping-pong between the two faces of that edge.

use crate::mesh::{EdgeLink, Mesh};
use glam::DVec3;

/// A point on the surface: a face and barycentrics in it (summing to 1, all ≥ 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub face: u32,
    pub bary: [f64; 3],
}

/// Per-face data the walk needs inside a face, precomputed once (the corners live apart in
/// [`Surface::corners`]: only [`Surface::position`] reads them, so the walk's records stay small).
#[derive(Clone, Copy, Debug)]
struct FaceGeom {
    e1: DVec3,
    e2: DVec3,
    /// Inverse of the Gram matrix [[e1·e1, e1·e2], [e1·e2, e2·e2]] as (a, b, c): [[a, b], [b, c]].
    inv: [f64; 3],
    n: DVec3,
    ok: bool,
}

/// What crossing edge i of a face (corners i, i+1; the walk leaves it opposite corner k = i+2)
/// needs, precomputed once per (face, edge) from the same expressions the walk used to evaluate
/// at every crossing, so the walk's bits do not change: the edge's unit direction from corner i
/// to corner j, the unit normal of the edge in this face's plane pointing out of it, the one in
/// the next face's plane pointing into it, and where corners i, j and the third one sit in the
/// next face. A crossing that cannot be made (boundary, non-manifold edge, inconsistent
/// adjacency, degenerate face across) stores why instead.
#[derive(Clone, Copy, Debug)]
struct Crossing {
    to: u32,
    gi: u8,
    gj: u8,
    gk: u8,
    fail: Option<WalkFail>,
    edge: DVec3,
    out_f: DVec3,
    in_g: DVec3,
}

/// Why a walk stopped early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WalkFail {
    Boundary,
    NonManifold,
    /// Degenerate face, inconsistent adjacency or too many crossings.
    Degenerate,
}

/// The surface as the walk sees it.
pub struct Surface<'a> {
    faces: Vec<FaceGeom>,
    cross: Vec<[Crossing; 3]>,
    corners: Vec<[DVec3; 3]>,
    _mesh: std::marker::PhantomData<&'a Mesh>,
}

/// Most face crossings of one walk before it is declared failed (a guard, never reached by a
/// walk of a few texels on any sane mesh).
const MAX_CROSSINGS: usize = 1 << 16;
/// How far inside an edge a crossing is kept from its end vertices (fraction of the edge).
const VERTEX_EPS: f64 = 1e-9;

impl<'a> Surface<'a> {
    pub fn new(mesh: &'a Mesh, links: &'a [[EdgeLink; 3]]) -> Self {
        let corners: Vec<[DVec3; 3]> = (0..mesh.triangles.len()).map(|f| mesh.corners(f)).collect();
        let faces: Vec<FaceGeom> = corners
            .iter()
            .map(|&p| {
                let e1 = p[1] - p[0];
                let e2 = p[2] - p[0];
                let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
                let det = g11 * g22 - g12 * g12;
                let nraw = e1.cross(e2);
                // Relative test: det = |e1×e2|², tiny against the edge lengths means a sliver
                // whose plane is numerically undefined.
                let ok = det > 1e-24 * g11 * g22 && det.is_finite();
                let inv = if ok { [g22 / det, -g12 / det, g11 / det] } else { [0.0; 3] };
                let n = if ok { nraw.normalize() } else { DVec3::Z };
                FaceGeom { e1, e2, inv, n, ok }
            })
            .collect();
        let triangles = &mesh.triangles;
        let cross = (0..triangles.len())
            .map(|f| {
                std::array::from_fn(|i| {
                    let (j, k) = ((i + 1) % 3, (i + 2) % 3);
                    let failed = |e| Crossing { edge: DVec3::ZERO, out_f: DVec3::ZERO, in_g: DVec3::ZERO, to: u32::MAX, gi: 0, gj: 0, gk: 0, fail: Some(e) };
                    let link = links[f][i];
                    let Some((gf, ge)) = link.across() else {
                        return failed(if link.is_non_manifold() { WalkFail::NonManifold } else { WalkFail::Boundary });
                    };
                    let (gf, ge) = (gf as usize, ge as usize);
                    let (tf, tg) = (triangles[f], triangles[gf]);
                    let (vi, vj) = (tf[i], tf[j]);
                    let (gi, gj) = if tg[ge] == vi && tg[(ge + 1) % 3] == vj {
                        (ge, (ge + 1) % 3)
                    } else if tg[ge] == vj && tg[(ge + 1) % 3] == vi {
                        ((ge + 1) % 3, ge)
                    } else {
                        return failed(WalkFail::Degenerate);
                    };
                    let gk = 3 - gi - gj;
                    if !faces[gf].ok {
                        return failed(WalkFail::Degenerate);
                    }
                    // Unfold: keep the component along the edge, turn the across-edge component
                    // from "out of f" to "into g", both in their face's plane.
                    let (p, pg) = (&corners[f], &corners[gf]);
                    let pi = p[i];
                    let edge = (p[j] - pi).normalize();
                    let mut out_f = faces[f].n.cross(edge);
                    if out_f.dot(p[k] - pi) > 0.0 {
                        out_f = -out_f;
                    }
                    let mut in_g = faces[gf].n.cross(edge);
                    if in_g.dot(pg[gk] - pi) < 0.0 {
                        in_g = -in_g;
                    }
                    Crossing { edge, out_f, in_g, to: gf as u32, gi: gi as u8, gj: gj as u8, gk: gk as u8, fail: None }
                })
            })
            .collect();
        Surface { faces, cross, corners, _mesh: std::marker::PhantomData }
    }

    /// Unit normal of face `f` (the plane walks move in).
    pub fn normal(&self, f: u32) -> DVec3 {
        self.faces[f as usize].n
    }

    pub fn face_ok(&self, f: u32) -> bool {
        self.faces[f as usize].ok
    }

    pub fn position(&self, s: SurfacePoint) -> DVec3 {
        let p = &self.corners[s.face as usize];
        p[0] * s.bary[0] + p[1] * s.bary[1] + p[2] * s.bary[2]
    }

    /// Barycentric delta of a world-space direction lying in face `f`'s plane.
    fn bary_dir(g: &FaceGeom, d: DVec3) -> [f64; 3] {
        let (r1, r2) = (d.dot(g.e1), d.dot(g.e2));
        let d1 = g.inv[0] * r1 + g.inv[1] * r2;
        let d2 = g.inv[1] * r1 + g.inv[2] * r2;
        [-(d1 + d2), d1, d2]
    }

    /// Walk from `start` in direction `dir` (projected onto the start face's plane) for
    /// `length`, recording the point at each distance `length * k / samples`, k = 1..=samples,
    /// into `out` (cleared first). Returns `Err` when the walk stops early; `out` then holds the
    /// samples reached before.
    pub fn walk(
        &self,
        start: SurfacePoint,
        dir: DVec3,
        length: f64,
        samples: usize,
        out: &mut Vec<SurfacePoint>,
    ) -> Result<(), WalkFail> {
        out.clear();
        let mut face = start.face as usize;
        let mut b = start.bary;
        let g0 = &self.faces[face];
        if !g0.ok {
            return Err(WalkFail::Degenerate);
        }
        let mut d = dir - g0.n * dir.dot(g0.n);
        let dl = d.length();
        if !(dl > 0.0) || !length.is_finite() || length <= 0.0 {
            return Err(WalkFail::Degenerate);
        }
        d /= dl;
        let mut travelled = 0.0;
        let mut next = 1usize;
        let mut entry: Option<usize> = None;
        for _ in 0..MAX_CROSSINGS {
            let g = &self.faces[face];
            if !g.ok {
                return Err(WalkFail::Degenerate);
            }
            prefetch(&self.cross[face]);
            let db = Self::bary_dir(g, d);
            let mut t_exit = f64::INFINITY;
            let mut k_exit = usize::MAX;
            for k in 0..3 {
                if Some(k) == entry || !(db[k] < 0.0) {
                    continue;
                }
                let t = b[k].max(0.0) / -db[k];
                if t < t_exit {
                    t_exit = t;
                    k_exit = k;
                }
            }
            // The walk leaves this face (its last sample lies past the exit): ask for the next
            // face's records now, so they arrive while the samples and the unfolding are worked out.
            if k_exit != usize::MAX && length > travelled + t_exit {
                let c = &self.cross[face][(k_exit + 1) % 3];
                if c.fail.is_none() {
                    prefetch_face(&self.faces[c.to as usize], &self.cross[c.to as usize]);
                }
            }
            while next <= samples {
                let at = length * next as f64 / samples as f64;
                if at > travelled + t_exit {
                    break;
                }
                let t = at - travelled;
                out.push(SurfacePoint { face: face as u32, bary: clamp_bary([b[0] + t * db[0], b[1] + t * db[1], b[2] + t * db[2]]) });
                next += 1;
            }
            if next > samples {
                return Ok(());
            }
            if k_exit == usize::MAX {
                return Err(WalkFail::Degenerate);
            }
            // Cross the edge opposite corner k: its corners are i = k+1, j = k+2, and in the
            // topology's numbering (edge e joins corners e, e+1) it is edge i.
            let k = k_exit;
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let bi = b[i] + t_exit * db[i];
            let bj = b[j] + t_exit * db[j];
            let s = bi + bj;
            let lambda = if s > 0.0 { (bj / s).clamp(VERTEX_EPS, 1.0 - VERTEX_EPS) } else { 0.5 };
            travelled += t_exit;
            let c = &self.cross[face][i];
            if let Some(e) = c.fail {
                return Err(e);
            }
            let nd = c.edge * d.dot(c.edge) + c.in_g * d.dot(c.out_f).max(0.0);
            let nl = nd.length();
            if !(nl > 0.0) {
                return Err(WalkFail::Degenerate);
            }
            d = nd / nl;
            let mut nb = [0.0; 3];
            nb[c.gi as usize] = 1.0 - lambda;
            nb[c.gj as usize] = lambda;
            b = nb;
            face = c.to as usize;
            entry = Some(c.gk as usize);
        }
        Err(WalkFail::Degenerate)
    }
}

/// Ask for a face's crossing records while the walk works out where it leaves the face (they
/// are read only then, and a walk's next face is rarely in the first-level cache).
#[inline(always)]
fn prefetch(c: &[Crossing; 3]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = c.as_ptr() as *const i8;
        // SAFETY: prefetching has no architectural effect; the addresses lie inside `c`.
        unsafe {
            _mm_prefetch(p, _MM_HINT_T0);
            _mm_prefetch(p.add(64), _MM_HINT_T0);
            _mm_prefetch(p.add(128), _MM_HINT_T0);
            _mm_prefetch(p.add(192), _MM_HINT_T0);
        }
    }
}

/// Ask for a face's walk record and the first of its crossing records (see [`prefetch`]).
#[inline(always)]
fn prefetch_face(g: &FaceGeom, c: &[Crossing; 3]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let (p, q) = (g as *const FaceGeom as *const i8, c.as_ptr() as *const i8);
        // SAFETY: prefetching has no architectural effect; the addresses lie inside `g` and `c`.
        unsafe {
            _mm_prefetch(p, _MM_HINT_T0);
            _mm_prefetch(p.add(64), _MM_HINT_T0);
            _mm_prefetch(q, _MM_HINT_T0);
        }
    }
}

/// Clamp rounding-level negative barycentrics to 0 and renormalize.
pub fn clamp_bary(b: [f64; 3]) -> [f64; 3] {
    let c = [b[0].max(0.0), b[1].max(0.0), b[2].max(0.0)];
    let s = c[0] + c[1] + c[2];
    if s > 0.0 {
        [c[0] / s, c[1] / s, c[2] / s]
    } else {
        [1.0 / 3.0; 3]
    }
}
