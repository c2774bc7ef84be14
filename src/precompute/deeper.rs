//! Deeper-level neighbourhoods (nearest) with overshoot correction.
//!
//! From the representative texel of each group of level l ≥ 1, the same 8 walks as at level 0
//! with the level's texel size s_l = 2^l·s, sampled at 8 equal steps along the path. Walking
//! the samples from the far end back toward the centre, the tap is the first sample whose
//! nearest texel belongs to a group adjacent to the centre group in the level's graph. When that
//! is not the far end itself, the tap is an *overshoot correction* (the far end landed on a group
//! that is not a neighbour: through a thin wall, across a gap between groups of very different
//! sizes). No such sample, or a walk that leaves the surface: the tap fails and is replaced by
//! its mirror, else by the centre group (as at level 0).

use super::graph::Graph;
use super::taps::{mirror, tap_direction, Lookup};
use super::trace::{Surface, SurfacePoint};
use crate::tables::{CENTRE, TAPS};
use glam::DVec3;

/// Samples along a deeper walk.
pub const SAMPLES: usize = 8;

/// Taps of one group; `failed` and `corrected` count its failed and overshoot-corrected taps.
pub struct GroupTaps {
    pub index: [u32; TAPS],
    pub failed: u32,
    pub mirrored: u32,
    pub centred: u32,
    pub corrected: u32,
}

#[allow(clippy::too_many_arguments)]
pub fn group_taps(
    surf: &Surface,
    look: &Lookup,
    graph: &Graph,
    texel_group: &[u32],
    me: u32,
    start: SurfacePoint,
    frame: &[DVec3; 3],
    s: f64,
    scratch: &mut Vec<SurfacePoint>,
) -> GroupTaps {
    let mut found = [None::<u32>; TAPS];
    let mut corrected = 0;
    for k in 0..TAPS {
        if k == CENTRE {
            continue;
        }
        let (d, l) = tap_direction(k, frame[0], frame[1]);
        if surf.walk(start, d, s * l, SAMPLES, scratch).is_err() {
            continue;
        }
        for (back, p) in scratch.iter().rev().enumerate() {
            let Some(t) = look.nearest(*p) else { continue };
            let h = texel_group[t as usize];
            if h != me && graph.adjacent(me, h) {
                found[k] = Some(h);
                if back > 0 {
                    corrected += 1;
                }
                break;
            }
        }
    }
    let mut out = GroupTaps { index: [me; TAPS], failed: 0, mirrored: 0, centred: 0, corrected };
    for k in 0..TAPS {
        if k == CENTRE {
            continue;
        }
        match (found[k], found[mirror(k)]) {
            (Some(h), _) => out.index[k] = h,
            (None, Some(h)) => {
                out.failed += 1;
                out.mirrored += 1;
                out.index[k] = h;
            }
            (None, None) => {
                out.failed += 1;
                out.centred += 1;
            }
        }
    }
    out
}
