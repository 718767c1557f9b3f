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
/// scattering; 1…8: the paper's multiple-scattering groups). The one place
/// that converts between the table's numbering (every group) and the
/// renderer's (the 8 multiple-scattering groups, 0-based: its AOVs and
/// lanes). A group past the last is *invalid*: every lookup of it gives
/// zeros.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Group(u8);

impl Group {
    /// Order 1, single scattering.
    pub const SINGLE: Group = Group(0);

    /// The last group, orders 31 and up (isotropic: the fit has no phase
    /// factor P for it).
    pub const LAST: Group = Group(N_GROUPS as u8 - 1);

    /// The invalid group (what [`Group::new`] gives past the last one).
    const INVALID: Group = Group(N_GROUPS as u8);

    /// The group of index `index` into [`ORDER_GROUPS`]; `index ≥ N_GROUPS`
    /// gives the invalid group.
    #[inline(always)]
    pub const fn new(index: usize) -> Group {
        if index < N_GROUPS {
            Group(index as u8)
        } else {
            Group::INVALID
        }
    }

    /// The multiple-scattering group `g` (0-based over the 8 groups 2,
    /// 3-4, …, 31+: the renderer's AOV numbering), table group `g + 1`.
    /// `g ≥ 8` gives the invalid group.
    #[inline(always)]
    pub const fn multiple(g: usize) -> Group {
        if g < N_GROUPS - 1 {
            Group(g as u8 + 1)
        } else {
            Group::INVALID
        }
    }

    /// The index into [`ORDER_GROUPS`] (and of the table's groups);
    /// [`N_GROUPS`] for the invalid group.
    #[inline(always)]
    pub const fn index(self) -> usize {
        self.0 as usize
    }

    /// The 0-based multiple-scattering index (the inverse of
    /// [`Group::multiple`]): `None` for single scattering and the invalid
    /// group.
    #[inline(always)]
    pub const fn multiple_index(self) -> Option<usize> {
        if self.0 >= 1 && self.is_valid() {
            Some(self.0 as usize - 1)
        } else {
            None
        }
    }

    /// Whether the group is one of the [`N_GROUPS`] groups.
    #[inline(always)]
    pub const fn is_valid(self) -> bool {
        (self.0 as usize) < N_GROUPS
    }

    /// The group's label in [`ORDER_GROUPS`] (`"1"`, `"2"`, `"3-4"`, …), or
    /// `"invalid"`.
    pub const fn label(self) -> &'static str {
        if self.is_valid() {
            ORDER_GROUPS[self.0 as usize]
        } else {
            "invalid"
        }
    }

    /// The group labelled `label` in [`ORDER_GROUPS`] (`"1"`, `"3-4"`, …,
    /// `"31+"`), or `None`.
    pub fn from_label(label: &str) -> Option<Group> {
        ORDER_GROUPS
            .iter()
            .position(|l| *l == label)
            .map(Group::new)
    }

    /// Every group in order: single scattering, then the 8 multiple ones.
    pub fn all() -> impl DoubleEndedIterator<Item = Group> + ExactSizeIterator + Clone {
        (0..N_GROUPS).map(Group::new)
    }

    /// The 8 multiple-scattering groups in order ([`Group::multiple`] of 0…7).
    pub fn multiples() -> impl DoubleEndedIterator<Item = Group> + ExactSizeIterator + Clone {
        (0..N_GROUPS - 1).map(Group::multiple)
    }
}

impl std::fmt::Display for Group {
    /// The label ([`Group::label`]).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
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
    fn group_numberings_convert_both_ways() {
        assert_eq!(Group::all().len(), N_GROUPS);
        for (i, g) in Group::all().enumerate() {
            assert_eq!(g.index(), i);
            assert!(g.is_valid());
            assert_eq!(g.label(), ORDER_GROUPS[i]);
        }
        assert_eq!(Group::SINGLE.multiple_index(), None);
        assert_eq!(Group::LAST.label(), "31+");
        for (m, g) in Group::multiples().enumerate() {
            assert_eq!(g, Group::multiple(m));
            assert_eq!(g.multiple_index(), Some(m));
            assert_eq!(g, Group::new(m + 1));
        }
        for bad in [
            Group::new(N_GROUPS),
            Group::new(usize::MAX),
            Group::multiple(8),
        ] {
            assert!(!bad.is_valid());
            assert_eq!(bad.index(), N_GROUPS);
            assert_eq!(bad.multiple_index(), None);
        }
    }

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
