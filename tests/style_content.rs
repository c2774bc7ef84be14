//! The style-transfer objective: the content term's value and its exact gradient (finite
//! differences through the whole surface network, random weights), and that a content term
//! of weight 0 leaves the style loss and gradient untouched.

mod engine_util;

use engine_util::*;
use surftex::engine::{Content, CpuEngine, Domain, Engine, LayerSet, Network, Objective};

fn named(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn content_gradient_matches_finite_differences() {
    let vgg = random_vgg([6, 8, 8, 10, 10], 21);
    // The reference layer sets: style block1..5_conv1; content at block4_conv2 and, to cover
    // a content layer shallower than a style layer and a pooled one, block2_pool.
    let style = named(&["block1_conv1", "block2_conv1", "block3_conv1", "block4_conv1", "block5_conv1"]);
    let net = Network::new(&vgg, &LayerSet::Named(style), "test")
        .unwrap()
        .with_content(&named(&["block4_conv2", "block2_pool"]), "test")
        .unwrap();
    assert_eq!(net.content_names(), named(&["block2_pool", "block4_conv2"]));
    let tables = random_tables(&[300, 120, 50, 20, 8, 3], 22);
    let mut engine = CpuEngine::new(&net, Domain::Surface(tables.view())).unwrap();
    let (x, style_img, content_img) = (random_image(300, 23), random_image(300, 24), random_image(300, 25));
    let grams = engine.grams(&style_img).unwrap();
    let feats = engine.content_features(&content_img).unwrap();
    assert_eq!(feats.len(), 2);
    // block2_pool: level-2 items × 8 channels; block4_conv2: level-3 items × 10.
    assert_eq!((feats[0].len(), feats[1].len()), (50 * 8, 20 * 10));

    // A weight that makes the two terms comparable, so both shape the gradient.
    let probe = Objective { style: &grams, content: Some(Content { features: &feats, weight: 1.0 }) };
    let l1 = engine.loss_grad(&x, &probe, &mut vec![0.0f32; x.len()]).unwrap();
    let weight = l1.style / l1.content;
    let obj = Objective { style: &grams, content: Some(Content { features: &feats, weight }) };
    let mut grad = vec![0.0f32; x.len()];
    let loss = engine.loss_grad(&x, &obj, &mut grad).unwrap();
    assert!(loss.content > 0.0 && loss.style > 0.0);
    assert!((loss.total - loss.style - loss.content).abs() <= 1e-12 * loss.total);
    assert!((loss.per_layer.iter().sum::<f64>() - loss.style).abs() <= 1e-12 * loss.style);
    // The content value by hand: weight · mean over layers of the feature MSE.
    let fx = engine.content_features(&x).unwrap();
    let by_hand: f64 = fx
        .iter()
        .zip(&feats)
        .map(|(a, b)| a.iter().zip(b).map(|(u, v)| ((u - v) as f64).powi(2)).sum::<f64>() / a.len() as f64)
        .sum::<f64>()
        * weight
        / 2.0;
    assert!((loss.content - by_hand).abs() <= 1e-9 * by_hand, "content {} vs {by_hand}", loss.content);
    // The content term matters to the gradient (not drowned by the style term).
    let mut gs = vec![0.0f32; x.len()];
    let style_only = engine.loss_grad(&x, &Objective::style(&grams), &mut gs).unwrap();
    assert_eq!(style_only.style, loss.style);
    let diff: f64 = grad.iter().zip(&gs).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>().sqrt();
    let gnorm: f64 = grad.iter().map(|g| (*g as f64).powi(2)).sum::<f64>().sqrt();
    assert!(diff > 0.1 * gnorm, "content gradient is negligible: {diff} of {gnorm}");

    let mut eval = |p: &[f32]| {
        let mut g = vec![0.0f32; p.len()];
        engine.loss_grad(p, &obj, &mut g).unwrap().total
    };
    let mut dirs: Vec<Vec<f32>> = (0..3).map(|s| random_image(300, 200 + s).iter().map(|v| v - 0.5).collect()).collect();
    dirs.push(grad.iter().map(|g| (*g as f64 / gnorm) as f32).collect());
    assert_directional_derivatives(&mut eval, &x, &grad, &dirs);
}

#[test]
fn zero_content_weight_is_plain_style() {
    let vgg = random_vgg([6, 8, 8, 10, 10], 31);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap().with_content(&named(&["block3_conv2"]), "test").unwrap();
    let tables = random_tables(&[300, 120, 50, 20, 8, 3], 32);
    let mut engine = CpuEngine::new(&net, Domain::Surface(tables.view())).unwrap();
    let (x, t, c) = (random_image(300, 33), random_image(300, 34), random_image(300, 35));
    let grams = engine.grams(&t).unwrap();
    let feats = engine.content_features(&c).unwrap();
    let mut g0 = vec![0.0f32; x.len()];
    let mut g1 = vec![0.0f32; x.len()];
    let l0 = engine.loss_grad(&x, &Objective::style(&grams), &mut g0).unwrap();
    let l1 = engine.loss_grad(&x, &Objective { style: &grams, content: Some(Content { features: &feats, weight: 0.0 }) }, &mut g1).unwrap();
    assert_eq!(l0.total, l1.total);
    assert_eq!(l1.content, 0.0);
    assert_eq!(g0, g1);
    // Wrong-sized content features are refused, not read out of bounds.
    let short = vec![feats[0][..10].to_vec()];
    let bad = Objective { style: &grams, content: Some(Content { features: &short, weight: 1.0 }) };
    assert!(engine.loss_grad(&x, &bad, &mut g1).is_err());
    // Unknown content layer names are the user's error.
    assert!(Network::new(&vgg, &LayerSet::All, "test").unwrap().with_content(&named(&["block9_conv1"]), "--content-layers").is_err());
}
