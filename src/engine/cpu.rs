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
use super::gram::{add_gradient, Gram};
use super::network::{preprocess, preprocess_backward, Network, PackedConv, Stage};
use super::{content, Engine, Loss, Objective};
use crate::error::{Error, Result};
use crate::tables::TAPS;
use rayon::prelude::*;
use std::sync::Mutex;

/// Rows per tile for a gathered row of `k` floats: about 8 MB of scratch, between 64 and 1024
/// rows (a multiple of 16). Depends only on `k`, never on the thread count. Every tile's GEMM
/// packs the weights again (the `gemm` crate takes no pre-packed operand), so at deep levels,
/// where `k` is 2304–4608, taller tiles pay for their scratch: half the repacking of 4 MB.
fn tile_rows(k: usize) -> usize {
    ((1usize << 21) / k.max(1)).clamp(64, 1024) / 16 * 16
}

/// Largest buffer the pool keeps (16 MB: every buffer at 256², only the small deep ones at
/// 1024², where keeping the rest would hold the freed levels through the backward pass).
const POOL_MAX_FLOATS: usize = 4 << 20;
/// Above this many level-0 activation floats (256 MB), the level-0 conv outputs are dropped
/// after the first pooling and recomputed from the input in the backward pass: one more pass
/// of the first block's convs (a few % of a step) for the largest activations of all.
const RECOMPUTE_LEVEL0_FLOATS: usize = 64 << 20;

/// Activation buffers kept across steps: every step needs the same sizes again, and reusing
/// them saves the page faults and zeroing of fresh large allocations (~8% of a step).
/// Also counts the floats handed out and not yet given back, and their high-water mark (what
/// [`CpuEngine::peak_bytes`] predicts; checked by a test).
#[derive(Default)]
struct Buffers(Mutex<Vec<Vec<f32>>>, Mutex<(usize, usize)>);

impl Buffers {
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
    /// The smallest pooled buffer of capacity `len` or more (contents as left), else an empty
    /// one; counted as handed out.
    fn take_raw(&self, len: usize) -> Vec<f32> {
        {
            let mut c = self.1.lock().unwrap_or_else(|e| e.into_inner());
            c.0 += len;
            c.1 = c.1.max(c.0);
        }
        let mut pool = self.0.lock().unwrap_or_else(|e| e.into_inner());
        let best = (0..pool.len()).filter(|&i| pool[i].capacity() >= len).min_by_key(|&i| pool[i].capacity());
        match best {
            Some(i) => pool.swap_remove(i),
            None => Vec::with_capacity(len),
        }
    }
    /// Keep `v` for reuse, unless it is big: big buffers go back to the system, so that the
    /// memory of levels already done is really freed (the peak at high resolutions matters
    /// more than their page faults).
    fn give(&self, v: Vec<f32>) {
        {
            let mut c = self.1.lock().unwrap_or_else(|e| e.into_inner());
            c.0 = c.0.saturating_sub(v.len());
        }
        if v.capacity() <= POOL_MAX_FLOATS {
            self.0.lock().unwrap_or_else(|e| e.into_inner()).push(v);
        }
    }
}

/// The CPU engine of one network on one domain.
pub struct CpuEngine<'a> {
    net: &'a Network,
    domain: Domain<'a>,
    buffers: Buffers,
    recompute_level0_floats: usize,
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
        Ok(CpuEngine { net, domain, buffers: Buffers::default(), recompute_level0_floats: RECOMPUTE_LEVEL0_FLOATS })
    }

    /// Level-0 activation size (floats) above which the first block is recomputed in the
    /// backward pass instead of kept (default 64 Mi floats). Results are identical either way.
    pub fn set_recompute_threshold(&mut self, floats: usize) {
        self.recompute_level0_floats = floats;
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
                    let k = TAPS * conv.cin.max(conv.cout);
                    Some(tile_rows(k) * k)
                }
                Stage::Pool { .. } => None,
            })
            .max()
            .unwrap_or(0)
            * rayon::current_num_threads();
        // Recycled buffers: at most one of each small size.
        let small: usize = (0..depth).flat_map(|i| [size(i), input_of(i)]).filter(|&f| f <= POOL_MAX_FLOATS).sum();
        (peak + tile + small) * std::mem::size_of::<f32>()
    }

    /// The most activation/gradient floats [`Engine::loss_grad`] holds at once (the replay
    /// behind [`CpuEngine::peak_bytes`]).
    pub fn activation_peak_floats(&self) -> usize {
        let net = self.net;
        let depth = net.depth();
        let size = |i: usize| self.domain.count(Self::out_level(&net.stages[i])) * net.channels(i);
        let input_of = |i: usize| match &net.stages[i] {
            Stage::Conv { level, conv } => self.domain.count(*level) * conv.cin,
            Stage::Pool { level, channels } => self.domain.count(*level) * channels,
        };
        let x = self.domain.count(0) * 3;
        // Forward: x and every kept output.
        let (mut live, mut peak) = (x, x);
        let mut dropped_until = None;
        for i in 0..depth {
            live += size(i);
            peak = peak.max(live);
            if matches!(net.stages[i], Stage::Pool { level: 0, .. }) {
                let level0: usize = (0..i).map(size).sum();
                if level0 > self.recompute_level0_floats {
                    live -= level0;
                    dropped_until = Some(i);
                }
            }
        }
        // Backward, deepest first: a stage's output, its gradient, then the gradient below.
        let mut g_live = false;
        for i in (0..depth).rev() {
            if dropped_until == Some(i + 1) {
                live += (0..=i).map(size).sum::<usize>(); // stages 0..=i recomputed
            }
            if !g_live {
                live += size(i); // the deepest stage's gradient, fresh
            }
            live -= size(i); // its output, freed once the ReLU mask is applied
            live += input_of(i); // the gradient below
            peak = peak.max(live);
            live -= size(i); // its gradient
            g_live = true;
        }
        peak
    }

    /// The most floats the engine's buffers have held at once so far (for tests of
    /// [`CpuEngine::activation_peak_floats`]).
    pub fn high_water_floats(&self) -> usize {
        self.buffers.1.lock().unwrap_or_else(|e| e.into_inner()).1
    }

    /// Every stage's output (`count × channels` of its level) up to the deepest chosen layer,
    /// in stage order: for tests and inspection.
    pub fn features(&self, rgb: &[f32]) -> Result<Vec<Vec<f32>>> {
        let (_, mut acts, x) = self.forward(rgb, true)?;
        if let (Some(x), Some(last)) = (x, acts.iter().position(|a| !a.is_empty()).filter(|&p| p > 0)) {
            for (j, v) in self.recompute_level0(&x, last - 1).into_iter().enumerate() {
                acts[j] = v;
            }
        }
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
        let mut x = self.buffers.take_overwritten(n0 * 3);
        preprocess(self.net.preprocessing, rgb, &mut x);
        let mut acts: Vec<Vec<f32>> = Vec::new();
        let mut grams = Vec::with_capacity(self.net.chosen.len());
        let mut cur = x;
        for i in 0..self.net.depth() {
            let stage = &self.net.stages[i];
            let input: &[f32] = if keep && i > 0 { &acts[i - 1] } else { &cur };
            let out = match stage {
                Stage::Conv { level, conv } => self.conv_forward(*level, input, conv),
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
                if matches!(stage, Stage::Pool { level: 0, .. }) {
                    let level0: usize = acts[..i].iter().map(Vec::len).sum();
                    if level0 > self.recompute_level0_floats {
                        for a in &mut acts[..i] {
                            self.buffers.give(std::mem::take(a));
                        }
                    }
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

    /// Recompute the outputs of stages `0..=last` (the first block's convs) from the network
    /// input `x`: bit-identical to the forward's.
    fn recompute_level0(&self, x: &[f32], last: usize) -> Vec<Vec<f32>> {
        let mut re: Vec<Vec<f32>> = Vec::with_capacity(last + 1);
        for j in 0..=last {
            let Stage::Conv { level: 0, conv } = &self.net.stages[j] else {
                unreachable!("only the first block's convs are dropped")
            };
            let out = self.conv_forward(0, if j == 0 { x } else { &re[j - 1] }, conv);
            re.push(out);
        }
        re
    }

    fn conv_forward(&self, level: usize, x: &[f32], conv: &PackedConv) -> Vec<f32> {
        let (cin, cout) = (conv.cin, conv.cout);
        let n = self.domain.count(level);
        let k = TAPS * cin;
        let rows = tile_rows(k);
        let blocks = col_blocks(n.div_ceil(rows), cout);
        let mut y = self.buffers.take_overwritten(n * cout);
        y.par_chunks_mut(rows * cout).enumerate().for_each_init(Vec::new, |scratch: &mut Vec<f32>, (ti, yc)| {
            let m = yc.len() / cout;
            if scratch.len() < m * k {
                scratch.resize(m * k, 0.0);
            }
            let a = &mut scratch[..m * k];
            self.domain.gather_forward(level, x, cin, ti * rows, a);
            for row in yc.chunks_exact_mut(cout) {
                row.copy_from_slice(&conv.bias);
            }
            matmul_col_blocks(m, cout, k, a, &conv.forward, yc, true, blocks);
            for v in yc.iter_mut() {
                *v = v.max(0.0);
            }
        });
        y
    }

    /// d/d(input) of a conv layer from `dz` = d/d(pre-activation) (`n × cout`).
    fn conv_backward(&self, level: usize, dz: &[f32], conv: &PackedConv) -> Vec<f32> {
        let (cin, cout) = (conv.cin, conv.cout);
        let n = self.domain.count(level);
        let k = TAPS * cout;
        let rows = tile_rows(k);
        let blocks = col_blocks(n.div_ceil(rows), cin);
        let mut dx = self.buffers.take_overwritten(n * cin);
        dx.par_chunks_mut(rows * cin).enumerate().for_each_init(Vec::new, |scratch: &mut Vec<f32>, (ti, dc)| {
            let m = dc.len() / cin;
            if scratch.len() < m * k {
                scratch.resize(m * k, 0.0);
            }
            let b = &mut scratch[..m * k];
            self.domain.gather_backward(level, dz, cout, ti * rows, b);
            matmul_col_blocks(m, cin, k, b, &conv.backward, dc, false, blocks);
        });
        dx
    }
}

impl Engine for CpuEngine<'_> {
    fn locations(&self) -> usize {
        self.domain.count(0)
    }

    fn grams(&mut self, rgb: &[f32]) -> Result<Vec<Gram>> {
        Ok(self.forward(rgb, false)?.0)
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

        // Backward, deepest stage first; activations are dropped as soon as they are used so
        // the peak is the forward's.
        let mut g: Option<Vec<f32>> = None;
        let mut next = net.chosen.len();
        for i in (0..net.depth()).rev() {
            let mut f = acts.pop().expect("one activation per stage");
            if f.is_empty() {
                let mut re = self.recompute_level0(&x, i);
                f = re.pop().expect("recomputed stage");
                for (j, v) in re.into_iter().enumerate() {
                    acts[j] = v;
                }
            }
            let stage = &net.stages[i];
            let (n, c) = (self.domain.count(Self::out_level(stage)), net.channels(i));
            let mut gi = g.take().unwrap_or_else(|| self.buffers.take(n * c));
            if next > 0 && net.chosen[next - 1] == i {
                next -= 1;
                add_gradient(&f, n, c, &grams[next], &targets[next], 1.0 / layers, &mut gi);
            }
            if let Some(ct) = &objective.content {
                if next_content > 0 && net.content[next_content - 1] == i {
                    next_content -= 1;
                    let p = &ct.features[next_content];
                    content_loss += content_scale * content::mse(&f[..n * c], p);
                    content::add_gradient(&f[..n * c], p, content_scale, &mut gi);
                }
            }
            g = Some(match stage {
                Stage::Conv { level, conv } => {
                    // In chunks, so that the mask is a vectorized select rather than a
                    // rayon split per element.
                    gi.par_chunks_mut(1 << 14).zip(f.par_chunks(1 << 14)).for_each(|(d, y)| {
                        for (d, &y) in d.iter_mut().zip(y) {
                            *d = if y <= 0.0 { 0.0 } else { *d };
                        }
                    });
                    self.buffers.give(f);
                    let dx = self.conv_backward(*level, &gi, conv);
                    self.buffers.give(gi);
                    dx
                }
                Stage::Pool { level, channels } => {
                    self.buffers.give(f);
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
        Ok(Loss { total: style + content_loss, per_layer, style, content: content_loss })
    }
}
