//! The shipped data files, built into the binary so that an installed
//! `cloudref` (`cargo install --path .`) needs no source tree.
//!
//! Each default data file of `data/` — the transport table, the compact fit,
//! the RGB phase texture of the default droplets and their full Mie phase
//! functions (for the reference tracer) — is embedded with
//! `include_bytes!`. Where a render's data comes from, first match wins:
//!
//! 1. an explicit path (`--table`, `--fit`, [`crate::render::RenderSettings::table`]);
//! 2. the directory named by the environment variable [`DATA_ENV`]
//!    (`CLOUDREF_DATA=<dir>`: `<dir>/transport.ctt`, `<dir>/transport-fit.ctf`,
//!    `<dir>/phase-rgb-default.lut`, `<dir>/phase-mie-default.cpm`), when it
//!    is set and not empty;
//! 3. the embedded copy.
//!
//! The working directory is never searched: a stray `data/transport.ctt`
//! there does not take over. Errors in embedded data name it
//! `<embedded data/transport.ctt>` (see [`DataSource::label`]).

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// The environment variable naming a directory that replaces the embedded data.
pub const DATA_ENV: &str = "CLOUDREF_DATA";

/// A data file shipped in `data/` and embedded in the binary.
#[derive(Debug)]
pub struct Shipped {
    /// Its path in the repository, e.g. `data/transport.ctt`.
    pub name: &'static str,
    /// Its bytes as built into this binary.
    pub bytes: &'static [u8],
}

impl Shipped {
    /// The file name inside a data directory (`transport.ctt`).
    pub fn file_name(&self) -> &'static str {
        self.name.rsplit('/').next().unwrap_or(self.name)
    }
}

/// The transport table (`data/transport.ctt`, `render.transport = "table"`).
pub static TRANSPORT_TABLE: Shipped = Shipped {
    name: "data/transport.ctt",
    bytes: include_bytes!("../data/transport.ctt"),
};

/// The compact fit of the table (`data/transport-fit.ctf`, `render.transport = "fit"`).
pub static TRANSPORT_FIT: Shipped = Shipped {
    name: "data/transport-fit.ctf",
    bytes: include_bytes!("../data/transport-fit.ctf"),
};

/// The RGB phase texture of the default droplets (`data/phase-rgb-default.lut`).
pub static PHASE_LUT: Shipped = Shipped {
    name: "data/phase-rgb-default.lut",
    bytes: include_bytes!("../data/phase-rgb-default.lut"),
};

/// The full Mie phase functions of the default droplets at R, G, B, for the
/// reference tracer (`data/phase-mie-default.cpm`).
pub static PHASE_MIE: Shipped = Shipped {
    name: "data/phase-mie-default.cpm",
    bytes: include_bytes!("../data/phase-mie-default.cpm"),
};

/// The shipped files, in the order above.
pub static SHIPPED: [&Shipped; 4] = [&TRANSPORT_TABLE, &TRANSPORT_FIT, &PHASE_LUT, &PHASE_MIE];

/// Where one data file is read from.
#[derive(Clone, Debug, PartialEq)]
pub enum DataSource {
    /// A file on disk: an explicit path or one in the `CLOUDREF_DATA` directory.
    File {
        /// The file.
        path: PathBuf,
        /// Found through `CLOUDREF_DATA` (a missing file is then reported as such).
        from_env: bool,
    },
    /// The copy built into the binary.
    Embedded(&'static str),
}

impl DataSource {
    /// The source of `shipped`: `explicit` if given, else the file in the
    /// `CLOUDREF_DATA` directory if that variable is set, else the embedded copy.
    pub fn resolve(explicit: Option<&Path>, shipped: &'static Shipped) -> DataSource {
        let env = std::env::var_os(DATA_ENV).filter(|v| !v.is_empty());
        Self::resolve_in(explicit, env.as_deref().map(Path::new), shipped)
    }

    /// [`Self::resolve`] with the data directory given instead of read from
    /// the environment (`None`: use the embedded copy).
    pub fn resolve_in(
        explicit: Option<&Path>,
        data_dir: Option<&Path>,
        shipped: &'static Shipped,
    ) -> DataSource {
        if let Some(p) = explicit {
            return DataSource::File {
                path: p.to_path_buf(),
                from_env: false,
            };
        }
        match data_dir {
            Some(dir) => DataSource::File {
                path: dir.join(shipped.file_name()),
                from_env: true,
            },
            None => DataSource::Embedded(shipped.name),
        }
    }

    /// The name errors and reports use: the path, or `<embedded data/…>`.
    pub fn label(&self) -> PathBuf {
        match self {
            DataSource::File { path, .. } => path.clone(),
            DataSource::Embedded(name) => PathBuf::from(format!("<embedded {name}>")),
        }
    }

    /// Whether the data can be read (an embedded copy always can).
    pub fn exists(&self) -> bool {
        match self {
            DataSource::File { path, .. } => path.exists(),
            DataSource::Embedded(_) => true,
        }
    }

    /// The bytes: read from the file, or borrowed from the binary.
    pub fn bytes(&self) -> Result<Cow<'static, [u8]>> {
        match self {
            DataSource::File { path, from_env } => match std::fs::read(path) {
                Ok(b) => Ok(Cow::Owned(b)),
                Err(e) if *from_env && e.kind() == std::io::ErrorKind::NotFound => {
                    Err(Error::input(
                        path,
                        DATA_ENV,
                        "no such file in the data directory",
                        format!(
                            "copy it there from the repository's data/, or unset {DATA_ENV} \
                             to use the data built into cloudref"
                        ),
                    ))
                }
                Err(e) => Err(Error::io(path, e)),
            },
            DataSource::Embedded(name) => SHIPPED
                .iter()
                .find(|s| s.name == *name)
                .map(|s| Cow::Borrowed(s.bytes))
                .ok_or_else(|| {
                    Error::arg(
                        "data file",
                        format!("{name} is not built into cloudref"),
                        "pass the file's path explicitly",
                    )
                }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_path_wins_then_the_directory_then_the_embedded_copy() {
        let p = Path::new("my.ctt");
        let dir = Path::new("somewhere");
        assert_eq!(
            DataSource::resolve_in(Some(p), Some(dir), &TRANSPORT_TABLE).label(),
            PathBuf::from("my.ctt")
        );
        assert_eq!(
            DataSource::resolve_in(None, Some(dir), &TRANSPORT_TABLE).label(),
            dir.join("transport.ctt")
        );
        let e = DataSource::resolve_in(None, None, &TRANSPORT_FIT);
        assert_eq!(
            e.label(),
            PathBuf::from("<embedded data/transport-fit.ctf>")
        );
        assert!(e.exists());
        assert_eq!(e.bytes().unwrap().as_ref(), TRANSPORT_FIT.bytes);
    }

    #[test]
    fn a_file_missing_from_the_data_directory_names_the_variable() {
        let dir = std::env::temp_dir().join(format!("cloudref-data-none-{}", std::process::id()));
        let s = DataSource::resolve_in(None, Some(&dir), &PHASE_LUT);
        assert!(!s.exists());
        let e = s.bytes().unwrap_err().to_string();
        assert!(
            e.contains("phase-rgb-default.lut") && e.contains(DATA_ENV),
            "{e}"
        );
    }

    #[test]
    fn embedded_copies_are_the_repository_files() {
        for s in SHIPPED {
            assert!(s.bytes.len() > 64, "{}", s.name);
            assert!(s.name.starts_with("data/"));
        }
        assert_eq!(TRANSPORT_TABLE.file_name(), "transport.ctt");
    }
}
