//! The CPU engine's merged row tiles (several full gather tiles in one GEMM where the weights
//! are big, so they are packed less often) give exactly the bits of the unmerged tiles: the
//! loss and the whole input gradient, on the surface and on the grid, at level sizes whose
//! last partial tile has one row (the `gemm` crate's gemv), at most 64 rows (its small-product
//! blocking) and none. Block 3 is 256 channels wide, so its convs gather 9·256 floats per row
//! (the smallest that merges) over 8 or 9 full tiles of 896 rows (merging needs 8 or more, as
//! at 1024²).

mod engine_util;

use engine_util::*;
use surftex::engine::{CpuEngine, Domain, Engine, LayerSet, Network, Objective};

fn loss_and_grad(net: &Network, domain: Domain, merge: bool, x: &[f32], t: &[f32]) -> (f64, Vec<f32>) {
    let mut engine = CpuEngine::new(net, domain).unwrap();
    engine.set_merge_tiles(merge);
    let targets = engine.grams(t).unwrap();
    let mut grad = vec![0.0f32; x.len()];
    let loss = engine.loss_grad(x, &Objective::style(&targets), &mut grad).unwrap();
    (loss.total, grad)
}

fn assert_same_bits(net: &Network, domain: Domain, n: usize) {
    let (x, t) = (random_image(n, 5), random_image(n, 6));
    let (la, ga) = loss_and_grad(net, domain.clone(), true, &x, &t);
    let (lb, gb) = loss_and_grad(net, domain, false, &x, &t);
    assert!(la.is_finite() && la > 0.0);
    assert_eq!(la.to_bits(), lb.to_bits(), "loss: merged {la} vs unmerged {lb}");
    let differ = ga.iter().zip(&gb).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
    assert_eq!(differ, 0, "{differ} of {} gradient values differ", ga.len());
}

#[test]
fn merged_tiles_give_the_bits_of_unmerged_ones_on_the_grid() {
    let vgg = random_vgg([8, 8, 256, 8, 8], 3);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    // Level 2 (block 3) has w/4 × h/4 pixels: 7169 = 8·896 + 1, 8104 = 9·896 + 40, 7168 = 8·896.
    for (w2, h2) in [(67, 107), (8, 1013), (64, 112)] {
        let (w, h) = (4 * w2, 4 * h2);
        assert_same_bits(&net, Domain::Grid { width: w, height: h }, w * h);
    }
}

#[test]
fn merged_tiles_give_the_bits_of_unmerged_ones_on_the_surface() {
    let vgg = random_vgg([8, 8, 256, 8, 8], 4);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    for l2 in [7169, 8104] {
        let tables = random_tables(&[4 * l2, 2 * l2, l2, 300, 60, 12], 7);
        tables.view().validate().unwrap();
        assert_same_bits(&net, Domain::Surface(tables.view()), 4 * l2);
    }
}
