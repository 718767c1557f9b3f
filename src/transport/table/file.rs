//! The binary file format of a transport table (`docs/transport.md`): magic,
//! version, a JSON [`TableHeader`], the cell records, the values (f32) and
//! their standard errors (f16), and an FNV-1a checksum.

use super::{Grid, TableAxis, TransportTable};
use crate::transport::N_GROUPS;
use crate::util::checksum::fnv1a64;
use crate::{Error, Result};
use half::f16;
use half::slice::{HalfBitsSliceExt, HalfFloatSliceExt};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Where the shipped default table lives, relative to the repository root.
pub const DEFAULT_TABLE_PATH: &str = "data/transport.ctt";

/// File magic: the first 8 bytes of every table file.
pub const MAGIC: [u8; 8] = *b"CLDREFTT";
/// Format version written and accepted by this build.
pub const FORMAT_VERSION: u32 = 1;
/// Version of the generator (simulator + table layout) that fills the values.
pub const GENERATOR_VERSION: &str = concat!("cloudref ", env!("CARGO_PKG_VERSION"), " transport/1");
/// The 4 quantities stored per group, in order.
pub const FIELDS: [&str; 4] = ["T", "cx", "cz", "sigma"];
/// The extinction convention of the stored lengths.
pub const EXTINCTION_CONVENTION: &str =
    "optical depth of the physical medium (extinction of the full, untruncated phase function)";

/// The header of a table file (JSON inside the binary file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableHeader {
    /// The grid (axes sizes, ranges, budgets, phase spec).
    pub grid: Grid,
    /// The axes, written out.
    pub axes: Vec<TableAxis>,
    /// Phase-function id of the medium actually simulated.
    pub phase_id: String,
    /// Truncated fraction f of the phase function (0 for full ones).
    pub truncation: f64,
    /// What the lengths are measured in.
    pub extinction_convention: String,
    /// Order-group labels.
    pub groups: Vec<String>,
    /// Field names per group.
    pub fields: Vec<String>,
    /// Random seed.
    pub seed: u64,
    /// Generator version.
    pub generator: String,
    /// Memory layout of the value arrays.
    pub layout: String,
}

impl TransportTable {
    /// Serialises to the binary format (see `docs/transport.md`).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let header = serde_json::to_vec(&self.header)
            .map_err(|e| Error::arg("table header", e.to_string(), ""))?;
        let mut b =
            Vec::with_capacity(64 + header.len() + self.cells.len() * 18 + self.values.len() * 6);
        b.extend_from_slice(&MAGIC);
        b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        b.extend_from_slice(&(header.len() as u32).to_le_bytes());
        b.extend_from_slice(&header);
        b.extend_from_slice(&(self.cells.len() as u64).to_le_bytes());
        b.extend_from_slice(&(self.values.len() as u64).to_le_bytes());
        for c in &self.cells {
            b.push(c.done as u8);
            b.push(c.converged as u8);
            b.extend_from_slice(&c.paths.to_le_bytes());
            b.extend_from_slice(&c.events.to_le_bytes());
        }
        for v in &self.values {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for (i, v) in self.stderr.iter().enumerate() {
            b.extend_from_slice(&f16::from_f32(stored_stderr(i, *v, self.values[i])).to_le_bytes());
        }
        let sum = fnv1a64(&b);
        b.extend_from_slice(&sum.to_le_bytes());
        Ok(b)
    }

    /// Parses the binary format; `file` names the source in errors. Accepts
    /// partial tables (shards, checkpoints): check [`Self::is_complete`].
    pub fn from_bytes(b: &[u8], file: &Path) -> Result<Self> {
        Self::parse(b, file, true)
    }

    /// [`Self::from_bytes`] of the table built into the binary
    /// ([`crate::data::TRANSPORT_TABLE`]), without the file's checksum: those
    /// bytes are part of the executable, not input, and the test suite checks
    /// that they match their checksum (`tests/transport_table.rs`). Every
    /// other check runs, and the result is [`Self::from_bytes`]'s, value for
    /// value. Skipping the byte-serial FNV-1a pass over the 12 MB table takes
    /// about 15 ms off every command that loads it.
    pub fn from_shipped_bytes_complete(b: &[u8], file: &Path) -> Result<Self> {
        let t = Self::parse(b, file, false)?;
        t.check_complete(file)?;
        Ok(t)
    }

    fn parse(b: &[u8], file: &Path, verify_checksum: bool) -> Result<Self> {
        let err = |field: &str, msg: String, fix: &str| Error::input(file, field, msg, fix);
        let regen = "regenerate it with `cloudref precompute` (or restore the file from git)";
        if b.len() < 8 || b[..8] != MAGIC {
            return Err(err(
                "magic",
                "not a cloudref transport table (bad magic)".into(),
                "pass a .ctt file written by `cloudref precompute`",
            ));
        }
        if b.len() < 8 + 4 + 4 + 8 {
            return Err(err("size", format!("truncated: {} bytes", b.len()), regen));
        }
        let version = u32::from_le_bytes([b[8], b[9], b[10], b[11]]);
        if version != FORMAT_VERSION {
            return Err(err(
                "version",
                format!("format version {version}, this build reads version {FORMAT_VERSION}"),
                regen,
            ));
        }
        let body = b.len() - 8;
        let stored = u64::from_le_bytes(
            b[body..]
                .try_into()
                .map_err(|_| err("size", "truncated".into(), regen))?,
        );
        if verify_checksum && fnv1a64(&b[..body]) != stored {
            return Err(err(
                "checksum",
                "checksum mismatch: the file is corrupt or truncated".into(),
                regen,
            ));
        }
        let hlen = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize;
        let mut p = 16usize;
        let take = |p: &mut usize, n: usize| -> Result<&[u8]> {
            if *p + n > body {
                return Err(Error::input(
                    file,
                    "size",
                    "shorter than its header says",
                    regen,
                ));
            }
            let s = &b[*p..*p + n];
            *p += n;
            Ok(s)
        };
        let header: TableHeader = serde_json::from_slice(take(&mut p, hlen)?)
            .map_err(|e| err("header", e.to_string(), regen))?;
        header
            .grid
            .validate()
            .map_err(|e| err("header.grid", e.to_string(), regen))?;
        let grid = header.grid.clone();
        let n_cells = u64::from_le_bytes(
            take(&mut p, 8)?
                .try_into()
                .map_err(|_| err("size", "".into(), regen))?,
        ) as usize;
        let n_vals = u64::from_le_bytes(
            take(&mut p, 8)?
                .try_into()
                .map_err(|_| err("size", "".into(), regen))?,
        ) as usize;
        let want_vals = grid.n_entries() * N_GROUPS * 4;
        if n_cells != grid.n_cells() || n_vals != want_vals {
            return Err(err(
                "size",
                format!(
                    "{n_cells} cells / {n_vals} values, the grid needs {} / {want_vals}",
                    grid.n_cells()
                ),
                regen,
            ));
        }
        if body - p != n_cells * 18 + n_vals * 6 {
            return Err(err(
                "size",
                format!(
                    "{} data bytes, expected {}",
                    body - p,
                    n_cells * 18 + n_vals * 6
                ),
                regen,
            ));
        }
        let mut t = TransportTable::empty(&grid, &header.phase_id, header.truncation, header.seed);
        t.header = header;
        for c in t.cells.iter_mut() {
            let r = take(&mut p, 18)?;
            c.done = r[0] != 0;
            c.converged = r[1] != 0;
            c.paths = u64::from_le_bytes(r[2..10].try_into().unwrap_or([0; 8]));
            c.events = u64::from_le_bytes(r[10..18].try_into().unwrap_or([0; 8]));
        }
        let raw = take(&mut p, n_vals * 4)?;
        for (v, ch) in t.values.iter_mut().zip(raw.chunks_exact(4)) {
            *v = f32::from_le_bytes([ch[0], ch[1], ch[2], ch[3]]);
        }
        // The standard errors in bulk (half's slice conversion: the same
        // exact f16 → f32 values as one at a time), then T's made absolute.
        let raw = take(&mut p, n_vals * 2)?;
        let bits: Vec<u16> = raw
            .chunks_exact(2)
            .map(|ch| u16::from_le_bytes([ch[0], ch[1]]))
            .collect();
        bits.reinterpret_cast::<f16>()
            .convert_to_f32_slice(&mut t.stderr);
        for (se, v) in t.stderr.iter_mut().zip(&t.values).step_by(4) {
            *se *= *v;
        }
        if t.values.iter().any(|v| !v.is_finite()) {
            return Err(err("values", "non-finite value".into(), regen));
        }
        Ok(t)
    }

    /// Writes the table atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::atomic::write_bytes_atomic(path, &self.to_bytes()?)
    }

    /// Loads a table, accepting partial ones (for `merge` and `--resume`).
    pub fn load_any(path: &Path) -> Result<Self> {
        let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes(&b, path)
    }

    /// Loads a complete table (the renderer's entry point).
    pub fn load(path: &Path) -> Result<Self> {
        let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes_complete(&b, path)
    }

    /// Parses a complete table (e.g. the one built into the binary);
    /// `path` names the source in errors.
    pub fn from_bytes_complete(b: &[u8], path: &Path) -> Result<Self> {
        let t = Self::from_bytes(b, path)?;
        t.check_complete(path)?;
        Ok(t)
    }

    /// An error naming `path` unless every cell is computed.
    fn check_complete(&self, path: &Path) -> Result<()> {
        if !self.is_complete() {
            let missing = self.cells.iter().filter(|c| !c.done).count();
            return Err(Error::input(
                path,
                "cells",
                format!(
                    "incomplete table: {missing} of {} cells not computed",
                    self.cells.len()
                ),
                "finish it with `cloudref precompute --resume` or `cloudref merge` all shards",
            ));
        }
        Ok(())
    }
}

/// The f16 stored for a standard error: relative (se/T) for T, whose values
/// span many decades, absolute for c and σ (optical depths).
fn stored_stderr(i: usize, se: f32, value: f32) -> f32 {
    if i.is_multiple_of(4) {
        if value > 0.0 {
            se / value
        } else {
            0.0
        }
    } else {
        se
    }
}
