//! Rendering through the real wgpu path (lavapipe when there is no GPU): known colours at known
//! pixels, depth, back faces, lighting, mip filtering, determinism, the golden image, GLB/OBJ
//! inputs and the `render` binary's contract.

mod render_fixtures;

use glam::Vec3;
use image::RgbImage;
use render_fixtures::*;
use surftex::render::{self, camera, mips, scene, Gpu, Lighting, Options, Prepared};

fn opts(views: u32, size: u32, lighting: Lighting) -> Options {
    Options { views, size, elevation_deg: 0.0, lighting, background: [10, 20, 30], supersample: 1 }
}

fn px(img: &RgbImage, x: f32, y: f32) -> [u8; 3] {
    img.get_pixel(x as u32, y as u32).0
}

#[test]
fn quad_has_its_texture_colours_at_known_pixels_front_and_back() {
    let gpu = Gpu::new().expect("an adapter (install mesa-vulkan-drivers)");
    let mut s = quad(1.0, 0.0);
    s.texture = Some(quadrants(8));
    let o = opts(4, 64, Lighting::Unlit);
    let prepared = Prepared::new(&gpu, &s, &o);
    let views = prepared.render(s.texture.as_ref(), &o).unwrap();
    let cams = prepared.cameras();
    // uv (u, v) of the quad is world (2u − 1, 2v − 1, 0); image quadrant centres sit at
    // u, v ∈ {0.25, 0.75}, v up: the top-left quadrant (red) is around world (−0.5, 0.5).
    let probes = [(-0.5, 0.5, RED), (0.5, 0.5, GREEN), (-0.5, -0.5, BLUE), (0.5, -0.5, YELLOW)];
    for (view, name) in [(0usize, "front"), (2, "back")] {
        for (x, y, colour) in probes {
            let (sx, sy, _) = cams[view].project(Vec3::new(x, y, 0.0), 64);
            let got = px(&views[view], sx, sy);
            assert!(close(got, colour, 2), "{name} view at world ({x}, {y}) -> pixel ({sx}, {sy}): {got:?}, expected {colour:?}");
        }
    }
    // The front view sees red on the left, the back view (mirrored) on the right.
    let (fx, _, _) = cams[0].project(Vec3::new(-0.5, 0.5, 0.0), 64);
    let (bx, _, _) = cams[2].project(Vec3::new(-0.5, 0.5, 0.0), 64);
    assert!(fx < 32.0 && bx > 32.0, "front x {fx}, back x {bx}");
    // Outside the quad: background; edge-on (view 1): a sliver at most.
    assert_eq!(px(&views[0], 1.0, 1.0), [10, 20, 30]);
    let covered = views[1].pixels().filter(|p| p.0 != [10, 20, 30]).count();
    assert!(covered <= 64 * 2, "edge-on quad covers {covered} pixels");
}

#[test]
fn camera_frames_the_bounding_sphere_and_views_go_around_the_vertical_axis() {
    let cams = camera::orbit(Vec3::new(1.0, 2.0, 3.0), 2.0, 8, 30.0);
    assert_eq!(cams.len(), 8);
    for (i, c) in cams.iter().enumerate() {
        let d = c.eye - Vec3::new(1.0, 2.0, 3.0);
        let el = (d.y / d.length()).asin().to_degrees();
        assert!((el - 30.0).abs() < 1e-3, "view {i} elevation {el}");
        let az = d.x.atan2(d.z).to_degrees().rem_euclid(360.0);
        assert!((az - 45.0 * i as f32).abs() < 1e-3 || (i == 0 && az > 359.99), "view {i} azimuth {az}");
        // The sphere's extreme points along the camera's right and up axes stay inside the frame.
        let inv = c.view.inverse();
        for axis in [Vec3::X, Vec3::Y, -Vec3::X, -Vec3::Y] {
            let p = Vec3::new(1.0, 2.0, 3.0) + inv.transform_vector3(axis) * 2.0;
            let (x, y, z) = c.project(p, 100);
            assert!((0.0..100.0).contains(&x) && (0.0..100.0).contains(&y) && (0.0..1.0).contains(&z), "view {i}: {x} {y} {z}");
        }
    }
}

#[test]
fn cameras_straight_above_and_below_still_turn_with_the_view_index() {
    for el in [90.0f32, -90.0] {
        let cams = camera::orbit(Vec3::ZERO, 1.0, 4, el);
        for c in &cams {
            assert!(c.view_proj().to_cols_array().iter().all(|x| x.is_finite()), "elevation {el}");
            let (x, y, _) = c.project(Vec3::ZERO, 100);
            assert!((x - 50.0).abs() < 1e-3 && (y - 50.0).abs() < 1e-3);
        }
        // A point off-axis lands in a different place in each view.
        let p: Vec<(f32, f32)> = cams.iter().map(|c| { let (x, y, _) = c.project(Vec3::new(0.5, 0.0, 0.0), 100); (x, y) }).collect();
        assert!(p.windows(2).all(|w| (w[0].0 - w[1].0).abs() + (w[0].1 - w[1].1).abs() > 1.0), "{p:?}");
    }
}

#[test]
fn depth_test_keeps_the_nearer_surface_whatever_the_draw_order() {
    let gpu = Gpu::new().unwrap();
    // A small red quad in front of a large blue one, drawn first: without depth testing the
    // blue one would cover it.
    let mut s = quad(0.5, 0.5);
    let back = quad(1.0, -0.5);
    let n = s.vertices.len() as u32;
    for v in &mut s.vertices {
        v.uv = [0.25, 0.75]; // red quadrant
    }
    let mut b = back.vertices.clone();
    for v in &mut b {
        v.uv = [0.75, 0.25]; // yellow quadrant
    }
    s.vertices.extend(b);
    s.indices.extend(back.indices.iter().map(|i| i + n));
    let o = opts(1, 64, Lighting::Unlit);
    let views = render::render_scene(&gpu, &s, Some(&quadrants(8)), &o).unwrap();
    assert!(close(views[0].get_pixel(32, 32).0, RED, 2), "{:?}", views[0].get_pixel(32, 32));
    let cams = camera::orbit(s.bounding_sphere().0, s.bounding_sphere().1, 1, 0.0);
    let (x, y, _) = cams[0].project(Vec3::new(0.8, 0.8, -0.5), 64);
    assert!(close(px(&views[0], x, y), YELLOW, 2), "{:?}", px(&views[0], x, y));
}

#[test]
fn lambert_lights_back_faces_with_the_flipped_normal() {
    let gpu = Gpu::new().unwrap();
    let s = quad(1.0, 0.0);
    let o = opts(4, 32, Lighting::Lambert);
    let prepared = Prepared::new(&gpu, &s, &o);
    let views = prepared.render(None, &o).unwrap();
    let cams = prepared.cameras();
    for view in [0usize, 2] {
        // The normal facing this camera: +Z from the front, −Z (flipped) from the back.
        let n = if view == 0 { Vec3::Z } else { -Vec3::Z };
        let shade = render::AMBIENT + (1.0 - render::AMBIENT) * n.dot(cams[view].light_dir()).max(0.0);
        let want = mips::linear_to_srgb(shade);
        let got = views[view].get_pixel(16, 16).0;
        assert!(got.iter().all(|&c| (c as i32 - want as i32).abs() <= 2), "view {view}: {got:?}, expected {want}");
        assert!(want > 200, "the headlight faces the camera: {want}");
    }
}

#[test]
fn minified_fine_checker_is_filtered_to_its_linear_mean() {
    let gpu = Gpu::new().unwrap();
    let mut s = quad(1.0, 0.0);
    s.texture = Some(fine_checker(512));
    // 512 texels onto ~42 pixels: about mip level 3.6; trilinear from a linear-light chain
    // gives 50 % linear grey = sRGB 188 everywhere, a point-sampled or unmipmapped texture
    // would alias into black and white.
    let o = opts(1, 64, Lighting::Unlit);
    let views = render::render_scene(&gpu, &s, None, &o).unwrap();
    for y in 20..44 {
        for x in 20..44 {
            let p = views[0].get_pixel(x, y).0;
            assert!(p.iter().all(|&c| (c as i32 - 188).abs() <= 4), "pixel ({x}, {y}) = {p:?}");
        }
    }
}

#[test]
fn same_input_gives_identical_bytes() {
    let gpu = Gpu::new().unwrap();
    let s = cube_scene();
    let mut o = opts(3, 48, Lighting::Lambert);
    o.elevation_deg = 25.0;
    o.supersample = 2;
    let a = render::render_scene(&gpu, &s, Some(&pattern(64)), &o).unwrap();
    let b = render::render_scene(&gpu, &s, Some(&pattern(64)), &o).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.as_raw(), y.as_raw());
    }
}

/// Golden image of the whole path (GLB with embedded texture, node transform, lighting,
/// supersampling, sheet). `SURFTEX_BLESS=1` rewrites it.
#[test]
fn textured_cube_glb_matches_the_golden_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("cube.glb");
    std::fs::write(&glb, cube_glb(&pattern(64), [3.0, -1.0, 2.0])).unwrap();
    let gpu = Gpu::new().unwrap();
    let s = scene::load_gltf(&glb).unwrap();
    let o = Options { views: 4, size: 64, elevation_deg: 30.0, lighting: Lighting::Lambert, background: [255, 255, 255], supersample: 2 };
    let views = render::render_scene(&gpu, &s, None, &o).unwrap();
    let sheet = render::sheet::grid(&views, o.background);
    let golden = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/render_cube.png");
    if std::env::var_os("SURFTEX_BLESS").is_some() {
        sheet.save(&golden).unwrap();
    }
    let want = image::open(&golden).expect("golden image (SURFTEX_BLESS=1 writes it)").to_rgb8();
    assert_eq!(want.dimensions(), sheet.dimensions());
    // Tolerance for other rasterizers: rounding and edge coverage may differ, so a few pixels
    // may be far off, the image as a whole must not.
    let diffs: Vec<i32> = sheet.as_raw().iter().zip(want.as_raw()).map(|(a, b)| (*a as i32 - *b as i32).abs()).collect();
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    let far = diffs.iter().filter(|&&d| d > 24).count();
    assert!(mean < 1.0 && far * 100 < diffs.len(), "mean abs diff {mean:.3}, {far} channels off by > 24");
}

#[test]
fn glb_reloads_with_transform_uvs_and_texture() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("cube.glb");
    let tex = quadrants(16);
    std::fs::write(&glb, cube_glb(&tex, [3.0, -1.0, 2.0])).unwrap();
    let s = scene::load_gltf(&glb).unwrap();
    assert_eq!(s.indices.len(), 36);
    assert_eq!(s.texture.as_ref().unwrap(), &tex);
    let (c, r) = s.bounding_sphere();
    assert!((c - Vec3::new(3.0, -1.0, 2.0)).length() < 1e-6 && (r - 3f32.sqrt()).abs() < 1e-5);
    // UVs back in v-up convention: the +Z face's top-left corner (−1, 1) has uv (0, 1).
    let tl = s.vertices.iter().find(|v| v.position == [2.0, 0.0, 3.0] && v.normal == [0.0, 0.0, 1.0]).unwrap();
    assert_eq!(tl.uv, [0.0, 1.0]);
}

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_render"))
}

#[test]
fn cli_renders_a_synth_directory_and_prints_one_json_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mesh.glb"), cube_glb(&pattern(32), [0.0; 3])).unwrap();
    let out = bin().arg(dir.path()).args(["--views", "3", "--size", "32", "--background", "#336699"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(stdout.lines().count(), 1);
    let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let views = j["views"].as_array().unwrap();
    assert_eq!(views.len(), 3);
    assert!(views[2].as_str().unwrap().ends_with("views/view_02.png"));
    let sheet = image::open(j["sheet"].as_str().unwrap()).unwrap().to_rgb8();
    assert_eq!(sheet.dimensions(), (96, 32));
    assert_eq!(sheet.get_pixel(0, 0).0, [0x33, 0x66, 0x99]);
    let names: Vec<String> = std::fs::read_dir(dir.path().join("views")).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| !n.starts_with(".tmp")), "{names:?}");
    // A second run (a new process, a new device) writes the same bytes.
    let first = std::fs::read(dir.path().join("views/sheet.png")).unwrap();
    let again = bin().arg(dir.path()).args(["--views", "3", "--size", "32", "--background", "#336699"]).output().unwrap();
    assert!(again.status.success());
    assert_eq!(std::fs::read(dir.path().join("views/sheet.png")).unwrap(), first);
}

#[test]
fn cli_compare_puts_one_labelled_row_per_texture() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("quad.obj");
    std::fs::write(&obj, QUAD_OBJ).unwrap();
    let red = dir.path().join("red.png");
    let blue = dir.path().join("blue.png");
    image::RgbaImage::from_pixel(4, 4, image::Rgba(RED)).save(&red).unwrap();
    image::RgbaImage::from_pixel(4, 4, image::Rgba(BLUE)).save(&blue).unwrap();
    let out = dir.path().join("cmp");
    let o = bin()
        .arg(&obj)
        .arg("--compare")
        .args([&red, &blue])
        .args(["--views", "2", "--size", "64", "--elevation", "0", "--lighting", "unlit", "--background", "255,255,255", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["views"].as_array().unwrap().len(), 2);
    let sheet = image::open(j["sheet"].as_str().unwrap()).unwrap().to_rgb8();
    // Two rows of 64-pixel tiles, each under a label strip (8 px font, 2 px margins).
    let strip = 12;
    assert_eq!(sheet.dimensions(), (128, 2 * (64 + strip)));
    assert!(close(sheet.get_pixel(32, strip + 32).0, RED, 2));
    assert!(close(sheet.get_pixel(96, strip + 32).0, RED, 2));
    assert!(close(sheet.get_pixel(32, 2 * strip + 64 + 32).0, BLUE, 2));
    // The labels are drawn: dark ink in each strip.
    for top in [0, 64 + strip] {
        let ink = (top..top + strip).flat_map(|y| (0..128).map(move |x| (x, y))).filter(|&(x, y)| sheet.get_pixel(x, y).0 == [0, 0, 0]).count();
        assert!(ink > 20, "label strip at {top}: {ink} ink pixels");
    }
}

#[test]
fn cli_bad_inputs_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("quad.obj");
    std::fs::write(&obj, QUAD_OBJ).unwrap();
    let nouv = dir.path().join("nouv.obj");
    std::fs::write(&nouv, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let junk = dir.path().join("junk.glb");
    std::fs::write(&junk, b"not a glb").unwrap();
    let tex = dir.path().join("t.png");
    image::RgbaImage::from_pixel(2, 2, image::Rgba(RED)).save(&tex).unwrap();
    let cases: Vec<(Vec<std::ffi::OsString>, &str)> = vec![
        (vec![dir.path().join("missing.obj").into()], "missing.obj"),
        (vec![obj.clone().into()], "--texture"),
        (vec![nouv.clone().into(), "--texture".into(), tex.clone().into()], "UVs"),
        (vec![junk.clone().into()], "junk.glb"),
        (vec![obj.clone().into(), "--texture".into(), dir.path().join("none.png").into()], "none.png"),
        (vec![obj.clone().into(), "--texture".into(), tex.clone().into(), "--background".into(), "purple".into()], "--background"),
        (vec![obj.clone().into(), "--texture".into(), tex.clone().into(), "--views".into(), "0".into()], "--views"),
    ];
    for (args, needle) in cases {
        let o = bin().args(&args).arg("--out").arg(dir.path().join("out")).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("render: ")).collect();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(ours.len() == 1 && ours[0].contains(needle), "{args:?}: {err}");
    }
    assert!(!dir.path().join("out").join("sheet.png").exists());
}

#[test]
fn cli_without_any_adapter_exits_2_naming_the_package() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("quad.obj");
    std::fs::write(&obj, QUAD_OBJ).unwrap();
    let tex = dir.path().join("t.png");
    image::RgbaImage::from_pixel(2, 2, image::Rgba(RED)).save(&tex).unwrap();
    // An empty driver list hides every Vulkan ICD from the loader.
    let o = bin()
        .arg(&obj)
        .arg("--texture")
        .arg(&tex)
        .arg("--out")
        .arg(dir.path().join("out"))
        .env("WGPU_BACKEND", "vulkan")
        .env("VK_ICD_FILENAMES", dir.path().join("none.json"))
        .env("VK_DRIVER_FILES", dir.path().join("none.json"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.lines().any(|l| l.starts_with("render: ") && l.contains("mesa-vulkan-drivers")), "{err}");
}

#[test]
fn welded_cube_keeps_flat_faces_under_crease_aware_normals() {
    // The cube welded to 8 positions (as the shared OBJ loader gives it): averaged vertex
    // normals would shade each face as a gradient; crease-aware normals keep it flat.
    let (p, _, _, idx) = cube();
    let mut positions: Vec<glam::DVec3> = Vec::new();
    let mut remap = Vec::new();
    for q in &p {
        let q = glam::DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64);
        let i = positions.iter().position(|&x| x == q).unwrap_or_else(|| {
            positions.push(q);
            positions.len() - 1
        });
        remap.push(i as u32);
    }
    let mesh = surftex::mesh::Mesh {
        positions,
        triangles: idx.chunks(3).map(|t| [remap[t[0] as usize], remap[t[1] as usize], remap[t[2] as usize]]).collect(),
        uvs: vec![],
        uv_triangles: vec![],
    };
    let s = scene::from_mesh(&mesh);
    assert_eq!(s.vertices.len(), 24, "one vertex per face corner: normals split at the edges");
    let gpu = Gpu::new().unwrap();
    let o = opts(1, 64, Lighting::Lambert);
    let prepared = Prepared::new(&gpu, &s, &o);
    let views = prepared.render(None, &o).unwrap();
    let cam = prepared.cameras()[0];
    let shade = render::AMBIENT + (1.0 - render::AMBIENT) * Vec3::Z.dot(cam.light_dir()).max(0.0);
    let want = mips::linear_to_srgb(shade) as i32;
    for (x, y) in [(0.0, 0.0), (0.9, 0.9), (-0.9, 0.9), (0.9, -0.9), (-0.9, -0.9)] {
        let (sx, sy, _) = cam.project(Vec3::new(x, y, 1.0), 64);
        let got = px(&views[0], sx, sy);
        assert!(got.iter().all(|&c| (c as i32 - want).abs() <= 2), "({x}, {y}): {got:?}, expected {want}");
    }
}
