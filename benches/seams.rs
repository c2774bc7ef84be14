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
//! 2. **Dot measure** (`surftex::measure::dots`) of a dot exemplar synthesized on closed
//!    curved meshes (`DOTS_MESHES`, default spot,cheburashka; `prism`: an open prism unrolled
//!    isometrically, curved without Gaussian curvature) and on a flat isometric grid (a
//!    unit square, UV = xy) through the same chain, at `DOTS_RES`² (default 128), style scale
//!    `DOTS_STYLE_SCALE` (default 1), `DOTS_STEPS` steps (default 200), one synthesis per seed
//!    of `DOTS_SEEDS` (default 0,1,2), the dots of a mesh's textures pooled: median aspect
//!    ratio with its 95 % interval, radius spread, and each mesh's median minus the flat
//!    grid's with a bootstrap 95 % interval (`dots::median_difference_ci`), which is what the
//!    goal (±0.05) is judged on; under the table the same split into dots a seam crosses and
//!    dots inside one chart (`dots::Dot::charts`). The exemplar (`DOTS_EXEMPLAR`) is `generated`
//!    (`measure::dot_exemplar::DotExemplar::default()`: dense equal dots 10 px across, made
//!    in code, written into the work dir) or a file under assets/styles (`dots.png`, the
//!    sparse bundled one the figure used before: 12–31 dots per 128² texture). `DOTS_KEEP=DIR`
//!    keeps each texture, its tables, the exemplar and the measure's mask (`dots::mask`) in
//!    DIR/<mesh>-seed<N>; `DOTS_FROM=DIR` measures such kept textures again without
//!    synthesizing (the seeds kept of those named). Why these defaults: see docs/measures.md.
//!    `DOTS_UNTIED=1` synthesizes without border ties (synth's `--untied`), a control;
//!    `DOTS_STYLE_SAMPLING` (`grid`, `matched`, `rotated`; default the product's, grid) is
//!    synth's `--style-sampling` (`SEAMS_STYLE_SAMPLING` the same for part 1). Under
//!    the crossed/inside split, the same split within each half of the dots by their bend
//!    (`dots::Dot::bend`): seams lie where the surface bends, so crossed and inside are
//!    compared at equal bend.
//! 2b. **Painted dots** (`painted`, not in the default parts): the dot measure's ground truth,
//!    no synthesis. Round dots painted straight onto the texels (`dots::painted`: balls of
//!    `PAINT_R` texel sizes, default 5, the exemplar's, Poisson-disk centres `PAINT_PITCH`
//!    apart, default 16, the edge antialiased over one texel) of the same tables as part 2
//!    (`DOTS_MESHES` and the flat grid, at each of `PAINT_RES`, default 128,256), one centre set
//!    per seed of `PAINT_SEEDS` (default 0–9), measured through the written texture as a
//!    synthesized one is; crossed / inside and by bend as in part 2.
//! 3. **Precompute time** on bunny at `PRECOMPUTE_RES`² (default 1024, 6 levels): the old rule
//!    and the new one, alternating, best of `PRECOMPUTE_REPS` (default 3) each, wall and CPU
//!    seconds (CPU time is the steadier figure on a shared machine), as ratios.
//! 4. **Precompute time against the product before issue 11** (`precompute-base`, not in the
//!    default parts; `make bench-precompute-base` builds the base's binaries from commit
//!    80e17c3, the parent of issue 11's first commit, and runs it): bunny at
//!    `PRECOMPUTE_RES`², 6 levels, each product's own `unwrap` (not timed) and `precompute`
//!    binary into a fresh cache, base / head (smooth, its default) / head `--tangents paper`
//!    alternating in every round, best of `PRECOMPUTE_REPS`: wall and child CPU seconds, CPU
//!    per texel (the head's unwrap format 4 has more texels), as ratios to the base.
//!
//! `SEAMS_PARTS` (default `seams,dots,precompute`; also `precompute-base`, `painted`) picks the parts to
//! run. `DOTS_TANGENTS` is the dots part's `--tangents` rule (default the product's, smooth).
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

/// CPU seconds (user + system) of this process's waited-for children so far.
fn child_cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(13) + tick(14)) / 100.0
}

/// Run a product binary, its one JSON line parsed (panics with its stderr on failure), with the
/// wall and child CPU seconds it took.
fn run_json(bin: &Path, args: &[&str]) -> (serde_json::Value, f64, f64) {
    let (t, cpu) = (Instant::now(), child_cpu_seconds());
    let o = std::process::Command::new(bin).args(args).output().unwrap_or_else(|e| panic!("{}: {e}", bin.display()));
    let (wall, cpu) = (t.elapsed().as_secs_f64(), child_cpu_seconds() - cpu);
    assert!(o.status.success(), "{} {args:?}: {}", bin.display(), String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout);
    let j = serde_json::from_str(line.lines().rev().find(|l| l.starts_with('{')).unwrap_or("{}")).unwrap_or_else(|e| panic!("{}: {e}: {line}", bin.display()));
    (j, wall, cpu)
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
    // SEAMS_STYLE_SAMPLING: how the style targets read the exemplar (synth's --style-sampling;
    // default the product's).
    if let Ok(v) = std::env::var("SEAMS_STYLE_SAMPLING") {
        o.style_sampling = synth::style_sampling::StyleSampling::parse(&v).expect("SEAMS_STYLE_SAMPLING: matched, rotated or grid");
    }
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
fn synthesize_dots(pre: &Path, style: &Path, weights: &Path, steps: usize, scale: f64, seed: u64, out: &Path) -> (PathBuf, f64) {
    let mut o = synth::Options::new(pre.to_path_buf(), style.to_path_buf(), weights.to_path_buf(), out.to_path_buf());
    o.steps = steps;
    o.seed = seed;
    o.milestones = vec![steps * 2 / 5, steps * 4 / 5];
    o.checkpoint_every = 0;
    o.style_scale = scale;
    // DOTS_UNTIED=1: the control without border ties (synth's `--untied`).
    o.untied = env("DOTS_UNTIED", "0") == "1";
    // DOTS_STYLE_SAMPLING: how the style targets read the exemplar (synth's --style-sampling).
    if let Ok(v) = std::env::var("DOTS_STYLE_SAMPLING") {
        o.style_sampling = synth::style_sampling::StyleSampling::parse(&v).expect("DOTS_STYLE_SAMPLING: matched, rotated or grid");
    }
    let r = synth::run(&o).expect("synth");
    (out.to_path_buf(), r.seconds)
}

/// A mesh's dots split at their median bend (`dots::Dot::bend`: dots a seam crosses sit where
/// the surface bends more, so crossed and inside are compared within each half), each half by
/// crossed or not: count and median aspect.
fn by_bend(shapes: &dots::Shapes) -> String {
    let mut b: Vec<f64> = shapes.dots.iter().map(|d| d.bend).collect();
    b.sort_by(f64::total_cmp);
    let m = dots::median(&b);
    let part = |flatter: bool, crossed: bool| {
        let mut a: Vec<f64> = shapes.dots.iter().filter(|d| (d.bend < m) == flatter && (d.charts > 1) == crossed).map(|d| d.aspect).collect();
        a.sort_by(f64::total_cmp);
        format!("{} {:.3}", a.len(), dots::median(&a))
    };
    format!(
        "bend below its median {m:.3}: inside {} / crossed {}; above: inside {} / crossed {}",
        part(true, false), part(true, true), part(false, false), part(false, true)
    )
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
    let dot_steps: usize = env("DOTS_STEPS", "200").parse().unwrap();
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
    // DOTS_EXEMPLAR: `generated` (default: `dot_exemplar::DotExemplar::default()`, written
    // into the work dir) or a file name under assets/styles (the bundled sparse `dots.png`).
    let dots_exemplar = env("DOTS_EXEMPLAR", "generated");
    let dot_seeds: Vec<u64> = env("DOTS_SEEDS", "0,1,2").split(',').map(|v| v.trim().parse().expect("DOTS_SEEDS: comma-separated seeds")).collect();
    let dot_res: u32 = env("DOTS_RES", "128").parse().unwrap();
    let dot_scale: f64 = env("DOTS_STYLE_SCALE", "1").parse().unwrap();
    // The dots part's `--tangents` rule (default the product's, smooth; `paper` is the rule
    // stop 11's and stop 12's dot figures were measured with).
    let dot_tangents = TangentRule::parse_spec(&env("DOTS_TANGENTS", &TangentRule::default().spec())).expect("DOTS_TANGENTS: a --tangents rule");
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
    // DOTS_FROM=DIR: measure the textures a run with DOTS_KEEP=DIR kept, no synthesis (of the
    // seeds named, those kept for a mesh; several runs may have kept into one DIR).
    let dots_from = std::env::var_os("DOTS_FROM").map(PathBuf::from);
    let mut dot_meshes: Vec<(String, Option<Mesh>)> = Vec::new();
    if parts.contains("dots") {
        for name in env("DOTS_MESHES", "spot,cheburashka").split(',').filter(|s| !s.is_empty()) {
            // `prism`: a curved surface without Gaussian curvature and with an isometric UV map
            // (an open 64-sided prism, circumference = height, one chart unrolled, one seam):
            // the control for whether surface curvature itself, or the charts' distortion and
            // the sphere-like meshes' Gaussian curvature, stretches the dots.
            let mesh = match name {
                "prism" => precompute::shapes::prism(64, 32, 0.5 / std::f64::consts::PI, 1.0),
                _ if dots_from.is_some() => Mesh::default(),
                _ => unwrapped(&assets, &cache, name, dot_res),
            };
            dot_meshes.push((name.to_string(), dots_from.is_none().then_some(mesh)));
        }
        dot_meshes.push(("flat grid".to_string(), Some(precompute::shapes::grid(32, 1.0))));
    }
    let dots_style = if dots_exemplar == "generated" {
        let p = w.join("dot-exemplar.png");
        std::fs::write(&p, synth::image_io::png_bytes(&surftex::measure::dot_exemplar::DotExemplar::default().image()).unwrap()).unwrap();
        p
    } else {
        assets.join("styles").join(&dots_exemplar)
    };
    let mut dot_shapes: Vec<dots::Shapes> = Vec::new();
    // Per mesh, each dot's orientation against the frame and the UV map (`dots::orientations`).
    let mut dot_orient: Vec<Vec<dots::Orientation>> = Vec::new();
    let mut dot_cpu = 0.0;
    for (label, mesh) in dot_meshes {
        let dir = w.join(format!("dots-{}", dot_rows.len()));
        std::fs::create_dir_all(&dir).unwrap();
        let kept = |keep: &Path, seed: u64| keep.join(format!("{}-seed{seed}", label.replace(' ', "-")));
        let t = match (&dots_from, &mesh) {
            (None, Some(mesh)) => tables_with(mesh, dot_res, BorderRule::Continue, dot_tangents, &dir.join("tables.stp")),
            _ => {
                let from = dots_from.as_ref().unwrap();
                let seed = dot_seeds.iter().find(|&&seed| kept(from, seed).join("tables.stp").is_file()).unwrap_or_else(|| panic!("DOTS_FROM: no kept texture of {label}"));
                kept(from, *seed).join("tables.stp")
            }
        };
        let pre = Precompute::open(&t).unwrap();
        let (mut parts, mut secs) = (Vec::new(), 0.0);
        let mut orient = Vec::new();
        let mut seeds_used = Vec::new();
        for &seed in &dot_seeds {
            if dots_from.as_ref().is_some_and(|from| !kept(from, seed).is_dir()) {
                continue;
            }
            seeds_used.push(seed);
            let s = if let Some(from) = &dots_from {
                kept(from, seed)
            } else {
                let cpu = cpu_seconds();
                let (s, sec) = synthesize_dots(&t, &dots_style, &weights, dot_steps, dot_scale, seed, &dir.join(format!("out-{seed}")));
                dot_cpu += cpu_seconds() - cpu;
                secs += sec;
                s
            };
            let (_, img, _) = surftex::measure::load_textured(&s).unwrap();
            parts.push(dots::shapes_of_texture(&pre, &img).unwrap());
            orient.extend(dots::orientations(&pre, &img).unwrap());
            if let (Some(keep), None) = (&dots_keep, &dots_from) {
                // The output, its tables (`inspect DIR --dots DIR/tables.stp` measures it again)
                // and what the measure saw in the texture, to look at.
                let keep = kept(keep, seed);
                std::fs::create_dir_all(&keep).unwrap();
                for f in ["texture.png", "mesh.glb"] {
                    std::fs::copy(s.join(f), keep.join(f)).unwrap();
                }
                std::fs::copy(&t, keep.join("tables.stp")).unwrap();
                std::fs::copy(&dots_style, keep.join("exemplar.png")).unwrap();
                std::fs::write(keep.join("mask.png"), synth::image_io::png_bytes(&dots::mask(&pre, &img).unwrap()).unwrap()).unwrap();
            }
            if dots_from.is_none() {
                std::fs::remove_dir_all(&s).ok();
            }
        }
        let pooled = dots::Shapes::pool(&parts);
        dot_rows.push((label, pooled.measure(), secs));
        dot_shapes.push(pooled);
        dot_orient.push(orient);
    }
    let dots_json = if let Some((_, f, _)) = dot_rows.last().filter(|_| !dot_rows.is_empty()) {
        let f = *f;
        let flat_aspects = dot_shapes.last().unwrap().aspects();
        println!("dots (exemplar {dots_exemplar}, {dot_steps} steps, {dot_res}², style scale {dot_scale}, tangents {}, unwrap format {}, seeds {dot_seeds:?} pooled{}; synthesis {dot_cpu:.0} CPU s):", dot_tangents.spec(), unwrap::FORMAT_VERSION, if env("DOTS_UNTIED", "0") == "1" { ", untied" } else { "" });
        println!("      {:<14} {:>8} {:>5} {:>14} {:>15} {:>12} {:>10} {:>10} {:>17} {:>8}", "mesh", "textures", "dots", "median aspect", "95% CI", "mean radius", "radius cv", "− flat", "− flat 95% CI", "synth s");
        let mut curved = Vec::new();
        for ((label, d, secs), shapes) in dot_rows.iter().zip(&dot_shapes) {
            let ci = format!("{:.3}..{:.3}", d.aspect_ci[0], d.aspect_ci[1]);
            let diff = dots::median_difference_ci(&shapes.aspects(), &flat_aspects);
            let dci = format!("{:+.3}..{:+.3}", diff[0], diff[1]);
            println!("      {:<14} {:>8} {:>5} {:>14.3} {:>15} {:>12.2} {:>10.3} {:>+10.3} {:>17} {:>8.0}", label, shapes.textures, d.dots, d.median_aspect, ci, d.mean_radius, d.radius_cv, d.median_aspect - f.median_aspect, dci, secs);
            if label != "flat grid" {
                curved.push(serde_json::json!({"mesh": label, "textures": shapes.textures, "measure": d.json(), "aspect_minus_flat": d.median_aspect - f.median_aspect, "aspect_minus_flat_ci95": diff, "synth_seconds": secs}));
            }
        }
        // Where the excess comes from: the dots a seam crosses (counted texels in two charts or
        // more) and the dots inside one chart, each against the whole flat grid.
        for ((label, _, _), shapes) in dot_rows[..dot_rows.len() - 1].iter().zip(&dot_shapes) {
            for (kind, keep) in [("inside one chart", false), ("crossed by a seam", true)] {
                let mut a: Vec<f64> = shapes.dots.iter().filter(|d| (d.charts > 1) == keep).map(|d| d.aspect).collect();
                a.sort_by(f64::total_cmp);
                let m = a.get(a.len() / 2).copied().unwrap_or(f64::NAN);
                let diff = dots::median_difference_ci(&a, &flat_aspects);
                println!("      {label} dots {kind}: {} dots, median aspect {m:.3}, − flat {:+.3} (95% CI {:+.3}..{:+.3})", a.len(), m - f.median_aspect, diff[0], diff[1]);
            }
            println!("      {label} dots by bend (dots, median aspect): {}", by_bend(shapes));
        }
        // Where the dots stretch: the major axis against the tangent frame's T, the UV axes and
        // the UV map's major stretch at each dot's centre (angles folded into 0..90°; with no
        // relation a third of the angles lie within 30° of each, and a third of the axes
        // within 15° of a UV axis), over the dots elongated enough for an axis to mean
        // something; the UV map's anisotropy there; and the dots of a single dot's size (radius
        // within ±25 % of the flat grid's median), where merged pairs are left out.
        let flat_radius = {
            let mut r: Vec<f64> = dot_shapes.last().unwrap().dots.iter().map(|d| d.radius).collect();
            r.sort_by(f64::total_cmp);
            r.get(r.len() / 2).copied().unwrap_or(f64::NAN)
        };
        let med = |mut v: Vec<f64>| {
            v.retain(|x| x.is_finite());
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        };
        let share = |v: &[&dots::Orientation], keep: &dyn Fn(&dots::Orientation) -> bool| v.iter().filter(|o| keep(o)).count() as f64 / v.len().max(1) as f64 * 100.0;
        println!("      where dots stretch, dots of aspect >= 1.2 (angles of the major axis; share within 30°, 33 % if unrelated; UV axis: within 15° of u or v, 33 % if unrelated):");
        let single_aspects: Vec<Vec<f64>> = dot_shapes.iter().map(|s| {
            let mut a: Vec<f64> = s.dots.iter().filter(|d| (d.radius / flat_radius - 1.0).abs() <= 0.25).map(|d| d.aspect).collect();
            a.sort_by(f64::total_cmp);
            a
        }).collect();
        for (((label, _, _), o), single) in dot_rows.iter().zip(&dot_orient).zip(&single_aspects) {
            let el: Vec<&dots::Orientation> = o.iter().filter(|o| o.dot.aspect >= 1.2).collect();
            let aniso = med(o.iter().map(|o| o.uv_anisotropy).collect());
            let (lo, hi): (Vec<&dots::Orientation>, Vec<&dots::Orientation>) = o.iter().partition(|o| o.uv_anisotropy < aniso);
            let diff = dots::median_difference_ci(single, single_aspects.last().unwrap());
            println!(
                "      {label:<14} {} of {} dots: to T median {:.0}° ({:.0} % < 30°), UV axis {:.0} %, to the UV stretch median {:.0}° ({:.0} % < 30°); UV anisotropy at centres median {aniso:.3} (p90 {:.3}), texel area/median {:.2}; aspect below/above that anisotropy {:.3} / {:.3}; single-size dots {} median aspect {:.3} (− flat's {:+.3}, 95% CI {:+.3}..{:+.3})",
                el.len(), o.len(),
                med(el.iter().map(|o| o.to_tangent).collect()), share(&el, &|o| o.to_tangent < 30.0),
                share(&el, &|o| o.to_u.min(90.0 - o.to_u) < 15.0),
                med(el.iter().map(|o| o.to_stretch).collect()), share(&el, &|o| o.to_stretch < 30.0),
                { let mut v: Vec<f64> = o.iter().map(|o| o.uv_anisotropy).collect(); v.sort_by(f64::total_cmp); v.get(v.len() * 9 / 10).copied().unwrap_or(f64::NAN) },
                med(o.iter().map(|o| o.uv_area).collect()),
                med(lo.iter().map(|o| o.dot.aspect).collect()), med(hi.iter().map(|o| o.dot.aspect).collect()),
                single.len(), dots::median(single), dots::median(single) - dots::median(single_aspects.last().unwrap()), diff[0], diff[1]
            );
        }
        // Dots a seam crosses: their axis against the nearest seam edge (0°: along the seam).
        for ((label, _, _), o) in dot_rows.iter().zip(&dot_orient) {
            let crossed: Vec<&dots::Orientation> = o.iter().filter(|o| o.dot.charts > 1).collect();
            if crossed.is_empty() {
                continue;
            }
            let el: Vec<&dots::Orientation> = crossed.iter().copied().filter(|o| o.dot.aspect >= 1.2).collect();
            let (along, across): (Vec<&dots::Orientation>, Vec<&dots::Orientation>) = el.iter().copied().partition(|o| o.to_seam < 45.0);
            println!(
                "      {label:<14} dots a seam crosses: {} ({} of aspect >= 1.2): angle to the nearest seam edge median {:.0}° ({:.0} % < 30°, {:.0} % > 60°; 33 % each if unrelated), that edge {:.1} s from the centre (median); median aspect of those along / across the seam {:.3} ({}) / {:.3} ({})",
                crossed.len(), el.len(), med(el.iter().map(|o| o.to_seam).collect()), share(&el, &|o| o.to_seam < 30.0), share(&el, &|o| o.to_seam > 60.0),
                med(crossed.iter().map(|o| o.seam_distance).collect()),
                med(along.iter().map(|o| o.dot.aspect).collect()), along.len(), med(across.iter().map(|o| o.dot.aspect).collect()), across.len()
            );
        }
        // The exemplar's own dots through the same measure: the exemplar laid on a flat grid at
        // one exemplar pixel per texel (the scale style scale 1 asks the synthesis for).
        {
            let img = synth::image_io::load_style(&dots_style, 1.0).expect("dot exemplar");
            let dir = w.join("dots-exemplar");
            std::fs::create_dir_all(&dir).unwrap();
            let params = Params { width: img.width as u32, height: img.height as u32, levels: 1, tangents: TangentRule::default() };
            let c = precompute::compute_with(&precompute::shapes::grid(32, 1.0), &params, BorderRule::Continue).expect("precompute");
            let t = file::write(&dir.join("tables.stp"), "bench", "bench", &params, &c).expect("write tables");
            let m = dots::of_texture(&Precompute::open(&t).unwrap(), &img).unwrap();
            println!("      the exemplar itself on the flat grid at 1 pixel per texel: {} dots, median aspect {:.3} ({:.3}..{:.3}), mean radius {:.2}, radius cv {:.3}", m.dots, m.median_aspect, m.aspect_ci[0], m.aspect_ci[1], m.mean_radius, m.radius_cv);
        }
        for ((label, c, _), shapes) in dot_rows[..dot_rows.len() - 1].iter().zip(&dot_shapes) {
            let diff = dots::median_difference_ci(&shapes.aspects(), &flat_aspects);
            let verdict = if diff[0] >= -0.05 && diff[1] <= 0.05 { "met (interval inside ±0.05)" } else if diff[0] > 0.05 || diff[1] < -0.05 { "not met (interval outside ±0.05)" } else { "not resolved (interval straddles ±0.05)" };
            println!("dot aspect {label}: curved − flat = {:+.3} (95% CI {:+.3}..{:+.3}; goal within ±0.05: {verdict}); radius cv curved/flat = {:.2}x", c.median_aspect - f.median_aspect, diff[0], diff[1], c.radius_cv / f.radius_cv);
        }
        serde_json::json!({
            "exemplar": dots_exemplar, "tangents": dot_tangents.spec(), "unwrap_format": unwrap::FORMAT_VERSION, "seeds": dot_seeds, "synth_cpu_seconds": dot_cpu, "steps": dot_steps, "resolution": dot_res, "style_scale": dot_scale,
            "curved": curved,
            "flat": f.json(),
        })
    } else {
        serde_json::Value::Null
    };

    // 2b. Painted dots (`painted`, not in the default parts): the dot measure's ground truth.
    // Round dots painted straight onto the texels (`dots::painted`: balls of PAINT_R texel
    // sizes, default 5 as the generated exemplar's, cut by the surface, Poisson-disk centres
    // PAINT_PITCH apart, default 16 as its lattice, the edge antialiased over one texel), on the
    // same tables the dots part synthesizes on (DOTS_MESHES and the flat grid, unwrapped at each
    // of PAINT_RES, default 128,256, border rule Continue, DOTS_TANGENTS), written as a texture
    // (used texels at their pixels, 8-bit) and measured through `dots::shapes_of_texture`
    // exactly as a synthesized texture is; one centre set per seed of PAINT_SEEDS (default
    // 0–9), pooled. A perfect dot must measure ≈ 1 whether a seam crosses it or not.
    let mut painted_json = Vec::new();
    if parts.split(',').any(|p| p == "painted") {
        let paint_r: f64 = env("PAINT_R", "5").parse().expect("PAINT_R: a radius in texel sizes");
        let paint_pitch: f64 = env("PAINT_PITCH", "16").parse().expect("PAINT_PITCH: a distance in texel sizes");
        let paint_seeds: Vec<u64> = env("PAINT_SEEDS", "0,1,2,3,4,5,6,7,8,9").split(',').map(|v| v.trim().parse().expect("PAINT_SEEDS: comma-separated seeds")).collect();
        for res in env("PAINT_RES", "128,256").split(',').map(|v| v.trim().parse::<u32>().expect("PAINT_RES: comma-separated resolutions")) {
            println!("painted dots ({res}², radius {paint_r} s, pitch {paint_pitch} s, tangents {}, unwrap format {}, seeds {paint_seeds:?} pooled; no synthesis):", dot_tangents.spec(), unwrap::FORMAT_VERSION);
            println!("      {:<14} {:>7} {:>5} {:>14} {:>15} {:>12} {:>10} {:>10} {:>17} | {:>22} {:>22}", "mesh", "centres", "dots", "median aspect", "95% CI", "mean radius", "radius cv", "− flat", "− flat 95% CI", "inside one chart", "crossed by a seam");
            let mut names: Vec<String> = env("DOTS_MESHES", "spot,cheburashka").split(',').filter(|s| !s.is_empty()).map(str::to_string).collect();
            names.push("flat grid".to_string());
            let mut rows: Vec<(String, usize, dots::Shapes)> = Vec::new();
            for name in &names {
                let mesh = match name.as_str() {
                    "flat grid" => precompute::shapes::grid(32, 1.0),
                    "prism" => precompute::shapes::prism(64, 32, 0.5 / std::f64::consts::PI, 1.0),
                    _ => unwrapped(&assets, &cache, name, res),
                };
                let dir = w.join(format!("painted-{res}-{}", name.replace(' ', "-")));
                std::fs::create_dir_all(&dir).unwrap();
                let t = tables_with(&mesh, res, BorderRule::Continue, dot_tangents, &dir.join("tables.stp"));
                let pre = Precompute::open(&t).unwrap();
                let positions: Vec<glam::DVec3> = pre.get::<f64>("texel_position").unwrap().chunks_exact(3).map(|c| glam::DVec3::new(c[0], c[1], c[2])).collect();
                let s = pre.get::<f64>("texel_size").unwrap()[0];
                let (mut parts, mut centres) = (Vec::new(), 0);
                for &seed in &paint_seeds {
                    let p = dots::painted(&positions, s, paint_r, paint_pitch, seed);
                    let img = seam::quantized(&synth::image_io::dilated_texture(&pre.tables(), &p.colours));
                    centres += p.centres.len();
                    parts.push(dots::shapes_of_texture(&pre, &img).unwrap());
                    if let Some(keep) = &dots_keep {
                        let k = keep.join(format!("painted-{res}-{}-seed{seed}", name.replace(' ', "-")));
                        std::fs::create_dir_all(&k).unwrap();
                        std::fs::write(k.join("texture.png"), synth::image_io::png_bytes(&img).unwrap()).unwrap();
                        std::fs::write(k.join("mask.png"), synth::image_io::png_bytes(&dots::mask(&pre, &img).unwrap()).unwrap()).unwrap();
                        std::fs::copy(&t, k.join("tables.stp")).unwrap();
                    }
                }
                rows.push((name.clone(), centres, dots::Shapes::pool(&parts)));
                std::fs::remove_dir_all(&dir).ok();
            }
            let flat = rows.last().unwrap().2.clone();
            let (fa, fm) = (flat.aspects(), flat.measure());
            for (name, centres, shapes) in &rows {
                let d = shapes.measure();
                let diff = dots::median_difference_ci(&shapes.aspects(), &fa);
                let split = |keep: bool| {
                    let mut a: Vec<f64> = shapes.dots.iter().filter(|d| (d.charts > 1) == keep).map(|d| d.aspect).collect();
                    a.sort_by(f64::total_cmp);
                    (a.len(), dots::median(&a), dots::median_difference_ci(&a, &fa))
                };
                let (inside, crossed) = (split(false), split(true));
                let show = |(n, m, ci): (usize, f64, [f64; 2])| format!("{n} {m:.3} ({:+.3}..{:+.3})", ci[0], ci[1]);
                println!(
                    "      {:<14} {:>7} {:>5} {:>14.3} {:>15} {:>12.2} {:>10.3} {:>+10.3} {:>17} | {:>22} {:>22}",
                    name, centres, d.dots, d.median_aspect, format!("{:.3}..{:.3}", d.aspect_ci[0], d.aspect_ci[1]), d.mean_radius, d.radius_cv, d.median_aspect - fm.median_aspect, format!("{:+.3}..{:+.3}", diff[0], diff[1]), show(inside), show(crossed)
                );
                if name != "flat grid" {
                    println!("      {:<14} by bend (dots, median aspect): {}", "", by_bend(shapes));
                }
                painted_json.push(serde_json::json!({"resolution": res, "mesh": name, "centres": centres, "measure": d.json(), "aspect_minus_flat": d.median_aspect - fm.median_aspect, "aspect_minus_flat_ci95": diff,
                    "inside_one_chart": {"dots": inside.0, "median_aspect": inside.1}, "crossed_by_a_seam": {"dots": crossed.0, "median_aspect": crossed.1}}));
            }
        }
    }

    // 3. Precompute time, old rule vs new, alternating.
    let (mut best, mut best_cpu) = ([f64::NAN; 2], [f64::NAN; 2]);
    if parts.split(',').any(|p| p == "precompute") {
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

    // 4. Precompute time, the product before issue 11 vs the head, through the binaries
    // (`make bench-precompute-base` builds the base's; `PRECOMPUTE_BASE_BIN` is their folder):
    // each product unwraps the bunny its own way (the base's unwrap format 2, the head's 4;
    // not timed), then precomputes it into a fresh cache, the three variants alternating in
    // every round: base (its default tangent rule, paper), head (its default, smooth), head
    // with `--tangents paper` (the tangent rule's share). Best of `PRECOMPUTE_REPS` each.
    let mut base_json = serde_json::Value::Null;
    if parts.split(',').any(|p| p == "precompute-base") {
        let base_bin = PathBuf::from(std::env::var("PRECOMPUTE_BASE_BIN").expect("PRECOMPUTE_BASE_BIN: the folder of the base's unwrap and precompute binaries (make bench-precompute-base)"));
        let head_bin = PathBuf::from(env("SURFTEX_BIN", &root.join("target/release").to_string_lossy()));
        let bunny = assets.join("meshes/stanford-bunny.obj");
        let res = pre_res.to_string();
        let unwrap_with = |bin: &Path, cache: &Path| -> String {
            let (j, _, _) = run_json(&bin.join("unwrap"), &[bunny.to_str().unwrap(), "--resolution", res.as_str(), "--cache-dir", cache.to_str().unwrap()]);
            j["obj"].as_str().expect("unwrap: obj").to_string()
        };
        // The base's unwrap goes to a cache of its own (its format's entries beside the head's
        // would be harmless, but keep the head's cache as the head's).
        let base_cache = w.join("base-cache");
        let (base_obj, head_obj) = (unwrap_with(&base_bin, &base_cache), unwrap_with(&head_bin, &cache));
        let variants: [(&str, &Path, &str, &[&str]); 3] = [("base (80e17c3, paper)", base_bin.as_path(), base_obj.as_str(), &[]), ("head (smooth)", head_bin.as_path(), head_obj.as_str(), &[]), ("head --tangents paper", head_bin.as_path(), head_obj.as_str(), &["--tangents", "paper"])];
        let (mut wall, mut cpu, mut texels) = ([f64::INFINITY; 3], [f64::INFINITY; 3], [0u64; 3]);
        for rep in 0..pre_reps {
            for (i, (_, bin, obj, extra)) in variants.iter().enumerate() {
                let fresh = w.join(format!("pre-{rep}-{i}"));
                let mut args: Vec<&str> = vec![*obj, "--resolution", res.as_str(), "--levels", "6", "--cache-dir", fresh.to_str().unwrap()];
                args.extend_from_slice(extra);
                let (j, t, c) = run_json(&bin.join("precompute"), &args);
                assert_eq!(j["reused"].as_bool(), Some(false), "a fresh cache reused an entry");
                (wall[i], cpu[i], texels[i]) = (wall[i].min(t), cpu[i].min(c), j["texels"].as_u64().unwrap_or(0));
                std::fs::remove_dir_all(&fresh).ok();
            }
        }
        let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        println!("precompute bunny {pre_res}², 6 levels, binaries, fresh cache each, alternating, best of {pre_reps} (load average now {}):", load.split(' ').take(3).collect::<Vec<_>>().join(" "));
        println!("      {:<24} {:>9} {:>8} {:>8} {:>13} | {:>8} {:>8} {:>14}", "product", "texels", "wall s", "CPU s", "CPU µs/texel", "wall/base", "CPU/base", "CPU/texel /base");
        let per = |i: usize| cpu[i] / texels[i] as f64 * 1e6;
        for (i, (label, ..)) in variants.iter().enumerate() {
            println!("      {:<24} {:>9} {:>8.2} {:>8.2} {:>13.2} | {:>8.3}x {:>8.3}x {:>13.3}x", label, texels[i], wall[i], cpu[i], per(i), wall[i] / wall[0], cpu[i] / cpu[0], per(i) / per(0));
        }
        println!("precompute head vs base: CPU {:.3}x, wall {:.3}x, CPU per texel {:.3}x (goal <= 1.10x); tangent rule smooth vs paper on the head: CPU {:.3}x, wall {:.3}x", cpu[1] / cpu[0], wall[1] / wall[0], per(1) / per(0), cpu[1] / cpu[2], wall[1] / wall[2]);
        base_json = serde_json::json!({"labels": variants.iter().map(|v| v.0).collect::<Vec<_>>(), "texels": texels, "wall": wall, "cpu": cpu});
    }
    println!("{}", serde_json::json!({"seams": rows, "dots": dots_json, "precompute_seconds": {"old": best[0], "new": best[1], "old_cpu": best_cpu[0], "new_cpu": best_cpu[1]}, "precompute_base": base_json, "painted": painted_json, "total_seconds": started.elapsed().as_secs_f64()}));
}
