//! `inspect` on a precompute file: a summary from the header and small sections only (the file
//! is mapped, not read), `--verify` (payload hash and table consistency), `--export DIR` (NumPy
//! arrays, listed in `docs/precompute-format.md`) and `--png DIR` (pictures on the UV layout).
//! The summary includes the tangent field's roughness per level and its singular points
//! ([`super::field::measure`] defines both); `--png` marks the singular points on `tangent.png`.

use super::field::measure;
use super::file::{DType, Precompute};
use crate::error::{Error, Result};
use crate::tables::TAPS;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What `inspect FILE` should do with a precompute file besides the summary.
#[derive(Clone, Debug, Default)]
pub struct InspectOptions {
    pub verify: bool,
    pub export: Option<PathBuf>,
    pub png: Option<PathBuf>,
}

/// `inspect` on a precompute file: the summary (JSON) and the requested extras, silently.
pub fn inspect(path: &Path, opts: &InspectOptions) -> Result<serde_json::Value> {
    inspect_with(path, opts, &crate::stage::Silent)
}

/// [`inspect`], with the summary in words (and what was verified) told to `progress`.
pub fn inspect_with(path: &Path, opts: &InspectOptions, progress: &dyn crate::stage::Progress) -> Result<serde_json::Value> {
    // The summary only maps the file; anything that indexes through the tables checks it all.
    let full = opts.verify || opts.export.is_some() || opts.png.is_some();
    let p = if full { Precompute::open(path)? } else { Precompute::open_unverified(path)? };
    let mut out = summary(&p, progress)?;
    if opts.verify {
        out["verified"] = json!(true);
        progress.note(&format!("{}: payload hash and tables verified", path.display()));
    }
    if let Some(dir) = &opts.export {
        let files = export(&p, dir)?;
        out["exported"] = json!(files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>());
    }
    if let Some(dir) = &opts.png {
        let files = pictures(&p, dir)?;
        out["pictures"] = json!(files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>());
    }
    Ok(out)
}

fn summary(p: &Precompute, progress: &dyn crate::stage::Progress) -> Result<serde_json::Value> {
    let h = p.header();
    let t = p.tables();
    let stats = p.stats();
    let n0 = t.levels[0].count;
    let used_pct = 100.0 * n0 as f64 / (h.width as f64 * h.height as f64);
    let meta = p.meta();
    let mut levels = Vec::new();
    let spec = meta["tangents"].as_str().map(str::to_string).unwrap_or_else(|| h.tangents.spec());
    progress.note(&format!("precompute {} ({}x{}, {} levels, tangents {})", h.key, h.width, h.height, h.levels, spec));
    progress.note(&format!("  texels {n0} ({used_pct:.1}% of the UV square), texel size {}", meta["texel_size"][0]));
    for (l, lv) in t.levels.iter().enumerate() {
        let st = stats.get(l).copied().unwrap_or_default();
        let hist = if l > 0 { size_histogram(t.poolings[l - 1].offsets) } else { vec![(1, n0 as u64)] };
        let hist_json: Vec<_> = hist.iter().map(|&(lo, c)| json!({ "size_from": lo, "groups": c })).collect();
        let pct = |x: u64| if st.taps > 0 { 100.0 * x as f64 / st.taps as f64 } else { 0.0 };
        progress.note(&format!(
            "  level {l}: {} items, invalid taps {} ({:.2}%: {} mirrored, {} centre), overshoot corrections {} ({:.2}%), graph edges {}",
            lv.count, st.failed, pct(st.failed), st.mirrored, st.centred, st.corrected, pct(st.corrected), st.graph_edges
        ));
        if l > 0 {
            let hs: Vec<String> = hist.iter().map(|(lo, c)| format!("{lo}+:{c}")).collect();
            progress.note(&format!("    group sizes (texels of level {}): {}", l - 1, hs.join(" ")));
        }
        levels.push(json!({
            "level": l,
            "items": lv.count,
            "texel_size": meta["texel_size"][l],
            "taps": st.taps,
            "invalid_taps": st.failed,
            "mirrored": st.mirrored,
            "centred": st.centred,
            "overshoot_corrections": st.corrected,
            "extended": st.extended,
            "graph_edges": st.graph_edges,
            "group_size_histogram": hist_json,
        }));
    }
    let mut sections = Vec::new();
    for s in p.section_infos() {
        sections.push(json!({ "name": s.name, "dtype": s.dtype.name(), "shape": s.shape, "bytes": s.nbytes }));
    }
    let total: u64 = p.section_infos().iter().map(|s| s.nbytes).sum();
    let mut big: Vec<_> = p.section_infos().iter().collect();
    big.sort_by(|a, b| b.nbytes.cmp(&a.nbytes));
    let bigs: Vec<String> = big.iter().take(6).map(|s| format!("{} {:.1} MB", s.name, s.nbytes as f64 / 1e6)).collect();
    progress.note(&format!("  {} sections, {:.1} MB; largest: {}", sections.len(), total as f64 / 1e6, bigs.join(", ")));
    let rough = measure::roughness(p)?;
    let sing = measure::singularities(p)?;
    let rs: Vec<String> = rough.iter().map(|r| format!("{r:.2}")).collect();
    progress.note(&format!("  tangent field: roughness per level (deg) {}", rs.join(" ")));
    progress.note(&format!(
        "  tangent field: {} singular points (index sum {}): {}",
        sing.len(),
        sing.iter().map(|s| s.index as i64).sum::<i64>(),
        sing.iter().take(8).map(|s| format!("{:+} at texel ({}, {})", s.index, s.pixel[0], s.pixel[1])).collect::<Vec<_>>().join(", ")
    ));
    Ok(json!({
        "kind": "precompute",
        "path": p.path().display().to_string(),
        "key": h.key,
        "upstream": h.upstream,
        "format_version": h.version,
        "width": h.width,
        "height": h.height,
        "tangents": spec,
        "tangent_field": measure::summary_json(&rough, &sing),
        "texels": n0,
        "used_uv_percent": used_pct,
        "groups": t.levels.iter().map(|l| l.count).collect::<Vec<_>>(),
        "levels": levels,
        "file_bytes": h.file_bytes,
        "sections": sections,
    }))
}

/// Mark a singular point (between texel `px` and its right/lower neighbours) with a ring of
/// radius 3: white for positive indices, black for negative ones.
fn mark(img: &mut image::RgbImage, px: [u32; 2], index: i32) {
    let c = if index > 0 { image::Rgb([255, 255, 255]) } else { image::Rgb([0, 0, 0]) };
    let (cx, cy) = (px[0] as i64 + 1, px[1] as i64 + 1);
    for dy in -3i64..=2 {
        for dx in -3i64..=2 {
            let ring = dx == -3 || dx == 2 || dy == -3 || dy == 2;
            let (x, y) = (cx + dx, cy + dy);
            if ring && x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                img.put_pixel(x as u32, y as u32, c);
            }
        }
    }
}

/// Group sizes binned by powers of two: (lower bound, groups).
fn size_histogram(offsets: &[u32]) -> Vec<(u64, u64)> {
    let mut bins = vec![0u64; 33];
    for w in offsets.windows(2) {
        let s = w[1].saturating_sub(w[0]) as u64;
        bins[64 - s.max(1).leading_zeros() as usize - 1] += 1;
    }
    bins.iter().enumerate().filter(|(_, &c)| c > 0).map(|(b, &c)| (1u64 << b, c)).collect()
}

/// Write one `.npy` (format 1.0) file.
pub fn write_npy(path: &Path, dtype: DType, shape: &[usize], bytes: &[u8]) -> Result<PathBuf> {
    let shape_s = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut head = format!("{{'descr': '{}', 'fortran_order': False, 'shape': {shape_s}, }}", dtype.numpy());
    let total = 10 + head.len() + 1;
    head.push_str(&" ".repeat(total.div_ceil(64) * 64 - total));
    head.push('\n');
    crate::atomic::write_with(path, |w: &mut dyn Write| {
        w.write_all(b"\x93NUMPY\x01\x00")?;
        w.write_all(&(head.len() as u16).to_le_bytes())?;
        w.write_all(head.as_bytes())?;
        w.write_all(bytes)
    })
}

fn f64_to_f32(v: &[f64]) -> Vec<u8> {
    bytemuck::cast_slice(&v.iter().map(|&x| x as f32).collect::<Vec<f32>>()).to_vec()
}

fn export(p: &Precompute, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::input(dir, format!("cannot create directory: {e}")))?;
    let t = p.tables();
    let n = t.levels[0].count;
    let nl = t.levels.len();
    let mut files = Vec::new();
    let mut put = |name: &str, dtype: DType, shape: &[usize], bytes: &[u8]| -> Result<()> {
        files.push(write_npy(&dir.join(format!("{name}.npy")), dtype, shape, bytes)?);
        Ok(())
    };
    let pos = p.get::<f64>("mesh_positions")?;
    put("mesh_positions", DType::F32, &[pos.len() / 3, 3], &f64_to_f32(pos))?;
    let tri = p.get::<u32>("mesh_triangles")?;
    put("mesh_triangles", DType::U32, &[tri.len() / 3, 3], bytemuck::cast_slice(tri))?;
    let uvs = p.get::<f64>("mesh_uvs")?;
    put("mesh_uvs", DType::F32, &[uvs.len() / 2, 2], &f64_to_f32(uvs))?;
    let uvt = p.get::<u32>("mesh_uv_triangles")?;
    put("mesh_uv_triangles", DType::U32, &[uvt.len() / 3, 3], bytemuck::cast_slice(uvt))?;
    put("texel_pixel", DType::U32, &[n, 2], bytemuck::cast_slice(t.texel_pixel))?;
    put("texel_triangle", DType::U32, &[n], bytemuck::cast_slice(p.get::<u32>("texel_triangle")?))?;
    put("texel_barycentric", DType::F32, &[n, 3], &f64_to_f32(p.get::<f64>("texel_barycentric")?))?;
    put("texel_position", DType::F32, &[n, 3], &f64_to_f32(p.get::<f64>("texel_position")?))?;
    put("texel_frame", DType::F32, &[n, 3, 3], bytemuck::cast_slice(p.get::<f32>("texel_frame")?))?;
    put("texel_size", DType::F32, &[nl], &f64_to_f32(p.get::<f64>("texel_size")?))?;
    put("level0_landing", DType::F32, &[n, TAPS - 1, 3], bytemuck::cast_slice(p.get::<f32>("level0_landing")?))?;
    let l0 = &t.levels[0];
    put("level0_taps", DType::U32, &[n, TAPS, l0.corners], bytemuck::cast_slice(l0.tap_index))?;
    if let Some(w) = l0.tap_weight {
        put("level0_weights", DType::F32, &[n, TAPS, l0.corners], bytemuck::cast_slice(w))?;
    }
    for (l, lv) in t.levels.iter().enumerate().skip(1) {
        put(&format!("level{l}_taps"), DType::U32, &[lv.count, TAPS], bytemuck::cast_slice(lv.tap_index))?;
    }
    for (l, pl) in t.poolings.iter().enumerate() {
        put(&format!("level{l}_pool_offsets"), DType::U32, &[pl.offsets.len()], bytemuck::cast_slice(pl.offsets))?;
        put(&format!("level{l}_pool_members"), DType::U32, &[pl.members.len()], bytemuck::cast_slice(pl.members))?;
    }
    for l in 0..nl {
        for part in ["graph_offsets", "graph_neighbours", "representative"] {
            let name = format!("level{l}_{part}");
            let v = p.get::<u32>(&name)?;
            put(&name, DType::U32, &[v.len()], bytemuck::cast_slice(v))?;
        }
    }
    Ok(files)
}

/// A colour for an integer id (a fixed hash, so pictures are reproducible).
fn colour(id: u32) -> [u8; 3] {
    let h = blake3::hash(&id.to_le_bytes());
    let b = h.as_bytes();
    [64 + b[0] / 4 * 3, 64 + b[1] / 4 * 3, 64 + b[2] / 4 * 3]
}

fn pictures(p: &Precompute, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::input(dir, format!("cannot create directory: {e}")))?;
    let t = p.tables();
    let (w, h) = (t.width, t.height);
    let mut files = Vec::new();
    let mut save = |name: &str, img: image::RgbImage| -> Result<()> {
        let path = dir.join(name);
        let mut bytes = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
            .map_err(|e| Error::Internal(format!("PNG encoding: {e}")))?;
        files.push(crate::atomic::write_bytes(&path, &bytes)?);
        Ok(())
    };
    let blank = || image::RgbImage::new(w, h);
    let mut used = blank();
    for px in t.texel_pixel {
        used.put_pixel(px[0], px[1], image::Rgb([255, 255, 255]));
    }
    save("used.png", used)?;
    let frame = p.get::<f32>("texel_frame")?;
    let mut tan = blank();
    for (i, px) in t.texel_pixel.iter().enumerate() {
        let c = |x: f32| ((x * 0.5 + 0.5).clamp(0.0, 1.0) * 255.0) as u8;
        tan.put_pixel(px[0], px[1], image::Rgb([c(frame[9 * i]), c(frame[9 * i + 1]), c(frame[9 * i + 2])]));
    }
    for s in measure::singularities(p)? {
        mark(&mut tan, s.pixel, s.index);
    }
    save("tangent.png", tan)?;
    let land = p.get::<f32>("level0_landing")?;
    let mut inv = blank();
    for (i, px) in t.texel_pixel.iter().enumerate() {
        let bad = (0..TAPS - 1).filter(|k| land[(i * (TAPS - 1) + k) * 3].is_nan()).count() as u32;
        let c = if bad == 0 { image::Rgb([40, 40, 40]) } else { image::Rgb([(120 + bad * 16).min(255) as u8, 0, 0]) };
        inv.put_pixel(px[0], px[1], c);
    }
    save("invalid_taps.png", inv)?;
    let mut group: Vec<u32> = (0..t.levels[0].count as u32).collect();
    for (l, pl) in t.poolings.iter().enumerate() {
        for g in group.iter_mut() {
            *g = pl.group_of[*g as usize];
        }
        let mut img = blank();
        for (i, px) in t.texel_pixel.iter().enumerate() {
            img.put_pixel(px[0], px[1], image::Rgb(colour(group[i])));
        }
        save(&format!("groups_level{}.png", l + 1), img)?;
    }
    Ok(files)
}
