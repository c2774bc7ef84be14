//! timm's `.safetensors` importer (e.g. `vgg19.tv_in1k`, `vgg16.tv_in1k`): a state dict with
//! torchvision's `features.N.weight` / `.bias` conv names and timm's `pre_logits.*` / `head.*`
//! classifier, which is ignored. Weights are OIHW cross-correlation, as in the native file.

use super::{statedict, Imported, Preprocessing};
use crate::error::{Error, Result};
use safetensors::Dtype;
use std::path::Path;

pub(crate) fn read(path: &Path) -> Result<Imported> {
    let file = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
    // SAFETY: read-only map for the duration of the import; see native::read.
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
    let st = safetensors::SafeTensors::deserialize(&map)
        .map_err(|e| Error::input(path, format!("not a valid safetensors file: {e}")))?;
    let keys: Vec<(String, usize)> = st.iter().map(|(k, t)| (k.to_string(), t.shape().len())).collect();
    let layout = statedict::conv_blocks(path, &keys)?;
    super::stack::arch_of(path, &layout.iter().map(|b| b.len()).collect::<Vec<_>>())?;
    let values = |name: &str| -> Result<(Vec<usize>, Vec<f32>)> {
        let t = st.tensor(name).expect("listed");
        let d = t.data();
        let v: Vec<f32> = match t.dtype() {
            Dtype::F32 => super::native::f32s(d),
            Dtype::F16 => super::floats::f16_le(d),
            Dtype::BF16 => super::floats::bf16_le(d),
            Dtype::F64 => d.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8")) as f32).collect(),
            other => return Err(Error::input(path, format!("tensor {name} is {other:?}, not floating point"))),
        };
        Ok((t.shape().to_vec(), v))
    };
    let blocks = statedict::read_blocks(&layout, values)?;
    Ok(Imported {
        blocks,
        format: "timm-safetensors",
        preprocessing: Preprocessing::TorchRgb,
        preprocessing_reason: "timm/torchvision state dict (torch-rgb; override with --preprocessing)".into(),
    })
}
