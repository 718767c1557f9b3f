//! Canonical light transport in a plane-parallel cloud slab (paper §5 and
//! Appendix A): a Monte-Carlo simulator, its order groups, and the 5D
//! ⟨T, c, σ⟩ tables that the renderer reads.
//!
//! # Frame (the paper's figure 7a; see `docs/transport.md` for a drawing)
//! * `y` is the outward normal `n` of the **lit face**, which is the plane
//!   `y = 0`; the slab occupies `−t ≤ y ≤ 0`. The viewpoint is `p = (0, −d, 0)`.
//! * The sun lies in the `y–z` plane (ψ_L = 0): the unit vector **toward** the
//!   sun is `s = (0, μ_L, sin φ_L)`; sunlight propagates along `−s`.
//! * `u` is the direction in which the measured radiance **travels** (toward
//!   the eye): `u = (sin φ_V sin ψ_V, cos φ_V, sin φ_V cos ψ_V)`. φ_V = 0 leaves
//!   the lit face straight up, φ_V = π leaves the far face straight down;
//!   ψ_V = 0 heads toward the sun's side (the backscatter side).
//! * The collector centre `c = (c_x, c_z)` is a point of the lit face relative to
//!   the foot `(0, 0, 0)` of `p`: `c_z` along the sun's azimuth, `c_x` across it
//!   (so `c_x(−ψ_V) = −c_x(ψ_V)`).
//!
//! # Units
//! Lengths are optical depths of the **physical** medium (the full phase
//! function's extinction κ): multiply by 1/κ for metres. A truncated phase
//! function runs internally in the scaled medium κ' = (1 − f)κ; results are
//! converted back. `T` is radiance per unit sun irradiance measured
//! perpendicular to the beam (sr⁻¹); the direct solar beam is never included.
//! Scattering angle: cos θ = 1 is forward.

pub mod fit;
pub mod flux;
pub mod medium;
pub mod model;
pub mod precompute;
pub mod stats;
pub mod table;
pub mod view;
pub mod walk;

pub use fit::{FitModel, FitOptions};
pub use flux::{simulate_fluxes, FluxOptions, FluxResult};
pub use medium::{Medium, PhaseSpec, DEFAULT_EXTINCTION_PER_M};
pub use model::CanonicalModel;
pub use stats::{GroupEstimate, Moments, StopReason};
pub use table::{
    Canonical, CellRecord, Grid, LookupArgs, TableAxis, TableHeader, TransportTable,
    DEFAULT_TABLE_PATH,
};
pub use view::{simulate_view, CellResult, ViewConfig, ViewOptions, ViewRequest};

/// The number of scattering-order groups: order 1 plus the paper's 8 groups.
pub const N_GROUPS: usize = 9;

/// An order group, by its index into [`ORDER_GROUPS`] (0: single
/// scattering; 1…8: the paper's multiple-scattering groups).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Group(u8);

impl Group {
    /// Order 1, single scattering.
    pub const SINGLE: Group = Group(0);

    /// The multiple-scattering group `g` (0-based over the 8 groups 2,
    /// 3-4, …, 31+: the renderer's AOV numbering), table group `g + 1`.
    /// `g ≥ 8` gives an invalid group, whose lookups are zeros.
    #[inline(always)]
    pub const fn multiple(g: usize) -> Group {
        let g = if g < N_GROUPS - 1 { g + 1 } else { N_GROUPS };
        Group(g as u8)
    }

    /// The index into [`ORDER_GROUPS`] (and of the table's groups).
    #[inline(always)]
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// The order groups, by label: order 1 (single scattering) and the paper's 8
/// multiple-scattering groups 2, 3-4, 5-6, 7-8, 9-12, 13-18, 19-30, 31-∞.
pub const ORDER_GROUPS: [&str; N_GROUPS] = [
    "1", "2", "3-4", "5-6", "7-8", "9-12", "13-18", "19-30", "31+",
];

/// The first scattering order of each group in [`ORDER_GROUPS`].
pub const GROUP_FIRST_ORDER: [u32; N_GROUPS] = [1, 2, 3, 5, 7, 9, 13, 19, 31];

/// The group index (into [`ORDER_GROUPS`]) of scattering order `k` (k ≥ 1;
/// k = 0, the unscattered beam, maps to group 0 but is never recorded).
#[inline]
pub fn group_of(k: u32) -> usize {
    match k {
        0..=1 => 0,
        2 => 1,
        3..=4 => 2,
        5..=6 => 3,
        7..=8 => 4,
        9..=12 => 5,
        13..=18 => 6,
        19..=30 => 7,
        _ => 8,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_partition_the_orders() {
        for (g, &first) in GROUP_FIRST_ORDER.iter().enumerate() {
            assert_eq!(group_of(first), g, "first order of {}", ORDER_GROUPS[g]);
            if first > 1 {
                assert_eq!(group_of(first - 1), g - 1);
            }
        }
        assert_eq!(group_of(30), 7);
        assert_eq!(group_of(31), 8);
        assert_eq!(group_of(100_000), 8);
    }
}
