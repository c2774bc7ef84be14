//! `make bench-style`'s AO measurement (see benches/style.sh for the whole run):
//!
//! `style_ao RAYS REF_RAYS EVERY TABLES...`: for each precompute file, the time of the whole
//! AO bake of its used texels with RAYS rays per texel (BVH build included, as
//! `inspect --ao` and `synth --content ao` run it), and its error against a reference bake
//! with REF_RAYS rays on every EVERY-th texel (another seed, so the two estimates are
//! independent). One JSON line per file.

use glam::DVec3;
use std::time::Instant;
use surftex::ao::{bake_precompute, AoOptions, Occluder};
use surftex::precompute::Precompute;

/// CPU seconds (user + system, all threads) of this process so far.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let rays: usize = args[0].parse().unwrap();
    let ref_rays: usize = args[1].parse().unwrap();
    let every: usize = args[2].parse().unwrap();
    for path in &args[3..] {
        let pre = Precompute::open(std::path::Path::new(path)).unwrap();
        let (w0, c0) = (Instant::now(), cpu_seconds());
        let ao = bake_precompute(&pre, &AoOptions { rays, seed: 0 }).unwrap();
        let (wall, cpu) = (w0.elapsed().as_secs_f64(), cpu_seconds() - c0);

        // Reference: the same points and normals, many more rays, every `every`-th texel.
        let mesh = pre.mesh();
        let pos = pre.get::<f64>("texel_position").unwrap();
        let tri = pre.get::<u32>("texel_triangle").unwrap();
        let idx: Vec<usize> = (0..ao.len()).step_by(every).collect();
        let points: Vec<DVec3> = idx.iter().map(|&i| DVec3::new(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2])).collect();
        let normals: Vec<DVec3> = idx.iter().map(|&i| mesh.face_normal_raw(tri[i] as usize).normalize_or(DVec3::Z)).collect();
        let occ = Occluder::new(&mesh.positions, &mesh.triangles);
        let s = pre.get::<f64>("texel_size").unwrap()[0];
        let reference = occ.bake(&points, &normals, (0.01 * s).max(4e-6 * occ.diagonal()), &AoOptions { rays: ref_rays, seed: 1 });
        let err: Vec<f64> = idx.iter().zip(&reference).map(|(&i, &r)| ao[i] as f64 - r as f64).collect();
        let rms = (err.iter().map(|e| e * e).sum::<f64>() / err.len() as f64).sqrt();
        let max = err.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        let bias = err.iter().sum::<f64>() / err.len() as f64;
        let mean = ao.iter().map(|&a| a as f64).sum::<f64>() / ao.len() as f64;
        // What plain Monte Carlo with `rays` samples would give (rms of sqrt(p(1-p)/rays)).
        let mc = (reference.iter().map(|&p| p as f64 * (1.0 - p as f64)).sum::<f64>() / reference.len() as f64 / rays as f64).sqrt();
        println!(
            "{}",
            serde_json::json!({
                "tables": path, "texels": ao.len(), "triangles": mesh.triangles.len(), "rays": rays,
                "seconds": wall, "cpu_seconds": cpu, "mean_ao": mean,
                "reference_rays": ref_rays, "reference_texels": idx.len(),
                "rms_error": rms, "max_error": max, "bias": bias, "plain_mc_rms": mc,
            })
        );
    }
}
