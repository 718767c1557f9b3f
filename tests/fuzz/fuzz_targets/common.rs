#![allow(dead_code)] // each target uses only some of these functions
//! Functions shared by the fuzz targets.

use std::path::PathBuf;

/// When the first byte is odd, the remaining input with its last 8 bytes
/// replaced by the FNV-1a 64 checksum of the rest (the trailer of the .ctt,
/// .ctf and .cot formats), so the fuzzer reaches the parsers behind the
/// checksum; otherwise the input as given.
pub fn with_checksum(data: &[u8]) -> Vec<u8> {
    let Some((&flag, rest)) = data.split_first() else {
        return Vec::new();
    };
    let mut b = rest.to_vec();
    if flag & 1 == 1 && b.len() >= 8 {
        let n = b.len() - 8;
        let sum = cloudref::transport::table::fnv1a64(&b[..n]);
        b[n..].copy_from_slice(&sum.to_le_bytes());
    }
    b
}

/// A per-process scratch file for loaders that take a path.
pub fn scratch(ext: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("cloudref-fuzz");
    let _ = std::fs::create_dir_all(&dir);
    dir.join(format!("input-{}.{ext}", std::process::id()))
}
