//! The unwrap's bound on stretch (`unwrap::stretch`): on a synthetic chart, and on a real mesh
//! through the whole unwrap.

use glam::{DVec2, DVec3};
use std::path::Path;
use surftex::mesh::Mesh;
use surftex::unwrap::{self, report, stretch, UnwrapOptions};

/// An n×m grid of squares (two triangles each), vertex (i, j) at `place(i, j)`.
fn sheet(n: usize, m: usize, place: impl Fn(usize, usize) -> DVec3) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    for j in 0..=m {
        for i in 0..=n {
            p.push(place(i, j));
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..m {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, t)
}

fn mesh_of(p: Vec<DVec3>, t: Vec<[u32; 3]>) -> Mesh {
    Mesh { positions: p, triangles: t, ..Default::default() }
}

#[test]
fn a_chart_whose_scale_varies_is_cut_into_bands_that_keep_the_bound() {
    // A flat 32 × 4 strip whose parameterization shrinks exponentially along x (scale e^{-x/16}:
    // about 7× from end to end, three factors of 2).
    let (n, m) = (32, 4);
    let (p, t) = sheet(n, m, |i, j| DVec3::new(i as f64, j as f64, 0.0));
    let map = |q: DVec3| {
        // u(x) = ∫ e^{-x/16} dx: scale e^{-x/16} along x, and across (up to a small shear).
        DVec2::new(16.0 * (1.0 - (-q.x / 16.0).exp()), q.y * (-q.x / 16.0).exp())
    };
    let mesh = mesh_of(p.clone(), t.clone());
    let links = mesh.topology().links;
    let face_uv: Vec<[DVec2; 3]> = t.iter().map(|tri| tri.map(|i| map(p[i as usize]))).collect();
    let face_chart = vec![0u32; t.len()];
    let faces: Vec<u32> = (0..t.len() as u32).collect();
    let pieces = stretch::split_chart(&mesh, &links, &face_chart, &face_uv, &faces, stretch::MAX_SCALE_RATIO);
    let scale = |f: u32| {
        let [a, b, c] = face_uv[f as usize];
        (0.5 * (b - a).perp_dot(c - a).abs() / mesh.face_area(f as usize)).sqrt()
    };
    let ratio = scale(0) / scale(t.len() as u32 - 1);
    assert!(ratio > 6.0, "the test strip spans {ratio}");
    assert!(pieces.len() >= 3 && pieces.len() <= 4, "{} pieces for a factor {ratio}", pieces.len());
    let mut seen = vec![0; t.len()];
    for piece in &pieces {
        let (lo, hi) = piece.iter().map(|&f| scale(f)).fold((f64::INFINITY, 0.0f64), |(lo, hi), s| (lo.min(s), hi.max(s)));
        assert!(hi / lo <= stretch::MAX_SCALE_RATIO + 1e-12, "a piece spans {}", hi / lo);
        for &f in piece {
            seen[f as usize] += 1;
        }
    }
    assert!(seen.iter().all(|&c| c == 1), "every face in exactly one piece");
    // A chart within the bound stays whole.
    let flat: Vec<[DVec2; 3]> = t.iter().map(|tri| tri.map(|i| p[i as usize].truncate())).collect();
    assert_eq!(stretch::split_chart(&mesh, &links, &face_chart, &flat, &faces, stretch::MAX_SCALE_RATIO), vec![faces]);
}

#[test]
fn unwrapped_charts_keep_their_scale_within_the_bound() {
    // A real mesh with curved thin charts, through the whole unwrap at a small resolution.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes/spot.obj");
    let mesh = surftex::mesh::load(&path).unwrap();
    let u = unwrap::unwrap_mesh(&mesh, &UnwrapOptions { resolution: 256, ..Default::default() }).unwrap();
    let m = &u.mesh;
    let mut range = vec![(f64::INFINITY, 0.0f64); u.charts];
    for f in 0..m.triangles.len() {
        let [a, b, c] = m.uv_corners(f);
        let s = (0.5 * (b - a).perp_dot(c - a).abs() / m.face_area(f)).sqrt();
        if s.is_finite() && s > 0.0 {
            let r = &mut range[u.face_chart[f] as usize];
            *r = (r.0.min(s), r.1.max(s));
        }
    }
    for (c, (lo, hi)) in range.iter().enumerate() {
        assert!(hi / lo <= stretch::MAX_SCALE_RATIO * (1.0 + 1e-6), "chart {c} spans a scale ratio {}", hi / lo);
    }
    let fp = report::footprint(m);
    assert_eq!(fp.faces_over_4, 0, "{fp:?}");
}
