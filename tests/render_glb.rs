//! The GLB that synth writes (`surftex::mesh::export::write_glb`) reloads with the gltf crate
//! with its UVs and texture intact, and renders with the texture where the UVs put it.

mod render_fixtures;

use glam::{DVec2, DVec3, Vec3};
use render_fixtures::*;
use surftex::mesh::{export, Mesh};
use surftex::render::{self, scene, Gpu, Lighting, Options, Prepared};

/// The quad [-1,1]² at z = 0 with its UVs spanning [0,1]² (v up), split along a UV seam so that
/// one welded position carries two UVs.
fn quad_mesh() -> Mesh {
    Mesh {
        positions: vec![DVec3::new(-1.0, -1.0, 0.0), DVec3::new(1.0, -1.0, 0.0), DVec3::new(1.0, 1.0, 0.0), DVec3::new(-1.0, 1.0, 0.0)],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        uvs: vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 1.0),
        ],
        uv_triangles: vec![[0, 1, 2], [4, 5, 3]],
    }
}

fn png(img: &image::RgbaImage) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
    out
}

#[test]
fn write_glb_output_reloads_with_uvs_and_texture() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mesh.glb");
    let mesh = quad_mesh();
    let tex = quadrants(16);
    export::write_glb(&path, &mesh, Some(&png(&tex))).unwrap();

    // Straight through the gltf crate: TEXCOORD_0 is v flipped, the image is ours.
    let (doc, buffers, images) = gltf::import(&path).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()].0[..]));
    let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let st: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
    let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx.len(), 6);
    for (k, &i) in idx.iter().enumerate() {
        let (f, c) = (k / 3, k % 3);
        let want_p = mesh.positions[mesh.triangles[f][c] as usize];
        let want_uv = mesh.uvs[mesh.uv_triangles[f][c] as usize];
        assert_eq!(pos[i as usize], [want_p.x as f32, want_p.y as f32, want_p.z as f32]);
        assert_eq!(st[i as usize], [want_uv.x as f32, 1.0 - want_uv.y as f32], "corner {k}");
    }
    let tex_idx = prim.material().pbr_metallic_roughness().base_color_texture().unwrap().texture().source().index();
    let img = &images[tex_idx];
    assert_eq!((img.width, img.height, img.format), (16, 16, gltf::image::Format::R8G8B8A8));
    assert_eq!(&img.pixels, tex.as_raw());

    // Through render's reader: v back up, texture and clamp wrapping kept.
    let s = scene::load_gltf(&path).unwrap();
    assert!(s.has_uvs);
    assert_eq!(s.texture.as_ref().unwrap(), &tex);
    assert_eq!(s.wrap, [scene::Wrap::ClampToEdge; 2]);
    for (k, &i) in s.indices.iter().enumerate() {
        let want_uv = mesh.uvs[mesh.uv_triangles[k / 3][k % 3] as usize];
        assert_eq!(s.vertices[i as usize].uv, [want_uv.x as f32, want_uv.y as f32]);
    }

    // And it renders with the texture where the UVs say.
    let gpu = Gpu::new().unwrap();
    let o = Options { views: 1, size: 64, elevation_deg: 0.0, lighting: Lighting::Unlit, background: [0; 3], supersample: 1 };
    let prepared = Prepared::new(&gpu, &s, &o);
    let views = prepared.render(s.texture.as_ref(), &o).unwrap();
    for (x, y, colour) in [(-0.5, 0.5, RED), (0.5, 0.5, GREEN), (-0.5, -0.5, BLUE), (0.5, -0.5, YELLOW)] {
        let (sx, sy, _) = prepared.cameras()[0].project(Vec3::new(x, y, 0.0), 64);
        let got = views[0].get_pixel(sx as u32, sy as u32).0;
        assert!(close(got, colour, 2), "({x}, {y}): {got:?}");
    }
}

#[test]
fn compare_without_input_takes_the_mesh_from_the_first_synth_directory() {
    let dir = tempfile::tempdir().unwrap();
    let mut dirs = Vec::new();
    for (name, colour) in [("pebbles", RED), ("starry", BLUE)] {
        let d = dir.path().join(name);
        std::fs::create_dir_all(&d).unwrap();
        let tex = image::RgbaImage::from_pixel(8, 8, image::Rgba(colour));
        export::write_glb(&d.join("mesh.glb"), &quad_mesh(), Some(&png(&tex))).unwrap();
        tex.save(d.join("texture.png")).unwrap();
        dirs.push(d);
    }
    let out = dir.path().join("cmp");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_render"))
        .arg("--compare")
        .args(&dirs)
        .args(["--views", "1", "--size", "32", "--lighting", "unlit", "--elevation", "0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let sheet = image::open(j["sheet"].as_str().unwrap()).unwrap().to_rgb8();
    let strip = 12;
    assert_eq!(sheet.dimensions(), (32, 2 * (32 + strip)));
    assert!(close(sheet.get_pixel(16, strip + 16).0, RED, 2));
    assert!(close(sheet.get_pixel(16, 2 * strip + 32 + 16).0, BLUE, 2));
}

#[test]
fn long_labels_keep_their_end() {
    assert_eq!(render::sheet::fit_label("out/demo/pebbles", 20), "out/demo/pebbles");
    assert_eq!(render::sheet::fit_label("out/demo/pebbles/spot/256/pebbles", 14), "...256/pebbles");
}
