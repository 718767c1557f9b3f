//! Atomic file output: write to a temporary file in the destination's
//! directory, flush and sync it, then rename it over the destination.
//!
//! A reader (or a crash) never sees a half-written output file: either the old
//! file, or no file, or the complete new one. Every file cloudref writes goes
//! through [`write_atomic`].

use crate::{Error, Result};
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes a file atomically: `fill` receives a buffered writer on a temporary
/// file next to `path`; on success the file is synced and renamed to `path`.
/// On any error the temporary file is removed and `path` is left untouched.
pub fn write_atomic<F>(path: impl AsRef<Path>, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> Result<()>,
{
    let path = path.as_ref();
    let tmp = temp_path(path);
    let result = (|| {
        // Name the destination, not the hidden temporary, in the error: the
        // user asked for `path` (e.g. its directory does not exist).
        let file = fs::File::create(&tmp).map_err(|e| Error::io(path, e))?;
        let mut w = BufWriter::new(file);
        fill(&mut w)?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io(&tmp, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(&tmp, e))?;
        drop(file);
        fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Checks, before any work is done, that the output file `path` given by
/// `flag` can be created: its directory exists and `path` is not a
/// directory. Commands that write several files call this for each of them
/// first, so a bad second path fails before the first file is written (no
/// partial output).
pub fn check_output_path(path: impl AsRef<Path>, flag: &str) -> Result<()> {
    let path = path.as_ref();
    if path.is_dir() {
        return Err(Error::arg(
            flag,
            format!("{} is a directory", path.display()),
            "give a file name",
        ));
    }
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => Err(Error::arg(
            flag,
            format!("directory {} does not exist", dir.display()),
            "create it first or choose another path",
        )),
        _ => Ok(()),
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let path = path.as_ref();
    write_atomic(path, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}

/// The temporary sibling used while writing `path`: same directory (so the
/// rename stays on one file system), hidden, with the process id so two
/// processes writing the same target do not collide.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    let tmp_name = format!(".{name}.tmp{}", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp_name),
        _ => PathBuf::from(tmp_name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_no_file_and_keeps_old_content() {
        let dir = std::env::temp_dir().join(format!("cloudref-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let target = dir.join("x.bin");
        write_bytes_atomic(&target, b"old").unwrap();
        let r = write_atomic(&target, |w| {
            w.write_all(b"partial").unwrap();
            Err(Error::arg("test", "simulated failure", ""))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&target).unwrap(), b"old");
        assert!(!temp_path(&target).exists());
        write_bytes_atomic(&target, b"new").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_directory_is_an_io_error_naming_the_path() {
        let target = Path::new("/nonexistent-cloudref-dir/x.bin");
        let e = write_bytes_atomic(target, b"x").unwrap_err();
        assert!(e.to_string().contains("nonexistent-cloudref-dir"), "{e}");
    }
}
