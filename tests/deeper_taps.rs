//! Deeper levels' 3×3 neighbourhoods where the frame turns against the texel lattice (as on any
//! curved chart): the 8 nearest taps of a group reach 8 different neighbour groups, as a 2D
//! network's 3×3 conv does after pooling. Walking from the representative texel (up to half a
//! group off the group's centre) they did not: on a flat grid with the frame turned 36.87°, no
//! level-1 group reached 8 different neighbours (5.9 on average), so the deeper convs read
//! some neighbours twice and others never.

use surftex::precompute::{self, Params, TangentRule};
use surftex::tables::{CENTRE, TAPS};

/// Per level l ≥ 1 (up to `levels` − 1): the share of interior groups (every texel at least
/// 2^(l+1) + 1 texels from the image edge, so no tap leaves the mesh) whose 8 taps reach 8
/// different groups other than itself.
fn distinct_shares(res: u32, levels: usize, tangents: TangentRule) -> Vec<f64> {
    let mesh = precompute::shapes::grid(8, 1.0);
    let c = precompute::compute(&mesh, &Params { width: res, height: res, levels, tangents }).unwrap();
    let t = &c.tables;
    let mut group: Vec<u32> = (0..t.texel_pixel.len() as u32).collect();
    let mut out = Vec::new();
    for l in 1..levels {
        let p = &t.poolings[l - 1];
        group.iter_mut().for_each(|g| *g = p.group_of[*g as usize]);
        let m = t.levels[l].count;
        let margin = (1u32 << (l + 1)) + 1;
        let mut interior = vec![true; m];
        for (i, px) in t.texel_pixel.iter().enumerate() {
            if px[0] < margin || px[1] < margin || px[0] >= res - margin || px[1] >= res - margin {
                interior[group[i] as usize] = false;
            }
        }
        let (mut ok, mut all) = (0, 0);
        for g in (0..m).filter(|&g| interior[g]) {
            let mut seen: Vec<u32> = (0..TAPS).filter(|&k| k != CENTRE).map(|k| t.levels[l].tap_index[g * TAPS + k]).filter(|&h| h as usize != g).collect();
            seen.sort_unstable();
            seen.dedup();
            all += 1;
            ok += (seen.len() == TAPS - 1) as usize;
        }
        assert!(all > 0, "level {l} has interior groups");
        out.push(ok as f64 / all as f64);
    }
    out
}

#[test]
fn deeper_taps_reach_eight_neighbours_when_the_frame_turns() {
    for deg in [20.0f64, 36.87] {
        let a = deg.to_radians();
        let shares = distinct_shares(64, 4, TangentRule::Direction([a.cos(), a.sin(), 0.0]));
        for (l, s) in shares.iter().enumerate() {
            assert!(*s >= 0.95, "frame turned {deg}°, level {}: {s:.3} of the interior groups reach 8 neighbours", l + 1);
        }
    }
    // And on the lattice's own axes, every one (the 2D network's stencil).
    let shares = distinct_shares(64, 4, TangentRule::Direction([1.0, 0.0, 0.0]));
    assert!(shares.iter().all(|&s| s == 1.0), "aligned: {shares:?}");
}
