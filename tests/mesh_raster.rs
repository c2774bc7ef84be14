//! The shared conservative coverage rule against a brute-force reference: a texel is covered
//! when the closed triangle and the closed texel square intersect (separating-axis test).

use glam::DVec2;
use proptest::prelude::*;
use surftex::mesh::raster;

/// Closed triangle ∩ closed square [x,x+1]×[y,y+1] ≠ ∅ (pixel space), by separating axes.
fn touches(p: [DVec2; 3], x: f64, y: f64) -> bool {
    let sq = [DVec2::new(x, y), DVec2::new(x + 1.0, y), DVec2::new(x + 1.0, y + 1.0), DVec2::new(x, y + 1.0)];
    let mut axes = vec![DVec2::X, DVec2::Y];
    for i in 0..3 {
        let e = p[(i + 1) % 3] - p[i];
        axes.push(DVec2::new(-e.y, e.x));
    }
    for a in axes {
        if a == DVec2::ZERO {
            continue;
        }
        let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
        for q in p {
            t0 = t0.min(a.dot(q));
            t1 = t1.max(a.dot(q));
        }
        let (mut s0, mut s1) = (f64::INFINITY, f64::NEG_INFINITY);
        for q in sq {
            s0 = s0.min(a.dot(q));
            s1 = s1.max(a.dot(q));
        }
        if t1 < s0 || s1 < t0 {
            return false;
        }
    }
    // A degenerate triangle (segment) needs the segment's own normal axis too.
    let e = p[1] - p[0];
    let f = p[2] - p[0];
    if e.perp_dot(f) == 0.0 {
        let d = if e.length_squared() >= f.length_squared() { e } else { f };
        if d != DVec2::ZERO {
            let n = d.perp();
            let t = n.dot(p[0]);
            let (mut s0, mut s1) = (f64::INFINITY, f64::NEG_INFINITY);
            for q in sq {
                s0 = s0.min(n.dot(q));
                s1 = s1.max(n.dot(q));
            }
            if t < s0 || t > s1 {
                return false;
            }
        }
    }
    true
}

fn compare(p: [DVec2; 3], w: u32, h: u32) {
    let mut got = vec![0u8; (w * h) as usize];
    // Pixel → uv for the uv entry point.
    let uv = p.map(|q| DVec2::new(q.x / w as f64, 1.0 - q.y / h as f64));
    raster::for_each_texel(uv, w, h, |x, y| got[(y * w + x) as usize] += 1);
    for y in 0..h {
        for x in 0..w {
            let want = touches(p, x as f64, y as f64) as u8;
            assert_eq!(got[(y * w + x) as usize], want, "texel ({x},{y}) of {p:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    /// Corners on a 1/8-texel grid: every arithmetic step is exact, so edge and corner
    /// contacts (the cases a conservative rule must get right) are decided exactly.
    #[test]
    fn matches_the_reference_on_grid_corners(c in prop::array::uniform6(-16i32..=80)) {
        let p = [0, 1, 2].map(|i| DVec2::new(c[2 * i] as f64 / 8.0, c[2 * i + 1] as f64 / 8.0));
        compare(p, 9, 7);
    }
}

#[test]
fn edge_and_corner_contacts_count() {
    // A triangle with a corner exactly on a texel corner touches all four texels around it.
    // (2,2) is a texel corner; (1.5,1) lies on a horizontal and (1,1.5) on a vertical texel edge.
    let p = [DVec2::new(2.0, 2.0), DVec2::new(1.5, 1.0), DVec2::new(1.0, 1.5)];
    let mut hit = Vec::new();
    let uv = p.map(|q| DVec2::new(q.x / 4.0, 1.0 - q.y / 4.0));
    raster::for_each_texel(uv, 4, 4, |x, y| hit.push((x, y)));
    hit.sort();
    // Its corners on texel edges also touch the texels beyond those edges.
    assert_eq!(hit, vec![(0, 1), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)]);
    // A point-like (zero-area) triangle still covers the texel it lies in.
    let mut n = 0;
    raster::for_each_texel([DVec2::new(0.35, 0.35); 3], 10, 10, |_, _| n += 1);
    assert_eq!(n, 1);
}
