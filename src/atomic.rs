//! Atomic file writes: write a temporary file in the destination's directory, fsync it, rename
//! it over the final name, fsync the directory. A crash or kill never leaves an incomplete file
//! under a final name; at worst a `.tmp-<pid>-*` file, which the next run that locks the same
//! cache entry removes ([`remove_stale_temporaries`]).
//!
//! The temporary file is `tempfile`'s [`NamedTempFile`] (unique name created with O_EXCL, removed
//! on drop, [`NamedTempFile::persist`] renames it); what this module adds is the fsyncs, the
//! `.tmp-<pid>-` prefix that lets a later run tell a dead writer's leftovers from a live one's,
//! and permissions as for any new file (0666 less the umask; tempfile's default is 0600).

use crate::error::{Error, Result};
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use tempfile::NamedTempFile;

/// What [`write_with_seek`]'s closure writes into: a writer that can also go back (to fill in a
/// header whose checksum covers bytes written after it).
pub trait WriteSeek: Write + Seek {}
impl<T: Write + Seek> WriteSeek for T {}

/// A file being written; becomes visible under its final name only on [`AtomicFile::commit`].
/// Dropped without commit, the temporary file is removed.
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    writer: BufWriter<NamedTempFile>,
}

impl AtomicFile {
    pub fn create(dest: impl AsRef<Path>) -> Result<Self> {
        let dest = dest.as_ref().to_path_buf();
        let dir = dest.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let prefix = format!(".tmp-{}-", std::process::id());
        let suffix = format!("-{name}");
        let mut b = tempfile::Builder::new();
        b.prefix(&prefix).suffix(&suffix);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            b.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let f = b.tempfile_in(dir).map_err(|e| Error::io(dir.join(format!("{prefix}*{suffix}")), e))?;
        Ok(AtomicFile { tmp: f.path().to_path_buf(), dest, writer: BufWriter::with_capacity(1 << 20, f) })
    }

    pub fn writer(&mut self) -> &mut BufWriter<NamedTempFile> {
        &mut self.writer
    }

    /// Flush, fsync, rename into place, fsync the directory.
    pub fn commit(self) -> Result<PathBuf> {
        let f = self.writer.into_inner().map_err(|e| Error::io(&self.tmp, e.into_error()))?;
        f.as_file().sync_all().map_err(|e| Error::io(&self.tmp, e))?;
        f.persist(&self.dest).map_err(|e| Error::io(&self.dest, e.error))?;
        if let Some(dir) = self.dest.parent() {
            if let Ok(d) = std::fs::File::open(if dir.as_os_str().is_empty() { Path::new(".") } else { dir }) {
                let _ = d.sync_all();
            }
        }
        Ok(self.dest)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.flush()
    }
}

/// Write `bytes` to `dest` atomically.
pub fn write_bytes(dest: impl AsRef<Path>, bytes: &[u8]) -> Result<PathBuf> {
    let mut f = AtomicFile::create(dest)?;
    let tmp = f.tmp.clone();
    f.writer().write_all(bytes).map_err(|e| Error::io(&tmp, e))?;
    f.commit()
}

/// Write with a closure that fills the writer; atomically committed only if it succeeds.
pub fn write_with(
    dest: impl AsRef<Path>,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<PathBuf> {
    let mut f = AtomicFile::create(dest)?;
    let tmp = f.tmp.clone();
    fill(f.writer()).map_err(|e| Error::io(&tmp, e))?;
    f.commit()
}

/// [`write_with`] for a closure that also seeks (the buffered writer flushes before it moves);
/// atomically committed only if it succeeds.
pub fn write_with_seek(
    dest: impl AsRef<Path>,
    fill: impl FnOnce(&mut dyn WriteSeek) -> std::io::Result<()>,
) -> Result<PathBuf> {
    let mut f = AtomicFile::create(dest)?;
    let tmp = f.tmp.clone();
    fill(f.writer()).map_err(|e| Error::io(&tmp, e))?;
    f.commit()
}

/// Remove the `.tmp-<pid>-…` files in `dir` whose writer process is gone (killed mid-write).
/// Callers hold the directory's cache lock, so no live writer of ours is inside; the process
/// check only spares an unrelated live process that reused the pid. Errors are ignored: a
/// leftover is wasted space, never a wrong result.
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(".tmp-")) else { continue };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else { continue };
        if pid != std::process::id() && !process_alive(pid) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Whether a process with this id exists (Linux: /proc; elsewhere assumed alive, so nothing
/// is removed).
fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_replaces_and_drop_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("out.bin");
        write_bytes(&dest, b"first").unwrap();
        write_bytes(&dest, b"second").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"second");
        let mut f = AtomicFile::create(dir.path().join("never.bin")).unwrap();
        f.write_all(b"half").unwrap();
        drop(f);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.bin")]);
    }

    /// write_with_seek: a header filled in after the payload lands at the start, and the file is
    /// exactly what was written (a payload larger than the buffer goes around it).
    #[test]
    fn write_with_seek_fills_in_the_front() {
        use std::io::SeekFrom;
        let dir = tempfile::tempdir().unwrap();
        let payload: Vec<u8> = (0..((3 << 20) + 12_345)).map(|i| (i % 253) as u8).collect();
        let dest = write_with_seek(dir.path().join("s.bin"), |w| {
            w.write_all(&[0u8; 8])?;
            w.write_all(&payload)?;
            w.seek(SeekFrom::Start(0))?;
            w.write_all(b"HEADER!!")
        })
        .unwrap();
        let got = std::fs::read(dest).unwrap();
        assert_eq!(&got[..8], b"HEADER!!");
        assert_eq!(&got[8..], &payload[..]);
    }

    /// Written files get the permissions of any new file (0666 less the umask), not tempfile's
    /// owner-only 0600.
    #[cfg(unix)]
    #[test]
    fn permissions_follow_the_umask() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let atomic = write_bytes(dir.path().join("atomic"), b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
    }
}
