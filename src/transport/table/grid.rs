//! A table's sampling: the [`Grid`] (presets and TOML files) and its five
//! [`TableAxis`]es.

use crate::shader::lookup::{self, TexelAxis};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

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
    /// `default` (the table shipped in `data/`, 12.4 MB: 21 thicknesses a
    /// factor 1.32 apart) or `fine` (a cluster job: 5° angles, 12 depths and
    /// 26 thicknesses a factor 1.32 apart; see `docs/cluster.md`).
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
            "default" => Ok(g(13, 5, 7, 6, 21, 0.5, 128.0, 32768, 4096)),
            "fine" => Ok(g(37, 13, 19, 12, 26, 0.25, 256.0, 1 << 20, 8192)),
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
    /// The axis as the shader's lookup reads it (f32).
    pub fn texel_axis(&self) -> TexelAxis {
        TexelAxis {
            lo: self.lo as f32,
            span: (self.hi - self.lo) as f32,
            n: self.n,
        }
    }
    /// Texel position: lower index and weight (GPU clamp-to-edge rule, f32;
    /// [`crate::shader::lookup::locate`]).
    #[inline(always)]
    pub fn locate(&self, x: f32) -> (usize, f32) {
        let (i0, w) = lookup::locate(&self.texel_axis(), x);
        (i0 as usize, w)
    }
}
