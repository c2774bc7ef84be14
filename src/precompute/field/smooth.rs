//! The smoothest unit tangent field: Knöppel, Crane, Pinkall & Schröder 2013, "Globally optimal
//! direction fields", with n = 1, solved on the vertices.
//!
//! Energy E(x) = Σ_edges w_ab |x_b − R(ρ_ab) x_a|² (w the cotan weight, ρ the transport of
//! [`super::connection`]), mass M = lumped vertex areas; the field is the eigenvector of the
//! smallest eigenvalue of (A + C) x = λ M x, found by inverse power iteration with one sparse
//! Cholesky factorization of A + C + εM. C is the optional curvature alignment,
//! C_v = weight · area_v · anisotropy_v² · q⊥q⊥ᵀ, which penalizes the field's component across
//! the least-curvature direction q (sign-free, so the line field of principal directions can
//! steer a vector field).
//!
//! **Real 2n × 2n, not complex Hermitian.** faer's Cholesky handles complex Hermitian matrices,
//! and without alignment the system is complex-linear (n complex unknowns, half the nonzeros).
//! The alignment term ⟨x, q⊥⟩² is not invariant under x ↦ e^{iφ}x, so it is not a complex
//! Hermitian form; the real formulation carries both terms in one matrix, and is what we factor
//! in every case so both paths share one solver.
//!
//! Cotan weights are clamped below at [`MIN_WEIGHT`]: negative weights (obtuse triangles of scans)
//! would make A indefinite and the factorization fail, a zero weight could cut the graph.
//!
//! Several bodies: A and M are block diagonal over the connected components, so one
//! factorization serves all of them; each component's part of the iterate is normalized on its
//! own, which is exactly inverse iteration per component (each body gets its own smoothest
//! field, not a vanishing share of another's). Boundaries: natural (free) boundary conditions;
//! the connection leaves boundary angles unscaled.
//!
//! Fallbacks (reported in meta and on stderr, never silent): a component without area, or a
//! factorization that fails even with a larger shift, takes the `vertex` rule's field there.

use super::connection::Connection;
use super::curvature::principal_directions;
use super::VertexField;
use crate::mesh::disjoint::DisjointSets;
use crate::mesh::Mesh;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Side;
use glam::DVec3;
use serde_json::json;

/// Lower clamp of the cotan weights (dimensionless).
pub const MIN_WEIGHT: f64 = 1e-2;
/// Inverse iterations at most; stop earlier once every component's Rayleigh quotient settles.
/// (The Rayleigh quotient converges with the square of the vector's error, so 1e-6 leaves the
/// field's angles about 1e-3 rad from the limit; a slow-converging component is one whose next
/// eigenvector is almost as smooth, where any mixture of the two is as good a field.)
pub const MAX_ITERATIONS: usize = 24;
const MIN_ITERATIONS: usize = 3;
/// Relative change of the Rayleigh quotients that ends the iteration.
const TOLERANCE: f64 = 1e-6;

/// The smoothest unit field of `mesh` (faces: `face_ok`, normals `face_normal`), pulled towards
/// least-curvature directions with `curvature_weight` (0: none). `fallback` is the 3D vector per
/// vertex used where the solve cannot run (the `vertex` rule's field).
pub fn smooth_field(
    mesh: &Mesh,
    conn: Connection,
    curvature_weight: f64,
    fallback: &dyn Fn(usize) -> DVec3,
) -> VertexField {
    let nv = mesh.positions.len();
    // Unknowns: used vertices, two reals each.
    let mut slot = vec![u32::MAX; nv];
    let mut used = Vec::new();
    for v in 0..nv {
        if conn.vertex_used[v] {
            slot[v] = used.len() as u32;
            used.push(v);
        }
    }
    let n = used.len();
    let mut sets = DisjointSets::new(n);
    let mut mass = vec![0.0; n];
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::new();
    let mut diag = vec![0.0; n];
    for (f, t) in mesh.triangles.iter().enumerate() {
        if !conn.face_ok[f] {
            continue;
        }
        let area = mesh.face_area(f);
        for c in 0..3 {
            let (a, b) = (slot[t[c] as usize] as usize, slot[t[(c + 1) % 3] as usize] as usize);
            mass[a] += area / 3.0;
            sets.union(a as u32, b as u32);
            let opp = conn.alpha[3 * f + (c + 2) % 3];
            let w = (0.5 * opp.cos() / opp.sin().max(1e-12)).max(MIN_WEIGHT);
            // w |x_b − R x_a|²: diagonal w I on both, off-diagonal −w R (rows b, cols a) and −w Rᵀ.
            // Only the lower triangle is stored (the factorization reads that side only).
            let (s, co) = conn.rho(f, c).sin_cos();
            diag[a] += w;
            diag[b] += w;
            let r = [[co, -s], [s, co]];
            for i in 0..2 {
                for j in 0..2 {
                    if b > a {
                        trip.push(Triplet::new(2 * b + i, 2 * a + j, -w * r[i][j]));
                    } else if a > b {
                        trip.push(Triplet::new(2 * a + j, 2 * b + i, -w * r[i][j]));
                    }
                }
            }
        }
    }
    // Curvature alignment blocks.
    let mut aligned = 0usize;
    if curvature_weight > 0.0 {
        let pd = principal_directions(mesh, &conn.face_ok, &conn.face_normal);
        for (k, &v) in used.iter().enumerate() {
            let Some(p) = pd[v] else { continue };
            let Some(psi) = vertex_angle(mesh, &conn, v, p.dir) else { continue };
            let strength = curvature_weight * mass[k] * p.anisotropy * p.anisotropy;
            if !(strength > 0.0 && strength.is_finite()) {
                continue;
            }
            let (s, co) = (psi + std::f64::consts::FRAC_PI_2).sin_cos();
            let q = [co, s];
            for i in 0..2 {
                for j in 0..=i {
                    trip.push(Triplet::new(2 * k + i, 2 * k + j, strength * q[i] * q[j]));
                }
            }
            aligned += 1;
        }
    }
    let (label, comps) = sets.labels();
    let mut comp_mass = vec![0.0; comps];
    for k in 0..n {
        comp_mass[label[k] as usize] += mass[k];
    }
    let trace_a: f64 = diag.iter().sum();
    let trace_m: f64 = mass.iter().sum();
    let mut report = json!({
        "rule": "smooth",
        "method": "Knöppel et al. 2013, n = 1: inverse iteration on the connection Laplacian (faer sparse Cholesky, real 2n×2n)",
        "vertices": n,
        "components": comps,
        "irregular_vertices": conn.irregular,
        "curvature_weight": curvature_weight,
        "curvature_aligned_vertices": aligned,
    });
    let mut angle = vec![f64::NAN; nv];
    let fallback_all = |angle: &mut Vec<f64>, which: &dyn Fn(usize) -> bool| {
        for (k, &v) in used.iter().enumerate() {
            if which(k) {
                angle[v] = vertex_angle(mesh, &conn, v, fallback(v)).unwrap_or(0.0);
            }
        }
    };
    if n == 0 || !(trace_m > 0.0) || !trace_a.is_finite() {
        report["fallback"] = json!("no vertex with area: vertex rule everywhere");
        fallback_all(&mut angle, &|_| true);
        return VertexField { conn, angle, report };
    }
    let base_shift = 1e-8 * trace_a / trace_m;
    for k in 0..n {
        trip.push(Triplet::new(2 * k, 2 * k, diag[k]));
        trip.push(Triplet::new(2 * k + 1, 2 * k + 1, diag[k]));
    }
    let stiffness_len = trip.len();
    // The shift is added as separate diagonal entries (summed by the assembly), so a retry with
    // a larger one only replaces those.
    let mut factor = None;
    let mut shift = base_shift;
    for _ in 0..3 {
        trip.truncate(stiffness_len);
        for k in 0..n {
            for i in 0..2 {
                trip.push(Triplet::new(2 * k + i, 2 * k + i, shift * mass[k]));
            }
        }
        let llt = SparseColMat::<usize, f64>::try_new_from_triplets(2 * n, 2 * n, &trip)
            .ok()
            .and_then(|m| m.sp_cholesky(Side::Lower).ok());
        if let Some(l) = llt {
            factor = Some(l);
            break;
        }
        shift *= 1e4;
    }
    drop(trip);
    let Some(llt) = factor else {
        report["fallback"] = json!("factorization failed: vertex rule everywhere");
        fallback_all(&mut angle, &|_| true);
        return VertexField { conn, angle, report };
    };
    // Start: the fallback field, slightly perturbed by a fixed hash so it is never orthogonal
    // to the eigenvector by accident.
    let mut x = faer::Col::<f64>::zeros(2 * n);
    for (k, &v) in used.iter().enumerate() {
        let a = vertex_angle(mesh, &conn, v, fallback(v)).unwrap_or(0.0);
        let h = ((k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f64 / (1u64 << 24) as f64;
        let a = a + 0.3 * (h - 0.5);
        x[2 * k] = a.cos();
        x[2 * k + 1] = a.sin();
    }
    let mut lambda = vec![f64::INFINITY; comps];
    let mut iterations = 0;
    for it in 0..MAX_ITERATIONS {
        let mut y = faer::Col::<f64>::zeros(2 * n);
        for k in 0..n {
            y[2 * k] = mass[k] * x[2 * k];
            y[2 * k + 1] = mass[k] * x[2 * k + 1];
        }
        llt.solve_in_place(&mut y);
        // Per component: ‖y‖_M² and the Rayleigh quotient of y for A + C, which K y = M x gives
        // for free: yᵀ(A + C)y / yᵀMy = yᵀMx / yᵀMy − shift.
        let mut norm = vec![0.0; comps];
        let mut cross = vec![0.0; comps];
        for k in 0..n {
            let c = label[k] as usize;
            norm[c] += mass[k] * (y[2 * k] * y[2 * k] + y[2 * k + 1] * y[2 * k + 1]);
            cross[c] += mass[k] * (y[2 * k] * x[2 * k] + y[2 * k + 1] * x[2 * k + 1]);
        }
        for k in 0..n {
            let s = norm[label[k] as usize].sqrt();
            let s = if s > 0.0 && s.is_finite() { 1.0 / s } else { 0.0 };
            x[2 * k] = y[2 * k] * s;
            x[2 * k + 1] = y[2 * k + 1] * s;
        }
        iterations = it + 1;
        let next: Vec<f64> = cross.iter().zip(&norm).map(|(c, m)| if *m > 0.0 { c / m - shift } else { 0.0 }).collect();
        let settled = next.iter().zip(&lambda).all(|(a, b)| (a - b).abs() <= TOLERANCE * a.abs().max(base_shift));
        lambda = next;
        if settled && iterations >= MIN_ITERATIONS {
            break;
        }
    }
    let mut bad_comp = vec![false; comps];
    for k in 0..n {
        let c = label[k] as usize;
        if !(comp_mass[c] > 0.0) || !x[2 * k].is_finite() || !x[2 * k + 1].is_finite() {
            bad_comp[c] = true;
        }
    }
    for (k, &v) in used.iter().enumerate() {
        angle[v] = x[2 * k + 1].atan2(x[2 * k]);
    }
    let fallbacks = bad_comp.iter().filter(|&&b| b).count();
    if fallbacks > 0 {
        fallback_all(&mut angle, &|k| bad_comp[label[k] as usize]);
    }
    report["iterations"] = json!(iterations);
    report["shift"] = json!(shift);
    report["fallback_components"] = json!(fallbacks);
    // Smallest eigenvalue per component relative to its area (dimensionless: λ·area).
    let mut ev: Vec<f64> = lambda.iter().zip(&comp_mass).map(|(l, m)| l * m).collect();
    ev.sort_by(f64::total_cmp);
    report["energy_times_area_max"] = json!(ev.last().copied().unwrap_or(0.0));
    VertexField { conn, angle, report }
}

/// The angle of 3D direction `d` in vertex v's coordinate, from the corner whose real sector
/// contains it (or is nearest); `None` for a zero or non-finite `d` or an unused vertex.
pub fn vertex_angle(mesh: &Mesh, conn: &Connection, v: usize, d: DVec3) -> Option<f64> {
    if !(d.length_squared() > 0.0) || !d.is_finite() {
        return None;
    }
    let mut best: Option<(f64, f64)> = None;
    for &k in conn.corners_of(v) {
        let (phi, out) = conn.from_face(mesh, k as usize / 3, k as usize % 3, d);
        if best.is_none_or(|b| out < b.1) {
            best = Some((phi, out));
        }
    }
    best.map(|b| b.0)
}
