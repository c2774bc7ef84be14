//! Content for style transfer: transfer between two different triangulations of one surface
//! reproduces the texture; a layout image is read at the used texels; bad content sources are
//! input errors naming the file; and a short style transfer on a small mesh keeps the content
//! while the style loss falls.

mod synth_util;

use glam::DVec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use surftex::content::{self, Source};
use surftex::mesh::Mesh;
use surftex::precompute::Precompute;
use surftex::unwrap::{unwrap_mesh, UnwrapOptions};
use synth_util::*;

/// A smooth colour field over space: the "paint" both meshes should carry.
fn paint(p: DVec3) -> [f32; 3] {
    [
        0.5 + 0.4 * (2.1 * p.x + 0.3).sin() * (1.7 * p.y).cos(),
        0.5 + 0.4 * (1.3 * p.z + 1.0).sin(),
        0.5 + 0.4 * (p.x + p.y - p.z).cos(),
    ]
    .map(|v| v as f32)
}

/// The cube [-1,1]³ with each face an n × n grid; `flip` alternates the grid diagonals.
fn cube(n: usize, flip: bool) -> Mesh {
    let mut obj = String::new();
    let mut count = 0;
    let axes = [(DVec3::X, DVec3::Y, DVec3::Z), (DVec3::Y, DVec3::Z, DVec3::X), (DVec3::Z, DVec3::X, DVec3::Y)];
    for (u, v, w) in axes {
        for side in [-1.0f64, 1.0] {
            // Outward winding: u × v = w, flipped on the negative side.
            let (u, v) = if side > 0.0 { (u, v) } else { (v, u) };
            let base = count;
            for j in 0..=n {
                for i in 0..=n {
                    let (a, b) = (-1.0 + 2.0 * i as f64 / n as f64, -1.0 + 2.0 * j as f64 / n as f64);
                    let p = u * a + v * b + w * side;
                    writeln!(obj, "v {} {} {}", p.x, p.y, p.z).unwrap();
                    count += 1;
                }
            }
            for j in 0..n {
                for i in 0..n {
                    let at = |i: usize, j: usize| base + j * (n + 1) + i + 1;
                    let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                    if flip && (i + j) % 2 == 1 {
                        writeln!(obj, "f {a} {b} {d}\nf {b} {c} {d}").unwrap();
                    } else {
                        writeln!(obj, "f {a} {b} {c}\nf {a} {c} {d}").unwrap();
                    }
                }
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cube.obj");
    std::fs::write(&p, obj).unwrap();
    surftex::mesh::load(&p).unwrap()
}

/// Per-texel colours of `paint` at a precompute's texel points.
fn painted_texels(pre: &Precompute) -> Vec<f32> {
    let pos = pre.get::<f64>("texel_position").unwrap();
    pos.chunks_exact(3).flat_map(|c| paint(DVec3::new(c[0], c[1], c[2]))).collect()
}

fn psnr(a: &[f32], b: &[f32]) -> f64 {
    let mse = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum::<f64>() / a.len() as f64;
    10.0 * (1.0 / mse).log10()
}

/// Write `mesh` (with UVs) as OBJ + MTL whose map_Kd is `texture` (a file name beside it).
fn write_textured_obj(mesh: &Mesh, dir: &Path, texture: &str) -> PathBuf {
    let mut s = String::from("mtllib paint.mtl\nusemtl paint\n");
    for p in &mesh.positions {
        writeln!(s, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for t in &mesh.uvs {
        writeln!(s, "vt {} {}", t.x, t.y).unwrap();
    }
    for (t, u) in mesh.triangles.iter().zip(&mesh.uv_triangles) {
        writeln!(s, "f {}/{} {}/{} {}/{}", t[0] + 1, u[0] + 1, t[1] + 1, u[1] + 1, t[2] + 1, u[2] + 1).unwrap();
    }
    std::fs::write(dir.join("paint.mtl"), format!("newmtl paint\nKd 1 1 1\nmap_Kd {texture}\n")).unwrap();
    let p = dir.join("painted.obj");
    std::fs::write(&p, s).unwrap();
    p
}

fn write_png(path: &Path, img: &surftex::synth::image_io::Rgb) {
    std::fs::write(path, surftex::synth::image_io::png_bytes(img).unwrap()).unwrap();
}

#[test]
fn transfer_between_two_triangulations_reproduces_the_texture() {
    let dir = tempfile::tempdir().unwrap();
    // Source: a coarse cube (2 triangles a face), unwrapped, painted at its own texels.
    let a = unwrap_mesh(&cube(1, false), &UnwrapOptions { resolution: 256, ..Default::default() }).unwrap().mesh;
    let da = dir.path().join("a");
    std::fs::create_dir_all(&da).unwrap();
    let pa = Precompute::open(&write_tables(&a, 256, &da)).unwrap();
    let img = surftex::synth::image_io::dilated_texture(&pa.tables(), &painted_texels(&pa));
    write_png(&da.join("paint.png"), &img);
    let src = write_textured_obj(&a, &da, "paint.png");

    // Target: the same surface as a 6×6 grid a face with alternating diagonals, unwrapped anew.
    let b = unwrap_mesh(&cube(6, true), &UnwrapOptions { resolution: 128, ..Default::default() }).unwrap().mesh;
    assert_ne!(a.triangles.len(), b.triangles.len());
    let db = dir.path().join("b");
    std::fs::create_dir_all(&db).unwrap();
    let pb = Precompute::open(&write_tables(&b, 128, &db)).unwrap();
    let got = content::texels(&Source::Mesh(src.clone()), &pb).unwrap();
    let want = painted_texels(&pb);
    let q = psnr(&got, &want);
    // Bilinear reconstruction of a 256² painting (chart borders filled by dilation): measured
    // 59.9 dB; half a texel of misregistration would bring it near 40 dB (estimated).
    eprintln!("transfer PSNR {q:.1} dB");
    assert!(q > 50.0, "transfer PSNR {q:.1} dB");
    // The same source as a GLB (base-colour texture, texcoords stored with v down): the same.
    let glb = da.join("painted.glb");
    std::fs::write(&glb, surftex::mesh::export::glb_bytes(&a, Some(&std::fs::read(da.join("paint.png")).unwrap())).unwrap()).unwrap();
    let from_glb = content::texels(&Source::Mesh(glb), &pb).unwrap();
    let qg = psnr(&from_glb, &want);
    eprintln!("transfer PSNR from the GLB {qg:.1} dB");
    assert!(qg > 50.0, "transfer PSNR from the GLB {qg:.1} dB");
    // A wrong transfer (the same texture read at the target's own UVs) is far off.
    let layout = pb.tables();
    let naive: Vec<f32> = layout
        .texel_pixel
        .iter()
        .flat_map(|&[x, y]| {
            let (u, v) = ((x as f64 + 0.5) / 128.0, (y as f64 + 0.5) / 128.0);
            let (px, py) = ((u * 256.0) as usize, (v * 256.0) as usize);
            let i = (py * 256 + px) * 3;
            [img.data[i], img.data[i + 1], img.data[i + 2]]
        })
        .collect();
    assert!(psnr(&naive, &want) < q - 10.0);
}

#[test]
fn layout_image_is_read_at_the_used_texels_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = unwrap_mesh(&cube(2, false), &UnwrapOptions { resolution: 64, ..Default::default() }).unwrap().mesh;
    let pre = Precompute::open(&write_tables(&mesh, 64, dir.path())).unwrap();
    let t = pre.tables();
    let mut img = surftex::synth::image_io::Rgb { width: 64, height: 64, data: vec![0.0; 64 * 64 * 3] };
    for (i, v) in img.data.iter_mut().enumerate() {
        *v = ((i * 37) % 256) as f32 / 255.0;
    }
    let good = dir.path().join("layout.png");
    write_png(&good, &img);
    let got = content::texels(&Source::Layout(good), &pre).unwrap();
    assert_eq!(got.len(), t.levels[0].count * 3);
    for (k, &[x, y]) in t.texel_pixel.iter().enumerate() {
        let i = (y as usize * 64 + x as usize) * 3;
        assert_eq!(&got[k * 3..k * 3 + 3], &img.data[i..i + 3]);
    }
    // Wrong size, undecodable, missing, mesh without a texture: input errors naming the file.
    let small = dir.path().join("small.png");
    write_png(&small, &surftex::synth::image_io::Rgb { width: 32, height: 64, data: vec![0.5; 32 * 64 * 3] });
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"not an image").unwrap();
    let bare = dir.path().join("bare.obj");
    std::fs::write(&bare, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n").unwrap();
    let missing = dir.path().join("missing.png");
    for (src, what) in [
        (Source::Layout(small.clone()), "32x64"),
        (Source::Layout(junk.clone()), "decode"),
        (Source::Layout(missing.clone()), "cannot read"),
        (Source::Mesh(bare.clone()), "no texture"),
    ] {
        let e = content::texels(&src, &pre).unwrap_err();
        assert!(matches!(e, surftex::Error::Input { .. }), "{e:?}");
        let msg = e.to_string();
        let file = match &src {
            Source::Layout(p) | Source::Mesh(p) => p.clone(),
            Source::Ao(_) => unreachable!(),
        };
        assert!(msg.contains(&*file.to_string_lossy()) && msg.contains(what), "{msg}");
    }
}

#[test]
fn synth_content_errors_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = unwrap_mesh(&cube(1, false), &UnwrapOptions { resolution: 64, ..Default::default() }).unwrap().mesh;
    let tables = write_tables(&mesh, 64, dir.path());
    let style = asset("styles/pebbles.jpg");
    let missing = dir.path().join("nope.png");
    let bare = dir.path().join("bare.glb");
    std::fs::write(&bare, surftex::mesh::export::glb_bytes(&mesh, None).unwrap()).unwrap();
    for src in [&missing, &bare] {
        let out = dir.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_synth"))
            .args([tables.to_str().unwrap(), style.to_str().unwrap(), "--content", src.to_str().unwrap(), "--steps", "1", "--quiet"])
            .args(["--out", out.to_str().unwrap(), "--weights", "/nonexistent-weights-are-read-later.safetensors"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        // The weights are checked first; with real weights the content is. Either way: exit 2.
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!out.exists());
    }
    let Some(weights) = default_weights() else { return };
    for (src, what) in [(&missing, "cannot read"), (&bare, "no texture")] {
        let out = dir.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_synth"))
            .args([tables.to_str().unwrap(), style.to_str().unwrap(), "--content", src.to_str().unwrap(), "--steps", "1", "--quiet"])
            .args(["--out", out.to_str().unwrap(), "--weights", weights.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        let line = err.trim();
        assert_eq!(line.lines().count(), 1, "{err}");
        assert!(line.starts_with("synth: ") && line.contains(&*src.to_string_lossy()) && line.contains(what), "{line}");
        assert!(!out.exists(), "nothing is written on bad input");
    }
}

/// Pearson correlation of the luminance of two `texels × 3` colour arrays.
fn luminance_correlation(a: &[f32], b: &[f32]) -> f64 {
    let lum = |v: &[f32]| -> Vec<f64> { v.chunks_exact(3).map(|c| 0.299 * c[0] as f64 + 0.587 * c[1] as f64 + 0.114 * c[2] as f64).collect() };
    let (x, y) = (lum(a), lum(b));
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let cov: f64 = x.iter().zip(&y).map(|(p, q)| (p - mx) * (q - my)).sum();
    let vx: f64 = x.iter().map(|p| (p - mx).powi(2)).sum();
    let vy: f64 = y.iter().map(|q| (q - my).powi(2)).sum();
    cov / (vx * vy).sqrt()
}

#[test]
fn style_transfer_keeps_the_content_while_the_style_loss_falls() {
    let Some(weights) = default_weights() else { return };
    let dir = tempfile::tempdir().unwrap();
    let mesh = unwrap_mesh(&cube(2, false), &UnwrapOptions { resolution: 128, ..Default::default() }).unwrap().mesh;
    let tables = write_tables(&mesh, 128, dir.path());
    let pre = Precompute::open(&tables).unwrap();
    // Content: bold stripes across the surface (about 3 a face, wide enough for the content
    // layer block4_conv2, which sees the texture at 1/8 of its resolution), painted into the
    // layout.
    let pos = pre.get::<f64>("texel_position").unwrap();
    let stripes: Vec<f32> = pos
        .chunks_exact(3)
        .flat_map(|c| {
            let s = (0.5 + 0.5 * (1.5 * c[0] + 1.0 * c[1] - 0.7 * c[2]).sin().signum()) as f32;
            [0.1 + 0.8 * s, 0.15 + 0.6 * s, 0.2 + 0.5 * s]
        })
        .collect();
    let img = surftex::synth::image_io::dilated_texture(&pre.tables(), &stripes);
    let layout = dir.path().join("stripes.png");
    write_png(&layout, &img);
    let want = content::texels(&Source::Layout(layout.clone()), &pre).unwrap();

    let run = |weight: f64, out: &str| {
        let mut opts = surftex::synth::Options::new(tables.clone(), asset("styles/starry_night.jpg"), weights.clone(), dir.path().join(out));
        opts.steps = 30;
        opts.style_scale = 0.25;
        opts.layers = surftex::engine::LayerSet::Named(content::STYLE_LAYERS.map(String::from).to_vec());
        opts.content = Some(surftex::synth::ContentOptions {
            source: Source::Layout(layout.clone()),
            weight,
            layers: vec![content::CONTENT_LAYER.into()],
        });
        let out = surftex::synth::run(&opts).unwrap();
        let ck = surftex::synth::checkpoint::Checkpoint::read(&out.checkpoint).unwrap();
        (out, luminance_correlation(&ck.texels, &want))
    };
    // A content weight above the reference's 1e3: in a 30-step test the texture is still near
    // its start (the content) at 1e3, with or without the term; at 1e5 the term visibly holds it.
    let (out, r) = run(1e5, "out");
    // loss.csv: step,loss,scale,style,content; the first step starts from the content itself.
    let csv = std::fs::read_to_string(&out.loss_csv).unwrap();
    let rows: Vec<Vec<f64>> = csv.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(csv.lines().next(), Some("step,loss,scale,style,content"));
    assert_eq!(rows.len(), 30);
    assert_eq!(rows[0][4], 0.0, "texture starts from the content");
    assert!(rows.iter().all(|r| (r[1] - r[3] - r[4]).abs() <= 1e-6 * r[1]), "loss = style + content");
    let style0 = rows[0][3];
    let c = out.content.as_ref().unwrap();
    let (style_final, content_final) = (c["final_style"].as_f64().unwrap(), c["final_content"].as_f64().unwrap());
    // Without the content term (weight 0, same start) the stripes fade much more.
    let (_, r0) = run(0.0, "out0");
    eprintln!("style {style0:.4e} -> {style_final:.4e} ({:.1}x), content {content_final:.4e}, correlation {r:.3} (weight 0: {r0:.3})", style0 / style_final);
    assert!(content_final > 0.0);
    // The style loss falls by a factor ≥ 8 in 30 steps (measured: 14.9×; 66× at weight 1e3) …
    assert!(style_final < style0 / 8.0, "style loss {style0:.4e} -> {style_final:.4e}");
    // … while the texture keeps the stripes (measured luminance correlation 0.773), better
    // than without the content term (measured 0.695).
    assert!(r > 0.72, "luminance correlation with the content {r:.3}");
    assert!(r > r0 + 0.04, "the content term keeps the content: correlation {r:.3}, without it {r0:.3}");
}

#[test]
fn resume_fingerprint_includes_the_content() {
    let Some(weights) = default_weights() else { return };
    let dir = tempfile::tempdir().unwrap();
    let mesh = unwrap_mesh(&cube(1, false), &UnwrapOptions { resolution: 64, ..Default::default() }).unwrap().mesh;
    let tables = write_tables(&mesh, 64, dir.path());
    let pre = Precompute::open(&tables).unwrap();
    let paint_img = |k: f32| {
        let texels: Vec<f32> = painted_texels(&pre).iter().map(|v| v * k).collect();
        surftex::synth::image_io::dilated_texture(&pre.tables(), &texels)
    };
    let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
    write_png(&a, &paint_img(1.0));
    write_png(&b, &paint_img(0.5));
    let opts = |src: &Path, weight: f64, steps: usize| {
        let mut o = surftex::synth::Options::new(tables.clone(), asset("styles/pebbles.jpg"), weights.clone(), dir.path().join("out"));
        o.steps = steps;
        o.style_scale = 0.25;
        o.resume = true;
        o.layers = surftex::engine::LayerSet::Named(content::STYLE_LAYERS.map(String::from).to_vec());
        o.content = Some(surftex::synth::ContentOptions { source: Source::Layout(src.to_path_buf()), weight, layers: vec![content::CONTENT_LAYER.into()] });
        o
    };
    let first = surftex::synth::run(&opts(&a, 1e3, 2)).unwrap();
    assert_eq!(first.steps_run, 2);
    // Same content and settings: continues, and loss.csv keeps the parts of the resumed steps.
    let resumed = surftex::synth::run(&opts(&a, 1e3, 3)).unwrap();
    assert_eq!(resumed.steps_run, 1);
    let csv = std::fs::read_to_string(&resumed.loss_csv).unwrap();
    assert_eq!(csv.lines().count(), 4);
    assert!(csv.lines().all(|l| l.split(',').count() == 5));
    // Another content image, or another weight: another run, refused.
    for o in [opts(&b, 1e3, 4), opts(&a, 2e3, 4)] {
        let e = surftex::synth::run(&o).unwrap_err();
        assert!(matches!(e, surftex::Error::Input { .. }) && e.to_string().contains("another run"), "{e}");
    }
}
