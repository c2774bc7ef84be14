//! `make bench-unwrap-stretch` (issue 11): the unwrap's per-chart stretch bound
//! (`unwrap::stretch`, format 4) against the same charts uncut (format 3's charts; both columns
//! lay one-face charts flat, which format 3 left as xatlas laid them, flat up to a similarity),
//! one process, same xatlas charts, for each mesh of `STRETCH_MESHES` (default spot,stanford-bunny,fandisk,
//! rocker-arm,cow,teapot) at `STRETCH_RES`² (default 256, the seam benchmark's): charts, used
//! texels, the texel footprint (`unwrap::report::footprint`: median, p95, max, faces ≥ 2 and ≥ 4,
//! surface share ≥ 4), the mean area distortion, and the packing seconds (xatlas's charting is
//! shared and timed once).

use std::path::{Path, PathBuf};
use std::time::Instant;
use surftex::unwrap::{atlas, report, stretch, UnwrapOptions};

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let assets = PathBuf::from(std::env::var("ASSETS").unwrap_or_else(|_| root.join("../shared/assets").to_string_lossy().into_owned()));
    let res: u32 = std::env::var("STRETCH_RES").ok().and_then(|v| v.parse().ok()).unwrap_or(256);
    let meshes = std::env::var("STRETCH_MESHES").unwrap_or_else(|_| "spot,stanford-bunny,fandisk,rocker-arm,cow,teapot".into());
    println!("unwrap stretch bound at {res}² (padding {}), format 3 (uncut) vs 4 (cut at scale ratio {})", UnwrapOptions::default().padding, stretch::MAX_SCALE_RATIO);
    println!("{:<15} {:>6} {:>6} {:>7} | {:>6} {:>7} {:>8} {:>6} {:>6} {:>7} | {:>9} {:>7}", "mesh", "format", "charts", "used", "fp med", "fp p95", "fp max", "≥2", "≥4", "area≥4", "area dist", "pack s");
    let mut rows = Vec::new();
    for name in meshes.split(',').filter(|s| !s.is_empty()) {
        let (mesh, _) = surftex::mesh::load_with_report(&assets.join("meshes").join(format!("{name}.obj"))).expect("load mesh");
        let t = Instant::now();
        let xc = atlas::xatlas_charts(&mesh).expect("xatlas");
        let xatlas_s = t.elapsed().as_secs_f64();
        for (format, ratio) in [(3, f64::INFINITY), (4, stretch::MAX_SCALE_RATIO)] {
            let t = Instant::now();
            let p = atlas::pack_charts_with(&mesh, &xc, atlas::PackParams { resolution: res, padding: UnwrapOptions::default().padding }, ratio).expect("pack");
            let pack_s = t.elapsed().as_secs_f64();
            let mut m = mesh.clone();
            m.uvs = p.uvs;
            m.uv_triangles = p.uv_triangles;
            let d = report::distortion(&m);
            let (used, _) = report::utilization(&m, res);
            let f = &d.footprint;
            println!(
                "{:<15} {:>6} {:>6} {:>6.1}% | {:>6.3} {:>7.3} {:>8.2} {:>6} {:>6} {:>6.2}% | {:>9.3} {:>7.2}",
                name, format, p.charts, 100.0 * used, f.median, f.p95, f.max, f.faces_over_2, f.faces_over_4, 100.0 * f.area_over_4, d.area.mean, pack_s
            );
            rows.push(serde_json::json!({"mesh": name, "format": format, "faces": mesh.triangles.len(), "charts": p.charts, "utilization": used, "footprint": f, "area_distortion": d.area.mean, "angle_distortion": d.angle.mean, "pack_seconds": pack_s, "xatlas_seconds": xatlas_s}));
        }
    }
    println!("{}", serde_json::json!({"resolution": res, "rows": rows}));
}
