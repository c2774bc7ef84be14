//! Geometry of the precompute tables on analytic meshes: each test fails if the walk, the
//! lookup or the grouping is wrong.

use glam::DVec3;
use surftex::precompute::{compute, shapes, Computed, Params, TangentRule};
use surftex::tables::{CENTRE, CORNERS, TAPS};

fn params(res: u32, levels: usize, tangents: TangentRule) -> Params {
    Params { width: res, height: res, levels, tangents }
}

fn land(c: &Computed, t: usize, k: usize) -> Option<DVec3> {
    let l = c.level0_landing[t * (TAPS - 1) + k - (k > CENTRE) as usize];
    (!l[0].is_nan()).then(|| DVec3::new(l[0] as f64, l[1] as f64, l[2] as f64))
}

fn tap_len(k: usize) -> f64 {
    let (dy, dx) = (k as i32 / 3 - 1, k as i32 % 3 - 1);
    (((dx * dx + dy * dy) as f64).sqrt()) as f64
}

#[test]
fn flat_isometric_grid_gives_exactly_the_2d_stencil() {
    for rule in [TangentRule::Paper, TangentRule::Vertex] {
        let res = 24;
        let mesh = shapes::grid(7, 2.0);
        let c = compute(&mesh, &params(res, 2, rule)).unwrap();
        let t = &c.tables;
        assert_eq!(t.texel_pixel.len(), (res * res) as usize, "every texel of the full square is used");
        assert!((c.texel_size[0] - 2.0 / res as f64).abs() < 1e-12);
        let id = |x: u32, y: u32| t.texel_pixel.iter().position(|p| *p == [x, y]).unwrap() as u32;
        let lv = &t.levels[0];
        let w = lv.tap_weight.as_ref().unwrap();
        for (i, &[x, y]) in t.texel_pixel.iter().enumerate() {
            let f = c.texel_frame[i];
            assert!((f[0] - DVec3::X).length() < 1e-12 && (f[1] - DVec3::Y).length() < 1e-12, "T=+u, B=+v: {f:?}");
            if x == 0 || y == 0 || x == res - 1 || y == res - 1 {
                continue;
            }
            for k in 0..TAPS {
                let (dy, dx) = (k as i32 / 3 - 1, k as i32 % 3 - 1);
                let want = id((x as i32 + dx) as u32, (y as i32 + dy) as u32);
                let base = (i * TAPS + k) * CORNERS;
                assert_eq!(lv.tap_index[base], want, "texel ({x},{y}) tap {k}");
                assert_eq!(w[base], 1.0, "texel ({x},{y}) tap {k}");
                for cnr in 1..CORNERS {
                    assert_eq!(w[base + cnr], 0.0);
                    assert_eq!(lv.tap_index[base + cnr], i as u32);
                }
            }
        }
        // Border texels: walks off the square fail and are replaced by their mirror.
        let i = id(0, 5) as usize;
        assert!(land(&c, i, 3).is_none(), "tap (0,-1) leaves the grid");
        assert_eq!(lv.tap_index[(i * TAPS + 3) * CORNERS], id(1, 5));
    }
}

/// Geodesic distance on the unit cube between points on the same or on two adjacent faces.
fn cube_geodesic(p: DVec3, q: DVec3) -> f64 {
    let on = |x: DVec3| -> (usize, f64) {
        for a in 0..3 {
            for v in [0.0, 1.0] {
                if (x[a] - v).abs() < 1e-9 {
                    return (a, v);
                }
            }
        }
        panic!("{x} is not on the cube");
    };
    let (ia, va) = on(p);
    if (q[ia] - va).abs() < 1e-9 {
        return (p - q).length();
    }
    let (jb, vb) = on(q);
    // Unfold q's face about the shared edge into p's plane.
    let mut u = q;
    u[ia] = va;
    u[jb] = vb + if vb == 1.0 { 1.0 } else { -1.0 } * (q[ia] - va).abs();
    (p - u).length()
}

#[test]
fn cube_walks_end_at_geodesic_distance_s_across_edges_and_seams() {
    let c = compute(&shapes::cube(3), &params(96, 1, TangentRule::Paper)).unwrap();
    let s = c.texel_size[0];
    let mut crossed = 0;
    let mut checked = 0;
    for (i, &p) in c.texel_position.iter().enumerate() {
        let far_from_vertices = (0..8).all(|v| {
            let corner = DVec3::new((v & 1) as f64, ((v >> 1) & 1) as f64, ((v >> 2) & 1) as f64);
            (p - corner).length() > 3.0 * s
        });
        if !far_from_vertices {
            continue;
        }
        for k in (0..TAPS).filter(|&k| k != CENTRE) {
            let q = land(&c, i, k).expect("a closed cube has no failed walks away from vertices");
            let d = cube_geodesic(p, q);
            assert!((d - s * tap_len(k)).abs() < 1e-5 * s, "texel {i} tap {k}: {d} vs {}", s * tap_len(k));
            let face_of = |x: DVec3| (0..3).find(|&a| x[a].abs() < 1e-9 || (x[a] - 1.0).abs() < 1e-9);
            if (p - q).abs().min_element() > 1e-9 && face_of(p) != face_of(q) || cube_geodesic(p, q) > (p - q).length() + 1e-9 {
                crossed += 1;
            }
            checked += 1;
        }
    }
    assert!(checked > 10_000, "{checked}");
    assert!(crossed > 500, "walks across cube edges (each a UV seam) were checked: {crossed}");
    // Walks that cross a cube edge read the neighbouring chart: the level-0 graph links texels
    // of different charts.
    let g = &c.graphs[0];
    let chart = |t: usize| c.face_chart[c.texel_point[t].face as usize];
    let cross_chart = (0..g.len()).flat_map(|i| g.row(i).iter().map(move |&j| (i, j as usize))).filter(|&(i, j)| chart(i) != chart(j)).count();
    assert!(cross_chart > 100, "{cross_chart}");
    assert_eq!(c.stats[0].failed as usize, (0..c.texel_position.len()).flat_map(|i| (0..TAPS).filter(|&k| k != CENTRE).map(move |k| (i, k))).filter(|&(i, k)| land(&c, i, k).is_none()).count());
}

#[test]
fn cylinder_walks_end_at_geodesic_distance_s_across_the_seam() {
    let (sides, radius, height) = (24u32, 0.5, 1.0);
    let mesh = shapes::prism(sides, 6, radius, height);
    let c = compute(&mesh, &params(128, 1, TangentRule::Paper)).unwrap();
    let s = c.texel_size[0];
    let side = 2.0 * radius * (std::f64::consts::PI / sides as f64).sin();
    let perim = side * sides as f64;
    // Unrolled coordinate along the perimeter of the polygon.
    let arc = |p: DVec3| {
        let a = p.y.atan2(p.x).rem_euclid(std::f64::consts::TAU);
        let k = ((a / std::f64::consts::TAU * sides as f64).floor() as u32).min(sides - 1);
        let a0 = std::f64::consts::TAU * k as f64 / sides as f64;
        let a1 = std::f64::consts::TAU * (k + 1) as f64 / sides as f64;
        let (v0, v1) = (DVec3::new(a0.cos(), a0.sin(), 0.0) * radius, DVec3::new(a1.cos(), a1.sin(), 0.0) * radius);
        let flat = DVec3::new(p.x, p.y, 0.0);
        k as f64 * side + (flat - v0).dot((v1 - v0).normalize())
    };
    let (mut seam, mut checked) = (0, 0);
    for (i, &p) in c.texel_position.iter().enumerate() {
        if p.z < 2.0 * s || p.z > height - 2.0 * s {
            continue;
        }
        for k in (0..TAPS).filter(|&k| k != CENTRE) {
            let q = land(&c, i, k).expect("walks away from the rims never fail");
            let mut da = arc(q) - arc(p);
            if da.abs() > perim / 2.0 {
                da -= da.signum() * perim;
                seam += 1;
            }
            let d = (da * da + (q.z - p.z).powi(2)).sqrt();
            assert!((d - s * tap_len(k)).abs() < 1e-5 * s, "texel {i} tap {k}: {d} vs {}", s * tap_len(k));
            checked += 1;
        }
    }
    assert!(checked > 10_000 && seam > 50, "{checked} {seam}");
    // Near the rims, walks off the open ends fail.
    assert!(c.stats[0].failed > 0);
}

/// Texels of the slab: +1 top, -1 bottom, 0 rim (a side, or top/bottom within 3 s of the
/// border).
fn slab_class(c: &Computed) -> Vec<i32> {
    let s = c.texel_size[0];
    let th = 0.2 * s;
    c.texel_position
        .iter()
        .map(|p| {
            let border = p.x.min(p.y).min(1.0 - p.x).min(1.0 - p.y);
            if border < 3.0 * s + th {
                0
            } else if (p.z - th).abs() < 1e-9 {
                1
            } else if p.z.abs() < 1e-9 {
                -1
            } else {
                0
            }
        })
        .collect()
}

#[test]
fn thin_slab_never_pools_or_taps_through_its_thickness() {
    let res = 128;
    // Top and bottom charts are 64 texels wide: s = 1/64; thickness 0.2 s, far below every
    // voxel cell, so every voxel holds both sides.
    let mesh = shapes::slab(8, 0.2 / 64.0);
    let c = compute(&mesh, &params(res, 5, TangentRule::Paper)).unwrap();
    assert!((c.texel_size[0] - 1.0 / 64.0).abs() < 1e-9, "{}", c.texel_size[0]);
    let class = slab_class(&c);
    assert!(class.iter().filter(|&&k| k == 1).count() > 2000 && class.iter().filter(|&&k| k == -1).count() > 2000);
    // Per level, which of top / bottom / rim each item contains.
    let mut has: Vec<[bool; 3]> = class.iter().map(|&k| [k == 1, k == -1, k == 0]).collect();
    let t = &c.tables;
    for l in 0..t.levels.len() {
        if l > 0 {
            let p = &t.poolings[l - 1];
            let mut next = vec![[false; 3]; t.levels[l].count];
            for (i, &g) in p.group_of.iter().enumerate() {
                for k in 0..3 {
                    next[g as usize][k] |= has[i][k];
                }
            }
            has = next;
        }
        for (g, h) in has.iter().enumerate() {
            assert!(!(h[0] && h[1]) || h[2], "level {l} item {g} pools top and bottom texels away from the rim");
        }
        // No tap of a top-only item reads a bottom-only item, or the reverse (level 0 through
        // its bilinear corners).
        let lv = &t.levels[l];
        for g in 0..lv.count {
            for k in 0..TAPS * lv.corners {
                let slot = g * TAPS * lv.corners + k;
                if lv.tap_weight.as_ref().is_some_and(|w| w[slot] == 0.0) {
                    continue;
                }
                let h = lv.tap_index[slot] as usize;
                let (a, b) = (has[g], has[h]);
                let pure = |x: [bool; 3], side: usize| x[side] && !x[1 - side] && !x[2];
                assert!(!(pure(a, 0) && pure(b, 1) || pure(a, 1) && pure(b, 0)), "level {l}: item {g} taps item {h} through the slab");
            }
        }
    }
    // Deeper taps only ever read adjacent groups (or the centre): overshoot is corrected.
    assert_deeper_taps_adjacent(&c);
}

/// Every deeper-level tap reads its own group (the centre, or a replaced tap) or a group
/// adjacent to it in the level's graph.
fn assert_deeper_taps_adjacent(c: &Computed) {
    for l in 1..c.tables.levels.len() {
        let lv = &c.tables.levels[l];
        for g in 0..lv.count {
            for k in 0..TAPS {
                let h = lv.tap_index[g * TAPS + k];
                assert!(h as usize == g || c.graphs[l].adjacent(g as u32, h), "level {l}: group {g} tap {k} -> {h} not adjacent");
            }
        }
    }
}

fn connected(g: &surftex::precompute::graph::Graph, members: &[u32]) -> bool {
    use std::collections::HashSet;
    let set: HashSet<u32> = members.iter().copied().collect();
    let mut seen = HashSet::from([members[0]]);
    let mut stack = vec![members[0]];
    while let Some(a) = stack.pop() {
        for &b in g.row(a as usize) {
            if set.contains(&b) && seen.insert(b) {
                stack.push(b);
            }
        }
    }
    seen.len() == members.len()
}

#[test]
fn every_pooling_group_is_connected_and_inside_one_voxel() {
    for (mesh, res) in [(shapes::cube(4), 64), (shapes::prism(16, 4, 0.5, 1.0), 96), (shapes::slab(6, 0.01), 64)] {
        let c = compute(&mesh, &params(res, 6, TangentRule::Vertex)).unwrap();
        let t = &c.tables;
        for (l, p) in t.poolings.iter().enumerate() {
            let cell = c.texel_size[0] * 2f64.powi(l as i32 + 1);
            let origin = mesh.bounds().unwrap().0;
            let voxel = |i: u32| {
                let q = (c.texel_position[c.representative[l][i as usize] as usize] - origin) / cell;
                [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64]
            };
            for g in 0..p.offsets.len() - 1 {
                let m = &p.members[p.offsets[g] as usize..p.offsets[g + 1] as usize];
                assert!(connected(&c.graphs[l], m), "level {l} group {g} is not connected");
                assert!(m.iter().all(|&i| voxel(i) == voxel(m[0])), "level {l} group {g} spans voxels");
                let rep = c.representative[l + 1][g];
                assert!(m.iter().any(|&i| c.representative[l][i as usize] == rep), "representative is a member's");
            }
            // Groups are maximal: two adjacent items in one voxel share a group.
            for i in 0..c.graphs[l].len() {
                for &j in c.graphs[l].row(i) {
                    if voxel(i as u32) == voxel(j) {
                        assert_eq!(p.group_of[i], p.group_of[j as usize]);
                    }
                }
            }
        }
        // Deeper taps only read the centre or a group adjacent to it (overshoot corrected),
        // and corrections did happen (groups of uneven sizes).
        assert_deeper_taps_adjacent(&c);
        assert!(c.stats.iter().map(|s| s.corrected).sum::<u64>() > 0);
        // Groups shrink by roughly 2x2 per level on these surfaces.
        let counts: Vec<usize> = t.levels.iter().map(|l| l.count).collect();
        assert!(counts.windows(2).all(|w| w[1] < w[0]), "{counts:?}");
    }
}

#[test]
fn backward_tables_are_exactly_the_transpose() {
    let c = compute(&shapes::prism(12, 3, 0.5, 1.0), &params(64, 4, TangentRule::Paper)).unwrap();
    for (l, lv) in c.tables.levels.iter().enumerate() {
        // An independent transpose: sort (source, slot) pairs.
        let mut pairs: Vec<(u32, u32)> = lv
            .tap_index
            .iter()
            .enumerate()
            .filter(|(s, _)| lv.tap_weight.as_ref().map_or(true, |w| w[*s] != 0.0))
            .map(|(s, &src)| (src, s as u32))
            .collect();
        pairs.sort_unstable();
        let slots: Vec<u32> = pairs.iter().map(|p| p.1).collect();
        assert_eq!(lv.back_slots, slots, "level {l}");
        for src in 0..lv.count {
            let n = pairs.iter().filter(|p| p.0 == src as u32).count() as u32;
            assert_eq!(lv.back_offsets[src + 1] - lv.back_offsets[src], n, "level {l} source {src}");
        }
        c.tables.view().validate().unwrap();
    }
}

#[test]
fn level0_weights_sum_to_one_and_graph_is_symmetric() {
    let c = compute(&shapes::cube(2), &params(48, 3, TangentRule::Paper)).unwrap();
    let lv = &c.tables.levels[0];
    let w = lv.tap_weight.as_ref().unwrap();
    for tap in w.chunks_exact(CORNERS) {
        let sum: f32 = tap.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "{tap:?}");
    }
    for g in &c.graphs {
        for i in 0..g.len() {
            for &j in g.row(i) {
                assert!(j as usize != i && g.adjacent(j, i as u32));
            }
        }
    }
}

#[test]
fn frames_are_orthonormal_tangent_to_the_face_and_follow_the_rule() {
    let mesh = shapes::prism(9, 3, 0.5, 1.0);
    for rule in [TangentRule::Paper, TangentRule::Vertex] {
        let c = compute(&mesh, &params(64, 1, rule)).unwrap();
        for (i, f) in c.texel_frame.iter().enumerate() {
            let n = mesh.face_normal_raw(c.texel_point[i].face as usize).normalize();
            assert!((f[2] - n).length() < 1e-12, "N is the face normal");
            assert!((f[0].length() - 1.0).abs() < 1e-12 && f[0].dot(n).abs() < 1e-12);
            assert!((f[1] - n.cross(f[0])).length() < 1e-12, "B = N x T");
            if rule == TangentRule::Paper {
                // Gram-Schmidt of w = +x against N: T is +x with its normal part removed.
                let want = (DVec3::X - n * n.x).normalize();
                assert!((f[0] - want).length() < 1e-12);
            }
        }
        if rule == TangentRule::Vertex {
            // Smoother than per-face: T varies continuously inside a face (blended), so two
            // texels of one face can differ.
            let by_face = |f: u32| c.texel_frame.iter().zip(&c.texel_point).filter(move |(_, p)| p.face == f).map(|(fr, _)| fr[0]);
            let varies = (0..mesh.triangles.len() as u32).any(|f| {
                let v: Vec<DVec3> = by_face(f).collect();
                v.windows(2).any(|w| (w[0] - w[1]).length() > 1e-6)
            });
            assert!(varies);
        }
    }
}
