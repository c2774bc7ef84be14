//! Importing weights from another format: sniff the file's format, read it with its importer
//! into [`Imported`] conv blocks, assemble and check the stack, write the native file.

use super::{keras, native, onnx, stack, timm, torch, Arch, Preprocessing, Vgg, Widths};
use crate::error::{Error, Result};
use std::path::Path;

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
