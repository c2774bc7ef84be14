//! The layout of a torchvision/timm VGG state dict: `features.N.weight` / `features.N.bias`,
//! where N counts the modules of `features` (conv, ReLU, …, MaxPool). The blocks are read off
//! the indices: within a block the next conv is two modules on (conv, ReLU), across a pooling
//! three (conv, ReLU, pool). Everything outside `features` (torchvision's `classifier.*`, timm's
//! `pre_logits.*` and `head.*`) is the classifier and ignored. Shared by the PyTorch (`.pth`) and
//! timm (`.safetensors`) importers.

use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// One conv layer's keys in the state dict.
#[derive(Clone, Debug)]
pub(crate) struct ConvKeys {
    pub weight: String,
    pub bias: String,
}

/// Prefixes under which checkpoints commonly hold the model (DataParallel's `module.`, training
/// scripts' `model.`).
const PREFIXES: [&str; 3] = ["", "module.", "model."];

/// Find the conv stack in a state dict's keys (with each tensor's number of dims). Returns the
/// keys per block, in network order.
pub(crate) fn conv_blocks(path: &Path, keys: &[(String, usize)]) -> Result<Vec<Vec<ConvKeys>>> {
    let prefix = PREFIXES
        .iter()
        .rev()
        .find(|p| keys.iter().any(|(k, _)| k.starts_with(&format!("{p}features."))))
        .ok_or_else(|| {
            let sample: Vec<&str> = keys.iter().take(3).map(|(k, _)| k.as_str()).collect();
            Error::input(path, format!("no `features.N.weight` tensors (not a torchvision/timm VGG state dict; first keys {sample:?})"))
        })?;
    let head = format!("{prefix}features.");
    // index → (weight dims, has bias)
    let mut convs: BTreeMap<usize, (Option<usize>, bool)> = BTreeMap::new();
    for (k, ndim) in keys {
        let Some(rest) = k.strip_prefix(&head) else { continue };
        let parsed = rest.split_once('.').and_then(|(i, part)| Some((i.parse::<usize>().ok()?, part)));
        let Some((i, part)) = parsed else {
            return Err(Error::input(path, format!("unexpected tensor {k:?} in the conv stack")));
        };
        match part {
            "weight" => convs.entry(i).or_default().0 = Some(*ndim),
            "bias" => convs.entry(i).or_default().1 = true,
            "running_mean" | "running_var" | "num_batches_tracked" => {
                return Err(Error::input(
                    path,
                    format!("{k:?} is a batch-norm statistic: batch-norm VGGs (vgg16_bn, vgg19_bn) are not supported"),
                ));
            }
            _ => return Err(Error::input(path, format!("unexpected tensor {k:?} in the conv stack"))),
        }
    }
    let mut blocks: Vec<Vec<ConvKeys>> = vec![Vec::new()];
    let mut prev: Option<usize> = None;
    for (&i, &(wdims, has_bias)) in &convs {
        let weight = format!("{head}{i}.weight");
        let bias = format!("{head}{i}.bias");
        match wdims {
            Some(4) => {}
            Some(1) => {
                return Err(Error::input(
                    path,
                    format!("{weight} is 1-D: a batch-norm layer, batch-norm VGGs (vgg16_bn, vgg19_bn) are not supported"),
                ));
            }
            Some(n) => return Err(Error::input(path, format!("{weight} has {n} dims, a conv weight has 4"))),
            None => return Err(Error::input(path, format!("{bias} has no {weight}"))),
        }
        if !has_bias {
            return Err(Error::input(path, format!("{weight} has no {bias} (VGG convs have biases)")));
        }
        match prev.map(|p| i - p) {
            None if i != 0 => {
                return Err(Error::input(path, format!("the first conv is {weight}, a VGG's is features.0")));
            }
            None | Some(2) => {}
            Some(3) => blocks.push(Vec::new()),
            Some(_) => {
                return Err(Error::input(
                    path,
                    format!(
                        "{weight} follows features.{} : not a VGG layout (convs are 2 modules apart, 3 across a pooling)",
                        prev.unwrap_or(0)
                    ),
                ));
            }
        }
        blocks.last_mut().expect("one block").push(ConvKeys { weight, bias });
        prev = Some(i);
    }
    Ok(blocks)
}

/// Read every conv of `layout` through `values` (name → (dims, f32 data)), in network order.
pub(crate) fn read_blocks(
    layout: &[Vec<ConvKeys>],
    mut values: impl FnMut(&str) -> Result<(Vec<usize>, Vec<f32>)>,
) -> Result<Vec<Vec<super::stack::RawConv>>> {
    let mut blocks = Vec::with_capacity(layout.len());
    for block in layout {
        let mut convs = Vec::with_capacity(block.len());
        for keys in block {
            let (dims, weight) = values(&keys.weight)?;
            let (_, bias) = values(&keys.bias)?;
            convs.push(super::stack::RawConv { source_name: keys.weight.clone(), dims, weight, bias });
        }
        blocks.push(convs);
    }
    Ok(blocks)
}
