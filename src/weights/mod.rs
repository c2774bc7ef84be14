//! VGG weights: the engine-facing model ([`Vgg`]), the native safetensors format ([`native`])
//! and the importers ([`onnx`], and the others named in `docs/weights.md`).
//!
//! Every path into a [`Vgg`] (native load or import) goes through [`stack::assemble`], which
//! derives the block layout from the file's own structure and refuses anything that is not a
//! VGG16/VGG19 conv stack of the expected shapes.

pub mod native;
pub mod onnx;
pub(crate) mod floats;
pub(crate) mod keras;
pub(crate) mod pickle;
pub(crate) mod stack;
pub(crate) mod statedict;
pub(crate) mod timm;
pub(crate) mod torch;

mod describe;
mod import;
mod model;

pub use describe::describe;
pub(crate) use import::Imported;
pub use import::{check_importable, import, import_with, ImportOptions};
pub use model::{Arch, ConvLayer, Preprocessing, Vgg, Widths, BLOCK_WIDTHS};
