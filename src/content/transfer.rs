//! Content from a textured mesh: each used texel of a precompute takes the colour of the closest
//! point of the source surface (its UV there, bilinear in the source's texture). The meshes need
//! not share triangles or UVs, only the surface (and coordinates): a model that was
//! re-unwrapped keeps its paint.
//!
//! Sources: OBJ with an MTL whose materials have `map_Kd` (each face samples its own
//! material's image), glTF/GLB with a base-colour texture (as `render` reads it: node transforms
//! applied, the base-colour factor multiplied in, the sampler's wrapping).

use super::load_image;
use crate::error::{Error, Result};
use crate::precompute::Precompute;
use crate::render::scene::Wrap;
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use rstar::{RTree, RTreeObject, AABB};
use std::path::Path;

/// A source surface with its texture(s).
pub struct Textured {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// UV (v up) per triangle corner.
    pub uvs: Vec<[DVec2; 3]>,
    /// Image of each triangle (index into `images`).
    pub image_of: Vec<u32>,
    pub images: Vec<image::Rgb32FImage>,
    pub wrap: [Wrap; 2],
}

/// One source triangle in the R*-tree.
struct Face {
    corners: [DVec3; 3],
    index: u32,
}

impl RTreeObject for Face {
    type Envelope = AABB<[f64; 3]>;
    fn envelope(&self) -> Self::Envelope {
        let [a, b, c] = self.corners;
        AABB::from_corners(a.min(b).min(c).to_array(), a.max(b).max(c).to_array())
    }
}

impl rstar::PointDistance for Face {
    fn distance_2(&self, p: &[f64; 3]) -> f64 {
        let p = DVec3::from_array(*p);
        let [a, b, c] = self.corners;
        let w = closest_on_triangle(p, a, b, c);
        (a * w[0] + b * w[1] + c * w[2]).distance_squared(p)
    }
}

/// Barycentric weights of the point of triangle (a, b, c) closest to `p` (Ericson, Real-Time
/// Collision Detection 5.1.5). Written out here because the crates that have it (parry3d)
/// bring a second linear-algebra stack for these 40 lines.
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = va + vb + vc;
    if !(denom.abs() > 0.0) {
        // Degenerate triangle: the closest of its corners.
        let d = [ap.length_squared(), bp.length_squared(), cp.length_squared()];
        let k = (0..3).min_by(|&i, &j| d[i].total_cmp(&d[j])).unwrap_or(0);
        let mut w = [0.0; 3];
        w[k] = 1.0;
        return w;
    }
    let (v, w) = (vb / denom, vc / denom);
    [1.0 - v - w, v, w]
}

impl Textured {
    /// Load a textured mesh (by extension: `.obj`, else glTF/GLB).
    pub fn load(path: &Path) -> Result<Textured> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        let t = if ext.as_deref() == Some("obj") { load_obj(path)? } else { load_gltf(path)? };
        if t.triangles.is_empty() {
            return Err(Error::input(path, "content mesh has no triangles"));
        }
        Ok(t)
    }

    /// The texture's colour at a point of triangle `f` with barycentrics `w`.
    pub fn colour(&self, f: usize, w: [f64; 3]) -> [f32; 3] {
        let [a, b, c] = self.uvs[f];
        let uv = a * w[0] + b * w[1] + c * w[2];
        bilinear(&self.images[self.image_of[f] as usize], uv, self.wrap)
    }

    /// The colour of the closest surface point to each of `points`.
    pub fn transfer(&self, points: &[DVec3]) -> Vec<f32> {
        let faces: Vec<Face> = self
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| Face { corners: t.map(|k| self.positions[k as usize]), index: i as u32 })
            .collect();
        let tree = RTree::bulk_load(faces);
        points
            .par_iter()
            .flat_map_iter(|p| {
                let face = tree.nearest_neighbor(p.to_array()).expect("non-empty tree");
                let [a, b, c] = face.corners;
                self.colour(face.index as usize, closest_on_triangle(*p, a, b, c))
            })
            .collect()
    }
}

/// Bilinear sample at `uv` (v up; texel centres at ((x+0.5)/W, 1 − (y+0.5)/H)).
fn bilinear(img: &image::Rgb32FImage, uv: DVec2, wrap: [Wrap; 2]) -> [f32; 3] {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let x = uv.x * w as f64 - 0.5;
    let y = (1.0 - uv.y) * h as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let at = |xi: i64, yi: i64| img.get_pixel(wrap_index(xi, w, wrap[0]) as u32, wrap_index(yi, h, wrap[1]) as u32).0;
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (p00, p10, p01, p11) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
    std::array::from_fn(|k| {
        let top = p00[k] + (p10[k] - p00[k]) * fx;
        let bottom = p01[k] + (p11[k] - p01[k]) * fx;
        top + (bottom - top) * fy
    })
}

fn wrap_index(i: i64, n: i64, mode: Wrap) -> i64 {
    match mode {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::ClampToEdge => i.clamp(0, n - 1),
        Wrap::MirroredRepeat => {
            let m = i.rem_euclid(2 * n);
            if m < n {
                m
            } else {
                2 * n - 1 - m
            }
        }
    }
}

/// The content of every used texel of `pre` from the textured mesh at `path`.
pub fn texels(path: &Path, pre: &Precompute) -> Result<Vec<f32>> {
    let src = Textured::load(path)?;
    let pos = pre.get::<f64>("texel_position")?;
    let points: Vec<DVec3> = pos.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect();
    Ok(src.transfer(&points))
}

fn no_texture(path: &Path, why: &str) -> Error {
    Error::input(path, format!("content mesh has no texture ({why})"))
}

/// OBJ + MTL: every face samples its material's `map_Kd` (faces without one are an error:
/// the content would be undefined there).
fn load_obj(path: &Path) -> Result<Textured> {
    let options = tobj::LoadOptions { triangulate: true, single_index: false, ignore_points: true, ignore_lines: true, ..Default::default() };
    let (models, materials) =
        tobj::load_obj(path, &options).map_err(|e| Error::input(path, format!("not a readable OBJ file: {e}")))?;
    let materials = materials.map_err(|e| no_texture(path, &format!("cannot read its MTL file: {e}")))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    // One image per distinct map_Kd file.
    let mut files: Vec<String> = Vec::new();
    let mut images = Vec::new();
    let mut image_of_material = Vec::with_capacity(materials.len());
    for m in &materials {
        image_of_material.push(match &m.diffuse_texture {
            Some(f) if !f.trim().is_empty() => {
                let f = f.trim().to_string();
                Some(match files.iter().position(|g| *g == f) {
                    Some(i) => i as u32,
                    None => {
                        images.push(load_image(&dir.join(&f))?);
                        files.push(f);
                        (images.len() - 1) as u32
                    }
                })
            }
            _ => None,
        });
    }
    if images.is_empty() {
        return Err(no_texture(path, "no material with map_Kd"));
    }
    let mut t = Textured { positions: Vec::new(), triangles: Vec::new(), uvs: Vec::new(), image_of: Vec::new(), images, wrap: [Wrap::Repeat; 2] };
    for model in &models {
        let m = &model.mesh;
        let image = m.material_id.and_then(|i| image_of_material.get(i).copied().flatten());
        let Some(image) = image else {
            return Err(no_texture(path, &format!("object '{}' has no material with map_Kd", model.name)));
        };
        if m.texcoord_indices.len() != m.indices.len() || m.texcoords.is_empty() {
            return Err(Error::input(path, format!("content mesh: object '{}' has faces without texture coordinates", model.name)));
        }
        let base = t.positions.len() as u32;
        let count = (m.positions.len() / 3) as u32;
        let uvn = m.texcoords.len() / 2;
        t.positions.extend(m.positions.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])));
        for (tri, uvt) in m.indices.chunks_exact(3).zip(m.texcoord_indices.chunks_exact(3)) {
            if tri.iter().any(|&i| i >= count) || uvt.iter().any(|&i| i as usize >= uvn) {
                return Err(Error::input(path, "content mesh: a face refers to a missing vertex or texture coordinate"));
            }
            t.triangles.push([tri[0] + base, tri[1] + base, tri[2] + base]);
            t.uvs.push(std::array::from_fn(|k| {
                let i = uvt[k] as usize;
                DVec2::new(m.texcoords[2 * i], m.texcoords[2 * i + 1])
            }));
            t.image_of.push(image);
        }
    }
    check_finite(&t, path)?;
    Ok(t)
}

/// glTF/GLB through `render`'s reader (one base-colour image, node transforms applied).
fn load_gltf(path: &Path) -> Result<Textured> {
    let scene = crate::render::scene::load_gltf(path)?;
    let Some(img) = scene.texture else { return Err(no_texture(path, "no base-colour texture")) };
    if !scene.has_uvs {
        return Err(Error::input(path, "content mesh: a primitive has no texture coordinates"));
    }
    // base colour = factor (linear) × texture: applied in linear light, back to sRGB codes.
    let f = scene.base_color;
    let lin = |c: f32| if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) };
    let srgb = |l: f32| if l <= 0.0031308 { l * 12.92 } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 };
    let mut rgb = image::DynamicImage::ImageRgba8(img).to_rgb32f();
    if f != [1.0; 3] {
        for p in rgb.pixels_mut() {
            for k in 0..3 {
                p.0[k] = srgb(lin(p.0[k]) * f[k]).clamp(0.0, 1.0);
            }
        }
    }
    let v = &scene.vertices;
    let t = Textured {
        positions: v.iter().map(|v| glam::Vec3::from(v.position).as_dvec3()).collect(),
        triangles: scene.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        uvs: scene.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]].map(|i| glam::Vec2::from(v[i as usize].uv).as_dvec2())).collect(),
        image_of: vec![0; scene.indices.len() / 3],
        images: vec![rgb],
        wrap: scene.wrap,
    };
    Ok(t)
}

fn check_finite(t: &Textured, path: &Path) -> Result<()> {
    if t.positions.iter().any(|p| !p.is_finite()) || t.uvs.iter().flatten().any(|u| !u.is_finite()) {
        return Err(Error::input(path, "content mesh has a non-finite vertex or texture coordinate"));
    }
    Ok(())
}
