//! The content-addressed artifact cache.
//!
//! Every derived artifact lives under `<cache>/<stage>/<key>/`, where the key is a BLAKE3 hash
//! over the stage name, its format version, the bytes (or upstream keys) of its inputs and every
//! parameter that changes its content. A [`KeyBuilder`] makes such keys with unambiguous framing
//! (each field is length-prefixed and labelled), so `("ab","c")` and `("a","bc")` differ.
//!
//! Concurrency: two processes computing the same entry (`make -j`) take an exclusive lock on
//! `<cache>/<stage>/<key>.lock` first; the second one waits, then finds the entry complete and
//! reuses it. Files inside an entry are written atomically (see [`crate::atomic`]). Entries are
//! verified on reuse by their stage (precompute: the file's own hashes and invariants; unwrap:
//! the BLAKE3 of each file, recorded in `entry.json`); a damaged entry is recomputed.

use crate::error::{Error, Result};
use std::fs::File;
use std::path::{Path, PathBuf};

/// Environment variable naming the default cache directory.
pub const CACHE_ENV: &str = "SURFTEX_CACHE";

/// The cache root: `--cache-dir` if given, else `$SURFTEX_CACHE`, else `./cache`.
pub fn cache_root(flag: Option<&Path>) -> PathBuf {
    if let Some(p) = flag {
        return p.to_path_buf();
    }
    match std::env::var_os(CACHE_ENV) {
        Some(v) if !v.is_empty() => PathBuf::from(v),
        _ => PathBuf::from("cache"),
    }
}

/// Builds a cache key from labelled fields.
pub struct KeyBuilder {
    hasher: blake3::Hasher,
}

impl KeyBuilder {
    /// `stage` and `format_version` are always part of the key.
    pub fn new(stage: &str, format_version: u32) -> Self {
        let mut k = KeyBuilder { hasher: blake3::Hasher::new() };
        k.str("stage", stage);
        k.u64("format_version", format_version as u64);
        k
    }
    /// A builder without the `stage` and `format_version` fields, for a print that frames its
    /// own format label as its first field (synth's checkpoint fingerprint).
    pub fn unstaged() -> Self {
        KeyBuilder { hasher: blake3::Hasher::new() }
    }
    /// One field: label length (u64 LE), label, value length (u64 LE), value.
    pub fn bytes(&mut self, label: &str, bytes: &[u8]) -> &mut Self {
        self.hasher.update(&(label.len() as u64).to_le_bytes());
        self.hasher.update(label.as_bytes());
        self.hasher.update(&(bytes.len() as u64).to_le_bytes());
        self.hasher.update(bytes);
        self
    }
    pub fn str(&mut self, label: &str, s: &str) -> &mut Self {
        self.bytes(label, s.as_bytes())
    }
    pub fn u64(&mut self, label: &str, v: u64) -> &mut Self {
        self.bytes(label, &v.to_le_bytes())
    }
    pub fn f64(&mut self, label: &str, v: f64) -> &mut Self {
        self.bytes(label, &v.to_bits().to_le_bytes())
    }
    pub fn bool(&mut self, label: &str, v: bool) -> &mut Self {
        self.bytes(label, &[v as u8])
    }
    /// Hash a file's bytes into the key (streamed, memory-mapped by blake3 where possible).
    pub fn file(&mut self, label: &str, path: &Path) -> Result<&mut Self> {
        let digest = hash_file(path)?;
        Ok(self.bytes(label, digest.as_bytes()))
    }
    /// The key as 64 lowercase hex digits.
    pub fn finish(&self) -> String {
        self.hasher.finalize().to_hex().to_string()
    }
}

/// One entry directory of the cache, held under an exclusive lock while it is produced.
///
/// The lock file `<root>/<stage>/<key>.lock` exists only while a process holds or waits for
/// it: the holder removes it when the entry is dropped. That is safe because a process that
/// takes the lock then checks that the path still names the file it locked, and starts over if
/// the holder removed it meanwhile. A process killed with the lock held leaves a zero-byte lock
/// file behind; it is harmless (the next run locks and removes it).
pub struct Entry {
    pub dir: PathBuf,
    pub key: String,
    lock_path: PathBuf,
    _lock: File,
}

impl Entry {
    /// Open (creating if needed) `<root>/<stage>/<key>/` and lock it against concurrent
    /// producers. Blocks while another process holds the lock. Temporary files that dead
    /// processes left in the entry ([`crate::atomic`]'s `.tmp-<pid>-…`) are removed.
    pub fn lock(root: &Path, stage: &str, key: &str) -> Result<Entry> {
        let stage_dir = root.join(stage);
        std::fs::create_dir_all(&stage_dir).map_err(|e| {
            Error::input(&stage_dir, format!("cannot create cache directory: {e}"))
        })?;
        let lock_path = stage_dir.join(format!("{key}.lock"));
        let lock = loop {
            let lock = File::options()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&lock_path)
                .map_err(|e| Error::input(&lock_path, format!("cannot create lock file: {e}")))?;
            lock.lock().map_err(|e| Error::io(&lock_path, e))?;
            if same_file(&lock, &lock_path) {
                break lock;
            }
            // The previous holder removed the file while we waited on it: lock the new one.
        };
        let dir = stage_dir.join(key);
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::input(&dir, format!("cannot create cache entry: {e}")))?;
        crate::atomic::remove_stale_temporaries(&dir);
        Ok(Entry { dir, key: key.to_string(), lock_path, _lock: lock })
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// True when every named file of the entry exists (they are written atomically, so
    /// existence means complete).
    pub fn has_all(&self, names: &[&str]) -> bool {
        names.iter().all(|n| self.dir.join(n).is_file())
    }
}

impl Drop for Entry {
    fn drop(&mut self) {
        // Still holding the lock: nobody else can be inside the entry, and waiters re-check.
        let _ = std::fs::remove_file(&self.lock_path);
    }
}

/// Whether the open file `f` is the file at `path` (same device and inode).
fn same_file(f: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (f.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (f, path);
        true
    }
}

/// BLAKE3 of a file's bytes (streamed, memory-mapped where possible): the one file hash of
/// the crate (cache keys, unwrap's `entry.json`, weights' `blake3`, synth's fingerprint).
pub fn file_digest(path: &Path) -> Result<blake3::Hash> {
    let mut h = blake3::Hasher::new();
    h.update_mmap_rayon(path).map_err(|e| Error::io(path, e))?;
    Ok(h.finalize())
}

/// [`file_digest`] as 64 lowercase hex digits.
pub fn hash_file(path: &Path) -> Result<String> {
    Ok(file_digest(path)?.to_hex().to_string())
}
