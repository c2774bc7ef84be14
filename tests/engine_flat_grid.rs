//! On a flat square with an isometric UV (u = x, v = y, frames T = +u, B = +v) the surface
//! network is the 2D network: same features at every location away from the borders, at every
//! layer whose pooling groups are the 2×2 blocks of the image.

mod engine_util;

use engine_util::{random_image, random_vgg};
use glam::{DVec2, DVec3};
use surftex::engine::{CpuEngine, Domain, LayerSet, Network};
use surftex::engine::network::Stage;
use surftex::mesh::Mesh;
use surftex::precompute::{self, Params, TangentRule};

/// A k×k grid of quads over [0,1]² in the z = 0 plane, UV = (x, y).
fn flat_grid(k: usize) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=k {
        for i in 0..=k {
            let (x, y) = (i as f64 / k as f64, j as f64 / k as f64);
            m.positions.push(DVec3::new(x, y, 0.0));
            m.uvs.push(DVec2::new(x, y));
        }
    }
    let at = |i: usize, j: usize| (j * (k + 1) + i) as u32;
    for j in 0..k {
        for i in 0..k {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            m.triangles.push([a, b, c]);
            m.triangles.push([a, c, d]);
        }
    }
    m.uv_triangles = m.triangles.clone();
    m
}

#[test]
fn flat_grid_surface_features_equal_the_2d_network() {
    let res = 64usize;
    let mesh = flat_grid(8);
    let params = Params { width: res as u32, height: res as u32, levels: 6, tangents: TangentRule::Paper };
    let c = precompute::compute(&mesh, &params).unwrap();
    let t = c.tables.view();
    t.validate().unwrap();
    assert_eq!(t.levels[0].count, res * res, "every texel of the square is used");

    let vgg = random_vgg([8, 12, 16, 16, 16], 3);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let image = random_image(res * res, 4);
    // The surface input in texel order.
    let texels: Vec<f32> = t
        .texel_pixel
        .iter()
        .flat_map(|p| {
            let i = p[1] as usize * res + p[0] as usize;
            image[i * 3..i * 3 + 3].to_vec()
        })
        .collect();
    let surf = CpuEngine::new(&net, Domain::Surface(t.clone())).unwrap().features(&texels).unwrap();
    let dense = CpuEngine::new(&net, Domain::Grid { width: res, height: res }).unwrap().features(&image).unwrap();

    // Each level's items as pixels of that level, where the item is exactly an aligned
    // 2^l × 2^l block of level-0 texels (else None).
    let mut members: Vec<Vec<[u32; 2]>> = t.texel_pixel.iter().map(|p| vec![*p]).collect();
    let mut item_pixel: Vec<Vec<Option<(usize, usize)>>> = vec![t.texel_pixel.iter().map(|p| Some((p[0] as usize, p[1] as usize))).collect()];
    for (l, p) in t.poolings.iter().enumerate() {
        let mut next: Vec<Vec<[u32; 2]>> = vec![Vec::new(); p.groups()];
        for (i, &g) in p.group_of.iter().enumerate() {
            next[g as usize].extend_from_slice(&members[i]);
        }
        let side = 1u32 << (l + 1);
        item_pixel.push(
            next.iter()
                .map(|m| {
                    let (bx, by) = (m[0][0] / side, m[0][1] / side);
                    let block = m.len() == (side * side) as usize && m.iter().all(|q| q[0] / side == bx && q[1] / side == by);
                    block.then_some((bx as usize, by as usize))
                })
                .collect(),
        );
        members = next;
    }

    // Margin (in the level's pixels) beyond which the border cannot reach a location.
    let mut margin = 0usize;
    let mut compared_levels = Vec::new();
    for (s, stage) in net.stages[..net.depth()].iter().enumerate() {
        let (level, c) = match stage {
            Stage::Conv { level, conv } => {
                margin += 1;
                (*level, conv.cout)
            }
            Stage::Pool { level, channels } => {
                margin = margin.div_ceil(2) + 1;
                (level + 1, *channels)
            }
        };
        let side = res >> level;
        if side <= 2 * margin + 1 {
            break;
        }
        let aligned = item_pixel[level].iter().filter(|p| p.is_some()).count();
        if aligned * 10 < item_pixel[level].len() * 9 {
            // Pooling groups here are not the image's 2×2 blocks: the networks differ by design.
            eprintln!("{}: only {aligned}/{} groups are aligned blocks; stop comparing", net.names[s], item_pixel[level].len());
            break;
        }
        let (mut worst, mut n) = (0.0f64, 0);
        let scale = dense[s].iter().fold(0.0f32, |a, b| a.max(b.abs())) as f64;
        for (item, p) in item_pixel[level].iter().enumerate() {
            let Some((x, y)) = *p else { continue };
            if x < margin || y < margin || x + margin >= side || y + margin >= side {
                continue;
            }
            let d = &dense[s][(y * side + x) * c..(y * side + x + 1) * c];
            let f = &surf[s][item * c..(item + 1) * c];
            for (a, b) in d.iter().zip(f) {
                worst = worst.max((a - b).abs() as f64 / scale.max(1e-6));
            }
            n += 1;
        }
        assert!(n > 0, "{}: no interior location to compare", net.names[s]);
        assert!(worst < 1e-3, "{}: surface and 2D features differ by {worst:e} (relative to max {scale})", net.names[s]);
        compared_levels.push(level);
    }
    // Level 0 (two convs) and at least the first pooling must have been compared.
    assert!(compared_levels.iter().filter(|&&l| l == 0).count() >= 2, "{compared_levels:?}");
    assert!(compared_levels.iter().any(|&l| l >= 1), "{compared_levels:?}");
    eprintln!("compared levels {compared_levels:?}");
}
