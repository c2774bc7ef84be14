//! VGG weights: the engine-facing model ([`Vgg`]) and the native safetensors format.
//! (Importers and the native reader are being built under issue 4; the types below are the
//! contract the engine codes against.)

use crate::error::{Error, Result};
use std::path::Path;

/// Which VGG.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arch {
    Vgg16,
    Vgg19,
}

/// How an RGB image in [0,1] becomes the network's input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preprocessing {
    /// Keras / Caffe: RGB→BGR, ×255, minus (103.939, 116.779, 123.68) (B, G, R).
    CaffeBgr,
    /// torchvision: RGB in [0,1], minus (0.485, 0.456, 0.406), divided by (0.229, 0.224, 0.225).
    TorchRgb,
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

impl Vgg {
    /// Load native safetensors weights.
    pub fn load(path: &Path) -> Result<Vgg> {
        Err(Error::input(path, "weights loading is not built yet"))
    }
}

/// `inspect WEIGHTS`: layers, shapes, preprocessing, the file's hash (as JSON; the binary
/// prints it). Filled under issue 4.
pub fn describe(path: &Path) -> Result<serde_json::Value> {
    Err(Error::input(path, "weights inspection is not built yet"))
}

/// Import weights from another format (ONNX, PyTorch `.pth`/`.pt`, timm `.safetensors`, Keras
/// `.h5`) into the native safetensors file `dst`. Filled under issue 4.
pub fn import(src: &Path, _dst: &Path, _arch: Option<Arch>) -> Result<serde_json::Value> {
    Err(Error::input(src, "weights import is not built yet"))
}
