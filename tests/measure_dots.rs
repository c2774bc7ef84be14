//! The dot measure on textures painted without synthesis onto a flat isometric grid's texels:
//! round dots of a known radius must measure aspect ≈ 1 and that radius with no spread;
//! ellipses of axes 2:1 must measure aspect ≈ 2; two radii must show the spread. And the path
//! the benchmark and `inspect --dots` take (a tables file and a written texture read by
//! `dots::of_texture`), on the flat grid and on a curved mesh with seams.

mod synth_util;

use surftex::measure::dots;
use surftex::precompute::{self, Params, TangentRule};

const RES: u32 = 96;

/// The dot measure of per-texel `colours` the way `make bench-seams` and `inspect --dots` take
/// it: the texels written as a tables file, the colours as synth's written texture (used
/// texels at their pixels, the rest dilated), read back by `dots::of_texture`.
fn through_file(c: &precompute::Computed, res: u32, colours: &[f32]) -> dots::DotMeasure {
    let dir = tempfile::tempdir().unwrap();
    let params = Params { width: res, height: res, levels: 1, tangents: TangentRule::Paper };
    let dest = dir.path().join("t.stp");
    precompute::file::write(&dest, "k", "u", &params, c).unwrap();
    let pre = precompute::Precompute::open(&dest).unwrap();
    let img = surftex::synth::image_io::dilated_texture(&pre.tables(), colours);
    let mask = dots::mask(&pre, &img).unwrap();
    assert_eq!((mask.width, mask.height), (res as usize, res as usize));
    dots::of_texture(&pre, &img).unwrap()
}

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
    // 16 dots: the median's interval is the order statistics 4 and 13, here all ≈ 1.
    assert!(round.aspect_ci[0] <= round.median_aspect && round.median_aspect <= round.aspect_ci[1], "{round:?}");
    assert!((round.aspect_ci[0] - 1.0).abs() < 0.03 && (round.aspect_ci[1] - 1.0).abs() < 0.03, "{round:?}");

    let long = m(&paint(&c, 2f64.sqrt(), |_| 5.0));
    eprintln!("2:1 ellipses: {long:?}");
    assert!((long.median_aspect - 2.0).abs() < 0.1, "{long:?}");

    // The exemplar's dots are a dark rim around a light centre: a ring must measure as the
    // disc it bounds (its hole filled), not as one dot of another shape or none.
    let rings: Vec<f32> = paint(&c, 1.0, |_| 6.0)
        .chunks_exact(3)
        .zip(paint(&c, 1.0, |_| 3.0).chunks_exact(3))
        .flat_map(|(outer, inner)| if inner[0] < 0.5 { [0.95f32; 3] } else { [outer[0]; 3] })
        .collect();
    let ring = m(&rings);
    eprintln!("rings 3..6: {ring:?}");
    assert_eq!(ring.dots, 16);
    assert!((ring.median_aspect - 1.0).abs() < 0.03 && (ring.mean_radius - 6.0).abs() < 0.3, "{ring:?}");

    // Two shapes, 8 each: the interval spans both (ranks 4 and 13 of 16).
    let two = m(&paint(&c, 1.0, |_| 5.0).chunks_exact(3).zip(paint(&c, 2f64.sqrt(), |_| 5.0).chunks_exact(3)).zip(&c.texel_position).flat_map(|((round, long), p)| if (p.x / c.texel_size[0] / 24.0).floor() as i64 % 2 == 0 { [round[0]; 3] } else { [long[0]; 3] }).collect::<Vec<f32>>());
    eprintln!("half round, half 2:1: {two:?}");
    assert!(two.aspect_ci[0] < 1.1 && two.aspect_ci[1] > 1.9, "{two:?}");

    let mixed = m(&paint(&c, 1.0, |k| if k % 2 == 0 { 4.0 } else { 8.0 }));
    eprintln!("radii 4 and 8: {mixed:?}");
    assert!((mixed.radius_cv - 1.0 / 3.0).abs() < 0.05, "{mixed:?}");
}

/// The flat grid through the file path: every texel is inside the unit square, so none is a
/// continued border texel and every one must count (the benchmark's baseline found no dot at
/// all when `of_texture` counted only the continued ones).
#[test]
fn round_dots_on_the_flat_grid_through_the_written_texture() {
    let mesh = precompute::shapes::grid(8, 1.0);
    let c = precompute::compute(&mesh, &Params { width: RES, height: RES, levels: 1, tangents: TangentRule::Paper }).unwrap();
    let d = through_file(&c, RES, &paint(&c, 1.0, |_| 6.0));
    eprintln!("through the file: {d:?}");
    assert_eq!(d.dots, 16, "{d:?}");
    assert!((d.median_aspect - 1.0).abs() < 0.03, "{d:?}");
    assert!((d.mean_radius - 6.0).abs() < 0.3, "{d:?}");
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
    let all = dots::measure(&c.texel_position, &g.offsets, &g.neighbours, &colours, s);
    eprintln!("every texel counted: {all:?}");
    let d = through_file(&c, res, &colours);
    eprintln!("{} centres: {d:?}", centres.len());

    assert!(centres.len() >= 40);
    assert_eq!(d.dots, centres.len(), "{d:?}");
    // Measured on unwrap format 3: 1.095 counting every texel at its surface point, 1.063
    // without the continued border texels (1.04 at 256² counting every texel). Format 4 and
    // the texels' pieces of surface (`dots::texel_pieces`) through the file: 1.115 every texel
    // at its point (`dots::measure`), 1.033 through the file.
    assert!((d.median_aspect - 1.0).abs() < 0.08, "{d:?}");
    assert!(d.median_aspect < all.median_aspect, "the duplicates across seams should stretch dots: {d:?} vs {all:?}");
}

/// The measure's own bias, apart from the synthesis: the same painting (3D balls of radius
/// `r` = 3 s cut by the surface, the edge antialiased over one texel size as a synthesized
/// texture's is, centres off the texel centres by a hashed offset of up to ½ s per axis so no
/// dot is digitized symmetrically) on the flat grid and on two closed curved meshes with many
/// charts, unwrapped and measured at 128² through the tables file and the written texture as
/// the benchmark does. The curved meshes' median aspect must be within 0.03 of the flat
/// grid's (the benchmark's goal is 0.05: a measure biased by that much would decide the figure
/// by itself). Measured: flat 1.010, spot 1.027, cheburashka 1.023; with a thresholded edge
/// (binary painting, the measure before edge coverage) flat 1.079, spot 1.093, cheburashka
/// 1.077; at r = 5 s antialiased 1.003 / 1.020 / 1.100 (cheburashka: 22 dots, interval
/// 1.02–1.16), binary 1.017 / 1.052 / 1.115 (`DOT_R=5`, `DOT_BINARY=1`). On format 4 with
/// each texel at its piece of surface (`dots::texel_pieces`): 1.010 / 1.018 / 1.019.
#[test]
fn painted_dots_measure_alike_on_flat_and_curved_meshes() {
    let r: f64 = std::env::var("DOT_R").ok().and_then(|v| v.parse().ok()).unwrap_or(3.0);
    let res = 128;
    let hash = |i: usize, k: u64| {
        let mut z = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let soft = std::env::var("DOT_BINARY").is_err();
    let measure = |mesh: &surftex::mesh::Mesh| {
        let c = precompute::compute(mesh, &Params { width: res, height: res, levels: 1, tangents: TangentRule::Paper }).unwrap();
        let s = c.texel_size[0];
        let mut centres: Vec<glam::DVec3> = Vec::new();
        for (i, &p) in c.texel_position.iter().enumerate() {
            if centres.iter().all(|q| q.distance(p) >= 3.2 * r * s) {
                centres.push(p + glam::DVec3::new(hash(i, 0), hash(i, 1), hash(i, 2)) * s);
            }
        }
        let colours: Vec<f32> = c
            .texel_position
            .iter()
            .flat_map(|p| {
                let d = centres.iter().map(|q| q.distance(*p)).fold(f64::INFINITY, f64::min);
                let cover = if soft { (0.5 + (r * s - d) / s).clamp(0.0, 1.0) } else { (d <= r * s) as u8 as f64 };
                [(0.9 - 0.8 * cover) as f32; 3]
            })
            .collect();
        (centres.len(), through_file(&c, res, &colours))
    };
    let unwrapped = |name: &str| {
        let m = surftex::mesh::load(&synth_util::asset(&format!("meshes/{name}.obj"))).unwrap();
        surftex::unwrap::unwrap_mesh(&m, &surftex::unwrap::UnwrapOptions { resolution: res, ..Default::default() }).unwrap().mesh
    };
    let (nf, flat) = measure(&precompute::shapes::grid(32, 1.0));
    eprintln!("flat grid, {nf} centres: {flat:?}");
    // The square's boundary cuts the dots along it; they are left out (about one in five here).
    assert!((flat.median_aspect - 1.0).abs() < 0.02, "{flat:?}");
    assert!(flat.dots * 10 >= nf * 6 && flat.dots < nf, "{flat:?}");
    for name in ["spot", "cheburashka"] {
        let (n, d) = measure(&unwrapped(name));
        eprintln!("{name}, {n} centres: {d:?}; − flat {:+.4}", d.median_aspect - flat.median_aspect);
        // Closed: no dot is left out at a boundary (the seams are none: the tables' mesh is
        // welded), and a dot cut by a seam counts once.
        assert_eq!(d.dots, n, "{name}: {d:?}");
        if std::env::var("DOT_R").is_err() && soft {
            assert!((d.median_aspect - flat.median_aspect).abs() < 0.03, "{name}: {d:?} vs the flat grid's {flat:?}");
        }
    }
}

/// The benchmark's generated exemplar: same bytes for the same arguments, another seed another
/// image, about 35 % covered by dots (π r² over the hexagonal cell), no two dots touching.
#[test]
fn generated_dot_exemplar_is_dense_deterministic_and_separated() {
    use surftex::measure::dot_exemplar::{DotExemplar, DOT, GROUND};
    let e = DotExemplar::default();
    let a = e.image();
    assert_eq!(a, e.image());
    assert_ne!(a, DotExemplar { seed: 1, ..e }.image());
    let cover: f64 = a.data.chunks_exact(3).map(|p| ((p[0] - GROUND[0]) / (DOT[0] - GROUND[0])) as f64).sum::<f64>() / (e.size * e.size) as f64;
    assert!((cover - 0.354).abs() < 0.02, "{cover}");
    let c = e.centres();
    let closest = c.iter().enumerate().flat_map(|(i, p)| c[i + 1..].iter().map(move |q| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())).fold(f64::INFINITY, f64::min);
    assert!(closest > 2.0 * e.radius + 2.0, "{closest}");
}

/// Where a dot stretches (`dots::orientations`, what the benchmark reads the curved meshes'
/// excess aspect by): 2:1 ellipses painted with their long axis along world x on the flat grid
/// (UV = xy, so x is the image's x axis; the paper rule's T is x there) must have their major
/// axis along x, at 0° to T and to u; the same ellipses turned along y at 90° to both; and the
/// grid's UV map is isotropic (anisotropy 1, texel area the median's). A pixel Jacobian
/// stretched twice as far along one direction must give anisotropy 2 and that direction.
#[test]
fn dot_axes_follow_the_painted_elongation() {
    let mesh = precompute::shapes::grid(8, 1.0);
    let c = precompute::compute(&mesh, &Params { width: RES, height: RES, levels: 1, tangents: TangentRule::Paper }).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let params = Params { width: RES, height: RES, levels: 1, tangents: TangentRule::Paper };
    let dest = dir.path().join("t.stp");
    precompute::file::write(&dest, "k", "u", &params, &c).unwrap();
    let pre = precompute::Precompute::open(&dest).unwrap();
    let along_x = paint(&c, 2f64.sqrt(), |_| 5.0);
    // The same ellipses with x and y swapped: long along y.
    let s = c.texel_size[0];
    let along_y: Vec<f32> = c
        .texel_position
        .iter()
        .flat_map(|p| {
            let (x, y) = (p.x / s, p.y / s);
            let (dx, dy) = (x - ((x / 24.0).floor() * 24.0 + 12.0), y - ((y / 24.0).floor() * 24.0 + 12.0));
            let a = 2f64.sqrt();
            if (dy / (a * 5.0)).powi(2) + (dx * a / 5.0).powi(2) <= 1.0 { [0.1f32; 3] } else { [0.9f32; 3] }
        })
        .collect();
    for (colours, expect) in [(along_x, 0.0), (along_y, 90.0)] {
        let img = surftex::synth::image_io::dilated_texture(&pre.tables(), &colours);
        let o = dots::orientations(&pre, &img).unwrap();
        assert_eq!(o.len(), 16, "{o:?}");
        for d in &o {
            assert!((d.dot.aspect - 2.0).abs() < 0.15, "{d:?}");
            assert!((d.to_tangent - expect).abs() < 5.0 && (d.to_u - expect).abs() < 5.0, "expected {expect}°: {d:?}");
            assert!((d.uv_anisotropy - 1.0).abs() < 1e-6 && (d.uv_area - 1.0).abs() < 1e-6, "{d:?}");
            assert!(d.to_stretch.is_finite());
            // No seam on the grid: one chart, so no seam angle.
            assert!(d.dot.charts == 1 && d.to_seam.is_nan() && d.seam_distance.is_nan(), "{d:?}");
        }
    }
    // A Jacobian whose pixel step spans 2 along (1, 1, 0)/√2 and 1 along (−1, 1, 0)/√2.
    let (a, b) = (glam::DVec3::new(1.0, 1.0, 0.0).normalize(), glam::DVec3::new(-1.0, 1.0, 0.0).normalize());
    let j = [a * 2.0 * 0.6 + b * 0.8, a * 2.0 * -0.8 + b * 0.6];
    let (s1, s2, major) = surftex::precompute::texels::pixel_stretch(j);
    assert!((s1 - 2.0).abs() < 1e-9 && (s2 - 1.0).abs() < 1e-9, "{s1} {s2}");
    assert!(dots::line_angle(major, a) < 1e-6, "{major}");
    assert!((dots::line_angle(glam::DVec3::X, glam::DVec3::new(-1.0, 1.0, 0.0)) - 45.0).abs() < 1e-9);
}

/// The measure's ground truth at seams: round dots painted straight onto the texels
/// (`dots::painted`: balls of radius 5 s, the generated exemplar's, Poisson-disk centres 16 s
/// apart, the edge antialiased over one texel, each texel coloured from its own surface point,
/// continued border texels included) on spot and cheburashka unwrapped at 128² with the
/// product's defaults, six centre sets each, through the tables file and the written texture
/// as the benchmark measures a synthesized texture. Seven dots in ten meet a seam there.
///
/// A dot a seam crosses must measure as round as one inside a chart *where the surface bends
/// alike*: the unwrap cuts charts where the surface bends, and a ball cut by a strongly bent
/// surface is not round (flattened by the measure it is longer across the bend), so crossed
/// and inside are compared in the half of the dots below the mesh's median bend
/// (`dots::Dot::bend`). Measured (`-- --nocapture`): flatter half spot inside 1.0078 /
/// crossed 1.0093, cheburashka 1.0041 / 1.0113; flat grid 1.0026. Bounds: crossed within 0.01
/// of inside, both within 0.012 of the flat grid. The measure before `dots::texel_pieces`
/// (each texel at its surface point weighing a whole pixel, continued border texels left
/// out) fails them: flatter half spot 1.0079 / 1.0167, cheburashka 1.0043 / 1.0178 (crossed
/// 0.014 and 0.015 above the flat grid); over all bends spot's crossed dots 1.026, now 1.015.
#[test]
fn painted_dots_are_as_round_across_a_seam_as_inside_a_chart() {
    let res = 128;
    let shapes_of = |mesh: &surftex::mesh::Mesh| {
        let params = Params { width: res, height: res, levels: 1, tangents: TangentRule::default() };
        let c = precompute::compute(mesh, &params).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("t.stp");
        precompute::file::write(&dest, "k", "u", &params, &c).unwrap();
        let pre = precompute::Precompute::open(&dest).unwrap();
        let (mut parts, mut centres) = (Vec::new(), 0);
        for seed in 0..6 {
            let p = dots::painted(&c.texel_position, c.texel_size[0], 5.0, 16.0, seed);
            centres += p.centres.len();
            let img = surftex::measure::seam::quantized(&surftex::synth::image_io::dilated_texture(&pre.tables(), &p.colours));
            parts.push(dots::shapes_of_texture(&pre, &img).unwrap());
        }
        (centres, dots::Shapes::pool(&parts))
    };
    let median_of = |shapes: &dots::Shapes, keep: &dyn Fn(&dots::Dot) -> bool| {
        let mut a: Vec<f64> = shapes.dots.iter().filter(|d| keep(d)).map(|d| d.aspect).collect();
        a.sort_by(f64::total_cmp);
        (a.len(), dots::median(&a))
    };
    let (_, flat) = shapes_of(&precompute::shapes::grid(32, 1.0));
    let flat = flat.measure();
    eprintln!("flat grid: {flat:?}");
    assert!((flat.median_aspect - 1.0).abs() < 0.01, "{flat:?}");
    for name in ["spot", "cheburashka"] {
        let m = surftex::mesh::load(&synth_util::asset(&format!("meshes/{name}.obj"))).unwrap();
        let mesh = surftex::unwrap::unwrap_mesh(&m, &surftex::unwrap::UnwrapOptions { resolution: res, ..Default::default() }).unwrap().mesh;
        let (centres, shapes) = shapes_of(&mesh);
        let mut bends: Vec<f64> = shapes.dots.iter().map(|d| d.bend).collect();
        bends.sort_by(f64::total_cmp);
        let bend = dots::median(&bends);
        let (ni, inside) = median_of(&shapes, &|d| d.charts == 1 && d.bend < bend);
        let (nc, crossed) = median_of(&shapes, &|d| d.charts > 1 && d.bend < bend);
        let (na, all_crossed) = median_of(&shapes, &|d| d.charts > 1);
        eprintln!("{name}: {centres} centres, {} dots, median aspect {:.4}; below the median bend {bend:.3}: {ni} inside {inside:.4}, {nc} crossed {crossed:.4}; all {na} crossed {all_crossed:.4}", shapes.dots.len(), shapes.measure().median_aspect);
        // Every ball is one dot (a ball that cuts two sheets of the surface, on cheburashka's
        // thin parts, is two).
        assert!(shapes.dots.len() >= centres && shapes.dots.len() <= centres + centres / 10, "{name}: {} dots of {centres} balls", shapes.dots.len());
        assert!(ni >= 15 && nc >= 15, "{name}: {ni} inside, {nc} crossed");
        assert!((crossed - inside).abs() < 0.01, "{name}: crossed {crossed} vs inside {inside}");
        assert!(crossed - flat.median_aspect < 0.012 && inside - flat.median_aspect < 0.012, "{name}: {crossed} / {inside} vs flat {}", flat.median_aspect);
    }
}
