//! The GPU engine's buffers, sized before anything is allocated: the memory estimate, the
//! check against the adapter's limits, and which gradient buffer each stage uses.
//!
//! Activations of every stage are kept for the backward pass. Gradients need only two
//! buffers per level (the gradient being read and the one being written), ping-ponged down
//! the stages of a level.

use super::kernels::GRAM_CHUNK;
use crate::engine::network::{Network, Stage};
use crate::error::{Error, Result};
use crate::tables::{SurfaceTables, TAPS};

const MIB: f64 = (1u64 << 20) as f64;

pub struct Plan {
    levels: Vec<usize>,
    stage_level: Vec<usize>,
    stage_channels: Vec<usize>,
    /// Which of its level's two gradient buffers holds the gradient of stage i's output.
    pub grad_slot: Vec<usize>,
    /// Which level-0 gradient buffer holds the gradient of the network input.
    pub input_grad_slot: usize,
    /// Floats of each level's two gradient buffers.
    pub grad_slot_floats: Vec<[usize; 2]>,
    /// Every buffer the engine allocates: (what, bytes).
    pub buffers: Vec<(String, u64)>,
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
        let mut grad_slot = vec![0usize; depth];
        for i in (0..depth.saturating_sub(1)).rev() {
            grad_slot[i] = if stage_level[i] == stage_level[i + 1] { 1 - grad_slot[i + 1] } else { 0 };
        }
        let input_grad_slot = if depth > 0 && stage_level[0] == 0 { 1 - grad_slot[0] } else { 0 };
        let mut grad_slot_floats = vec![[0usize; 2]; need];
        for i in 0..depth {
            let s = &mut grad_slot_floats[stage_level[i]][grad_slot[i]];
            *s = (*s).max(levels[stage_level[i]] * stage_channels[i]);
        }
        let s = &mut grad_slot_floats[0][input_grad_slot];
        *s = (*s).max(levels[0] * 3);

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
                buffers.push((format!("{} weights", net.names[i]), 2 * conv.forward.len() as u64 * f + conv.bias.len() as u64 * f));
            }
            buffers.push((format!("{} activations", net.names[i]), (levels[stage_level[i]] * stage_channels[i]) as u64 * f));
        }
        for (l, s) in grad_slot_floats.iter().enumerate() {
            buffers.push((format!("level {l} gradient A"), s[0] as u64 * f));
            buffers.push((format!("level {l} gradient B"), s[1] as u64 * f));
        }
        buffers.push(("texels, Adam moments, gradient, network input".into(), 5 * (levels[0] * 3) as u64 * f));
        for &i in &net.chosen {
            let c = stage_channels[i];
            let chunks = levels[stage_level[i]].div_ceil(GRAM_CHUNK as usize).max(1);
            buffers.push((format!("{} Gram partials", net.names[i]), (chunks * c * c) as u64 * f));
            buffers.push((format!("{} Gram, target, gradient", net.names[i]), 3 * (c * c) as u64 * f));
        }
        Ok(Plan { levels, stage_level, stage_channels, grad_slot, input_grad_slot, grad_slot_floats, buffers })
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
    /// The estimate of the device memory the engine needs.
    pub fn total_bytes(&self) -> u64 {
        self.buffers.iter().map(|b| b.1).sum()
    }

    /// Refuse a plan the adapter cannot run, before allocating: every buffer must be bindable
    /// whole (and its element indices fit the shaders' u32), and the total must not exceed
    /// what the adapter can address.
    pub fn check(&self, limits: &wgpu::Limits, adapter: &str) -> Result<()> {
        let bind = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size).min(u32::MAX as u64 * 4);
        let total = self.total_bytes();
        if let Some((what, bytes)) = self.buffers.iter().max_by_key(|b| b.1).filter(|b| b.1 > bind) {
            return Err(Error::input(
                "--engine",
                format!(
                    "texture too large for adapter {adapter}: the {what} buffer needs {:.0} MiB, the adapter binds at most {:.0} MiB \
                     in one buffer (the GPU engine needs about {:.0} MiB in all; use a lower resolution or --engine cpu)",
                    *bytes as f64 / MIB,
                    bind as f64 / MIB,
                    total as f64 / MIB
                ),
            ));
        }
        Ok(())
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
