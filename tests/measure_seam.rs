//! The seam measure on a mesh with many charts, for a texture built without synthesis: a smooth
//! 3D colour field evaluated at every texel's surface point, written through synth's writer
//! (used texels, gutter, dilation). A field of the surface is seamless by construction, so
//! whatever step the measure finds at seams comes from where texels and gutter pixels are placed:
//! the new placement must keep the ratio under `BOUND`, and the old clamped placement (kept as
//! `BorderRule::Clamp`, without a gutter) is shown to exceed it, so the bound is a real check.

mod synth_util;

use glam::DVec3;
use std::f64::consts::TAU;
use surftex::measure::seam;
use surftex::precompute::{self, file, texels::BorderRule, Params, Precompute, TangentRule};
use surftex::synth::gutter_fill;
use surftex::unwrap::{unwrap_mesh, UnwrapOptions};

/// The documented bound (docs/measures.md): seam ratio of a surface field through the writer.
const BOUND: f64 = 1.05;
const RES: u32 = 128;

/// Per channel, a sum of three plane waves of wavelength 8 texel sizes in fixed directions.
fn field(p: DVec3, s: f64) -> [f32; 3] {
    let k = TAU / (8.0 * s);
    let dirs = [
        [DVec3::new(0.8, 0.5, 0.3), DVec3::new(-0.2, 0.9, 0.4), DVec3::new(0.3, -0.4, 0.87)],
        [DVec3::new(0.1, 0.2, 0.97), DVec3::new(0.7, -0.7, 0.1), DVec3::new(-0.6, 0.3, 0.74)],
        [DVec3::new(0.9, 0.1, -0.4), DVec3::new(0.4, 0.4, 0.82), DVec3::new(-0.5, -0.8, 0.3)],
    ];
    dirs.map(|ds| {
        let v: f64 = ds.iter().enumerate().map(|(i, d)| (k * d.normalize().dot(p) + i as f64).sin()).sum();
        (0.5 + v / 6.0) as f32
    })
}

fn ratio(mesh: &surftex::mesh::Mesh, rule: BorderRule, dir: &std::path::Path) -> (seam::SeamMeasure, seam::SeamMeasure) {
    let params = Params { width: RES, height: RES, levels: 1, tangents: TangentRule::Paper };
    let c = precompute::compute_with(mesh, &params, rule).unwrap();
    let dest = dir.join(format!("{rule:?}.stp"));
    file::write(&dest, "k", "u", &params, &c).unwrap();
    let pre = Precompute::open(&dest).unwrap();
    let s = c.texel_size[0];
    let texels: Vec<f32> = c.texel_position.iter().flat_map(|&p| field(p, s)).collect();
    let img = seam::quantized(&gutter_fill::texture(&pre, &texels).unwrap());
    let m = pre.mesh();
    let links = m.topology().links;
    (seam::measure(&m, &links, &img), seam::measure(&m, &links, &seam::mip(&img)))
}

#[test]
fn surface_field_is_seamless_through_placement_and_gutter() {
    let spot = surftex::mesh::load(&synth_util::asset("meshes/spot.obj")).unwrap();
    let un = unwrap_mesh(&spot, &UnwrapOptions { resolution: RES, ..Default::default() }).unwrap();
    let charts = precompute::texels::charts(&un.mesh, &un.mesh.topology().links);
    assert!(charts.iter().max().unwrap() + 1 >= 10, "spot should unwrap into many charts");
    let dir = tempfile::tempdir().unwrap();
    let new = ratio(&un.mesh, BorderRule::Continue, dir.path());
    let old = ratio(&un.mesh, BorderRule::Clamp, dir.path());
    eprintln!("continued + gutter: {:?}\n  mip 1: {:?}", new.0, new.1);
    eprintln!("clamped, dilation only: {:?}\n  mip 1: {:?}", old.0, old.1);
    assert!(new.0.seam_spots > 100 && new.0.interior_spots > 1000);
    assert!(new.0.ratio <= BOUND, "seam ratio {} above {BOUND}", new.0.ratio);
    assert!(new.1.ratio <= BOUND, "mip-1 seam ratio {} above {BOUND}", new.1.ratio);
    assert!(new.0.ratio < old.0.ratio && new.1.ratio < old.1.ratio, "the continued placement should beat the clamped one");
    // The field as a 2D texture on the atlas: same frequency in texels, discontinuous at seams.
    let s = 1.0; // texel units
    let img = surftex::synth::image_io::Rgb {
        width: RES as usize,
        height: RES as usize,
        data: (0..RES * RES).flat_map(|i| field(DVec3::new((i % RES) as f64 + 0.5, (i / RES) as f64 + 0.5, 0.0), s)).collect(),
    };
    let m = un.mesh.clone();
    let flat = seam::measure(&m, &m.topology().links, &seam::quantized(&img));
    eprintln!("2D field on the atlas: {flat:?}");
    // (1.92 with the samples placed on the surface; the same smooth field, so a seam the
    // measure missed would read near 1.)
    assert!(flat.ratio > 1.5, "a 2D texture on the atlas should show its seams (ratio {})", flat.ratio);
}

/// The tie of continued border texels (synth::ties) on spot: it ties texels to free ones only,
/// its two passes are adjoint (so the reparameterized gradient is exact), and a surface field
/// read through it stays seamless.
#[test]
fn border_ties_are_adjoint_and_keep_a_surface_field_seamless() {
    use surftex::synth::ties::Ties;
    let spot = surftex::mesh::load(&synth_util::asset("meshes/spot.obj")).unwrap();
    let un = unwrap_mesh(&spot, &UnwrapOptions { resolution: RES, ..Default::default() }).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let params = Params { width: RES, height: RES, levels: 1, tangents: TangentRule::Paper };
    let c = precompute::compute_with(&un.mesh, &params, BorderRule::Continue).unwrap();
    let dest = dir.path().join("t.stp");
    file::write(&dest, "k", "u", &params, &c).unwrap();
    let pre = Precompute::open(&dest).unwrap();
    let ties = Ties::of(&pre).unwrap();
    let n = c.texel_position.len();
    // Most border texels continue across a seam and get a tie; none is read by another tie.
    assert!(ties.texel.len() as u64 * 10 >= c.border.border * 9 && !ties.texel.is_empty(), "{} ties of {:?}", ties.texel.len(), c.border);
    let tied: std::collections::HashSet<u32> = ties.texel.iter().copied().collect();
    for cs in &ties.corners {
        let sum: f32 = cs.iter().map(|c| c.1).sum();
        assert!((sum - 1.0).abs() < 1e-5 && cs.iter().all(|&(s, w)| w == 0.0 || ((s as usize) < n && !tied.contains(&s))));
    }
    // <P x, g> = <x, Pᵀ g> for arbitrary x, g.
    let x: Vec<f32> = (0..3 * n).map(|i| ((i * 7919) % 1000) as f32 / 1000.0).collect();
    let g: Vec<f32> = (0..3 * n).map(|i| ((i * 104729) % 997) as f32 / 997.0 - 0.5).collect();
    let (mut px, mut ptg) = (x.clone(), g.clone());
    ties.apply(&mut px);
    ties.transpose(&mut ptg);
    let dot = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(&a, &b)| a as f64 * b as f64).sum::<f64>();
    let (l, r) = (dot(&px, &g), dot(&x, &ptg));
    assert!((l - r).abs() <= 1e-6 * l.abs().max(1.0), "{l} vs {r}");
    // A surface field read through the tie is still a surface field at the seams.
    let s = c.texel_size[0];
    let mut texels: Vec<f32> = c.texel_position.iter().flat_map(|&p| field(p, s)).collect();
    ties.apply(&mut texels);
    let img = seam::quantized(&gutter_fill::texture(&pre, &texels).unwrap());
    let m = pre.mesh();
    let r = seam::measure(&m, &m.topology().links, &img);
    eprintln!("tied surface field: {r:?}");
    assert!(r.ratio <= BOUND, "tied seam ratio {} above {BOUND}", r.ratio);
}
