//! Which texels a UV layout covers: the two rules of the crate, stated here once.
//!
//! Texel (x, y) of a W×H texture is the square `[x, x+1] × [y, y+1]` in pixel coordinates
//! `(u·W, (1−v)·H)` (row 0 at the top, see DEVELOPERS.md); texels outside the texture never
//! count.
//!
//! **The coverage rule (used texels).** A texel is *used* when some triangle's UV footprint
//! overlaps its square with positive area (separating-axis test with strict inequalities:
//! [`overlaps`]). These are exactly precompute's used texels (`precompute::texels::rasterize`),
//! border texels included (a used texel whose centre lies outside every triangle; precompute
//! continues the chart's surface past its border to place it), and exactly what unwrap's
//! `utilization` counts ([`used_mask`]: used texels / N²). Every point inside a UV triangle lies
//! in a used texel and every point of a chart in the closure of one; a square that a chart only
//! touches along a pixel edge or at a corner is not used (on a pixel-aligned layout that would
//! add a ring of texels outside every chart), and a triangle of zero UV area uses none. Unused
//! pixels that a renderer's bilinear filter reads (precompute's gutter) are not used texels.
//!
//! **The touch rule (packing checks).** Stricter for the packer: a texel is *touched* by a
//! triangle when the triangle's closed UV footprint touches the texel's closed square, sharing
//! only an edge or a corner included, and a triangle of zero UV area touches what its segment or
//! point touches ([`for_each_texel`]). Touched ⊇ used. unwrap's packer and
//! `unwrap::atlas::check_packing` use it for overlap and padding, so two charts that merely
//! touch one texel already conflict. Contacts are decided with a tolerance of [`CONTACT_EPS`]
//! texels: a triangle that touches a texel exactly at an edge or corner is counted even when
//! rounding puts the computed contact a hair outside, so the rule stays conservative in floating
//! point. Per texel row, the triangle clipped to the row's closed strip is a convex polygon; the
//! texels of that row it touches are exactly those whose x-interval meets the polygon's x-range.

use glam::DVec2;

/// Contact tolerance of the touch rule, in texels (see the module docs).
pub const CONTACT_EPS: f64 = 1e-9;

/// Touch rule: call `texel(x, y)` for every texel of a `width`×`height` texture that the closed
/// UV triangle `uv` touches (each texel once, rows top to bottom). Texels outside the texture are skipped.
pub fn for_each_texel(uv: [DVec2; 3], width: u32, height: u32, texel: impl FnMut(u32, u32)) {
    let (w, h) = (width as f64, height as f64);
    for_each_texel_px(uv.map(|t| DVec2::new(t.x * w, (1.0 - t.y) * h)), width, height, texel)
}

/// [`for_each_texel`] for a triangle already in pixel coordinates (x right, y down, texel
/// (x, y) is the square `[x, x+1] × [y, y+1]`).
pub fn for_each_texel_px(p: [DVec2; 3], width: u32, height: u32, mut texel: impl FnMut(u32, u32)) {
    let (w, h) = (width as f64, height as f64);
    if !p.iter().all(|q| q.is_finite()) || width == 0 || height == 0 {
        return;
    }
    let min_y = p[0].y.min(p[1].y).min(p[2].y);
    let max_y = p[0].y.max(p[1].y).max(p[2].y);
    // Rows [y, y+1] with y ≤ max_y and y+1 ≥ min_y.
    let e = CONTACT_EPS;
    let y_first = (((min_y - e).ceil() - 1.0).max(0.0)) as i64;
    let y_last = ((max_y + e).floor()).min(h - 1.0) as i64;
    for y in y_first..=y_last {
        let (y0, y1) = (y as f64 - e, y as f64 + 1.0 + e);
        let Some((x_lo, x_hi)) = strip_x_range(&p, y0, y1) else { continue };
        let x_first = (((x_lo - e).ceil() - 1.0).max(0.0)) as i64;
        let x_last = ((x_hi + e).floor()).min(w - 1.0) as i64;
        for x in x_first..=x_last {
            texel(x as u32, y as u32);
        }
    }
}

/// The x-range of the triangle `p` clipped to the closed strip `y0 ≤ y ≤ y1`, if they meet.
fn strip_x_range(p: &[DVec2; 3], y0: f64, y1: f64) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut add = |x: f64| {
        lo = lo.min(x);
        hi = hi.max(x);
    };
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        if a.y >= y0 && a.y <= y1 {
            add(a.x);
        }
        // Where the edge crosses each strip line (strictly between its end heights).
        for yl in [y0, y1] {
            if (a.y < yl && b.y > yl) || (a.y > yl && b.y < yl) {
                let t = (yl - a.y) / (b.y - a.y);
                add(a.x + t * (b.x - a.x));
            }
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Coverage rule: whether triangle `t` (pixel coordinates) overlaps the square
/// `[x, x+1] × [y, y+1]` with positive area (strict separating-axis test on the square's axes
/// and the triangle's edge normals).
pub fn overlaps(t: &[DVec2; 3], x: f64, y: f64) -> bool {
    let (minx, maxx) = (t[0].x.min(t[1].x).min(t[2].x), t[0].x.max(t[1].x).max(t[2].x));
    let (miny, maxy) = (t[0].y.min(t[1].y).min(t[2].y), t[0].y.max(t[1].y).max(t[2].y));
    if maxx <= x || minx >= x + 1.0 || maxy <= y || miny >= y + 1.0 {
        return false;
    }
    let sq = [DVec2::new(x, y), DVec2::new(x + 1.0, y), DVec2::new(x, y + 1.0), DVec2::new(x + 1.0, y + 1.0)];
    for e in 0..3 {
        let a = t[e];
        let b = t[(e + 1) % 3];
        let nrm = (b - a).perp();
        if nrm == DVec2::ZERO {
            return false; // zero-length edge: the triangle has no area
        }
        let tv = [nrm.dot(t[0]), nrm.dot(t[1]), nrm.dot(t[2])];
        let (tmin, tmax) = (tv[0].min(tv[1]).min(tv[2]), tv[0].max(tv[1]).max(tv[2]));
        let sv = sq.map(|p| nrm.dot(p));
        let (smin, smax) = (sv.iter().cloned().fold(f64::INFINITY, f64::min), sv.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
        if tmax <= smin || tmin >= smax {
            return false;
        }
    }
    true
}

/// Coverage rule: the texels of a `width`×`height` texture that triangle `t` (pixel
/// coordinates) may overlap with positive area, as inclusive ranges `[x0, x1, y0, y1]`: the
/// texels its open bounding box meets. `None` for a non-finite triangle or one outside the
/// texture.
pub fn used_bounds(t: &[DVec2; 3], width: u32, height: u32) -> Option<[u32; 4]> {
    if t.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let minx = t[0].x.min(t[1].x).min(t[2].x).floor().max(0.0);
    let maxx = (t[0].x.max(t[1].x).max(t[2].x).ceil() - 1.0).min(width as f64 - 1.0);
    let miny = t[0].y.min(t[1].y).min(t[2].y).floor().max(0.0);
    let maxy = (t[0].y.max(t[1].y).max(t[2].y).ceil() - 1.0).min(height as f64 - 1.0);
    if maxx < minx || maxy < miny {
        return None;
    }
    Some([minx as u32, maxx as u32, miny as u32, maxy as u32])
}

/// Coverage rule: call `texel(x, y)` for every texel in the rows `rows` of a `width`×`height`
/// texture that triangle `t` (pixel coordinates) uses ([`overlaps`]), row by row, x ascending.
pub fn for_each_used_texel_px(
    t: &[DVec2; 3],
    width: u32,
    height: u32,
    rows: std::ops::Range<u32>,
    mut texel: impl FnMut(u32, u32),
) {
    let Some([x0, x1, y0, y1]) = used_bounds(t, width, height) else { return };
    if rows.is_empty() {
        return;
    }
    for y in y0.max(rows.start)..=y1.min(rows.end - 1) {
        for x in x0..=x1 {
            if overlaps(t, x as f64, y as f64) {
                texel(x, y);
            }
        }
    }
}

/// Coverage rule: per texel of a `width`×`height` texture (row-major), whether the mesh uses
/// it: precompute's used texels, what unwrap's `utilization` counts.
pub fn used_mask(mesh: &super::Mesh, width: u32, height: u32) -> Vec<bool> {
    let mut used = vec![false; width as usize * height as usize];
    if mesh.has_uvs() {
        let (w, h) = (width as f64, height as f64);
        for f in 0..mesh.triangles.len() {
            let t = mesh.uv_corners(f).map(|q| DVec2::new(q.x * w, (1.0 - q.y) * h));
            for_each_used_texel_px(&t, width, height, 0..height, |x, y| used[y as usize * width as usize + x as usize] = true);
        }
    }
    used
}
