//! Resolving precompute's UNWRAPPED argument to a mesh and an upstream key.
//!
//! UNWRAPPED is the `obj` path that `unwrap` printed, its cache entry directory, or its key.
//! The upstream key is the unwrap entry's key when the OBJ lives in `<cache>/unwrap/<key>/`,
//! else (a mesh file that already has UVs, e.g. made by hand) a BLAKE3 hash of its bytes.
//!

use crate::error::{Error, Result};
use crate::mesh::{self, Mesh};
use crate::{cache, unwrap};
use std::path::{Path, PathBuf};

pub struct Input {
    pub obj: PathBuf,
    pub upstream_key: String,
    pub mesh: Mesh,
}

/// Resolve UNWRAPPED: an unwrap cache entry (its `obj`, directory or key) through
/// [`unwrap::resolve`]; failing that, any mesh file that already has UVs (keyed by its bytes).
pub fn resolve(arg: &str, cache_root: &Path) -> Result<Input> {
    match unwrap::resolve(arg, cache_root) {
        Ok(e) => {
            let mesh = mesh::load(&e.obj)?;
            check_uvs(&e.obj, &mesh)?;
            Ok(Input { obj: e.obj, upstream_key: e.key, mesh })
        }
        Err(err) => {
            let p = PathBuf::from(arg);
            // A file of a damaged unwrap entry is refused, not read as a plain mesh (which
            // would build tables under a key that does not describe them).
            let in_entry = p.parent().is_some_and(|d| d.join("entry.json").is_file());
            if !p.is_file() || in_entry {
                return Err(err);
            }
            let mesh = mesh::load(&p)?;
            check_uvs(&p, &mesh)?;
            Ok(Input { upstream_key: cache::hash_file(&p)?, obj: p, mesh })
        }
    }
}

fn check_uvs(path: &Path, m: &Mesh) -> Result<()> {
    if !m.has_uvs() {
        return Err(Error::input(path, "the mesh has no UVs (run unwrap on it first)"));
    }
    if m.uvs.iter().any(|uv| !uv.is_finite()) {
        return Err(Error::input(path, "non-finite UVs"));
    }
    Ok(())
}
