//! Fixtures for the render tests, built in code: textured quads and cubes as `Scene`s, GLBs and
//! OBJs, and small procedural textures.
#![allow(dead_code)]

use image::{Rgba, RgbaImage};
use serde_json::json;
use surftex::render::scene::{Scene, Vertex};

pub const RED: [u8; 4] = [255, 0, 0, 255];
pub const GREEN: [u8; 4] = [0, 255, 0, 255];
pub const BLUE: [u8; 4] = [0, 0, 255, 255];
pub const YELLOW: [u8; 4] = [255, 255, 0, 255];

/// `n`×`n` texture, its quadrants (as seen in the image, row 0 on top) red, green / blue, yellow.
pub fn quadrants(n: u32) -> RgbaImage {
    RgbaImage::from_fn(n, n, |x, y| {
        Rgba(match (x < n / 2, y < n / 2) {
            (true, true) => RED,
            (false, true) => GREEN,
            (true, false) => BLUE,
            (false, false) => YELLOW,
        })
    })
}

/// A 1-texel black/white checker.
pub fn fine_checker(n: u32) -> RgbaImage {
    RgbaImage::from_fn(n, n, |x, y| if (x + y) % 2 == 0 { Rgba([0, 0, 0, 255]) } else { Rgba([255; 4]) })
}

/// Smooth gradients with a coarse checker, for the golden image.
pub fn pattern(n: u32) -> RgbaImage {
    RgbaImage::from_fn(n, n, |x, y| {
        let c = ((x * 8 / n) + (y * 8 / n)) % 2;
        let r = (x * 255 / (n - 1)) as u8;
        let g = (y * 255 / (n - 1)) as u8;
        Rgba([r, g, if c == 0 { 40 } else { 220 }, 255])
    })
}

fn v(p: [f32; 3], n: [f32; 3], uv: [f32; 2]) -> Vertex {
    Vertex { position: p, normal: n, uv }
}

/// The square [-h,h]² in the plane z = `z`, facing +Z, UVs (v up) spanning [0,1]².
pub fn quad(h: f32, z: f32) -> Scene {
    let n = [0.0, 0.0, 1.0];
    Scene {
        vertices: vec![
            v([-h, -h, z], n, [0.0, 0.0]),
            v([h, -h, z], n, [1.0, 0.0]),
            v([h, h, z], n, [1.0, 1.0]),
            v([-h, h, z], n, [0.0, 1.0]),
        ],
        indices: vec![0, 1, 2, 0, 2, 3],
        has_uvs: true,
        texture: None,
        base_color: [1.0; 3],
        wrap: Default::default(),
        notes: Vec::new(),
    }
}

/// Unit cube [-1,1]³, 24 vertices, each face mapping the whole texture, counter-clockwise
/// from outside, the texture upright on the side faces.
pub fn cube() -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[f32; 2]>, Vec<u32>) {
    // (normal, right, up) per face: corners = n + s*right + t*up.
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    ];
    let (mut p, mut nn, mut uv, mut idx) = (vec![], vec![], vec![], vec![]);
    for (n, r, u) in faces {
        let base = p.len() as u32;
        for (s, t) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            p.push([n[0] + s * r[0] + t * u[0], n[1] + s * r[1] + t * u[1], n[2] + s * r[2] + t * u[2]]);
            nn.push(n);
            uv.push([(s + 1.0) / 2.0, (t + 1.0) / 2.0]);
        }
        idx.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    (p, nn, uv, idx)
}

pub fn cube_scene() -> Scene {
    let (p, n, uv, idx) = cube();
    Scene {
        vertices: p.iter().zip(&n).zip(&uv).map(|((p, n), uv)| v(*p, *n, *uv)).collect(),
        indices: idx,
        has_uvs: true,
        texture: None,
        base_color: [1.0; 3],
        wrap: Default::default(),
        notes: Vec::new(),
    }
}

fn png_bytes(img: &RgbaImage) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
    out
}

/// A GLB of the cube with `texture` embedded as its base colour; glTF texcoords (t = 1 − v).
/// `translation` goes on the node, to check that transforms are applied.
pub fn cube_glb(texture: &RgbaImage, translation: [f32; 3]) -> Vec<u8> {
    let (p, n, uv, idx) = cube();
    let mut bin: Vec<u8> = Vec::new();
    let mut views = vec![];
    let mut push = |bin: &mut Vec<u8>, bytes: &[u8]| {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let off = bin.len();
        bin.extend_from_slice(bytes);
        views.push(json!({"buffer": 0, "byteOffset": off, "byteLength": bytes.len()}));
    };
    push(&mut bin, bytemuck::cast_slice(&p));
    push(&mut bin, bytemuck::cast_slice(&n));
    let st: Vec<[f32; 2]> = uv.iter().map(|t| [t[0], 1.0 - t[1]]).collect();
    push(&mut bin, bytemuck::cast_slice(&st));
    push(&mut bin, bytemuck::cast_slice(&idx));
    push(&mut bin, &png_bytes(texture));
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": translation}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
            "indices": 3, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{}],
        "images": [{"bufferView": 4, "mimeType": "image/png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": p.len(), "type": "VEC3",
             "min": [-1.0 + translation[0], -1.0 + translation[1], -1.0 + translation[2]],
             "max": [1.0 + translation[0], 1.0 + translation[1], 1.0 + translation[2]]},
            {"bufferView": 1, "componentType": 5126, "count": n.len(), "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": uv.len(), "type": "VEC2"},
            {"bufferView": 3, "componentType": 5125, "count": idx.len(), "type": "SCALAR"}
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    let json = serde_json::to_vec(&doc).unwrap();
    gltf::binary::Glb {
        header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
        json: json.into(),
        bin: Some(bin.into()),
    }
    .to_vec()
    .unwrap()
}

/// An OBJ of the quad [-1,1]² at z = 0 with UVs.
pub const QUAD_OBJ: &str = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";

pub fn close(a: [u8; 3], b: [u8; 4], tol: i32) -> bool {
    (0..3).all(|c| (a[c] as i32 - b[c] as i32).abs() <= tol)
}
