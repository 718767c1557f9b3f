//! The one interface through which the renderer reads the canonical
//! transport function ⟨T, c, σ⟩(μ_V, ψ_V, μ_L, d, t), whatever represents it:
//! the raw 5D Monte-Carlo tables ([`TransportTable`], `transport = "table"`,
//! accurate) or the paper's compact analytic fit (`transport = "fit"`, the
//! form a GPU shader evaluates). The renderer's code is the same for both.
//!
//! Conventions are those of [`crate::transport`]: μ_V = cos φ_V with u the
//! direction the radiance travels, ψ_V from the sun's azimuth (0: toward the
//! sun's side), μ_L = cos φ_L, and d, t in optical depths of the physical
//! medium. Out-of-domain inputs clamp to the model's domain (each model
//! documents its domain).

use super::{Canonical, Group, LookupArgs, TransportTable, N_GROUPS};

/// A canonical transport function (table or fit), evaluated in f32.
pub trait CanonicalModel: Send + Sync {
    /// Group `group` (an invalid group gives zeros).
    fn lookup(
        &self,
        group: Group,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> Canonical;

    /// All groups at once (a model may share work between groups).
    fn lookup_all(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> [Canonical; N_GROUPS] {
        std::array::from_fn(|g| self.lookup(Group::new(g), mu_v, psi_v, mu_l, d_tau, t_tau))
    }

    /// The lookups of a collector-search iteration, one per lane (the 8
    /// order groups of one pixel): lane `l` is [`CanonicalModel::lookup`] of
    /// `args[l]` where bit `l` of `active` is set, `Canonical::default()`
    /// elsewhere, bit for bit. A model may share work between the lanes
    /// (the raw table interleaves their blends).
    fn lookup_lanes(&self, args: &[LookupArgs; 8], active: u32) -> [Canonical; 8] {
        std::array::from_fn(|l| {
            let a = &args[l];
            if active & (1 << l) == 0 {
                return Canonical::default();
            }
            self.lookup(a.group, a.mu_v, a.psi_v, a.mu_l, a.d_tau, a.t_tau)
        })
    }

    /// A short name for reports and file metadata ("table", "fit:paper", ...).
    fn name(&self) -> &str;

    /// The raw table behind this model, when it is one (the GPU backend
    /// uploads its values and addressing); `None` for the fit.
    fn as_table(&self) -> Option<&TransportTable> {
        None
    }

    /// The compact fit behind this model, when it is one (the GPU backend
    /// uploads its tables); `None` for the raw table.
    fn as_fit(&self) -> Option<&crate::transport::FitModel> {
        None
    }
}

impl CanonicalModel for TransportTable {
    fn lookup(
        &self,
        group: Group,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> Canonical {
        TransportTable::lookup(self, group, mu_v, psi_v, mu_l, d_tau, t_tau)
    }

    fn lookup_all(
        &self,
        mu_v: f32,
        psi_v: f32,
        mu_l: f32,
        d_tau: f32,
        t_tau: f32,
    ) -> [Canonical; N_GROUPS] {
        TransportTable::lookup_all(self, mu_v, psi_v, mu_l, d_tau, t_tau)
    }

    fn lookup_lanes(&self, args: &[LookupArgs; 8], active: u32) -> [Canonical; 8] {
        TransportTable::lookup_lanes(self, args, active)
    }

    fn name(&self) -> &str {
        "table"
    }

    fn as_table(&self) -> Option<&TransportTable> {
        Some(self)
    }
}
