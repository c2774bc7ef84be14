//! The invariants of a precompute file beyond its framing: what [`super::Precompute::open`]
//! checks, in one linear pass, after the header, the section table and the payload hash, so that
//! a file whose hashes are consistent but whose content is not (written by another tool, or by a
//! bug) is refused with the broken invariant named instead of reaching an engine.
//!
//! The engine-facing tables (taps, weights, backward tables, poolings, `texel_pixel`) are checked
//! by [`crate::tables::SurfaceTables::validate`]; this module checks the header dimensions
//! against their limit and the `meta` record, and the sections only `inspect`, the GLB writer
//! and the exporters read: per-texel geometry, graphs, representatives, charts, texel sizes, and
//! the gutter that synth's texture writer reads.
//! Only layout and ranges are checked here, not the values of a rule (frames, border placement).

use super::Precompute;
use crate::limits::Limits;
use crate::tables::{CORNERS, TAPS};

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
    check_gutter(p, n0)
}

/// Largest |Σ weights − 1| of a gutter pixel's kept corners (f32 weights renormalized in f64,
/// then rounded: a few ulps off 1).
const GUTTER_WEIGHT_SUM_EPS: f32 = 1e-5;

/// The `gutter_*` sections (what synth's writer reads for the unused pixels around the charts):
/// the three agree in length with each other and with `meta`'s `gutter_pixels`; pixels lie on
/// the image, in strictly ascending row-major order (so none twice) and none is a used texel;
/// each pixel's corners are texels (index < N), weights finite in [0, 1], 0 with index 0 for a
/// dropped corner, and the kept ones sum to 1.
pub fn check_gutter(p: &Precompute, n0: u64) -> Result<(), Broken> {
    let t = p.tables();
    let (w, h) = (t.width as u64, t.height as u64);
    let rows = |name: &str, cols: u64| -> Result<u64, Broken> {
        let s = p.info(name).map(|s| s.shape.clone()).ok_or_else(|| format!("missing section {name}"))?;
        if s.len() != 2 || s[1] != cols {
            return Err(format!("section {name}: shape {s:?}, expected [G, {cols}]"));
        }
        Ok(s[0])
    };
    let g = rows("gutter_pixel", 2)?;
    for name in ["gutter_tap_index", "gutter_tap_weight"] {
        if rows(name, CORNERS as u64)? != g {
            return Err(format!("section {name}: {} rows for {g} gutter pixels", rows(name, CORNERS as u64)?));
        }
    }
    let meta = p.meta().get("gutter_pixels").and_then(|v| v.as_u64());
    if meta != Some(g) {
        return Err(format!("{g} gutter pixels but meta's gutter_pixels is {}", meta.map_or("missing".into(), |m| m.to_string())));
    }
    let px = p.get::<u32>("gutter_pixel").map_err(|_| "section gutter_pixel: not u32".to_string())?;
    let ix = p.get::<u32>("gutter_tap_index").map_err(|_| "section gutter_tap_index: not u32".to_string())?;
    let wt = p.get::<f32>("gutter_tap_weight").map_err(|_| "section gutter_tap_weight: not f32".to_string())?;
    // Used pixels, one bit each (texel_pixel was checked in range and without repeats).
    let mut used = vec![0u64; (w * h).div_ceil(64) as usize];
    for q in t.texel_pixel {
        let i = q[1] as u64 * w + q[0] as u64;
        used[(i / 64) as usize] |= 1 << (i % 64);
    }
    let mut prev: Option<u64> = None;
    for k in 0..g as usize {
        let (x, y) = (px[2 * k] as u64, px[2 * k + 1] as u64);
        if x >= w || y >= h {
            return Err(format!("gutter_pixel[{k}] = ({x}, {y}) off the {w}x{h} image"));
        }
        let i = y * w + x;
        if prev.is_some_and(|j| i <= j) {
            return Err(format!("gutter_pixel[{k}] = ({x}, {y}): not in strictly ascending row-major order"));
        }
        prev = Some(i);
        if used[(i / 64) as usize] >> (i % 64) & 1 == 1 {
            return Err(format!("gutter_pixel[{k}] = ({x}, {y}) is a used texel"));
        }
        let mut sum = 0.0f32;
        for j in 0..CORNERS {
            let (c, cw) = (ix[CORNERS * k + j], wt[CORNERS * k + j]);
            if !(cw.is_finite() && (0.0..=1.0).contains(&cw)) {
                return Err(format!("gutter_tap_weight[{k}][{j}] = {cw} outside [0, 1]"));
            }
            if c as u64 >= n0 || (cw == 0.0 && c != 0) {
                return Err(format!("gutter_tap_index[{k}][{j}] = {c} (weight {cw}): out of range ({n0} texels) or a dropped corner not 0"));
            }
            sum += cw;
        }
        if (sum - 1.0).abs() > GUTTER_WEIGHT_SUM_EPS {
            return Err(format!("gutter pixel {k}'s corner weights sum to {sum}, not 1"));
        }
    }
    Ok(())
}
