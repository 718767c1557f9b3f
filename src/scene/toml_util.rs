//! TOML plumbing for scene files: `--set` overrides applied to the document,
//! error locations (line and dotted key from a byte span), and "did you mean"
//! suggestions by edit distance.

use crate::{Error, Result};

/// Levenshtein edit distance between two strings (by chars), from `strsim`
/// (the crate clap uses for its own "did you mean" suggestions).
pub fn edit_distance(a: &str, b: &str) -> usize {
    strsim::levenshtein(a, b)
}

/// The candidate closest to `word` by edit distance, if it is close enough
/// to be a plausible typo (distance ≤ max(2, len/3)) or shares a prefix.
pub fn closest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let best = candidates
        .iter()
        .map(|c| (edit_distance(word, c), *c))
        .min_by_key(|&(d, c)| (d, c.len()))?;
    let limit = (word.len() / 3).max(2);
    if best.0 <= limit || best.1.starts_with(word) || word.starts_with(best.1) {
        Some(best.1)
    } else {
        None
    }
}

/// Parses serde's "unknown field `x`, expected one of `a`, `b`" (or
/// "unknown variant ...", "expected `a`", "expected `a` or `b`") into the
/// offending word and the valid ones.
pub fn parse_unknown(message: &str) -> Option<(String, Vec<String>)> {
    let rest = message
        .strip_prefix("unknown field `")
        .or_else(|| message.strip_prefix("unknown variant `"))?;
    let end = rest.find('`')?;
    let word = rest[..end].to_string();
    let tail = &rest[end + 1..];
    let mut valid = Vec::new();
    let mut it = tail.split('`');
    it.next();
    for (k, s) in it.enumerate() {
        if k % 2 == 0 {
            valid.push(s.to_string());
        }
    }
    Some((word, valid))
}

/// 1-based line of byte `offset` in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// The dotted key at byte `offset` of a TOML document: the key of the
/// `key = value` line containing it, prefixed by the nearest `[table]` header
/// above; for a header line, the header itself.
pub fn key_at(text: &str, offset: usize) -> String {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = text[line_start..line_end].trim();
    let clean = |s: &str| s.trim().trim_matches('"').to_string();
    if line.starts_with('[') {
        return clean(line.trim_matches(|c| c == '[' || c == ']'));
    }
    let key = line.split('=').next().map(clean).unwrap_or_default();
    let header = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| clean(l.trim_matches(|c| c == '[' || c == ']')));
    match header {
        Some(h) if !h.is_empty() => format!("{h}.{key}"),
        _ => key,
    }
}

/// The 1-based line where the dotted `key` is set in `text` (a `key =` line
/// under the matching `[table]` header, or a header line for a table), if found.
pub fn find_key_line(text: &str, key: &str) -> Option<usize> {
    let (table, leaf) = match key.rfind('.') {
        Some(i) => (&key[..i], &key[i + 1..]),
        None => ("", key),
    };
    let mut current = String::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            current = line
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string();
            if current == key {
                return Some(n + 1);
            }
            continue;
        }
        if let Some((k, _)) = line.split_once('=') {
            let k = k.trim().trim_matches('"');
            if current == table && k == leaf {
                return Some(n + 1);
            }
            // Dotted keys inside a table, e.g. `sun.elevation_deg = 30` at top level.
            let full = if current.is_empty() {
                k.to_string()
            } else {
                format!("{current}.{k}")
            };
            if full == key {
                return Some(n + 1);
            }
        }
    }
    None
}

/// Parses one `--set` value with TOML value syntax (`4`, `1.5`, `true`,
/// `[1, 2, 3]`, `"text"`); a bare word that is not valid TOML (e.g.
/// `sphere`) is taken as a string.
pub fn parse_value(value: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or(toml::Value::String(value.to_string())),
        Err(_) => toml::Value::String(value.to_string()),
    }
}

/// Applies `key = value` overrides (dotted keys) to a parsed document,
/// creating tables as needed.
pub fn apply_overrides(doc: &mut toml::Table, overrides: &[(&str, &str)]) -> Result<()> {
    for &(key, value) in overrides {
        let parts: Vec<&str> = key.split('.').map(str::trim).collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(Error::arg(
                format!("--set {key}={value}"),
                "empty key segment",
                "use a dotted key such as render.iterations=4",
            ));
        }
        let mut table = &mut *doc;
        for (i, p) in parts[..parts.len() - 1].iter().enumerate() {
            let entry = table
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match entry {
                toml::Value::Table(t) => t,
                _ => {
                    return Err(Error::arg(
                        format!("--set {key}={value}"),
                        format!("`{}` is a value, not a table", parts[..=i].join(".")),
                        "set the value itself, not a key below it",
                    ))
                }
            };
        }
        table.insert(parts[parts.len() - 1].to_string(), parse_value(value));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_and_suggestions() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("fov_deg", "fov_deg"), 0);
        assert_eq!(
            closest("fovdeg", &["position", "fov_deg", "width"]),
            Some("fov_deg")
        );
        assert_eq!(closest("zzzzzzzz", &["position", "fov_deg"]), None);
    }

    #[test]
    fn parses_serde_unknown_messages() {
        let (w, v) =
            parse_unknown("unknown field `fovdeg`, expected one of `position`, `fov_deg`").unwrap();
        assert_eq!(w, "fovdeg");
        assert_eq!(v, vec!["position", "fov_deg"]);
        let (w, v) = parse_unknown("unknown variant `tabel`, expected `table` or `fit`").unwrap();
        assert_eq!(w, "tabel");
        assert_eq!(v, vec!["table", "fit"]);
    }

    #[test]
    fn keys_and_lines() {
        let t = "time = 1\n[camera]\nfov_deg = 40\n\n[cloud.hypertexture]\ndepth_m = 3\n";
        assert_eq!(key_at(t, t.find("40").unwrap()), "camera.fov_deg");
        assert_eq!(
            key_at(t, t.find("depth").unwrap()),
            "cloud.hypertexture.depth_m"
        );
        assert_eq!(key_at(t, 1), "time");
        assert_eq!(find_key_line(t, "camera.fov_deg"), Some(3));
        assert_eq!(find_key_line(t, "cloud.hypertexture"), Some(5));
        assert_eq!(find_key_line(t, "time"), Some(1));
        assert_eq!(find_key_line(t, "camera.width"), None);
    }

    #[test]
    fn overrides_set_nested_values() {
        let mut d: toml::Table = toml::from_str("[render]\niterations = 10\n").unwrap();
        apply_overrides(
            &mut d,
            &[
                ("render.iterations", "4"),
                ("cloud.shape", "sphere"),
                ("sun.irradiance", "[1, 2, 3]"),
            ],
        )
        .unwrap();
        assert_eq!(d["render"]["iterations"].as_integer(), Some(4));
        assert_eq!(d["cloud"]["shape"].as_str(), Some("sphere"));
        assert_eq!(d["sun"]["irradiance"].as_array().unwrap().len(), 3);
        assert!(apply_overrides(&mut d, &[("render.iterations.x", "1")]).is_err());
        assert!(apply_overrides(&mut d, &[("render..x", "1")]).is_err());
    }
}
