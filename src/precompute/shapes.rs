//! Analytic meshes with exact, isometric UV layouts: a flat grid, boxes (cube, thin slab) with
//! one chart per side, and an open prism (cylinder) with one seamed chart. Positions are welded
//! across charts, so walks cross chart borders through the topology. For tests and benchmarks
//! of precompute and the engines.

use crate::mesh::Mesh;
use glam::{DVec2, DVec3};
use std::collections::HashMap;

/// An n×n grid of the square [0, size]² in the z = 0 plane, normal +z, uv = (x, y) / size.
pub fn grid(n: u32, size: f64) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            m.positions.push(DVec3::new(u * size, v * size, 0.0));
            m.uvs.push(DVec2::new(u, v));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            for t in [[id(i, j), id(i + 1, j), id(i + 1, j + 1)], [id(i, j), id(i + 1, j + 1), id(i, j + 1)]] {
                m.triangles.push(t);
                m.uv_triangles.push(t);
            }
        }
    }
    m
}

/// One side of a box: a lattice origin and two lattice axes (a × b points outwards), the number
/// of divisions along each, and where its chart goes (uv origin; uv = origin + scale·(world
/// offset along a, along b)).
struct Side {
    origin: [u32; 3],
    a: usize,
    b: usize,
    uv_origin: DVec2,
}

/// An axis-aligned box [0, dims] with `div[k]` divisions along axis k, one chart per side
/// placed by `place(side)` (sides in order +x, −x, +y, −y, +z, −z) at uv scale `scale`.
pub fn boxed(dims: DVec3, div: [u32; 3], scale: f64, place: impl Fn(usize) -> DVec2) -> Mesh {
    let (nx, ny, nz) = (div[0], div[1], div[2]);
    // (origin in lattice units, axis a, axis b, a_sign/b_sign handled by choosing origin).
    let sides = [
        (([nx, 0, 0]), 1usize, 2usize, false, false), // +x: a=+y, b=+z
        (([0, 0, 0]), 2, 1, false, false),           // −x: a=+z, b=+y
        (([0, ny, 0]), 2, 0, false, false),          // +y: a=+z, b=+x
        (([0, 0, 0]), 0, 2, false, false),           // −y: a=+x, b=+z
        (([0, 0, nz]), 0, 1, false, false),          // +z: a=+x, b=+y
        (([0, 0, 0]), 1, 0, false, false),           // −z: a=+y, b=+x
    ];
    let sides: Vec<Side> = sides.iter().enumerate().map(|(k, s)| Side { origin: s.0, a: s.1, b: s.2, uv_origin: place(k) }).collect();
    let mut m = Mesh::default();
    let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
    let step = [dims.x / nx as f64, dims.y / ny as f64, dims.z / nz as f64];
    for s in &sides {
        let (na, nb) = (div[s.a], div[s.b]);
        let mut ids = Vec::new();
        let mut uv_ids = Vec::new();
        for j in 0..=nb {
            for i in 0..=na {
                let mut l = s.origin;
                l[s.a] += i;
                l[s.b] += j;
                let id = *weld.entry(l).or_insert_with(|| {
                    m.positions.push(DVec3::new(l[0] as f64 * step[0], l[1] as f64 * step[1], l[2] as f64 * step[2]));
                    (m.positions.len() - 1) as u32
                });
                ids.push(id);
                m.uvs.push(s.uv_origin + DVec2::new(i as f64 * step[s.a], j as f64 * step[s.b]) * scale);
                uv_ids.push((m.uvs.len() - 1) as u32);
            }
        }
        let at = |i: u32, j: u32| (j * (na + 1) + i) as usize;
        for j in 0..nb {
            for i in 0..na {
                for c in [[at(i, j), at(i + 1, j), at(i + 1, j + 1)], [at(i, j), at(i + 1, j + 1), at(i, j + 1)]] {
                    m.triangles.push(c.map(|k| ids[k]));
                    m.uv_triangles.push(c.map(|k| uv_ids[k]));
                }
            }
        }
    }
    m
}

/// The unit cube, `n` divisions per edge, six charts in a 3×2 layout of cells 1/3 with a
/// margin of 1/30 around each chart.
pub fn cube(n: u32) -> Mesh {
    let pad = 1.0 / 30.0;
    boxed(DVec3::ONE, [n; 3], 1.0 / 3.0 - 2.0 * pad, |k| {
        DVec2::new((k % 3) as f64 / 3.0 + pad, (k / 3) as f64 / 3.0 + pad)
    })
}

/// A thin slab [0,1]² × [0, thickness], `n` divisions along x and y (1 across the thickness).
/// The top (+z) and bottom (−z) charts sit side by side touching at u = 0.5 (so they are
/// neighbours in UV but not on the surface); the four thin sides are strips below them.
pub fn slab(n: u32, thickness: f64) -> Mesh {
    assert!(thickness < 0.2);
    boxed(DVec3::new(1.0, 1.0, thickness), [n, n, 1], 0.5, |k| match k {
        4 => DVec2::new(0.0, 0.5),
        5 => DVec2::new(0.5, 0.5),
        k => DVec2::new(0.0, 0.05 + 0.1 * k as f64),
    })
}

/// An open prism approximating a cylinder: `sides` facets of a circle of `radius`, height
/// `height` in `rows` rows, axis +z. One chart: the unrolled strip (u along the perimeter,
/// v along z), cut at angle 0 (a UV seam; positions welded across it).
pub fn prism(sides: u32, rows: u32, radius: f64, height: f64) -> Mesh {
    let side_len = 2.0 * radius * (std::f64::consts::PI / sides as f64).sin();
    let perimeter = side_len * sides as f64;
    let scale = 0.98 / perimeter.max(height);
    let mut m = Mesh::default();
    for r in 0..=rows {
        for k in 0..sides {
            let a = 2.0 * std::f64::consts::PI * k as f64 / sides as f64;
            m.positions.push(DVec3::new(radius * a.cos(), radius * a.sin(), height * r as f64 / rows as f64));
        }
        for k in 0..=sides {
            m.uvs.push(DVec2::new(0.01 + k as f64 * side_len * scale, 0.01 + height * r as f64 / rows as f64 * scale));
        }
    }
    let p = |k: u32, r: u32| r * sides + k % sides;
    let t = |k: u32, r: u32| r * (sides + 1) + k;
    for r in 0..rows {
        for k in 0..sides {
            let quad = [(k, r), (k + 1, r), (k + 1, r + 1), (k, r + 1)];
            for c in [[0, 1, 2], [0, 2, 3]] {
                m.triangles.push(c.map(|i| p(quad[i].0, quad[i].1)));
                m.uv_triangles.push(c.map(|i| t(quad[i].0, quad[i].1)));
            }
        }
    }
    m
}
