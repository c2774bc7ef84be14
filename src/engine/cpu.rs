//! The native CPU engine.
//!
//! A convolution is a loop over tiles of output rows: gather the tile's 3×3 neighbourhoods into
//! a `rows × 9·cin` scratch buffer (per thread, a few MB), then one GEMM with the packed weights
//! into the output rows, bias and ReLU. No full im2col matrix is ever built, whatever the level
//! size. The backward pass to the input is the same loop over the *transposed* neighbourhoods:
//! each source row gathers, per tap, the gradients of the rows that read it (weights included),
//! then a GEMM with the per-tap transposed weights. Every output row is written by exactly one
//! task, so there are no scatter races, and tile boundaries depend only on the shapes, so the
//! result is bit-identical whatever the thread count.

use super::domain::Domain;
use super::gemm::{col_blocks, matmul_col_blocks};
use super::gram::{add_gradient, add_gradient_masked, relu_mask, Gram};
use super::network::{preprocess, preprocess_backward, Network, PackedConv, Stage};
use super::bf16::{self, PackedB};
use super::{content, Engine, Loss, Objective, Precision};
use crate::error::{Error, Result};
use crate::tables::TAPS;
use rayon::prelude::*;
use std::sync::Mutex;

/// Rows per tile for a gathered row of `k` floats: about 8 MB of scratch, between 64 and 1024
/// rows (a multiple of 16). Depends only on `k`, never on the thread count. Every tile's GEMM
/// packs the weights again (the `gemm` crate takes no pre-packed operand), so at deep levels,
/// where `k` is 2304–4608, taller tiles pay for their scratch: half the repacking of 4 MB.
/// There, full tiles are merged further, up to 32 MB ([`row_tiles`]).
fn tile_rows(k: usize) -> usize {
    ((1usize << 21) / k.max(1)).clamp(64, 1024) / 16 * 16
}

/// Gathered rows (floats) from which a conv's full row tiles are merged: `TAPS`·256 and up
/// (the convs of blocks 3 to 5, forward and backward), whose weights (0.6–2.4 Mi floats) every
/// tile's GEMM packs again.
const MERGE_FROM_K: usize = TAPS * 256;
/// Most floats of a merged gather tile (32 MB).
const MERGED_TILE_FLOATS: usize = 1 << 23;

/// How many full [`tile_rows`] tiles make one merged tile for gathered rows of `k` floats
/// (1 where `merge` is off, see [`CpuEngine::set_merge_tiles`]).
fn merge_factor(k: usize, merge: bool) -> usize {
    let rows = tile_rows(k);
    if merge && k >= MERGE_FROM_K && rows > 64 {
        (MERGED_TILE_FLOATS / (rows * k)).max(1)
    } else {
        1
    }
}

/// The most rows a tile of [`row_tiles`] has for gathered rows of `k` floats.
fn max_tile_rows(k: usize, merge: bool) -> usize {
    merge_factor(k, merge) * tile_rows(k)
}

/// The row tiles of a conv pass over `n` rows of `k` gathered floats into `cols` output
/// columns, as `(first row, rows, column blocks)`: the `⌊n / r⌋` full tiles of `r =
/// tile_rows(k)` rows, merged [`merge_factor`] at a time, then the partial one of `n mod r`
/// rows. Why this keeps the bits of one GEMM per `r`-row tile: the `gemm` crate's reduction
/// over `k` is cut into blocks whose size depends only on `k` for every product over more than
/// 64 rows (a full tile's product, merged or not, at any column-block width); only a product
/// of at most 64 rows *and* at most 64 columns (its own block size) or of one row (its gemv)
/// sums otherwise, and the partial tile, the only one that can be that small, keeps exactly
/// the rows and the column blocks it has unmerged. Every tile keeps the unmerged column
/// blocks. Depends only on the shapes.
fn row_tiles(n: usize, k: usize, cols: usize, merge: bool) -> Vec<(usize, usize, usize)> {
    let rows = tile_rows(k);
    let (full, rem) = (n / rows, n % rows);
    // The column blocks of the unmerged tiles, for every tile. Merged only where that is one
    // block (8 row tiles or more: 1024² and up): with several, every block reads the whole
    // tile again, from L2 for an 8 MB tile's slice of 512 k-values but not for a 32 MB one's,
    // and at 256² the merged tiles cost more than the packing they saved (one step each,
    // `perf record` side by side: GEMM micro-kernel +3%, packing -17%).
    let blocks = col_blocks(n.div_ceil(rows), cols);
    let merge = if blocks == 1 { merge_factor(k, merge) } else { 1 };
    let merged = full.div_ceil(merge);
    let mut out: Vec<(usize, usize, usize)> =
        (0..merged).map(|t| (t * merge * rows, (merge * rows).min((full - t * merge) * rows), blocks)).collect();
    if rem > 0 {
        out.push((full * rows, rem, blocks));
    }
    out
}

/// `buf` (`n × width` row-major) cut into the rows of `tiles`, in order.
fn split_tiles<'b>(buf: &'b mut [f32], tiles: &[(usize, usize, usize)], width: usize) -> Vec<&'b mut [f32]> {
    let mut out = Vec::with_capacity(tiles.len());
    let mut rest = buf;
    for &(_, m, _) in tiles {
        let (a, b) = rest.split_at_mut(m * width);
        out.push(a);
        rest = b;
    }
    out
}

/// Largest buffer the pool keeps (16 MB: every buffer at 256², only the small deep ones at
/// 1024², where keeping the rest would hold the freed levels through the backward pass).
/// Bigger ones are the engine's *big* buffers (see [`Buffers`]).
const POOL_MAX_FLOATS: usize = 4 << 20;
/// Above this many floats of first-block conv outputs (256 MB), the first block is recomputed
/// in the backward pass by default (see [`CpuEngine::new`]): three more conv passes (conv1_2's
/// output once, conv1_1's twice, see [`CpuEngine::fit_peak`]; conv1_1 has 3 input channels), the
/// cheapest per float kept (a few % of a step), for the largest activations of all.
const RECOMPUTE_FIRST_BLOCK_FLOATS: usize = 64 << 20;

/// Activation buffers kept across steps: every step needs the same sizes again, and reusing
/// them saves the page faults and zeroing of fresh large allocations (~8% of a step).
/// Counts the floats handed out and not yet given back, the floats of the big buffers kept
/// for reuse, and their high-water marks ([`Counts`]; what [`CpuEngine::peak_bytes`]
/// predicts, checked by a test).
///
/// Big buffers (over `big_above` floats, [`POOL_MAX_FLOATS`]) are kept only until the next
/// big one is taken: that take reuses one of exactly its size if there is one (the backward
/// pass gives back an activation and takes a gradient of the same shape right after, at every
/// conv whose input and output widths agree) and frees every other *before* anything new is
/// allocated, so the memory they hold is never more than the live floats at some earlier
/// moment, and a small take that would lift them over the replayed peak frees the kept ones
/// first. The forward pass still takes fresh pages, most of the backward's buffers are reused:
/// at 1024² a step's system time (page faults, kernel zeroing) fell by about 30%, its CPU time
/// by ~9% (`benches/synth.rs scaling`, interleaved).
/// Whatever is still kept is freed when a step ends ([`Buffers::release_big`]). That a freed
/// big buffer really leaves the process is [`map_big_allocations`]'s part.
struct Buffers {
    pool: Mutex<Pool>,
    /// Buffers of more floats than this are big ([`POOL_MAX_FLOATS`]; lowered by tests).
    big_above: usize,
}

#[derive(Default)]
struct Pool {
    small: Vec<Vec<f32>>,
    big: Vec<Vec<f32>>,
    counts: Counts,
    /// The plan's peak ([`CpuEngine::activation_peak_floats`], set before each pass): a small
    /// take that would lift `live + kept` over it frees the kept big buffers first.
    limit: usize,
}

/// What [`Buffers`] holds, in floats.
#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    /// Handed out and not yet given back, and the most at once.
    live: usize,
    live_high: usize,
    /// Capacity of the big buffers kept for reuse, and the most of `live + kept` at once: the
    /// memory the big buffers really hold.
    kept: usize,
    held_high: usize,
}

impl Default for Buffers {
    fn default() -> Self {
        Buffers { pool: Mutex::default(), big_above: POOL_MAX_FLOATS }
    }
}

impl Buffers {
    fn lock(&self) -> std::sync::MutexGuard<'_, Pool> {
        self.pool.lock().unwrap_or_else(|e| e.into_inner())
    }
    /// A zeroed buffer of `len` floats, reusing the smallest pooled one that fits.
    fn take(&self, len: usize) -> Vec<f32> {
        let mut v = self.take_raw(len);
        v.clear();
        v.resize(len, 0.0);
        v
    }
    /// A buffer of `len` floats for a caller that overwrites every element before reading
    /// any: a reused one keeps its old (finite) values instead of being zeroed, which saves a
    /// pass over every activation and gradient of a step.
    fn take_overwritten(&self, len: usize) -> Vec<f32> {
        let mut v = self.take_raw(len);
        v.truncate(len);
        v.resize(len, 0.0);
        v
    }
    /// A pooled buffer of capacity `len` or more (contents as left; a big one of exactly
    /// `len`), else an empty one; counted as handed out.
    fn take_raw(&self, len: usize) -> Vec<f32> {
        let mut p = self.lock();
        let c = &mut p.counts;
        c.live += len;
        c.live_high = c.live_high.max(c.live);
        if len > self.big_above {
            let fits = p.big.iter().position(|v| v.capacity() == len);
            let v = fits.map(|i| p.big.swap_remove(i));
            // Every other kept one goes before a new one is allocated.
            p.big.clear();
            let c = &mut p.counts;
            c.kept = 0;
            c.held_high = c.held_high.max(c.live);
            drop(p);
            return v.unwrap_or_else(|| huge_pages(Vec::with_capacity(len)));
        }
        if p.counts.live + p.counts.kept > p.limit {
            p.big.clear();
            p.counts.kept = 0;
        }
        let c = &mut p.counts;
        c.held_high = c.held_high.max(c.live + c.kept);
        let best = (0..p.small.len()).filter(|&i| p.small[i].capacity() >= len).min_by_key(|&i| p.small[i].capacity());
        match best {
            Some(i) => p.small.swap_remove(i),
            None => Vec::with_capacity(len),
        }
    }
    /// Keep `v` for reuse; a big one only until the next big take (see [`Buffers`]), so that
    /// the memory of levels already done is really freed (the peak at high resolutions matters
    /// more than their page faults).
    fn give(&self, v: Vec<f32>) {
        let mut p = self.lock();
        p.counts.live = p.counts.live.saturating_sub(v.len());
        if v.capacity() <= self.big_above {
            p.small.push(v);
        } else {
            p.counts.kept += v.capacity();
            p.big.push(v);
            let c = &mut p.counts;
            c.held_high = c.held_high.max(c.live + c.kept);
        }
    }
    /// Free the big buffers kept for reuse (at the end of a step).
    fn release_big(&self) {
        let mut p = self.lock();
        p.big.clear();
        p.counts.kept = 0;
    }
    /// The most floats the kept big buffers may lift the held ones to (see [`Pool::limit`]).
    fn set_limit(&self, floats: usize) {
        self.lock().limit = floats;
    }
    fn counts(&self) -> Counts {
        self.lock().counts
    }
}

/// Make every allocation over `bytes` a mapping of its own, unmapped when freed (glibc's
/// malloc; other allocators need nothing). By default glibc raises that threshold to the size
/// of each mapped block up to 32 MiB that is freed, and blocks under it then come from the
/// heap, where a freed one stays resident: the engine's big buffers of 16–32 MiB (levels 3–4
/// at 2048²) then outlived their [`Buffers::give`] and a different-sized big take allocated
/// beside them, 83 MiB over the live floats at the 2048² peak (4,005 vs 3,922 MiB without
/// the big-buffer reuse, traced take by take). With a fixed threshold the buffers' memory is
/// what [`Buffers`] counts. Process-wide (malloc has one setting); set to the same value by
/// every engine.
fn map_big_allocations(bytes: usize) {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        let bytes = bytes.min(i32::MAX as usize) as libc::c_int;
        // SAFETY: mallopt only changes a malloc parameter; it takes the allocator's own lock.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, bytes);
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    let _ = bytes;
}

/// Ask for transparent huge pages (2 MiB) under `v`'s allocation, before anything touches it:
/// a big buffer is a mapping of its own ([`map_big_allocations`]), page-faulted and zeroed by
/// the kernel where it is first written, and the gathers read the level below it at random
/// rows. With 4 KiB pages a 1024² level-0 activation (184 MB) takes ~45,000 faults and as many
/// TLB entries; with huge pages about 90. Only where the system's THP mode is `madvise` or `always`
/// (else a no-op); the contents, and so the results, are the same either way. The buffer's
/// memory is what it was (each huge page lies inside the buffer and is written in full; the
/// partial pages at its ends stay small).
fn huge_pages(v: Vec<f32>) -> Vec<f32> {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const HUGE: usize = 2 << 20;
        let bytes = v.capacity() * std::mem::size_of::<f32>();
        let start = v.as_ptr() as usize;
        let (a, b) = (start.next_multiple_of(HUGE), (start + bytes) / HUGE * HUGE);
        if b > a {
            // SAFETY: [a, b) lies inside `v`'s own allocation; MADV_HUGEPAGE only changes how
            // the kernel backs those pages, never their contents. A refusal (no THP) is harmless.
            unsafe {
                libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_HUGEPAGE);
            }
        }
    }
    v
}

/// Gather tiles kept across convs and steps. A rayon `for_each_init` makes a fresh scratch
/// per split of the tile loop (many per conv, more where work is stolen), and a fresh 8 MB
/// tile costs its page faults and the zeroing of `resize` (`clear_page_erms` and `memset`
/// under the tile loops in the profile); with the pool a 256² step took 0.70 instead of 0.78
/// CPU s (3 interleaved runs each, loaded machine, `benches/synth.rs speed`). A tile taken from here
/// is not zeroed: both gathers write every element before the GEMM reads it. The pool holds
/// at most as many tiles as were ever in use at once (one per worker, two where a worker
/// steals a tile job while it waits inside a GEMM's column blocks), already counted in
/// [`CpuEngine::peak_bytes`]'s tiles.
#[derive(Default)]
struct Tiles(Mutex<Vec<Vec<f32>>>);

/// A tile lent by [`Tiles`], given back when the split that took it ends.
struct Tile<'t> {
    v: Vec<f32>,
    pool: &'t Tiles,
}

impl Tiles {
    fn lend(&self) -> Tile<'_> {
        let v = self.0.lock().unwrap_or_else(|e| e.into_inner()).pop().unwrap_or_default();
        Tile { v, pool: self }
    }
}

impl Tile<'_> {
    /// The first `len` floats of the tile, grown if needed; contents as left by the last user.
    fn get(&mut self, len: usize) -> &mut [f32] {
        if self.v.len() < len {
            if self.v.capacity() < len {
                self.v = huge_pages(Vec::with_capacity(len));
            }
            self.v.resize(len, 0.0);
        }
        &mut self.v[..len]
    }
}

impl Drop for Tile<'_> {
    fn drop(&mut self) {
        let v = std::mem::take(&mut self.v);
        self.pool.0.lock().unwrap_or_else(|e| e.into_inner()).push(v);
    }
}

/// The CPU engine of one network on one domain.
pub struct CpuEngine<'a> {
    net: &'a Network,
    domain: Domain<'a>,
    buffers: Buffers,
    tiles: Tiles,
    /// Per block (level) of the forward pass: are its conv outputs dropped in the forward and
    /// recomputed from the block's input in the backward? See [`CpuEngine::set_recompute`].
    recompute: Vec<bool>,
    /// Are full row tiles merged where the weights are big ([`row_tiles`])? Always, but for
    /// the test that the bits are those of the unmerged tiles.
    merge_tiles: bool,
    /// The convs' arithmetic ([`CpuEngine::set_precision`]).
    precision: Precision,
    /// Per stage, under [`Precision::Bf16`]: the conv's weights packed once for the bf16 GEMM,
    /// where that conv runs on it ([`uses_bf16`]).
    bf16: Vec<Option<Bf16Conv>>,
}

/// A conv's weights for [`bf16::matmul`]: the forward `(TAPS·cin) × cout` and the backward
/// `(TAPS·cout) × cin` layouts of [`PackedConv`], converted to bf16 and packed.
struct Bf16Conv {
    forward: PackedB,
    backward: PackedB,
}

/// Whether a conv's GEMMs run in bf16 under [`Precision::Bf16`]: 64 input channels or more.
/// The first conv (3 input channels: a 27-deep product, about 1% of a step's multiply-adds,
/// and its input gradient computed taps first) stays f32.
fn uses_bf16(conv: &PackedConv) -> bool {
    conv.cin >= 64
}

impl<'a> CpuEngine<'a> {
    /// Fails (internal error) when the domain has fewer levels than the network needs; callers
    /// check [`Network::levels_needed`] first to report the user's file.
    pub fn new(net: &'a Network, domain: Domain<'a>) -> Result<Self> {
        if domain.levels() < net.levels_needed() {
            return Err(Error::Internal(format!(
                "domain has {} levels, the network needs {}",
                domain.levels(),
                net.levels_needed()
            )));
        }
        map_big_allocations(POOL_MAX_FLOATS * std::mem::size_of::<f32>());
        let mut e = CpuEngine {
            net,
            domain,
            buffers: Buffers::default(),
            tiles: Tiles::default(),
            recompute: Vec::new(),
            merge_tiles: true,
            precision: Precision::F32,
            bf16: Vec::new(),
        };
        e.recompute = (0..e.blocks().len()).map(|b| b == 0 && e.block_floats(b) > RECOMPUTE_FIRST_BLOCK_FLOATS).collect();
        Ok(e)
    }

    /// Run the convs in `precision` (default [`Precision::F32`]). [`Precision::Bf16`] packs
    /// the weights of every conv that uses it ([`uses_bf16`]) once, here; it fails (an internal
    /// error: callers refuse the option up front, see `synth::check_precision`) where the CPU
    /// lacks `avx512_bf16`.
    pub fn set_precision(&mut self, precision: Precision) -> Result<()> {
        if precision == Precision::Bf16 && !bf16::available() {
            return Err(Error::Internal("bf16 precision on a CPU without avx512_bf16".into()));
        }
        self.precision = precision;
        self.bf16 = match precision {
            Precision::F32 => Vec::new(),
            Precision::Bf16 => self
                .net
                .stages
                .iter()
                .map(|s| match s {
                    Stage::Conv { conv, .. } if uses_bf16(conv) => Some(Bf16Conv {
                        forward: PackedB::pack(TAPS * conv.cin, conv.cout, &conv.forward),
                        backward: PackedB::pack(TAPS * conv.cout, conv.cin, &conv.backward),
                    }),
                    _ => None,
                })
                .collect(),
        };
        Ok(())
    }

    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Stage `i`'s bf16 weights, where it runs in bf16.
    fn bf16_of(&self, i: usize) -> Option<&Bf16Conv> {
        self.bf16.get(i).and_then(Option::as_ref)
    }

    /// The blocks the recompute plan may drop: `(first conv, pool)` stage indices of each block
    /// whose pooling the forward pass reaches, by level. (A block the pass ends inside is kept.)
    fn blocks(&self) -> Vec<(usize, usize)> {
        let stages = &self.net.stages[..self.net.depth()];
        let mut out = Vec::new();
        let mut start = 0;
        for (i, s) in stages.iter().enumerate() {
            if let Stage::Pool { .. } = s {
                out.push((start, i));
                start = i + 1;
            }
        }
        out
    }

    /// Floats of block `b`'s conv outputs (what recomputing it saves).
    fn block_floats(&self, b: usize) -> usize {
        let (s, p) = self.blocks()[b];
        (s..p).map(|i| self.domain.count(Self::out_level(&self.net.stages[i])) * self.net.channels(i)).sum()
    }

    /// Which blocks are recomputed (see [`CpuEngine::set_recompute`]).
    pub fn recompute(&self) -> &[bool] {
        &self.recompute
    }

    /// Choose, per block, whether its conv outputs are kept from the forward pass or dropped
    /// as soon as the next stage has read them and recomputed from the block's input (the
    /// previous pooling's output, kept) in the backward pass: checkpointing by block. Missing
    /// entries mean "kept". Results are bit-identical whatever the plan (the recomputation runs
    /// the same tiles); only the peak memory and the time change. Default ([`CpuEngine::new`]):
    /// the first block only, when its outputs exceed 64 Mi floats (1024² and up).
    pub fn set_recompute(&mut self, blocks: &[bool]) {
        let n = self.blocks().len();
        self.recompute = (0..n).map(|b| blocks.get(b).copied().unwrap_or(false)).collect();
    }

    /// Recompute every block whose conv outputs exceed `floats` (0: all, `usize::MAX`: none).
    pub fn set_recompute_threshold(&mut self, floats: usize) {
        let plan: Vec<bool> = (0..self.blocks().len()).map(|b| self.block_floats(b) > floats).collect();
        self.set_recompute(&plan);
    }

    /// Recompute more blocks, the largest kept one first, until [`CpuEngine::peak_bytes`] is at
    /// most `budget` bytes; returns whether it fits (with every block recomputed it may not).
    /// Time grows with each added block: its backward remakes each conv output it needs from the
    /// block's input, keeping only one block-sized buffer beside the gradients, so a block of L
    /// convs costs L(L+1)/2 more conv passes (3 for two convs, 10 for four); the peak is what
    /// the trade buys.
    pub fn fit_peak(&mut self, budget: usize) -> bool {
        let mut order: Vec<usize> = (0..self.recompute.len()).collect();
        order.sort_by_key(|&b| (std::cmp::Reverse(self.block_floats(b)), b));
        for b in order {
            if self.peak_bytes() <= budget {
                return true;
            }
            self.recompute[b] = true;
        }
        self.peak_bytes() <= budget
    }

    /// Floats of the taps' products [`CpuEngine::conv_backward_taps`] holds for stage `i` (0
    /// where it is not a conv computed taps first).
    fn taps_first_floats(&self, i: usize) -> usize {
        match &self.net.stages[i] {
            Stage::Conv { level, conv } if taps_first(conv) => self.domain.count(*level) * TAPS * conv.cin,
            _ => 0,
        }
    }

    /// The block (index into [`CpuEngine::blocks`]) stage `i` is a *recomputed conv* of.
    fn dropped_block_of(&self, i: usize) -> Option<(usize, usize)> {
        self.blocks().into_iter().zip(&self.recompute).find(|((s, p), &r)| r && (*s..*p).contains(&i)).map(|(b, _)| b)
    }

    pub fn network(&self) -> &Network {
        self.net
    }

    /// Peak bytes of activation and gradient buffers one [`Engine::loss_grad`] holds at once,
    /// by replaying the same allocation policy as the passes below (which stage outputs are
    /// kept, which level-0 ones are dropped and recomputed, when each buffer is freed), plus
    /// the per-thread gather tiles and an upper bound of the recycled small buffers. Depends
    /// only on the shapes: callers refuse up front a domain that cannot fit.
    pub fn peak_bytes(&self) -> usize {
        let net = self.net;
        let peak = self.activation_peak_floats();
        let depth = net.depth();
        let size = |i: usize| self.domain.count(Self::out_level(&net.stages[i])) * net.channels(i);
        let input_of = |i: usize| match &net.stages[i] {
            Stage::Conv { level, conv } => self.domain.count(*level) * conv.cin,
            Stage::Pool { level, channels } => self.domain.count(*level) * channels,
        };
        // Gather tiles: one per worker, at most the largest conv's.
        let tile = net.stages[..depth]
            .iter()
            .filter_map(|s| match s {
                Stage::Conv { conv, .. } => {
                    // The forward's rows and the backward's (the largest merged tile of either).
                    let tile = |k: usize| max_tile_rows(k, self.merge_tiles) * k;
                    Some(tile(TAPS * conv.cin).max(tile(TAPS * conv.cout)))
                }
                Stage::Pool { .. } => None,
            })
            .max()
            .unwrap_or(0)
            * rayon::current_num_threads();
        // Recycled buffers: at most one of each small size.
        let small: usize =
            (0..depth).flat_map(|i| [size(i), input_of(i), self.taps_first_floats(i)]).filter(|&f| f <= self.buffers.big_above).sum();
        (peak + tile + small) * std::mem::size_of::<f32>()
    }

    /// The most activation/gradient floats [`Engine::loss_grad`] holds at once (the replay
    /// behind [`CpuEngine::peak_bytes`]): the passes below step by step, each buffer taken or
    /// given back in the same order, the peak checked after every take.
    pub fn activation_peak_floats(&self) -> usize {
        let net = self.net;
        let depth = net.depth();
        let size = |i: usize| self.domain.count(Self::out_level(&net.stages[i])) * net.channels(i);
        let input_of = |i: usize| match &net.stages[i] {
            Stage::Conv { level, conv } => self.domain.count(*level) * conv.cin,
            Stage::Pool { level, channels } => self.domain.count(*level) * channels,
        };
        let blocks = self.blocks();
        let dropped = |i: usize| self.dropped_block_of(i);
        let (mut live, mut peak) = (0usize, 0usize);
        let mut take = |live: &mut usize, f: usize| {
            *live += f;
            peak = peak.max(*live);
        };
        // Forward: x, then every output; a recomputed block's conv output is given back once
        // the next stage has read it.
        take(&mut live, self.domain.count(0) * 3);
        for i in 0..depth {
            take(&mut live, size(i));
            if i > 0 && dropped(i - 1).is_some() {
                live -= size(i - 1);
            }
        }
        // A recomputed conv output: the chain from the block's input, each link given back once
        // the next is made.
        let chain = |live: &mut usize, take: &mut dyn FnMut(&mut usize, usize), i: usize| {
            let (s, _) = dropped(i).expect("a recomputed stage");
            for k in s..=i {
                take(live, size(k));
                if k > s {
                    *live -= size(k - 1);
                }
            }
        };
        let mut kept: Vec<bool> = (0..depth).map(|i| dropped(i).is_none()).collect();
        let mut g_live = false;
        for i in (0..depth).rev() {
            if !kept[i] {
                chain(&mut live, &mut take, i);
            }
            if !g_live {
                take(&mut live, size(i)); // the deepest stage's gradient, fresh
                g_live = true;
            }
            live -= size(i); // its output, given back once used
            if let Stage::Pool { .. } = net.stages[i] {
                if i > 0 && blocks.iter().any(|&(_, p)| p == i) && !kept[i - 1] {
                    chain(&mut live, &mut take, i - 1); // the block's last conv, before the pool's gradient
                    kept[i - 1] = true;
                }
            }
            // The first conv's taps' products, held while its input gradient is made.
            let prod = self.taps_first_floats(i);
            take(&mut live, prod);
            take(&mut live, input_of(i)); // the gradient below
            live -= prod;
            live -= size(i); // this stage's gradient
        }
        peak
    }

    /// The most floats the engine's buffers have held at once so far (for tests of
    /// [`CpuEngine::activation_peak_floats`]).
    pub fn high_water_floats(&self) -> usize {
        self.buffers.counts().live_high
    }

    /// The most floats the engine's buffers have held at once so far, the big ones kept for
    /// reuse included: never above [`CpuEngine::activation_peak_floats`] (tested), so the kept
    /// buffers stay inside [`CpuEngine::peak_bytes`].
    pub fn held_high_water_floats(&self) -> usize {
        self.buffers.counts().held_high
    }

    /// Treat buffers of more than `floats` floats as big (kept only until the next big take,
    /// see [`CpuEngine::held_high_water_floats`]); the default is 4 Mi floats. For tests, which
    /// reach the big-buffer path only at small domains this way.
    #[doc(hidden)]
    pub fn set_big_buffer_floats(&mut self, floats: usize) {
        self.buffers.big_above = floats;
    }

    /// Turn the merging of full row tiles ([`row_tiles`]) off or on (on by default). For the
    /// test that merged tiles give the bits of unmerged ones.
    #[doc(hidden)]
    pub fn set_merge_tiles(&mut self, on: bool) {
        self.merge_tiles = on;
    }

    /// Every stage's output (`count × channels` of its level) up to the deepest chosen layer,
    /// in stage order: for tests and inspection.
    pub fn features(&self, rgb: &[f32]) -> Result<Vec<Vec<f32>>> {
        let (_, mut acts, x) = self.forward(rgb, true)?;
        let x = x.expect("kept input");
        for j in 0..acts.len() {
            if acts[j].is_empty() {
                acts[j] = self.recompute_stage(&x, &acts, j);
            }
        }
        self.buffers.give(x);
        self.buffers.release_big();
        Ok(acts)
    }

    fn out_level(stage: &Stage) -> usize {
        match stage {
            Stage::Conv { level, .. } => *level,
            Stage::Pool { level, .. } => level + 1,
        }
    }

    /// Run the forward pass; returns the Grams of the chosen layers and, if `keep`, every
    /// stage's output (else only what the next stage needs is kept).
    fn forward(&self, rgb: &[f32], keep: bool) -> Result<(Vec<Gram>, Vec<Vec<f32>>, Option<Vec<f32>>)> {
        let n0 = self.domain.count(0);
        if rgb.len() != n0 * 3 {
            return Err(Error::Internal(format!("input has {} values, domain needs {}", rgb.len(), n0 * 3)));
        }
        self.buffers.set_limit(self.activation_peak_floats());
        let mut x = self.buffers.take_overwritten(n0 * 3);
        preprocess(self.net.preprocessing, rgb, &mut x);
        let mut acts: Vec<Vec<f32>> = Vec::new();
        let mut grams = Vec::with_capacity(self.net.chosen.len());
        let mut cur = x;
        for i in 0..self.net.depth() {
            let stage = &self.net.stages[i];
            let input: &[f32] = if keep && i > 0 { &acts[i - 1] } else { &cur };
            let out = match stage {
                Stage::Conv { level, conv } => self.conv_forward(*level, input, conv, self.bf16_of(i)),
                Stage::Pool { level, channels } => {
                    let mut y = self.buffers.take_overwritten(self.domain.count(level + 1) * channels);
                    self.domain.pool_forward(*level, input, *channels, &mut y);
                    y
                }
            };
            if self.net.chosen.binary_search(&i).is_ok() {
                let n = self.domain.count(Self::out_level(stage));
                grams.push(Gram::of(&out, n, self.net.channels(i)));
            }
            if keep {
                acts.push(out);
                // A recomputed block's conv output is not needed once the next stage read it.
                if i > 0 && self.dropped_block_of(i - 1).is_some() {
                    self.buffers.give(std::mem::take(&mut acts[i - 1]));
                }
            } else {
                self.buffers.give(std::mem::replace(&mut cur, out));
            }
        }
        if keep {
            Ok((grams, acts, Some(cur)))
        } else {
            self.buffers.give(cur);
            Ok((grams, acts, None))
        }
    }

    /// Recompute the output of stage `i`, a conv of a recomputed block, from the block's input
    /// (`x` for the first block, else the previous pooling's output in `acts`, always kept),
    /// giving back each intermediate output as soon as the next is made: bit-identical to the
    /// forward's (the same tiles).
    fn recompute_stage(&self, x: &[f32], acts: &[Vec<f32>], i: usize) -> Vec<f32> {
        let (s, _) = self.dropped_block_of(i).expect("only the convs of recomputed blocks are dropped");
        let mut cur: Option<Vec<f32>> = None;
        for k in s..=i {
            let Stage::Conv { level, conv } = &self.net.stages[k] else { unreachable!("a block's stages before its pool are convs") };
            let input: &[f32] = match &cur {
                Some(c) => c,
                None if s == 0 => x,
                None => &acts[s - 1],
            };
            let out = self.conv_forward(*level, input, conv, self.bf16_of(k));
            if let Some(c) = cur.replace(out) {
                self.buffers.give(c);
            }
        }
        cur.expect("at least one conv")
    }

    /// A conv's output (bias and ReLU included); with `bf16`, its GEMM in bf16 (the gathered
    /// tile converted in place, [`bf16::matmul`] with the packed weights).
    fn conv_forward(&self, level: usize, x: &[f32], conv: &PackedConv, bf16: Option<&Bf16Conv>) -> Vec<f32> {
        let (cin, cout) = (conv.cin, conv.cout);
        let n = self.domain.count(level);
        let k = TAPS * cin;
        let tiles = row_tiles(n, k, cout, self.merge_tiles);
        let mut y = self.buffers.take_overwritten(n * cout);
        let parts = split_tiles(&mut y, &tiles, cout);
        parts.into_par_iter().zip(&tiles).for_each_init(|| self.tiles.lend(), |tile, (yc, &(r0, m, blocks))| {
            for row in yc.chunks_exact_mut(cout) {
                row.copy_from_slice(&conv.bias);
            }
            let gather = |a: &mut [f32]| self.domain.gather_forward(level, x, cin, r0, a);
            tile_product(tile, m, cout, k, gather, &conv.forward, bf16.map(|w| &w.forward), yc, true, blocks);
            for v in yc.iter_mut() {
                *v = v.max(0.0);
            }
        });
        y
    }

    /// d/d(input) of a conv layer from `dz` = d/d(pre-activation) (`n × cout`).
    /// With `bf16`, the GEMM in bf16 as in [`CpuEngine::conv_forward`].
    fn conv_backward(&self, level: usize, dz: &[f32], conv: &PackedConv, bf16: Option<&Bf16Conv>) -> Vec<f32> {
        let (cin, cout) = (conv.cin, conv.cout);
        if taps_first(conv) {
            return self.conv_backward_taps(level, dz, conv);
        }
        let n = self.domain.count(level);
        let k = TAPS * cout;
        let tiles = row_tiles(n, k, cin, self.merge_tiles);
        let mut dx = self.buffers.take_overwritten(n * cin);
        let parts = split_tiles(&mut dx, &tiles, cin);
        parts.into_par_iter().zip(&tiles).for_each_init(|| self.tiles.lend(), |tile, (dc, &(r0, m, blocks))| {
            let gather = |b: &mut [f32]| self.domain.gather_backward(level, dz, cout, r0, b);
            tile_product(tile, m, cin, k, gather, &conv.backward, bf16.map(|w| &w.backward), dc, false, blocks);
        });
        dx
    }

    /// [`CpuEngine::conv_backward`] for a conv whose taps' products are narrower than its output
    /// ([`taps_first`]: the first conv, 3 input channels): first every target's gradient times
    /// each tap's weights (`n × TAPS·cin`, one GEMM per row tile), then the transposed gather of
    /// those products ([`Domain::gather_backward_taps`]), which is the input gradient itself.
    /// The gather moves `cin` floats per slot instead of `cout` (3 instead of 64, 4 bilinear
    /// corners per tap at level 0), and the GEMM is 27 columns wide instead of 3. Row tiles
    /// and slot order depend only on the shapes: the same bits whatever the thread count.
    fn conv_backward_taps(&self, level: usize, dz: &[f32], conv: &PackedConv) -> Vec<f32> {
        let (cin, cout) = (conv.cin, conv.cout);
        let n = self.domain.count(level);
        let kt = TAPS * cin;
        // `cout × TAPS·cin`: row o, column t·cin + i = w[o, i, t] (the backward layout's rows
        // t·cout + o, column i).
        let mut w = vec![0.0f32; cout * kt];
        for t in 0..TAPS {
            for o in 0..cout {
                let src = &conv.backward[(t * cout + o) * cin..(t * cout + o + 1) * cin];
                w[o * kt + t * cin..o * kt + (t + 1) * cin].copy_from_slice(src);
            }
        }
        let rows = TAPS_FIRST_ROWS;
        let blocks = col_blocks(n.div_ceil(rows), kt);
        let mut prod = self.buffers.take_overwritten(n * kt);
        prod.par_chunks_mut(rows * kt).zip(dz[..n * cout].par_chunks(rows * cout)).for_each(|(pc, dc)| {
            matmul_col_blocks(dc.len() / cout, kt, cout, dc, &w, pc, false, blocks);
        });
        let mut dx = self.buffers.take_overwritten(n * cin);
        dx.par_chunks_mut(rows * cin).enumerate().for_each(|(ti, dc)| {
            self.domain.gather_backward_taps(level, &prod, cin, ti * rows, dc);
        });
        self.buffers.give(prod);
        dx
    }
}

/// One row tile of a conv's product: `gather` fills the tile's `m × k` floats, then
/// `out (m × n) [+]= tile · w (k × n)` in f32, or, with `w16` (the same weights packed for
/// [`bf16::matmul`]), with the tile converted to bf16 in place (the tile is lent that much
/// longer where the words need it: [`bf16::tile_floats`], no more for 5 rows and up).
#[allow(clippy::too_many_arguments)]
fn tile_product(
    tile: &mut Tile<'_>,
    m: usize,
    n: usize,
    k: usize,
    gather: impl FnOnce(&mut [f32]),
    w: &[f32],
    w16: Option<&PackedB>,
    out: &mut [f32],
    accumulate: bool,
    blocks: usize,
) {
    let a = tile.get(if w16.is_some() { bf16::tile_floats(m, k) } else { m * k });
    gather(&mut a[..m * k]);
    match w16 {
        Some(w16) => bf16::matmul(m, bf16::convert_in_place(m, k, a), w16, out, accumulate, blocks),
        None => matmul_col_blocks(m, n, k, a, w, out, accumulate, blocks),
    }
}

/// Rows per task of [`CpuEngine::conv_backward_taps`] (both its GEMM and its gather).
const TAPS_FIRST_ROWS: usize = 1024;

/// Whether a conv's input gradient is computed taps first ([`CpuEngine::conv_backward_taps`]):
/// when its taps' products (`TAPS·cin` floats per location) are no wider than its output
/// gradient (`cout`), so the extra buffer is no bigger than the gradient beside it.
fn taps_first(conv: &PackedConv) -> bool {
    TAPS * conv.cin <= conv.cout
}


impl Engine for CpuEngine<'_> {
    fn locations(&self) -> usize {
        self.domain.count(0)
    }

    fn grams(&mut self, rgb: &[f32]) -> Result<Vec<Gram>> {
        let grams = self.forward(rgb, false)?.0;
        self.buffers.release_big();
        Ok(grams)
    }

    fn content_features(&mut self, rgb: &[f32]) -> Result<Vec<Vec<f32>>> {
        let mut acts = self.features(rgb)?;
        Ok(self.net.content.iter().map(|&i| std::mem::take(&mut acts[i])).collect())
    }

    fn loss_grad(&mut self, rgb: &[f32], objective: &Objective, grad: &mut [f32]) -> Result<Loss> {
        let net = self.net;
        let targets = objective.style;
        if targets.len() != net.chosen.len()
            || targets.iter().zip(&net.chosen).any(|(t, &i)| t.channels != net.channels(i))
        {
            return Err(Error::Internal("target Grams do not match the network's layer set".into()));
        }
        if let Some(c) = &objective.content {
            let sizes_ok = c.features.len() == net.content.len()
                && c.features.iter().zip(&net.content).all(|(p, &i)| {
                    p.len() == self.domain.count(Self::out_level(&net.stages[i])) * net.channels(i)
                });
            if !sizes_ok {
                return Err(Error::Internal("content features do not match the network's content layers".into()));
            }
        }
        let (grams, mut acts, x) = self.forward(rgb, true)?;
        let x = x.expect("kept input");
        let layers = net.chosen.len() as f64;
        let per_layer: Vec<f64> = grams.iter().zip(targets).map(|(g, t)| g.mse(t) / layers).collect();
        let style: f64 = per_layer.iter().sum();
        let content_scale = objective.content.map_or(0.0, |c| c.weight / net.content.len().max(1) as f64);
        let mut content_loss = 0.0;
        let mut next_content = net.content.len();

        // Backward, deepest stage first; activations are given back as soon as they are used,
        // a recomputed block's convs are remade from its input (see `recompute_stage`).
        let mut g: Option<Vec<f32>> = None;
        let mut next = net.chosen.len();
        for i in (0..net.depth()).rev() {
            let mut f = acts.pop().expect("one activation per stage");
            if f.is_empty() {
                f = self.recompute_stage(&x, &acts, i);
            }
            let stage = &net.stages[i];
            let (n, c) = (self.domain.count(Self::out_level(stage)), net.channels(i));
            let mut gi = g.take().unwrap_or_else(|| self.buffers.take(n * c));
            let is_conv = matches!(stage, Stage::Conv { .. });
            let content_here = objective.content.is_some() && next_content > 0 && net.content[next_content - 1] == i;
            // A conv's ReLU mask goes with its Gram gradient's product, chunk by chunk (one
            // pass over `gi` and `f` fewer), unless a content term is still to be added here:
            // the mask applies to the sum.
            let mut masked = false;
            if next > 0 && net.chosen[next - 1] == i {
                next -= 1;
                if is_conv && !content_here {
                    add_gradient_masked(&f, n, c, &grams[next], &targets[next], 1.0 / layers, &mut gi);
                    masked = true;
                } else {
                    add_gradient(&f, n, c, &grams[next], &targets[next], 1.0 / layers, &mut gi);
                }
            }
            if let Some(ct) = objective.content.as_ref().filter(|_| content_here) {
                next_content -= 1;
                let p = &ct.features[next_content];
                content_loss += content_scale * content::mse(&f[..n * c], p);
                content::add_gradient(&f[..n * c], p, content_scale, &mut gi);
            }
            g = Some(match stage {
                Stage::Conv { level, conv } => {
                    // In chunks, so that the mask is a vectorized select rather than a
                    // rayon split per element.
                    if !masked {
                        gi.par_chunks_mut(1 << 14).zip(f.par_chunks(1 << 14)).for_each(|(d, y)| relu_mask(d, y));
                    }
                    self.buffers.give(f);
                    let dx = self.conv_backward(*level, &gi, conv, self.bf16_of(i));
                    self.buffers.give(gi);
                    dx
                }
                Stage::Pool { level, channels } => {
                    self.buffers.give(f);
                    // A recomputed block's last conv output, made now, while only this pool's
                    // (small) gradient is live, rather than beside the block-sized one below.
                    if i > 0 && acts[i - 1].is_empty() {
                        acts[i - 1] = self.recompute_stage(&x, &acts, i - 1);
                    }
                    let mut dx = self.buffers.take_overwritten(self.domain.count(*level) * channels);
                    self.domain.pool_backward(*level, &gi, *channels, &mut dx);
                    self.buffers.give(gi);
                    dx
                }
            });
        }
        let dx = g.expect("at least one stage");
        preprocess_backward(net.preprocessing, &dx, &mut grad[..dx.len()]);
        self.buffers.give(dx);
        self.buffers.give(x);
        self.buffers.release_big();
        Ok(Loss { total: style + content_loss, per_layer, style, content: content_loss })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kept_big(b: &Buffers) -> usize {
        b.lock().big.len()
    }

    #[test]
    fn a_big_buffer_is_reused_by_the_next_take_of_its_size_and_the_others_are_freed() {
        let b = Buffers::default();
        let n = 2 * POOL_MAX_FLOATS;
        b.give(b.take(n));
        b.give(b.take(2 * n));
        assert_eq!(kept_big(&b), 1, "taking the 2n buffer freed the n one");
        let (a, c) = (b.take(2 * n), b.take(3 * n));
        b.give(a);
        b.give(c);
        assert_eq!(kept_big(&b), 2);
        assert_eq!(b.counts().kept, 5 * n);
        let w = b.take(2 * n);
        assert_eq!(w.capacity(), 2 * n, "the 2n buffer reused");
        assert_eq!(kept_big(&b), 0, "every other big buffer freed by a big take");
        assert_eq!(b.counts().kept, 0);
        b.give(w);
        // The same size: the same allocation, zeroed by `take`.
        let mut v = b.take(n);
        let at = v.as_ptr();
        v[3] = 7.0;
        b.give(v);
        let v = b.take(n);
        assert_eq!(v.as_ptr(), at);
        assert!(v.iter().all(|&x| x == 0.0));
        b.give(v);
        // Any other size: a fresh buffer of the size asked for, the kept one freed.
        let m = n - 16;
        let u = b.take_overwritten(m);
        assert_eq!((u.capacity(), kept_big(&b)), (m, 0));
        b.give(u);
        assert_eq!(kept_big(&b), 1);
        b.release_big();
        assert_eq!((kept_big(&b), b.counts().kept), (0, 0));
        // Small buffers stay pooled across steps.
        b.give(b.take(16));
        b.release_big();
        assert_eq!(b.lock().small.len(), 1);
        let c = b.counts();
        assert_eq!(c.live, 0, "every float given back");
        // Held at most: the 2n and 3n buffers live at once (kept ones never add to a peak).
        assert_eq!((c.live_high, c.held_high), (5 * n, 5 * n));
    }
}
