//! Measures of a written texture on its mesh, for tests, benchmarks and `inspect`:
//!
//! - [`seam`]: the colour step across UV seams against the step inside charts (the seam ratio);
//! - [`dots`]: the shape and size spread of the dots a dot exemplar produced on the surface.
//!   [`dot_exemplar`] generates its exemplar.
//!
//! See docs/measures.md.

pub mod dot_exemplar;
pub mod dots;
pub mod seam;

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::synth::image_io::Rgb;
use glam::{DVec2, DVec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The textured mesh of a synth output (its directory, whose `mesh.glb` is read, or any GLB or
/// glTF with a base-colour texture and TEXCOORD_0): the mesh welded by position (corners with
/// bit-equal positions share a vertex, keeping their own UVs) and the texture in [0, 1].
pub fn load_textured(path: &Path) -> Result<(Mesh, Rgb, PathBuf)> {
    let file = if path.is_dir() { path.join("mesh.glb") } else { path.to_path_buf() };
    if !file.is_file() {
        return Err(Error::input(path, "not a synth output directory (no mesh.glb) or a GLB file"));
    }
    let scene = crate::render::scene::load_gltf(&file)?;
    if !scene.has_uvs {
        return Err(Error::input(&file, "has no texture coordinates (TEXCOORD_0)"));
    }
    let Some(tex) = scene.texture.as_ref() else {
        return Err(Error::input(&file, "has no base-colour texture"));
    };
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut positions = Vec::new();
    let vertex_of: Vec<u32> = scene
        .vertices
        .iter()
        .map(|v| {
            let k = v.position.map(f32::to_bits);
            *index.entry(k).or_insert_with(|| {
                positions.push(DVec3::new(v.position[0] as f64, v.position[1] as f64, v.position[2] as f64));
                positions.len() as u32 - 1
            })
        })
        .collect();
    let uvs: Vec<DVec2> = scene.vertices.iter().map(|v| DVec2::new(v.uv[0] as f64, v.uv[1] as f64)).collect();
    let tris: Vec<[u32; 3]> = scene.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    if tris.iter().flatten().any(|&i| i as usize >= vertex_of.len()) {
        return Err(Error::input(&file, "has a vertex index out of range"));
    }
    let mesh = Mesh {
        positions,
        triangles: tris.iter().map(|t| t.map(|i| vertex_of[i as usize])).collect(),
        uvs,
        uv_triangles: tris,
    };
    let img = Rgb {
        width: tex.width() as usize,
        height: tex.height() as usize,
        data: tex.pixels().flat_map(|p| [p[0], p[1], p[2]].map(|c| c as f32 / 255.0)).collect(),
    };
    Ok((mesh, img, file))
}

/// The seam measure of a synth output directory or a textured GLB (for `inspect`).
pub fn seam_of_output(path: &Path) -> Result<serde_json::Value> {
    let (mesh, img, file) = load_textured(path)?;
    let topo = mesh.topology();
    let m = seam::measure(&mesh, &topo.links, &img);
    let mut j = m.json();
    j["file"] = serde_json::json!(file);
    j["texture"] = serde_json::json!([img.width, img.height]);
    Ok(j)
}
