//! The one check every weights file passes on its way into a [`Vgg`]: conv layers grouped into
//! blocks by the file's own structure (pooling nodes, layer indices or names) must be a VGG16 or
//! VGG19 conv stack: 5 blocks of 2,2,3,3,3 or 2,2,4,4,4 convs, 3×3 kernels, channels chaining
//! from 3 (RGB/BGR) through 64, 128, 256, 512, 512.

use super::{Arch, ConvLayer, Widths, BLOCK_WIDTHS};
use crate::error::{Error, Result};
use std::path::Path;

/// A conv layer as an importer found it, already in OIHW cross-correlation order.
#[derive(Clone, Debug)]
pub(crate) struct RawConv {
    /// The name the source file gives it (for error messages).
    pub source_name: String,
    /// Weight dims as found, OIHW.
    pub dims: Vec<usize>,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// Validate and turn blocks of raw convs into the engine's layout.
pub(crate) fn assemble(path: &Path, blocks: Vec<Vec<RawConv>>, widths: Widths) -> Result<(Arch, Vec<Vec<ConvLayer>>)> {
    let sizes: Vec<usize> = blocks.iter().map(|b| b.len()).collect();
    let arch = arch_of(path, &sizes)?;
    // Width divisor: 1 for the real networks; for the reduced test stacks, 64 / (block1_conv1's
    // width), which divides every width since 64 does.
    let first_out = blocks[0][0].dims.first().copied().unwrap_or(0);
    let divisor = match widths {
        Widths::Standard => 1,
        Widths::Reduced if first_out > 0 && 64 % first_out == 0 => {
            64 / first_out
        }
        Widths::Reduced => {
            return Err(Error::input(path, format!("block1_conv1 has {first_out} output channels, which does not divide 64")));
        }
    };
    let mut out = Vec::with_capacity(5);
    let mut in_ch = 3usize;
    for (b, block) in blocks.into_iter().enumerate() {
        let want = BLOCK_WIDTHS[b] / divisor;
        let mut layers = Vec::with_capacity(block.len());
        for (c, raw) in block.into_iter().enumerate() {
            let name = format!("block{}_conv{}", b + 1, c + 1);
            let shape_want = [want, in_ch, 3, 3];
            if raw.dims != shape_want {
                return Err(Error::input(
                    path,
                    format!(
                        "layer {name} ({}) has weight shape {:?}, a VGG conv stack needs {:?} there",
                        raw.source_name, raw.dims, shape_want
                    ),
                ));
            }
            if raw.weight.len() != want * in_ch * 9 {
                return Err(Error::input(path, format!("layer {name} ({}): weight data has {} values for shape {:?}", raw.source_name, raw.weight.len(), shape_want)));
            }
            if raw.bias.len() != want {
                return Err(Error::input(
                    path,
                    format!("layer {name} ({}) has {} biases, needs {want}", raw.source_name, raw.bias.len()),
                ));
            }
            if let Some(bad) = raw.weight.iter().chain(&raw.bias).find(|v| !v.is_finite()) {
                return Err(Error::input(path, format!("layer {name} ({}) holds a non-finite value ({bad})", raw.source_name)));
            }
            layers.push(ConvLayer { name, in_channels: in_ch, out_channels: want, weight: raw.weight, bias: raw.bias });
            in_ch = want;
        }
        out.push(layers);
    }
    Ok((arch, out))
}

/// The architecture with these conv counts per block, or the error saying why there is none.
pub(crate) fn arch_of(path: &Path, sizes: &[usize]) -> Result<Arch> {
    Arch::from_block_sizes(sizes).ok_or_else(|| {
        Error::input(
            path,
            format!(
                "not a VGG16/VGG19 conv stack: found {} conv layers in blocks {:?} (VGG16 has 2,2,3,3,3, VGG19 2,2,4,4,4)",
                sizes.iter().sum::<usize>(),
                sizes
            ),
        )
    })
}

/// Whether a stack has the real networks' widths (not a reduced test stack).
pub(crate) fn is_standard(blocks: &[Vec<ConvLayer>]) -> bool {
    blocks.iter().zip(BLOCK_WIDTHS).all(|(b, w)| b.iter().all(|l| l.out_channels == w))
}
