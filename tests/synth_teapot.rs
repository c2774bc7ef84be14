//! With the default weights, on the teapot at 128² with the pebbles exemplar, 200 steps bring
//! the loss to at most 1/50 of the initial loss. (The suite's biggest test; measured: 1/93.)

mod synth_util;

use surftex::synth::{run, Options};
use synth_util::*;

#[test]
fn teapot_128_pebbles_loss_drops_fifty_fold_in_200_steps() {
    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let tables = precompute_file(&teapot(), 128, tmp.path());
    let mut o = Options::new(tables, asset("styles/pebbles.jpg"), w, tmp.path().join("out"));
    o.steps = 200;
    o.checkpoint_every = 0;
    let r = run(&o).unwrap();
    assert_eq!(r.losses.len(), 200);
    eprintln!(
        "initial loss {:.4e}, final {:.4e} (ratio {:.1}), {:.3} s/step",
        r.initial_loss,
        r.final_loss,
        r.initial_loss / r.final_loss,
        r.seconds_per_step
    );
    assert!(r.final_loss * 50.0 <= r.initial_loss, "loss went from {:e} to {:e} only", r.initial_loss, r.final_loss);
}
