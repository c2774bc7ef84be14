//! The GPU engine's buffers, sized before anything is allocated: the memory estimate, the
//! check against the adapter's limits, how large buffers split into parts, and which
//! physical buffer each short-lived tensor of a step lives in.
//!
//! A step is a fixed sequence of passes (forward, Grams, backward, Adam), so the live range of
//! every transient tensor (each stage's activation, each stage's gradient, the network input
//! and its gradient, the Gram partials) is known in advance: from the pass that writes it to
//! the last pass that reads it. Tensors whose live ranges do not overlap share one device
//! buffer (greedy interval allocation in pass order, a free buffer of the best size first).
//! With the default layer set every conv activation is read again by the backward (its Gram's
//! gradient and its ReLU mask), so what this saves is mostly the gradients: each lands in the
//! buffer of an activation the backward has finished with. A chosen pool's output is not kept:
//! the backward recomputes it (one cheap gather, the same bits) right before its Gram's
//! gradient needs it, from the conv output before it, which is still live there.
//!
//! Everything that persists across steps (tables, weights, texels, Adam's moments, Grams and
//! targets) has a buffer of its own.

use super::kernels::{GRAM_CHUNK, MAX_PARTS};
use crate::engine::network::{Network, Stage};
use crate::error::{Error, Result};
use crate::tables::{SurfaceTables, TAPS};

const MIB: f64 = (1u64 << 20) as f64;

/// A transient tensor of a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tensor {
    /// The preprocessed network input (`locations × 3`).
    Input,
    /// Stage i's output.
    Act(usize),
    /// The gradient w.r.t. stage i's output.
    Grad(usize),
    /// The gradient w.r.t. the network input.
    InputGrad,
    /// The split-K Gram partials of the chosen layer at this index of `chosen`.
    Partials(usize),
    /// A chosen pool stage's output, recomputed in the backward (from the conv output before
    /// it, still live there) for its Gram's gradient: a cheap gather instead of keeping it
    /// through the whole forward and backward.
    Recomputed(usize),
}

/// Whether the backward recomputes stage i's output instead of keeping it: chosen pools.
pub fn recomputed(net: &Network, i: usize) -> bool {
    matches!(net.stages[i], Stage::Pool { .. }) && net.chosen.contains(&i)
}

pub struct Plan {
    levels: Vec<usize>,
    stage_level: Vec<usize>,
    stage_channels: Vec<usize>,
    /// Every transient tensor: (which, floats, physical buffer).
    pub tensors: Vec<(Tensor, usize, usize)>,
    /// Each tensor's live range (first and last pass of a step), in the order of `tensors`.
    pub live: Vec<(usize, usize)>,
    /// Bytes of each physical buffer the transient tensors share.
    pub shared: Vec<u64>,
    /// Every buffer the engine allocates: (what, bytes).
    pub buffers: Vec<(String, u64)>,
}

/// The passes of a step in order, as (tensors read, tensors written): what the live ranges
/// are computed from. It mirrors the recording in `GpuEngine::build`.
fn passes(net: &Network) -> Vec<(Vec<Tensor>, Vec<Tensor>)> {
    use Tensor::*;
    let depth = net.depth();
    let mut out = vec![(vec![], vec![Input])];
    let mut slot = 0;
    for i in 0..depth {
        let input = if i == 0 { Input } else { Act(i - 1) };
        out.push((vec![input], vec![Act(i)]));
        if slot < net.chosen.len() && net.chosen[slot] == i {
            out.push((vec![Act(i)], vec![Partials(slot)]));
            out.push((vec![Partials(slot)], vec![]));
            slot += 1;
        }
    }
    let mut slot = net.chosen.len();
    for i in (0..depth).rev() {
        if slot > 0 && net.chosen[slot - 1] == i {
            slot -= 1;
            let act = if recomputed(net, i) {
                out.push((vec![if i == 0 { Input } else { Act(i - 1) }], vec![Recomputed(i)]));
                Recomputed(i)
            } else {
                Act(i)
            };
            let reads = if i + 1 != depth { vec![act, Grad(i)] } else { vec![act] };
            out.push((reads, vec![Grad(i)]));
        }
        let below = if i == 0 { InputGrad } else { Grad(i - 1) };
        if matches!(net.stages[i], Stage::Conv { .. }) {
            out.push((vec![Act(i), Grad(i)], vec![Grad(i)]));
        }
        out.push((vec![Grad(i)], vec![below]));
    }
    out.push((vec![InputGrad], vec![]));
    out
}

impl Plan {
    pub fn new(net: &Network, tables: &SurfaceTables) -> Result<Plan> {
        let need = net.levels_needed();
        if tables.levels.len() < need {
            return Err(Error::Internal(format!("domain has {} levels, the network needs {need}", tables.levels.len())));
        }
        let depth = net.depth();
        let levels: Vec<usize> = tables.levels[..need].iter().map(|l| l.count).collect();
        let stage_level: Vec<usize> = net.stages[..depth]
            .iter()
            .map(|s| match s {
                Stage::Conv { level, .. } => *level,
                Stage::Pool { level, .. } => level + 1,
            })
            .collect();
        let stage_channels: Vec<usize> = (0..depth).map(|i| net.channels(i)).collect();
        let floats = |t: Tensor| -> usize {
            match t {
                Tensor::Input | Tensor::InputGrad => levels[0] * 3,
                Tensor::Act(i) | Tensor::Grad(i) | Tensor::Recomputed(i) => levels[stage_level[i]] * stage_channels[i],
                Tensor::Partials(s) => {
                    let i = net.chosen[s];
                    levels[stage_level[i]].div_ceil(GRAM_CHUNK as usize).max(1) * stage_channels[i] * stage_channels[i]
                }
            }
        };

        // Live ranges in pass order, then the greedy allocation.
        let mut ranges: Vec<(Tensor, usize, usize)> = Vec::new();
        for (p, (reads, writes)) in passes(net).iter().enumerate() {
            for t in reads.iter().chain(writes) {
                match ranges.iter_mut().find(|r| r.0 == *t) {
                    Some(r) => r.2 = p,
                    None => ranges.push((*t, p, p)),
                }
            }
        }
        let mut shared: Vec<u64> = Vec::new();
        let mut busy_until: Vec<usize> = Vec::new();
        let mut tensors = Vec::with_capacity(ranges.len());
        let live: Vec<(usize, usize)> = ranges.iter().map(|r| (r.1, r.2)).collect();
        for &(t, first, last) in &ranges {
            let bytes = floats(t) as u64 * 4;
            let free: Vec<usize> = (0..shared.len()).filter(|&b| busy_until[b] < first).collect();
            // The smallest free buffer that holds it, else the largest free one (grown), else a new one.
            let pick = free.iter().copied().filter(|&b| shared[b] >= bytes).min_by_key(|&b| (shared[b], b)).or_else(|| {
                free.iter().copied().max_by_key(|&b| (shared[b], std::cmp::Reverse(b)))
            });
            let b = match pick {
                Some(b) => b,
                None => {
                    shared.push(0);
                    busy_until.push(0);
                    shared.len() - 1
                }
            };
            shared[b] = shared[b].max(bytes);
            busy_until[b] = last;
            tensors.push((t, floats(t), b));
        }

        let f = 4u64;
        let mut buffers: Vec<(String, u64)> = Vec::new();
        for (l, t) in tables.levels[..need].iter().enumerate() {
            buffers.push((format!("level {l} tap_index"), t.tap_index.len() as u64 * 4));
            buffers.push((format!("level {l} tap_weight"), t.tap_weight.map_or(16, |w| w.len() as u64 * 4)));
            buffers.push((format!("level {l} backward offsets"), (t.count * TAPS + 1) as u64 * 4));
            buffers.push((format!("level {l} backward slots"), t.back_slots.len() as u64 * 4));
        }
        for (l, p) in tables.poolings[..need - 1].iter().enumerate() {
            buffers.push((format!("pooling {l} offsets"), p.offsets.len() as u64 * 4));
            buffers.push((format!("pooling {l} members"), p.members.len() as u64 * 4));
            buffers.push((format!("pooling {l} group_of"), p.group_of.len() as u64 * 4));
        }
        for (i, s) in net.stages[..depth].iter().enumerate() {
            if let Stage::Conv { conv, .. } = s {
                buffers.push((format!("{} weights", net.names[i]), conv.forward.len() as u64 * f));
                buffers.push((format!("{} bias", net.names[i]), conv.bias.len() as u64 * f));
            }
        }
        for (b, &bytes) in shared.iter().enumerate() {
            let users: Vec<String> = tensors.iter().filter(|t| t.2 == b).map(|t| describe(net, t.0)).collect();
            buffers.push((format!("shared buffer {b} ({})", users.join(", ")), bytes));
        }
        for what in ["texels", "Adam m", "Adam v", "texel gradient"] {
            buffers.push((what.into(), (levels[0] * 3) as u64 * f));
        }
        for &i in &net.chosen {
            let c = stage_channels[i] as u64;
            for what in ["Gram", "target", "Gram gradient"] {
                buffers.push((format!("{} {what}", net.names[i]), c * c * f));
            }
        }
        buffers.push(("losses".into(), (net.chosen.len() as u64 * f).max(16)));
        Ok(Plan { levels, stage_level, stage_channels, tensors, live, shared, buffers })
    }

    pub fn stage_level(&self, i: usize) -> usize {
        self.stage_level[i]
    }
    /// Locations of stage i's output.
    pub fn stage_count(&self, i: usize) -> usize {
        self.levels[self.stage_level[i]]
    }
    pub fn stage_floats(&self, i: usize) -> usize {
        self.stage_count(i) * self.stage_channels[i]
    }
    /// The shared buffer a transient tensor lives in.
    pub fn buffer_of(&self, t: Tensor) -> usize {
        self.tensors.iter().find(|x| x.0 == t).map(|x| x.2).expect("every tensor of a step is planned")
    }
    /// The estimate of the device memory the engine needs: the sum of its buffers' sizes.
    pub fn total_bytes(&self) -> u64 {
        self.buffers.iter().map(|b| b.1).sum()
    }
    /// What the transient tensors would take with a buffer each (no sharing).
    pub fn unshared_bytes(&self) -> u64 {
        self.tensors.iter().map(|t| t.1 as u64 * 4).sum()
    }

    /// Elements per part of a split buffer on an adapter with these limits: what one binding
    /// (and one buffer) holds, a multiple of 64 elements.
    pub fn part_elems(limits: &wgpu::Limits) -> u64 {
        let bind = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
        (bind / 4 / 64 * 64).max(64)
    }

    /// Refuse a plan the adapter cannot run, before allocating: a buffer larger than one binding
    /// is split into parts, but no more than [`MAX_PARTS`], and its element indices must fit
    /// the shaders' u32.
    pub fn check(&self, limits: &wgpu::Limits, adapter: &str) -> Result<()> {
        let part = Self::part_elems(limits) * 4;
        let most = (part * MAX_PARTS).min(u32::MAX as u64 * 4);
        let total = self.total_bytes();
        if let Some((what, bytes)) = self.buffers.iter().max_by_key(|b| b.1).filter(|b| b.1 > most) {
            return Err(Error::input(
                "--engine",
                format!(
                    "texture too large for adapter {adapter}: the {what} buffer needs {:.0} MiB, the GPU engine splits a buffer \
                     into at most {MAX_PARTS} bindings of {:.0} MiB ({:.0} MiB) on this adapter (the GPU engine needs about \
                     {:.0} MiB in all; use a lower resolution or --engine cpu)",
                    *bytes as f64 / MIB,
                    part as f64 / MIB,
                    most as f64 / MIB,
                    total as f64 / MIB
                ),
            ));
        }
        Ok(())
    }

    /// Refuse a plan whose estimate is over the device memory budget, before allocating: one
    /// message with what it needs and what the budget is.
    pub fn check_budget(&self, budget: Option<super::memory::MemoryBudget>, adapter: &str) -> Result<()> {
        let need = self.total_bytes();
        match budget {
            Some(b) if need > b.bytes => Err(Error::input(
                "--engine",
                format!(
                    "texture too large for adapter {adapter}: the GPU engine needs about {} of device memory at this \
                     resolution, the budget is {b}; use a lower resolution or --engine cpu",
                    super::memory::mib(need)
                ),
            )),
            _ => Ok(()),
        }
    }

    /// The error for an allocation the device refused.
    pub fn out_of_memory(&self, adapter: &str, detail: &str) -> Error {
        Error::input(
            "--engine",
            format!(
                "adapter {adapter} is out of memory: the GPU engine needs about {:.0} MiB at this resolution ({detail}); \
                 use a lower resolution or --engine cpu",
                self.total_bytes() as f64 / MIB
            ),
        )
    }
}

fn describe(net: &Network, t: Tensor) -> String {
    match t {
        Tensor::Input => "network input".into(),
        Tensor::InputGrad => "input gradient".into(),
        Tensor::Act(i) => net.names[i].clone(),
        Tensor::Grad(i) => format!("d {}", net.names[i]),
        Tensor::Partials(s) => format!("{} Gram partials", net.names[net.chosen[s]]),
        Tensor::Recomputed(i) => format!("{} (recomputed)", net.names[i]),
    }
}
