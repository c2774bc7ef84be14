//! The optimization loop with the whole step on the GPU engine: forward, loss, backward and
//! Adam run on the device; each step reads back only the loss. The texels and Adam's moments
//! come back every `sync_every` steps and at the end, before `each` sees the state (so
//! checkpoints are always current); between syncs `state.texels` and `state.adam`'s moments are
//! stale, while `state.step`, `state.losses` and `state.adam.t` are always current.

use super::adam::scheduled_lr;
use super::checkpoint::Checkpoint;
use crate::engine::gpu::{AdamStep, GpuEngine};
use crate::engine::Gram;
use crate::error::{Error, Result};

#[allow(clippy::too_many_arguments)]
pub fn optimize(
    engine: &mut GpuEngine,
    targets: &[Gram],
    state: &mut Checkpoint,
    steps: usize,
    lr: f64,
    milestones: &[usize],
    sync_every: usize,
    each: impl FnMut(&Checkpoint) -> Result<()>,
) -> Result<()> {
    optimize_with(engine, targets, state, steps, |step| scheduled_lr(lr, milestones, step), sync_every, each)
}

/// [`optimize`] with any learning-rate rule (`lr_at(step)`, global step), up to global step
/// `steps` (a coarse-to-fine run's rule across scales).
pub fn optimize_with(
    engine: &mut GpuEngine,
    targets: &[Gram],
    state: &mut Checkpoint,
    steps: usize,
    lr_at: impl Fn(usize) -> f64,
    sync_every: usize,
    mut each: impl FnMut(&Checkpoint) -> Result<()>,
) -> Result<()> {
    engine.set_targets(targets)?;
    engine.upload_state(&state.texels, &state.adam.m, &state.adam.v)?;
    while state.step < steps {
        let lr_now = lr_at(state.step);
        let a = &mut state.adam;
        let lr_t = a.begin_step(lr_now);
        let coefficients =
            AdamStep { lr_t, beta1: a.beta1 as f32, beta2: a.beta2 as f32, eps: a.eps as f32, lo: 0.0, hi: 1.0 };
        let loss = engine.step(coefficients)?;
        if !loss.total.is_finite() {
            return Err(Error::Internal(format!("loss became {} at step {}", loss.total, state.step)));
        }
        state.losses.push(loss.total);
        state.step += 1;
        if state.step == steps || (sync_every > 0 && state.step % sync_every == 0) {
            let (x, m, v) = engine.download_state()?;
            state.texels = x;
            state.adam.m = m;
            state.adam.v = v;
        }
        each(state)?;
    }
    Ok(())
}
