//! The dot measure on textures painted without synthesis onto a flat isometric grid's texels:
//! round dots of a known radius must measure aspect ≈ 1 and that radius with no spread;
//! ellipses of axes 2:1 must measure aspect ≈ 2; two radii must show the spread.

use surftex::measure::dots;
use surftex::precompute::{self, Params, TangentRule};

const RES: u32 = 96;

/// Dark ellipses (semi-axes a·r, r/a in texels) on a light ground, on a lattice of pitch 24
/// texels; `radius(k)` per dot.
fn paint(c: &precompute::Computed, a: f64, radius: impl Fn(usize) -> f64) -> Vec<f32> {
    let s = c.texel_size[0];
    c.texel_position
        .iter()
        .flat_map(|p| {
            let (x, y) = (p.x / s, p.y / s);
            let (ci, cj) = ((x / 24.0).floor(), (y / 24.0).floor());
            let r = radius((ci + 4.0 * cj) as usize);
            let (dx, dy) = (x - (ci * 24.0 + 12.0), y - (cj * 24.0 + 12.0));
            let inside = (dx / (a * r)).powi(2) + (dy * a / r).powi(2) <= 1.0;
            if inside { [0.1f32; 3] } else { [0.9f32; 3] }
        })
        .collect()
}

#[test]
fn dots_of_known_shape_and_size() {
    let mesh = precompute::shapes::grid(8, 1.0);
    let c = precompute::compute(&mesh, &Params { width: RES, height: RES, levels: 1, tangents: TangentRule::Paper }).unwrap();
    let g = &c.graphs[0];
    let m = |col: &[f32]| dots::measure(&c.texel_position, &g.offsets, &g.neighbours, col, c.texel_size[0]);

    let round = m(&paint(&c, 1.0, |_| 6.0));
    eprintln!("round: {round:?}");
    assert_eq!(round.dots, 16);
    assert!(round.dark_dots);
    assert!((round.median_aspect - 1.0).abs() < 0.03, "{round:?}");
    assert!((round.mean_radius - 6.0).abs() < 0.3, "{round:?}");
    assert!(round.radius_cv < 0.02, "{round:?}");

    let long = m(&paint(&c, 2f64.sqrt(), |_| 5.0));
    eprintln!("2:1 ellipses: {long:?}");
    assert!((long.median_aspect - 2.0).abs() < 0.1, "{long:?}");

    let mixed = m(&paint(&c, 1.0, |k| if k % 2 == 0 { 4.0 } else { 8.0 }));
    eprintln!("radii 4 and 8: {mixed:?}");
    assert!((mixed.radius_cv - 1.0 / 3.0).abs() < 0.05, "{mixed:?}");
}
