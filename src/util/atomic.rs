//! Atomic file output: write to a temporary file in the destination's
//! directory ([`tempfile::NamedTempFile`]), flush and sync it, then rename it
//! over the destination.
//!
//! A reader (or a crash) never sees a half-written output file: either the old
//! file, or no file, or the complete new one. The temporary file is removed
//! when the write fails *or panics* (it is deleted when dropped, and a panic
//! unwinds through the drop). Every file cloudref writes goes through
//! [`write_atomic`].
//!
//! Before any work is done, commands check their output paths with
//! [`check_output_path`] (the directory exists) and [`output_format`] (the
//! file's extension names a format the flag writes).

use crate::{Error, Result};
use std::ffi::OsStr;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Writes a file atomically: `fill` receives a buffered writer on a temporary
/// file next to `path`; on success the file is synced and renamed to `path`.
/// On any error (or a panic in `fill`) the temporary file is removed and
/// `path` is left untouched.
pub fn write_atomic<F>(path: impl AsRef<Path>, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> Result<()>,
{
    let path = path.as_ref();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    // Name the destination, not the hidden temporary, in the error: the user
    // asked for `path` (e.g. its directory does not exist).
    let prefix = format!(".{name}.tmp");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    // A temporary file is created 0600; the output is an ordinary file, so
    // it is created 0666 less the umask, as `File::create` would make it.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir).map_err(|e| Error::io(path, e))?;
    let mut w = BufWriter::new(tmp);
    fill(&mut w)?;
    let tmp = w
        .into_inner()
        .map_err(|e| Error::io(path, e.into_error()))?;
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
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
            format!(
                "directory {} does not exist, so {} cannot be written",
                dir.display(),
                path.display()
            ),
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

/// A kind of file an output flag writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// 8-bit sRGB PNG.
    Png,
    /// Linear multi-layer OpenEXR.
    Exr,
    /// Monte-Carlo transport table (`.ctt`).
    Table,
    /// Compact transport fit (`.ctf`).
    Fit,
    /// RGB phase texture (`.lut`).
    PhaseLut,
    /// The full Mie phase functions of R, G, B (`.cpm`).
    MiePhases,
    /// Wavefront OBJ mesh.
    Obj,
    /// Optics table file (binary format v1; no conventional extension).
    OpticsTable,
    /// JSON document.
    Json,
    /// Comma-separated values.
    Csv,
}

impl OutputFormat {
    /// What the format is called in messages.
    pub fn describe(self) -> &'static str {
        match self {
            OutputFormat::Png => "a PNG image",
            OutputFormat::Exr => "an OpenEXR image",
            OutputFormat::Table => "a transport table",
            OutputFormat::Fit => "a compact transport fit",
            OutputFormat::PhaseLut => "an RGB phase texture",
            OutputFormat::MiePhases => "a table of Mie phase functions",
            OutputFormat::Obj => "a Wavefront OBJ mesh",
            OutputFormat::OpticsTable => "an optics table (binary format v1)",
            OutputFormat::Json => "a JSON document",
            OutputFormat::Csv => "a CSV table",
        }
    }

    /// The extension that names the format, if it has one.
    pub fn extension(self) -> Option<&'static str> {
        match self {
            OutputFormat::Png => Some("png"),
            OutputFormat::Exr => Some("exr"),
            OutputFormat::Table => Some("ctt"),
            OutputFormat::Fit => Some("ctf"),
            OutputFormat::PhaseLut => Some("lut"),
            OutputFormat::MiePhases => Some("cpm"),
            OutputFormat::Obj => Some("obj"),
            OutputFormat::OpticsTable => None,
            OutputFormat::Json => Some("json"),
            OutputFormat::Csv => Some("csv"),
        }
    }
}

/// What a known file extension (lower case) says the file is; `None` for an
/// extension cloudref does not know (`.bin`, `.tmp`, …).
fn extension_meaning(ext: &str) -> Option<&'static str> {
    Some(match ext {
        "png" => "a PNG image",
        "exr" => "an OpenEXR image",
        "ctt" => "a transport table",
        "ctf" => "a compact transport fit",
        "lut" => "an RGB phase texture",
        "cpm" => "a table of Mie phase functions",
        "obj" => "a Wavefront OBJ mesh",
        "json" => "a JSON document",
        "csv" => "a CSV table",
        "toml" => "a TOML file",
        "jpg" | "jpeg" | "tif" | "tiff" | "hdr" | "bmp" | "gif" | "webp" | "tga" | "pfm" => {
            "an image format cloudref does not write"
        }
        _ => return None,
    })
}

/// The format that the output flag `flag`, which can write any of `formats`
/// (the first is its default), writes to `path`, chosen from the file's
/// extension (case-insensitive). A file without an extension, or with one
/// cloudref does not know, gets the default. An extension that names another
/// format (`-o x.exr` on a flag that writes only PNG) is an error naming the
/// flag, the file and the fix, so that no file ever holds bytes its name
/// does not announce.
pub fn output_format(
    path: impl AsRef<Path>,
    flag: &str,
    formats: &[OutputFormat],
) -> Result<OutputFormat> {
    let path = path.as_ref();
    let Some(&default) = formats.first() else {
        return Err(Error::arg(flag, "writes no format", ""));
    };
    let Some(ext) = path
        .extension()
        .and_then(OsStr::to_str)
        .map(str::to_ascii_lowercase)
    else {
        return Ok(default);
    };
    if let Some(f) = formats.iter().find(|f| f.extension() == Some(ext.as_str())) {
        return Ok(*f);
    }
    let Some(meaning) = extension_meaning(&ext) else {
        return Ok(default);
    };
    let writes: Vec<&str> = formats.iter().map(|f| f.describe()).collect();
    let names: Vec<String> = formats
        .iter()
        .filter_map(|f| f.extension())
        .map(|e| format!("{}", path.with_extension(e).display()))
        .collect();
    let fix = if names.is_empty() {
        "give the file another extension".to_string()
    } else {
        format!("name it {}", names.join(" or "))
    };
    Err(Error::arg(
        flag,
        format!(
            "{} ends in .{ext}, which names {meaning}, but {flag} writes {}",
            path.display(),
            writes.join(" or ")
        ),
        fix,
    ))
}

/// [`check_output_path`] and [`output_format`] for a flag that writes one
/// format: the path is usable and its extension does not contradict it.
pub fn check_output_file(path: impl AsRef<Path>, flag: &str, format: OutputFormat) -> Result<()> {
    let path = path.as_ref();
    check_output_path(path, flag)?;
    output_format(path, flag, &[format]).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("cloudref-atomic-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[cfg(unix)]
    #[test]
    fn output_gets_the_permissions_of_an_ordinary_new_file() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("mode");
        let plain = dir.join("plain.bin");
        fs::File::create(&plain).unwrap();
        let atomic = dir.join("atomic.bin");
        write_bytes_atomic(&atomic, b"x").unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        // Both are 0666 less the umask (0644 under the usual 022), not the
        // temporary file's 0600 (under umask 077 both are 0600 and the test
        // cannot tell).
        assert_eq!(mode(&atomic), mode(&plain));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_leaves_no_temp_file_and_keeps_old_content() {
        let dir = scratch("fail");
        let target = dir.join("x.bin");
        write_bytes_atomic(&target, b"old").unwrap();
        let r = write_atomic(&target, |w| {
            w.write_all(b"partial").unwrap();
            Err(Error::arg("test", "simulated failure", ""))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&target).unwrap(), b"old");
        assert_eq!(entries(&dir), ["x.bin"]);
        write_bytes_atomic(&target, b"new").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        assert_eq!(entries(&dir), ["x.bin"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn panicking_write_leaves_neither_the_file_nor_a_temp_file() {
        let dir = scratch("panic");
        let target = dir.join("y.exr");
        let r = std::panic::catch_unwind(|| {
            let _ = write_atomic(&target, |w| {
                w.write_all(&[7u8; 100_000]).unwrap();
                panic!("simulated crash in the middle of a write");
            });
        });
        assert!(r.is_err());
        assert!(entries(&dir).is_empty(), "{:?}", entries(&dir));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_directory_is_an_io_error_naming_the_path() {
        let target = Path::new("/nonexistent-cloudref-dir/x.bin");
        let e = write_bytes_atomic(target, b"x").unwrap_err();
        assert!(e.to_string().contains("nonexistent-cloudref-dir"), "{e}");
    }

    #[test]
    fn output_format_follows_the_extension_or_names_the_mismatch() {
        use OutputFormat::*;
        let both = [Png, Exr];
        assert_eq!(output_format("a.png", "-o", &both).unwrap(), Png);
        assert_eq!(output_format("a.EXR", "-o", &both).unwrap(), Exr);
        assert_eq!(output_format("a", "-o", &both).unwrap(), Png);
        assert_eq!(output_format("a.bin", "-o", &[Exr]).unwrap(), Exr);
        let e = output_format("d/x.png", "--exr", &[Exr])
            .unwrap_err()
            .to_string();
        assert!(e.contains("--exr") && e.contains("d/x.png"), "{e}");
        assert!(e.contains("name it d/x.exr"), "{e}");
        let e = output_format("x.jpg", "-o", &both).unwrap_err().to_string();
        assert!(e.contains("x.png or x.exr"), "{e}");
        let e = output_format("t.ctt", "-o", &[Fit])
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.ctf"), "{e}");
    }
}
