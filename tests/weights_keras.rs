//! Keras `.h5` importer on fixtures written by Keras 3 (`model.save("x.h5")`) and by h5py in
//! keras.applications' published layout (tests/fixtures/weights/gen_fixtures.py). Besides the
//! exact reference weights, the kernel orientation is checked against Keras' own convolution.

mod weights_common;

use std::path::Path;
use surftex::weights::{import_with, Arch, ImportOptions, Preprocessing, Vgg, Widths};
use weights_common::{assert_matches_reference, fixture, input_msg};

fn import(name: &str, dir: &Path) -> surftex::Result<(serde_json::Value, Vgg)> {
    let dst = dir.join(format!("{name}.safetensors"));
    let json = import_with(&fixture(name), &dst, &ImportOptions { widths: Widths::Reduced, ..Default::default() })?;
    Ok((json, Vgg::load_with(&dst, Widths::Reduced)?))
}

#[test]
fn imports_keras3_model_h5() {
    let dir = tempfile::tempdir().unwrap();
    let (json, vgg) = import("vgg16_r32_keras.h5", dir.path()).unwrap();
    assert_eq!(json["from_format"], "keras-h5");
    assert_eq!((vgg.arch, vgg.preprocessing), (Arch::Vgg16, Preprocessing::CaffeBgr));
    assert_matches_reference(&vgg, "vgg16");
}

#[test]
fn imports_keras_applications_layout() {
    let dir = tempfile::tempdir().unwrap();
    let (_, vgg) = import("vgg19_r32_keras_applications.h5", dir.path()).unwrap();
    assert_eq!(vgg.arch, Arch::Vgg19);
    assert_matches_reference(&vgg, "vgg19");
}

#[test]
fn kernel_orientation_matches_keras_convolution() {
    let dir = tempfile::tempdir().unwrap();
    let (_, vgg) = import("vgg16_r32_keras.h5", dir.path()).unwrap();
    let bytes = std::fs::read(fixture("keras_conv_check.safetensors")).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let get = |n: &str| -> (Vec<usize>, Vec<f32>) {
        let t = st.tensor(n).unwrap();
        (t.shape().to_vec(), t.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect())
    };
    let (xs, x) = get("input_nhwc");
    let (_, y) = get("block1_conv1_nhwc");
    let (h, w, cin) = (xs[1], xs[2], xs[3]);
    let l = &vgg.blocks[0][0];
    let conv = |weight: &[f32]| -> f64 {
        let mut worst = 0f64;
        for o in 0..l.out_channels {
            for yy in 0..h {
                for xx in 0..w {
                    let mut s = l.bias[o] as f64;
                    for i in 0..cin {
                        for ky in 0..3 {
                            for kx in 0..3 {
                                let (sy, sx) = (yy as isize + ky as isize - 1, xx as isize + kx as isize - 1);
                                if sy < 0 || sx < 0 || sy >= h as isize || sx >= w as isize {
                                    continue;
                                }
                                s += weight[((o * cin + i) * 3 + ky) * 3 + kx] as f64
                                    * x[((sy as usize) * w + sx as usize) * cin + i] as f64;
                            }
                        }
                    }
                    let want = y[(yy * w + xx) * l.out_channels + o] as f64;
                    worst = worst.max((s.max(0.0) - want).abs());
                }
            }
        }
        worst
    };
    let err = conv(&l.weight);
    assert!(err < 1e-5, "imported block1_conv1 differs from Keras' convolution by {err}");
    // A flipped kernel (the Theano convention) would not match.
    let mut flipped = l.weight.clone();
    for oi in 0..l.out_channels * cin {
        for k in 0..9 {
            flipped[oi * 9 + k] = l.weight[oi * 9 + 8 - k];
        }
    }
    assert!(conv(&flipped) > 1e-2);
}

#[test]
fn refuses_keras3_weights_h5_and_non_keras_hdf5() {
    let dir = tempfile::tempdir().unwrap();
    let msg = input_msg(import("vgg16_r32.weights.h5", dir.path()));
    assert!(msg.contains("Keras 3"), "{msg}");
    // Truncated HDF5.
    let bytes = std::fs::read(fixture("vgg16_r32_keras.h5")).unwrap();
    let p = dir.path().join("cut.h5");
    std::fs::write(&p, &bytes[..bytes.len() / 3]).unwrap();
    let opts = ImportOptions { widths: Widths::Reduced, ..Default::default() };
    let msg = input_msg(import_with(&p, &dir.path().join("o.safetensors"), &opts));
    assert!(!msg.is_empty());
    assert!(!dir.path().join("o.safetensors").exists());
}
