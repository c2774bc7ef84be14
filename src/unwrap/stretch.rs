//! A bound on the scale variation inside one chart.
//!
//! The packer gives every chart one texel density (UV area = surface area over the chart), so a
//! face whose parameterization is `k` times smaller than its chart's average gets texels `k`
//! times larger on the surface. A conformal map's scale varies over a curved chart (LSCM of a
//! long bent strip or a cone shrinks one end), and nothing in xatlas bounds it. Here each chart
//! whose per-face linear scale sqrt(UV area / surface area) spans more than a factor
//! [`MAX_SCALE_RATIO`] is cut into connected pieces that each span at most that factor; each
//! piece keeps its part of the chart's parameterization (a part of a non-overlapping map does
//! not overlap) and is scaled on its own by the packer, so inside every chart a face's scale is
//! within a factor `MAX_SCALE_RATIO` of any other's.
//!
//! The pieces: repeatedly, the unassigned face of smallest scale seeds a piece that takes every
//! unassigned face connected to it (through edges inside the chart) whose scale is at most
//! `MAX_SCALE_RATIO` times the seed's; faces without UV or surface area join a neighbouring
//! piece. Cuts therefore run along the level sets of the scale, one per factor, like the bands
//! of a contour map.
//!
//! Solving xatlas's LSCM exactly instead (f64, sparse Cholesky, as its parameterization
//! callback, on every non-planar chart) does not bound it: rocker-arm at 256² then had 2,368
//! faces compressed fourfold or more against xatlas's 903 (its f32 conjugate gradients, stopped
//! early from an orthogonal projection, stay closer to isometric there), 56 charts against 40;
//! with this cut on xatlas's maps (one-face pieces laid flat): none, 95 charts.

use crate::mesh::{EdgeLink, Mesh};
use glam::DVec2;

/// The largest ratio of two faces' linear scales inside one chart.
pub const MAX_SCALE_RATIO: f64 = 2.0;

/// The pieces of one chart (`faces`, every face's chart in `face_chart`, parameterization
/// `face_uv` per face of the mesh) under `max_ratio`: the chart itself when it already holds,
/// else its pieces, each listing its faces in ascending order, ordered by their first face.
pub fn split_chart(mesh: &Mesh, links: &[[EdgeLink; 3]], face_chart: &[u32], face_uv: &[[DVec2; 3]], faces: &[u32], max_ratio: f64) -> Vec<Vec<u32>> {
    let log_scale = |f: u32| {
        let [a, b, c] = face_uv[f as usize];
        let uv = 0.5 * (b - a).perp_dot(c - a).abs();
        let area = mesh.face_area(f as usize);
        let l = 0.5 * (uv / area).ln();
        (uv > 0.0 && area > 0.0 && l.is_finite()).then_some(l)
    };
    let scales: Vec<Option<f64>> = faces.iter().map(|&f| log_scale(f)).collect();
    let limit = max_ratio.ln();
    let (lo, hi) = scales.iter().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &l| (lo.min(l), hi.max(l)));
    if faces.len() < 2 || !(hi - lo > limit) {
        return vec![faces.to_vec()];
    }
    let chart = face_chart[faces[0] as usize];
    // Index of each face inside `faces`.
    let local: std::collections::HashMap<u32, usize> = faces.iter().enumerate().map(|(i, &f)| (f, i)).collect();
    let neighbours = |i: usize| {
        let f = faces[i] as usize;
        links[f].iter().filter_map(|l| l.across()).filter(|&(g, _)| face_chart[g as usize] == chart).filter_map(|(g, _)| local.get(&g).copied())
    };
    let mut order: Vec<usize> = (0..faces.len()).filter(|&i| scales[i].is_some()).collect();
    order.sort_by(|&a, &b| scales[a].unwrap().total_cmp(&scales[b].unwrap()).then(a.cmp(&b)));
    const NONE: u32 = u32::MAX;
    let mut piece = vec![NONE; faces.len()];
    let mut pieces = 0u32;
    let mut stack = Vec::new();
    for &seed in &order {
        if piece[seed] != NONE {
            continue;
        }
        let top = scales[seed].unwrap() + limit;
        piece[seed] = pieces;
        stack.push(seed);
        while let Some(i) = stack.pop() {
            for j in neighbours(i) {
                if piece[j] == NONE && scales[j].is_some_and(|l| l <= top) {
                    piece[j] = pieces;
                    stack.push(j);
                }
            }
        }
        pieces += 1;
    }
    // Faces without a scale join a neighbouring piece (repeatedly, for runs of them); any left
    // with none (a run of them alone) join the first piece.
    loop {
        let mut changed = false;
        for i in 0..faces.len() {
            if piece[i] == NONE {
                if let Some(p) = neighbours(i).map(|j| piece[j]).find(|&p| p != NONE) {
                    piece[i] = p;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let mut out = vec![Vec::new(); pieces.max(1) as usize];
    for (i, &f) in faces.iter().enumerate() {
        out[if piece[i] == NONE { 0 } else { piece[i] as usize }].push(f);
    }
    for p in out.iter_mut() {
        p.sort_unstable();
    }
    out.retain(|p| !p.is_empty());
    out.sort_by_key(|p| p[0]);
    out
}
