//! The framing of cloudref's small shipped data files (the RGB phase
//! texture, the Mie phase functions): an 8-byte magic, a u32 format
//! version, a u32 length H and H bytes of JSON header, the body, and the
//! FNV-1a 64 of every preceding byte (little-endian throughout).
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | 8 bytes | magic |
//! | 8 | u32 | version |
//! | 12 | u32 | H, length of the JSON header in bytes |
//! | 16 | H bytes | JSON header |
//! | 16 + H | … | body |
//! | end − 8 | u64 | FNV-1a 64 of every preceding byte |

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::checksum::fnv1a64;
use crate::{Error, Result};

/// A file's identity: what errors call it and how to fix a bad one.
pub struct Kind<'a> {
    /// The magic bytes.
    pub magic: &'a [u8; 8],
    /// The format version this build reads and writes.
    pub version: u32,
    /// What the file is, for "not a cloudref …" (e.g. `phase-LUT file`).
    pub name: &'a str,
    /// The fix every error proposes.
    pub fix: &'a str,
}

/// The framed bytes of `header` (as JSON) and `body`.
pub fn frame<H: Serialize>(kind: &Kind, header: &H, body: &[u8]) -> Result<Vec<u8>> {
    let json = serde_json::to_vec(header)
        .map_err(|e| Error::arg(kind.name, e.to_string(), "report this bug"))?;
    let mut b = Vec::with_capacity(24 + json.len() + body.len());
    b.extend_from_slice(kind.magic);
    b.extend_from_slice(&kind.version.to_le_bytes());
    b.extend_from_slice(&(json.len() as u32).to_le_bytes());
    b.extend_from_slice(&json);
    b.extend_from_slice(body);
    let h = fnv1a64(&b);
    b.extend_from_slice(&h.to_le_bytes());
    Ok(b)
}

/// The header and the body of framed bytes `b` (`path` names the file in
/// errors), after the checks of the magic, the version, the size, the
/// checksum and the header's JSON, in that order: each failure is an error
/// naming the file, the field (`magic`, `version`, `size`, `checksum`,
/// `header`) and [`Kind::fix`].
pub fn unframe<'b, H: DeserializeOwned>(
    kind: &Kind,
    b: &'b [u8],
    path: &Path,
) -> Result<(H, &'b [u8])> {
    let bad = |field: &str, msg: String| Error::input(path, field, msg, kind.fix);
    if b.len() < 24 || &b[0..8] != kind.magic {
        return Err(bad("magic", format!("not a cloudref {}", kind.name)));
    }
    let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    if u32_at(8) != kind.version {
        return Err(bad(
            "version",
            format!(
                "version {}, this cloudref reads {}",
                u32_at(8),
                kind.version
            ),
        ));
    }
    let h = u32_at(12) as usize;
    if b.len() < 24 + h {
        return Err(bad("size", format!("{} bytes: truncated", b.len())));
    }
    let mut hb = [0u8; 8];
    hb.copy_from_slice(&b[b.len() - 8..]);
    if u64::from_le_bytes(hb) != fnv1a64(&b[..b.len() - 8]) {
        return Err(bad(
            "checksum",
            "FNV-1a hash mismatch (corrupt file)".into(),
        ));
    }
    let header: H = serde_json::from_slice(&b[16..16 + h])
        .map_err(|e| bad("header", format!("bad JSON header: {e}")))?;
    Ok((header, &b[16 + h..b.len() - 8]))
}
