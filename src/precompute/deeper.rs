//! Deeper-level neighbourhoods (nearest) with overshoot correction.
//!
//! From the representative texel of each group of level l ≥ 1, the same 8 walks as at level 0
//! with the level's texel size s_l = 2^l·s, sampled at 8 equal steps along the path. Walking
//! the samples from the far end back toward the centre, the tap is the first sample whose
//! nearest texel belongs to a group adjacent to the centre group in the level's graph. When that
//! is not the far end itself, the tap is an *overshoot correction* (the far end landed on a group
//! that is not a neighbour: through a thin wall, across a gap between groups of very different
//! sizes). When the far end is still inside the centre group (a group elongated along the tap,
//! where a regular 2D grid would have its neighbour) and no sample found a neighbour, the walk
//! goes on up to twice its length and takes the first adjacent group: an *extension* (the
//! reference replaces such taps by their mirror, which reads the opposite side). No sample, or a
//! walk that leaves the surface: the tap fails and is replaced by its mirror, else by the centre
//! group (as at level 0).

use super::graph::Graph;
use super::taps::{mirror, tap_direction, Prepared};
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
    pub extended: u32,
}

#[allow(clippy::too_many_arguments)]
pub fn group_taps(
    surf: &Surface,
    look: &Prepared,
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
    let mut extended = 0;
    let adjacent = |p: &SurfacePoint| -> Option<u32> {
        let h = texel_group[look.nearest(*p)? as usize];
        (h != me && graph.adjacent(me, h)).then_some(h)
    };
    for k in 0..TAPS {
        if k == CENTRE {
            continue;
        }
        let (d, l) = tap_direction(k, frame[0], frame[1]);
        if surf.walk(start, d, s * l, SAMPLES, scratch).is_err() {
            continue;
        }
        for (back, p) in scratch.iter().rev().enumerate() {
            if let Some(h) = adjacent(p) {
                found[k] = Some(h);
                if back > 0 {
                    corrected += 1;
                }
                break;
            }
        }
        // Still inside the centre group at the far end (a group elongated along the tap):
        // the neighbour in this direction lies further on; walk on, up to twice the length.
        // (Only asked when no sample found a neighbour: the far end's lookup is a pure function
        // of the point, so skipping it elsewhere changes nothing but the time.)
        if found[k].is_none() && look.nearest(scratch[SAMPLES - 1]).is_some_and(|t| texel_group[t as usize] == me) {
            let _ = surf.walk(start, d, 2.0 * s * l, 2 * SAMPLES, scratch);
            if let Some(h) = scratch.iter().skip(SAMPLES).find_map(adjacent) {
                found[k] = Some(h);
                extended += 1;
            }
        }
    }
    let mut out = GroupTaps { index: [me; TAPS], failed: 0, mirrored: 0, centred: 0, corrected, extended };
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
