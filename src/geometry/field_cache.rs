//! A content-addressed cache of distance fields on disk: a static mesh's
//! field is built once and read back by every later render of it.
//!
//! - **Key:** a 128-bit hash of the format version, the mesh (every vertex
//!   and index, bit for bit), the layer depth and the resolution: the whole
//!   input of [`DistanceField::build`], so a hit is the field the build
//!   would make, bit for bit.
//! - **File:** `<dir>/field-<key>.cdf`: the magic `CRDF`, the format
//!   version, the key, the payload's length and its FNV-1a checksum, then
//!   [`DistanceField::to_bytes`].
//! - **Safety:** a file is written under a temporary name and renamed into
//!   place, so a reader never sees half a file and concurrent writers of
//!   the same key leave one complete file. A file that fails any check
//!   (magic, version, key, length, checksum, [`DistanceField::from_bytes`])
//!   is a miss: the field is rebuilt and the file replaced.
//! - **Where:** the directory the caller gives (`cloudref render` takes
//!   `CLOUDREF_CACHE_DIR`, else `$XDG_CACHE_HOME/cloudref`, else
//!   `$HOME/.cache/cloudref`; `--no-cache` turns it off). Deleting the
//!   directory is always safe.

use std::path::{Path, PathBuf};

use super::bvh::Bvh;
use super::distance::DistanceField;
use super::mesh::Mesh;
use crate::Result;

/// Version of the file format and of the build it caches (bump it when
/// [`DistanceField::build`] changes its output).
pub const FORMAT_VERSION: u32 = 1;

const MAGIC: &[u8; 4] = b"CRDF";

/// What the cache did for one build (the `--json` field `cloud_cache`).
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CacheUse {
    /// No cache was asked for (or the cloud has no distance field).
    #[default]
    Off,
    /// The field was read from the cache.
    Hit,
    /// A frame of an animation of a static mesh: the previous frame's cloud
    /// is reused (only the noise moves), nothing is built or read.
    Reused,
    /// The field was built and stored.
    Miss,
    /// The field was built; storing it failed (the reason). The render is
    /// unaffected.
    Unwritable(String),
}

/// FNV-1a over `bytes`, from `seed`.
fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    let mut h = seed;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The key of a build: two independent 64-bit hashes of its inputs.
pub fn key(mesh: &Mesh, depth: f32, resolution: u32) -> [u64; 2] {
    let mut input = Vec::with_capacity(16 + 12 * mesh.positions.len() + 12 * mesh.triangles.len());
    input.extend(FORMAT_VERSION.to_le_bytes());
    input.extend(depth.to_bits().to_le_bytes());
    input.extend(resolution.to_le_bytes());
    input.extend((mesh.positions.len() as u64).to_le_bytes());
    for p in &mesh.positions {
        for x in p.to_array() {
            input.extend(x.to_bits().to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        for i in t {
            input.extend(i.to_le_bytes());
        }
    }
    [
        fnv1a(0xcbf2_9ce4_8422_2325, &input),
        fnv1a(0x84222325_cbf29ce4 ^ 0x9e37_79b9_7f4a_7c15, &input),
    ]
}

/// The cache file of `key` in `dir`.
pub fn path(dir: &Path, key: [u64; 2]) -> PathBuf {
    dir.join(format!("field-{:016x}{:016x}.cdf", key[0], key[1]))
}

/// The field stored at `file` for `key`, if the file passes every check.
pub fn read(file: &Path, key: [u64; 2]) -> Option<DistanceField> {
    let b = std::fs::read(file).ok()?;
    let head = 4 + 4 + 16 + 8 + 8;
    if b.len() < head || &b[0..4] != MAGIC {
        return None;
    }
    let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap_or([0; 4]));
    let u64_at = |i: usize| u64::from_le_bytes(b[i..i + 8].try_into().unwrap_or([0; 8]));
    if u32_at(4) != FORMAT_VERSION || u64_at(8) != key[0] || u64_at(16) != key[1] {
        return None;
    }
    let payload = &b[head..];
    if u64_at(24) != payload.len() as u64 || u64_at(32) != fnv1a(0xcbf2_9ce4_8422_2325, payload) {
        return None;
    }
    DistanceField::from_bytes(payload)
}

/// Stores `field` at `file` for `key`: written under a temporary name in
/// the same directory, then renamed into place.
pub fn write(file: &Path, key: [u64; 2], field: &DistanceField) -> std::io::Result<()> {
    let dir = file.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let payload = field.to_bytes();
    let mut b = Vec::with_capacity(40 + payload.len());
    b.extend(MAGIC);
    b.extend(FORMAT_VERSION.to_le_bytes());
    b.extend(key[0].to_le_bytes());
    b.extend(key[1].to_le_bytes());
    b.extend((payload.len() as u64).to_le_bytes());
    b.extend(fnv1a(0xcbf2_9ce4_8422_2325, &payload).to_le_bytes());
    b.extend(payload);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let tmp = dir.join(format!(
        ".{}.{}.{nanos}.tmp",
        file.file_name().and_then(|n| n.to_str()).unwrap_or("field"),
        std::process::id()
    ));
    let done = std::fs::write(&tmp, &b).and_then(|_| std::fs::rename(&tmp, file));
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// [`DistanceField::build`] through the cache in `dir` (none: a plain
/// build): a hit reads the field, a miss builds and stores it.
pub fn build_cached(
    mesh: &Mesh,
    bvh: &Bvh,
    depth: f32,
    resolution: u32,
    memory_limit: u64,
    dir: Option<&Path>,
) -> Result<(DistanceField, CacheUse)> {
    let Some(dir) = dir else {
        let f = DistanceField::build(mesh, bvh, depth, resolution, memory_limit)?;
        return Ok((f, CacheUse::Off));
    };
    let k = key(mesh, depth, resolution);
    let file = path(dir, k);
    if let Some(f) = read(&file, k) {
        return Ok((f, CacheUse::Hit));
    }
    let f = DistanceField::build(mesh, bvh, depth, resolution, memory_limit)?;
    let used = match write(&file, k, &f) {
        Ok(()) => CacheUse::Miss,
        Err(e) => CacheUse::Unwritable(format!("{}: {e}", file.display())),
    };
    Ok((f, used))
}

/// The cache directory `cloudref render` uses: `CLOUDREF_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/cloudref`, else `$HOME/.cache/cloudref`; `None` when
/// none of them is set.
pub fn default_dir() -> Option<PathBuf> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
    if let Some(d) = var("CLOUDREF_CACHE_DIR") {
        return Some(PathBuf::from(d));
    }
    if let Some(d) = var("XDG_CACHE_HOME") {
        return Some(PathBuf::from(d).join("cloudref"));
    }
    var("HOME").map(|h| PathBuf::from(h).join(".cache").join("cloudref"))
}
