//! The invariants of a precompute file beyond its framing: what [`super::Precompute::open`]
//! checks, in one linear pass, after the header, the section table and the payload hash, so that
//! a file whose hashes are consistent but whose content is not (written by another tool, or by a
//! bug) is refused with the broken invariant named instead of reaching an engine.
//!
//! The engine-facing tables (taps, weights, backward tables, poolings, `texel_pixel`) are checked
//! by [`crate::tables::SurfaceTables::validate`]; this module checks the header dimensions
//! against their limit and the `meta` record, and the sections only `inspect`, the GLB writer
//! and the exporters read: per-texel geometry, graphs, representatives, charts, texel sizes.
//! Only layout and ranges are checked here, not the values of a rule (frames, border placement).

use super::Precompute;
use crate::limits::Limits;
use crate::tables::TAPS;

/// The broken invariant, in words (the caller adds the file name).
pub type Broken = String;

/// Header dimensions: bounded (a huge W×H would be allocated by synth), consistent with the
/// `meta` record (which the hashes cover independently of the header fields).
pub fn check_dimensions(p: &Precompute, limits: &Limits) -> Result<(), Broken> {
    let h = p.header();
    let max = limits.tables_dim;
    if h.width == 0 || h.height == 0 || h.width as u64 > max || h.height as u64 > max {
        return Err(format!(
            "dimensions {}x{} outside 1..={max} (limit {}; raise it with {}=N)",
            h.width,
            h.height,
            Limits::TABLES_DIM.name,
            Limits::TABLES_DIM.env
        ));
    }
    let meta = p.meta();
    let dim = |k: &str| meta.get(k).and_then(|v| v.as_u64());
    if dim("width") != Some(h.width as u64) || dim("height") != Some(h.height as u64) {
        return Err(format!(
            "header says {}x{} but meta says {}x{}",
            h.width,
            h.height,
            dim("width").map_or("?".into(), |v| v.to_string()),
            dim("height").map_or("?".into(), |v| v.to_string())
        ));
    }
    if dim("levels") != Some(h.levels as u64) {
        return Err(format!("header says {} levels but meta does not agree", h.levels));
    }
    Ok(())
}

/// Every non-engine section: shapes against the level counts, indices in range, CSR offsets
/// monotone, floats finite.
pub fn check_sections(p: &Precompute) -> Result<(), Broken> {
    let t = p.tables();
    let n0 = t.texel_pixel.len() as u64;
    let levels = t.levels.len();
    let shape = |name: &str| p.info(name).map(|s| s.shape.clone()).ok_or_else(|| format!("missing section {name}"));
    let want = |name: &str, dims: &[u64]| -> Result<(), Broken> {
        let s = shape(name)?;
        if s != dims {
            return Err(format!("section {name}: shape {s:?}, expected {dims:?}"));
        }
        Ok(())
    };
    let u32s = |name: &str| p.get::<u32>(name).map_err(|_| format!("section {name}: not u32"));
    let f64s = |name: &str| p.get::<f64>(name).map_err(|_| format!("section {name}: not f64"));
    let f32s = |name: &str| p.get::<f32>(name).map_err(|_| format!("section {name}: not f32"));

    // Mesh: positions and UVs finite (indices were range-checked at open).
    let faces = shape("mesh_triangles")?[0];
    for name in ["mesh_positions", "mesh_uvs"] {
        if f64s(name)?.iter().any(|x| !x.is_finite()) {
            return Err(format!("section {name}: non-finite coordinate"));
        }
    }
    // Charts: one per face, numbered 0.. in order of each chart's lowest face.
    want("mesh_face_chart", &[faces])?;
    let mut next = 0u32;
    for (f, &c) in u32s("mesh_face_chart")?.iter().enumerate() {
        if c > next {
            return Err(format!("mesh_face_chart[{f}] = {c}: chart ids must be numbered by lowest face (next is {next})"));
        }
        if c == next {
            next += 1;
        }
    }
    // Per-texel geometry.
    want("texel_triangle", &[n0])?;
    if let Some((i, &f)) = u32s("texel_triangle")?.iter().enumerate().find(|&(_, &f)| f as u64 >= faces) {
        return Err(format!("texel_triangle[{i}] = {f} out of range ({faces} faces)"));
    }
    want("texel_barycentric", &[n0, 3])?;
    want("texel_position", &[n0, 3])?;
    for name in ["texel_barycentric", "texel_position"] {
        if f64s(name)?.iter().any(|x| !x.is_finite()) {
            return Err(format!("section {name}: non-finite value"));
        }
    }
    want("texel_frame", &[n0, 3, 3])?;
    if f32s("texel_frame")?.iter().any(|x| !x.is_finite()) {
        return Err("section texel_frame: non-finite value".into());
    }
    // Landings are NaN where a walk failed (by design); only the shape is an invariant.
    want("level0_landing", &[n0, TAPS as u64 - 1, 3])?;
    want("texel_size", &[levels as u64])?;
    if let Some(s) = f64s("texel_size")?.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        return Err(format!("texel_size {s} is not a positive finite number"));
    }
    // Per level: graph (CSR over the level's items) and representatives (level-0 texels).
    for (l, lv) in t.levels.iter().enumerate() {
        let n = lv.count as u64;
        let offsets = u32s(&format!("level{l}_graph_offsets"))?;
        let neighbours = u32s(&format!("level{l}_graph_neighbours"))?;
        if offsets.len() as u64 != n + 1
            || offsets[0] != 0
            || offsets.windows(2).any(|w| w[0] > w[1])
            || offsets[offsets.len() - 1] as usize != neighbours.len()
        {
            return Err(format!("level{l}_graph_offsets: not monotone CSR offsets over {n} items"));
        }
        if let Some(&j) = neighbours.iter().find(|&&j| j as u64 >= n) {
            return Err(format!("level{l}_graph_neighbours: neighbour {j} out of range ({n} items)"));
        }
        let reps = u32s(&format!("level{l}_representative"))?;
        if reps.len() as u64 != n {
            return Err(format!("level{l}_representative: {} entries for {n} items", reps.len()));
        }
        if let Some(&r) = reps.iter().find(|&&r| r as u64 >= n0) {
            return Err(format!("level{l}_representative: texel {r} out of range ({n0} texels)"));
        }
    }
    Ok(())
}
