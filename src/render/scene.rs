//! What the rasterizer draws: an indexed triangle list of f32 vertices (position, normal, UV with
//! v up, as in `Mesh::uvs`), read from a GLB/glTF (node transforms applied, base-colour texture
//! and factor kept) or an OBJ.

use crate::error::{Error, Result};
use glam::{Vec2, Vec3};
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
    /// What the reader noticed and the user should hear (`<file>: <note>`); the stage tells them.
    pub notes: Vec<String>,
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

/// Load a GLB or glTF file through the one glTF reader ([`crate::mesh::gltf::read`]): every
/// triangle primitive (triangles, strips, fans) of the default scene, world transforms applied,
/// the file's normals where every primitive has them, the base-colour image, factor and
/// sampler. Malformed files and files over the limits are input errors (exit 2).
pub fn load_gltf(path: &Path) -> Result<Scene> {
    let bytes = std::fs::read(path).map_err(|e| Error::input(path, format!("cannot read glTF: {e}")))?;
    let base = path.parent().map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p });
    gltf_from_bytes(&bytes, path, base)
}

/// [`load_gltf`] on bytes already read (`path` names them in errors; `base` resolves external
/// buffers and images). What the fuzz tests call.
pub fn gltf_from_bytes(bytes: &[u8], path: &Path, base: Option<&Path>) -> Result<Scene> {
    let limits = crate::limits::Limits::from_env()?;
    // Third-party code fed untrusted bytes: a panic left inside it is a malformed file to us
    // (the reader validates first; this is the last resort, as for the mesh loaders).
    let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| crate::mesh::gltf::read(bytes, path, base, &limits, true)));
    let g = match read {
        Ok(r) => r?,
        Err(_) => return Err(Error::input(path, "malformed glTF file (the parser gave up)")),
    };
    let raw = &g.raw;
    let has_uvs = !raw.uv_triangles.is_empty();
    let f = g.base_colour.factor;
    let mut scene = Scene {
        base_color: [f[0], f[1], f[2]],
        has_uvs,
        texture: g.base_colour.image.clone(),
        wrap: [g.base_colour.wrap[0].into(), g.base_colour.wrap[1].into()],
        notes: g.notes.iter().map(|n| format!("{}: {n}", path.display())).collect(),
        ..Default::default()
    };
    // One vertex per corner; fill_missing_normals then merges equal (position, normal, uv).
    for (k, t) in raw.triangles.iter().enumerate() {
        for c in 0..3 {
            let p = raw.positions[t[c] as usize];
            let normal = g.normals.as_ref().map_or([0.0; 3], |n| n[t[c] as usize].as_vec3().to_array());
            let uv = if has_uvs { raw.uvs[raw.uv_triangles[k][c] as usize].as_vec2().to_array() } else { [0.0; 2] };
            scene.indices.push(scene.vertices.len() as u32);
            scene.vertices.push(Vertex { position: p.as_vec3().to_array(), normal, uv });
        }
    }
    fill_missing_normals(&mut scene);
    scene.check(path)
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
