//! The conservative UV coverage rule shared by `unwrap` (overlap check, utilisation) and
//! `precompute` (which texels are used):
//!
//! **A texel is covered by a triangle when the triangle's closed UV footprint touches the
//! texel's closed square.** Texel (x, y) of a W×H texture is the square
//! `[x, x+1] × [y, y+1]` in pixel coordinates `(u·W, (1−v)·H)` (row 0 at the top, see
//! DEVELOPERS.md). Touching includes sharing only an edge or a corner, so every surface point
//! (including chart boundaries) maps into a covered texel, and a triangle whose UV area is zero
//! still covers the texels its segment or point touches.
//!
//! Contacts are decided with a tolerance of [`CONTACT_EPS`] texels: a triangle that touches a
//! texel exactly at an edge or corner is counted even when rounding puts the computed contact
//! a hair outside, so the rule stays conservative in floating point.
//!
//! Per texel row, the triangle clipped to the row's closed strip is a convex polygon; the texels
//! of that row it touches are exactly those whose x-interval meets the polygon's x-range.

use glam::DVec2;

/// Contact tolerance, in texels (see the module docs).
pub const CONTACT_EPS: f64 = 1e-9;

/// Call `texel(x, y)` for every texel of a `width`×`height` texture that the closed UV triangle
/// `uv` touches (each texel once, rows top to bottom). Texels outside the texture are skipped.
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

/// Per texel, how many triangles of the mesh touch it (row-major, `width`×`height`).
pub fn coverage_counts(mesh: &super::Mesh, width: u32, height: u32) -> Vec<u32> {
    let mut counts = vec![0u32; width as usize * height as usize];
    if mesh.has_uvs() {
        for f in 0..mesh.triangles.len() {
            for_each_texel(mesh.uv_corners(f), width, height, |x, y| {
                counts[y as usize * width as usize + x as usize] += 1
            });
        }
    }
    counts
}
