//! Unwrapping: charts never share a texel at the target resolution (checked by rasterizing
//! with independently derived charts), padding holds, geometry is untouched, UVs keep winding.

use glam::DVec2;
use std::path::{Path, PathBuf};
use surftex::mesh::{self, raster, Mesh};
use surftex::unwrap::{self, UnwrapOptions, UvSource};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/meshes")
}

/// Charts as the UV layout itself defines them: faces sharing a UV index are one chart.
fn uv_components(m: &Mesh) -> Vec<u32> {
    let mut parent: Vec<usize> = (0..m.uvs.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in &m.uv_triangles {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0] as usize), find(&mut parent, t[k] as usize));
            parent[a] = b;
        }
    }
    m.uv_triangles.iter().map(|t| find(&mut parent, t[0] as usize) as u32).collect()
}

/// Per texel, the UV component covering it; panics on a texel covered by two.
fn owners(m: &Mesh, n: u32) -> Vec<Option<u32>> {
    let comp = uv_components(m);
    let mut owner: Vec<Option<u32>> = vec![None; (n * n) as usize];
    for f in 0..m.triangles.len() {
        raster::for_each_texel(m.uv_corners(f), n, n, |x, y| {
            let o = &mut owner[(y * n + x) as usize];
            match *o {
                None => *o = Some(comp[f]),
                Some(c) => assert_eq!(c, comp[f], "texel ({x},{y}) is covered by two charts"),
            }
        });
    }
    owner
}

fn check(m: &Mesh, input: &Mesh, n: u32, padding: u32) {
    // Geometry and face order untouched.
    assert_eq!(m.positions, input.positions);
    assert_eq!(m.triangles, input.triangles);
    assert!(m.has_uvs());
    for t in &m.uvs {
        assert!((0.0..=1.0).contains(&t.x) && (0.0..=1.0).contains(&t.y), "uv {t} outside the atlas");
    }
    let owner = owners(m, n);
    // Padding: two texels of different charts are more than `padding` texels apart.
    let p = padding as i64;
    let n = n as i64;
    for y in 0..n {
        for x in 0..n {
            let Some(c) = owner[(y * n + x) as usize] else { continue };
            for yy in (y - p).max(0)..=(y + p).min(n - 1) {
                for xx in (x - p).max(0)..=(x + p).min(n - 1) {
                    if let Some(d) = owner[(yy * n + xx) as usize] {
                        assert_eq!(c, d, "charts closer than {padding} texels at ({x},{y})");
                    }
                }
            }
        }
    }
    // No mirrored faces: every chart keeps the surface's winding (v up).
    for f in 0..m.triangles.len() {
        let [a, b, c] = m.uv_corners(f);
        assert!((b - a).perp_dot(c - a) >= 0.0, "face {f} is mirrored in UV");
    }
}

#[test]
fn suzanne_charts_never_overlap() {
    let input = mesh::load(&assets().join("suzanne.obj")).unwrap();
    for (n, padding) in [(256, 1), (128, 0), (200, 3)] {
        let o = UnwrapOptions { resolution: n, padding, keep_uvs: false };
        let u = unwrap::unwrap_mesh(&input, &o).unwrap();
        assert_eq!(u.source, UvSource::Xatlas);
        check(&u.mesh, &input, n, padding);
        let r = unwrap::build_report("k", Path::new("suzanne.obj"), &Default::default(), &u, &o);
        assert!(r.packing.ok());
        assert_eq!(r.packing.overlap_texels, 0);
        assert!(r.charts >= 10, "{} charts", r.charts);
        // The whole atlas is used sensibly: at least half the texels.
        assert!(r.utilization > 0.5, "utilization {} at {n}² padding {padding}", r.utilization);
        assert!(r.distortion.angle.median < 1.2);
    }
}

#[test]
fn teapot_four_bodies_unwrap() {
    let input = mesh::load(&assets().join("teapot.obj")).unwrap();
    let o = UnwrapOptions { resolution: 256, padding: 1, keep_uvs: false };
    let u = unwrap::unwrap_mesh(&input, &o).unwrap();
    check(&u.mesh, &input, 256, 1);
    // Each chart lies on one body.
    let topo = input.topology();
    let mut body = vec![u32::MAX; u.charts];
    for (f, &c) in u.face_chart.iter().enumerate() {
        let b = &mut body[c as usize];
        if *b == u32::MAX {
            *b = topo.face_component[f];
        }
        assert_eq!(*b, topo.face_component[f]);
    }
}

#[test]
fn keep_uvs_keeps_a_valid_layout_and_rejects_a_bad_one() {
    // A valid layout: a fan around one vertex, one chart inside [0,1]².
    let input = {
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 0.3\n\
                   vt 0.1 0.1\nvt 0.9 0.1\nvt 0.9 0.9\nvt 0.1 0.9\nvt 0.5 0.5\n\
                   f 1/1 2/2 5/5\nf 2/2 3/3 5/5\nf 3/3 4/4 5/5\nf 4/4 1/1 5/5\n";
        mesh::parse_bytes(obj.as_bytes(), Path::new("fan.obj"), mesh::Format::Obj, None).unwrap().0
    };
    let o = UnwrapOptions { resolution: 64, padding: 1, keep_uvs: true };
    let u = unwrap::unwrap_mesh(&input, &o).unwrap();
    assert_eq!(u.source, UvSource::Input);
    assert_eq!(u.mesh, input);
    // Overlapping charts: two triangles with separate UVs on the same spot.
    let overlapping = {
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0.1 0.1\nvt 0.9 0.1\nvt 0.1 0.9\nvt 0.1 0.1\nvt 0.9 0.1\nvt 0.1 0.9\n\
                   f 1/1 2/2 3/3\nf 1/4 4/5 2/6\n";
        mesh::parse_bytes(obj.as_bytes(), Path::new("o.obj"), mesh::Format::Obj, None).unwrap().0
    };
    let u = unwrap::unwrap_mesh(&overlapping, &o).unwrap();
    assert_eq!(u.source, UvSource::Xatlas);
    assert!(u.keep_uvs_rejected.as_deref().unwrap().contains("shared by two charts"));
    check(&u.mesh, &overlapping, 64, 1);
    // Spot's own UVs reach just outside [0,1]²: rejected, unwrapped instead.
    let spot = mesh::load(&assets().join("spot.obj")).unwrap();
    let u = unwrap::unwrap_mesh(&spot, &UnwrapOptions { resolution: 128, padding: 1, keep_uvs: true }).unwrap();
    assert!(u.keep_uvs_rejected.as_deref().unwrap().contains("outside"));
}

#[test]
fn check_packing_finds_overlap_and_padding_violations() {
    // Two one-triangle charts at 16²: A touches texel columns 0..=4 (its edge lies on x = 4),
    // B columns 6..; column 5 is the one free texel between them. Then on top of each other.
    let uvs = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(0.25, 0.0),
        DVec2::new(0.0, 0.25),
        DVec2::new(0.4375, 0.0),
        DVec2::new(0.6875, 0.0),
        DVec2::new(0.4375, 0.25),
    ];
    let tris = vec![[0, 1, 2], [3, 4, 5]];
    let ok = unwrap::atlas::check_packing(&uvs, &tris, &[0, 1], 16, 1);
    assert_eq!(ok.overlap_texels, 0);
    assert_eq!(ok.padding_violations, 0, "{ok:?}");
    let tight = unwrap::atlas::check_packing(&uvs, &tris, &[0, 1], 16, 2);
    assert!(tight.padding_violations > 0);
    let on_top = unwrap::atlas::check_packing(&uvs, &[[0, 1, 2], [0, 1, 2]], &[0, 1], 16, 0);
    assert!(on_top.overlap_texels > 0);
    let outside = unwrap::atlas::check_packing(&[DVec2::new(1.5, 0.0), DVec2::ZERO, DVec2::Y], &[[0, 1, 2]], &[0], 16, 0);
    assert_eq!(outside.outside_corners, 1);
}
