//! Atomic file replacement: a reader of the run directory sees either the old file
//! or the complete new one, never a half-written file (e.g. ParaView reloading a
//! `.pvd` while the run rewrites it, or a run killed mid-write).
//!
//! The content is written to `NAME.tmp` beside the target, flushed and synced to
//! disk, then renamed over `NAME` (a rename within one directory is atomic on POSIX
//! file systems).

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name used while `path` is written: the file name with `.tmp` appended.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes a file atomically: `write` fills a buffered writer on `NAME.tmp`, which is
/// then synced and renamed to `path`. On any error the temporary file is removed and
/// `path` is left as it was. Returns what `write` returned.
pub fn write_atomic<T>(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<T>,
) -> io::Result<T> {
    let tmp = temporary_path(path);
    let result = (|| {
        let mut w = BufWriter::new(File::create(&tmp)?);
        let value = write(&mut w)?;
        w.flush()?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)?;
        Ok(value)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("softbead-io-{name}-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = scratch_dir("atomic-ok");
        let path = dir.join("series.pvd");
        fs::write(&path, "old").unwrap();
        let n = write_atomic(&path, |w| {
            w.write_all(b"new content")?;
            Ok(11)
        })
        .unwrap();
        assert_eq!(n, 11);
        assert_eq!(fs::read_to_string(&path).unwrap(), "new content");
        assert!(!temporary_path(&path).exists());
        assert_eq!(temporary_path(&path), dir.join("series.pvd.tmp"));
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = scratch_dir("atomic-err");
        let path = dir.join("a.vtu");
        fs::write(&path, "old").unwrap();
        let err = write_atomic(&path, |w| -> io::Result<()> {
            w.write_all(b"partial")?;
            Err(io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "disk on fire");
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        assert!(!temporary_path(&path).exists());
        fs::remove_dir_all(dir).unwrap();
    }
}
