//! Memory bounded by design: the engine's predicted activation peak is exactly what its buffers
//! hold at most (whatever blocks are kept or recomputed, big buffers kept for reuse included),
//! recomputing lowers it, a run under a tight limit recomputes blocks and writes the same bytes
//! as an unbounded one, and `synth` refuses a run that cannot fit before writing anything,
//! saying how much it needs.

mod engine_util;
mod synth_util;

use engine_util::*;
use std::process::Command;
use surftex::synth::memory;
use surftex::engine::{CpuEngine, Domain, Engine, LayerSet, Network, Objective};

#[test]
fn predicted_activation_peak_is_the_engines_high_water_mark() {
    let tables = random_tables(&[900, 240, 70, 20, 6, 2], 3);
    let vgg = random_vgg([6, 8, 8, 10, 10], 4);
    for layers in [LayerSet::All, LayerSet::Named(vec!["block2_conv1".into(), "block1_pool".into()])] {
        let net = Network::new(&vgg, &layers, "test").unwrap();
        let plans: [&[bool]; 5] = [&[], &[true; 5], &[false, true], &[true, false, true], &[false, false, false, true, true]];
        // Big buffers (kept for reuse until the next big take): by default none at this size;
        // with every buffer over 100 floats big, the kept ones must stay inside the peak too.
        for (plan, big) in plans.iter().flat_map(|p| [(p, None), (p, Some(100))]) {
            let mut engine = CpuEngine::new(&net, Domain::Surface(tables.view())).unwrap();
            engine.set_recompute(plan);
            if let Some(b) = big {
                engine.set_big_buffer_floats(b);
            }
            let n = engine.locations();
            let (x, t) = (random_image(n, 5), random_image(n, 6));
            let targets = engine.grams(&t).unwrap();
            let mut g = vec![0.0f32; n * 3];
            for _ in 0..2 {
                engine.loss_grad(&x, &Objective::style(&targets), &mut g).unwrap();
            }
            let peak = engine.activation_peak_floats();
            assert_eq!(engine.high_water_floats(), peak, "plan {plan:?}, big {big:?}");
            assert!(engine.held_high_water_floats() <= peak, "plan {plan:?}, big {big:?}: {} held > {peak}", engine.held_high_water_floats());
            assert!(engine.peak_bytes() >= peak * 4);
        }
    }
}

#[test]
fn recomputing_blocks_lowers_the_peak_and_fit_peak_meets_a_budget() {
    let tables = random_tables(&[900, 240, 70, 20, 6, 2], 3);
    let vgg = random_vgg([6, 8, 8, 10, 10], 4);
    let net = Network::new(&vgg, &LayerSet::All, "test").unwrap();
    let mut engine = CpuEngine::new(&net, Domain::Surface(tables.view())).unwrap();
    assert_eq!(engine.recompute(), &[false; 5], "small domains keep every block by default");
    let kept = engine.activation_peak_floats();
    engine.set_recompute(&[true]);
    let first = engine.activation_peak_floats();
    engine.set_recompute_threshold(0);
    let all = engine.activation_peak_floats();
    assert!(all <= first && first < kept, "{all} <= {first} < {kept}");
    assert_eq!(engine.recompute(), &[true; 5]);
    // A budget between the extremes: some blocks are recomputed, and the peak is within it.
    let (lo, hi) = (engine.peak_bytes(), {
        engine.set_recompute(&[]);
        engine.peak_bytes()
    });
    let budget = (lo + hi) / 2;
    assert!(engine.fit_peak(budget));
    assert!(engine.peak_bytes() <= budget);
    assert!(engine.recompute().contains(&true) && engine.recompute().contains(&false), "{:?}", engine.recompute());
    assert!(!engine.fit_peak(lo - 1), "below the all-recomputed peak nothing fits");
}

/// `synth` with `--max-memory` just above what the run needs with every block recomputed
/// plans recomputation, and writes the same texture and loss log as without a limit.
#[test]
fn a_run_under_a_tight_limit_recomputes_blocks_and_writes_the_same_bytes() {
    let Some(w) = synth_util::default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let tables = synth_util::precompute_file(&synth_util::teapot(), 128, tmp.path());
    let run = |name: &str, limit: &str| {
        let out = tmp.path().join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_synth"))
            .args([tables.to_str().unwrap(), synth_util::asset("styles/pebbles.jpg").to_str().unwrap()])
            .args(["--weights", w.to_str().unwrap(), "--steps", "3", "--quiet", "--threads", "2", "--out", out.to_str().unwrap()])
            .args(if limit.is_empty() { vec![] } else { vec!["--max-memory", limit] })
            .output()
            .unwrap();
        (o, out)
    };
    // The refusal says what the run needs with every block recomputed.
    let (o, _) = run("probe", "1");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let needs: f64 = err.split("needs about ").nth(1).and_then(|r| r.split(' ').next()).and_then(|v| v.parse().ok()).expect("the estimate");
    let (o, free) = run("free", "");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["recomputed_blocks"], serde_json::json!([]), "no limit: every block kept");
    let (o, tight) = run("tight", &format!("{}", needs + 0.75));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(!j["recomputed_blocks"].as_array().unwrap().is_empty(), "{j}");
    assert!(j["memory_estimate_mb"].as_f64().unwrap() <= needs + 0.75);
    for f in ["texture.png", "loss.csv"] {
        assert_eq!(std::fs::read(free.join(f)).unwrap(), std::fs::read(tight.join(f)).unwrap(), "{f}");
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

/// The teapot's 64² tables (in a temporary directory, kept alive by the first value) and a
/// small random network: what the soft-target tests plan over.
fn teapot_plan_inputs() -> (tempfile::TempDir, Network, [surftex::precompute::Precompute; 1]) {
    let tmp = tempfile::tempdir().unwrap();
    let tables = synth_util::precompute_file(&synth_util::teapot(), 64, tmp.path());
    let pre = surftex::precompute::Precompute::open(&tables).unwrap();
    let net = Network::new(&random_vgg([6, 8, 8, 10, 10], 4), &LayerSet::All, "test").unwrap();
    (tmp, net, [pre])
}

/// Without `--max-memory` synth keeps to a soft target where it can
/// (`memory::plan_default`): a target above the default plan's estimate changes nothing, one
/// between the all-recomputed and the default estimate recomputes blocks and fits it, one
/// below everything falls back to the plan without it.
#[test]
fn the_soft_memory_target_recomputes_blocks_only_where_it_helps() {
    let (_tmp, net, pres) = teapot_plan_inputs();
    let (free, free_plan) = memory::plan(&net, &pres, None).unwrap();
    let (same, same_plan) = memory::plan_default(&net, &pres, None, Some(free.total() + 1)).unwrap();
    assert_eq!((same.total(), &same_plan), (free.total(), &free_plan));
    let (least, _) = memory::plan(&net, &pres, Some(0)).unwrap();
    assert!(least.total() < free.total(), "{} < {}", least.total(), free.total());
    let target = (least.total() + free.total()) / 2;
    let (fit, fit_plan) = memory::plan_default(&net, &pres, None, Some(target)).unwrap();
    assert!(fit.total() <= target && fit_plan[0].contains(&true), "{} <= {target}, {:?}", fit.total(), fit_plan);
    let (back, back_plan) = memory::plan_default(&net, &pres, None, Some(1)).unwrap();
    assert_eq!((back.total(), &back_plan), (free.total(), &free_plan));
}

/// Where the L-BFGS history pushes a run past the soft target even with every block recomputed,
/// `memory::plan_default_fit` keeps the most pairs that fit it (and all of them when the user
/// chose the history, or when nothing would fit).
#[test]
fn the_soft_memory_target_shrinks_the_lbfgs_history_only_as_far_as_needed() {
    use memory::OptimizerState::{Adam, Lbfgs};
    let (_tmp, net, pres) = teapot_plan_inputs();
    let states = |m| [Lbfgs(m)];
    let least = |m| memory::plan_for(&net, &pres, Some(0), &states(m)).unwrap().0.total();
    // Between the all-recomputed estimates with 4 and with 5 pairs: 4 is what fits.
    let target = (least(4) + least(5)) / 2;
    assert!(least(4) < target && target < least(10));
    let (est, plan, kept) = memory::plan_default_fit(&net, &pres, None, Some(target), &states(10), true).unwrap();
    assert_eq!(kept, Some(4));
    assert!(est.total() <= target && plan[0].contains(&true), "{} <= {target}", est.total());
    // The user's history is kept (the plan is plan_default's).
    let (est, plan, kept) = memory::plan_default_fit(&net, &pres, None, Some(target), &states(10), false).unwrap();
    assert_eq!(kept, Some(10));
    assert_eq!((est.total(), plan), {
        let (e, p) = memory::plan_default_for(&net, &pres, None, Some(target), &states(10)).unwrap();
        (e.total(), p)
    });
    // A target that 10 pairs meet shrinks nothing; one below the fewest pairs' falls back.
    let free = memory::plan_for(&net, &pres, None, &states(10)).unwrap().0.total();
    assert_eq!(memory::plan_default_fit(&net, &pres, None, Some(free + 1), &states(10), true).unwrap().2, Some(10));
    let low = least(memory::MIN_FIT_HISTORY) - 1;
    assert_eq!(memory::plan_default_fit(&net, &pres, None, Some(low), &states(10), true).unwrap().2, Some(10));
    // Adam alone has no history to shrink.
    assert_eq!(memory::plan_default_fit(&net, &pres, None, Some(target), &[Adam], true).unwrap().2, None);
}
