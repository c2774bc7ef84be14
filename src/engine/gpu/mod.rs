//! The GPU engine: the surface network, Gram loss, exact backward and Adam in wgpu compute
//! shaders (`shaders/*.wgsl`), reading the same tables and weights as the CPU engine.
//!
//! - [`context`]: adapter choice (never a CPU adapter for `auto`) and the device.
//! - [`kernels`]: the pipelines; one tiled GEMM core serves the convolutions (implicit GEMM:
//!   the 3×3 surface gather happens while the A tile is loaded), the split-K Grams and the
//!   feature gradients, a narrow core the 3-channel first conv's backward. Buffers larger than
//!   one binding are split into parts the shaders address through generated accessors.
//! - [`plan`]: every buffer of a step, sized and checked against the adapter's limits before
//!   anything is allocated (the memory estimate), and which transient tensors share a buffer
//!   (live ranges over the step's fixed pass sequence).
//!
//! Everything is allocated and every bind group made once, in [`GpuEngine::new`]; a step is
//! one command buffer (forward, Grams, loss, backward, Adam) and reads back only the per-layer
//! losses. Every reduction has a fixed order (no float atomics), so the same inputs on the same
//! adapter give the same bits run after run.

pub mod context;
pub mod kernels;
pub mod memory;
pub mod plan;

pub use context::{AdapterPolicy, GpuContext};

use super::gram::Gram;
use super::network::{Network, Stage};
use super::{Engine, Loss, Objective};
use crate::error::{Error, Result};
use crate::tables::{SurfaceTables, TAPS};
use crate::weights::Preprocessing;
use kernels::{grid, Kernels, Op, Pass, Split, GEMM_TILE, GRAM_CHUNK, NARROW_TILE, POINTWISE_GROUP};
use plan::{Plan, Tensor};
use wgpu::util::DeviceExt;

/// One Adam update's coefficients (the caller keeps the step count and the schedule).
#[derive(Clone, Copy, Debug)]
pub struct AdamStep {
    /// Bias-corrected learning rate of this update.
    pub lr_t: f32,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    /// Clamp box of the texels.
    pub lo: f32,
    pub hi: f32,
}

/// A chosen layer's device buffers.
struct LayerBufs {
    channels: usize,
    gram: Split,
    target: Split,
}

/// The GPU engine of one network on one surface.
pub struct GpuEngine {
    ctx: GpuContext,
    n0: usize,
    layers: Vec<LayerBufs>,
    texels: Split,
    adam_m: Split,
    adam_v: Split,
    grad: Split,
    loss: Split,
    adam_params: wgpu::Buffer,
    /// Where each step's losses are read back (made once, like everything a step uses).
    loss_staging: wgpu::Buffer,
    /// Where [`Engine::loss_grad`] reads the losses and the texel gradient back: made at its
    /// first call (host loops only), then reused every step.
    grad_staging: Option<wgpu::Buffer>,
    /// The target Grams last uploaded, so that a host loop passing the same targets every step
    /// does not upload them again.
    uploaded_targets: Option<Vec<Gram>>,
    forward: Vec<Pass>,
    backward: Vec<Pass>,
    adam: Pass,
    /// Bytes of device memory the engine's buffers take.
    pub device_bytes: u64,
}

/// How the engine's buffers are made: every one split into parts of `part_elems` elements.
struct Alloc<'a> {
    ctx: &'a GpuContext,
    part_elems: u64,
}

impl Alloc<'_> {
    /// A zeroed storage buffer of `bytes` (at least 16), in parts.
    fn storage(&self, label: &str, bytes: u64) -> Split {
        let elems = bytes.max(16).div_ceil(4);
        let parts = (0..elems.div_ceil(self.part_elems))
            .map(|p| {
                let n = (elems - p * self.part_elems).min(self.part_elems);
                self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: (n * 4).max(16),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            })
            .collect();
        Split { parts, part_elems: self.part_elems, elems }
    }

    /// A storage buffer holding `data` (4-byte elements), in parts.
    fn upload<T: bytemuck::Pod>(&self, label: &str, data: &[T]) -> Split {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let elems = (bytes.len() as u64 / 4).max(4);
        let part_bytes = self.part_elems as usize * 4;
        let parts = (0..elems.div_ceil(self.part_elems) as usize)
            .map(|p| {
                let chunk = &bytes[(p * part_bytes).min(bytes.len())..((p + 1) * part_bytes).min(bytes.len())];
                let mut padded = chunk.to_vec();
                padded.resize(chunk.len().max(16), 0);
                self.ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: &padded,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                })
            })
            .collect();
        Split { parts, part_elems: self.part_elems, elems }
    }
}

/// Write `data` into `s` from element 0.
fn write_split(queue: &wgpu::Queue, s: &Split, data: &[f32]) {
    for (p, off, n) in s.ranges(0, data.len() as u64) {
        let start = (p as u64 * s.part_elems + off) as usize;
        queue.write_buffer(&s.parts[p], off * 4, bytemuck::cast_slice(&data[start..start + n as usize]));
    }
}

/// A read-back buffer for `floats` f32 (each read-back slice starts 8-byte aligned).
fn staging(device: &wgpu::Device, floats: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("read-back"),
        size: ((floats as u64 * 4).next_multiple_of(8)).max(8),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    })
}

fn uniform(ctx: &GpuContext, words: &[u32]) -> wgpu::Buffer {
    let mut w = words.to_vec();
    // Every params struct of the shaders is 16 words or fewer; pad to the largest.
    w.resize(w.len().max(16), 0);
    ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("params"),
        contents: bytemuck::cast_slice(&w),
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    })
}

/// The transposed table of one level regrouped by (source, tap): offsets over
/// `count · TAPS + 1` groups, slots ascending within a group (the CPU engine's order).
fn regroup_backward(count: usize, corners: usize, back_offsets: &[u32], back_slots: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = Vec::with_capacity(count * TAPS + 1);
    let mut slots = Vec::with_capacity(back_slots.len());
    offsets.push(0u32);
    let mut by_tap: [Vec<u32>; TAPS] = Default::default();
    for s in 0..count {
        for b in by_tap.iter_mut() {
            b.clear();
        }
        for &slot in &back_slots[back_offsets[s] as usize..back_offsets[s + 1] as usize] {
            by_tap[(slot as usize / corners) % TAPS].push(slot);
        }
        for b in &by_tap {
            slots.extend_from_slice(b);
            offsets.push(slots.len() as u32);
        }
    }
    (offsets, slots)
}

fn preprocess_words(p: Preprocessing, len: usize) -> Vec<u32> {
    // The CPU engine's constants, so the two engines cannot drift apart.
    let (scale, offset) = crate::engine::network::affine(p);
    let bgr = matches!(p, Preprocessing::CaffeBgr) as u32;
    let mut w = vec![len as u32, 3, bgr, 0];
    w.extend(scale.iter().chain(&offset).map(|v| v.to_bits()));
    w.resize(16, 0);
    w
}

impl GpuEngine {
    /// The plan for `tables` on `ctx`, refused (an input error on `--engine` saying what it
    /// needs) where it exceeds the adapter's limits or memory budget; nothing is allocated.
    /// `new` starts with it, and synth asks it up front for the largest scale.
    pub fn plan_for(ctx: &GpuContext, net: &Network, tables: &SurfaceTables) -> Result<Plan> {
        let plan = Plan::new(net, tables)?;
        plan.check(&ctx.limits, &ctx.adapter_name())?;
        plan.check_budget(ctx.memory_budget, &ctx.adapter_name())?;
        Ok(plan)
    }

    /// Upload the tables and weights and record every pass of a step. Fails with an input
    /// error on `--engine` (saying how much memory it needs) when the plan does not fit the
    /// adapter, and with an internal error when the domain is too shallow for the network.
    pub fn new(ctx: &GpuContext, net: &Network, tables: &SurfaceTables) -> Result<GpuEngine> {
        let plan = Self::plan_for(ctx, net, tables)?;
        let ctx = ctx.clone();
        let oom = ctx.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let valid = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let built = Self::build(&ctx, net, tables, &plan);
        let invalid = pollster::block_on(valid.pop());
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(plan.out_of_memory(&ctx.adapter_name(), &e.to_string()));
        }
        if let Some(e) = invalid {
            return Err(Error::Internal(format!("GPU engine set-up on {}: {e}", ctx.adapter_name())));
        }
        built
    }

    fn build(ctx: &GpuContext, net: &Network, tables: &SurfaceTables, plan: &Plan) -> Result<GpuEngine> {
        let part_elems = Plan::part_elems(&ctx.limits);
        let mut k = Kernels::new(part_elems, ctx.limits.max_storage_buffers_per_shader_stage).with_subgroup_width(ctx.subgroup_width.unwrap_or(0));
        let gram_loss = if ctx.subgroup_width.is_some() { Op::GramLossSubgroup } else { Op::GramLoss };
        let al = Alloc { ctx, part_elems };
        let dev = &ctx.device;
        let max_dim = ctx.limits.max_compute_workgroups_per_dimension;
        let f = 4u64;
        let depth = net.depth();
        let levels = net.levels_needed();
        let n0 = tables.levels[0].count;

        // Tables of the levels the network uses.
        struct LevelBufs {
            tap_index: Split,
            tap_weight: Split,
            bt_offsets: Split,
            bt_slots: Split,
        }
        let mut lv = Vec::with_capacity(levels);
        for l in 0..levels {
            let t = &tables.levels[l];
            let (bo, bs) = regroup_backward(t.count, t.corners, t.back_offsets, t.back_slots);
            lv.push(LevelBufs {
                tap_index: al.upload("tap_index", t.tap_index),
                tap_weight: match t.tap_weight {
                    Some(w) => al.upload("tap_weight", w),
                    None => al.upload("tap_weight (none)", &[0.0f32; 4]),
                },
                bt_offsets: al.upload("bt_offsets", &bo),
                bt_slots: al.upload("bt_slots", &bs),
            });
        }
        let pools: Vec<[Split; 3]> = tables.poolings[..levels - 1]
            .iter()
            .map(|p| [al.upload("pool offsets", p.offsets), al.upload("pool members", p.members), al.upload("group_of", p.group_of)])
            .collect();

        // The optimization state, and the shared buffers the plan puts the step's transient
        // tensors in (activations, gradients, the network input and its gradient, partials).
        let texels = al.storage("texels", (n0 * 3) as u64 * f);
        let adam_m = al.storage("adam m", (n0 * 3) as u64 * f);
        let adam_v = al.storage("adam v", (n0 * 3) as u64 * f);
        let grad = al.storage("texel gradient", (n0 * 3) as u64 * f);
        let shared: Vec<Split> = plan.shared.iter().map(|&b| al.storage("shared", b)).collect();
        let of = |t: Tensor| &shared[plan.buffer_of(t)];
        let x0 = of(Tensor::Input);
        let dx0 = of(Tensor::InputGrad);

        let chosen = &net.chosen;
        let nl = chosen.len();
        let loss = al.storage("loss", (nl as u64 * f).max(16));
        let mut layers = Vec::with_capacity(nl);
        let mut diffs = Vec::with_capacity(nl);
        for &i in chosen {
            let c = net.channels(i);
            diffs.push(al.storage("gram diff", (c * c) as u64 * f));
            layers.push(LayerBufs { channels: c, gram: al.storage("gram", (c * c) as u64 * f), target: al.storage("target gram", (c * c) as u64 * f) });
        }
        // One copy of each conv's weights serves both directions (the backward reads it
        // transposed per tap).
        let weights: Vec<Option<(Split, Split)>> = net.stages[..depth]
            .iter()
            .map(|s| match s {
                Stage::Conv { conv, .. } => Some((al.upload("conv weights", &conv.forward), al.upload("conv bias", &conv.bias))),
                Stage::Pool { .. } => None,
            })
            .collect();

        let tiles = |m: usize, n: usize| -> Result<[u32; 3]> {
            let g = grid((m.div_ceil(GEMM_TILE as usize) * n.div_ceil(GEMM_TILE as usize)) as u64, max_dim)?;
            Ok([g[0], g[1], 1])
        };
        let pointwise = |len: usize| -> Result<[u32; 3]> {
            let g = grid(len.div_ceil(POINTWISE_GROUP as usize) as u64, max_dim)?;
            Ok([g[0], g[1], 1])
        };

        // Forward: preprocess, the stages, and per chosen layer its Gram and loss terms.
        let mut forward = Vec::new();
        let pre = uniform(ctx, &preprocess_words(net.preprocessing, n0 * 3));
        forward.push(Pass::new(dev, &mut k, Op::Preprocess, &pre, &[(1, &texels), (5, x0)], pointwise(n0 * 3)?)?);
        let mut slot = 0usize;
        for i in 0..depth {
            let input = if i == 0 { x0 } else { of(Tensor::Act(i - 1)) };
            let out = of(Tensor::Act(i));
            match &net.stages[i] {
                Stage::Conv { level, conv } => {
                    let t = &tables.levels[*level];
                    let (n, cin, cout) = (t.count, conv.cin, conv.cout);
                    let kk = TAPS * cin;
                    let p = uniform(ctx, &[n as u32, cout as u32, kk as u32, cin as u32, t.corners as u32, t.tap_weight.is_some() as u32]);
                    let (w, b) = weights[i].as_ref().expect("a conv has weights");
                    let lb = &lv[*level];
                    forward.push(Pass::new(
                        dev,
                        &mut k,
                        Op::ConvForward,
                        &p,
                        &[(1, input), (2, &lb.tap_index), (3, &lb.tap_weight), (4, w), (5, b), (6, out)],
                        tiles(n, cout)?,
                    )?);
                }
                Stage::Pool { level, channels } => {
                    let groups = tables.levels[level + 1].count;
                    let p = uniform(ctx, &[(groups * channels) as u32, *channels as u32]);
                    let pb = &pools[*level];
                    forward.push(Pass::new(
                        dev,
                        &mut k,
                        Op::PoolForward,
                        &p,
                        &[(1, input), (3, &pb[0]), (4, &pb[1]), (5, out)],
                        pointwise(groups * channels)?,
                    )?);
                }
            }
            if slot < nl && chosen[slot] == i {
                let (n, c) = (plan.stage_count(i), net.channels(i));
                let chunks = n.div_ceil(GRAM_CHUNK as usize).max(1);
                if chunks > max_dim as usize {
                    return Err(Error::Internal(format!("{chunks} Gram chunks exceed the adapter's grid")));
                }
                let partials = of(Tensor::Partials(slot));
                let p = uniform(ctx, &[c as u32, c as u32, GRAM_CHUNK, n as u32]);
                let g = tiles(c, c)?;
                forward.push(Pass::new(dev, &mut k, Op::GramPartial, &p, &[(1, out), (2, partials)], [g[0], g[1], chunks as u32])?);
                let scale = 1.0 / ((c * c) as f64 * nl as f64);
                let coef = 4.0 / (nl as f64 * (c * c) as f64 * n.max(1) as f64);
                let inv_n = 1.0 / n.max(1) as f64;
                let p = uniform(
                    ctx,
                    &[(c * c) as u32, chunks as u32, slot as u32, 0, (inv_n as f32).to_bits(), (coef as f32).to_bits(), (scale as f32).to_bits(), 0],
                );
                forward.push(Pass::new(
                    dev,
                    &mut k,
                    gram_loss,
                    &p,
                    &[(1, partials), (2, &layers[slot].target), (3, &layers[slot].gram), (4, &diffs[slot]), (5, &loss)],
                    [1, 1, 1],
                )?);
                slot += 1;
            }
        }

        // Backward, deepest stage first.
        let mut backward = Vec::new();
        let mut slot = nl;
        for i in (0..depth).rev() {
            let gi = of(Tensor::Grad(i));
            let act = of(Tensor::Act(i));
            let (n, c) = (plan.stage_count(i), net.channels(i));
            if slot > 0 && chosen[slot - 1] == i {
                slot -= 1;
                let act = match &net.stages[i] {
                    Stage::Pool { level, channels } if plan::recomputed(net, i) => {
                        // The same pass as the forward's, into the recomputed tensor's buffer.
                        let again = of(Tensor::Recomputed(i));
                        let input = if i == 0 { x0 } else { of(Tensor::Act(i - 1)) };
                        let p = uniform(ctx, &[(n * channels) as u32, *channels as u32]);
                        let pb = &pools[*level];
                        backward.push(Pass::new(
                            dev,
                            &mut k,
                            Op::PoolForward,
                            &p,
                            &[(1, input), (3, &pb[0]), (4, &pb[1]), (5, again)],
                            pointwise(n * channels)?,
                        )?);
                        again
                    }
                    _ => act,
                };
                let p = uniform(ctx, &[n as u32, c as u32, c as u32, (i + 1 != depth) as u32]);
                backward.push(Pass::new(dev, &mut k, Op::FeatureGrad, &p, &[(1, act), (2, &diffs[slot]), (3, gi)], tiles(n, c)?)?);
            }
            let below = if i == 0 { dx0 } else { of(Tensor::Grad(i - 1)) };
            match &net.stages[i] {
                Stage::Conv { level, conv } => {
                    let p = uniform(ctx, &[(n * c) as u32, c as u32]);
                    backward.push(Pass::new(dev, &mut k, Op::ReluMask, &p, &[(2, act), (5, gi)], pointwise(n * c)?)?);
                    let t = &tables.levels[*level];
                    let (cin, cout) = (conv.cin, conv.cout);
                    let p = uniform(ctx, &[n as u32, cin as u32, (TAPS * cout) as u32, cout as u32, t.corners as u32, t.tap_weight.is_some() as u32]);
                    let (w, _) = weights[i].as_ref().expect("a conv has weights");
                    let lb = &lv[*level];
                    // The first conv's gradient has the 3 colour channels: the narrow core
                    // (the same bits) instead of a 64-wide tile that is 95 % padding.
                    let (op, groups) = if cin <= NARROW_TILE[1] as usize {
                        let count = n.div_ceil(NARROW_TILE[0] as usize) * cin.div_ceil(NARROW_TILE[1] as usize);
                        let g = grid(count as u64, max_dim)?;
                        (Op::ConvBackwardNarrow, [g[0], g[1], 1])
                    } else {
                        (Op::ConvBackward, tiles(n, cin)?)
                    };
                    backward.push(Pass::new(
                        dev,
                        &mut k,
                        op,
                        &p,
                        &[(1, gi), (2, &lb.bt_offsets), (3, &lb.bt_slots), (4, &lb.tap_weight), (5, w), (6, below)],
                        groups,
                    )?);
                }
                Stage::Pool { level, channels } => {
                    let rows = tables.levels[*level].count;
                    let p = uniform(ctx, &[(rows * channels) as u32, *channels as u32]);
                    let pb = &pools[*level];
                    backward.push(Pass::new(
                        dev,
                        &mut k,
                        Op::PoolBackward,
                        &p,
                        &[(1, gi), (3, &pb[0]), (4, &pb[2]), (5, below)],
                        pointwise(rows * channels)?,
                    )?);
                }
            }
        }
        let pre = uniform(ctx, &preprocess_words(net.preprocessing, n0 * 3));
        backward.push(Pass::new(dev, &mut k, Op::PreprocessBackward, &pre, &[(1, dx0), (5, &grad)], pointwise(n0 * 3)?)?);

        let adam_params = uniform(ctx, &[0u32; 16]);
        let adam = Pass::new(
            dev,
            &mut k,
            Op::Adam,
            &adam_params,
            &[(1, &grad), (5, &texels), (6, &adam_m), (7, &adam_v)],
            pointwise(n0 * 3)?,
        )?;
        let loss_staging = staging(dev, nl);
        Ok(GpuEngine {
            loss_staging,
            grad_staging: None,
            uploaded_targets: None,
            ctx: ctx.clone(),
            n0,
            layers,
            texels,
            adam_m,
            adam_v,
            grad,
            loss,
            adam_params,
            forward,
            backward,
            adam,
            device_bytes: plan.total_bytes(),
        })
    }

    /// Device memory held by this engine's device: what the allocator reserved, where wgpu
    /// reports it (Vulkan, DX12, Metal), else the plan's estimate. Everything is allocated up
    /// front, so this is the peak of a run (read-back buffers aside).
    pub fn memory_bytes(&self) -> u64 {
        self.ctx.device.generate_allocator_report().map_or(self.device_bytes, |r| r.total_reserved_bytes)
    }

    /// The adapter this engine runs on, as the logs name it.
    pub fn adapter_name(&self) -> String {
        self.ctx.adapter_name()
    }

    /// The faster paths this engine takes ([`GpuContext::paths`]).
    pub fn paths(&self) -> String {
        self.ctx.paths()
    }

    /// Upload the target Grams (from the exemplar), in the order of the network's layer set.
    pub fn set_targets(&mut self, targets: &[Gram]) -> Result<()> {
        if targets.len() != self.layers.len() || targets.iter().zip(&self.layers).any(|(t, l)| t.channels != l.channels) {
            return Err(Error::Internal("target Grams do not match the network's layer set".into()));
        }
        for (t, l) in targets.iter().zip(&self.layers) {
            write_split(&self.ctx.queue, &l.target, &t.data);
        }
        self.uploaded_targets = Some(targets.to_vec());
        Ok(())
    }

    fn check_len(&self, what: &str, len: usize) -> Result<()> {
        if len != self.n0 * 3 {
            return Err(Error::Internal(format!("{what} has {len} values, domain needs {}", self.n0 * 3)));
        }
        Ok(())
    }

    /// Upload the optimization state: texels and Adam's moments (`locations × 3` each).
    pub fn upload_state(&mut self, texels: &[f32], m: &[f32], v: &[f32]) -> Result<()> {
        for (what, data) in [("texels", texels), ("Adam m", m), ("Adam v", v)] {
            self.check_len(what, data.len())?;
        }
        write_split(&self.ctx.queue, &self.texels, texels);
        write_split(&self.ctx.queue, &self.adam_m, m);
        write_split(&self.ctx.queue, &self.adam_v, v);
        Ok(())
    }

    /// Read the optimization state back: (texels, Adam m, Adam v).
    pub fn download_state(&self) -> Result<(Vec<f32>, Vec<f32>, Vec<f32>)> {
        let n = self.n0 * 3;
        let mut out = self.read(&[(&self.texels, n), (&self.adam_m, n), (&self.adam_v, n)], None)?;
        let v = out.pop().expect("three");
        let m = out.pop().expect("three");
        Ok((out.pop().expect("three"), m, v))
    }

    /// One optimization step on the device: loss and gradient of the current texels, then
    /// the Adam update and clamp. Returns the loss of the texels before the update; nothing
    /// else crosses the bus.
    pub fn step(&mut self, adam: AdamStep) -> Result<Loss> {
        let words: Vec<u32> = [
            (self.n0 * 3) as u32,
            0,
            0,
            0,
            adam.lr_t.to_bits(),
            adam.beta1.to_bits(),
            (1.0 - adam.beta1).to_bits(),
            adam.beta2.to_bits(),
            (1.0 - adam.beta2).to_bits(),
            adam.eps.to_bits(),
            adam.lo.to_bits(),
            adam.hi.to_bits(),
            0,
            0,
            0,
            0,
        ]
        .to_vec();
        self.ctx.queue.write_buffer(&self.adam_params, 0, bytemuck::cast_slice(&words));
        let passes: &[&[Pass]] = &[&self.forward, &self.backward, std::slice::from_ref(&self.adam)];
        let loss = self.read_with(&self.loss_staging, &[(&self.loss, self.layers.len())], Some(passes))?;
        Ok(self.loss_of(&loss[0]))
    }

    fn loss_of(&self, per_layer: &[f32]) -> Loss {
        let per_layer: Vec<f64> = per_layer.iter().map(|&v| v as f64).collect();
        let total: f64 = per_layer.iter().sum();
        Loss { total, per_layer, style: total, content: 0.0 }
    }

    /// Run `passes` (if any) in one command buffer, then copy `what` (buffer, floats) back.
    fn read(&self, what: &[(&Split, usize)], passes: Option<&[&[Pass]]>) -> Result<Vec<Vec<f32>>> {
        let floats: usize = what.iter().map(|(_, n)| n.next_multiple_of(2)).sum();
        self.read_with(&staging(&self.ctx.device, floats), what, passes)
    }

    /// [`GpuEngine::read`] through a given read-back buffer (large enough for `what`).
    fn read_with(&self, staging: &wgpu::Buffer, what: &[(&Split, usize)], passes: Option<&[&[Pass]]>) -> Result<Vec<Vec<f32>>> {
        let dev = &self.ctx.device;
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("synth step") });
        if let Some(lists) = passes {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("step"), timestamp_writes: None });
            for list in lists {
                for p in *list {
                    p.record(&mut pass);
                }
            }
        }
        let mut off = 0u64;
        for (b, n) in what {
            let mut at = off;
            for (p, within, len) in b.ranges(0, *n as u64) {
                enc.copy_buffer_to_buffer(&b.parts[p], within * 4, staging, at, len * 4);
                at += len * 4;
            }
            off += (*n as u64 * 4).next_multiple_of(8);
        }
        self.ctx.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        dev.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| Error::Internal(format!("GPU wait failed: {e}")))?;
        rx.recv()
            .map_err(|_| Error::Internal("GPU read-back never completed".into()))?
            .map_err(|e| Error::Internal(format!("GPU read-back failed: {e}")))?;
        let mut out = Vec::with_capacity(what.len());
        {
            let mapped = staging.get_mapped_range(..).map_err(|e| Error::Internal(format!("GPU read-back mapping failed: {e}")))?;
            let mut off = 0usize;
            for (_, n) in what {
                out.push(bytemuck::cast_slice::<u8, f32>(&mapped[off..off + n * 4]).to_vec());
                off += (n * 4).next_multiple_of(8);
            }
        }
        staging.unmap();
        Ok(out)
    }
}

impl Engine for GpuEngine {
    fn locations(&self) -> usize {
        self.n0
    }

    /// Overwrites the texels held on the device.
    fn grams(&mut self, rgb: &[f32]) -> Result<Vec<Gram>> {
        self.check_len("input", rgb.len())?;
        write_split(&self.ctx.queue, &self.texels, rgb);
        let what: Vec<(&Split, usize)> = self.layers.iter().map(|l| (&l.gram, l.channels * l.channels)).collect();
        let data = self.read(&what, Some(&[&self.forward]))?;
        Ok(data.into_iter().zip(&self.layers).map(|(data, l)| Gram { channels: l.channels, data }).collect())
    }

    /// Style transfer's content term is not on the GPU yet (synth keeps `--content` on the
    /// CPU engine); asking for it is an error, never a silently different objective.
    fn content_features(&mut self, _rgb: &[f32]) -> Result<Vec<Vec<f32>>> {
        Err(no_content())
    }

    /// Overwrites the texels and targets held on the device.
    fn loss_grad(&mut self, rgb: &[f32], objective: &Objective, grad: &mut [f32]) -> Result<Loss> {
        if objective.content.is_some() {
            return Err(no_content());
        }
        self.check_len("input", rgb.len())?;
        self.check_len("gradient", grad.len())?;
        if self.uploaded_targets.as_deref() != Some(objective.style) {
            self.set_targets(objective.style)?;
        }
        write_split(&self.ctx.queue, &self.texels, rgb);
        if self.grad_staging.is_none() {
            let floats = self.layers.len().next_multiple_of(2) + (self.n0 * 3).next_multiple_of(2);
            self.grad_staging = Some(staging(&self.ctx.device, floats));
        }
        let staging = self.grad_staging.as_ref().expect("made above");
        let out = self.read_with(staging, &[(&self.loss, self.layers.len()), (&self.grad, self.n0 * 3)], Some(&[&self.forward, &self.backward]))?;
        grad.copy_from_slice(&out[1]);
        Ok(self.loss_of(&out[0]))
    }
}

fn no_content() -> Error {
    Error::input("--engine", "gpu: style transfer (--content) runs on the CPU engine only (use --engine cpu or auto)")
}
