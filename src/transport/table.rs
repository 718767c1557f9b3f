//! The canonical transport tables ⟨T, c_x, c_z, σ⟩(φ_V, ψ_V, φ_L, d, t) per
//! order group, their binary file format, and their lookup.
//!
//! # Axes (in this order; each sampled uniformly in its *coordinate*)
//! | axis | quantity | coordinate | range |
//! |---|---|---|---|
//! | 0 | view zenith φ_V = angle(u, n) | φ_V = acos μ_V | [0, π] |
//! | 1 | view azimuth ψ_V from the sun's | \|ψ_V\| | [0, π] |
//! | 2 | sun zenith φ_L | φ_L = acos μ_L | [0, π/2] |
//! | 3 | depth d of p | q = acos(1 − 2d/t)/π | [0, 1] |
//! | 4 | slab thickness t | ln t | [ln t_min, ln t_max] |
//!
//! Angles are sampled uniformly in angle (the low orders' forward and
//! backward lobes are features in angle, not in cosine). The depth uses a
//! Chebyshev-like coordinate that puts samples densely near both faces,
//! where T changes on the scale of one mean free path, and sparsely in the
//! diffusive middle. Thickness is log-spaced. Only |ψ_V| is stored: T, c_z
//! and σ are even in ψ_V and c_x is odd (mirror symmetry about the sun's
//! plane), which the lookup applies; c_x is stored as exactly 0 at ψ_V = 0
//! and π (in the sun's plane). The row φ_L = π/2 (grazing sun) is not
//! simulated: T = 0 there exactly, and c, σ repeat the previous row.
//! Lengths (d, t, c, σ) are optical depths of the **physical** medium
//! (κ of the full phase function, `extinction_convention` in the header).
//!
//! # Lookup: GPU texture semantics
//! For an axis of n samples over [lo, hi] and a coordinate x, the texel-space
//! position is f = clamp((x − lo)/(hi − lo)·(n − 1), 0, n − 1) (the
//! normalised texture coordinate (f + 0.5)/n with texel centres on the
//! samples, clamp-to-edge); i0 = min(⌊f⌋, n − 2), w = f − i0 (n = 1: i0 = 0,
//! w = 0). The value is the multilinear blend of the 2⁵ corner texels with
//! weights Π (1 − w_a or w_a), computed in f32 in the fixed corner order
//! given by the bits of the corner index (bit a set = upper sample of axis a).
//! Inputs beyond an axis end are clamped to it. ψ_V in [−π, π] is used as
//! given (its sign picks the sign of c_x); a ψ_V outside is first wrapped with
//! atan2(sin ψ_V, cos ψ_V) (libm; the renderer never passes one). The arc
//! cosines of φ_V, φ_L and q and the logarithm of t are the f32 shader
//! functions [`acos_f32`] and [`ln_f32`] (polynomials with documented
//! coefficients and evaluation order, ≤ 5·10⁻⁷ from the exact values), not
//! the platform libm, so a GPU port reproduces the texel positions exactly.
//! [`TransportTable::lookup_lanes`] runs several lookups (the renderer's 8
//! groups) at once, bit-identical to [`TransportTable::lookup`] per lane.
//! Hardware texture filtering
//! quantises w to 8 bits on most GPUs; a bit-exact port does the blend in
//! the shader as written here.

#![allow(clippy::needless_range_loop)] // index arithmetic over the 5 axes reads clearer with indices

use super::{N_GROUPS, ORDER_GROUPS};
use crate::{Error, Result};
use half::f16;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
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

/// A table's sampling and simulation parameters (a preset or a TOML file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Phase function spec (`iso`, `hg:G`, `mie`, `mie-full`).
    pub phase: String,
    /// Samples of φ_V over [0, π] (≥ 2).
    pub n_phi_v: usize,
    /// Samples of |ψ_V| over [0, π] (≥ 2).
    pub n_psi: usize,
    /// Samples of φ_L over [0, π/2] (≥ 2; the last, π/2, is the T = 0 row).
    pub n_phi_l: usize,
    /// Samples of the depth coordinate over [0, 1] (≥ 2).
    pub n_d: usize,
    /// Samples of ln t (≥ 2).
    pub n_t: usize,
    /// Thinnest slab (physical optical depth).
    pub t_min: f64,
    /// Thickest slab (physical optical depth).
    pub t_max: f64,
    /// Path budget per cell (a cell is one (φ_V, d, t); it serves all (ψ_V, φ_L)).
    pub max_paths: u64,
    /// Paths before the stopping rule is first checked.
    pub min_paths: u64,
    /// Target relative half-width of the 95 % CI (the paper's 0.05).
    pub target_rel_ci: f64,
}

/// The most entries (products of the five axis sizes) a [`Grid`] may have.
pub const MAX_ENTRIES: usize = 1 << 24;

impl Grid {
    /// A named preset: `ci` (a tiny HG grid that CI regenerates bit for bit),
    /// `default` (the table shipped in `data/`, 3.5 MB) or `fine` (a cluster
    /// job: 5° angles, 12 depths and thicknesses; see `docs/cluster.md`).
    pub fn preset(name: &str) -> Result<Grid> {
        let g = |n_phi_v, n_psi, n_phi_l, n_d, n_t, t_min, t_max, max_paths, min_paths| Grid {
            phase: "mie".into(),
            n_phi_v,
            n_psi,
            n_phi_l,
            n_d,
            n_t,
            t_min,
            t_max,
            max_paths,
            min_paths,
            target_rel_ci: 0.05,
        };
        match name {
            "ci" => Ok(Grid {
                phase: "hg:0.85".into(),
                ..g(3, 3, 3, 3, 2, 0.5, 8.0, 512, 256)
            }),
            "default" => Ok(g(13, 5, 7, 6, 6, 0.5, 128.0, 32768, 4096)),
            "fine" => Ok(g(37, 13, 19, 12, 12, 0.25, 256.0, 1 << 20, 8192)),
            _ => Err(Error::arg(
                "--grid",
                format!("unknown preset '{name}'"),
                "use ci, default, fine, or a TOML file with the Grid fields",
            )),
        }
    }

    /// Reads a grid from a TOML file.
    pub fn from_toml_file(path: &Path) -> Result<Grid> {
        let s = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let g: Grid = toml::from_str(&s).map_err(|e| {
            // One line: the message and its line number (toml's Display
            // draws a multi-line source excerpt).
            let line = e
                .span()
                .map(|r| s[..r.start.min(s.len())].lines().count().max(1));
            // The key of that line, when it has one (`n_t = "two"`).
            let key = line
                .and_then(|l| s.lines().nth(l - 1))
                .and_then(|t| t.split_once('='))
                .map(|(k, _)| k.trim().to_string())
                .filter(|k| !k.is_empty() && !k.starts_with('#'))
                .filter(|_| !e.message().starts_with("missing field"));
            Error::input(
                path,
                match (key, line) {
                    (Some(k), Some(l)) => format!("grid.{k} (line {l})"),
                    (None, Some(l)) => format!("grid (line {l})"),
                    _ => "grid".to_string(),
                },
                e.message().trim_end().replace('\n', "; "),
                "see docs/transport.md for the Grid fields",
            )
        })?;
        g.validate().map_err(|e| match e {
            Error::Argument { name, message, fix } => {
                Error::input(path, format!("grid.{name}"), message, fix)
            }
            other => other,
        })?;
        Ok(g)
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, m: String, fix: &str| Err(Error::arg(f.to_string(), m, fix));
        for (f, n) in [
            ("n_phi_v", self.n_phi_v),
            ("n_psi", self.n_psi),
            ("n_phi_l", self.n_phi_l),
            ("n_d", self.n_d),
            ("n_t", self.n_t),
        ] {
            if !(2..=512).contains(&n) {
                return bad(
                    f,
                    format!("must be in [2, 512], got {n}"),
                    "give every axis 2 to 512 samples (the `default` preset has 5 to 13)",
                );
            }
        }
        // Each entry holds 8 groups × 4 values (f32) + their f16 errors: cap
        // the product so an absurd grid is an error, not an allocation abort
        // (the `fine` preset has 1.3 M entries).
        if self.n_entries() > MAX_ENTRIES {
            return Err(Error::arg(
                "n_phi_v·n_psi·n_phi_l·n_d·n_t",
                format!(
                    "{} table entries, at most {MAX_ENTRIES} (≈ {} GiB) are supported",
                    self.n_entries(),
                    (MAX_ENTRIES * 32 * 6) >> 30
                ),
                "use fewer samples per axis (the `fine` preset has 1.3 M entries)",
            ));
        }
        if !(self.t_min > 0.0 && self.t_max > self.t_min && self.t_max <= 1e4) {
            return bad(
                "t_min/t_max",
                format!(
                    "need 0 < t_min < t_max ≤ 10⁴, got {} / {}",
                    self.t_min, self.t_max
                ),
                "give optical thicknesses with 0 < t_min < t_max ≤ 10000 (the `default` preset: 0.5 and 128)",
            );
        }
        if self.max_paths < 2 || self.min_paths < 1 {
            return bad(
                "max_paths",
                format!(
                    "need max_paths ≥ 2 and min_paths ≥ 1, got {} and {}",
                    self.max_paths, self.min_paths
                ),
                "raise max_paths to at least 2 and min_paths to at least 1",
            );
        }
        if self.target_rel_ci.is_nan() || self.target_rel_ci <= 0.0 {
            return bad(
                "target_rel_ci",
                format!("must be > 0, got {}", self.target_rel_ci),
                "give a relative 95 % interval target such as 0.05",
            );
        }
        Ok(())
    }

    /// The 5 axes.
    pub fn axes(&self) -> [TableAxis; 5] {
        [
            TableAxis::new("phi_v", "phi_v = acos(mu_v)", 0.0, PI, self.n_phi_v),
            TableAxis::new("psi_v", "|psi_v|", 0.0, PI, self.n_psi),
            TableAxis::new("phi_l", "phi_l = acos(mu_l)", 0.0, PI / 2.0, self.n_phi_l),
            TableAxis::new("d", "q = acos(1 - 2 d/t)/pi", 0.0, 1.0, self.n_d),
            TableAxis::new("t", "ln t", self.t_min.ln(), self.t_max.ln(), self.n_t),
        ]
    }

    /// Number of cells (simulation units): n_phi_v · n_d · n_t.
    pub fn n_cells(&self) -> usize {
        self.n_phi_v * self.n_d * self.n_t
    }

    /// Number of table entries per group: the product of the axis sizes.
    pub fn n_entries(&self) -> usize {
        self.n_phi_v * self.n_psi * self.n_phi_l * self.n_d * self.n_t
    }

    /// The (i_phi_v, i_d, i_t) of cell `c` (φ_V fastest).
    pub fn cell_indices(&self, c: usize) -> (usize, usize, usize) {
        (
            c % self.n_phi_v,
            (c / self.n_phi_v) % self.n_d,
            c / (self.n_phi_v * self.n_d),
        )
    }
}

/// One table axis: `n` samples uniform in `coordinate` over [lo, hi].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableAxis {
    /// Axis name.
    pub name: String,
    /// The coordinate in which samples are uniform (formula).
    pub coordinate: String,
    /// Coordinate of the first sample.
    pub lo: f64,
    /// Coordinate of the last sample.
    pub hi: f64,
    /// Number of samples.
    pub n: usize,
}

impl TableAxis {
    fn new(name: &str, coordinate: &str, lo: f64, hi: f64, n: usize) -> Self {
        TableAxis {
            name: name.into(),
            coordinate: coordinate.into(),
            lo,
            hi,
            n,
        }
    }
    /// The coordinate of sample `i`.
    pub fn at(&self, i: usize) -> f64 {
        if self.n == 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * i as f64 / (self.n - 1) as f64
        }
    }
    /// Texel position: lower index and weight (GPU clamp-to-edge rule, f32).
    #[inline(always)]
    pub fn locate(&self, x: f32) -> (usize, f32) {
        if self.n < 2 {
            return (0, 0.0);
        }
        let lo = self.lo as f32;
        let span = (self.hi - self.lo) as f32;
        let nm1 = (self.n - 1) as f32;
        let f = ((x - lo) / span * nm1).clamp(0.0, nm1);
        let f = if f.is_nan() { 0.0 } else { f };
        // f ≥ 0: truncation is floor (and no libm call on x86-64 without
        // SSE4.1); f ≤ n − 1 < 2³² so the u32 conversion is exact (and
        // vectorises, unlike one to usize).
        let i0 = (f as u32).min(self.n as u32 - 2) as usize;
        (i0, f - i0 as f32)
    }
}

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

/// Per-cell simulation record.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CellRecord {
    /// Whether the cell has been computed (false in partial shards).
    pub done: bool,
    /// Whether it stopped on the CI criterion (true) or the budget (false).
    pub converged: bool,
    /// Paths traced.
    pub paths: u64,
    /// Scattering events simulated.
    pub events: u64,
}

/// The canonical transport of one group at one input point (f32, lengths in
/// physical optical depths; c_x across the sun's azimuth, c_z along it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Canonical {
    /// T: radiance at p along u per unit perpendicular sun irradiance (sr⁻¹).
    pub t: f32,
    /// Collector centre across the sun's azimuth, relative to the foot of p.
    pub cx: f32,
    /// Collector centre along the sun's azimuth (toward the sun: positive).
    pub cz: f32,
    /// Collector size (T-weighted RMS radius of the entry points).
    pub sigma: f32,
}

/// The arguments of one [`TransportTable::lookup`] (for
/// [`TransportTable::lookup_lanes`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LookupArgs {
    /// Group index into [`ORDER_GROUPS`].
    pub group: usize,
    /// μ_V = cos φ_V.
    pub mu_v: f32,
    /// ψ_V, radians (any sign).
    pub psi_v: f32,
    /// μ_L = cos φ_L.
    pub mu_l: f32,
    /// d, physical optical depths.
    pub d_tau: f32,
    /// t, physical optical depths.
    pub t_tau: f32,
}

/// A loaded (or freshly computed) transport table.
#[derive(Clone, Debug, PartialEq)]
pub struct TransportTable {
    /// The header.
    pub header: TableHeader,
    /// Per-cell records (φ_V fastest, then d, then t).
    pub cells: Vec<CellRecord>,
    /// Values: layout `[t][d][phi_l][psi][phi_v][group][field]`.
    pub values: Vec<f32>,
    /// Standard errors, same layout; stored as f16 (relative for T, absolute
    /// for c and σ), so after a load they carry f16 precision (3 digits).
    pub stderr: Vec<f32>,
    axes: [TableAxis; 5],
}

/// The layout string of [`TransportTable::values`].
pub const LAYOUT: &str =
    "[t][d][phi_l][psi][phi_v][group][field] little-endian; values f32, stderr f16 (T: relative se/T; c, sigma: absolute)";

impl TransportTable {
    /// An empty (all cells not done) table for `grid`.
    pub fn empty(grid: &Grid, phase_id: &str, truncation: f64, seed: u64) -> Self {
        let axes = grid.axes();
        let n = grid.n_entries() * N_GROUPS * 4;
        TransportTable {
            header: TableHeader {
                grid: grid.clone(),
                axes: axes.to_vec(),
                phase_id: phase_id.into(),
                truncation,
                extinction_convention: EXTINCTION_CONVENTION.into(),
                groups: ORDER_GROUPS.iter().map(|s| s.to_string()).collect(),
                fields: FIELDS.iter().map(|s| s.to_string()).collect(),
                seed,
                generator: GENERATOR_VERSION.into(),
                layout: LAYOUT.into(),
            },
            cells: vec![CellRecord::default(); grid.n_cells()],
            values: vec![0.0; n],
            stderr: vec![0.0; n],
            axes,
        }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.header.grid
    }

    /// Whether every cell is computed.
    pub fn is_complete(&self) -> bool {
        self.cells.iter().all(|c| c.done)
    }

    /// Flat index of (i_phi_v, i_psi, i_phi_l, i_d, i_t) → first value of group 0.
    #[inline]
    pub fn entry(&self, iv: usize, ip: usize, il: usize, id: usize, it: usize) -> usize {
        let g = &self.header.grid;
        ((((it * g.n_d + id) * g.n_phi_l + il) * g.n_psi + ip) * g.n_phi_v + iv) * (N_GROUPS * 4)
    }

    /// Sample coordinates: φ_V, |ψ_V|, φ_L (radians), d/t, t (optical depth) of an entry.
    pub fn sample_point(&self, iv: usize, ip: usize, il: usize, id: usize, it: usize) -> [f64; 5] {
        let a = &self.axes;
        let q = a[3].at(id);
        [
            a[0].at(iv),
            a[1].at(ip),
            a[2].at(il),
            (1.0 - (PI * q).cos()) / 2.0,
            a[4].at(it).exp(),
        ]
    }

    /// The axes.
    pub fn axes(&self) -> &[TableAxis; 5] {
        &self.axes
    }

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
        if fnv1a64(&b[..body]) != stored {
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
        let raw = take(&mut p, n_vals * 2)?;
        for (i, ch) in raw.chunks_exact(2).enumerate() {
            let x = f16::from_le_bytes([ch[0], ch[1]]).to_f32();
            t.stderr[i] = if i.is_multiple_of(4) {
                x * t.values[i]
            } else {
                x
            };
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
        if !t.is_complete() {
            let missing = t.cells.iter().filter(|c| !c.done).count();
            return Err(Error::input(
                path,
                "cells",
                format!(
                    "incomplete table: {missing} of {} cells not computed",
                    t.cells.len()
                ),
                "finish it with `cloudref precompute --resume` or `cloudref merge` all shards",
            ));
        }
        Ok(t)
    }

    /// Looks up group `group` (index into [`ORDER_GROUPS`]) at μ_V = cos φ_V,
    /// ψ_V (radians, any sign), μ_L, and d, t in physical optical depths.
    /// Out-of-range inputs clamp to the axis ends; `group ≥ 9` returns zeros.
    #[inline]
    pub fn lookup(
        &self,
        group: usize,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> Canonical {
        if group >= N_GROUPS {
            return Canonical::default();
        }
        let (corners, flip) = self.corners(mu_v, psi_v, mu_l, d_tau, t_tau);
        let mut acc = [0.0f32; 4];
        for k in 0..32 {
            let (e, wt) = (corners.offset[k] + group * 4, corners.weight[k]);
            let v = &self.values[e..e + 4];
            for f in 0..4 {
                acc[f] += wt * v[f];
            }
        }
        Canonical {
            t: acc[0],
            cx: acc[1] * flip,
            cz: acc[2],
            sigma: acc[3],
        }
    }

    /// `L` lookups at once, one per lane (e.g. the 8 order groups of one
    /// collector-search iteration): lane `l` is bit for bit
    /// [`TransportTable::lookup`] of `args[l]` where bit `l` of `active` is
    /// set, `Canonical::default()` elsewhere. Each lane computes its corners
    /// as `lookup` does and blends them in the same corner order; the blends
    /// of the lanes are interleaved (corner k of every lane before corner
    /// k + 1), so the lanes' accumulations, each a chain of 32 dependent
    /// adds, overlap instead of running one after the other.
    #[inline]
    pub fn lookup_lanes<const L: usize>(
        &self,
        args: &[LookupArgs; L],
        active: u32,
    ) -> [Canonical; L] {
        let mut out = [Canonical::default(); L];
        // Blocks of 8 lanes (the renderer's 8 groups are one block). In each,
        // the live lanes (active, a valid group) are packed into slots
        // 0..n, so that the work, the blend above all, runs only for them;
        // every step is per slot, so the packing changes no bits.
        for b in (0..L).step_by(lanes::SLOTS) {
            let mut lane_of = [0usize; lanes::SLOTS];
            let mut n = 0usize;
            for l in b..L.min(b + lanes::SLOTS) {
                if l < 32 && active & (1 << l) != 0 && args[l].group < N_GROUPS {
                    lane_of[n] = l;
                    n += 1;
                }
            }
            if n == 0 {
                continue;
            }
            let (acc, flip) = self.lookup_slots(args, &lane_of, n);
            for s in 0..n {
                out[lane_of[s]] = Canonical {
                    t: acc[s][0],
                    cx: acc[s][1] * flip[s],
                    cz: acc[s][2],
                    sigma: acc[s][3],
                };
            }
        }
        out
    }

    /// The lookups of `args[lane_of[s]]` for the slots s < n (1 ≤ n ≤ 8,
    /// each lane's group < N_GROUPS): per slot the blended quad (T, c_x,
    /// c_z, σ) before the c_x sign, and that sign. Slots n..8 are unused.
    #[inline(always)]
    fn lookup_slots(
        &self,
        args: &[LookupArgs],
        lane_of: &[usize; lanes::SLOTS],
        n: usize,
    ) -> ([[f32; 4]; lanes::SLOTS], [f32; lanes::SLOTS]) {
        let (base, delta, wt, flip) = self.address_slots(args, lane_of, n);
        // The blend of the n slots, interleaved (corner k of every slot
        // before corner k + 1: the slots' chains of 32 dependent adds
        // overlap), each slot's corners added in the corner order.
        let (quads, _) = self.values.as_chunks::<4>();
        let acc = match n {
            1 => lanes::blend::<1>(quads, &base, &delta, &wt),
            2 => lanes::blend::<2>(quads, &base, &delta, &wt),
            3 => lanes::blend::<3>(quads, &base, &delta, &wt),
            4 => lanes::blend::<4>(quads, &base, &delta, &wt),
            5 => lanes::blend::<5>(quads, &base, &delta, &wt),
            6 => lanes::blend::<6>(quads, &base, &delta, &wt),
            7 => lanes::blend::<7>(quads, &base, &delta, &wt),
            _ => lanes::blend::<8>(quads, &base, &delta, &wt),
        };
        (acc, flip)
    }

    /// The texel addressing of [`Self::lookup_slots`]: per slot the quad
    /// index of its lower corner (its group's quad), the quad offsets Δ_k of
    /// the 32 corners from it, the corner weights (`[slot / 4][k][slot % 4]`)
    /// and the c_x sign.
    #[allow(clippy::type_complexity)]
    #[inline(always)]
    fn address_slots(
        &self,
        args: &[LookupArgs],
        lane_of: &[usize; lanes::SLOTS],
        n: usize,
    ) -> (
        [usize; lanes::SLOTS],
        [usize; 32],
        [[[f32; 4]; 32]; lanes::SLOTS / 4],
        [f32; lanes::SLOTS],
    ) {
        use lanes::F4;
        let g = &self.header.grid;
        let n_ax = [g.n_phi_v, g.n_psi, g.n_phi_l, g.n_d, g.n_t];
        // Strides in quads (4 values: one group's T, c_x, c_z, σ), and the
        // offset of each corner from the lower one: the upper sample
        // min(i0 + 1, n − 1) of an axis is i0 + 1 (i0 ≤ n − 2), or i0 = 0
        // itself on a one-sample axis. Corner k adds the strides of the axes
        // whose bit is set in k (corner order of the module docs).
        let mut stride = [0usize; 5];
        let mut delta = [0usize; 32];
        let mut s_ax = N_GROUPS;
        let mut len = 1usize;
        for ax in 0..5 {
            stride[ax] = s_ax;
            let d = if n_ax[ax] >= 2 { s_ax } else { 0 };
            for k in 0..len {
                delta[k + len] = delta[k] + d;
            }
            len *= 2;
            s_ax *= n_ax[ax];
        }
        // Per chunk of 4 slots, as packed f32 lanes: the coordinates
        // (`coords_wrapped`), the texel positions (`TableAxis::locate`) and
        // the 32 corner weights (the tensor-product expansion of
        // `corners_strided`: the same left-to-right products); per slot the
        // offset of its lower corner (its group's quad).
        let mut base = [0usize; lanes::SLOTS];
        let mut wt = [[[0.0f32; 4]; 32]; lanes::SLOTS / 4];
        let mut flip = [1.0f32; lanes::SLOTS];
        for c in 0..n.div_ceil(4) {
            // Slots past n repeat slot 0's lookup (valid, dropped later).
            let arg = |j: usize| {
                let s = 4 * c + j;
                &args[lane_of[if s < n { s } else { 0 }]]
            };
            let get = |f: fn(&LookupArgs) -> f32| F4::load(&std::array::from_fn(|j| f(arg(j))));
            // ψ wrapped first: out-of-range ψ, which the kernel never passes,
            // take the scalar libm path.
            let psi = F4::load(&std::array::from_fn(|j| {
                let p = arg(j).psi_v;
                if p.abs() > std::f32::consts::PI {
                    wrap_psi(p)
                } else {
                    p
                }
            }));
            let (x, fl) = lanes::coords(
                get(|a| a.mu_v),
                psi,
                get(|a| a.mu_l),
                get(|a| a.d_tau),
                get(|a| a.t_tau),
            );
            let fl = fl.store();
            let mut bs: [usize; 4] = std::array::from_fn(|j| arg(j).group);
            let mut lo_w = [F4::splat(0.0); 5];
            let mut hi_w = [F4::splat(0.0); 5];
            for ax in 0..5 {
                let (i0, w) = lanes::locate(&self.axes[ax], x[ax]);
                for j in 0..4 {
                    bs[j] += i0[j] as usize * stride[ax];
                }
                lo_w[ax] = F4::splat(1.0).sub(w);
                hi_w[ax] = w;
            }
            let mut w = [F4::splat(0.0); 32];
            w[0] = F4::splat(1.0);
            let mut len = 1usize;
            for ax in 0..5 {
                for k in 0..len {
                    let x = w[k];
                    w[k + len] = x.mul(hi_w[ax]);
                    w[k] = x.mul(lo_w[ax]);
                }
                len *= 2;
            }
            for k in 0..32 {
                wt[c][k] = w[k].store();
            }
            for j in 0..4 {
                base[4 * c + j] = bs[j];
                flip[4 * c + j] = fl[j];
            }
        }
        (base, delta, wt, flip)
    }

    /// All 9 groups at once (shares the texel addressing, computed as one
    /// packed lane of [`TransportTable::lookup_lanes`]; each group's value is
    /// bit-identical to [`TransportTable::lookup`]: the same weights, the
    /// same corner order, the 9 adjacent quads of a texel blended side by side).
    pub fn lookup_all(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> [Canonical; N_GROUPS] {
        // The addressing of one `lookup_lanes` slot (group 0's quad), then
        // the 9 groups' quads of each corner, adjacent in memory, blended
        // side by side in the corner order.
        let arg = [LookupArgs {
            group: 0,
            mu_v,
            psi_v,
            mu_l,
            d_tau,
            t_tau,
        }];
        let (base, delta, wt, flip) = self.address_slots(&arg, &[0; lanes::SLOTS], 1);
        let (quads, _) = self.values.as_chunks::<4>();
        let acc = lanes::blend_groups(quads, base[0], &delta, &wt[0]);
        let flip = flip[0];
        acc.map(|a| Canonical {
            t: a[0],
            cx: a[1] * flip,
            cz: a[2],
            sigma: a[3],
        })
    }

    /// The 2⁵ corner texels of a lookup: flat offsets (of group 0's first
    /// value) and weights Π (1 − w_a or w_a), in the corner order of the
    /// module docs (bit a of the corner index set = upper sample of axis a;
    /// the weight product taken over a = 0…4 in that order), plus the sign
    /// applied to c_x.
    #[inline(always)]
    fn corners(&self, mu_v: f32, psi_v: f32, mu_l: f32, d_tau: f32, t_tau: f32) -> (Corners, f32) {
        self.corners_strided(N_GROUPS * 4, mu_v, psi_v, mu_l, d_tau, t_tau)
    }

    /// [`TransportTable::corners`] for a layout whose φ_V samples are
    /// `stride0` values apart (then ψ_V, φ_L, d, t, each axis dense).
    #[inline(always)]
    fn corners_strided(
        &self,
        stride0: usize,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> (Corners, f32) {
        let (base, w, flip) = self.locate(mu_v, psi_v, mu_l, d_tau, t_tau);
        let g = &self.header.grid;
        let n = [g.n_phi_v, g.n_psi, g.n_phi_l, g.n_d, g.n_t];
        // Strides (φ_V fastest), in values.
        let mut stride = [0usize; 5];
        let mut s = stride0;
        for a in 0..5 {
            stride[a] = s;
            s *= n[a];
        }
        // Per axis: offset and weight of the lower and the upper sample.
        let mut lo = [(0usize, 0.0f32); 5];
        let mut hi = [(0usize, 0.0f32); 5];
        for a in 0..5 {
            lo[a] = (base[a] * stride[a], 1.0 - w[a]);
            hi[a] = ((base[a] + 1).min(n[a] - 1) * stride[a], w[a]);
        }
        // Tensor-product expansion, axis by axis: after axis a, entries
        // 0..2^(a+1) hold the corners of axes 0..=a, and each weight is the
        // product 1·x₀·x₁·…·x_a taken left to right — the same f32 product,
        // in the same order, as multiplying the five factors per corner.
        let mut c = Corners {
            offset: [0; 32],
            weight: [0.0; 32],
        };
        c.weight[0] = 1.0;
        let mut len = 1usize;
        for a in 0..5 {
            for k in 0..len {
                let (o, x) = (c.offset[k], c.weight[k]);
                c.offset[k + len] = o + hi[a].0;
                c.weight[k + len] = x * hi[a].1;
                c.offset[k] = o + lo[a].0;
                c.weight[k] = x * lo[a].1;
            }
            len *= 2;
        }
        (c, flip)
    }

    #[inline(always)]
    fn locate(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> ([usize; 5], [f32; 5], f32) {
        let (x, flip) = coords(mu_v, psi_v, mu_l, d_tau, t_tau);
        let mut base = [0usize; 5];
        let mut w = [0.0f32; 5];
        for a in 0..5 {
            (base[a], w[a]) = self.axes[a].locate(x[a]);
        }
        (base, w, flip)
    }
}

/// The five axis coordinates (φ_V, |ψ_V|, φ_L, q, ln t) of a lookup and the
/// sign applied to c_x (module docs), with the shader functions [`acos_f32`]
/// and [`ln_f32`].
#[inline(always)]
fn coords(mu_v: f32, psi_v: f32, mu_l: f32, d_tau: f32, t_tau: f32) -> ([f32; 5], f32) {
    coords_wrapped(mu_v, wrap_psi(psi_v), mu_l, d_tau, t_tau)
}

/// ψ_V wrapped to [−π, π]: as given when it already is (an atan2 result
/// always is: no sin/cos/atan2 round trip), else `atan2(sin ψ, cos ψ)`.
#[inline(always)]
fn wrap_psi(psi_v: f32) -> f32 {
    if psi_v.abs() <= std::f32::consts::PI {
        psi_v
    } else {
        psi_v.sin().atan2(psi_v.cos())
    }
}

/// [`coords`] for a ψ already in [−π, π] (or NaN): straight-line f32 code,
/// so a loop of it over lanes vectorises.
#[inline(always)]
fn coords_wrapped(mu_v: f32, psi: f32, mu_l: f32, d_tau: f32, t_tau: f32) -> ([f32; 5], f32) {
    let phi_v = acos_f32(mu_v.clamp(-1.0, 1.0));
    // the table holds |ψ|, c_x is odd in ψ
    let flip = if psi < 0.0 { -1.0 } else { 1.0 };
    let phi_l = acos_f32(mu_l.clamp(0.0, 1.0));
    let t = t_tau.max(1e-30);
    let q = acos_f32((1.0 - 2.0 * (d_tau / t)).clamp(-1.0, 1.0)) * std::f32::consts::FRAC_1_PI;
    ([phi_v, psi.abs(), phi_l, q, ln_f32(t)], flip)
}

/// Coefficients a0…a7 of [`acos_f32`] (Abramowitz & Stegun 4.4.46, |ε| ≤ 2·10⁻⁸
/// on [0, 1] in exact arithmetic), as f32 literals; a0 is π/2 rounded to f32
/// (A&S: 1.5707963050, which rounds 1 ULP lower) so that `acos_f32(0)` is
/// exactly the f32 π/2 and a sun in the tangent plane (μ_L = 0) reads the
/// grazing row T = 0 exactly.
pub const ACOS_COEFFS: [f32; 8] = [
    std::f32::consts::FRAC_PI_2,
    -0.214_598_8,
    0.088_978_99,
    -0.050_174_303,
    0.030_891_88,
    -0.017_088_126,
    0.006_670_09,
    -0.001_262_491_1,
];

/// `acos(x)` for `x ∈ [−1, 1]`, the table lookup's (and a shader's) single
/// precision arc cosine, with f32 add/multiply/sqrt only, in this order:
///
/// ```text
/// a = abs(x);
/// p = a7; p = p*a + a6; p = p*a + a5; … ; p = p*a + a0;   // Horner, 7 steps
/// r = sqrt(1 - a) * p;
/// acos = (x < 0) ? PI - r : r;                           // PI = 3.14159274 (f32)
/// ```
///
/// with `a0…a7` = [`ACOS_COEFFS`]. Error against the exact arc cosine
/// ≤ 5·10⁻⁷ rad over [−1, 1] (tests/kernel_math.rs); exactly 0 at x = 1;
/// NaN for NaN (the caller clamps x). Why not libm: `acosf` differs between
/// libm builds and GPUs, costs a call per use (3 per lookup) and blocks
/// vectorising the 8 groups' lookups.
#[inline(always)]
pub fn acos_f32(x: f32) -> f32 {
    let c = &ACOS_COEFFS;
    let a = x.abs();
    let mut p = c[7];
    p = p * a + c[6];
    p = p * a + c[5];
    p = p * a + c[4];
    p = p * a + c[3];
    p = p * a + c[2];
    p = p * a + c[1];
    p = p * a + c[0];
    let r = (1.0 - a).sqrt() * p;
    if x < 0.0 {
        std::f32::consts::PI - r
    } else {
        r
    }
}

/// `ln 2` in f32.
const LN2_F32: f32 = std::f32::consts::LN_2;
/// `2/(2k + 1)`, k = 0…4, as f32: the atanh series of ln m in [`ln_f32`].
pub const LN_COEFFS: [f32; 5] = [2.0, 0.666_666_7, 0.4, 0.285_714_3, 0.222_222_22];

/// `ln(x)` for positive normal f32 `x` (and +∞, which gives ≈ 88.7), the
/// table lookup's natural logarithm of t, with bit operations and f32
/// add/multiply/divide only:
///
/// ```text
/// e = (bits(x) >> 23) - 127;  m = x with exponent 0, m ∈ [1, 2);
/// if (m > SQRT2) { m = m * 0.5; e = e + 1; }     // m ∈ [√½, √2], SQRT2 = 1.41421354
/// s = (m - 1) / (m + 1);  s2 = s * s;            // |s| ≤ 0.1716
/// ln = e * LN2 + s * (c0 + s2 * (c1 + s2 * (c2 + s2 * (c3 + s2 * c4))));
/// ```
///
/// with `c` = [`LN_COEFFS`] and `LN2` = 0.693147182 (f32); the same
/// reduction as [`crate::lightmaps::sampler::log2_ge1`]. Error ≤ 2·10⁻⁷ +
/// 2 ULP of the result for x in [10⁻³⁰, 10³⁰] (tests/kernel_math.rs).
/// Zero, negative, subnormal and NaN inputs are caller errors (the lookup
/// passes `max(t, 10⁻³⁰)`).
#[inline(always)]
pub fn ln_f32(x: f32) -> f32 {
    let c = &LN_COEFFS;
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    if m > std::f32::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    e as f32 * LN2_F32 + s * (c[0] + s2 * (c[1] + s2 * (c[2] + s2 * (c[3] + s2 * c[4]))))
}

/// The 32 corner texels of one table lookup (see `TransportTable::corners`).
struct Corners {
    offset: [usize; 32],
    weight: [f32; 32],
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

/// FNV-1a 64-bit hash (the file checksum).
pub fn fnv1a64(b: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &x in b {
        h ^= x as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The packed-lane arithmetic of [`TransportTable::lookup_lanes`]: four f32
/// lanes, each lane computed with exactly the f32 operations, in the same
/// order, of the scalar path (`coords_wrapped`, `acos_f32`, `ln_f32`,
/// `TableAxis::locate`, the corner blend), so every lane's bits are the
/// scalar lookup's (tests/table_lanes.rs). On x86-64 a lane group is an SSE2
/// register (SSE2 is part of the x86-64 baseline: no runtime detection, and
/// mulps/addps/divps/sqrtps round each lane as the scalar instructions do;
/// no fused multiply-add anywhere); elsewhere a plain array.
mod lanes {
    use super::{TableAxis, N_GROUPS};

    /// Lanes per block of [`super::TransportTable::lookup_lanes`].
    pub const SLOTS: usize = 8;

    #[cfg(target_arch = "x86_64")]
    pub use sse::F4;

    #[cfg(target_arch = "x86_64")]
    mod sse {
        use super::super::{ACOS_COEFFS, LN2_F32, LN_COEFFS};
        use std::arch::x86_64::*;

        /// Four f32 lanes in an SSE register.
        #[derive(Clone, Copy)]
        pub struct F4(__m128);

        // SAFETY (every `unsafe` block below): the intrinsics are SSE and
        // SSE2 ones, enabled on every x86-64 target; the only memory they
        // touch is through references to [f32; 4] / [i32; 4] (16 valid
        // bytes; unaligned loads and stores).
        impl F4 {
            #[inline(always)]
            pub fn splat(x: f32) -> F4 {
                F4(unsafe { _mm_set1_ps(x) })
            }
            #[inline(always)]
            pub fn load(a: &[f32; 4]) -> F4 {
                F4(unsafe { _mm_loadu_ps(a.as_ptr()) })
            }
            #[inline(always)]
            pub fn store(self) -> [f32; 4] {
                let mut r = [0.0f32; 4];
                unsafe { _mm_storeu_ps(r.as_mut_ptr(), self.0) };
                r
            }
            #[inline(always)]
            pub fn add(self, b: F4) -> F4 {
                F4(unsafe { _mm_add_ps(self.0, b.0) })
            }
            #[inline(always)]
            pub fn sub(self, b: F4) -> F4 {
                F4(unsafe { _mm_sub_ps(self.0, b.0) })
            }
            #[inline(always)]
            pub fn mul(self, b: F4) -> F4 {
                F4(unsafe { _mm_mul_ps(self.0, b.0) })
            }
            #[inline(always)]
            pub fn div(self, b: F4) -> F4 {
                F4(unsafe { _mm_div_ps(self.0, b.0) })
            }
            #[inline(always)]
            pub fn sqrt(self) -> F4 {
                F4(unsafe { _mm_sqrt_ps(self.0) })
            }
            /// `f32::abs`: the sign bit cleared.
            #[inline(always)]
            pub fn abs(self) -> F4 {
                F4(unsafe { _mm_andnot_ps(_mm_set1_ps(-0.0), self.0) })
            }
            /// `f32::clamp(x, lo, hi)`: `x < lo → lo`, then `x > hi → hi`,
            /// NaN kept (maxps/minps return their second operand when
            /// unordered, and `max(lo, x)` keeps x on equality).
            #[inline(always)]
            pub fn clamp(self, lo: f32, hi: f32) -> F4 {
                unsafe {
                    let x = _mm_max_ps(_mm_set1_ps(lo), self.0);
                    F4(_mm_min_ps(_mm_set1_ps(hi), x))
                }
            }
            /// `f32::max(x, c)` for a positive, non-NaN `c`: NaN → c.
            #[inline(always)]
            pub fn max_c(self, c: f32) -> F4 {
                F4(unsafe { _mm_max_ps(self.0, _mm_set1_ps(c)) })
            }
            /// Per lane `if x < 0 { a } else { b }` (false for NaN).
            #[inline(always)]
            pub fn if_neg(self, a: F4, b: F4) -> F4 {
                unsafe {
                    let m = _mm_cmplt_ps(self.0, _mm_setzero_ps());
                    F4(_mm_or_ps(_mm_and_ps(m, a.0), _mm_andnot_ps(m, b.0)))
                }
            }
            /// NaN lanes replaced by 0.
            #[inline(always)]
            pub fn nan_to_zero(self) -> F4 {
                unsafe { F4(_mm_andnot_ps(_mm_cmpunord_ps(self.0, self.0), self.0)) }
            }
            /// `min(trunc(x), m)` of non-negative, non-NaN lanes below 2³¹
            /// (truncation is floor there) and an integer m: as integers and
            /// as f32 (the integers convert exactly).
            #[inline(always)]
            pub fn floor_min(self, m: f32) -> ([i32; 4], F4) {
                unsafe {
                    let t = _mm_cvtepi32_ps(_mm_cvttps_epi32(self.0));
                    let t = _mm_min_ps(t, _mm_set1_ps(m));
                    let mut i = [0i32; 4];
                    _mm_storeu_si128(i.as_mut_ptr().cast(), _mm_cvttps_epi32(t));
                    (i, F4(t))
                }
            }
        }

        /// [`super::super::acos_f32`] per lane.
        #[inline(always)]
        pub fn acos(x: F4) -> F4 {
            let c = &ACOS_COEFFS;
            let a = x.abs();
            let mut p = F4::splat(c[7]);
            for k in (0..7).rev() {
                p = p.mul(a).add(F4::splat(c[k]));
            }
            let r = F4::splat(1.0).sub(a).sqrt().mul(p);
            x.if_neg(F4::splat(std::f32::consts::PI).sub(r), r)
        }

        /// [`super::super::ln_f32`] per lane.
        #[inline(always)]
        pub fn ln(x: F4) -> F4 {
            let c = &LN_COEFFS;
            unsafe {
                let bits = _mm_castps_si128(x.0);
                let e = _mm_sub_epi32(
                    _mm_and_si128(_mm_srli_epi32(bits, 23), _mm_set1_epi32(0xff)),
                    _mm_set1_epi32(127),
                );
                let m = _mm_castsi128_ps(_mm_or_si128(
                    _mm_and_si128(bits, _mm_set1_epi32(0x007f_ffff)),
                    _mm_set1_epi32(0x3f80_0000),
                ));
                let big = _mm_cmpgt_ps(m, _mm_set1_ps(std::f32::consts::SQRT_2));
                let m = F4(_mm_or_ps(
                    _mm_and_ps(big, _mm_mul_ps(m, _mm_set1_ps(0.5))),
                    _mm_andnot_ps(big, m),
                ));
                // the mask is −1 where m was halved: e + 1 there
                let e = F4(_mm_cvtepi32_ps(_mm_sub_epi32(e, _mm_castps_si128(big))));
                let s = m.sub(F4::splat(1.0)).div(m.add(F4::splat(1.0)));
                let s2 = s.mul(s);
                let k = |i: usize| F4::splat(c[i]);
                let poly =
                    k(0).add(s2.mul(k(1).add(s2.mul(k(2).add(s2.mul(k(3).add(s2.mul(k(4)))))))));
                e.mul(F4::splat(LN2_F32)).add(s.mul(poly))
            }
        }

        /// One slot's running blend (T, c_x, c_z, σ).
        #[derive(Clone, Copy)]
        pub struct Quad(__m128);

        impl Quad {
            #[inline(always)]
            pub fn zero() -> Quad {
                Quad(unsafe { _mm_setzero_ps() })
            }
            /// `self + w·v` per lane (mulps then addps: two roundings).
            #[inline(always)]
            pub fn add_scaled(self, w: f32, v: &[f32; 4]) -> Quad {
                unsafe {
                    let v = _mm_loadu_ps(v.as_ptr());
                    Quad(_mm_add_ps(self.0, _mm_mul_ps(_mm_set1_ps(w), v)))
                }
            }
            #[inline(always)]
            pub fn to_array(self) -> [f32; 4] {
                F4(self.0).store()
            }
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    pub use plain::F4;

    #[cfg(not(target_arch = "x86_64"))]
    mod plain {
        /// Four f32 lanes.
        #[derive(Clone, Copy)]
        pub struct F4(pub [f32; 4]);

        impl F4 {
            #[inline(always)]
            fn map(self, f: impl Fn(f32) -> f32) -> F4 {
                F4(self.0.map(f))
            }
            #[inline(always)]
            fn zip(self, b: F4, f: impl Fn(f32, f32) -> f32) -> F4 {
                F4(std::array::from_fn(|l| f(self.0[l], b.0[l])))
            }
            #[inline(always)]
            pub fn splat(x: f32) -> F4 {
                F4([x; 4])
            }
            #[inline(always)]
            pub fn load(a: &[f32; 4]) -> F4 {
                F4(*a)
            }
            #[inline(always)]
            pub fn store(self) -> [f32; 4] {
                self.0
            }
            #[inline(always)]
            pub fn sub(self, b: F4) -> F4 {
                self.zip(b, |x, y| x - y)
            }
            #[inline(always)]
            pub fn mul(self, b: F4) -> F4 {
                self.zip(b, |x, y| x * y)
            }
            #[inline(always)]
            pub fn div(self, b: F4) -> F4 {
                self.zip(b, |x, y| x / y)
            }
            #[inline(always)]
            pub fn abs(self) -> F4 {
                self.map(f32::abs)
            }
            #[inline(always)]
            pub fn clamp(self, lo: f32, hi: f32) -> F4 {
                self.map(|x| x.clamp(lo, hi))
            }
            #[inline(always)]
            pub fn max_c(self, c: f32) -> F4 {
                self.map(|x| x.max(c))
            }
            #[inline(always)]
            pub fn if_neg(self, a: F4, b: F4) -> F4 {
                F4(std::array::from_fn(|l| {
                    if self.0[l] < 0.0 {
                        a.0[l]
                    } else {
                        b.0[l]
                    }
                }))
            }
            #[inline(always)]
            pub fn nan_to_zero(self) -> F4 {
                self.map(|x| if x.is_nan() { 0.0 } else { x })
            }
            #[inline(always)]
            pub fn floor_min(self, m: f32) -> ([i32; 4], F4) {
                let i = self.0.map(|x| (x as i32).min(m as i32));
                (i, F4(i.map(|i| i as f32)))
            }
        }

        #[inline(always)]
        pub fn acos(x: F4) -> F4 {
            x.map(super::super::acos_f32)
        }

        #[inline(always)]
        pub fn ln(x: F4) -> F4 {
            x.map(super::super::ln_f32)
        }

        /// One slot's running blend (T, c_x, c_z, σ).
        #[derive(Clone, Copy)]
        pub struct Quad([f32; 4]);

        impl Quad {
            #[inline(always)]
            pub fn zero() -> Quad {
                Quad([0.0; 4])
            }
            #[inline(always)]
            pub fn add_scaled(self, w: f32, v: &[f32; 4]) -> Quad {
                let mut r = self.0;
                for f in 0..4 {
                    r[f] += w * v[f];
                }
                Quad(r)
            }
            #[inline(always)]
            pub fn to_array(self) -> [f32; 4] {
                self.0
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    use sse::{acos, ln, Quad};

    #[cfg(not(target_arch = "x86_64"))]
    use plain::{acos, ln, Quad};

    /// The packed arc cosine, for the unit tests.
    #[cfg(test)]
    pub fn acos_pub(x: F4) -> F4 {
        acos(x)
    }

    /// The packed logarithm, for the unit tests.
    #[cfg(test)]
    pub fn ln_pub(x: F4) -> F4 {
        ln(x)
    }

    /// [`super::coords_wrapped`] per lane (ψ already in [−π, π] or NaN):
    /// the five axis coordinates and the c_x sign.
    #[inline(always)]
    pub fn coords(mu_v: F4, psi: F4, mu_l: F4, d_tau: F4, t_tau: F4) -> ([F4; 5], F4) {
        let phi_v = acos(mu_v.clamp(-1.0, 1.0));
        let flip = psi.if_neg(F4::splat(-1.0), F4::splat(1.0));
        let phi_l = acos(mu_l.clamp(0.0, 1.0));
        let t = t_tau.max_c(1e-30);
        let q = acos(
            F4::splat(1.0)
                .sub(F4::splat(2.0).mul(d_tau.div(t)))
                .clamp(-1.0, 1.0),
        )
        .mul(F4::splat(std::f32::consts::FRAC_1_PI));
        ([phi_v, psi.abs(), phi_l, q, ln(t)], flip)
    }

    /// [`TableAxis::locate`] per lane: the lower sample indices and weights.
    #[inline(always)]
    pub fn locate(axis: &TableAxis, x: F4) -> ([i32; 4], F4) {
        if axis.n < 2 {
            return ([0; 4], F4::splat(0.0));
        }
        let lo = axis.lo as f32;
        let span = (axis.hi - axis.lo) as f32;
        let nm1 = (axis.n - 1) as f32;
        let f = x
            .sub(F4::splat(lo))
            .div(F4::splat(span))
            .mul(F4::splat(nm1))
            .clamp(0.0, nm1)
            .nan_to_zero();
        // f ∈ [0, n − 1] (n ≤ 512: Grid::validate), so its truncation is
        // the floor, as in `locate`'s u32 conversion; the min with n − 2
        // is taken on the exact f32 integers.
        let (i, t) = f.floor_min((axis.n - 2) as f32);
        (i, f.sub(t))
    }

    /// `acc[g] = Σ_k wt[k][0] · quads[base + g + delta[k]]` for the 9
    /// groups g, corners k = 0…31 in order (the sums of
    /// [`super::TransportTable::lookup`] per group).
    #[inline(always)]
    pub fn blend_groups(
        quads: &[[f32; 4]],
        base: usize,
        delta: &[usize; 32],
        wt: &[[f32; 4]; 32],
    ) -> [[f32; 4]; N_GROUPS] {
        let mut a = [Quad::zero(); N_GROUPS];
        if base + delta[31] + N_GROUPS - 1 < quads.len() {
            for k in 0..32 {
                let e = base + delta[k];
                for g in 0..N_GROUPS {
                    // SAFETY: e + g ≤ base + delta[31] + N_GROUPS − 1 < quads.len().
                    let v = unsafe { quads.get_unchecked(e + g) };
                    a[g] = a[g].add_scaled(wt[k][0], v);
                }
            }
        } else {
            // Unreachable for a consistent table (see `blend`).
            for k in 0..32 {
                for g in 0..N_GROUPS {
                    a[g] = a[g].add_scaled(wt[k][0], &quads[base + delta[k] + g]);
                }
            }
        }
        a.map(Quad::to_array)
    }

    /// `acc[s] = Σ_k wt[s/4][k][s%4] · quads[base[s] + delta[k]]` for the
    /// slots s < N, corners k = 0…31 in order, per field each product
    /// rounded then added: the sums of [`super::TransportTable::lookup`];
    /// the slots interleaved within each corner.
    #[inline(always)]
    pub fn blend<const N: usize>(
        quads: &[[f32; 4]],
        base: &[usize; SLOTS],
        delta: &[usize; 32],
        wt: &[[[f32; 4]; 32]; SLOTS / 4],
    ) -> [[f32; 4]; SLOTS] {
        let mut a = [Quad::zero(); N];
        // Every corner's quad lies in the slot's window base..=base + Δ₃₁
        // (the deltas are sums of a subset of the non-negative strides,
        // Δ₃₁ of all of them): one range check per slot, instead of one
        // per corner, for the whole blend.
        if (0..N).all(|s| base[s] + delta[31] < quads.len()) {
            for k in 0..32 {
                for s in 0..N {
                    // SAFETY: base[s] + delta[k] ≤ base[s] + delta[31] < quads.len().
                    let v = unsafe { quads.get_unchecked(base[s] + delta[k]) };
                    a[s] = a[s].add_scaled(wt[s / 4][k][s % 4], v);
                }
            }
        } else {
            // Unreachable for a consistent table (`values` sized by its
            // grid); kept checked so a hand-edited table panics, not reads
            // out of bounds.
            for k in 0..32 {
                for s in 0..N {
                    a[s] = a[s].add_scaled(wt[s / 4][k][s % 4], &quads[base[s] + delta[k]]);
                }
            }
        }
        let mut acc = [[0.0f32; 4]; SLOTS];
        for s in 0..N {
            acc[s] = a[s].to_array();
        }
        acc
    }
}

#[cfg(test)]
mod lane_tests {
    use super::lanes::{self, F4};
    use super::*;

    /// Lane by lane against the scalar function, over `xs` in groups of 4.
    fn same(xs: &[f32], lane: impl Fn(F4) -> F4, scalar: impl Fn(f32) -> f32, what: &str) {
        for c in xs.chunks_exact(4) {
            let c: [f32; 4] = c.try_into().unwrap();
            let got = lane(F4::load(&c)).store();
            for l in 0..4 {
                assert_eq!(
                    got[l].to_bits(),
                    scalar(c[l]).to_bits(),
                    "{what}({:e}): {} vs {}",
                    c[l],
                    got[l],
                    scalar(c[l])
                );
            }
        }
    }

    /// Every 389th f32 bit pattern (both signs) within [lo, hi], plus the specials.
    fn sweep(lo: f32, hi: f32) -> Vec<f32> {
        let mut v: Vec<f32> = (0..u32::MAX / 389)
            .map(|i| f32::from_bits(i * 389))
            .flat_map(|x| [x, -x])
            .filter(|x| (lo..=hi).contains(x))
            .collect();
        v.extend([0.0, -0.0, 1.0, -1.0, lo, hi, f32::NAN, f32::INFINITY]);
        v.extend([f32::NEG_INFINITY, f32::MIN_POSITIVE, 1e-30, 0.5]);
        v.truncate(v.len() / 4 * 4);
        v
    }

    #[test]
    fn packed_acos_ln_and_locate_equal_the_scalar_functions() {
        same(&sweep(-1.5, 1.5), lanes::acos_pub, acos_f32, "acos");
        let pos: Vec<f32> = sweep(1e-30, 1e30)
            .into_iter()
            .map(|x| x.abs().max(1e-30))
            .collect();
        same(&pos, lanes::ln_pub, ln_f32, "ln");
        let t = TransportTable::empty(&Grid::preset("default").unwrap(), "test", 0.0, 0);
        let xs = sweep(-8.0, 8.0);
        for axis in t.axes() {
            for c in xs.chunks_exact(4) {
                let c: [f32; 4] = c.try_into().unwrap();
                let (i, w) = lanes::locate(axis, F4::load(&c));
                let w = w.store();
                for l in 0..4 {
                    let (i0, w0) = axis.locate(c[l]);
                    assert_eq!(
                        (i[l] as usize, w[l].to_bits()),
                        (i0, w0.to_bits()),
                        "{}: {}",
                        axis.name,
                        c[l]
                    );
                }
            }
        }
    }
}
