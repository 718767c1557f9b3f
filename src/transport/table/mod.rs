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
//! w = 0). At each of the two t nodes the value is the multilinear blend of
//! the 2⁴ corner texels of the other four axes with weights Π (1 − w_a or
//! w_a), computed in f32 in the fixed corner order given by the bits of the
//! corner index (bit a set = upper sample of axis a); c_x, c_z and σ blend the
//! two linearly along t, T as ln T linear in ln t (`crate::shader::lookup`).
//! Inputs beyond an axis end are clamped to it. ψ_V in [−π, π] is used as
//! given (its sign picks the sign of c_x); a ψ_V outside is first wrapped with
//! `atan2_f32` of `sin_cos_f32(ψ_V)` (the renderer never passes one). The arc
//! cosines of φ_V, φ_L and q and the logarithm of t are the f32 shader
//! functions [`acos_f32`] and [`ln_f32`] (polynomials with documented
//! coefficients and evaluation order, ≤ 5·10⁻⁷ from the exact values), not
//! the platform libm, so a GPU port reproduces the texel positions exactly.
//! [`TransportTable::lookup_lanes`] runs several lookups (the renderer's 8
//! groups) at once, bit-identical to [`TransportTable::lookup`] per lane.
//! Hardware texture filtering
//! quantises w to 8 bits on most GPUs; a bit-exact port does the blend in
//! the shader as written here.

//!
//! # Files
//! [`grid`]: the sampling (presets, axes); [`file`]: the binary format;
//! [`lookup`]: the lookups (the shader's, `crate::shader::lookup`, on this
//! memory layout).

#![allow(clippy::needless_range_loop)] // index arithmetic over the 5 axes reads clearer with indices

pub mod file;
pub mod grid;
pub mod lookup;

pub use super::Group;
pub use crate::shader::math::{acos_f32, ln_f32, ACOS_COEFFS, LN_COEFFS};
pub use crate::util::checksum::fnv1a64;
pub use file::{
    TableHeader, DEFAULT_TABLE_PATH, EXTINCTION_CONVENTION, FIELDS, FORMAT_VERSION,
    GENERATOR_VERSION, MAGIC,
};
pub use grid::{Grid, TableAxis, MAX_ENTRIES};
pub use lookup::LookupArgs;

use super::{N_GROUPS, ORDER_GROUPS};
use crate::shader::lookup::TexelAxis;
use std::f64::consts::PI;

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

/// A loaded (or freshly computed) transport table.
///
/// The fields are private: the axes, the lookup's texel axes, strides and
/// corner offsets are derived from the header's grid, and the value arrays
/// are sized by it, so the header is read-only ([`TransportTable::header`])
/// and the arrays are written in place through slices
/// ([`TransportTable::values_mut`], …), never resized.
#[derive(Clone, Debug, PartialEq)]
pub struct TransportTable {
    header: TableHeader,
    cells: Vec<CellRecord>,
    values: Vec<f32>,
    stderr: Vec<f32>,
    axes: [TableAxis; 5],
    /// Derived from the grid: the axes in f32, the strides and the corner
    /// offsets of the lookup.
    texel: [TexelAxis; 5],
    stride: [usize; 5],
    delta: [usize; 32],
}

/// The layout string of [`TransportTable::values()`].
pub const LAYOUT: &str =
    "[t][d][phi_l][psi][phi_v][group][field] little-endian; values f32, stderr f16 (T: relative se/T; c, sigma: absolute)";

impl TransportTable {
    /// The lookup's addressing (the axes in f32, the strides in quads, the
    /// corner offsets), for a port that reads [`TransportTable::values`] as
    /// quads with the same rule (the GPU backend).
    pub fn addressing(&self) -> (&[TexelAxis; 5], &[usize; 5], &[usize; 32]) {
        (&self.texel, &self.stride, &self.delta)
    }

    /// An empty (all cells not done) table for `grid`.
    pub fn empty(grid: &Grid, phase_id: &str, truncation: f64, seed: u64) -> Self {
        let axes = grid.axes();
        let texel = std::array::from_fn(|a| axes[a].texel_axis());
        let (stride, delta) = lookup::addressing(grid);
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
            texel,
            stride,
            delta,
        }
    }

    /// The header.
    #[inline]
    pub fn header(&self) -> &TableHeader {
        &self.header
    }

    /// Per-cell records (φ_V fastest, then d, then t).
    #[inline]
    pub fn cells(&self) -> &[CellRecord] {
        &self.cells
    }

    /// The per-cell records, to fill in.
    #[inline]
    pub fn cells_mut(&mut self) -> &mut [CellRecord] {
        &mut self.cells
    }

    /// Values: layout `[t][d][phi_l][psi][phi_v][group][field]`.
    #[inline]
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// The values, to fill in.
    #[inline]
    pub fn values_mut(&mut self) -> &mut [f32] {
        &mut self.values
    }

    /// Standard errors, same layout as [`TransportTable::values()`]; stored as
    /// f16 (relative for T, absolute for c and σ), so after a load they
    /// carry f16 precision (3 digits).
    #[inline]
    pub fn stderr(&self) -> &[f32] {
        &self.stderr
    }

    /// The standard errors, to fill in.
    #[inline]
    pub fn stderr_mut(&mut self) -> &mut [f32] {
        &mut self.stderr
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
}
