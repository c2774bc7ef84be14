//! The 2D network, its Grams, loss and gradient against golden values computed independently in
//! PyTorch (float64) with the same weights (`../shared/fixtures/vgg16_2d_golden.safetensors`).
//! Needs the default weights (`make weights`); without them the test says so and passes, except
//! under CI, where it fails.

mod weights_present;

use safetensors::SafeTensors;
use surftex::engine::{CpuEngine, Domain, Engine, LayerSet, Network};
use surftex::weights::Vgg;

const FIXTURE: &str = "../shared/fixtures/vgg16_2d_golden.safetensors";

fn f32s(st: &SafeTensors, name: &str) -> Vec<f32> {
    let t = st.tensor(name).unwrap_or_else(|e| panic!("{name}: {e}"));
    t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

/// NCHW (1×3×H×W) → pixel-major RGB.
fn to_hwc(v: &[f32], hw: usize) -> Vec<f32> {
    let mut out = vec![0.0; hw * 3];
    for c in 0..3 {
        for p in 0..hw {
            out[p * 3 + c] = v[c * hw + p];
        }
    }
    out
}

fn rel(a: &[f32], b: &[f32]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
    let n: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (d / n).sqrt()
}

#[test]
fn dense_vgg16_matches_pytorch_golden_values() {
    let Some(weights) = weights_present::default_weights() else { return };
    let vgg = Vgg::load(&weights).unwrap();
    let bytes = std::fs::read(FIXTURE).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    assert_eq!(net.chosen.len(), 18);
    let mut engine = CpuEngine::new(&net, Domain::Grid { width: 64, height: 64 }).unwrap();
    let style = to_hwc(&f32s(&st, "style_image"), 64 * 64);
    let input = to_hwc(&f32s(&st, "input_image"), 64 * 64);
    let gs = engine.grams(&style).unwrap();
    let gi = engine.grams(&input).unwrap();
    let names = net.chosen_names();
    let mut checked = 0;
    for (k, name) in names.iter().enumerate() {
        let key = format!("gram_style.{name}");
        if st.tensor(&key).is_err() {
            continue;
        }
        let rs = rel(&gs[k].data, &f32s(&st, &key));
        let ri = rel(&gi[k].data, &f32s(&st, &format!("gram_input.{name}")));
        assert!(rs < 1e-4 && ri < 1e-4, "{name}: relative Gram error style {rs:e}, input {ri:e}");
        checked += 1;
    }
    assert_eq!(checked, 10);
    let mut grad = vec![0.0f32; 64 * 64 * 3];
    let loss = engine.loss_grad(&input, &surftex::engine::Objective::style(&gs), &mut grad).unwrap();
    let want = f32s(&st, "loss")[0] as f64;
    assert!(((loss.total - want) / want).abs() < 1e-4, "loss {} vs golden {want}", loss.total);
    let gw = to_hwc(&f32s(&st, "grad_input"), 64 * 64);
    let rg = rel(&grad, &gw);
    assert!(rg < 1e-4, "relative gradient error {rg:e}");
    eprintln!("loss {} (golden {want}), gradient relative error {rg:e}", loss.total);
}
