//! Memory bounded by design: the engine's predicted activation peak is exactly what its buffers
//! hold at most (both with the first block kept and with it recomputed), and `synth` refuses a
//! run whose estimate exceeds the limit before writing anything, saying how much it needs.

mod engine_util;
mod synth_util;

use engine_util::*;
use std::process::Command;
use surftex::engine::{CpuEngine, Domain, Engine, LayerSet, Network, Objective};

#[test]
fn predicted_activation_peak_is_the_engines_high_water_mark() {
    let tables = random_tables(&[900, 240, 70, 20, 6, 2], 3);
    let vgg = random_vgg([6, 8, 8, 10, 10], 4);
    for layers in [LayerSet::All, LayerSet::Named(vec!["block2_conv1".into(), "block1_pool".into()])] {
        let net = Network::new(&vgg, &layers, "test").unwrap();
        for threshold in [usize::MAX, 0] {
            let mut engine = CpuEngine::new(&net, Domain::Surface(tables.view())).unwrap();
            engine.set_recompute_threshold(threshold);
            let n = engine.locations();
            let (x, t) = (random_image(n, 5), random_image(n, 6));
            let targets = engine.grams(&t).unwrap();
            let mut g = vec![0.0f32; n * 3];
            engine.loss_grad(&x, &Objective::style(&targets), &mut g).unwrap();
            assert_eq!(engine.high_water_floats(), engine.activation_peak_floats(), "threshold {threshold}");
            assert!(engine.peak_bytes() >= engine.activation_peak_floats() * 4);
        }
    }
}

#[test]
fn synth_refuses_a_run_that_cannot_fit() {
    let Some(w) = synth_util::default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let tables = synth_util::precompute_file(&synth_util::teapot(), 64, tmp.path());
    let out = tmp.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_synth"))
        .args([tables.to_str().unwrap(), synth_util::asset("styles/pebbles.jpg").to_str().unwrap()])
        .args(["--weights", w.to_str().unwrap(), "--max-memory", "50", "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("tables.stp") && err.contains("needs about") && err.contains("--max-memory"), "{err}");
    assert!(!out.exists(), "nothing is written");
}
