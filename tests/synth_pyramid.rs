//! Coarse-to-fine synthesis: the transfer operator on real tables (a flat grid is ordinary 2×
//! bilinear upsampling; two UV charts never mix), and `synth --scales` as users run it
//! (coarser tables through the cache, byte-identical to precompute's; the same bytes whatever
//! the thread count; a resumed run equals an uninterrupted one). Tiny resolutions, few steps.

mod synth_util;

use glam::{DVec2, DVec3};
use serde_json::Value;
use std::path::Path;
use surftex::mesh::Mesh;
use surftex::precompute::{self, Params, Precompute, TangentRule};
use surftex::synth::checkpoint::Checkpoint;
use surftex::synth::pyramid;
use surftex::synth::transfer::{transfer, Neighbours};
use synth_util::*;

fn tables(mesh: &Mesh, res: u32, dir: &Path) -> Precompute {
    let params = Params { width: res, height: res, levels: 2, tangents: TangentRule::Paper };
    let c = precompute::compute(mesh, &params).unwrap();
    let dest = dir.join(format!("t{res}.stp"));
    precompute::file::write(&dest, "k", "u", &params, &c).unwrap();
    Precompute::open(&dest).unwrap()
}

/// Transfer `rgb` from `coarse` to `fine` with the fallback 9 (never a valid colour).
fn up(coarse: &Precompute, rgb: &[f32], fine: &Precompute) -> Vec<f32> {
    let (cc, fc) = (pyramid::texel_charts(coarse).unwrap(), pyramid::texel_charts(fine).unwrap());
    let n = fine.tables().levels[0].count;
    let nb = Neighbours::of_level0(&fine.tables().levels[0]);
    transfer(&pyramid::layout(coarse, &cc), rgb, &pyramid::layout(fine, &fc), &nb, &vec![9.0; n * 3]).0
}

/// Texel values as a dense W×H×3 image (NaN where unused).
fn dense(pre: &Precompute, rgb: &[f32]) -> Vec<f32> {
    let t = pre.tables();
    let w = t.width as usize;
    let mut img = vec![f32::NAN; w * t.height as usize * 3];
    for (i, p) in t.texel_pixel.iter().enumerate() {
        let o = (p[1] as usize * w + p[0] as usize) * 3;
        img[o..o + 3].copy_from_slice(&rgb[i * 3..i * 3 + 3]);
    }
    img
}

/// PyTorch's `interpolate(scale_factor=2, mode="bilinear", align_corners=False)` of a w×h×3
/// image, written out independently.
fn bilinear_2x(img: &[f32], w: usize, h: usize) -> Vec<f32> {
    let src = |d: usize, n: usize| {
        let s = ((d as f64 + 0.5) / 2.0 - 0.5).max(0.0);
        let i0 = s.floor() as usize;
        (i0, (i0 + 1).min(n - 1), s - i0 as f64)
    };
    let mut out = vec![0.0; 4 * w * h * 3];
    for y in 0..2 * h {
        let (y0, y1, ly) = src(y, h);
        for x in 0..2 * w {
            let (x0, x1, lx) = src(x, w);
            for c in 0..3 {
                let v = |yy: usize, xx: usize| img[(yy * w + xx) * 3 + c] as f64;
                let r = (1.0 - ly) * ((1.0 - lx) * v(y0, x0) + lx * v(y0, x1)) + ly * ((1.0 - lx) * v(y1, x0) + lx * v(y1, x1));
                out[(y * 2 * w + x) * 3 + c] = r as f32;
            }
        }
    }
    out
}

fn quad(p: [DVec3; 4], uv: [DVec2; 4], base: u32) -> ([DVec3; 4], [DVec2; 4], [[u32; 3]; 2]) {
    (p, uv, [[base, base + 1, base + 2], [base, base + 2, base + 3]])
}

fn mesh_of(quads: &[([DVec3; 4], [DVec2; 4], [[u32; 3]; 2])]) -> Mesh {
    let mut m = Mesh { positions: vec![], triangles: vec![], uvs: vec![], uv_triangles: vec![] };
    for (p, uv, t) in quads {
        m.positions.extend_from_slice(p);
        m.uvs.extend_from_slice(uv);
        m.triangles.extend_from_slice(t);
        m.uv_triangles.extend_from_slice(t);
    }
    m
}

#[test]
fn transfer_on_a_flat_grid_is_bilinear_2x_upsampling() {
    let d = |x, y| DVec3::new(x, y, 0.0);
    let u = |x, y| DVec2::new(x, y);
    let m = mesh_of(&[quad([d(0., 0.), d(1., 0.), d(1., 1.), d(0., 1.)], [u(0., 0.), u(1., 0.), u(1., 1.), u(0., 1.)], 0)]);
    let tmp = tempfile::tempdir().unwrap();
    let (coarse, fine) = (tables(&m, 8, tmp.path()), tables(&m, 16, tmp.path()));
    assert_eq!((coarse.tables().levels[0].count, fine.tables().levels[0].count), (64, 256), "a full grid");
    let rgb: Vec<f32> = (0..64 * 3).map(|i| (i as f32 * 0.618).fract() * 0.9 + 0.05).collect();
    let got = dense(&fine, &up(&coarse, &rgb, &fine));
    let want = bilinear_2x(&dense(&coarse, &rgb), 8, 8);
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!((g - w).abs() < 1e-6, "pixel {} channel {}: {g} vs {w}", i / 3, i % 3);
    }
}

#[test]
fn transfer_never_mixes_two_charts() {
    // Two 1×2 quads sharing the 3D edge x = 1; in the atlas A is [0,½]×[0,1] and B, rotated by
    // 180°, [½,1]×[0,1]: the atlas puts A's edge x = 1 beside B's far edge x = 2.
    let d = |x, y| DVec3::new(x, y, 0.0);
    let u = |x, y| DVec2::new(x, y);
    let a = quad([d(0., 0.), d(1., 0.), d(1., 2.), d(0., 2.)], [u(0., 0.), u(0.5, 0.), u(0.5, 1.), u(0., 1.)], 0);
    let b = quad([d(1., 0.), d(2., 0.), d(2., 2.), d(1., 2.)], [u(1., 1.), u(0.5, 1.), u(0.5, 0.), u(1., 0.)], 4);
    let m = mesh_of(&[a, b]);
    let tmp = tempfile::tempdir().unwrap();
    let (coarse, fine) = (tables(&m, 8, tmp.path()), tables(&m, 16, tmp.path()));
    let (cc, fc) = (pyramid::texel_charts(&coarse).unwrap(), pyramid::texel_charts(&fine).unwrap());
    let charts: std::collections::BTreeSet<u32> = cc.iter().copied().collect();
    assert_eq!(charts.len(), 2, "two charts: {charts:?}");
    let value = |chart: u32| if chart == cc[0] { 0.25f32 } else { 0.75 };
    let rgb: Vec<f32> = cc.iter().flat_map(|&c| [value(c); 3]).collect();
    let out = up(&coarse, &rgb, &fine);
    let mut per_chart = [0usize; 2];
    for (t, &c) in fc.iter().enumerate() {
        for k in 0..3 {
            assert!((out[t * 3 + k] - value(c)).abs() < 1e-6, "texel {t} of chart {c}: {} mixes charts", out[t * 3 + k]);
        }
        per_chart[(c != cc[0]) as usize] += 1;
    }
    // Both charts have texels beside the atlas seam u = ½ (fine columns 7 and 8).
    let px = fine.tables().texel_pixel;
    assert!(fc.iter().zip(px).any(|(&c, p)| c == cc[0] && p[0] == 7) && fc.iter().zip(px).any(|(&c, p)| c != cc[0] && p[0] == 8));
    assert!(per_chart[0] > 0 && per_chart[1] > 0);
}

// ---- the binary -------------------------------------------------------------------------

fn synth(tables: &Path, w: &Path, out: &Path, steps: &str, threads: &str, extra: &[&str]) -> (Value, String) {
    let style = asset("styles/pebbles.jpg");
    let mut a = vec![
        tables.to_str().unwrap(), style.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--scales", "32,64", "--steps", steps,
        "--threads", threads, "--out", out.to_str().unwrap(), "--checkpoint-every", "0",
    ];
    a.extend_from_slice(extra);
    run(env!("CARGO_BIN_EXE_synth"), &a)
}

fn same_files(a: &Path, b: &Path) {
    for f in ["texture.png", "loss.csv"] {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
    // The checkpoint's metadata is a hash map (its order varies between processes): compare
    // what it holds.
    let ck = |d: &Path| Checkpoint::read(&d.join("checkpoint.safetensors")).unwrap();
    let (ca, cb) = (ck(a), ck(b));
    assert_eq!(ca.scale, 1);
    assert_eq!(ca, cb, "checkpoints differ");
}

#[test]
fn scales_run_is_cached_deterministic_and_resumable() {
    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let t64 = cached_tables(&cache);

    // The first run computes the 32² tables into the cache, saying so; they are exactly what
    // `precompute --resolution 32` makes of the same unwrap.
    let a = tmp.path().join("a");
    let (ja, err) = synth(&t64, &w, &a, "3,3", "1", &[]);
    assert!(err.contains("computing the 32x32 tables"), "{err}");
    assert_eq!((ja["steps"].as_u64(), ja["scales"].clone()), (Some(6), serde_json::json!([32, 64])));
    let per: Vec<(u64, u64)> = ja["per_scale"].as_array().unwrap().iter().map(|t| (t["resolution"].as_u64().unwrap(), t["steps"].as_u64().unwrap())).collect();
    assert_eq!(per, [(32, 3), (64, 3)]);
    let obj = std::fs::read_dir(cache.join("unwrap")).unwrap().flatten().find(|e| e.path().is_dir()).unwrap().path();
    let obj = std::fs::read_dir(&obj).unwrap().flatten().map(|e| e.path()).find(|p| p.extension().is_some_and(|x| x == "obj")).unwrap();
    let other = tmp.path().join("other");
    let (p32, _) = run(env!("CARGO_BIN_EXE_precompute"), &[obj.to_str().unwrap(), "--resolution", "32", "--levels", "6", "--cache-dir", other.to_str().unwrap()]);
    let mine = cache.join("precompute").join(p32["key"].as_str().unwrap()).join("tables.stp");
    assert_eq!(std::fs::read(&mine).unwrap(), std::fs::read(p32["path"].as_str().unwrap()).unwrap());
    let csv = std::fs::read_to_string(a.join("loss.csv")).unwrap();
    let scales: Vec<&str> = csv.lines().skip(1).map(|l| l.rsplit(',').next().unwrap()).collect();
    assert_eq!(csv.lines().next(), Some("step,loss,scale"));
    assert_eq!(scales, ["32", "32", "32", "64", "64", "64"]);
    assert_eq!(image::open(a.join("texture.png")).unwrap().width(), 64);

    // Two threads: the same bytes (and the cached 32² tables are reused, silently).
    let b = tmp.path().join("b");
    let (_, err) = synth(&t64, &w, &b, "3,3", "2", &[]);
    assert!(!err.contains("computing"), "{err}");
    same_files(&a, &b);

    // Stopped after the first step of the finest scale, then resumed: the same bytes. The
    // checkpoint records the scale, so the resumed run neither redoes scale 1 nor transfers.
    let c = tmp.path().join("c");
    let (jc, _) = synth(&t64, &w, &c, "3,1", "2", &[]);
    assert_eq!(jc["steps"], 4);
    let (jc, _) = synth(&t64, &w, &c, "3,3", "2", &["--resume"]);
    assert_eq!(jc["steps_run"], 2);
    // The resumed run lists only the scale it ran, with the steps it ran there.
    assert_eq!(jc["per_scale"].as_array().map(|a| (a.len(), a[0]["resolution"].clone(), a[0]["steps"].clone())), Some((1, 64.into(), 2.into())));
    same_files(&a, &c);

    // Other scales are another run: refused.
    refused(&t64, &w, &["--scales", "16,64", "--steps", "3,4", "--resume", "--quiet", "--out", c.to_str().unwrap()]);

    // --style-texel-size resamples the exemplar from each scale's texel size: one exemplar
    // pixel per 1e-6 mesh units shrinks it below what five poolings need, at every scale; and
    // it replaces --style-scale, so the two together are refused.
    let f = tmp.path().join("f");
    let pyramid = |extra: &[&str]| refused(&t64, &w, &[&["--pyramid", "--quiet", "--out", f.to_str().unwrap()], extra].concat());
    let err = pyramid(&["--style-texel-size", "1e-6"]);
    assert!(err.contains("pebbles.jpg") && err.contains("style image is"), "{err}");
    pyramid(&["--style-texel-size", "0.01", "--style-scale", "2"]);
}

/// The finest scale's milestones (pyramid.rs): counted in its own steps, the coarser scale
/// untouched; absolute step counts, so a run whose last scale grows on `--resume` across a
/// milestone gives the bytes of an uninterrupted one; other milestones are another run.
#[test]
fn finest_scale_milestones_are_resumable_across_a_grown_last_scale() {
    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let t64 = cached_tables(&cache);
    let rows = |d: &Path| -> Vec<String> { std::fs::read_to_string(d.join("loss.csv")).unwrap().lines().skip(1).map(String::from).collect() };

    // Full rate throughout against halvings after the finest scale's steps 1 and 3: the same
    // coarse scale and the finest scale's first two losses (steps 0 and 1 both run at the full
    // rate; a row is the loss the step started from), then different losses.
    let full = tmp.path().join("full");
    synth(&t64, &w, &full, "3,5", "1", &["--milestones", "", "--optimizer", "adam"]);
    let a = tmp.path().join("a");
    synth(&t64, &w, &a, "3,5", "1", &["--milestones", "1,3", "--optimizer", "adam"]);
    let (rf, ra) = (rows(&full), rows(&a));
    assert_eq!(rf[..5], ra[..5]);
    assert_ne!(rf[5..], ra[5..]);

    // The default milestones in a multi-scale run are pyramid::FINEST_MILESTONES (100): at
    // these few steps no milestone is reached, so Adam at the finest scale gives the
    // full-rate run's bytes. (The milestones are Adam's: the default finest scale runs L-BFGS,
    // tests/synth_lbfgs.rs.)
    let d = tmp.path().join("d");
    synth(&t64, &w, &d, "3,5", "1", &["--optimizer", "adam"]);
    assert_eq!(rows(&d), rf);

    // Stopped two steps into the finest scale (past its first milestone), then resumed with
    // the last scale grown from 2 to 5 steps (across its second milestone): the same bytes.
    let c = tmp.path().join("c");
    synth(&t64, &w, &c, "3,2", "2", &["--milestones", "1,3", "--optimizer", "adam"]);
    let (jc, _) = synth(&t64, &w, &c, "3,5", "2", &["--milestones", "1,3", "--optimizer", "adam", "--resume"]);
    assert_eq!(jc["steps_run"], 3);
    same_files(&a, &c);

    // Other milestones are another run: refused, with one line and exit status 2.
    refused(&t64, &w, &["--scales", "32,64", "--steps", "3,6", "--milestones", "2,3", "--optimizer", "adam", "--resume", "--quiet", "--out", c.to_str().unwrap()]);
}

/// The `--pyramid` preset's steps (pyramid::preset_steps): 150,40,130 wherever the plan stays
/// within pyramid::PRESET_WORK texel-steps (every 512² table, whatever its utilization), the
/// finest scale cut to what the cap leaves past it, never below pyramid::PRESET_MIN_FINEST.
/// Texel counts: the bunny's unwrap (format 4) at 512², 1024², 2048².
#[test]
fn pyramid_preset_cuts_the_finest_scale_to_the_work_cap() {
    use pyramid::{preset_steps, Plan, PRESET_MIN_FINEST, PRESET_STEPS, PRESET_WORK};
    let work = |r: u32, n: usize, s: &[usize]| {
        let share = |x: u32| (x as f64 / r as f64).powi(2);
        n as f64 * (s[0] as f64 * share(r / 4) + s[1] as f64 * share(r / 2) + s[2] as f64)
    };
    // 512²: today's preset exactly, up to a fully used 512² grid.
    assert_eq!(preset_steps(512, 185_511), PRESET_STEPS.to_vec());
    assert_eq!(preset_steps(512, 512 * 512), PRESET_STEPS.to_vec());
    assert_eq!(Plan::preset(512, 185_511, None).steps, vec![150, 40, 130]);
    // The bunny at 1024²: 150,40,60 (docs/synth.md, "Coarse to fine": ~13 min on 2 Zen 3 cores).
    assert_eq!(preset_steps(1024, 718_734), vec![150, 40, 60]);
    assert!(work(1024, 718_734, &[150, 40, 60]) <= PRESET_WORK && work(1024, 718_734, &[150, 40, 61]) > PRESET_WORK);
    // A 1024² table half as full: more finest steps, the same work cap (the same time).
    let half = preset_steps(1024, 1024 * 1024 / 2);
    assert!(half[2] > 60 && half[2] < 130, "{half:?}");
    assert!(work(1024, 1024 * 1024 / 2, &half) <= PRESET_WORK);
    assert!(work(1024, 1024 * 1024 / 2, &[150, 40, half[2] + 1]) > PRESET_WORK);
    // 2048²: the cap would leave about one finest step; the floor keeps the 1024² count.
    assert_eq!(preset_steps(2048, 2_827_070), vec![150, 40, PRESET_MIN_FINEST]);
    // The finest steps never grow with the texel count, and only the finest scale is cut.
    let mut last = usize::MAX;
    for n in (0..=40).map(|i| 100_000 + i * 100_000) {
        let s = preset_steps(1024, n);
        assert_eq!(s[..2], PRESET_STEPS[..2]);
        assert!(s[2] <= last && (PRESET_MIN_FINEST..=PRESET_STEPS[2]).contains(&s[2]), "{n}: {s:?}");
        last = s[2];
    }
    // Explicit --pyramid --steps are kept as given.
    assert_eq!(Plan::preset(1024, 718_734, Some(&[150, 40, 130])).steps, vec![150, 40, 130]);
}
