//! The fit's file format (`.ctf`, version 2, little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `CLDREFTF` |
//! | 4 | u32 format version (2; version 1 is still read) |
//! | 4 | u32 header length H |
//! | H | JSON header: `form` ("paper", "extended" or "tapered"), `interp` ("params" or "nodes", version 2 only: version 1 files are "params"), `axes` (phi_v, phi_l, t, theta), `t_range`, `groups`, `tables` (names and lengths per group, storage order), `source` (the table it was fitted to) |
//! | 8 | u64 number of f32 values V |
//! | 4 V | f32 values: group by group, tables in `tables` order |
//! | 8 | u64 FNV-1a-64 checksum of everything before |

use super::{FitAxes, FitModel, Form, GroupFit, Interp};
use crate::transport::{N_GROUPS, ORDER_GROUPS};
use crate::util::checksum::fnv1a64;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// File magic of a fit file.
pub const FIT_MAGIC: [u8; 8] = *b"CLDREFTF";
/// Format version written (versions 1 and 2 are read). Version 2 added
/// the header's `interp` field and the extended form's tables; a version-1
/// reader would silently evaluate a "nodes" file with the parameter rule,
/// hence the bump.
pub const FIT_FORMAT_VERSION: u32 = 2;

#[derive(Serialize, Deserialize)]
struct Header {
    form: String,
    #[serde(default)]
    interp: Interp,
    axes: FitAxes,
    t_range: [f64; 2],
    groups: Vec<String>,
    tables: Vec<(String, usize)>,
    source: String,
}

impl FitModel {
    /// Serialises the model; `source` describes the table it came from.
    pub fn to_bytes(&self, source: &str) -> Result<Vec<u8>> {
        let tables = self.groups[0]
            .tables()
            .iter()
            .map(|(n, _, len)| (n.to_string(), *len))
            .collect();
        let h = Header {
            form: self.form.name().into(),
            interp: self.interp,
            axes: self.axes.clone(),
            t_range: self.t_range,
            groups: ORDER_GROUPS.iter().map(|s| s.to_string()).collect(),
            tables,
            source: source.into(),
        };
        let hj = serde_json::to_vec(&h).map_err(|e| Error::arg("fit header", e.to_string(), ""))?;
        let vals: Vec<f32> = self
            .groups
            .iter()
            .flat_map(|g| g.tables().into_iter().flat_map(|(_, v, _)| v.to_vec()))
            .collect();
        let mut b = Vec::with_capacity(40 + hj.len() + 4 * vals.len());
        b.extend_from_slice(&FIT_MAGIC);
        b.extend_from_slice(&FIT_FORMAT_VERSION.to_le_bytes());
        b.extend_from_slice(&(hj.len() as u32).to_le_bytes());
        b.extend_from_slice(&hj);
        b.extend_from_slice(&(vals.len() as u64).to_le_bytes());
        for v in &vals {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let s = fnv1a64(&b);
        b.extend_from_slice(&s.to_le_bytes());
        Ok(b)
    }

    /// Writes the model atomically.
    pub fn save(&self, path: &Path, source: &str) -> Result<()> {
        crate::atomic::write_bytes_atomic(path, &self.to_bytes(source)?)
    }

    /// Loads a fit file (`cloudref fit -o FILE.ctf`).
    pub fn load(path: &Path) -> Result<Self> {
        let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes(&b, path)
    }

    /// Parses a fit file; `file` names the source in errors.
    pub fn from_bytes(b: &[u8], file: &Path) -> Result<Self> {
        let fix = "regenerate it with `cloudref fit --table data/transport.ctt -o FILE.ctf`";
        let err = |field: &str, msg: String| Error::input(file, field, msg, fix);
        if b.len() < 8 || b[..8] != FIT_MAGIC {
            return Err(Error::input(
                file,
                "magic",
                "not a cloudref fit file (bad magic)",
                "pass a .ctf file written by `cloudref fit`",
            ));
        }
        if b.len() < 8 + 4 + 4 + 8 + 8 {
            return Err(err("size", format!("truncated: {} bytes", b.len())));
        }
        let version = u32::from_le_bytes([b[8], b[9], b[10], b[11]]);
        if version != 1 && version != FIT_FORMAT_VERSION {
            return Err(err(
                "version",
                format!("format version {version}, this build reads 1 and {FIT_FORMAT_VERSION}"),
            ));
        }
        let body = b.len() - 8;
        let mut sum = [0u8; 8];
        sum.copy_from_slice(&b[body..]);
        if fnv1a64(&b[..body]) != u64::from_le_bytes(sum) {
            return Err(err(
                "checksum",
                "checksum mismatch: the file is corrupt or truncated".into(),
            ));
        }
        let hlen = u32::from_le_bytes([b[12], b[13], b[14], b[15]]) as usize;
        if 16 + hlen + 8 > body {
            return Err(err("size", "shorter than its header says".into()));
        }
        let h: Header =
            serde_json::from_slice(&b[16..16 + hlen]).map_err(|e| err("header", e.to_string()))?;
        let form = Form::parse(&h.form).ok_or_else(|| {
            err(
                "form",
                format!(
                    "unknown form {:?} (this build reads paper, extended, tapered)",
                    h.form
                ),
            )
        })?;
        if version == 1 && (form != Form::Paper || h.interp != Interp::Params) {
            return Err(err(
                "interp",
                "a version-1 file holds the paper form with interpolated parameters only".into(),
            ));
        }
        let p = 16 + hlen;
        let mut nb = [0u8; 8];
        nb.copy_from_slice(&b[p..p + 8]);
        let nvals = u64::from_le_bytes(nb) as usize;
        let per_group: usize = h.tables.iter().map(|t| t.1).sum();
        if h.groups.len() != N_GROUPS || nvals != per_group * N_GROUPS || body - p - 8 != 4 * nvals
        {
            return Err(err(
                "size",
                format!(
                    "{nvals} values for {} groups of {per_group}",
                    h.groups.len()
                ),
            ));
        }
        let want = GroupFit::table_names(form);
        let got: Vec<&str> = h.tables.iter().map(|t| t.0.as_str()).collect();
        if want != got {
            return Err(err(
                "tables",
                format!("tables {got:?}, this build reads {want:?}"),
            ));
        }
        let raw = &b[p + 8..body];
        let mut vals = raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        let mut groups = Vec::with_capacity(N_GROUPS);
        for _ in 0..N_GROUPS {
            let mut g = GroupFit::default();
            for (name, len) in &h.tables {
                let v: Vec<f32> = vals.by_ref().take(*len).collect();
                g.set_table(name, v).map_err(|m| err("tables", m))?;
            }
            groups.push(g);
        }
        FitModel::new(form, h.interp, h.axes, groups, h.t_range)
            .map_err(|e| err("tables", e.to_string()))
    }
}
