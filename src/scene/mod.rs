//! Scene files: a TOML description of camera, lights, cloud, atmosphere,
//! output and render settings (see `docs/scene-format.md` for every field,
//! its default and a complete example).
//!
//! ```toml
//! [camera]
//! position = [0.0, 1500.0, -5000.0]
//! look_at = [0.0, 1700.0, 0.0]
//!
//! [cloud]
//! shape = "cumulus"
//! [cloud.hypertexture]
//! enabled = true
//! ```
//!
//! Loading is strict: unknown keys are errors naming the key and the closest
//! valid one; every value is range-checked; errors name the file, the dotted
//! field and its line, and the fix. `--set key=value` overrides are applied to
//! the parsed TOML document *before* deserialising, so they get exactly the
//! same checks and messages as values written in the file.
//!
//! Conventions: metres, +y up, degrees only in `*_deg` fields. The sun's
//! `direction` is the direction light *travels* (from the sun toward the
//! scene); `elevation_deg`/`azimuth_deg` locate the sun itself: the unit vector
//! toward the sun is `(cos e cos a, sin e, cos e sin a)` (azimuth from +x
//! toward +z).

#![warn(missing_docs)]

mod cloud;
mod toml_util;
mod types;
mod validate;

pub use cloud::scene_mesh;
pub use toml_util::{closest, edit_distance};
pub use types::*;
pub use validate::{available_memory_bytes, estimated_memory_bytes};

use std::path::{Path, PathBuf};

use crate::{Error, Result};

impl Scene {
    /// Loads and validates a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene> {
        Self::load_with_overrides(path, &[])
    }

    /// Loads a scene file, applies `--set` style overrides (`("render.iterations", "4")`:
    /// dotted key, TOML value syntax; a bare word is a string), then validates.
    pub fn load_with_overrides(
        path: impl AsRef<Path>,
        overrides: &[(&str, &str)],
    ) -> Result<Scene> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml_str_with_overrides(&text, path, overrides)
    }

    /// Parses scene text; `virtual_path` names it in errors and anchors
    /// relative paths (mesh, optics table) at its directory.
    pub fn from_toml_str(text: &str, virtual_path: impl AsRef<Path>) -> Result<Scene> {
        Self::from_toml_str_with_overrides(text, virtual_path, &[])
    }

    /// [`Scene::from_toml_str`] with overrides (see [`Scene::load_with_overrides`]).
    pub fn from_toml_str_with_overrides(
        text: &str,
        virtual_path: impl AsRef<Path>,
        overrides: &[(&str, &str)],
    ) -> Result<Scene> {
        let file = virtual_path.as_ref();
        // 1. Syntax, with the line of the error in the original text.
        let mut doc: toml::Table = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| toml_util::line_of(text, s.start));
            Error::input(
                file,
                match line {
                    Some(l) => format!("line {l}"),
                    None => "syntax".to_string(),
                },
                format!("TOML syntax error: {}", e.message().trim()),
                "fix the TOML syntax (strings in double quotes, arrays in [ ], one key per line)",
            )
        })?;
        // 2. Overrides on the document, then deserialise from text so that
        // type errors carry a span we can turn into a dotted key.
        let (de_text, overridden) = if overrides.is_empty() {
            (text.to_string(), false)
        } else {
            toml_util::apply_overrides(&mut doc, overrides)?;
            let s = toml::to_string(&doc)
                .map_err(|e| Error::arg("--set", format!("cannot apply overrides: {e}"), ""))?;
            (s, true)
        };
        let mut scene: Scene = toml::from_str(&de_text)
            .map_err(|e| describe_de_error(&e, file, text, &de_text, overridden, overrides))?;
        scene.source = file.to_path_buf();
        scene.base_dir = file
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        validate::validate(&mut scene, text, overrides)?;
        Ok(scene)
    }
}

impl Scene {
    /// The scene as TOML with every value resolved (defaults filled in,
    /// overrides applied, paths resolved): a reproducible record of what was
    /// rendered. Loading it again gives an equal scene.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self)
            .map_err(|e| Error::arg("scene", format!("cannot write the scene as TOML: {e}"), ""))
    }
}

fn describe_de_error(
    e: &toml::de::Error,
    file: &Path,
    original: &str,
    de_text: &str,
    overridden: bool,
    overrides: &[(&str, &str)],
) -> Error {
    let msg = e.message().trim().to_string();
    let key = e
        .span()
        .map(|s| toml_util::key_at(de_text, s.start))
        .unwrap_or_default();
    let mut field = if key.is_empty() {
        "scene".to_string()
    } else {
        key.clone()
    };
    // Where an override set this key, say so; otherwise give the line.
    if let Some((k, v)) = overrides
        .iter()
        .find(|(k, _)| !key.is_empty() && (*k == key || k.starts_with(&format!("{key}."))))
    {
        field = format!("--set {k}={v}");
    } else if let Some(l) = if overridden {
        toml_util::find_key_line(original, &key)
    } else {
        e.span().map(|s| toml_util::line_of(original, s.start))
    } {
        field = format!("{field} (line {l})");
    }
    if let Some((word, valid)) = toml_util::parse_unknown(&msg) {
        let refs: Vec<&str> = valid.iter().map(String::as_str).collect();
        let fix = match toml_util::closest(&word, &refs) {
            Some(c) => format!("did you mean `{c}`? valid: {}", valid.join(", ")),
            None => format!("valid: {}", valid.join(", ")),
        };
        let what = if msg.starts_with("unknown variant") {
            "unknown value"
        } else {
            "unknown key"
        };
        return Error::input(file, field, format!("{what} `{word}`"), fix);
    }
    Error::input(
        file,
        field,
        msg,
        "see docs/scene-format.md for the expected type and range",
    )
}
