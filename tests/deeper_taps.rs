//! Deeper levels' 3×3 neighbourhoods read by area (`precompute --deeper-taps area`,
//! docs/precompute-format.md, "Deeper levels"): walks from the group's centroid, each tap
//! reading the groups under one level cell's footprint at its landing point, area-weighted.
//! The default (nearest) stays format 3's taps: one group per tap.
//!
//! - On the axis-aligned flat grid (frame along the texel lattice, groups the 2^l blocks) every
//!   footprint covers exactly one group: the levels stay nearest (one corner, no weights), the
//!   2D network's stencil (`tests/engine_flat_grid.rs` checks the network itself).
//! - Where the frame turns against the lattice (as on any curved chart) a tap lands between
//!   groups; its reading is then the bilinear one over the block centres, so the weighted mean
//!   of the centres it reads is its landing point. Nearest taps from the representative texel
//!   missed it by up to a group (some neighbours read twice, others never).
//! - Weights sum to 1 and the tables are the same bytes whatever the thread count.

use glam::DVec3;
use surftex::precompute::taps::tap_direction;
use surftex::precompute::texels::BorderRule;
use surftex::precompute::{self, file, shapes, Computed, DeeperTaps, Params, TangentRule};
use surftex::tables::{CENTRE, TAPS};

fn grid_tables(res: u32, levels: usize, tangents: TangentRule, deeper: DeeperTaps) -> Computed {
    precompute::compute_deeper(&shapes::grid(8, 1.0), &Params { width: res, height: res, levels, tangents }, BorderRule::Continue, deeper).unwrap()
}

/// Each level-l group's texels and the mean of their positions, for l = 0 … L−1.
fn group_centroids(c: &Computed) -> Vec<(Vec<u32>, Vec<DVec3>)> {
    let t = &c.tables;
    let mut group: Vec<u32> = (0..t.texel_pixel.len() as u32).collect();
    let mut out = Vec::new();
    for l in 0..t.levels.len() {
        if l > 0 {
            let p = &t.poolings[l - 1];
            group.iter_mut().for_each(|g| *g = p.group_of[*g as usize]);
        }
        let mut sum = vec![(DVec3::ZERO, 0usize); t.levels[l].count];
        for (i, &g) in group.iter().enumerate() {
            sum[g as usize].0 += c.texel_position[i];
            sum[g as usize].1 += 1;
        }
        out.push((group.clone(), sum.iter().map(|(s, n)| *s / *n as f64).collect()));
    }
    out
}

#[test]
fn deeper_taps_on_the_aligned_flat_grid_are_nearest() {
    for tangents in [TangentRule::Paper, TangentRule::Direction([1.0, 0.0, 0.0])] {
        let c = grid_tables(64, 5, tangents, DeeperTaps::Area);
        assert_eq!(c.tables, grid_tables(64, 5, tangents, DeeperTaps::Nearest).tables, "{tangents:?}: area reads as nearest");
        for (l, lv) in c.tables.levels.iter().enumerate().skip(1) {
            assert_eq!(lv.corners, 1, "{tangents:?} level {l}: one group per tap");
            assert!(lv.tap_weight.is_none(), "{tangents:?} level {l}: no weights");
        }
    }
}

#[test]
fn deeper_taps_read_the_groups_bilinearly_where_the_frame_turns() {
    let (res, levels) = (64u32, 4usize);
    for deg in [20.0f64, 36.87] {
        let a = deg.to_radians();
        let turned = TangentRule::Direction([a.cos(), a.sin(), 0.0]);
        // The default keeps one group per tap.
        let nearest = grid_tables(res, levels, turned, DeeperTaps::Nearest);
        assert!(nearest.tables.levels.iter().skip(1).all(|lv| lv.corners == 1 && lv.tap_weight.is_none()), "{deg}°: nearest");
        let c = grid_tables(res, levels, turned, DeeperTaps::Area);
        let groups = group_centroids(&c);
        let t = &c.tables;
        let s0 = c.texel_size[0];
        for l in 1..levels {
            let lv = &t.levels[l];
            let k = lv.corners;
            assert!(k > 1, "{deg}° level {l}: taps land between groups, so some read several");
            let w = lv.tap_weight.as_deref().expect("weighted level");
            let (group, centre) = (&groups[l].0, &groups[l].1);
            // Interior: every texel of the group at least 2^(l+1) + 1 texels from the image edge,
            // so no tap or footprint reaches the mesh boundary.
            let margin = (1u32 << (l + 1)) + 1;
            let mut interior = vec![true; lv.count];
            for (i, px) in t.texel_pixel.iter().enumerate() {
                if px[0] < margin || px[1] < margin || px[0] >= res - margin || px[1] >= res - margin {
                    interior[group[i] as usize] = false;
                }
            }
            let (mut worst, mut checked) = (0f64, 0usize);
            for g in (0..lv.count).filter(|&g| interior[g]) {
                let rep = c.representative[l][g] as usize;
                let f = c.texel_frame[rep];
                for tap in (0..TAPS).filter(|&tap| tap != CENTRE) {
                    let base = (g * TAPS + tap) * k;
                    let sum: f32 = w[base..base + k].iter().sum();
                    assert!((sum - 1.0).abs() < 1e-5, "{deg}° level {l} group {g} tap {tap}: weights sum to {sum}");
                    let read: DVec3 = (base..base + k).map(|s| centre[lv.tap_index[s] as usize] * w[s] as f64).sum();
                    let (d, len) = tap_direction(tap, f[0], f[1]);
                    let want = centre[g] + d * (len * c.texel_size[l]);
                    worst = worst.max((read - want).length() / s0);
                    checked += 1;
                }
            }
            assert!(checked > 0, "{deg}° level {l}: no interior group");
            // f32 weights; the walks' landing points are exact up to round-off.
            assert!(worst < 0.01, "{deg}° level {l}: a tap's reading is centred {worst:.3} texels off its landing point");
        }
    }
}

#[test]
fn weighted_deeper_taps_are_the_same_bytes_whatever_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    // A curved mesh with several charts: the deeper levels are weighted.
    let mesh = shapes::prism(24, 12, 0.5 / std::f64::consts::PI, 1.0);
    let p = Params { width: 96, height: 96, levels: 4, tangents: TangentRule::default() };
    let run = |threads: usize, name: &str| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let c = pool.install(|| precompute::compute_deeper(&mesh, &p, BorderRule::Continue, DeeperTaps::Area)).unwrap();
        assert!(c.tables.levels[1].corners > 1, "level 1 is weighted");
        c.tables.view().validate().unwrap();
        let path = tmp.path().join(name);
        pool.install(|| file::write(&path, &"ab".repeat(32), &"cd".repeat(32), &p, &c)).unwrap();
        std::fs::read(path).unwrap()
    };
    let (a, b, c) = (run(1, "a"), run(2, "b"), run(3, "c"));
    assert!(a == b && b == c);
}
