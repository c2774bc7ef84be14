//! The engine-facing model: a VGG16/VGG19 conv stack ([`Vgg`]) of [`ConvLayer`]s, its
//! architecture ([`Arch`]), the input preprocessing it was trained with ([`Preprocessing`]),
//! and which channel widths a file may have ([`Widths`]).

use super::native;
use crate::error::Result;
use std::path::Path;

/// Which VGG.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arch {
    Vgg16,
    Vgg19,
}

/// Output channels of every conv in block b (1-based b-1), for both architectures.
pub const BLOCK_WIDTHS: [usize; 5] = [64, 128, 256, 512, 512];

impl Arch {
    /// `vgg16` / `vgg19`, as written in the file's metadata and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Arch::Vgg16 => "vgg16",
            Arch::Vgg19 => "vgg19",
        }
    }
    pub fn parse(s: &str) -> Option<Arch> {
        match s {
            "vgg16" => Some(Arch::Vgg16),
            "vgg19" => Some(Arch::Vgg19),
            _ => None,
        }
    }
    /// Conv layers per block.
    pub fn block_sizes(self) -> &'static [usize; 5] {
        match self {
            Arch::Vgg16 => &[2, 2, 3, 3, 3],
            Arch::Vgg19 => &[2, 2, 4, 4, 4],
        }
    }
    /// The architecture with these conv counts per block, if any.
    pub fn from_block_sizes(sizes: &[usize]) -> Option<Arch> {
        [Arch::Vgg16, Arch::Vgg19].into_iter().find(|a| a.block_sizes()[..] == *sizes)
    }
    /// Number of conv layers (13 or 16).
    pub fn conv_count(self) -> usize {
        self.block_sizes().iter().sum()
    }
}

/// How an RGB image in [0,1] becomes the network's input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preprocessing {
    /// Keras / Caffe: RGB→BGR, ×255, minus (103.939, 116.779, 123.68) (B, G, R).
    CaffeBgr,
    /// torchvision: RGB in [0,1], minus (0.485, 0.456, 0.406), divided by (0.229, 0.224, 0.225).
    TorchRgb,
}

impl Preprocessing {
    /// `caffe-bgr` / `torch-rgb`, as written in the file's metadata and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preprocessing::CaffeBgr => "caffe-bgr",
            Preprocessing::TorchRgb => "torch-rgb",
        }
    }
    pub fn parse(s: &str) -> Option<Preprocessing> {
        match s {
            "caffe-bgr" => Some(Preprocessing::CaffeBgr),
            "torch-rgb" => Some(Preprocessing::TorchRgb),
            _ => None,
        }
    }
}

/// One 3×3 convolution with bias, followed by ReLU in the network.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvLayer {
    /// Keras-style name, e.g. `block1_conv1`.
    pub name: String,
    pub in_channels: usize,
    pub out_channels: usize,
    /// `out × in × 3 × 3` (PyTorch OIHW order), ky rows then kx columns, ky=0 the top row.
    /// Cross-correlation, as both frameworks compute it: out(y,x) = Σ w[o,i,ky,kx]·in(y+ky-1, x+kx-1).
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// A VGG conv stack: blocks of convolutions, each block followed by a 2×2 pooling.
#[derive(Clone, Debug, PartialEq)]
pub struct Vgg {
    pub arch: Arch,
    pub preprocessing: Preprocessing,
    /// Conv layers per block (VGG16: 2,2,3,3,3; VGG19: 2,2,4,4,4).
    pub blocks: Vec<Vec<ConvLayer>>,
    /// Free-form provenance from the file's metadata (source, licence).
    pub source: String,
    pub license: String,
}

/// Which channel counts a conv stack may have.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Widths {
    /// The real networks: 64, 128, 256, 512, 512 output channels per block.
    #[default]
    Standard,
    /// Every width divided by one common integer k (e.g. 4, 8, 16, 32, 32 for k = 16). Only
    /// for tests: the importers' fixtures are such small VGG-shaped stacks written by the real
    /// tools. Nothing on the command line selects it.
    Reduced,
}

impl Vgg {
    /// Load native safetensors weights (see [`native`]). The file is mapped, checked and copied
    /// into the engine's layout; anything but a standard-width VGG16/19 conv stack is refused.
    pub fn load(path: &Path) -> Result<Vgg> {
        native::read(path, Widths::Standard)
    }

    /// [`Vgg::load`] with a width policy ([`Widths::Reduced`] is for tests only).
    pub fn load_with(path: &Path, widths: Widths) -> Result<Vgg> {
        native::read(path, widths)
    }

    /// All conv layers in network order.
    pub fn layers(&self) -> impl Iterator<Item = &ConvLayer> {
        self.blocks.iter().flatten()
    }

    /// Total number of weights and biases.
    pub fn parameter_count(&self) -> usize {
        self.layers().map(|l| l.weight.len() + l.bias.len()).sum()
    }
}
