//! synth's style targets read through the surface's own sampling (`synth::style_sampling`):
//! tables whose frame is turned against the texel lattice read a texture between texels, and
//! the `rotated` targets are the exemplar's statistics under that reading.

mod engine_util;

use engine_util::random_vgg;
use surftex::engine::{CpuEngine, Domain, Engine, LayerSet, Network};
use surftex::precompute::{self, Params, TangentRule};
use surftex::synth::image_io::Rgb;
use surftex::synth::style_sampling::{self as ss, angle, lattice_size, turned, ANGLES};

/// A sharp-edged, oriented exemplar: slanted stripes (period 7 px) with round holes (radius
/// 3 px) on a 9 px lattice, two colours.
fn exemplar(w: usize, h: usize) -> Rgb {
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
            let stripe = ((fx + 0.35 * fy) / 7.0).fract() < 0.5;
            let (dx, dy) = ((fx / 9.0).fract() - 0.5, (fy / 9.0).fract() - 0.5);
            let hole = (dx * dx + dy * dy).sqrt() * 9.0 < 3.0;
            let on = stripe != hole;
            data.extend_from_slice(&if on { [0.35, 0.1, 0.55] } else { [0.95, 0.93, 0.9] });
        }
    }
    Rgb { width: w, height: h, data }
}

#[test]
fn the_turned_lattice_stays_inside_the_exemplar() {
    for k in 0..ANGLES {
        let th = angle(k);
        assert!(th > 0.0 && th < std::f64::consts::FRAC_PI_2, "no lattice on the pixel axes: {th}");
        let (lw, lh) = lattice_size(256, 160, th);
        let (c, s) = (th.cos(), th.sin());
        for (gx, gy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let (x, y) = (gx * lw as f64 * 0.5, gy * lh as f64 * 0.5);
            let (px, py) = (128.0 + c * x - s * y, 80.0 + s * x + c * y);
            assert!((2.0 - 1e-9..=254.0 + 1e-9).contains(&px) && (2.0 - 1e-9..=158.0 + 1e-9).contains(&py), "angle {k}: corner at ({px}, {py})");
        }
        // The largest such lattice, not a needlessly small one.
        assert!(lw * lh > 256 * 160 / 4, "angle {k}: {lw}x{lh}");
    }
}

#[test]
fn an_unturned_lattice_is_the_pixels() {
    let img = exemplar(40, 30);
    let t = turned(&img, 0.0, 36, 26);
    for y in 0..26 {
        for x in 0..36 {
            let (a, b) = (&t.data[(y * 36 + x) * 3..][..3], &img.data[((y + 2) * 40 + x + 2) * 3..][..3]);
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() < 1e-6, "({x}, {y}): {a:?} vs {b:?}");
            }
        }
    }
}

fn flat(res: u32, tangents: TangentRule) -> precompute::Computed {
    let mesh = precompute::shapes::grid(8, 1.0);
    precompute::compute(&mesh, &Params { width: res, height: res, levels: 5, tangents }).unwrap()
}

#[test]
fn exact_share_is_one_on_the_aligned_grid_and_small_when_the_frame_turns() {
    let aligned = flat(32, TangentRule::Direction([1.0, 0.0, 0.0]));
    assert_eq!(ss::exact_share(&aligned.tables.view()), 1.0);
    let th = 20f64.to_radians();
    let turned = flat(32, TangentRule::Direction([th.cos(), th.sin(), 0.0]));
    let e = ss::exact_share(&turned.tables.view());
    assert!(e < 0.05, "a frame 20° off the lattice reads between texels: {e}");
}

/// The point of the rotated reading: a texture that *is* the exemplar, laid on tables whose
/// frame turns against the lattice (as on a curved chart), has Grams (surface network, those
/// tables) closer to the rotated targets than to the 2D network's. With the 2D targets the
/// optimization must move such a texture away from the exemplar (sharper than it) to meet them.
#[test]
fn rotated_targets_are_what_the_surface_reads_of_the_exemplar() {
    let vgg = random_vgg([8, 12, 16, 16, 16], 5);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let img = exemplar(200, 200);
    let grid = CpuEngine::new(&net, Domain::Grid { width: 200, height: 200 }).unwrap().grams(&img.data).unwrap();
    let rotated = ss::rotated_grams(&net, &img).unwrap().expect("200² holds every turned lattice");
    // The exemplar on a 96² chart turned by 20° (not one of the lattices' angles), read upright
    // by a frame turned back by 20°.
    let th = 20f64.to_radians();
    let res = 96u32;
    let c = precompute::compute(&precompute::shapes::grid(8, res as f64), &Params { width: res, height: res, levels: net.levels_needed(), tangents: TangentRule::Direction([th.cos(), th.sin(), 0.0]) }).unwrap();
    let t = c.tables.view();
    let lattice = turned(&img, th, res as usize, res as usize);
    let texels: Vec<f32> = t.texel_pixel.iter().flat_map(|p| lattice.data[(p[1] as usize * res as usize + p[0] as usize) * 3..][..3].to_vec()).collect();
    let surf = CpuEngine::new(&net, Domain::Surface(t.clone())).unwrap().grams(&texels).unwrap();
    let dist = |a: &[surftex::engine::Gram]| a.iter().zip(&surf).map(|(x, y)| y.mse(x) / x.mse(&surftex::engine::Gram { channels: x.channels, data: vec![0.0; x.data.len()] }).max(1e-30)).sum::<f64>();
    let (d_grid, d_rot) = (dist(&grid), dist(&rotated));
    eprintln!("relative Gram error: rotated {d_rot:.4e}, grid {d_grid:.4e}");
    assert!(d_rot < 0.7 * d_grid, "relative Gram error against rotated {d_rot:.4e}, against grid {d_grid:.4e}");
    // `matched` with every tap on a centre is the 2D reading exactly.
    // An exemplar that holds no turned lattice the layers can read: None (read the 2D way).
    assert!(ss::rotated_grams(&net, &exemplar(18, 18)).unwrap().is_none());
    assert_eq!(ss::mix(&grid, &rotated, 1.0).iter().map(|g| g.data.clone()).collect::<Vec<_>>(), grid.iter().map(|g| g.data.clone()).collect::<Vec<_>>());
}
