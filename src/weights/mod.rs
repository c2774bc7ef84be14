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

use crate::error::{Error, Result};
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

/// `inspect WEIGHTS`: layers, shapes, preprocessing, the file's hash (as JSON; the binary
/// prints it).
pub fn describe(path: &Path) -> Result<serde_json::Value> {
    // Reduced-width files (test fixtures) are described too, and say so.
    let vgg = native::read(path, Widths::Reduced)?;
    let hash = crate::cache::hash_file(path)?;
    let bytes = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    let standard = stack::is_standard(&vgg.blocks);
    let layers: Vec<serde_json::Value> = vgg
        .blocks
        .iter()
        .enumerate()
        .flat_map(|(b, block)| {
            block.iter().map(move |l| {
                serde_json::json!({
                    "name": l.name,
                    "block": b + 1,
                    "weight": [l.out_channels, l.in_channels, 3, 3],
                    "bias": [l.out_channels],
                })
            })
        })
        .collect();
    Ok(serde_json::json!({
        "file": path.display().to_string(),
        "kind": "weights",
        "format": native::FORMAT,
        "format_version": native::FORMAT_VERSION,
        "architecture": vgg.arch.name(),
        "preprocessing": vgg.preprocessing.name(),
        "widths": if standard { "standard" } else { "reduced (test fixture)" },
        "blocks": vgg.blocks.iter().map(|b| b.len()).collect::<Vec<_>>(),
        "conv_layers": vgg.layers().count(),
        "parameters": vgg.parameter_count(),
        "source": vgg.source,
        "license": vgg.license,
        "bytes": bytes,
        "blake3": hash,
        "integrity": if native::has_data_hash(path)? { "verified (tensors_blake3)" } else { "unverified: no tensors_blake3 in the metadata (written by an older surftex; re-import to add it)" },
        "layers": layers,
    }))
}

/// What an import should assume where the source file does not say.
#[derive(Clone, Debug, Default)]
pub struct ImportOptions {
    /// Required to match what the file's layout says, if given.
    pub arch: Option<Arch>,
    /// Overrides the importer's guess (ONNX from tf2onnx/keras2onnx: caffe-bgr; else torch-rgb).
    pub preprocessing: Option<Preprocessing>,
    /// Provenance written into the metadata; defaults name the imported file.
    pub source: Option<String>,
    pub license: Option<String>,
    /// [`Widths::Reduced`] only in tests.
    pub widths: Widths,
}

/// Import weights from another format (ONNX, PyTorch `.pth`/`.pt`, timm `.safetensors`, Keras
/// `.h5`) into the native safetensors file `dst`.
pub fn import(src: &Path, dst: &Path, arch: Option<Arch>) -> Result<serde_json::Value> {
    import_with(src, dst, &ImportOptions { arch, ..Default::default() })
}

/// What an importer found: conv layers grouped into blocks by the file's own pooling structure,
/// and a guess at the preprocessing.
pub(crate) struct Imported {
    pub blocks: Vec<Vec<stack::RawConv>>,
    pub format: &'static str,
    pub preprocessing: Preprocessing,
    /// Why that preprocessing was guessed (reported in the JSON).
    pub preprocessing_reason: String,
}

/// [`import`] with every option.
pub fn import_with(src: &Path, dst: &Path, opts: &ImportOptions) -> Result<serde_json::Value> {
    let imported = read_imported(src)?;
    import_read(src, dst, opts, imported)
}

/// Read and check weights in any importable format, writing nothing: the architecture and the
/// number of conv layers that [`import_with`] would write (a dry run; the fuzz tests use it).
pub fn check_importable(src: &Path, widths: Widths) -> Result<(Arch, usize)> {
    let imported = read_imported(src)?;
    let (arch, blocks) = stack::assemble(src, imported.blocks, widths)?;
    Ok((arch, blocks.iter().map(|b| b.len()).sum()))
}

fn read_imported(src: &Path) -> Result<Imported> {
    Ok(match sniff(src)? {
        SourceFormat::Onnx => onnx::read(src)?,
        SourceFormat::Torch => torch::read(src)?,
        SourceFormat::Keras => keras::read(src)?,
        SourceFormat::Safetensors => {
            if native::is_native(src)? {
                native_as_imported(src)?
            } else {
                timm::read(src)?
            }
        }
        SourceFormat::Unknown(what) => {
            return Err(Error::input(src, format!("cannot import weights from {what}")));
        }
    })
}

fn import_read(src: &Path, dst: &Path, opts: &ImportOptions, imported: Imported) -> Result<serde_json::Value> {
    let (arch, blocks) = stack::assemble(src, imported.blocks, opts.widths)?;
    if let Some(want) = opts.arch {
        if want != arch {
            return Err(Error::input(
                src,
                format!("--arch {} given, but the file holds a {} conv stack", want.name(), arch.name()),
            ));
        }
    }
    let file_name = src.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let vgg = Vgg {
        arch,
        preprocessing: opts.preprocessing.unwrap_or(imported.preprocessing),
        blocks,
        source: opts.source.clone().unwrap_or_else(|| format!("imported from {file_name} ({})", imported.format)),
        license: opts.license.clone().unwrap_or_else(|| "unknown (not stated by the imported file)".into()),
    };
    native::write(dst, &vgg)?;
    let hash = crate::cache::hash_file(dst)?;
    Ok(serde_json::json!({
        "imported": src.display().to_string(),
        "from_format": imported.format,
        "output": dst.display().to_string(),
        "architecture": vgg.arch.name(),
        "preprocessing": vgg.preprocessing.name(),
        "preprocessing_from": if opts.preprocessing.is_some() { "option".to_string() } else { imported.preprocessing_reason },
        "conv_layers": vgg.layers().count(),
        "parameters": vgg.parameter_count(),
        "blake3": hash,
    }))
}

/// A native file given to `--import-to`: re-written with the new options (metadata).
fn native_as_imported(src: &Path) -> Result<Imported> {
    let vgg = native::read(src, Widths::Reduced)?;
    let blocks = vgg
        .blocks
        .into_iter()
        .map(|b| {
            b.into_iter()
                .map(|l| stack::RawConv {
                    source_name: l.name,
                    dims: vec![l.out_channels, l.in_channels, 3, 3],
                    weight: l.weight,
                    bias: l.bias,
                })
                .collect()
        })
        .collect();
    Ok(Imported {
        blocks,
        format: "surftex-vgg",
        preprocessing: vgg.preprocessing,
        preprocessing_reason: "the file's metadata".into(),
    })
}

enum SourceFormat {
    Onnx,
    Torch,
    Safetensors,
    Keras,
    Unknown(String),
}

fn sniff(path: &Path) -> Result<SourceFormat> {
    use crate::sniff::Magic;
    let (head, len) = crate::sniff::head(path)?;
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match crate::sniff::magic(&head, len) {
        Magic::Safetensors => return Ok(SourceFormat::Safetensors),
        Magic::Zip | Magic::Pickle => return Ok(SourceFormat::Torch),
        Magic::Hdf5 => return Ok(SourceFormat::Keras),
        _ => {}
    }
    // ONNX is a bare protobuf with no magic; a ModelProto starts with field 1 (ir_version,
    // varint: byte 0x08) in every exporter we know, and the extension says it anyway.
    if ext == "onnx" || head.first() == Some(&0x08) {
        return Ok(SourceFormat::Onnx);
    }
    Ok(SourceFormat::Unknown(format!(
        "this file (not ONNX, PyTorch .pth/.pt, safetensors or Keras .h5 by its first bytes{})",
        if ext.is_empty() { String::new() } else { format!(" and its extension .{ext}") }
    )))
}
