//! Helpers shared by the engine and synth tests: small random VGGs and hand-built tables.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use surftex::tables::{LevelOwned, PoolingOwned, SurfaceTablesOwned, CORNERS, TAPS};
use surftex::weights::{Arch, ConvLayer, Preprocessing, Vgg};

/// A VGG16-shaped stack (2,2,3,3,3 convs) with `widths[b]` channels in block b and He-like
/// random weights (so activations neither vanish nor explode through 13 layers).
pub fn random_vgg(widths: [usize; 5], seed: u64) -> Vgg {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cin = 3;
    let mut blocks = Vec::new();
    for (b, &n) in [2usize, 2, 3, 3, 3].iter().enumerate() {
        let mut block = Vec::new();
        for i in 0..n {
            let cout = widths[b];
            let s = (2.0 / (9.0 * cin as f32)).sqrt() * 1.7;
            let weight = (0..cout * cin * 9).map(|_| rng.random_range(-s..s)).collect();
            let bias = (0..cout).map(|_| rng.random_range(-0.1..0.1)).collect();
            block.push(ConvLayer {
                name: format!("block{}_conv{}", b + 1, i + 1),
                in_channels: cin,
                out_channels: cout,
                weight,
                bias,
            });
            cin = cout;
        }
        blocks.push(block);
    }
    Vgg {
        arch: Arch::Vgg16,
        preprocessing: Preprocessing::CaffeBgr,
        blocks,
        source: "random (tests)".into(),
        license: "none".into(),
    }
}

/// Random but valid tables with `counts[l]` items per level: bilinear level 0 (renormalized
/// weights, some zero corners), nearest deeper levels, random groups (none empty).
pub fn random_tables(counts: &[usize], seed: u64) -> SurfaceTablesOwned {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut levels = Vec::new();
    for (l, &n) in counts.iter().enumerate() {
        if l == 0 {
            let mut idx = Vec::with_capacity(n * TAPS * CORNERS);
            let mut w = Vec::with_capacity(n * TAPS * CORNERS);
            for i in 0..n {
                for _ in 0..TAPS {
                    let mut ws: Vec<f32> = (0..CORNERS).map(|_| rng.random_range(0.0..1.0f32)).collect();
                    if rng.random_bool(0.3) {
                        ws[3] = 0.0;
                    }
                    let s: f32 = ws.iter().sum();
                    for k in 0..CORNERS {
                        idx.push(if ws[k] == 0.0 { i as u32 } else { rng.random_range(0..n as u32) });
                        w.push(ws[k] / s);
                    }
                }
            }
            levels.push(LevelOwned::from_forward(n, CORNERS, idx, Some(w)));
        } else {
            let idx = (0..n * TAPS).map(|_| rng.random_range(0..n as u32)).collect();
            levels.push(LevelOwned::from_forward(n, 1, idx, None));
        }
    }
    let mut poolings = Vec::new();
    for l in 0..counts.len() - 1 {
        let (n, m) = (counts[l], counts[l + 1]);
        let mut group_of: Vec<u32> = (0..n).map(|i| if i < m { i as u32 } else { rng.random_range(0..m as u32) }).collect();
        // Shuffle so that groups are not contiguous runs.
        for i in (1..n).rev() {
            let j = rng.random_range(0..=i);
            group_of.swap(i, j);
        }
        poolings.push(PoolingOwned::from_group_of(group_of, m));
    }
    let w = (counts[0] as f64).sqrt().ceil() as u32;
    let texel_pixel = (0..counts[0] as u32).map(|i| [i % w, i / w]).collect();
    SurfaceTablesOwned { width: w, height: w, texel_pixel, levels, poolings }
}

pub fn random_image(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n * 3).map(|_| rng.random_range(0.0..1.0f32)).collect()
}

/// Central finite differences of `eval` at `x` along each of `dirs` (step 1e-3 / |d|) agree
/// with the analytic directional derivative `grad · d` within 2 % plus 1e-3 · |grad|·|d|.
pub fn assert_directional_derivatives(eval: &mut dyn FnMut(&[f32]) -> f64, x: &[f32], grad: &[f32], dirs: &[Vec<f32>]) {
    let gnorm: f64 = grad.iter().map(|g| (*g as f64).powi(2)).sum::<f64>().sqrt();
    for d in dirs {
        let dn: f64 = d.iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
        let h = 1e-3 / dn;
        let plus: Vec<f32> = x.iter().zip(d).map(|(a, b)| a + (h * *b as f64) as f32).collect();
        let minus: Vec<f32> = x.iter().zip(d).map(|(a, b)| a - (h * *b as f64) as f32).collect();
        let fd = (eval(&plus) - eval(&minus)) / (2.0 * h);
        let an: f64 = grad.iter().zip(d).map(|(g, v)| *g as f64 * *v as f64).sum();
        let scale = gnorm * dn;
        assert!(
            (fd - an).abs() <= 2e-2 * an.abs() + 1e-3 * scale,
            "directional derivative: finite differences {fd}, analytic {an} (|grad|·|d| = {scale})"
        );
    }
}
