//! The CPU engine's bf16 path (`Precision::Bf16`, `synth --precision bf16`): a surface step's
//! loss and input gradient close to the f32 engine's, really computed in bf16 (not the f32
//! bits), and the same bits whatever the thread count. Skipped (with a line on stderr) where
//! the CPU lacks `avx512_bf16`; the refusal on such a CPU is tested in tests/synth_cli.rs and
//! the conversion and packing, meaningful on any CPU, in `engine::bf16`'s unit tests.
//!
//! Tolerances: bf16 keeps 8 significant bits, so each GEMM operand is off by at most 2⁻⁹
//! (0.2 %) relative; summed over hundreds of terms of mixed signs, the conv outputs are off by
//! about that fraction of their magnitude, and the errors of 12 bf16 convs compound along the
//! stack. A Gram MSE between a texture and other targets is dominated by the large difference,
//! so its relative change is of that order: 1 % bounds it with room (0.01–0.3 % per layer,
//! 0.06 % in all, measured here). Near a minimum the loss is a small difference of large Grams
//! and changes relatively more (2.5 % between two noise images): what that does to a
//! synthesis' final loss is measured in docs/synth.md, not here.
//! The input gradient runs the convs backward too, each adding its rounding, through ReLU
//! masks that flip where a bf16 output crosses zero: its relative L2 distance to f32's grows
//! with the depth of the loss layer (measured on this test's network: 0.5 % from block1_conv2
//! alone, 1.1 % from block2_conv1, 3.4 % from block3_conv1, 12 % from block5_conv3 alone, 8.3 %
//! for every layer together). Bounded here by 15 %, with the cosine to the f32 gradient above
//! 0.99 (0.9965 measured): the step still points downhill.

mod engine_util;

use engine_util::*;
use surftex::engine::{bf16, CpuEngine, Domain, Engine, LayerSet, Network, Objective, Precision};

fn step(net: &Network, domain: Domain, precision: Precision, threads: usize, x: &[f32], t: &[f32]) -> (f64, Vec<f32>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        // Targets from the f32 engine, as synth computes them.
        let targets = CpuEngine::new(net, domain.clone()).unwrap().grams(t).unwrap();
        let mut engine = CpuEngine::new(net, domain).unwrap();
        engine.set_precision(precision).unwrap();
        let mut grad = vec![0.0f32; x.len()];
        let loss = engine.loss_grad(x, &Objective::style(&targets), &mut grad).unwrap();
        (loss.total, grad)
    })
}

#[test]
fn a_bf16_step_is_close_to_the_f32_step_and_the_same_bits_on_any_thread_count() {
    if !bf16::available() {
        eprintln!("skipped: this CPU has no avx512_bf16");
        return;
    }
    // Blocks of 64 channels and up, so every conv after the first runs in bf16; odd level
    // sizes, so the GEMMs have edge rows.
    let vgg = random_vgg([64, 128, 256, 128, 64], 11);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let tables = random_tables(&[3001, 757, 190, 49, 13, 5], 12);
    tables.view().validate().unwrap();
    let domain = Domain::Surface(tables.view());
    // Targets of another texture (a third of the contrast), as an exemplar's against the noise
    // a synthesis starts from: two noise images have nearly the same Grams, and the loss, a
    // small difference of large ones, then changes by several % (see the header).
    let x = random_image(3001, 13);
    let t: Vec<f32> = random_image(3001, 14).iter().map(|v| 0.3 * v).collect();
    let (lf, gf) = step(&net, domain.clone(), Precision::F32, 2, &x, &t);
    let (lb, gb) = step(&net, domain.clone(), Precision::Bf16, 2, &x, &t);
    assert!(lf.is_finite() && lf > 0.0);
    assert_ne!(lf.to_bits(), lb.to_bits(), "the bf16 path gave the f32 loss's bits: not taken?");
    let rel = (lb - lf).abs() / lf;
    assert!(rel < 0.01, "loss: bf16 {lb} vs f32 {lf} ({rel:.2e} relative)");
    let dot: f64 = gf.iter().zip(&gb).map(|(a, b)| *a as f64 * *b as f64).sum();
    let nf: f64 = gf.iter().map(|a| (*a as f64).powi(2)).sum::<f64>().sqrt();
    let nb: f64 = gb.iter().map(|a| (*a as f64).powi(2)).sum::<f64>().sqrt();
    let dist: f64 = gf.iter().zip(&gb).map(|(a, b)| (*a as f64 - *b as f64).powi(2)).sum::<f64>().sqrt();
    eprintln!("bf16 vs f32: loss {rel:.3e} relative, gradient {:.3e} relative L2, cosine {:.6}", dist / nf, dot / (nf * nb));
    assert!(dist / nf < 0.15, "gradient: {:.3e} relative L2 from f32's", dist / nf);
    assert!(dot / (nf * nb) > 0.99, "gradient: cosine {} with f32's", dot / (nf * nb));
    // The same bits on one thread and on three.
    for threads in [1, 3] {
        let (l, g) = step(&net, domain.clone(), Precision::Bf16, threads, &x, &t);
        assert_eq!(l.to_bits(), lb.to_bits(), "{threads} threads: loss {l} vs {lb}");
        let differ = g.iter().zip(&gb).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        assert_eq!(differ, 0, "{threads} threads: {differ} of {} gradient values differ", g.len());
    }
}

#[test]
fn f32_precision_keeps_the_default_engine_s_bits() {
    // Setting F32 explicitly (as synth does) is the default engine, bit for bit.
    let vgg = random_vgg([64, 64, 64, 64, 64], 21);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let tables = random_tables(&[700, 180, 50, 14, 5, 2], 22);
    let domain = Domain::Surface(tables.view());
    let (x, t) = (random_image(700, 23), random_image(700, 24));
    let targets = CpuEngine::new(&net, domain.clone()).unwrap().grams(&t).unwrap();
    let run = |set: bool| {
        let mut e = CpuEngine::new(&net, domain.clone()).unwrap();
        if set {
            e.set_precision(Precision::F32).unwrap();
        }
        let mut g = vec![0.0f32; x.len()];
        let l = e.loss_grad(&x, &Objective::style(&targets), &mut g).unwrap().total;
        (l.to_bits(), g.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
    };
    assert_eq!(run(true), run(false));
}
