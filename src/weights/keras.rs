//! Keras `.h5` importer: the HDF5 weights layout of Keras' `save_weights("x.h5")` and legacy
//! `model.save("x.h5")` (Keras 1–3), which is how `keras.applications` publishes VGG16/VGG19
//! (`vgg16_weights_tf_dim_ordering_tf_kernels_notop.h5`).
//!
//! Layout: a group (the root, or `model_weights` in a full model) whose attribute `layer_names`
//! lists the layers in network order; each layer's group has `weight_names`, the paths of its
//! weights inside that group in Keras' order (kernel, bias). Whatever the names (`kernel:0`,
//! `block1_conv1_W_1:0`, …), a layer with a rank-4 kernel and a bias is a conv, and a layer
//! without weights after a conv (the pooling) closes a block. Kernels are HWIO; TF/Keras
//! `Conv2D` is cross-correlation like PyTorch's, so the kernel is only transposed to OIHW,
//! never flipped. (Theano-ordered files of Keras 1, which stored flipped OIHW kernels, are
//! refused.) Keras 3's `.weights.h5` keys layers by class (`conv2d_3`) rather than in network
//! order, so it is refused with a hint.

use super::stack::RawConv;
use super::{Imported, Preprocessing};
use crate::error::{Error, Result};
use hdf5_reader::error::{Error as H5Error, Result as H5Result};
use hdf5_reader::group::Group;
use hdf5_reader::{Attribute, Hdf5File};
use std::path::Path;

pub(crate) fn read(path: &Path) -> Result<Imported> {
    let bad = |msg: String| Error::input(path, msg);
    let h5 = |e: H5Error| Error::input(path, format!("HDF5: {e}"));
    let file = Hdf5File::open(path).map_err(h5)?;
    let root = file.root_group().map_err(h5)?;
    let (weights, names) = match layer_names(&root).map_err(h5)? {
        Some(n) => (root, n),
        None => {
            let (groups, _) = root.member_names().map_err(h5)?;
            let mw = if groups.iter().any(|g| g == "model_weights") { Some(root.group("model_weights").map_err(h5)?) } else { None };
            match mw {
                Some(g) => match layer_names(&g).map_err(h5)? {
                    Some(n) => (g, n),
                    None => return Err(bad("Keras file: model_weights has no layer_names attribute".into())),
                },
                None if groups.iter().any(|g| g == "layers") => {
                    return Err(bad(
                        "a Keras 3 .weights.h5 file (layers keyed by class, not in network order): save the model \
                         with model.save(\"model.h5\") or export it to ONNX, and import that"
                            .into(),
                    ));
                }
                None => return Err(bad("HDF5 file without Keras weights (no layer_names attribute)".into())),
            }
        }
    };
    let mut blocks: Vec<Vec<RawConv>> = Vec::new();
    let mut current: Vec<RawConv> = Vec::new();
    for layer in &names {
        if blocks.len() == 5 {
            break; // the classifier follows
        }
        let g = weights.group(layer).map_err(|e| bad(format!("layer {layer:?}: {e}")))?;
        let wn = string_attr(&g, "weight_names").map_err(h5)?.unwrap_or_default();
        match wn.len() {
            0 => {
                if !current.is_empty() {
                    blocks.push(std::mem::take(&mut current));
                }
            }
            2 => {
                let read = |name: &str| -> Result<(Vec<usize>, Vec<f32>)> {
                    let ds = g.dataset(name).or_else(|_| file.dataset(&format!("{}/{layer}/{name}", weights.name().trim_end_matches('/'))));
                    let ds = ds.map_err(|e| bad(format!("layer {layer:?}: weight {name:?}: {e}")))?;
                    let dims: Vec<usize> = ds.shape().iter().map(|&d| d as usize).collect();
                    let mut v = vec![0f32; dims.iter().product()];
                    ds.read_into(&mut v).map_err(|e| bad(format!("layer {layer:?}: weight {name:?}: {e}")))?;
                    Ok((dims, v))
                };
                let (kdims, kernel) = read(&wn[0])?;
                let (bdims, bias) = read(&wn[1])?;
                if kdims.len() != 4 || bdims.len() != 1 {
                    return Err(bad(format!(
                        "layer {layer:?} has weights of shapes {kdims:?} and {bdims:?}: not a conv (a batch-norm VGG?)"
                    )));
                }
                if kdims[..2] != [3, 3] {
                    return Err(bad(format!(
                        "layer {layer:?} has kernel shape {kdims:?}, not HWIO 3×3 (Theano-ordered Keras 1 weights are not supported)"
                    )));
                }
                current.push(RawConv { source_name: layer.clone(), dims: hwio_dims(&kdims), weight: hwio_to_oihw(&kdims, &kernel), bias });
            }
            n => return Err(bad(format!("layer {layer:?} has {n} weights: not a plain VGG conv (kernel, bias)"))),
        }
    }
    if !current.is_empty() {
        blocks.push(current);
    }
    if blocks.is_empty() {
        return Err(bad("Keras file without conv layers".into()));
    }
    Ok(Imported {
        blocks,
        format: "keras-h5",
        preprocessing: Preprocessing::CaffeBgr,
        preprocessing_reason: "Keras weights (keras.applications VGGs use caffe-bgr)".into(),
    })
}

fn layer_names(g: &Group) -> H5Result<Option<Vec<String>>> {
    string_attr(g, "layer_names")
}

/// A string-array attribute; `None` when absent; empty arrays (stored by h5py as float64) are
/// empty lists.
fn string_attr(g: &Group, name: &str) -> H5Result<Option<Vec<String>>> {
    let attrs: Vec<Attribute> = g.attributes()?;
    let Some(a) = attrs.into_iter().find(|a| a.name == name) else { return Ok(None) };
    if a.num_elements()? == 0 {
        return Ok(Some(Vec::new()));
    }
    a.read_strings().map(Some)
}

/// (kh, kw, in, out) → (out, in, kh, kw).
fn hwio_dims(d: &[usize]) -> Vec<usize> {
    vec![d[3], d[2], d[0], d[1]]
}

fn hwio_to_oihw(d: &[usize], k: &[f32]) -> Vec<f32> {
    let (kh, kw, ci, co) = (d[0], d[1], d[2], d[3]);
    let mut out = vec![0f32; k.len()];
    for y in 0..kh {
        for x in 0..kw {
            for i in 0..ci {
                for o in 0..co {
                    out[((o * ci + i) * kh + y) * kw + x] = k[((y * kw + x) * ci + i) * co + o];
                }
            }
        }
    }
    out
}
