//! The engine's gradient is exact: finite differences of the whole loss (surface and 2D
//! networks, random weights), and the 2D network against a naive direct convolution.

mod engine_util;
mod synth_util;

use engine_util::*;
use surftex::engine::{CpuEngine, Domain, Engine, LayerSet, Network};

fn fd_check(engine: &mut CpuEngine, x: &[f32], target_img: &[f32]) {
    let targets = engine.grams(target_img).unwrap();
    let mut grad = vec![0.0f32; x.len()];
    let loss = engine.loss_grad(x, &surftex::engine::Objective::style(&targets), &mut grad).unwrap();
    assert!(loss.total.is_finite() && loss.total > 0.0);
    let gnorm: f64 = grad.iter().map(|g| (*g as f64).powi(2)).sum::<f64>().sqrt();
    assert!(gnorm > 0.0, "gradient is zero");
    let mut eval = |p: &[f32]| {
        let mut g = vec![0.0f32; p.len()];
        engine.loss_grad(p, &surftex::engine::Objective::style(&targets), &mut g).unwrap().total
    };
    // Directional derivatives along random directions and along the gradient itself.
    let mut dirs: Vec<Vec<f32>> = (0..3).map(|s| random_image(x.len() / 3, 100 + s).iter().map(|v| v - 0.5).collect()).collect();
    dirs.push(grad.iter().map(|g| (*g as f64 / gnorm) as f32).collect());
    // Single coordinates with a large gradient.
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| grad[b].abs().partial_cmp(&grad[a].abs()).unwrap());
    for &i in &order[..3] {
        let mut d = vec![0.0f32; x.len()];
        d[i] = 1.0;
        dirs.push(d);
    }
    assert_directional_derivatives(&mut eval, &x, &grad, &dirs);
}

#[test]
fn surface_gradient_matches_finite_differences() {
    let vgg = random_vgg([6, 8, 8, 10, 10], 1);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let tables = random_tables(&[300, 120, 50, 20, 8, 3], 2);
    tables.view().validate().unwrap();
    let mut engine = CpuEngine::new(&net, Domain::Surface(tables.view())).unwrap();
    let x = random_image(300, 3);
    let t = random_image(300, 4);
    fd_check(&mut engine, &x, &t);
}

#[test]
fn mesh_gradient_matches_finite_differences() {
    // The teapot's real tables at 64² (seams, mirrored taps, uneven groups), random weights.
    let tmp = tempfile::tempdir().unwrap();
    let path = synth_util::precompute_file(&synth_util::teapot(), 64, tmp.path());
    let pre = surftex::precompute::Precompute::open(&path).unwrap();
    let tables = pre.tables();
    let vgg = random_vgg([6, 8, 8, 10, 10], 11);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let n = tables.levels[0].count;
    let mut engine = CpuEngine::new(&net, Domain::Surface(tables.clone())).unwrap();
    let (x, t) = (random_image(n, 12), random_image(n, 13));
    fd_check(&mut engine, &x, &t);

    // Recomputing the first block in the backward pass (the high-resolution memory saver)
    // gives the same bits.
    let targets = engine.grams(&t).unwrap();
    let mut g1 = vec![0.0f32; x.len()];
    let l1 = engine.loss_grad(&x, &surftex::engine::Objective::style(&targets), &mut g1).unwrap();
    let f1 = engine.features(&x).unwrap();
    engine.set_recompute_threshold(0);
    let mut g2 = vec![0.0f32; x.len()];
    let l2 = engine.loss_grad(&x, &surftex::engine::Objective::style(&targets), &mut g2).unwrap();
    assert_eq!(l1, l2);
    assert_eq!(g1, g2);
    assert_eq!(f1, engine.features(&x).unwrap());
}

#[test]
fn grid_gradient_matches_finite_differences() {
    let vgg = random_vgg([5, 6, 7, 8, 8], 5);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let mut engine = CpuEngine::new(&net, Domain::Grid { width: 35, height: 33 }).unwrap();
    let x = random_image(35 * 33, 6);
    let t = random_image(35 * 33, 7);
    fd_check(&mut engine, &x, &t);
}

/// A first block at least as wide as its taps' products (27 channels or more, as VGG's 64)
/// makes the first conv's input gradient taps first (per-tap products of the output gradient,
/// then their transposed gather): exact on the surface (bilinear level 0) and on the grid.
#[test]
fn taps_first_input_gradient_matches_finite_differences() {
    let vgg = random_vgg([28, 8, 8, 10, 10], 21);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let tables = random_tables(&[300, 120, 50, 20, 8, 3], 22);
    let mut surface = CpuEngine::new(&net, Domain::Surface(tables.view())).unwrap();
    fd_check(&mut surface, &random_image(300, 23), &random_image(300, 24));
    let mut grid = CpuEngine::new(&net, Domain::Grid { width: 35, height: 33 }).unwrap();
    fd_check(&mut grid, &random_image(35 * 33, 25), &random_image(35 * 33, 26));
}

/// Naive zero-padded 3×3 conv + ReLU on an NHWC-like `h×w×c` image.
fn naive_conv(x: &[f32], w: usize, h: usize, l: &surftex::weights::ConvLayer) -> Vec<f32> {
    let (ci, co) = (l.in_channels, l.out_channels);
    let mut y = vec![0.0f32; w * h * co];
    for py in 0..h as isize {
        for px in 0..w as isize {
            for o in 0..co {
                let mut s = l.bias[o] as f64;
                for ky in 0..3isize {
                    for kx in 0..3isize {
                        let (sx, sy) = (px + kx - 1, py + ky - 1);
                        if sx < 0 || sy < 0 || sx >= w as isize || sy >= h as isize {
                            continue;
                        }
                        for i in 0..ci {
                            s += l.weight[((o * ci + i) * 3 + ky as usize) * 3 + kx as usize] as f64
                                * x[((sy as usize * w) + sx as usize) * ci + i] as f64;
                        }
                    }
                }
                y[(py as usize * w + px as usize) * co + o] = s.max(0.0) as f32;
            }
        }
    }
    y
}

#[test]
fn grid_network_matches_naive_convolution() {
    let vgg = random_vgg([4, 5, 6, 6, 6], 9);
    // Only the first block: conv1_1, conv1_2, pool1.
    let layers = LayerSet::Named(vec!["block1_conv2".into(), "block1_pool".into()]);
    let net = Network::new(&vgg, &layers, "test").unwrap();
    let (w, h) = (9, 7);
    let mut engine = CpuEngine::new(&net, Domain::Grid { width: w, height: h }).unwrap();
    let rgb = random_image(w * h, 10);
    let grams = engine.grams(&rgb).unwrap();
    let mut x = vec![0.0f32; w * h * 3];
    for p in 0..w * h {
        for c in 0..3 {
            x[p * 3 + c] = rgb[p * 3 + 2 - c] * 255.0 - [103.939, 116.779, 123.68][c];
        }
    }
    let y1 = naive_conv(&x, w, h, &vgg.blocks[0][0]);
    let y2 = naive_conv(&y1, w, h, &vgg.blocks[0][1]);
    let c = vgg.blocks[0][1].out_channels;
    let (w2, h2) = (w / 2, h / 2);
    let mut p = vec![0.0f32; w2 * h2 * c];
    for gy in 0..h2 {
        for gx in 0..w2 {
            for ch in 0..c {
                let at = |xx: usize, yy: usize| y2[(yy * w + xx) * c + ch];
                p[(gy * w2 + gx) * c + ch] =
                    0.25 * (at(2 * gx, 2 * gy) + at(2 * gx + 1, 2 * gy) + at(2 * gx, 2 * gy + 1) + at(2 * gx + 1, 2 * gy + 1));
            }
        }
    }
    for (g, (f, n)) in grams.iter().zip([(&y2, w * h), (&p, w2 * h2)]) {
        for a in 0..c {
            for b in 0..c {
                let r: f64 = (0..n).map(|i| f[i * c + a] as f64 * f[i * c + b] as f64).sum::<f64>() / n as f64;
                let v = g.data[a * c + b] as f64;
                assert!((v - r).abs() <= 1e-4 * r.abs().max(1.0), "gram[{a},{b}] = {v}, naive {r}");
            }
        }
    }
}

#[test]
fn unknown_layer_is_an_input_error() {
    let vgg = random_vgg([4, 4, 4, 4, 4], 1);
    let e = Network::new(&vgg, &LayerSet::Named(vec!["block9_conv1".into()]), "--layers").unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("block9_conv1"));
}

/// The backward pass applies a conv's ReLU mask inside the Gram gradient's product
/// (`add_gradient_masked`): the same bits as the product followed by the mask on its own, over
/// several row chunks, with outputs that are zero, negative and positive.
#[test]
fn the_fused_relu_mask_gives_the_same_bits_as_a_separate_one() {
    use surftex::engine::gram::{add_gradient, add_gradient_masked, relu_mask};
    let (n, c) = (2 * 1024 + 37, 24);
    let f: Vec<f32> = (0..n * c).map(|i| if i % 11 == 3 { 0.0 } else { ((i as f32 * 0.37).sin() * 3.0).max(-0.5) }).collect();
    let g = surftex::engine::Gram::of(&f, n, c);
    let t = surftex::engine::Gram { channels: c, data: (0..c * c).map(|i| (i as f32 * 0.11).cos()).collect() };
    let start: Vec<f32> = (0..n * c).map(|i| (i as f32 * 0.05).cos()).collect();
    let mut a = start.clone();
    add_gradient(&f, n, c, &g, &t, 0.7, &mut a);
    relu_mask(&mut a, &f);
    let mut b = start;
    add_gradient_masked(&f, n, c, &g, &t, 0.7, &mut b);
    assert!(f.iter().any(|&v| v == 0.0) && f.iter().any(|&v| v < 0.0) && f.iter().any(|&v| v > 0.0));
    assert!(a.iter().zip(&f).all(|(&d, &y)| y > 0.0 || d == 0.0));
    assert_eq!(a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), b.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
}
