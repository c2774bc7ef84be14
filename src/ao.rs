//! Ambient occlusion baked per texel: the fraction of a cosine-weighted hemisphere of rays from
//! a texel's surface point that escape the mesh (1: open sky, 0: fully enclosed).
//!
//! Rays start at the texel's surface point pushed off along its triangle's geometric normal by
//! a small offset (1% of the level-0 texel size, at least 4e-6 of the mesh's bounding-box
//! diagonal so that f32 ray casting never hits the start triangle) and run to infinity; any
//! hit occludes. The directions come from one fixed, seeded sample set: a Latin hypercube of
//! `rays` points in [0,1)² (stratified in both coordinates), mapped to the cosine-weighted
//! hemisphere (Malley), turned per texel about the normal by an angle from a hash of
//! (seed, texel), which decorrelates neighbours and keeps the estimate unbiased (variance at
//! most p(1−p)/rays). The bake is the same bytes whatever the thread count.
//!
//! Ray casting uses obvhs' compressed wide BVH (f32, built once per mesh; the mesh is shifted to
//! its bounding-box centre first so that f32 keeps the precision near the surface).

use crate::error::{Error, Result};
use crate::precompute::Precompute;
use glam::{DVec3, Vec3A};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// How an AO bake samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AoOptions {
    /// Rays per texel.
    pub rays: usize,
    /// Seed of the sample set.
    pub seed: u64,
}

impl Default for AoOptions {
    fn default() -> Self {
        AoOptions { rays: 32, seed: 0 }
    }
}

/// The triangles that occlude, in a BVH.
pub struct Occluder {
    bvh: CwBvh,
    /// Triangles in BVH primitive order (so a hit needs no index indirection).
    tris: Vec<Triangle>,
    centre: DVec3,
    diagonal: f64,
}

impl Occluder {
    /// A BVH over `triangles` (indices into `positions`). Degenerate triangles are kept: they
    /// never report a hit.
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]]) -> Occluder {
        let (lo, hi) = positions
            .iter()
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let (centre, diag) = if positions.is_empty() { (DVec3::ZERO, 1.0) } else { (0.5 * (lo + hi), (hi - lo).length()) };
        let v = |i: u32| Vec3A::from((positions[i as usize] - centre).as_vec3());
        let tris: Vec<Triangle> = triangles.iter().map(|t| Triangle { v0: v(t[0]), v1: v(t[1]), v2: v(t[2]) }).collect();
        let mut build_time = std::time::Duration::default();
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(&tris, obvhs::BvhBuildParams::slow_build(), &mut build_time);
        let tris = bvh.primitive_indices.iter().map(|&i| tris[i as usize]).collect();
        Occluder { bvh, tris, centre, diagonal: diag }
    }

    /// The bounding-box diagonal of the mesh.
    pub fn diagonal(&self) -> f64 {
        self.diagonal
    }

    /// Whether a ray from `origin` (world coordinates) along unit `dir` hits any triangle.
    fn occluded(&self, origin: Vec3A, dir: Vec3A) -> bool {
        let ray = Ray::new(origin, dir, 0.0, f32::INFINITY);
        !self.bvh.ray_traverse_miss(ray, |r, id| self.tris[id].intersect(r))
    }

    /// AO at each point (unit `normals`, one per point), in [0, 1]; rays start `offset` above
    /// the point along its normal.
    pub fn bake(&self, points: &[DVec3], normals: &[DVec3], offset: f64, opts: &AoOptions) -> Vec<f32> {
        let set: Vec<[f64; 3]> = sample_set(opts.rays.max(1), opts.seed)
            .into_iter()
            .map(|(u1, u2)| {
                let (r, phi) = (u1.sqrt(), std::f64::consts::TAU * u2);
                [r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt()]
            })
            .collect();
        points
            .par_iter()
            .zip(normals.par_iter())
            .enumerate()
            .map(|(i, (&p, &n))| {
                let (t, b) = basis(n);
                let o = Vec3A::from((p - self.centre + n * offset).as_vec3());
                let (sin, cos) = (std::f64::consts::TAU * rotation(opts.seed, i as u64)).sin_cos();
                let (t, b) = (t * cos + b * sin, b * cos - t * sin);
                let (t, b, n) = (Vec3A::from(t.as_vec3()), Vec3A::from(b.as_vec3()), Vec3A::from(n.as_vec3()));
                let mut open = 0usize;
                for &[x, y, z] in &set {
                    let d = t * x as f32 + b * y as f32 + n * z as f32;
                    if !self.occluded(o, d) {
                        open += 1;
                    }
                }
                (open as f64 / set.len() as f64) as f32
            })
            .collect()
    }
}

/// `rays` points of a Latin hypercube in [0,1)² from `seed` (ChaCha8: the same everywhere).
fn sample_set(rays: usize, seed: u64) -> Vec<(f64, f64)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xa0_5a3d1e);
    let mut perm: Vec<usize> = (0..rays).collect();
    for i in (1..rays).rev() {
        let j = rng.random_range(0..=i);
        perm.swap(i, j);
    }
    (0..rays)
        .map(|k| {
            let u1 = (k as f64 + rng.random::<f64>()) / rays as f64;
            let u2 = (perm[k] as f64 + rng.random::<f64>()) / rays as f64;
            (u1, u2)
        })
        .collect()
}

/// The per-texel turn about the normal, in turns: a uniform in [0,1) from a hash of
/// (seed, texel).
fn rotation(seed: u64, i: u64) -> f64 {
    let h = blake3::hash(&[seed.to_le_bytes(), i.to_le_bytes()].concat());
    (u64::from_le_bytes(h.as_bytes()[..8].try_into().unwrap()) >> 11) as f64 / (1u64 << 53) as f64
}

/// An orthonormal basis (t, b) around unit `n` (Duff et al. 2017, branchless).
fn basis(n: DVec3) -> (DVec3, DVec3) {
    let s = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    (DVec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x), DVec3::new(b, s + n.y * n.y * a, -n.y))
}

/// AO of every used texel of a precompute file, in texel order: rays from each texel's surface
/// point (`texel_position`) around its triangle's normal, against the file's own mesh.
pub fn bake_precompute(pre: &Precompute, opts: &AoOptions) -> Result<Vec<f32>> {
    let mesh = pre.mesh();
    let bad = |m: &str| Error::input(pre.path(), format!("corrupt precompute file: {m} (delete it to recompute)"));
    let pos = pre.get::<f64>("texel_position")?;
    let tri = pre.get::<u32>("texel_triangle")?;
    let n = pre.tables().levels[0].count;
    if pos.len() != n * 3 || tri.len() != n {
        return Err(bad("texel_position / texel_triangle do not match the texel count"));
    }
    if tri.iter().any(|&f| f as usize >= mesh.triangles.len()) {
        return Err(bad("texel_triangle out of range"));
    }
    let points: Vec<DVec3> = pos.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect();
    let normals: Vec<DVec3> = tri.iter().map(|&f| mesh.face_normal_raw(f as usize).normalize_or(DVec3::Z)).collect();
    let occ = Occluder::new(&mesh.positions, &mesh.triangles);
    let s = pre.get::<f64>("texel_size")?.first().copied().unwrap_or(0.0);
    let offset = (0.01 * s).max(4e-6 * occ.diagonal());
    Ok(occ.bake(&points, &normals, offset, opts))
}

/// `inspect TABLES --ao OUT.png`: bake the AO of a precompute file's used texels and write it
/// as a grey PNG on the UV layout (unused texels filled by dilation, as synth's texture).
pub fn write_png(tables_path: &std::path::Path, png: &std::path::Path, opts: &AoOptions) -> Result<serde_json::Value> {
    if opts.rays == 0 {
        return Err(Error::input("--ao-rays", "must be at least 1"));
    }
    let pre = Precompute::open(tables_path)?;
    let start = std::time::Instant::now();
    let ao = bake_precompute(&pre, opts)?;
    let seconds = start.elapsed().as_secs_f64();
    let rgb: Vec<f32> = ao.iter().flat_map(|&a| [a, a, a]).collect();
    let img = crate::synth::image_io::dilated_texture(&pre.tables(), &rgb);
    let path = crate::atomic::write_bytes(png, &crate::synth::image_io::png_bytes(&img)?)?;
    let mean = ao.iter().map(|&a| a as f64).sum::<f64>() / ao.len().max(1) as f64;
    Ok(serde_json::json!({ "ao": path, "texels": ao.len(), "rays": opts.rays, "mean": mean, "seconds": seconds }))
}
