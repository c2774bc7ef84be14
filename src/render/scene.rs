//! What the rasterizer draws: an indexed triangle list of f32 vertices (position, normal, UV with
//! v up, as in `Mesh::uvs`), read from a GLB/glTF (node transforms applied, base-colour texture
//! and factor kept) or an OBJ.

use crate::error::{Error, Result};
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// One vertex as the vertex buffer holds it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    /// OBJ convention: v up (the shader flips it to address image rows).
    pub uv: [f32; 2],
}

/// A decoded base-colour image, 8-bit sRGB RGBA, row 0 at the top.
pub type Image = image::RgbaImage;

/// A renderable mesh.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    /// Whether the source carried texture coordinates (a texture needs them).
    pub has_uvs: bool,
    /// The base-colour texture embedded in (or referenced by) the source, if any.
    pub texture: Option<Image>,
    /// The material's base-colour factor (linear RGB), 1 when the source has none.
    pub base_color: [f32; 3],
    /// Texture wrapping along u and v (the glTF sampler's; repeat otherwise).
    pub wrap: [Wrap; 2],
}

/// How texture coordinates outside [0,1] are mapped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    #[default]
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

impl From<gltf::texture::WrappingMode> for Wrap {
    fn from(m: gltf::texture::WrappingMode) -> Wrap {
        match m {
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
            gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        }
    }
}

impl Scene {
    /// Bounding sphere: centre of the axis-aligned box and the farthest vertex from it. Not the
    /// minimal sphere, but it always encloses the mesh, which is what framing needs.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for &i in &self.indices {
            let p = Vec3::from(self.vertices[i as usize].position);
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let c = 0.5 * (lo + hi);
        let r = self
            .indices
            .iter()
            .map(|&i| Vec3::from(self.vertices[i as usize].position).distance(c))
            .fold(0.0f32, f32::max);
        (c, r)
    }

    /// Reject what cannot be rendered: no triangles, non-finite values, bad indices, no extent.
    fn check(self, path: &Path) -> Result<Self> {
        if self.indices.is_empty() {
            return Err(Error::input(path, "mesh has no triangles"));
        }
        for v in &self.vertices {
            if v.position.iter().chain(&v.normal).chain(&v.uv).any(|x| !x.is_finite()) {
                return Err(Error::input(path, "mesh has a non-finite vertex (NaN or infinity)"));
            }
        }
        if self.indices.iter().any(|&i| i as usize >= self.vertices.len()) {
            return Err(Error::input(path, "mesh has a vertex index out of range"));
        }
        let (_, r) = self.bounding_sphere();
        if !(r > 0.0) {
            return Err(Error::input(path, "mesh is degenerate (all vertices at one point)"));
        }
        Ok(self)
    }
}

/// Load a GLB or glTF file: every triangle primitive of the default scene (or of every node
/// when there is no scene), world transforms applied.
pub fn load_gltf(path: &Path) -> Result<Scene> {
    let (doc, buffers, images) =
        gltf::import(path).map_err(|e| Error::input(path, format!("cannot read glTF: {e}")))?;
    let mut scene = Scene { base_color: [1.0; 3], has_uvs: true, ..Default::default() };
    let mut texture_index: Option<usize> = None;
    let mut any_normals_missing = false;
    let mut stack: Vec<(gltf::Node, Mat4)> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().map(|n| (n, Mat4::IDENTITY)).collect(),
        None => doc.nodes().map(|n| (n, Mat4::IDENTITY)).collect(),
    };
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for child in node.children() {
            stack.push((child, world));
        }
        let Some(mesh) = node.mesh() else { continue };
        let normal_m = Mat3::from_mat4(world).inverse().transpose();
        let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                eprintln!("render: {}: skipping a non-triangle primitive", path.display());
                continue;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(positions) = reader.read_positions() else { continue };
            let positions: Vec<[f32; 3]> = positions.collect();
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|n| n.collect());
            let uvs: Option<Vec<[f32; 2]>> = reader.read_tex_coords(0).map(|t| t.into_f32().collect());
            let pbr = prim.material().pbr_metallic_roughness();
            if let Some(info) = pbr.base_color_texture() {
                if info.tex_coord() != 0 {
                    eprintln!("render: {}: base-colour texture uses TEXCOORD_{}; sampling TEXCOORD_0", path.display(), info.tex_coord());
                }
                let idx = info.texture().source().index();
                match texture_index {
                    None => {
                        texture_index = Some(idx);
                        let sampler = info.texture().sampler();
                        scene.wrap = [sampler.wrap_s().into(), sampler.wrap_t().into()];
                    }
                    Some(t) if t != idx => eprintln!(
                        "render: {}: primitives use different base-colour images; rendering all with image {t}",
                        path.display()
                    ),
                    _ => {}
                }
                let f = pbr.base_color_factor();
                scene.base_color = [f[0], f[1], f[2]];
            } else if texture_index.is_none() {
                let f = pbr.base_color_factor();
                scene.base_color = [f[0], f[1], f[2]];
            }
            let base = scene.vertices.len() as u32;
            if uvs.is_none() {
                scene.has_uvs = false;
            }
            if normals.is_none() {
                any_normals_missing = true;
            }
            for (k, p) in positions.iter().enumerate() {
                let position = world.transform_point3(Vec3::from(*p)).to_array();
                let normal = normals
                    .as_ref()
                    .and_then(|n| n.get(k))
                    .map(|n| (normal_m * Vec3::from(*n)).normalize_or_zero().to_array())
                    .unwrap_or([0.0; 3]);
                // glTF texcoords have t down; ours have v up.
                let uv = uvs.as_ref().and_then(|t| t.get(k)).map(|t| [t[0], 1.0 - t[1]]).unwrap_or([0.0; 2]);
                scene.vertices.push(Vertex { position, normal, uv });
            }
            let idx: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            for tri in idx.chunks_exact(3) {
                if tri.iter().any(|&i| i as usize >= positions.len()) {
                    return Err(Error::input(path, "primitive has a vertex index out of range"));
                }
                let [a, b, c] = [tri[0] + base, tri[1] + base, tri[2] + base];
                if mirrored {
                    scene.indices.extend_from_slice(&[a, c, b]);
                } else {
                    scene.indices.extend_from_slice(&[a, b, c]);
                }
            }
        }
    }
    if let Some(t) = texture_index {
        let img = images.get(t).ok_or_else(|| Error::input(path, "base-colour texture image missing"))?;
        scene.texture = Some(gltf_image_to_rgba(img).map_err(|m| Error::input(path, m))?);
    }
    if any_normals_missing || scene.vertices.iter().any(|v| v.normal == [0.0; 3]) {
        fill_missing_normals(&mut scene);
    }
    scene.check(path)
}

fn gltf_image_to_rgba(img: &gltf::image::Data) -> std::result::Result<Image, String> {
    use gltf::image::Format;
    let (w, h) = (img.width, img.height);
    let px = &img.pixels;
    let n = (w * h) as usize;
    let rgba: Vec<u8> = match img.format {
        Format::R8G8B8A8 => px.clone(),
        Format::R8G8B8 => px.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect(),
        Format::R8G8 => px.chunks_exact(2).flat_map(|c| [c[0], c[0], c[0], c[1]]).collect(),
        Format::R8 => px.iter().flat_map(|&c| [c, c, c, 255]).collect(),
        Format::R16G16B16A16 => px.chunks_exact(8).flat_map(|c| [c[1], c[3], c[5], c[7]]).collect(),
        Format::R16G16B16 => px.chunks_exact(6).flat_map(|c| [c[1], c[3], c[5], 255]).collect(),
        other => return Err(format!("unsupported base-colour image format {other:?}")),
    };
    if rgba.len() != n * 4 {
        return Err("base-colour image has the wrong size".into());
    }
    Image::from_raw(w, h, rgba).ok_or_else(|| "base-colour image has the wrong size".into())
}

/// Load an OBJ through the shared mesh loader (welded, cleaned, UVs per corner).
pub fn load_obj(path: &Path) -> Result<Scene> {
    let mesh = crate::mesh::load(path)?;
    from_mesh(&mesh).check(path)
}

/// Build a scene from the shared mesh model (welded positions, per-corner UVs).
pub fn from_mesh(mesh: &crate::mesh::Mesh) -> Scene {
    let mut scene = Scene { base_color: [1.0; 3], has_uvs: mesh.has_uvs(), ..Default::default() };
    for (f, t) in mesh.triangles.iter().enumerate() {
        for c in 0..3 {
            let p = mesh.positions[t[c] as usize].as_vec3();
            let uv = if scene.has_uvs { mesh.uvs[mesh.uv_triangles[f][c] as usize].as_vec2() } else { Vec2::ZERO };
            scene.indices.push(scene.vertices.len() as u32);
            scene.vertices.push(Vertex { position: p.to_array(), normal: [0.0; 3], uv: uv.to_array() });
        }
    }
    fill_missing_normals(&mut scene);
    scene
}

/// Faces meeting at a vertex at more than this angle keep a sharp edge between them.
pub const CREASE_DEG: f64 = 60.0;

/// Give vertices without a normal a crease-aware one: each corner averages (area-weighted) the
/// faces around its position whose normal lies within [`CREASE_DEG`] of its own face's, so that
/// smooth surfaces shade smoothly while the edges of CAD-like meshes stay sharp. Positions are
/// grouped exactly, so a UV seam (split vertices) does not show as a crease. Vertices are then
/// rebuilt, one per distinct (position, normal, uv) in corner order: deterministic, and shared
/// corners are shaded once per view.
fn fill_missing_normals(scene: &mut Scene) {
    let key = |p: [f32; 3]| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
    let mut slot: HashMap<[u32; 3], u32> = HashMap::new();
    let group: Vec<u32> = scene
        .vertices
        .iter()
        .map(|v| {
            let n = slot.len() as u32;
            *slot.entry(key(v.position)).or_insert(n)
        })
        .collect();
    let tris: Vec<[u32; 3]> = scene.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    // f64 face normals (area-weighted, i.e. unnormalized) and the faces around each position.
    let face_n: Vec<glam::DVec3> = tris
        .iter()
        .map(|t| {
            let p = t.map(|i| Vec3::from(scene.vertices[i as usize].position).as_dvec3());
            (p[1] - p[0]).cross(p[2] - p[0])
        })
        .collect();
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); slot.len()];
    for (f, t) in tris.iter().enumerate() {
        for &i in t {
            let g = group[i as usize] as usize;
            if around[g].last() != Some(&(f as u32)) {
                around[g].push(f as u32);
            }
        }
    }
    let cos_crease = CREASE_DEG.to_radians().cos();
    let mut vertices = Vec::with_capacity(scene.vertices.len());
    let mut index_of: HashMap<[u32; 8], u32> = HashMap::with_capacity(scene.vertices.len());
    let mut indices = Vec::with_capacity(scene.indices.len());
    for (f, t) in tris.iter().enumerate() {
        let own = face_n[f].normalize_or_zero();
        for &i in t {
            let mut v = scene.vertices[i as usize];
            if v.normal == [0.0; 3] {
                let mut acc = glam::DVec3::ZERO;
                for &g in &around[group[i as usize] as usize] {
                    let n = face_n[g as usize];
                    if own == glam::DVec3::ZERO || n.normalize_or_zero().dot(own) >= cos_crease {
                        acc += n;
                    }
                }
                let n = acc.normalize_or_zero();
                v.normal = if n == glam::DVec3::ZERO { [0.0, 1.0, 0.0] } else { n.as_vec3().to_array() };
            }
            let k = [
                v.position[0].to_bits(),
                v.position[1].to_bits(),
                v.position[2].to_bits(),
                v.normal[0].to_bits(),
                v.normal[1].to_bits(),
                v.normal[2].to_bits(),
                v.uv[0].to_bits(),
                v.uv[1].to_bits(),
            ];
            let next = vertices.len() as u32;
            let id = *index_of.entry(k).or_insert(next);
            if id == next {
                vertices.push(v);
            }
            indices.push(id);
        }
    }
    scene.vertices = vertices;
    scene.indices = indices;
}
