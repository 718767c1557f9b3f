//! The crate-wide error type.
//!
//! Every error that can reach a user names *what* was wrong (the file or the
//! flag), *where* (the field, line or argument) and *how to fix it*. Library
//! code never panics on bad input; it returns one of these.

use std::path::{Path, PathBuf};

/// Result alias used throughout cloudref.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// An error that names the file or argument, the field, and the fix.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system I/O failure on a named path.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory involved.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A problem with the content of an input file (scene, mesh, table, image).
    #[error("{}: {field}: {message}{}", file.display(), fix_suffix(fix))]
    Input {
        /// The file whose content is wrong.
        file: PathBuf,
        /// The field, key, line or record in that file.
        field: String,
        /// What is wrong.
        message: String,
        /// How to fix it (may be empty).
        fix: String,
    },
    /// A bad command-line argument or a bad value passed to a library function.
    #[error("invalid {name}: {message}{}", fix_suffix(fix))]
    Argument {
        /// The flag, parameter or setting name.
        name: String,
        /// What is wrong.
        message: String,
        /// How to fix it (may be empty).
        fix: String,
    },
}

fn fix_suffix(fix: &str) -> String {
    if fix.is_empty() {
        String::new()
    } else {
        format!(" (fix: {fix})")
    }
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// A content error in `file` at `field`.
    pub fn input(
        file: impl AsRef<Path>,
        field: impl Into<String>,
        message: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Error::Input {
            file: file.as_ref().to_path_buf(),
            field: field.into(),
            message: message.into(),
            fix: fix.into(),
        }
    }

    /// A bad argument or parameter `name`.
    pub fn arg(
        name: impl Into<String>,
        message: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Error::Argument {
            name: name.into(),
            message: message.into(),
            fix: fix.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_file_field_and_fix() {
        let e = Error::input(
            "scenes/a.toml",
            "camera.fov_deg",
            "must be < 180",
            "use e.g. 45",
        );
        assert_eq!(
            e.to_string(),
            "scenes/a.toml: camera.fov_deg: must be < 180 (fix: use e.g. 45)"
        );
        let e = Error::arg("--x", "must be > 0, got -1", "");
        assert_eq!(e.to_string(), "invalid --x: must be > 0, got -1");
    }
}
