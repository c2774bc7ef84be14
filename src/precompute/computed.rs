//! What [`super::compute()`] produces, in memory, before the file is written: the tables, the
//! geometry behind them, and the figures of each level.

use super::graph::Graph;
use super::trace::SurfacePoint;
use super::{gutter, texels};
use crate::mesh::Mesh;
use crate::tables::SurfaceTablesOwned;
use glam::DVec3;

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
