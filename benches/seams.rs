//! `make bench-seams` (issue 11), one run, every figure beside its baseline:
//!
//! 1. **Seam ratio** (`surftex::measure::seam`, docs/measures.md) on meshes with many charts at
//!    `SEAMS_RES`² (default 256): synthesis with the old border rule (clamped border texels, no
//!    gutter: `BorderRule::Clamp`, format 2's placement) and with the new one (continued border
//!    texels + gutter), same exemplar, seed and steps; beside them the ratio of a 2D texture of
//!    the same exemplar laid straight on the same atlas (tiled at one exemplar pixel per texel,
//!    the scale synthesis reproduces). Level 0 and mip level 1. Below each mesh, where the new
//!    rule's seam step comes from ([`breakdown`]): by the texel footprint of the faces read and
//!    by the edge's dihedral angle.
//! 2. **Dot measure** (`surftex::measure::dots`) of the dots exemplar synthesized on closed
//!    curved meshes (`DOTS_MESHES`, default spot,cheburashka) and on a flat isometric grid (a
//!    unit square, UV = xy) through the same chain, at `DOTS_RES`² (default 128),
//!    style scale `DOTS_STYLE_SCALE` (default 0.5), `DOTS_STEPS` steps (default 500): median aspect ratio and
//!    radius spread, each mesh's aspect minus the flat grid's. `DOTS_KEEP=DIR` keeps each
//!    texture and the measure's mask (`dots::mask`) there. Why these defaults: at 256², style
//!    scale 1 (dots 34 texels across) and 150 steps the textures held worms, not dots; at 128²,
//!    scale 0.5, 500 steps mostly round dots (docs/measures.md), 12 minutes for the three
//!    meshes on the shared 2-core machine.
//! 3. **Precompute time** on bunny at `PRECOMPUTE_RES`² (default 1024, 6 levels): the old rule
//!    and the new one, alternating, best of `PRECOMPUTE_REPS` (default 3) each, wall and CPU
//!    seconds (CPU time is the steadier figure on a shared machine), as ratios.
//!
//! `SEAMS_PARTS` (default `seams,dots,precompute`) picks the parts to run.
//!
//! Environment: `SEAMS_MESHES` (comma-separated names under assets/meshes, default
//! spot,stanford-bunny,fandisk,rocker-arm), `SEAMS_STYLE` (default pebbles.jpg),
//! `SEAMS_TANGENTS` (the seam part's `--tangents` rule, default the product's: smooth),
//! `SEAMS_BASE` (`border`, default: the old column is the old border rule on the same tables;
//! `stop11`: it is the previous stop's product, the unwrap of format 3 rebuilt in memory with
//! paper tangents and the new border rule), `SEAMS_OLD` (0: skip the old column's synthesis, its
//! columns print NaN), `SEAMS_STEPS` (default 100), `ASSETS`, `CACHE`, `WEIGHTS`.
//! Unwraps come from (and go to) the cache; everything else is computed in a temp dir.

use std::path::{Path, PathBuf};
use std::time::Instant;
use surftex::measure::{dots, seam};
use surftex::mesh::Mesh;
use surftex::precompute::{self, file, texels::BorderRule, Params, Precompute, TangentRule};
use surftex::synth::{self, image_io::Rgb};
use surftex::unwrap::{self, UnwrapOptions};

/// CPU seconds (user + system, all threads) of this process so far.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn env(name: &str, default: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| default.to_string())
}

fn unwrapped(assets: &Path, cache: &Path, name: &str, res: u32) -> Mesh {
    let input = assets.join("meshes").join(format!("{name}.obj"));
    let o = unwrap::run(&unwrap::Options { input: input.clone(), unwrap: UnwrapOptions { resolution: res, ..Default::default() }, cache_root: cache.to_path_buf() }).expect("unwrap");
    surftex::mesh::load(&o.entry.obj).expect("load unwrapped mesh")
}

/// The unwrap before format 4 (charts not cut by scale, one-face charts as xatlas laid them),
/// in memory: the `SEAMS_BASE=stop11` baseline.
fn unwrapped_before(assets: &Path, name: &str, res: u32) -> Mesh {
    use surftex::unwrap::atlas;
    let (mesh, _) = surftex::mesh::load_with_report(&assets.join("meshes").join(format!("{name}.obj"))).expect("load mesh");
    let xc = atlas::xatlas_charts(&mesh).expect("xatlas");
    let p = atlas::pack_charts_with(&mesh, &xc, atlas::PackParams { resolution: res, padding: UnwrapOptions::default().padding }, f64::INFINITY).expect("pack");
    // Through the OBJ writer and loader, as the unwrap entry's mesh is.
    let mut out = mesh.clone();
    out.uvs = p.uvs;
    out.uv_triangles = p.uv_triangles;
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("mesh.obj");
    surftex::mesh::export::write_obj(&obj, &out).expect("write obj");
    surftex::mesh::load(&obj).expect("load unwrapped mesh")
}

fn tables(mesh: &Mesh, res: u32, rule: BorderRule, dest: &Path) -> PathBuf {
    tables_with(mesh, res, rule, TangentRule::Paper, dest)
}

fn tables_with(mesh: &Mesh, res: u32, rule: BorderRule, tangents: TangentRule, dest: &Path) -> PathBuf {
    let params = Params { width: res, height: res, levels: 6, tangents };
    let c = precompute::compute_with(mesh, &params, rule).expect("precompute");
    file::write(dest, "bench", "bench", &params, &c).expect("write tables")
}

struct Synth {
    seam: seam::SeamMeasure,
    /// The measure's spots (surface placement), for the breakdown.
    spots: Vec<seam::Spot>,
    /// The first version of the measure (samples 0.75 px along each face's UV normal).
    uv_offset: seam::SeamMeasure,
    mip1: seam::SeamMeasure,
    seconds: f64,
}

fn synthesize(pre: &Path, style: &Path, weights: &Path, steps: usize, out: &Path) -> Synth {
    let mut o = synth::Options::new(pre.to_path_buf(), style.to_path_buf(), weights.to_path_buf(), out.to_path_buf());
    o.steps = steps;
    o.milestones = vec![steps * 2 / 5, steps * 4 / 5];
    o.checkpoint_every = 0;
    let r = synth::run(&o).expect("synth");
    let (mesh, img, _) = surftex::measure::load_textured(out).expect("read output");
    let links = mesh.topology().links;
    let spots = seam::spots(&mesh, &links, &img, seam::Placement::Surface);
    Synth { seam: seam::SeamMeasure::of(&spots), spots, uv_offset: seam::measure_with(&mesh, &links, &img, seam::Placement::UvOffset), mip1: seam::measure(&mesh, &links, &seam::mip(&img)), seconds: r.seconds }
}

/// Where the seam step of a texture comes from: for each kind of seam spot, its share of the
/// seam spots and its mean step over the mean step of *all* interior spots (so a kind with
/// ratio 1 adds nothing; the shares weight the kinds into the overall ratio). Kinds: the texel
/// footprint of the faces read (a UV map compressed fourfold or more there: a bilinear read
/// mixes texels ≥ 4 s apart, which no placement of border texels can make continuous) and the
/// dihedral angle of the edge (sharp creases), and the ratio with the compressed spots of both
/// kinds left out.
fn breakdown(spots: &[seam::Spot]) -> Vec<(&'static str, f64, f64)> {
    let inner = seam::SeamMeasure::of(spots).interior_step;
    let seams = spots.iter().filter(|s| s.seam).count() as f64;
    let kind = |label: &'static str, keep: &dyn Fn(&seam::Spot) -> bool| {
        let (sum, n) = spots.iter().filter(|s| s.seam && keep(s)).fold((0.0, 0usize), |a, s| (a.0 + s.step, a.1 + 1));
        (label, n as f64 / seams, sum / n as f64 / inner)
    };
    let compressed = |s: &seam::Spot| s.footprint >= 4.0;
    let mut v = vec![
        kind("footprint<4s", &|s| !compressed(s)),
        kind("footprint>=4s", &compressed),
        kind("dihedral<30", &|s| s.dihedral < 30.0),
        kind("dihedral>=30", &|s| s.dihedral >= 30.0),
    ];
    let kept: Vec<seam::Spot> = spots.iter().filter(|s| !compressed(s)).copied().collect();
    v.push(("ratio without footprint>=4s spots", kept.iter().filter(|s| s.seam).count() as f64 / seams, seam::SeamMeasure::of(&kept).ratio));
    v
}

/// A dots synthesis (no seam measures): the output directory and the synthesis seconds.
fn synthesize_dots(pre: &Path, style: &Path, weights: &Path, steps: usize, scale: f64, out: &Path) -> (PathBuf, f64) {
    let mut o = synth::Options::new(pre.to_path_buf(), style.to_path_buf(), weights.to_path_buf(), out.to_path_buf());
    o.steps = steps;
    o.milestones = vec![steps * 2 / 5, steps * 4 / 5];
    o.checkpoint_every = 0;
    o.style_scale = scale;
    let r = synth::run(&o).expect("synth");
    (out.to_path_buf(), r.seconds)
}

/// The exemplar tiled over a W×H atlas at one exemplar pixel per texel.
fn laid_on_atlas(style: &Path, w: usize, h: usize) -> Rgb {
    let s = synth::image_io::load_style(style, 1.0).expect("style");
    let data = (0..w * h)
        .flat_map(|i| {
            let (x, y) = ((i % w) % s.width, (i / w) % s.height);
            let j = (y * s.width + x) * 3;
            [s.data[j], s.data[j + 1], s.data[j + 2]]
        })
        .collect();
    seam::quantized(&Rgb { width: w, height: h, data })
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let assets = PathBuf::from(env("ASSETS", &root.join("../shared/assets").to_string_lossy()));
    let cache = PathBuf::from(env("CACHE", &root.join("cache").to_string_lossy()));
    let weights = PathBuf::from(env("WEIGHTS", &cache.join("weights/vgg16-imagenet.safetensors").to_string_lossy()));
    let res: u32 = env("SEAMS_RES", "256").parse().unwrap();
    let steps: usize = env("SEAMS_STEPS", "100").parse().unwrap();
    let dot_steps: usize = env("DOTS_STEPS", "500").parse().unwrap();
    let pre_res: u32 = env("PRECOMPUTE_RES", "1024").parse().unwrap();
    let pre_reps: usize = env("PRECOMPUTE_REPS", "3").parse().unwrap();
    let style = assets.join("styles").join(env("SEAMS_STYLE", "pebbles.jpg"));
    // SEAMS_OLD=0: the new rule only (the old rule's columns print NaN), for a quick check.
    let with_old = env("SEAMS_OLD", "1") != "0";
    let seam_tangents = TangentRule::parse_spec(&env("SEAMS_TANGENTS", &TangentRule::default().spec())).expect("SEAMS_TANGENTS: a --tangents rule");
    // SEAMS_BASE=stop11: the old column is the previous stop's product instead of the old
    // border rule.
    let stop11 = match env("SEAMS_BASE", "border").as_str() {
        "border" => false,
        "stop11" => true,
        other => panic!("SEAMS_BASE: border or stop11, not {other}"),
    };
    let dots_style = assets.join("styles/dots.png");
    let dot_res: u32 = env("DOTS_RES", "128").parse().unwrap();
    let dot_scale: f64 = env("DOTS_STYLE_SCALE", "0.5").parse().unwrap();
    let dots_keep = std::env::var_os("DOTS_KEEP").map(PathBuf::from);
    let parts = env("SEAMS_PARTS", "seams,dots,precompute");
    let meshes = if parts.contains("seams") { env("SEAMS_MESHES", "spot,stanford-bunny,fandisk,rocker-arm") } else { String::new() };
    let work = tempfile::tempdir().unwrap();
    let w = work.path();
    let started = Instant::now();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("seams benchmark: {res}², {steps} steps (style {}, tangents {}, old column: {}), dots {dot_steps} steps; load average {}", style.display(), seam_tangents.name(), if stop11 { "stop 11 (unwrap format 3, paper tangents)" } else { "old border rule" }, load.split(' ').take(3).collect::<Vec<_>>().join(" "));

    // 1. Seam ratio per mesh.
    println!("{:<16} {:>7} {:>7} | {:>9} {:>9} {:>9} | {:>9} {:>9} {:>9} | {:>9} {:>9} | goal", "mesh", "charts", "seams", "old", "new", "2D atlas", "old mip1", "new mip1", "2D mip1", "old uv-off", "new uv-off");
    let mut rows = Vec::new();
    for name in meshes.split(',').filter(|s| !s.is_empty()) {
        let mesh = unwrapped(&assets, &cache, name, res);
        let links = mesh.topology().links;
        let charts = precompute::texels::charts(&mesh, &links).iter().max().map_or(0, |m| m + 1);
        // The baseline column: the old border rule on the same tables, or the previous stop's
        // product (unwrap before format 4, paper tangents, new border rule).
        let old_mesh = if stop11 { unwrapped_before(&assets, name, res) } else { mesh.clone() };
        let old_charts = precompute::texels::charts(&old_mesh, &old_mesh.topology().links).iter().max().map_or(0, |m| m + 1);
        let mut r = Vec::new();
        for (i, rule) in [BorderRule::Clamp, BorderRule::Continue].into_iter().enumerate() {
            if i == 0 && !with_old {
                let none = seam::SeamMeasure::of(&[]);
                r.push(Synth { seam: none, spots: Vec::new(), uv_offset: none, mip1: none, seconds: f64::NAN });
                continue;
            }
            let dir = w.join(format!("{name}-{i}"));
            std::fs::create_dir_all(&dir).unwrap();
            let t = match (i, stop11) {
                (0, true) => tables_with(&old_mesh, res, BorderRule::Continue, TangentRule::Paper, &dir.join("tables.stp")),
                _ => tables_with(&mesh, res, rule, seam_tangents, &dir.join("tables.stp")),
            };
            r.push(synthesize(&t, &style, &weights, steps, &dir.join("out")));
        }
        let flat = laid_on_atlas(&style, res as usize, res as usize);
        let (f0, f1) = (seam::measure(&mesh, &links, &flat), seam::measure(&mesh, &links, &seam::mip(&flat)));
        println!(
            "{:<16} {:>7} {:>7} | {:>9.3} {:>9.3} {:>9.3} | {:>9.3} {:>9.3} {:>9.3} | {:>9.3} {:>9.3} | new {:.2}x of 1.1 ({:.0} s + {:.0} s)",
            name, charts, r[1].seam.seam_edges, r[0].seam.ratio, r[1].seam.ratio, f0.ratio, r[0].mip1.ratio, r[1].mip1.ratio, f1.ratio, r[0].uv_offset.ratio, r[1].uv_offset.ratio,
            r[1].seam.ratio / 1.1, r[0].seconds, r[1].seconds
        );
        let split = breakdown(&r[1].spots);
        println!("{:<16} new, by seam spot: {}", "", split.iter().map(|(k, share, ratio)| format!("{k} {:.0}% {ratio:.3}", share * 100.0)).collect::<Vec<_>>().join(" | "));
        println!("{:<16} charts: old column {old_charts}, new {charts}", "");
        rows.push(serde_json::json!({"mesh": name, "charts": charts, "old_charts": old_charts, "old": r[0].seam.json(), "new": r[1].seam.json(), "atlas_2d": f0.json(),
            "new_breakdown": split.iter().map(|(k, share, ratio)| serde_json::json!({"spots": k, "seam_share": share, "ratio": ratio})).collect::<Vec<_>>(),
            "old_uv_offset": r[0].uv_offset.ratio, "new_uv_offset": r[1].uv_offset.ratio, "old_mip1": r[0].mip1.ratio, "new_mip1": r[1].mip1.ratio, "atlas_2d_mip1": f1.ratio}));
    }

    // 2. Dots: closed curved meshes vs the flat grid, same chain (precompute, synth, written
    // texture), same exemplar, style scale, resolution and steps.
    let mut dot_rows: Vec<(String, dots::DotMeasure, f64)> = Vec::new();
    let mut dot_meshes: Vec<(String, Mesh)> = Vec::new();
    if parts.contains("dots") {
        for name in env("DOTS_MESHES", "spot,cheburashka").split(',').filter(|s| !s.is_empty()) {
            dot_meshes.push((name.to_string(), unwrapped(&assets, &cache, name, dot_res)));
        }
        dot_meshes.push(("flat grid".to_string(), precompute::shapes::grid(32, 1.0)));
    }
    for (label, mesh) in dot_meshes {
        let dir = w.join(format!("dots-{}", dot_rows.len()));
        std::fs::create_dir_all(&dir).unwrap();
        let t = tables(&mesh, dot_res, BorderRule::Continue, &dir.join("tables.stp"));
        let (s, secs) = synthesize_dots(&t, &dots_style, &weights, dot_steps, dot_scale, &dir.join("out"));
        let pre = Precompute::open(&t).unwrap();
        let (_, img, _) = surftex::measure::load_textured(&s).unwrap();
        let d = dots::of_texture(&pre, &img).unwrap();
        if let Some(keep) = &dots_keep {
            // The output, its tables (`inspect DIR --dots DIR/tables.stp` measures it again) and
            // what the measure saw in the texture, to look at.
            let keep = keep.join(label.replace(' ', "-"));
            std::fs::create_dir_all(&keep).unwrap();
            for f in ["texture.png", "mesh.glb"] {
                std::fs::copy(s.join(f), keep.join(f)).unwrap();
            }
            std::fs::copy(&t, keep.join("tables.stp")).unwrap();
            std::fs::write(keep.join("mask.png"), synth::image_io::png_bytes(&dots::mask(&pre, &img).unwrap()).unwrap()).unwrap();
        }
        dot_rows.push((label, d, secs));
    }
    let dots_json = if let Some((_, f, _)) = dot_rows.last().filter(|_| dot_rows.len() >= 2) {
        let f = *f;
        println!("dots ({dot_steps} steps, {dot_res}², style scale {dot_scale}):");
        println!("      {:<14} {:>5} {:>14} {:>15} {:>12} {:>10} {:>10} {:>8}", "mesh", "dots", "median aspect", "95% CI", "mean radius", "radius cv", "− flat", "synth s");
        for (label, d, secs) in &dot_rows {
            let ci = format!("{:.2}..{:.2}", d.aspect_ci[0], d.aspect_ci[1]);
            println!("      {:<14} {:>5} {:>14.3} {:>15} {:>12.2} {:>10.3} {:>+10.3} {:>8.0}", label, d.dots, d.median_aspect, ci, d.mean_radius, d.radius_cv, d.median_aspect - f.median_aspect, secs);
        }
        for (label, c, _) in &dot_rows[..dot_rows.len() - 1] {
            println!("dot aspect {label}: curved − flat = {:+.3} (goal within ±0.05); radius cv curved/flat = {:.2}x", c.median_aspect - f.median_aspect, c.radius_cv / f.radius_cv);
        }
        serde_json::json!({
            "steps": dot_steps, "resolution": dot_res, "style_scale": dot_scale,
            "curved": dot_rows[..dot_rows.len() - 1].iter().map(|(l, d, _)| serde_json::json!({"mesh": l, "measure": d.json(), "aspect_minus_flat": d.median_aspect - f.median_aspect})).collect::<Vec<_>>(),
            "flat": f.json(),
        })
    } else {
        serde_json::Value::Null
    };

    // 3. Precompute time, old rule vs new, alternating.
    let (mut best, mut best_cpu) = ([f64::NAN; 2], [f64::NAN; 2]);
    if parts.contains("precompute") {
        let bunny = unwrapped(&assets, &cache, "stanford-bunny", pre_res);
        let params = Params { width: pre_res, height: pre_res, levels: 6, tangents: TangentRule::Paper };
        (best, best_cpu) = ([f64::INFINITY; 2], [f64::INFINITY; 2]);
        for rep in 0..pre_reps {
            for (i, rule) in [BorderRule::Clamp, BorderRule::Continue].into_iter().enumerate() {
                let (t, cpu) = (Instant::now(), cpu_seconds());
                let c = precompute::compute_with(&bunny, &params, rule).unwrap();
                best[i] = best[i].min(t.elapsed().as_secs_f64());
                best_cpu[i] = best_cpu[i].min(cpu_seconds() - cpu);
                if i == 1 && rep == 0 {
                    let b = c.border;
                    println!("bunny {pre_res}²: {} border texels of {} ({} stopped at a boundary), {} gutter pixels", b.border, c.texel_point.len(), b.stopped, c.gutter.pixel.len());
                }
            }
        }
        println!(
            "precompute bunny {pre_res}² (best of {pre_reps}): old rule {:.2} s wall, {:.2} s CPU; new {:.2} s wall, {:.2} s CPU: wall {:.3}x, CPU {:.3}x (goal <= 1.10x)",
            best[0], best_cpu[0], best[1], best_cpu[1], best[1] / best[0], best_cpu[1] / best_cpu[0]
        );
    }
    println!("{}", serde_json::json!({"seams": rows, "dots": dots_json, "precompute_seconds": {"old": best[0], "new": best[1], "old_cpu": best_cpu[0], "new_cpu": best_cpu[1]}, "total_seconds": started.elapsed().as_secs_f64()}));
}
