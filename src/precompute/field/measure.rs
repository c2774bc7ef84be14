//! Measures of the texel tangent field stored in a tables file, for `inspect`.
//!
//! **Roughness of level l**: the mean, over the undirected edges (i, j) of the level's texel
//! graph (the items whose taps reach each other), of the angle between T of i's representative
//! texel and T of j's representative texel after transporting it into i's tangent plane by the
//! minimal rotation taking N_j to N_i. Degrees, in [0, 180]. 0 for a parallel field on a flat
//! chart; the paper's rule scores high where the normal wobbles or near its two poles. Edges
//! whose normals are opposite (N_i·N_j ≤ −0.99, a sheet folded onto itself) are skipped.
//!
//! **Singular points**: the winding of T around each 2×2 block of used texels of one UV chart
//! (the four texel centres taken in order, each T transported into the next texel's plane and
//! the signed turn summed), rounded to whole turns and oriented by the chart's UV orientation so
//! that +1 is a source, sink or centre and −1 a saddle. A singular point lying within half a
//! texel of a UV seam falls into no such block and is not reported.

use crate::precompute::file::Precompute;
use crate::error::Result;
use glam::{DVec2, DVec3};
use serde_json::json;
use std::f64::consts::TAU;

/// Rotate `v` by the minimal rotation taking unit `from` to unit `to`; `None` for opposite
/// normals.
fn transport(v: DVec3, from: DVec3, to: DVec3) -> Option<DVec3> {
    let c = from.dot(to);
    if c <= -0.99 {
        return None;
    }
    let k = from.cross(to);
    Some(v * c + k.cross(v) + k * (k.dot(v) / (1.0 + c)))
}

/// One texel's frame rows (T, N) from the `texel_frame` section.
fn frame(f: &[f32], i: usize) -> Option<(DVec3, DVec3)> {
    let r = f.get(9 * i..9 * i + 9)?;
    let t = DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64);
    let n = DVec3::new(r[6] as f64, r[7] as f64, r[8] as f64);
    (t.is_finite() && n.is_finite()).then_some((t, n))
}

/// Roughness (degrees) of every level; NaN for a level without edges.
pub fn roughness(p: &Precompute) -> Result<Vec<f64>> {
    let fr = p.get::<f32>("texel_frame")?;
    let levels = p.header().levels as usize;
    let mut out = Vec::with_capacity(levels);
    for l in 0..levels {
        let offs = p.get::<u32>(&format!("level{l}_graph_offsets"))?;
        let nb = p.get::<u32>(&format!("level{l}_graph_neighbours"))?;
        let rep = p.get::<u32>(&format!("level{l}_representative"))?;
        let (mut sum, mut count) = (0.0f64, 0u64);
        for i in 0..offs.len().saturating_sub(1) {
            let (a, b) = (offs[i] as usize, offs[i + 1] as usize);
            let Some(row) = nb.get(a..b) else { continue };
            let Some((ti, ni)) = rep.get(i).and_then(|&r| frame(fr, r as usize)) else { continue };
            for &j in row.iter().filter(|&&j| (j as usize) > i) {
                let Some((tj, nj)) = rep.get(j as usize).and_then(|&r| frame(fr, r as usize)) else { continue };
                let Some(tj) = transport(tj, nj, ni) else { continue };
                sum += ti.dot(tj).clamp(-1.0, 1.0).acos();
                count += 1;
            }
        }
        out.push(if count > 0 { (sum / count as f64).to_degrees() } else { f64::NAN });
    }
    Ok(out)
}

/// A singular point of the texel field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelSingularity {
    /// Top-left texel of the 2×2 block (pixel coordinates).
    pub pixel: [u32; 2],
    pub index: i32,
    pub position: DVec3,
}

/// Singular points of the level-0 texel field (see the module notes).
pub fn singularities(p: &Precompute) -> Result<Vec<TexelSingularity>> {
    let h = p.header();
    let (w, hh) = (h.width as usize, h.height as usize);
    let fr = p.get::<f32>("texel_frame")?;
    let px = p.get::<u32>("texel_pixel")?;
    let pos = p.get::<f64>("texel_position")?;
    let tri_of = p.get::<u32>("texel_triangle")?;
    let chart = p.get::<u32>("mesh_face_chart")?;
    let uvs = p.get::<f64>("mesh_uvs")?;
    let uvt = p.get::<u32>("mesh_uv_triangles")?;
    let n = px.len() / 2;
    let mut at = vec![u32::MAX; w * hh];
    for i in 0..n {
        let (x, y) = (px[2 * i] as usize, px[2 * i + 1] as usize);
        if x < w && y < hh {
            at[y * w + x] = i as u32;
        }
    }
    // UV orientation of a face: +1 where the chart keeps the surface's orientation.
    let uv_sign = |f: usize| -> Option<f64> {
        let c = uvt.get(3 * f..3 * f + 3)?;
        let q = |k: u32| Some(DVec2::new(*uvs.get(2 * k as usize)?, *uvs.get(2 * k as usize + 1)?));
        let (a, b, cc) = (q(c[0])?, q(c[1])?, q(c[2])?);
        let s = (b - a).perp_dot(cc - a);
        (s != 0.0).then_some(s.signum())
    };
    let mut out = Vec::new();
    for y in 0..hh.saturating_sub(1) {
        for x in 0..w.saturating_sub(1) {
            let ids = [at[y * w + x], at[y * w + x + 1], at[(y + 1) * w + x + 1], at[(y + 1) * w + x]];
            if ids.contains(&u32::MAX) {
                continue;
            }
            let faces: Vec<usize> = ids.iter().filter_map(|&i| tri_of.get(i as usize).map(|&f| f as usize)).collect();
            if faces.len() != 4 {
                continue;
            }
            let ch: Vec<Option<&u32>> = faces.iter().map(|&f| chart.get(f)).collect();
            if ch.iter().any(|c| c.is_none() || *c != ch[0]) {
                continue;
            }
            let fr4: Vec<(DVec3, DVec3)> = ids.iter().filter_map(|&i| frame(fr, i as usize)).collect();
            if fr4.len() != 4 {
                continue;
            }
            let mut turn = 0.0;
            let mut ok = true;
            for k in 0..4 {
                let ((ta, na), (tb, nb)) = (fr4[k], fr4[(k + 1) % 4]);
                let Some(t) = transport(ta, na, nb) else { ok = false; break };
                turn += nb.dot(t.cross(tb)).atan2(t.dot(tb));
            }
            let winding = (turn / TAU).round() as i32;
            if !ok || winding == 0 {
                continue;
            }
            let Some(sign) = uv_sign(faces[0]) else { continue };
            // The loop runs clockwise in UV (image rows grow downwards while v grows upwards).
            let index = -(sign as i32) * winding;
            let mut c = DVec3::ZERO;
            for &i in &ids {
                let i = i as usize;
                c += pos.get(3 * i..3 * i + 3).map(|s| DVec3::new(s[0], s[1], s[2])).unwrap_or(DVec3::NAN);
            }
            out.push(TexelSingularity { pixel: [x as u32, y as u32], index, position: c / 4.0 });
        }
    }
    Ok(out)
}

/// Most singular points listed one by one in `inspect`'s JSON (the count covers all).
pub const LISTED: usize = 200;

/// The `tangent_field` object of `inspect`'s summary.
pub fn summary_json(rough: &[f64], sing: &[TexelSingularity]) -> serde_json::Value {
    let sum: i64 = sing.iter().map(|s| s.index as i64).sum();
    let points: Vec<_> = sing
        .iter()
        .take(LISTED)
        .map(|s| json!({ "pixel": s.pixel, "index": s.index, "position": s.position.to_array() }))
        .collect();
    json!({
        "roughness_deg": rough.iter().map(|r| if r.is_finite() { json!(r) } else { json!(null) }).collect::<Vec<_>>(),
        "roughness_definition": "mean angle (degrees) between T of neighbouring items of the level's graph after minimal-rotation transport into a common tangent plane",
        "singularities": {
            "count": sing.len(),
            "index_sum": sum,
            "positive": sing.iter().filter(|s| s.index > 0).count(),
            "negative": sing.iter().filter(|s| s.index < 0).count(),
            "points": points,
            "listed": points_len(sing.len()),
        },
    })
}

fn points_len(n: usize) -> usize {
    n.min(LISTED)
}
