//! The networks behind synth: the VGG conv stack run on two kinds of domain with the same
//! weights, Gram matrices, the style loss and its exact gradient w.r.t. the input image.
//!
//! - [`domain`]: where a network runs: the surface (the precompute tables: bilinear taps at
//!   level 0, nearest deeper, group pooling) or a dense 2D grid (3×3 zero padding, 2×2 average
//!   pooling). Both expose the same gathers, so one engine serves both.
//! - [`network`]: the layer plan of a [`Vgg`] (every conv and pool output, named
//!   `block{b}_conv{i}` / `block{b}_pool`) and the chosen layer set.
//! - [`cpu`]: the native engine: gather-into-a-tile + GEMM convolutions, tiled so no full im2col
//!   is ever built, exact backward through the transposed tables (a gather, no scatter races).
//! - [`gram`]: Gram matrices, the loss and its gradient w.r.t. the features.
//! - [`gpu`]: the same network, loss, backward and Adam in wgpu compute shaders.
//!
//! Features are row-major `locations × channels` f32 throughout: a tap gathers one contiguous
//! row, and Gram = FᵀF is one GEMM.

pub mod cpu;
pub mod domain;
pub mod gemm;
pub mod gpu;
pub mod gram;
pub mod network;

pub use cpu::CpuEngine;
pub use gpu::GpuEngine;
pub use domain::Domain;
pub use gram::Gram;
pub use network::{LayerSet, Network};

use crate::error::Result;

/// The style loss of one evaluation: the total (mean over layers) and each layer's term
/// (already divided by the number of layers, so the terms add up to the total).
#[derive(Clone, Debug, PartialEq)]
pub struct Loss {
    pub total: f64,
    pub per_layer: Vec<f64>,
}

/// What synth needs from an engine. Images are RGB in [0,1], `locations × 3` row-major, over the
/// engine's domain (the used texels of a texture, or the pixels of a dense image); the engine
/// applies the weights' preprocessing itself.
pub trait Engine {
    /// Locations of the domain (rows of an input image).
    fn locations(&self) -> usize;
    /// Gram matrices of the chosen layers, in the order of the network's layer set.
    fn grams(&mut self, rgb: &[f32]) -> Result<Vec<Gram>>;
    /// The loss against `targets` (from [`Engine::grams`] of the exemplar) and its gradient
    /// w.r.t. `rgb`, written to `grad` (same shape as `rgb`).
    fn loss_grad(&mut self, rgb: &[f32], targets: &[Gram], grad: &mut [f32]) -> Result<Loss>;
}
