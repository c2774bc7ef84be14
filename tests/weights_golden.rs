//! The default weights against PyTorch's golden values: block1_conv1's Gram of the 64² style
//! image, computed here by a direct convolution from the imported weights, must match
//! `../shared/fixtures/vgg16_2d_golden.safetensors`. A transposed or flipped kernel, or RGB
//! channel order, gives a different Gram and fails (checked below too).
//!
//! Needs `cache/weights/vgg16-imagenet.safetensors` (`make weights`; CI runs it first): skips
//! with a message when it is absent (fails under CI).

mod weights_present;

use surftex::weights::{Arch, Preprocessing, Vgg};

const GOLDEN: &str = "../shared/fixtures/vgg16_2d_golden.safetensors";

fn golden_tensor(name: &str) -> (Vec<usize>, Vec<f32>) {
    let bytes = std::fs::read(GOLDEN).expect("golden fixture present");
    let st = safetensors::SafeTensors::deserialize(&bytes).expect("golden parses");
    let t = st.tensor(name).expect("golden tensor");
    assert_eq!(t.dtype(), safetensors::Dtype::F32);
    let v = t.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    (t.shape().to_vec(), v)
}

/// caffe-bgr input (channels B, G, R) from an RGB [0,1] NCHW image.
fn caffe_bgr(rgb: &[f32], hw: usize) -> Vec<f32> {
    let mean = [103.939f32, 116.779, 123.68];
    let mut out = vec![0.0; 3 * hw];
    for c in 0..3 {
        for p in 0..hw {
            out[c * hw + p] = rgb[(2 - c) * hw + p] * 255.0 - mean[c];
        }
    }
    out
}

/// ReLU(conv3×3(x) + b), zero padding, OIHW cross-correlation, then the Gram F·Fᵀ/(H·W),
/// accumulated in f64.
fn conv_relu_gram(x: &[f32], cin: usize, h: usize, w: usize, weight: &[f32], bias: &[f32]) -> Vec<f64> {
    let cout = bias.len();
    let mut f = vec![0f64; cout * h * w];
    for o in 0..cout {
        for y in 0..h {
            for xx in 0..w {
                let mut s = bias[o] as f64;
                for i in 0..cin {
                    for ky in 0..3 {
                        let yy = y as isize + ky as isize - 1;
                        if yy < 0 || yy >= h as isize {
                            continue;
                        }
                        for kx in 0..3 {
                            let xs = xx as isize + kx as isize - 1;
                            if xs < 0 || xs >= w as isize {
                                continue;
                            }
                            let wv = weight[((o * cin + i) * 3 + ky) * 3 + kx] as f64;
                            s += wv * x[(i * h + yy as usize) * w + xs as usize] as f64;
                        }
                    }
                }
                f[(o * h + y) * w + xx] = s.max(0.0);
            }
        }
    }
    let n = h * w;
    let mut g = vec![0f64; cout * cout];
    for a in 0..cout {
        for b in 0..cout {
            let s: f64 = (0..n).map(|p| f[a * n + p] * f[b * n + p]).sum();
            g[a * cout + b] = s / n as f64;
        }
    }
    g
}

/// max |a − b| / max |b|.
fn rel_err(a: &[f64], b: &[f32]) -> f64 {
    let scale = b.iter().fold(0f64, |m, &v| m.max(v.abs() as f64));
    a.iter().zip(b).fold(0f64, |m, (&x, &y)| m.max((x - y as f64).abs())) / scale
}

#[test]
fn block1_conv1_gram_matches_pytorch_golden() {
    let Some(weights) = weights_present::default_weights() else { return };
    let vgg = Vgg::load(&weights).expect("default weights load");
    assert_eq!(vgg.arch, Arch::Vgg16);
    assert_eq!(vgg.preprocessing, Preprocessing::CaffeBgr);
    let l = &vgg.blocks[0][0];
    for (got, want) in l.bias.iter().zip([0.73429835f32, 0.09340367, 0.06775674, 0.8862966]) {
        assert!((got - want).abs() < 1e-7, "block1_conv1 bias {got} is not Keras' {want}");
    }

    let (shape, rgb) = golden_tensor("style_image");
    assert_eq!(shape, [1, 3, 64, 64]);
    let (gshape, gram) = golden_tensor("gram_style.block1_conv1");
    assert_eq!(gshape, [64, 64]);
    let (h, w) = (64, 64);
    let x = caffe_bgr(&rgb, h * w);

    let ours = conv_relu_gram(&x, 3, h, w, &l.weight, &l.bias);
    let err = rel_err(&ours, &gram);
    eprintln!("block1_conv1 Gram: max relative error {err:e} against PyTorch");
    assert!(err < 1e-4, "block1_conv1 Gram differs from PyTorch's by {err:e} (relative)");

    // The same check tells wrong orientations apart: each of these must fail it clearly.
    let remap = |f: &dyn Fn(usize, usize) -> (usize, usize)| -> Vec<f32> {
        let mut out = l.weight.clone();
        for oi in 0..64 * 3 {
            for ky in 0..3 {
                for kx in 0..3 {
                    let (sy, sx) = f(ky, kx);
                    out[oi * 9 + ky * 3 + kx] = l.weight[oi * 9 + sy * 3 + sx];
                }
            }
        }
        out
    };
    let transposed = remap(&|ky, kx| (kx, ky));
    let flipped = remap(&|ky, kx| (2 - ky, 2 - kx));
    let mut rgb_order = vec![0.0; 3 * h * w];
    for c in 0..3 {
        for p in 0..h * w {
            rgb_order[c * h * w + p] = rgb[c * h * w + p] * 255.0 - [103.939f32, 116.779, 123.68][c];
        }
    }
    for (what, wts, input) in [("transposed", &transposed, &x), ("flipped", &flipped, &x), ("RGB-ordered input", &l.weight, &rgb_order)] {
        let e = rel_err(&conv_relu_gram(input, 3, h, w, wts, &l.bias), &gram);
        assert!(e > 1e-2, "a {what} block1_conv1 should not match the golden Gram, but is within {e:e}");
    }
}
