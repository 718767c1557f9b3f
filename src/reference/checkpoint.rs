//! Checkpoints of a reference run: the per-pixel sums and sums of squares
//! after a whole number of samples, so an interrupted (or finished) run can
//! be resumed — or extended to more samples — with nothing lost.
//!
//! Why resuming gives the same bits: sample j of pixel i draws from
//! `Rng::for_item(seed, [i, j])` and is added to that pixel's f64 sums in
//! order of j, whatever the pass boundaries or thread count. A run resumed
//! from a checkpoint of `done` samples therefore continues every pixel's
//! sums exactly where the uninterrupted run would be after `done` samples.
//!
//! File (little-endian): magic `CLDREFRC`, u32 version (1), u64 fingerprint
//! (FNV-1a-64 of the scene as JSON without its path, the image size, seed,
//! phase choice, jitter, environment and the number of accumulated values),
//! u64 samples done, u64 next pass size, u64 number of f64 values V, V f64,
//! u64 FNV-1a-64 of everything before. Written atomically (temp + rename).

use std::path::{Path, PathBuf};

use crate::scene::Scene;
use crate::transport::table::fnv1a64;
use crate::{Error, Result};

use super::ReferenceSettings;

const MAGIC: &[u8; 8] = b"CLDREFRC";
const VERSION: u32 = 1;

/// Where and how often a reference run saves its state.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointSettings {
    /// The checkpoint file (written atomically after passes, and at the end).
    pub path: PathBuf,
    /// Minimum seconds between two checkpoints during the run (0: after every pass).
    pub every_s: f64,
    /// Start from `path` when it exists (it must come from the same scene and settings).
    pub resume: bool,
}

/// The state of a run after `done` samples per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// [`fingerprint`] of the run that wrote it.
    pub fingerprint: u64,
    /// Samples per pixel accumulated.
    pub done: u64,
    /// Size of the next pass.
    pub pass: u64,
    /// Per pixel and value: sum, sum of squares.
    pub sums: Vec<f64>,
}

/// The identity of a run's accumulators: two runs with the same fingerprint
/// draw the same samples into the same sums.
pub fn fingerprint(
    scene: &Scene,
    settings: &ReferenceSettings,
    width: usize,
    height: usize,
    n_values: usize,
) -> u64 {
    let mut v = serde_json::to_value(scene).unwrap_or(serde_json::Value::Null);
    if let Some(o) = v.as_object_mut() {
        // The same scene read from another path is the same run.
        o.remove("source");
    }
    let key = serde_json::json!({
        "scene": v,
        "width": width,
        "height": height,
        "seed": settings.seed,
        "truncated": settings.truncated,
        "jitter": settings.jitter,
        "environment": settings.environment,
        "walks": settings.walks.name(),
        "values": n_values,
        "version": VERSION,
    });
    fnv1a64(key.to_string().as_bytes())
}

/// Writes `c` to `path` atomically.
pub fn write(path: &Path, c: &Checkpoint) -> Result<()> {
    let mut b = Vec::with_capacity(48 + 8 * c.sums.len());
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&c.fingerprint.to_le_bytes());
    b.extend_from_slice(&c.done.to_le_bytes());
    b.extend_from_slice(&c.pass.to_le_bytes());
    b.extend_from_slice(&(c.sums.len() as u64).to_le_bytes());
    for v in &c.sums {
        b.extend_from_slice(&v.to_le_bytes());
    }
    let h = fnv1a64(&b);
    b.extend_from_slice(&h.to_le_bytes());
    crate::util::atomic::write_bytes_atomic(path, &b)
}

/// Reads a checkpoint; `Ok(None)` when `path` does not exist.
pub fn read(path: &Path) -> Result<Option<Checkpoint>> {
    let b = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(path, e)),
    };
    let bad = |field: &str, msg: String| {
        Error::input(
            path,
            field,
            msg,
            "delete the checkpoint (the run then starts from zero samples)",
        )
    };
    if b.len() < 52 || &b[..8] != MAGIC {
        return Err(bad(
            "magic",
            "not a cloudref reference checkpoint".to_string(),
        ));
    }
    let (body, tail) = b.split_at(b.len() - 8);
    let sum = u64::from_le_bytes(tail.try_into().unwrap_or([0; 8]));
    if fnv1a64(body) != sum {
        return Err(bad(
            "checksum",
            "checksum mismatch (truncated or corrupted file)".to_string(),
        ));
    }
    let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let u64_at = |o: usize| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[o..o + 8]);
        u64::from_le_bytes(a)
    };
    let version = u32_at(8);
    if version != VERSION {
        return Err(bad(
            "version",
            format!("version {version}, this build reads {VERSION}"),
        ));
    }
    let fingerprint = u64_at(12);
    let done = u64_at(20);
    let pass = u64_at(28);
    let n = u64_at(36);
    if body.len() != 44 + 8 * n as usize || n > (1 << 40) {
        return Err(bad(
            "values",
            format!("declares {n} values but holds {} bytes", body.len()),
        ));
    }
    let sums = body[44..]
        .chunks_exact(8)
        .map(|c| {
            let mut a = [0u8; 8];
            a.copy_from_slice(c);
            f64::from_le_bytes(a)
        })
        .collect::<Vec<_>>();
    if sums.iter().any(|v| !v.is_finite()) {
        return Err(bad("values", "holds a non-finite sum".to_string()));
    }
    Ok(Some(Checkpoint {
        fingerprint,
        done,
        pass: pass.max(1),
        sums,
    }))
}
