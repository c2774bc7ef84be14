//! `inspect WEIGHTS`: what a native weights file holds, as JSON.

use super::{native, stack, Widths};
use crate::error::{Error, Result};
use std::path::Path;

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
