//! precompute: the surface-CNN tables of one (unwrapped mesh, resolution), in one mmap-able,
//! content-addressed file.
//!
//! The stages, each in its module:
//! 1. [`texels`]: rasterize the UV layout (the coverage rule of [`crate::mesh::raster`]), texel size s (median rule),
//!    border texels continued past their chart's border;
//! 2. [`frames`]: tangent frames per texel (paper | vertex | smooth, from [`field`] | direction);
//! 3. [`trace`] + [`taps`]: level-0 geodesic walks and bilinear taps, failure replacement;
//! 4. [`graph`]: the texel graph per level;
//! 5. [`pooling`]: voxel × connected-component groups and their representatives;
//! 6. [`deeper`]: nearest taps of deeper levels with overshoot correction;
//! 7. backward tables by [`crate::tables::transpose`];
//! 8. [`gutter`]: where the surface continues under the unused pixels around each chart;
//!
//! then [`file`] writes it all and maps it back, and [`inspect`](mod@inspect) reads it for humans.

pub mod cli;
pub mod deeper;
pub mod field;
pub mod file;
pub mod frames;
pub mod graph;
pub mod gutter;
pub mod inspect;
pub mod input;
pub mod invariants;
pub mod pooling;
pub mod shapes;
pub mod stage;
pub mod taps;
pub mod texels;
pub mod trace;

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::tables::{LevelOwned, PoolingOwned, SurfaceTablesOwned, CENTRE, CORNERS, TAPS};
use glam::DVec3;
use graph::Graph;
use rayon::prelude::*;
use trace::{Surface, SurfacePoint};

pub use file::{Precompute, FORMAT_VERSION, MAGIC};
pub use inspect::{inspect, inspect_with, InspectOptions};

/// How tangent frames are chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TangentRule {
    /// The paper's: Gram–Schmidt of a fixed vector against N.
    Paper,
    /// The reference code's: area-weighted face tangents per vertex, interpolated.
    Vertex,
    /// The smoothest unit field (Knöppel et al. 2013, n = 1) on the vertices, interpolated;
    /// pulled towards least-curvature directions with `curvature_weight` (0: none).
    Smooth { curvature_weight: f64 },
    /// A world direction (unit) projected into each tangent plane, with a continuous fallback
    /// where it is nearly normal ([`frames::direction_tangent`]).
    Direction([f64; 3]),
}

impl TangentRule {
    /// The rule's kind (`paper`, `vertex`, `smooth`, `direction`).
    pub fn name(self) -> &'static str {
        match self {
            TangentRule::Paper => "paper",
            TangentRule::Vertex => "vertex",
            TangentRule::Smooth { .. } => "smooth",
            TangentRule::Direction(_) => "direction",
        }
    }
    /// The rule with its parameters, as `--tangents` takes it and the cache key and meta hold it:
    /// `paper`, `vertex`, `smooth`, `smooth:curvature=W`, `direction:X,Y,Z` (unit, as parsed).
    pub fn spec(self) -> String {
        match self {
            TangentRule::Smooth { curvature_weight } if curvature_weight != 0.0 => format!("smooth:curvature={curvature_weight}"),
            TangentRule::Direction([x, y, z]) => format!("direction:{x},{y},{z}"),
            r => r.name().to_string(),
        }
    }
    /// The kind's code in the file header (parameters are in the `meta` section).
    pub fn code(self) -> u32 {
        match self {
            TangentRule::Paper => 0,
            TangentRule::Vertex => 1,
            TangentRule::Smooth { .. } => 2,
            TangentRule::Direction(_) => 3,
        }
    }
    /// The kind of a header code, with default parameters (the file's `meta` has the real ones).
    pub fn from_code(c: u32) -> Option<Self> {
        match c {
            0 => Some(TangentRule::Paper),
            1 => Some(TangentRule::Vertex),
            2 => Some(TangentRule::Smooth { curvature_weight: 0.0 }),
            3 => Some(TangentRule::Direction([0.0; 3])),
            _ => None,
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        Self::parse_spec(s).ok()
    }
    /// Parse a [`TangentRule::spec`]; the message says what is wrong.
    pub fn parse_spec(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("unknown tangent rule {s:?} (paper, vertex, smooth, smooth:curvature=W, direction:X,Y,Z)");
        match s {
            "paper" => return Ok(TangentRule::Paper),
            "vertex" => return Ok(TangentRule::Vertex),
            "smooth" => return Ok(TangentRule::Smooth { curvature_weight: 0.0 }),
            _ => {}
        }
        if let Some(w) = s.strip_prefix("smooth:curvature=") {
            let w: f64 = w.trim().parse().map_err(|_| bad())?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(format!("tangent curvature weight {w} must be finite and >= 0"));
            }
            return Ok(TangentRule::Smooth { curvature_weight: w });
        }
        if let Some(d) = s.strip_prefix("direction:") {
            let v: Vec<f64> = d.split(',').map(|x| x.trim().parse::<f64>()).collect::<std::result::Result<_, _>>().map_err(|_| bad())?;
            let v = match v.as_slice() {
                &[x, y, z] => DVec3::new(x, y, z),
                _ => return Err(format!("direction {d:?} needs three comma-separated numbers X,Y,Z")),
            };
            return match v.try_normalize() {
                Some(u) if v.is_finite() => Ok(TangentRule::Direction(u.to_array())),
                _ => Err(format!("direction {d:?} must be finite and non-zero")),
            };
        }
        Err(bad())
    }
}

/// Every parameter that changes the tables.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    pub width: u32,
    pub height: u32,
    pub levels: usize,
    pub tangents: TangentRule,
}

/// Figures of one level, as stored in the file's `stats` section.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LevelStats {
    /// Items (texels at level 0, groups deeper).
    pub items: u64,
    /// Non-centre taps (8 per item).
    pub taps: u64,
    /// Taps whose walk or lookup failed (before replacement).
    pub failed: u64,
    /// Failed taps replaced by their mirror.
    pub mirrored: u64,
    /// Failed taps replaced by the centre.
    pub centred: u64,
    /// Overshoot corrections (deeper levels).
    pub corrected: u64,
    /// Undirected edges of the level's graph.
    pub graph_edges: u64,
    /// Taps found by walking on past the nominal length (deeper levels).
    pub extended: u64,
}

impl LevelStats {
    pub const FIELDS: [&'static str; 8] = ["items", "taps", "failed", "mirrored", "centred", "corrected", "graph_edges", "extended"];
    pub fn to_array(&self) -> [u64; 8] {
        [self.items, self.taps, self.failed, self.mirrored, self.centred, self.corrected, self.graph_edges, self.extended]
    }
    pub fn from_array(a: &[u64]) -> Self {
        LevelStats { items: a[0], taps: a[1], failed: a[2], mirrored: a[3], centred: a[4], corrected: a[5], graph_edges: a[6], extended: a[7] }
    }
}

/// Tables computed in memory (what the file stores, before writing).
pub struct Computed {
    pub tables: SurfaceTablesOwned,
    /// The mesh walked (the input, unchanged).
    pub mesh: Mesh,
    /// UV chart of each face.
    pub face_chart: Vec<u32>,
    /// Texel size per level (s·2^l).
    pub texel_size: Vec<f64>,
    /// Surface point of each used texel.
    pub texel_point: Vec<SurfacePoint>,
    pub texel_position: Vec<DVec3>,
    /// Rows T, B, N.
    pub texel_frame: Vec<[DVec3; 3]>,
    /// World end point of each non-centre level-0 tap (8 per texel, row-major taps without the
    /// centre), NaN where it failed.
    pub level0_landing: Vec<[f32; 3]>,
    /// Per level, the graph of its items.
    pub graphs: Vec<Graph>,
    /// Per level, the level-0 texel representing each item (identity at level 0).
    pub representative: Vec<Vec<u32>>,
    pub stats: Vec<LevelStats>,
    /// How border texels were placed, and how many there were.
    pub border_rule: texels::BorderRule,
    pub border: texels::BorderStats,
    /// The gutter around the charts (empty under [`texels::BorderRule::Clamp`]).
    pub gutter: gutter::Gutter,
    /// Wall time of each phase (name, seconds), for the log and the benchmark.
    pub timings: Vec<(String, f64)>,
    /// How the tangent field was made (solver figures, fallbacks), for meta; null for the
    /// rules without a solve.
    pub tangent_report: serde_json::Value,
}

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

/// [`compute`] with a chosen border-texel rule ([`texels::BorderRule::Clamp`] reproduces format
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
    let n = tex.pixel.len();
    // A texel belongs to its home face's chart, wherever a border texel's point lies.
    let texel_chart: Vec<u32> = tex.home.iter().map(|&f| face_chart[f as usize]).collect();
    let texel_position: Vec<DVec3> = tex.point.par_iter().map(|&p| surf.position(p)).collect();
    let (texel_frame, tangent_report) = frames::frames_with_report(mesh, &surf, &topo.links, &tex.point, params.tangents);
    clock.lap("frames");
    let look = taps::Lookup { mesh, width: w, height: h, at_pixel: &tex.at_pixel, face_chart: &face_chart, texel_chart: &texel_chart };

    // Level 0: bilinear taps.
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
            let r = taps::level0_texel(&surf, &look, t as u32, tex.point[t], &texel_frame[t], s, scratch);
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
    for (t, &bits) in valid0.iter().enumerate() {
        for k in (0..TAPS).filter(|&k| k != CENTRE && bits & (1 << k) == 0) {
            stats0.failed += 1;
            if bits & (1 << taps::mirror(k)) != 0 {
                stats0.mirrored += 1;
            } else {
                stats0.centred += 1;
            }
        }
        let _ = t;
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

    let mut levels = vec![LevelOwned::from_forward(n, CORNERS, idx0, Some(wt0))];
    clock.lap("level0 transpose");
    let mut poolings = Vec::new();
    let mut graphs = vec![g0];
    let mut representative: Vec<Vec<u32>> = vec![(0..n as u32).collect()];
    let mut stats = vec![stats0];
    let mut texel_size = vec![s];
    let mut texel_group: Vec<u32> = (0..n as u32).collect();
    let origin = mesh.bounds().map(|b| b.0).unwrap_or(DVec3::ZERO);

    for l in 0..params.levels - 1 {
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
                deeper::group_taps(&surf, &look, &g_next, &texel_group, gi as u32, tex.point[r], &texel_frame[r], sl, scratch)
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
        levels.push(LevelOwned::from_forward(m, 1, idx, None));
        poolings.push(PoolingOwned { offsets: groups.offsets, members: groups.members, group_of: groups.group_of });
        graphs.push(g_next);
        representative.push(rep_next);
        stats.push(st);
        texel_size.push(sl);
        clock.lap(format!("level{} taps", l + 1));
    }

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
