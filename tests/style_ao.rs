//! Ambient occlusion against closed-form values (cosine-weighted view factors), each within a
//! few standard deviations of the Monte-Carlo estimate of the sample count.

use glam::DVec3;
use surftex::ao::{AoOptions, Occluder};

/// Two triangles of the axis-aligned rectangle with corners `o`, `o + u`, `o + u + v`, `o + v`.
fn quad(pos: &mut Vec<DVec3>, tris: &mut Vec<[u32; 3]>, o: DVec3, u: DVec3, v: DVec3) {
    let b = pos.len() as u32;
    pos.extend([o, o + u, o + u + v, o + v]);
    tris.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
}

/// Mean AO over `points` (normal +z) and the standard deviation of that mean for plain Monte
/// Carlo with `rays` per point (the stratified estimate is at least this good).
fn mean_ao(occ: &Occluder, points: &[DVec3], rays: usize) -> (f64, f64) {
    let normals = vec![DVec3::Z; points.len()];
    let ao = occ.bake(points, &normals, 1e-4, &AoOptions { rays, seed: 3 });
    let mean = ao.iter().map(|&a| a as f64).sum::<f64>() / ao.len() as f64;
    let sigma = (mean * (1.0 - mean) / (rays * points.len()) as f64).sqrt().max(1e-4);
    (mean, sigma)
}

fn floor(pos: &mut Vec<DVec3>, tris: &mut Vec<[u32; 3]>, half: f64) {
    quad(pos, tris, DVec3::new(-half, -half, 0.0), DVec3::new(2.0 * half, 0.0, 0.0), DVec3::new(0.0, 2.0 * half, 0.0));
}

#[test]
fn open_plane_is_unoccluded() {
    let (mut pos, mut tris) = (Vec::new(), Vec::new());
    floor(&mut pos, &mut tris, 100.0);
    let occ = Occluder::new(&pos, &tris);
    let points: Vec<DVec3> = (0..50).map(|i| DVec3::new(i as f64 - 25.0, 0.3 * i as f64 - 7.0, 0.0)).collect();
    let ao = occ.bake(&points, &vec![DVec3::Z; points.len()], 1e-4, &AoOptions { rays: 64, seed: 0 });
    assert!(ao.iter().all(|&a| a == 1.0), "{ao:?}");
    // Facing the plane (normal −z, a point just above it), everything is occluded.
    let down = occ.bake(&[DVec3::new(0.0, 0.0, 0.5)], &[-DVec3::Z], 1e-4, &AoOptions { rays: 64, seed: 0 });
    assert_eq!(down, vec![0.0]);
}

#[test]
fn foot_of_a_wall() {
    // A wall of height h at distance d, long along y: the occluded fraction is the view factor
    // of an infinitely long strip, F = (1 − d/√(d² + h²)) / 2.
    for (h, d) in [(1.0f64, 1.0f64), (2.0, 0.5), (0.5, 2.0)] {
        let (mut pos, mut tris) = (Vec::new(), Vec::new());
        floor(&mut pos, &mut tris, 2000.0);
        let l = 2000.0;
        quad(&mut pos, &mut tris, DVec3::new(d, -l, 0.0), DVec3::new(0.0, 2.0 * l, 0.0), DVec3::new(0.0, 0.0, h));
        let occ = Occluder::new(&pos, &tris);
        let points: Vec<DVec3> = (0..64).map(|i| DVec3::new(0.0, i as f64 * 0.37 - 12.0, 0.0)).collect();
        let (ao, sigma) = mean_ao(&occ, &points, 256);
        let exact = 1.0 - 0.5 * (1.0 - d / (d * d + h * h).sqrt());
        assert!((ao - exact).abs() < 4.0 * sigma + 2e-3, "h {h}, d {d}: AO {ao}, exact {exact} (σ {sigma})");
    }
}

#[test]
fn centre_of_a_dome_with_an_opening() {
    // A hemisphere over the point with its polar cap (θ < θ0) cut away: the escaping fraction
    // of the cosine-weighted hemisphere is sin²θ0.
    for theta0 in [30f64.to_radians(), 45f64.to_radians(), 70f64.to_radians()] {
        let (seg, rings) = (256usize, 64usize);
        let mut pos = Vec::new();
        let mut tris = Vec::new();
        for r in 0..=rings {
            let th = theta0 + (std::f64::consts::FRAC_PI_2 - theta0) * r as f64 / rings as f64;
            for s in 0..seg {
                let ph = std::f64::consts::TAU * s as f64 / seg as f64;
                pos.push(DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
            }
        }
        for r in 0..rings as u32 {
            for s in 0..seg as u32 {
                let (a, b) = (r * seg as u32 + s, r * seg as u32 + (s + 1) % seg as u32);
                let (c, d) = (a + seg as u32, b + seg as u32);
                tris.extend([[a, b, d], [a, d, c]]);
            }
        }
        let occ = Occluder::new(&pos, &tris);
        let (ao, sigma) = mean_ao(&occ, &[DVec3::ZERO], 16384);
        let exact = theta0.sin().powi(2);
        // The opening is a polygon inscribed in the circle: slightly smaller (relative (π/seg)²).
        assert!((ao - exact).abs() < 4.0 * sigma + 1e-3, "θ0 {theta0}: AO {ao}, exact {exact} (σ {sigma})");
    }
}

/// The point's distance from the two walls of the corner.
const CORNER_GAP: f64 = 1e-3;

#[test]
fn corner_of_an_open_box() {
    // At the floor corner of a box (a × b floor, height c, open top), rays escape only through
    // the top: the view factor from a point below a corner of a parallel a × b rectangle at
    // distance c, F = (1/2π)[A/√(1+A²)·atan(B/√(1+A²)) + B/√(1+B²)·atan(A/√(1+B²))].
    for (a, b, c) in [(1.0f64, 1.0f64, 1.0f64), (2.0, 1.0, 0.5), (1.0, 1.0, 3.0)] {
        let (mut pos, mut tris) = (Vec::new(), Vec::new());
        let (x, y, z) = (DVec3::X, DVec3::Y, DVec3::Z);
        quad(&mut pos, &mut tris, DVec3::ZERO, x * a, y * b);
        quad(&mut pos, &mut tris, DVec3::ZERO, x * a, z * c);
        quad(&mut pos, &mut tris, DVec3::ZERO, y * b, z * c);
        quad(&mut pos, &mut tris, x * a, y * b, z * c);
        quad(&mut pos, &mut tris, y * b, x * a, z * c);
        let occ = Occluder::new(&pos, &tris);
        let (ao, sigma) = mean_ao(&occ, &[DVec3::new(CORNER_GAP, CORNER_GAP, 0.0)], 16384);
        let (aa, bb) = (a / c, b / c);
        let exact = (aa / (1.0 + aa * aa).sqrt() * (bb / (1.0 + aa * aa).sqrt()).atan()
            + bb / (1.0 + bb * bb).sqrt() * (aa / (1.0 + bb * bb).sqrt()).atan())
            / std::f64::consts::TAU;
        assert!((ao - exact).abs() < 4.0 * sigma + 1e-3, "box {a}×{b}×{c}: AO {ao}, exact {exact} (σ {sigma})");
    }
}

#[test]
fn bake_is_the_same_whatever_the_thread_count() {
    let (mut pos, mut tris) = (Vec::new(), Vec::new());
    floor(&mut pos, &mut tris, 10.0);
    quad(&mut pos, &mut tris, DVec3::new(1.0, -10.0, 0.0), DVec3::new(0.0, 20.0, 0.0), DVec3::new(0.0, 0.0, 1.0));
    let occ = Occluder::new(&pos, &tris);
    let points: Vec<DVec3> = (0..2000).map(|i| DVec3::new((i % 40) as f64 * 0.05 - 1.0, (i / 40) as f64 * 0.1 - 2.5, 0.0)).collect();
    let normals = vec![DVec3::Z; points.len()];
    let opts = AoOptions { rays: 32, seed: 9 };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| occ.bake(&points, &normals, 1e-4, &opts));
    let many = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| occ.bake(&points, &normals, 1e-4, &opts));
    assert_eq!(one, many);
    // Another seed gives another (equally valid) estimate.
    let other = occ.bake(&points, &normals, 1e-4, &AoOptions { rays: 32, seed: 10 });
    assert_ne!(one, other);
}
