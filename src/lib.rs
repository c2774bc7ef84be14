//! surftex: surface-aware mesh texture synthesis with pre-trained 2D CNNs.
//!
//! One module per stage; stages talk only through files (see `docs/` and
//! `../shared/design/ARCHITECTURE.md`). The binaries in `bin/` only parse arguments and call
//! the `cli` functions here, following [`stage`]'s convention.
//!
//! - [`mesh`]: the mesh model (welded positions, per-corner UVs, topology) and its loaders.
//! - [`unwrap`]: UV unwrapping with xatlas and the unwrapped-mesh artifact.
//! - [`precompute`]: texels, tangent frames, geodesic walks, pooling groups, the tables file.
//! - [`tables`]: the plain-data view of the surface-CNN tables that the engines consume.
//! - [`weights`]: VGG weights (safetensors native, ONNX / PyTorch / timm importers).
//! - [`engine`]: the networks (2D VGG, surface VGG), Gram loss and gradients (CPU).
//! - [`synth`]: the optimization loop and its outputs.
//! - [`render`]: headless wgpu views of a textured mesh.
//! - [`content`], [`ao`]: content textures for style transfer (layout image, textured mesh,
//!   baked ambient occlusion).
//! - [`cache`], [`atomic`], [`error`]: content-addressed artifacts, atomic writes, error types.
//! - [`sniff`]: what a file is by its first bytes; [`text`]: labels in pictures (8×8 font).
//! - [`limits`]: the input size limits (README's table), each raisable by an environment variable.

pub mod atomic;
pub mod bounded_image;
pub mod cache;
pub mod error;
pub mod limits;
pub mod mesh;
pub mod unwrap;
pub mod precompute;
pub mod tables;
pub mod weights;
pub mod engine;
pub mod synth;
pub mod render;
pub mod inspect;
pub mod measure;
pub mod cli;
pub mod stage;
pub mod csr;
pub mod sniff;
pub mod text;
pub mod ao;
pub mod content;

pub use error::{Error, Result};
