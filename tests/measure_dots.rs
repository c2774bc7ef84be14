//! The dot measure on textures painted without synthesis onto a flat isometric grid's texels:
//! round dots of a known radius must measure aspect ≈ 1 and that radius with no spread;
//! ellipses of axes 2:1 must measure aspect ≈ 2; two radii must show the spread.

mod synth_util;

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

/// Round dots painted through the texel positions of a closed curved mesh with many charts
/// (spot unwrapped at 128²): 3D balls of radius 3.5 s around centres at least 11 s apart, cut
/// by the surface. Small against the curvature almost everywhere, so the median aspect must be
/// near 1 (within 0.08: see below); and a dot cut by a seam must count once, whole (the texel graph joins
/// texels across seams), so the dots found are exactly the centres.
#[test]
fn round_dots_on_a_curved_mesh_with_seams() {
    let spot = surftex::mesh::load(&synth_util::asset("meshes/spot.obj")).unwrap();
    let rr: f64 = std::env::var("DOT_R").ok().and_then(|v| v.parse().ok()).unwrap_or(3.5);
    let res: u32 = std::env::var("DOT_RES").ok().and_then(|v| v.parse().ok()).unwrap_or(128);
    let un = surftex::unwrap::unwrap_mesh(&spot, &surftex::unwrap::UnwrapOptions { resolution: 128, ..Default::default() }).unwrap();
    let mesh = if std::env::var("DOT_GRID").is_ok() { precompute::shapes::grid(8, 1.0) } else { un.mesh.clone() };
    let c = precompute::compute(&mesh, &Params { width: res, height: res, levels: 1, tangents: TangentRule::Paper }).unwrap();
    let s = c.texel_size[0];
    let (r, pitch) = (rr * s, 3.2 * rr * s);
    let mut centres: Vec<glam::DVec3> = Vec::new();
    for &p in &c.texel_position {
        if centres.iter().all(|q| q.distance(p) >= pitch) {
            centres.push(p);
        }
    }
    let colours: Vec<f32> = c.texel_position.iter().flat_map(|p| if centres.iter().any(|q| q.distance(*p) <= r) { [0.1f32; 3] } else { [0.9f32; 3] }).collect();
    let g = &c.graphs[0];
    let dir = tempfile::tempdir().unwrap();
    let params = Params { width: res, height: res, levels: 1, tangents: TangentRule::Paper };
    let dest = dir.path().join("t.stp");
    precompute::file::write(&dest, "k", "u", &params, &c).unwrap();
    let counted: Vec<bool> = surftex::synth::ties::continued(&precompute::Precompute::open(&dest).unwrap()).unwrap().iter().map(|&c| !c).collect();
    let all = dots::measure(&c.texel_position, &g.offsets, &g.neighbours, &colours, s);
    eprintln!("every texel counted: {all:?}");
    let d = dots::measure_counting(&c.texel_position, &g.offsets, &g.neighbours, &colours, s, &counted);
    eprintln!("{} centres: {d:?}", centres.len());

    assert!(centres.len() >= 40);
    assert_eq!(d.dots, centres.len(), "{d:?}");
    // Measured: 1.095 counting every texel, 1.063 without the continued border texels (the
    // rest: dots of 3.5 s on charts a few dots wide at 128²; 1.04 at 256² counting every texel).
    assert!((d.median_aspect - 1.0).abs() < 0.08, "{d:?}");
    assert!(d.median_aspect < all.median_aspect, "the duplicates across seams should stretch dots: {d:?} vs {all:?}");
}
