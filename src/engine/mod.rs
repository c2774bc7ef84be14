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
//! - [`bf16`]: the opt-in bf16 GEMM of the CPU engine's convs ([`Precision::Bf16`], needs
//!   `avx512_bf16`): f32 → bf16 conversion, weights packed once, the AVX-512 BF16 micro-kernel.
//! - [`gram`]: Gram matrices, the loss and its gradient w.r.t. the features.
//! - [`content`]: the style-transfer content term (feature MSE) and its gradient.
//! - [`gpu`]: the same network, loss, backward and Adam in wgpu compute shaders.
//!
//! Features are row-major `locations × channels` f32 throughout: a tap gathers one contiguous
//! row, and Gram = FᵀF is one GEMM.

pub mod bf16;
pub mod content;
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

/// The arithmetic of the CPU engine's convolutions (`synth --precision`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// f32 throughout (the default, the reference's results).
    #[default]
    F32,
    /// The GEMMs of the convs with 64 input channels or more, forward and input-gradient, on
    /// bf16 operands with f32 accumulation ([`bf16`]; needs `avx512_bf16`). The first conv,
    /// the Grams, pooling and the optimizer stay f32.
    Bf16,
}

impl Precision {
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::Bf16 => "bf16",
        }
    }
}

/// The loss of one evaluation: `total = style + content`. `style` is the mean over the style
/// layers of the Gram MSE; `per_layer` holds each style layer's term (already divided by the
/// number of layers, so the terms add up to `style`); `content` is 0 without a content term.
#[derive(Clone, Debug, PartialEq)]
pub struct Loss {
    pub total: f64,
    pub per_layer: Vec<f64>,
    pub style: f64,
    pub content: f64,
}

/// What [`Engine::loss_grad`] minimizes: the style Grams, plus an optional content term.
#[derive(Clone, Copy, Debug)]
pub struct Objective<'a> {
    /// Target Grams of the network's style layers (`Network::chosen`), in that order (from
    /// [`Engine::grams`] of the exemplar).
    pub style: &'a [Gram],
    pub content: Option<Content<'a>>,
}

/// The content term: `weight · mean over content layers of mean((F − P)²)`, F the features of
/// the optimized texture at a content layer, P the fixed target features there.
#[derive(Clone, Copy, Debug)]
pub struct Content<'a> {
    /// Target features of the network's content layers (`Network::content`), in that order,
    /// each `locations × channels` of its layer (from [`Engine::content_features`] of the
    /// content texture).
    pub features: &'a [Vec<f32>],
    pub weight: f64,
}

impl<'a> Objective<'a> {
    /// Plain synthesis: style Grams only.
    pub fn style(style: &'a [Gram]) -> Objective<'a> {
        Objective { style, content: None }
    }
}

/// What synth needs from an engine. Images are RGB in [0,1], `locations × 3` row-major, over the
/// engine's domain (the used texels of a texture, or the pixels of a dense image); the engine
/// applies the weights' preprocessing itself.
pub trait Engine {
    /// Locations of the domain (rows of an input image).
    fn locations(&self) -> usize;
    /// Gram matrices of the chosen layers, in the order of the network's layer set.
    fn grams(&mut self, rgb: &[f32]) -> Result<Vec<Gram>>;
    /// Features of the network's content layers (`Network::content`, in that order), each
    /// `locations × channels` of its layer: the targets of a content term.
    fn content_features(&mut self, rgb: &[f32]) -> Result<Vec<Vec<f32>>>;
    /// The loss of `objective` and its gradient w.r.t. `rgb`, written to `grad` (same shape as
    /// `rgb`). The content term's gradient enters the backward pass at the content layers'
    /// outputs, next to the Gram gradients of the style layers.
    fn loss_grad(&mut self, rgb: &[f32], objective: &Objective, grad: &mut [f32]) -> Result<Loss>;
}
