//! The surface-CNN tables as the engines consume them: plain data, no geometry.
//!
//! `precompute` builds a [`SurfaceTablesOwned`] and writes it into the precompute file; readers
//! map that file and get a [`SurfaceTables`] whose slices point straight into the mapping.
//! The engines only ever see [`SurfaceTables`], so they can be tested on tables built by hand.
//!
//! Conventions (also in `docs/precompute-format.md`):
//! - A 3×3 kernel has [`TAPS`] taps in row-major order of (dy, dx) over {-1,0,1}²; tap 4 is the
//!   centre. dx runs along the tangent T, dy along the bitangent B (image rows go down, so the
//!   2D network's row offset dy corresponds to +B when the UV v axis points up; see precompute).
//! - Level 0 taps are bilinear: [`CORNERS`] (index, weight) pairs per tap. Unused corners have
//!   weight 0 (their index is the centre texel). Deeper levels are nearest: one index per tap.
//! - Failed taps are already replaced in the table (mirrored tap, else the centre), so the
//!   engines never see an invalid index.
//! - Backward tables are the exact transpose of the forward ones: for each source item, the
//!   ascending list of flat tap *slots* that read it, `slot = (target * TAPS + tap) * corners +
//!   corner`; the weight of a slot is `tap_weight[slot]` (1 for nearest levels). Slots with
//!   weight 0 are left out.
//! - Pooling from level l to l+1 groups every level-l item into exactly one level-(l+1) group:
//!   CSR `offsets` (N_{l+1}+1) over `members` (N_l, a permutation of 0..N_l), plus `group_of`.

use crate::error::{Error, Result};

/// Taps of a 3×3 kernel.
pub const TAPS: usize = 9;
/// Index of the centre tap.
pub const CENTRE: usize = 4;
/// Bilinear corners of a level-0 tap.
pub const CORNERS: usize = 4;

/// One level's convolution neighbourhoods, borrowed.
#[derive(Clone, Copy, Debug)]
pub struct Level<'a> {
    /// Items at this level (used texels at level 0, pooling groups deeper).
    pub count: usize,
    /// Corners per tap: [`CORNERS`] at level 0 (bilinear), 1 deeper (nearest).
    pub corners: usize,
    /// `count * TAPS * corners` indices into this level's items.
    pub tap_index: &'a [u32],
    /// Weights matching `tap_index`; `None` means all 1 (nearest levels).
    pub tap_weight: Option<&'a [f32]>,
    /// CSR offsets over source items (`count + 1`).
    pub back_offsets: &'a [u32],
    /// Flat tap slots reading each source, ascending within a source.
    pub back_slots: &'a [u32],
}

/// Pooling groups from one level to the next, borrowed.
#[derive(Clone, Copy, Debug)]
pub struct Pooling<'a> {
    /// CSR offsets over groups of the next level (`groups + 1`).
    pub offsets: &'a [u32],
    /// Items of this level, grouped (a permutation of `0..items`).
    pub members: &'a [u32],
    /// For each item of this level, its group in the next level.
    pub group_of: &'a [u32],
}

impl Pooling<'_> {
    pub fn groups(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
}

/// All tables of one (mesh, resolution), borrowed.
#[derive(Clone, Debug)]
pub struct SurfaceTables<'a> {
    pub width: u32,
    pub height: u32,
    /// Pixel (x, y) of each used level-0 texel; y counts rows from the top of the image.
    pub texel_pixel: &'a [[u32; 2]],
    pub levels: Vec<Level<'a>>,
    /// `levels.len() - 1` poolings; `poolings[l]` maps level l to level l+1.
    pub poolings: Vec<Pooling<'a>>,
}

/// Owned storage for one level.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelOwned {
    pub count: usize,
    pub corners: usize,
    pub tap_index: Vec<u32>,
    pub tap_weight: Option<Vec<f32>>,
    pub back_offsets: Vec<u32>,
    pub back_slots: Vec<u32>,
}

/// Owned storage for one pooling.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoolingOwned {
    pub offsets: Vec<u32>,
    pub members: Vec<u32>,
    pub group_of: Vec<u32>,
}

/// Owned tables, as precompute builds them and tests construct them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceTablesOwned {
    pub width: u32,
    pub height: u32,
    pub texel_pixel: Vec<[u32; 2]>,
    pub levels: Vec<LevelOwned>,
    pub poolings: Vec<PoolingOwned>,
}

impl SurfaceTablesOwned {
    pub fn view(&self) -> SurfaceTables<'_> {
        SurfaceTables {
            width: self.width,
            height: self.height,
            texel_pixel: &self.texel_pixel,
            levels: self.levels.iter().map(LevelOwned::view).collect(),
            poolings: self.poolings.iter().map(PoolingOwned::view).collect(),
        }
    }
}

impl LevelOwned {
    /// A level from its forward taps; the backward table is derived by [`transpose`].
    pub fn from_forward(
        count: usize,
        corners: usize,
        tap_index: Vec<u32>,
        tap_weight: Option<Vec<f32>>,
    ) -> Self {
        let (back_offsets, back_slots) = transpose(count, &tap_index, tap_weight.as_deref());
        LevelOwned { count, corners, tap_index, tap_weight, back_offsets, back_slots }
    }
    pub fn view(&self) -> Level<'_> {
        Level {
            count: self.count,
            corners: self.corners,
            tap_index: &self.tap_index,
            tap_weight: self.tap_weight.as_deref(),
            back_offsets: &self.back_offsets,
            back_slots: &self.back_slots,
        }
    }
}

impl PoolingOwned {
    /// A pooling from `group_of` (each item's group); groups are numbered 0..groups.
    pub fn from_group_of(group_of: Vec<u32>, groups: usize) -> Self {
        let (offsets, members) = crate::csr::by_row(groups, group_of.iter().enumerate().map(|(i, &g)| (g, i as u32)));
        PoolingOwned { offsets, members, group_of }
    }
    pub fn view(&self) -> Pooling<'_> {
        Pooling { offsets: &self.offsets, members: &self.members, group_of: &self.group_of }
    }
}

/// The transpose of a forward tap table: CSR over sources of the slots that read them, slots
/// ascending within a source (a counting sort, so deterministic and linear). Zero-weight slots
/// are left out.
pub fn transpose(count: usize, tap_index: &[u32], tap_weight: Option<&[f32]>) -> (Vec<u32>, Vec<u32>) {
    let live = move |&(slot, _): &(usize, &u32)| tap_weight.map_or(true, |w| w[slot] != 0.0);
    crate::csr::by_row(count, tap_index.iter().enumerate().filter(live).map(|(slot, &src)| (src, slot as u32)))
}

impl SurfaceTables<'_> {
    /// Check every index and size, so that engines can index without failing. Called by the
    /// precompute file reader on every load: a corrupt file is refused here, never panics later.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Internal(format!("inconsistent surface tables: {m}")));
        if self.levels.is_empty() {
            return bad("no levels".into());
        }
        if self.poolings.len() + 1 != self.levels.len() {
            return bad(format!("{} levels but {} poolings", self.levels.len(), self.poolings.len()));
        }
        if self.texel_pixel.len() != self.levels[0].count {
            return bad("texel_pixel length differs from level-0 count".into());
        }
        // In range and unique: one pixel per texel (a bitmap over W×H; file readers bound W and
        // H by their limit first, this guard only keeps a hand-built table from allocating).
        if self.width as u64 * self.height as u64 > 1 << 32 {
            return bad(format!("dimensions {}x{} are too large", self.width, self.height));
        }

        let mut taken = vec![0u64; (self.width as usize * self.height as usize).div_ceil(64)];
        for (t, p) in self.texel_pixel.iter().enumerate() {
            if p[0] >= self.width || p[1] >= self.height {
                return bad(format!("texel pixel {p:?} outside {}x{}", self.width, self.height));
            }
            let i = p[1] as usize * self.width as usize + p[0] as usize;
            if taken[i / 64] & (1 << (i % 64)) != 0 {
                return bad(format!("texel {t}: pixel {p:?} is used by another texel"));
            }
            taken[i / 64] |= 1 << (i % 64);
        }
        for (l, lv) in self.levels.iter().enumerate() {
            let n = lv.count;
            if lv.corners == 0 || lv.tap_index.len() != n * TAPS * lv.corners {
                return bad(format!("level {l}: tap table has wrong length"));
            }
            if lv.tap_index.iter().any(|&i| i as usize >= n) {
                return bad(format!("level {l}: tap index out of range"));
            }
            if let Some(w) = lv.tap_weight {
                if w.len() != lv.tap_index.len() {
                    return bad(format!("level {l}: tap weights have the wrong length"));
                }
                if let Some(x) = w.iter().find(|x| !(x.is_finite() && (0.0..=1.0).contains(*x))) {
                    return bad(format!("level {l}: tap weight {x} outside [0, 1]"));
                }
                // Every tap is bilinear over its kept corners (failed taps are replaced), so its
                // weights sum to 1 up to f32 round-off.
                for (k, tap) in w.chunks_exact(lv.corners).enumerate() {
                    let sum: f32 = tap.iter().sum();
                    if (sum - 1.0).abs() > 1e-3 {
                        return bad(format!("level {l}: item {} tap {}: weights sum to {sum}, not 1", k / TAPS, k % TAPS));
                    }
                }
            }
            if lv.back_offsets.len() != n + 1
                || lv.back_offsets.windows(2).any(|w| w[0] > w[1])
                || *lv.back_offsets.last().unwrap_or(&0) as usize != lv.back_slots.len()
                || lv.back_offsets[0] != 0
            {
                return bad(format!("level {l}: bad backward offsets"));
            }
            if lv.back_slots.iter().any(|&s| s as usize >= lv.tap_index.len()) {
                return bad(format!("level {l}: backward slot out of range"));
            }
            // The exact transpose: each row lists distinct (ascending) live slots reading its
            // source, and the rows together hold every live slot.
            let live = |slot: usize| lv.tap_weight.map_or(true, |w| w[slot] != 0.0);
            for s in 0..n {
                let r = lv.back_offsets[s] as usize..lv.back_offsets[s + 1] as usize;
                let row = &lv.back_slots[r];
                if row.iter().any(|&slot| lv.tap_index[slot as usize] as usize != s || !live(slot as usize))
                    || row.windows(2).any(|w| w[0] >= w[1])
                {
                    return bad(format!("level {l}: backward table is not the transpose"));
                }
            }
            let live_slots = (0..lv.tap_index.len()).filter(|&k| live(k)).count();
            if live_slots != lv.back_slots.len() {
                return bad(format!("level {l}: backward table misses {} slots", live_slots.abs_diff(lv.back_slots.len())));
            }
        }
        for (l, p) in self.poolings.iter().enumerate() {
            let (n, m) = (self.levels[l].count, self.levels[l + 1].count);
            if p.offsets.len() != m + 1 || p.members.len() != n || p.group_of.len() != n {
                return bad(format!("pooling {l}: wrong sizes"));
            }
            if p.offsets[0] != 0
                || p.offsets.windows(2).any(|w| w[0] >= w[1])
                || p.offsets[m] as usize != n
            {
                return bad(format!("pooling {l}: bad offsets (empty group or wrong total)"));
            }
            let mut seen = vec![false; n];
            for g in 0..m {
                for &mem in &p.members[p.offsets[g] as usize..p.offsets[g + 1] as usize] {
                    if mem as usize >= n || p.group_of[mem as usize] as usize != g {
                        return bad(format!("pooling {l}: members and group_of disagree"));
                    }
                    if std::mem::replace(&mut seen[mem as usize], true) {
                        return bad(format!("pooling {l}: item {mem} is in two groups (members are not a partition)"));
                    }
                }
            }
        }
        Ok(())
    }
}
