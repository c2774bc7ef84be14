//! Deeper-level neighbourhoods with overshoot correction: nearest (the default, [`DeeperTaps`])
//! or area-weighted (`--deeper-taps area`, below).
//!
//! **Nearest** (format version 3's taps): each group walks from its representative texel's
//! point, and each tap is the landing group below, alone.
//!
//! **Area.** Each group of level l ≥ 1 walks from its *centroid* (the mean position of its texels,
//! reached from its representative texel by a short walk along the tangent plane; the
//! representative alone sits up to half a group off the centre, by an amount that varies from
//! group to group wherever the texel lattice turns against the frame) the same 8 walks as at
//! level 0 with the level's texel size s_l = 2^l·s, in the representative's frame, sampled at
//! 8 equal steps along the path. Walking the samples from the far end back toward the centre,
//! the *landing point* is the first sample whose nearest texel belongs to a group adjacent to
//! the centre group in the level's graph. When that is not the far end itself, the tap is an
//! *overshoot correction* (the far end landed on a group that is not a neighbour: through a
//! thin wall, across a gap between groups of very different sizes). When the far end is still
//! inside the centre group (a group elongated along the tap, where a regular 2D grid would have
//! its neighbour) and no sample found a neighbour, the walk goes on up to twice its length and
//! lands on the first adjacent group: an *extension* (the reference replaces such taps by their
//! mirror, which reads the opposite side). No sample, or a walk that leaves the surface: the
//! tap fails and is replaced by its mirror, else by the centre group (as at level 0).
//!
//! The tap then reads the groups under a *footprint* at the landing point: the square of one
//! level-l cell (2^l·s on the surface, so 2^l·s / s_f pixels for the landing face's texel size
//! s_f) centred on the landing point, axis-aligned in the landing chart's texel lattice; each
//! group weighs the area of its texels' pixels inside the square. Only the centre group, the
//! landing group (the nearest one at the landing point, adjacent to the centre) and the graph
//! neighbours of either are kept (so the footprint does not reach through a thin wall either,
//! the overshoot correction's concern; the neighbours of the landing group are needed where a
//! turned diagonal tap lands more than one group away along an axis), and of those the
//! [`GROUPS`] largest, renormalized. On a lattice of square groups that is the
//! bilinear reading of the groups (a box footprint over box cells is the tent), the deeper
//! counterpart of level 0's bilinear taps; where the frame runs along the lattice and the
//! groups are whole blocks of it (the flat isometric grid), the square covers exactly one
//! group and the tap is the old nearest one, weight 1.
use super::graph::Graph;
use super::taps::{mirror, tap_direction, Prepared};
use super::trace::{Surface, SurfacePoint};
use crate::tables::{CENTRE, TAPS};
use glam::DVec3;

/// Samples along a deeper walk.
pub const SAMPLES: usize = 8;

/// How deeper taps start and read their groups (`precompute --deeper-taps`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DeeperTaps {
    /// Version 3's rule, the default: walks from the representative texel, each tap the
    /// landing group alone (one corner, no weights).
    #[default]
    Nearest,
    /// Walks from the group's centroid, each tap the groups under one level cell's footprint
    /// at the landing point, area-weighted (the module docs).
    Area,
}

impl DeeperTaps {
    pub fn name(self) -> &'static str {
        match self {
            DeeperTaps::Nearest => "nearest",
            DeeperTaps::Area => "area",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "nearest" => Some(DeeperTaps::Nearest),
            "area" => Some(DeeperTaps::Area),
            _ => None,
        }
    }
}

/// Most groups one deeper tap reads (the largest shares of its footprint).
pub const GROUPS: usize = 4;

/// Footprint shares below this (of the footprint's kept area) are dropped before the
/// renormalization: a group that little of the footprint covers moves the reading by under a
/// thousandth of its difference from the others, and each dropped group is a corner fewer to
/// gather. It also keeps a frame turned by well under a milliradian against the lattice
/// reading one group per tap as before: the smooth tangent field leaves the flat isometric
/// grid's frame turned by 1.3e-4 rad, a share of 1.3e-4 on the next group at every level.
pub const MIN_SHARE: f64 = 1e-3;

/// Where a group's walks start: the surface point reached from its representative texel's
/// point `rep` (world `rep_pos`) by walking straight toward `centroid` (the mean world position
/// of the group's texels, taken along the tangent plane); `rep` itself where the offset
/// vanishes or the walk stops early.
pub fn centre_start(surf: &Surface, rep: SurfacePoint, rep_pos: DVec3, centroid: DVec3, scratch: &mut Vec<SurfacePoint>) -> SurfacePoint {
    let n = surf.normal(rep.face);
    let off = centroid - rep_pos;
    let off = off - n * off.dot(n);
    let len = off.length();
    if !(len > 1e-12) || !len.is_finite() {
        return rep;
    }
    match surf.walk(rep, off / len, len, 1, scratch) {
        Ok(()) => scratch[0],
        Err(_) => rep,
    }
}

/// One deeper tap's reading: up to [`GROUPS`] (group, weight), weights summing to 1, largest
/// first (lowest group on ties); unused entries are (centre group, 0).
pub type Reading = [(u32, f32); GROUPS];

/// Taps of one group; `failed` and `corrected` count its failed and overshoot-corrected taps.
pub struct GroupTaps {
    pub taps: [Reading; TAPS],
    /// Most groups any of its taps reads (1 ..= [`GROUPS`]).
    pub kept: usize,
    pub failed: u32,
    pub mirrored: u32,
    pub centred: u32,
    pub corrected: u32,
    pub extended: u32,
}

/// The landing point's footprint reading of group `me`'s tap (see the module docs): `landed`
/// is the nearest group there (adjacent to `me`); it is also the fallback when the footprint
/// keeps nothing.
#[allow(clippy::too_many_arguments)]
fn read(look: &Prepared, graph: &Graph, texel_group: &[u32], me: u32, p: SurfacePoint, side: f64, landed: u32, area: &mut Vec<(u32, f64)>) -> Reading {
    look.footprint(p, side, texel_group, area);
    area.retain(|&(g, _)| g == me || g == landed || graph.adjacent(me, g) || graph.adjacent(landed, g));
    let total: f64 = area.iter().map(|e| e.1).sum();
    area.retain(|e| e.1 > MIN_SHARE * total);
    area.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    area.truncate(GROUPS);
    let mut out = [(me, 0.0f32); GROUPS];
    let kept: f64 = area.iter().map(|e| e.1).sum();
    if !(kept > 0.0) || !kept.is_finite() {
        out[0] = (landed, 1.0);
        return out;
    }
    for (o, &(g, a)) in out.iter_mut().zip(area.iter()) {
        *o = (g, (a / kept) as f32);
    }
    out
}

#[allow(clippy::too_many_arguments)]
/// The taps of group `me` walked from `start` in `frame` with the level's texel size `s`, read
/// by `reading`; `px_per_unit[f]` is face f's pixels per world unit (footprint sides in pixels).
pub fn group_taps(
    surf: &Surface,
    look: &Prepared,
    graph: &Graph,
    texel_group: &[u32],
    px_per_unit: &[f64],
    me: u32,
    start: SurfacePoint,
    frame: &[DVec3; 3],
    s: f64,
    reading: DeeperTaps,
    scratch: &mut Vec<SurfacePoint>,
    area: &mut Vec<(u32, f64)>,
) -> GroupTaps {
    let mut found = [None::<(SurfacePoint, u32)>; TAPS];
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
                found[k] = Some((*p, h));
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
            if let Some(hit) = scratch.iter().skip(SAMPLES).find_map(|p| adjacent(p).map(|h| (*p, h))) {
                found[k] = Some(hit);
                extended += 1;
            }
        }
    }
    let mut taps = [None::<Reading>; TAPS];
    for k in 0..TAPS {
        if let Some((p, h)) = found[k] {
            taps[k] = Some(match reading {
                DeeperTaps::Nearest => {
                    let mut one = [(me, 0.0f32); GROUPS];
                    one[0] = (h, 1.0);
                    one
                }
                DeeperTaps::Area => read(look, graph, texel_group, me, p, s * px_per_unit[p.face as usize], h, area),
            });
        }
    }
    let mut centre = [(me, 0.0f32); GROUPS];
    centre[0].1 = 1.0;
    let mut out = GroupTaps { taps: [centre; TAPS], kept: 1, failed: 0, mirrored: 0, centred: 0, corrected, extended };
    for k in 0..TAPS {
        if k == CENTRE {
            continue;
        }
        match (taps[k], taps[mirror(k)]) {
            (Some(r), _) => out.taps[k] = r,
            (None, Some(r)) => {
                out.failed += 1;
                out.mirrored += 1;
                out.taps[k] = r;
            }
            (None, None) => {
                out.failed += 1;
                out.centred += 1;
            }
        }
        out.kept = out.kept.max(out.taps[k].iter().filter(|e| e.1 > 0.0).count());
    }
    out
}
