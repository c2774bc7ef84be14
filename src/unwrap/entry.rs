//! The unwrap cache entry as downstream stages see it, and [`resolve`], which finds one from
//! what a user or a Makefile has at hand.

use super::{UnwrapOptions, UvSource, ENTRY_FILES, FORMAT_VERSION, STAGE};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// `entry.json`: what the entry was made from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EntryInfo {
    pub key: String,
    pub format_version: u32,
    /// The input path as given on the command line.
    pub input: String,
    /// BLAKE3 of the input bytes.
    pub input_blake3: String,
    pub options: UnwrapOptions,
    pub vertices: usize,
    pub faces: usize,
    pub uvs: usize,
    pub charts: usize,
    pub uv_source: UvSource,
    /// BLAKE3 of each other file of the entry (`mesh.obj`, `mesh.glb`, `report.json`), checked
    /// whenever the entry is opened: a damaged entry is refused (and `unwrap` recomputes it).
    /// Empty in entries written before the manifest existed, which are therefore recomputed.
    #[serde(default)]
    pub files: std::collections::BTreeMap<String, String>,
}

/// The files `entry.json`'s manifest covers.
pub const HASHED_FILES: [&str; 3] = ["mesh.obj", "mesh.glb", "report.json"];

/// The manifest of an entry directory's files as they are now.
pub fn manifest(dir: &Path) -> Result<std::collections::BTreeMap<String, String>> {
    HASHED_FILES.iter().map(|n| Ok((n.to_string(), crate::cache::hash_file(&dir.join(n))?))).collect()
}

/// A complete unwrap entry: its key (the upstream key of precompute), directory and files.
#[derive(Clone, Debug, PartialEq)]
pub struct UnwrapEntry {
    pub key: String,
    pub dir: PathBuf,
    /// `mesh.obj`: load it with [`crate::mesh::load`].
    pub obj: PathBuf,
    pub glb: PathBuf,
    pub report: PathBuf,
    pub info: EntryInfo,
}

fn is_key(s: &str) -> bool {
    s.len() == 64 && s.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Find an unwrap entry from `arg`: the `obj` (or any file) path that `unwrap` printed, the
/// entry directory, or the bare key (looked up under `<cache_root>/unwrap/`). The entry must
/// be complete and its `entry.json` must name the key of its directory.
pub fn resolve(arg: &str, cache_root: &Path) -> Result<UnwrapEntry> {
    let path = Path::new(arg);
    if path.is_dir() {
        return open_dir(path);
    }
    if path.is_file() {
        let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if parent.join("entry.json").is_file() {
            return open_dir(parent);
        }
        return Err(Error::input(path, "not a file of an unwrap cache entry (no entry.json beside it); run unwrap on it first"));
    }
    if is_key(arg) {
        let dir = cache_root.join(STAGE).join(arg);
        if dir.is_dir() {
            return open_dir(&dir);
        }
        return Err(Error::input(&dir, "no unwrap entry with this key in the cache"));
    }
    Err(Error::input(path, "no such file, entry directory or unwrap key"))
}

/// Open an entry directory and check it.
pub fn open_dir(dir: &Path) -> Result<UnwrapEntry> {
    for name in ENTRY_FILES {
        if !dir.join(name).is_file() {
            return Err(Error::input(dir, format!("incomplete unwrap entry: {name} is missing")));
        }
    }
    let info_path = dir.join("entry.json");
    let bytes = std::fs::read(&info_path).map_err(|e| Error::io(&info_path, e))?;
    let info: EntryInfo = serde_json::from_slice(&bytes)
        .map_err(|e| Error::input(&info_path, format!("corrupt unwrap entry: {e}")))?;
    if info.format_version != FORMAT_VERSION {
        return Err(Error::input(
            &info_path,
            format!("unwrap entry of format {} (this build reads {FORMAT_VERSION}); run unwrap again", info.format_version),
        ));
    }
    if info.files.is_empty() {
        return Err(Error::input(&info_path, "unwrap entry without a file manifest (written by an older surftex); run unwrap again"));
    }
    for name in HASHED_FILES {
        let want = info.files.get(name).map(String::as_str);
        let have = crate::cache::hash_file(&dir.join(name))?;
        if want != Some(have.as_str()) {
            return Err(Error::input(dir.join(name), "damaged unwrap cache entry: the file's hash differs from entry.json; run unwrap again"));
        }
    }
    let dir_name = dir.canonicalize().ok().and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()));
    if dir_name.as_deref() != Some(info.key.as_str()) {
        return Err(Error::input(&info_path, format!("entry.json names key {} but lies in another directory", info.key)));
    }
    Ok(UnwrapEntry {
        key: info.key.clone(),
        dir: dir.to_path_buf(),
        obj: dir.join("mesh.obj"),
        glb: dir.join("mesh.glb"),
        report: dir.join("report.json"),
        info,
    })
}

/// Read an entry's `report.json`.
pub fn read_report(e: &UnwrapEntry) -> Result<super::Report> {
    let bytes = std::fs::read(&e.report).map_err(|err| Error::io(&e.report, err))?;
    serde_json::from_slice(&bytes).map_err(|err| Error::input(&e.report, format!("corrupt report: {err}")))
}
