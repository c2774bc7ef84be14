//! Resolving precompute's UNWRAPPED argument to a mesh and an upstream key.
//!
//! UNWRAPPED is the `obj` path that `unwrap` printed, its cache entry directory, or its key.
//! The upstream key is the unwrap entry's key when the OBJ lives in `<cache>/unwrap/<key>/`,
//! else a BLAKE3 hash of the OBJ's bytes (a hand-made unwrapped mesh).
//!
//! Until the shared loaders (`mesh::load`, `unwrap::resolve`) land this module carries its own
//! small OBJ reader (tobj, positions welded by exact value, per-corner UVs).

use crate::cache;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use glam::{DVec2, DVec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub struct Input {
    pub obj: PathBuf,
    pub upstream_key: String,
    pub mesh: Mesh,
}

fn is_key(s: &str) -> bool {
    s.len() == 64 && s.bytes().all(|c| c.is_ascii_hexdigit())
}

fn obj_in(dir: &Path) -> Result<PathBuf> {
    let mut objs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::input(dir, format!("cannot read directory: {e}")))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "obj") && !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
        .collect();
    objs.sort();
    match objs.len() {
        1 => Ok(objs.remove(0)),
        0 => Err(Error::input(dir, "no .obj file in this unwrap entry")),
        _ => Err(Error::input(dir, "several .obj files in this directory; name one")),
    }
}

pub fn resolve(arg: &str, cache_root: &Path) -> Result<Input> {
    let p = PathBuf::from(arg);
    let obj = if p.is_file() {
        p
    } else if p.is_dir() {
        obj_in(&p)?
    } else if is_key(arg) {
        let dir = cache_root.join("unwrap").join(arg);
        if !dir.is_dir() {
            return Err(Error::input(&dir, "no such unwrap cache entry"));
        }
        obj_in(&dir)?
    } else {
        return Err(Error::input(&p, "no such file, unwrap entry or key"));
    };
    let parent_key = obj
        .parent()
        .filter(|d| d.parent().and_then(|s| s.file_name()).is_some_and(|n| n == "unwrap"))
        .and_then(|d| d.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|k| is_key(k));
    let upstream_key = match parent_key {
        Some(k) => k,
        None => cache::hash_file(&obj)?,
    };
    let mesh = load_obj(&obj)?;
    Ok(Input { obj, upstream_key, mesh })
}

/// Read an OBJ with UVs: positions welded by exact value, UVs per corner.
pub fn load_obj(path: &Path) -> Result<Mesh> {
    let opts = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
    let (models, _) = tobj::load_obj(path, &opts).map_err(|e| Error::input(path, format!("cannot read OBJ: {e}")))?;
    let mut mesh = Mesh::default();
    let mut weld: HashMap<[u64; 3], u32> = HashMap::new();
    for m in &models {
        let mm = &m.mesh;
        if mm.texcoord_indices.len() != mm.indices.len() {
            return Err(Error::input(path, format!("object {:?} has faces without UVs (run unwrap first)", m.name)));
        }
        let pos_ids: Vec<u32> = mm
            .positions
            .chunks_exact(3)
            .map(|c| {
                let p = DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
                let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                *weld.entry(key).or_insert_with(|| {
                    mesh.positions.push(p);
                    (mesh.positions.len() - 1) as u32
                })
            })
            .collect();
        let uv0 = mesh.uvs.len() as u32;
        mesh.uvs.extend(mm.texcoords.chunks_exact(2).map(|c| DVec2::new(c[0] as f64, c[1] as f64)));
        for (t, uvt) in mm.indices.chunks_exact(3).zip(mm.texcoord_indices.chunks_exact(3)) {
            let tri = [pos_ids[t[0] as usize], pos_ids[t[1] as usize], pos_ids[t[2] as usize]];
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                continue;
            }
            mesh.triangles.push(tri);
            mesh.uv_triangles.push([uv0 + uvt[0], uv0 + uvt[1], uv0 + uvt[2]]);
        }
    }
    if mesh.triangles.is_empty() {
        return Err(Error::input(path, "no triangles"));
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) || mesh.uvs.iter().any(|p| !p.is_finite()) {
        return Err(Error::input(path, "non-finite vertex positions or UVs"));
    }
    Ok(mesh)
}
