//! The stage runner: every table for one (mesh, parameters), in memory, in the order of the
//! steps listed in [`super`] (level 0, then each deeper level from the one above).

use super::graph::Graph;
use super::trace::{Surface, SurfacePoint};
use super::{deeper, frames, gutter, pooling, taps, texels, Computed, LevelStats, Params};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::tables::{LevelOwned, PoolingOwned, SurfaceTablesOwned, CENTRE, CORNERS, TAPS};
use glam::DVec3;
use rayon::prelude::*;

struct Clock(std::time::Instant, Vec<(String, f64)>);
impl Clock {
    fn lap(&mut self, name: impl Into<String>) {
        let now = std::time::Instant::now();
        self.1.push((name.into(), (now - self.0).as_secs_f64()));
        self.0 = now;
    }
}

/// Compute every table for `mesh` (which must have UVs) in memory.
pub fn compute(mesh: &Mesh, params: &Params) -> Result<Computed> {
    compute_with(mesh, params, texels::BorderRule::Continue)
}

/// [`compute()`] with a chosen border-texel rule ([`texels::BorderRule::Clamp`] reproduces format
/// version 2's placement, without a gutter: for measuring the old rule beside the new one).
pub fn compute_with(mesh: &Mesh, params: &Params, border_rule: texels::BorderRule) -> Result<Computed> {
    let (w, h) = (params.width, params.height);
    if !mesh.has_uvs() {
        return Err(Error::Internal("precompute needs a mesh with UVs".into()));
    }
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(Error::Internal(format!("resolution {w}x{h} is out of range (1..=16384)")));
    }
    if params.levels == 0 || params.levels > 16 {
        return Err(Error::Internal(format!("levels must be in 1..=16, not {}", params.levels)));
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) || mesh.uvs.iter().any(|p| !p.is_finite()) {
        return Err(Error::Internal("mesh has non-finite positions or UVs".into()));
    }
    let mut clock = Clock(std::time::Instant::now(), Vec::new());
    let topo = mesh.topology();
    let surf = Surface::new(mesh, &topo.links);
    let face_chart = texels::charts(mesh, &topo.links);
    let s = texels::texel_size(mesh, w, h)
        .ok_or_else(|| Error::Internal("no triangle has both a world and a UV area".into()))?;
    clock.lap("topology");
    let mut tex = texels::rasterize(mesh, w, h)?;
    clock.lap("rasterize");
    let border = match border_rule {
        texels::BorderRule::Continue => texels::continue_border(&surf, mesh, &mut tex, w, h),
        texels::BorderRule::Clamp => texels::BorderStats { border: tex.border.len() as u64, stopped: tex.border.len() as u64 },
    };
    clock.lap("border");
    // A texel belongs to its home face's chart, wherever a border texel's point lies.
    let texel_chart: Vec<u32> = tex.home.iter().map(|&f| face_chart[f as usize]).collect();
    let texel_position: Vec<DVec3> = tex.point.par_iter().map(|&p| surf.position(p)).collect();
    let (texel_frame, tangent_report) = frames::frames_with_report(mesh, &surf, &topo.links, &tex.point, params.tangents);
    clock.lap("frames");
    let look = taps::Lookup { mesh, width: w, height: h, at_pixel: &tex.at_pixel, face_chart: &face_chart, texel_chart: &texel_chart };

    let prepared = look.prepared();
    let walk = Walk { surf: &surf, look: &prepared, point: &tex.point, frame: &texel_frame };
    let (mut pyramid, landing) = level0(&walk, s, &mut clock);
    let origin = mesh.bounds().map(|b| b.0).unwrap_or(DVec3::ZERO);
    deeper_levels(&mut pyramid, &walk, &texel_position, origin, s, params.levels, &mut clock);
    let Pyramid { levels, poolings, graphs, representative, stats, texel_size } = pyramid;

    let gutter = match border_rule {
        texels::BorderRule::Continue => gutter::gutter(&surf, mesh, &topo.links, &look, w, h),
        texels::BorderRule::Clamp => gutter::Gutter::default(),
    };
    clock.lap("gutter");
    let tables = SurfaceTablesOwned { width: w, height: h, texel_pixel: tex.pixel, levels, poolings };
    Ok(Computed {
        tables,
        mesh: mesh.clone(),
        face_chart,
        texel_size,
        texel_point: tex.point,
        texel_position,
        texel_frame,
        level0_landing: landing,
        graphs,
        representative,
        stats,
        border_rule,
        border,
        gutter,
        timings: clock.1,
        tangent_report,
    })
}

/// What every level's taps walk from: the surface, the texel lookup, and each used texel's
/// surface point and frame.
struct Walk<'a> {
    surf: &'a Surface<'a>,
    look: &'a taps::Prepared,
    point: &'a [SurfacePoint],
    frame: &'a [[DVec3; 3]],
}

/// The levels built so far, one entry per level in each list (poolings: one between each two).
struct Pyramid {
    levels: Vec<LevelOwned>,
    poolings: Vec<PoolingOwned>,
    graphs: Vec<Graph>,
    representative: Vec<Vec<u32>>,
    stats: Vec<LevelStats>,
    texel_size: Vec<f64>,
}

/// Level 0: every texel's bilinear taps from its 8 walks (failed taps replaced in
/// [`taps::level0_texel`]), their figures, and the texel graph from the valid taps. Returns
/// the one-level pyramid and the walks' landing points.
fn level0(walk: &Walk, s: f64, clock: &mut Clock) -> (Pyramid, Vec<[f32; 3]>) {
    let n = walk.point.len();
    let per = TAPS * CORNERS;
    let mut idx0 = vec![0u32; n * per];
    let mut wt0 = vec![0f32; n * per];
    let mut landing = vec![[f32::NAN; 3]; n * (TAPS - 1)];
    let mut valid0 = vec![0u16; n];
    idx0.par_chunks_mut(per)
        .zip(wt0.par_chunks_mut(per))
        .zip(landing.par_chunks_mut(TAPS - 1))
        .zip(valid0.par_iter_mut())
        .enumerate()
        .for_each_init(Vec::new, |scratch, (t, (((ix, wt), land), valid))| {
            let r = taps::level0_texel(walk.surf, walk.look, t as u32, walk.point[t], &walk.frame[t], s, scratch);
            ix.copy_from_slice(&r.index);
            wt.copy_from_slice(&r.weight);
            let mut bits = 0u16;
            for k in 0..TAPS {
                if r.valid[k] {
                    bits |= 1 << k;
                }
                if k != CENTRE {
                    if let Some(p) = r.landing[k] {
                        land[k - (k > CENTRE) as usize] = [p.x as f32, p.y as f32, p.z as f32];
                    }
                }
            }
            *valid = bits;
        });
    clock.lap("level0 walks");
    let mut stats0 = LevelStats { items: n as u64, taps: (n * (TAPS - 1)) as u64, ..Default::default() };
    for &bits in &valid0 {
        for k in (0..TAPS).filter(|&k| k != CENTRE && bits & (1 << k) == 0) {
            stats0.failed += 1;
            if bits & (1 << taps::mirror(k)) != 0 {
                stats0.mirrored += 1;
            } else {
                stats0.centred += 1;
            }
        }
    }
    // Level-0 graph from valid taps.
    let g0 = Graph::symmetric(n, |t, row| {
        for tap in (0..TAPS).filter(|&tap| tap != CENTRE && valid0[t] & (1 << tap) != 0) {
            for c in 0..CORNERS {
                let slot = t * per + tap * CORNERS + c;
                if wt0[slot] > 0.0 {
                    row.push(idx0[slot]);
                }
            }
        }
    });
    stats0.graph_edges = g0.edges() as u64;
    drop(valid0);
    clock.lap("level0 graph");

    let level = LevelOwned::from_forward(n, CORNERS, idx0, Some(wt0));
    clock.lap("level0 transpose");
    let pyramid = Pyramid {
        levels: vec![level],
        poolings: Vec::new(),
        graphs: vec![g0],
        representative: vec![(0..n as u32).collect()],
        stats: vec![stats0],
        texel_size: vec![s],
    };
    (pyramid, landing)
}

/// Levels 1 … `levels` − 1, each pooled from the one above (voxels of cell 2^l·s × connected
/// components) and tapped from its groups' representatives ([`deeper::group_taps`]: nearest
/// taps, overshoot correction).
fn deeper_levels(pyramid: &mut Pyramid, walk: &Walk, texel_position: &[DVec3], origin: DVec3, s: f64, levels: usize, clock: &mut Clock) {
    let n = walk.point.len();
    let Pyramid { levels: tables, poolings, graphs, representative, stats, texel_size } = pyramid;
    let mut texel_group: Vec<u32> = (0..n as u32).collect();
    for l in 0..levels - 1 {
        let cell = s * 2f64.powi(l as i32 + 1);
        let reps = &representative[l];
        let pos: Vec<DVec3> = reps.iter().map(|&r| texel_position[r as usize]).collect();
        let groups = pooling::group(&graphs[l], &pos, origin, cell);
        let m = groups.offsets.len() - 1;
        let g_next = graphs[l].contract(&groups.offsets, &groups.members, &groups.group_of);
        let rep_next: Vec<u32> = groups.centre_item.iter().map(|&c| reps[c as usize]).collect();
        texel_group.par_iter_mut().for_each(|g| *g = groups.group_of[*g as usize]);
        clock.lap(format!("level{} pooling", l + 1));
        let sl = s * 2f64.powi(l as i32 + 1);
        let per_group: Vec<deeper::GroupTaps> = (0..m)
            .into_par_iter()
            .map_init(Vec::new, |scratch, gi| {
                let r = rep_next[gi] as usize;
                deeper::group_taps(walk.surf, walk.look, &g_next, &texel_group, gi as u32, walk.point[r], &walk.frame[r], sl, scratch)
            })
            .collect();
        let mut st = LevelStats { items: m as u64, taps: (m * (TAPS - 1)) as u64, graph_edges: g_next.edges() as u64, ..Default::default() };
        let mut idx = Vec::with_capacity(m * TAPS);
        for gt in &per_group {
            idx.extend_from_slice(&gt.index);
            st.failed += gt.failed as u64;
            st.mirrored += gt.mirrored as u64;
            st.centred += gt.centred as u64;
            st.corrected += gt.corrected as u64;
            st.extended += gt.extended as u64;
        }
        tables.push(LevelOwned::from_forward(m, 1, idx, None));
        poolings.push(PoolingOwned { offsets: groups.offsets, members: groups.members, group_of: groups.group_of });
        graphs.push(g_next);
        representative.push(rep_next);
        stats.push(st);
        texel_size.push(sl);
        clock.lap(format!("level{} taps", l + 1));
    }
}
