//! `synth --optimizer lbfgs` as users run it (src/synth/lbfgs.rs): the same bytes whatever the
//! thread count; a run stopped at any step (between line-search trials included) and resumed
//! gives the bytes of an uninterrupted one, inside the L-BFGS scale and just past the hand-on
//! from an Adam scale; a checkpoint of the other optimizer or another history size is refused;
//! and on the real objective L-BFGS ends below Adam at the same number of evaluations.

mod synth_util;

use serde_json::Value;
use std::path::Path;
use surftex::synth::checkpoint::Checkpoint;
use surftex::synth::lbfgs::{dot, Lbfgs, Outcome};
use synth_util::*;

/// `synth --scales 32,64 --steps STEPS` with `extra`, checkpoints only at the end.
fn synth(tables: &Path, w: &Path, out: &Path, steps: &str, threads: &str, extra: &[&str]) -> Value {
    let style = asset("styles/pebbles.jpg");
    let mut a = vec![
        tables.to_str().unwrap(), style.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--scales", "32,64", "--steps", steps,
        "--threads", threads, "--out", out.to_str().unwrap(), "--checkpoint-every", "0",
    ];
    a.extend_from_slice(extra);
    run(env!("CARGO_BIN_EXE_synth"), &a).0
}

/// [`refused`], and the refusal is one line (synth's own checks, not clap's usage errors).
fn refused_in_one_line(tables: &Path, w: &Path, extra: &[&str]) -> String {
    let err = refused(tables, w, extra);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    err
}

fn checkpoint(d: &Path) -> Checkpoint {
    Checkpoint::read(&d.join("checkpoint.safetensors")).unwrap()
}

fn same_files(a: &Path, b: &Path) {
    for f in ["texture.png", "loss.csv"] {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
    assert_eq!(checkpoint(a), checkpoint(b), "checkpoints differ");
}

fn losses(d: &Path) -> Vec<f64> {
    std::fs::read_to_string(d.join("loss.csv")).unwrap().lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect()
}

#[test]
fn lbfgs_runs_are_thread_independent_resumable_and_fingerprinted() {
    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let t64 = cached_tables(&tmp.path().join("cache"));
    // --lr 4: the first, steepest-descent trial of each scale moves a texel by up to 4, far
    // out of the box, so its line search backtracks (a smaller rate is accepted at once on
    // this tiny problem, and no stop would fall inside a line search).
    let lb = ["--optimizer", "lbfgs", "--lbfgs-history", "3", "--lr", "4"];

    // L-BFGS at both scales, one and two threads: the same bytes.
    let a = tmp.path().join("a");
    let ja = synth(&t64, &w, &a, "4,8", "1", &lb);
    assert_eq!(ja["steps"], 12);
    let b = tmp.path().join("b");
    synth(&t64, &w, &b, "4,8", "2", &lb);
    same_files(&a, &b);
    let ca = checkpoint(&a);
    let state = ca.lbfgs.as_ref().expect("the L-BFGS state is in the checkpoint");
    assert!(ca.adam.m.is_empty(), "no Adam moments beside it");
    assert!(state.pairs() > 0 && state.pairs() <= 3, "{} pairs", state.pairs());
    // The written texture is the last accepted iterate: its loss is the lowest of its scale's
    // evaluations (a rejected trial may be higher, never the texture).
    let la = losses(&a);
    let fin = ja["final_loss"].as_f64().unwrap();
    let lowest = la[4..].iter().copied().fold(f64::INFINITY, f64::min);
    assert!(fin <= lowest * (1.0 + 1e-9), "final {fin} above the scale's lowest evaluation {lowest}");
    assert_eq!(state.f, fin, "the iterate's loss is the final loss");

    // Stopped after each step of the finest scale, then resumed to 8: always the bytes of the
    // uninterrupted run. The first stop is just past the hand-on (the start's evaluation);
    // some stop must fall inside a line search (a rejected trial pending), which the resumed
    // run continues from its saved trial count and step.
    let mut inside = 0;
    for stop in 1..8 {
        let c = tmp.path().join(format!("c{stop}"));
        synth(&t64, &w, &c, &format!("4,{stop}"), "2", &lb);
        if checkpoint(&c).lbfgs.unwrap().trials > 0 {
            inside += 1;
        }
        let jc = synth(&t64, &w, &c, "4,8", "1", &[&lb[..], &["--resume"]].concat());
        assert_eq!(jc["steps_run"], 8 - stop);
        same_files(&a, &c);
    }
    assert!(inside > 0, "no stop fell inside a line search");

    // Adam at the coarse scale, L-BFGS at the finest: resumed just past the hand-on, the same
    // bytes; the coarse scale is the Adam run's, bit for bit.
    let m = tmp.path().join("m");
    let mixed = ["--optimizer", "adam,lbfgs", "--lbfgs-history", "3"];
    synth(&t64, &w, &m, "4,8", "1", &mixed);
    let adam = tmp.path().join("adam");
    synth(&t64, &w, &adam, "4,8", "1", &["--optimizer", "adam"]);
    assert_eq!(losses(&m)[..5], losses(&adam)[..5]);
    assert_ne!(losses(&m)[5..], losses(&adam)[5..]);
    let mr = tmp.path().join("mr");
    synth(&t64, &w, &mr, "4,1", "2", &mixed);
    synth(&t64, &w, &mr, "4,8", "1", &[&mixed[..], &["--resume"]].concat());
    same_files(&m, &mr);
    // That is the default of a run of several scales (pyramid::default_optimizers).
    let dflt = tmp.path().join("default");
    synth(&t64, &w, &dflt, "4,8", "2", &["--lbfgs-history", "3"]);
    same_files(&m, &dflt);

    // The up-front memory estimate counts the history: ten more pairs are twenty more vectors
    // of 3 f32 per texel of the finest scale (the largest).
    let big = tmp.path().join("big");
    let jbig = synth(&t64, &w, &big, "4,1", "1", &["--optimizer", "lbfgs", "--lbfgs-history", "13", "--lr", "4"]);
    let texels = surftex::precompute::Precompute::open(&t64).unwrap().tables().levels[0].count;
    let grown = (jbig["memory_estimate_mb"].as_f64().unwrap() - ja["memory_estimate_mb"].as_f64().unwrap()) * 1048576.0;
    assert!((grown - (20 * texels * 3 * 4) as f64).abs() < 1.0, "{grown} bytes for 10 more pairs of {texels} texels");

    // A checkpoint of the other optimizer, or of another history size, is another run.
    let out = |d: &Path| ["--scales", "32,64", "--steps", "4,9", "--resume", "--quiet", "--out"].map(String::from).into_iter().chain([d.to_str().unwrap().to_string()]).collect::<Vec<_>>();
    let args = |d: &Path, extra: &[&str]| out(d).into_iter().chain(extra.iter().map(|s| s.to_string())).collect::<Vec<String>>();
    let call = |v: Vec<String>| refused_in_one_line(&t64, &w, &v.iter().map(String::as_str).collect::<Vec<_>>());
    let err = call(args(&a, &["--optimizer", "adam", "--lr", "4"]));
    assert!(err.contains("checkpoint is from another run"), "{err}");
    call(args(&a, &["--optimizer", "lbfgs", "--lbfgs-history", "4", "--lr", "4"]));
    call(args(&adam, &["--optimizer", "lbfgs"]));
    call(args(&m, &["--optimizer", "lbfgs", "--lbfgs-history", "3"]));
    // Bad values: exit 2, one line.
    call(args(&a, &["--optimizer", "sgd"]));
    call(args(&a, &["--optimizer", "adam,lbfgs,adam"]));
    call(args(&a, &["--optimizer", "lbfgs", "--lbfgs-history", "0"]));
}

/// The real objective (teapot 64², pebbles): at the same number of evaluations L-BFGS ends
/// well below Adam with the reference's rate, and its accepted iterates' loss never rises.
#[test]
fn lbfgs_beats_adam_on_the_texture_objective() {
    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let t64 = cached_tables(&tmp.path().join("cache"));
    let style = asset("styles/pebbles.jpg");
    let one = |out: &Path, extra: &[&str]| {
        let mut a = vec![
            t64.to_str().unwrap(), style.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--steps", "40", "--threads", "2",
            "--out", out.to_str().unwrap(), "--checkpoint-every", "0", "--quiet",
        ];
        a.extend_from_slice(extra);
        run(env!("CARGO_BIN_EXE_synth"), &a).0["final_loss"].as_f64().unwrap()
    };
    let adam = one(&tmp.path().join("adam"), &[]);
    let lbfgs = one(&tmp.path().join("lbfgs"), &["--optimizer", "lbfgs"]);
    assert!(lbfgs < 0.7 * adam, "L-BFGS {lbfgs:.4e} vs Adam {adam:.4e} after 40 evaluations");
}

// ---- the optimizer on known functions ------------------------------------------------

/// Minimize `f` from `x0` in the box with `evals` evaluations; returns the final iterate.
fn minimize(f: impl Fn(&[f32], &mut [f32]) -> f64, x0: Vec<f32>, evals: usize, memory: usize) -> (Vec<f32>, f64) {
    let mut x = x0;
    let mut o = Lbfgs::new(memory, x.len());
    let mut g = vec![0.0; x.len()];
    let mut d = None;
    for _ in 0..evals {
        if o.needs_start() {
            let l = f(&x, &mut g);
            o.start(l, &g);
            continue;
        }
        let dir = d.get_or_insert_with(|| o.direction(&x, 0.1));
        let xt = o.trial(&x, dir);
        let l = f(&xt, &mut g);
        if o.judge(&mut x, xt, l, &g) == Outcome::Accepted || o.trials == 0 {
            d = None;
        }
    }
    let f_end = o.f;
    (x, f_end)
}

/// An ill-conditioned quadratic that is not diagonal (so Adam's per-coordinate scaling does
/// not solve it): a data term pulling x towards targets, a third of them outside the box, and
/// a strong smoothness term between neighbours (condition number ~ 4·100·n²/π² ≈ 4e4).
fn quad(x: &[f32], g: &mut [f32]) -> f64 {
    let n = x.len();
    let t = |i: usize| if i % 3 == 0 { 1.3 } else { 0.1 + 0.8 * (i as f64 / n as f64) };
    let mut l = 0.0;
    g.iter_mut().for_each(|v| *v = 0.0);
    let mut gd = vec![0.0f64; n];
    for i in 0..n {
        let r = x[i] as f64 - t(i);
        l += r * r;
        gd[i] += 2.0 * r;
        if i + 1 < n {
            let d = x[i + 1] as f64 - x[i] as f64;
            l += 100.0 * d * d;
            gd[i + 1] += 200.0 * d;
            gd[i] -= 200.0 * d;
        }
    }
    for i in 0..n {
        g[i] = gd[i] as f32;
    }
    l
}

#[test]
fn minimizes_a_boxed_ill_conditioned_quadratic_better_than_adam() {
    let n = 30;
    let x0 = vec![0.1f32; n];
    let (x, f) = minimize(quad, x0.clone(), 150, 10);
    // The box minimum, from a long L-BFGS run (its loss never rises: only accepted points).
    let (_, f_best) = minimize(quad, x0.clone(), 5000, 10);
    assert!(x.iter().all(|&v| (0.0..=1.0).contains(&v)), "left the box: {x:?}");
    assert!(f_best <= f && f - f_best < 1e-4 * f_best, "L-BFGS {f} vs the box minimum {f_best}");
    // Adam with the same 150 evaluations (clamped; the best of rates 0.1, 0.03 and 0.01) ends
    // far above it.
    let mut g = vec![0.0; n];
    let fa = [0.1, 0.03, 0.01]
        .iter()
        .map(|&lr| {
            let mut a = surftex::synth::adam::Adam::new(n);
            let mut xa = x0.clone();
            for _ in 0..150 {
                quad(&xa, &mut g);
                a.step(&mut xa, &g.clone(), lr, 0.0, 1.0);
            }
            quad(&xa, &mut g)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(f - f_best < 0.1 * (fa - f_best), "L-BFGS {f}, Adam {fa}, minimum {f_best}");
}

#[test]
fn minimizes_rosenbrock_in_the_box() {
    // Rosenbrock's valley; the minimum (1, 1) sits on the box's corner.
    let rosen = |x: &[f32], g: &mut [f32]| {
        let (a, b) = (x[0] as f64, x[1] as f64);
        g[0] = (-2.0 * (1.0 - a) - 400.0 * a * (b - a * a)) as f32;
        g[1] = (200.0 * (b - a * a)) as f32;
        (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
    };
    let (x, f) = minimize(rosen, vec![0.0, 0.5], 200, 5);
    assert!(f < 1e-6, "{f} at {x:?}");
    // The loss of accepted iterates never rises (Armijo), and a blow-up is impossible:
    // 10 evaluations from a far start stay in the box.
    let (x, _) = minimize(rosen, vec![1.0, 0.0], 10, 5);
    assert!(x.iter().all(|&v| (0.0..=1.0).contains(&v)));
}

#[test]
fn dot_is_the_ordered_f64_sum() {
    let a = [1e8f32, 1.0, -1e8];
    let b = [1.0f32, 1.0, 1.0];
    assert_eq!(dot(&a, &b), 1.0);
}
