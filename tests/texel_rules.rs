//! One coverage rule (`mesh::raster`): the texels precompute makes are exactly the texels unwrap's
//! `utilization` counts, border texels included; the packer's touch rule is a superset.

use glam::{DVec2, DVec3};
use std::path::Path;
use surftex::mesh::{self, raster, Mesh};
use surftex::precompute::texels;

fn used_pixels(mask: &[bool], w: u32) -> Vec<[u32; 2]> {
    mask.iter().enumerate().filter(|(_, &u)| u).map(|(i, _)| [i as u32 % w, i as u32 / w]).collect()
}

/// Precompute's texels (row-major) = the coverage rule's mask = utilization × N².
fn assert_same_set(m: &Mesh, n: u32) -> texels::Texels {
    let tex = texels::rasterize(m, n, n).unwrap();
    let mask = raster::used_mask(m, n, n);
    assert_eq!(tex.pixel, used_pixels(&mask, n), "{n}²: precompute's texels are the coverage rule's");
    let (utilization, _) = surftex::unwrap::report::utilization(m, n);
    assert_eq!((utilization * (n as f64 * n as f64)).round() as usize, tex.pixel.len(), "{n}²: utilization counts them");
    tex
}

#[test]
fn precompute_uses_exactly_the_texels_unwrap_counts() {
    let spot = mesh::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes/spot.obj")).unwrap();
    assert!(spot.has_uvs());
    for n in [64, 200] {
        let tex = assert_same_set(&spot, n);
        // Border texels (centre outside every triangle) are among them.
        assert!(!tex.border.is_empty(), "{n}²: the layout has border texels");
    }
}

#[test]
fn edge_contacts_are_touched_but_not_used() {
    // A quad on the pixel grid of a 4×4 texture: texels 1..3 in both axes exactly.
    let m = Mesh {
        positions: vec![DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.0, 1.0, 0.0), DVec3::new(0.0, 1.0, 0.0)],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        uvs: vec![DVec2::new(0.25, 0.25), DVec2::new(0.75, 0.25), DVec2::new(0.75, 0.75), DVec2::new(0.25, 0.75)],
        uv_triangles: vec![[0, 1, 2], [0, 2, 3]],
    };
    let tex = assert_same_set(&m, 4);
    assert_eq!(tex.pixel, vec![[1, 1], [2, 1], [1, 2], [2, 2]]);
    let mut touched = vec![false; 16];
    for f in 0..2 {
        raster::for_each_texel(m.uv_corners(f), 4, 4, |x, y| touched[(y * 4 + x) as usize] = true);
    }
    // The touch rule adds the ring the square's edges and corners touch.
    assert_eq!(touched.iter().filter(|&&t| t).count(), 16);
}
