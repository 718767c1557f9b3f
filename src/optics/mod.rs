//! Optics: phase functions of cloud droplets and of the validation media.
//!
//! Angle convention (physics): θ is the scattering angle between the incident
//! propagation direction and the scattered propagation direction;
//! **cos θ = 1 is forward scattering**, cos θ = −1 is backscattering.
//! Every phase function here is normalised over the sphere:
//! ∫ p(θ) dΩ = 2π ∫₋₁¹ p(μ) dμ = 1, so p is in sr⁻¹ (isotropic: 1/4π).
//! Refractive indices are m = n − ik (absorption negative, MIEV0 convention).
//! Radii in µm, wavelengths in nm, number densities in m⁻³, extinction in m⁻¹.
//!
//! What the other modules use (details in `docs/optics.md`):
//!
//! ```no_run
//! use cloudref::optics::{cloud_c1_phase_0p7um, default_cloud_550nm, PhaseFunction};
//! # fn main() -> cloudref::Result<()> {
//! // The paper's cumulus (r_e = 6 µm, γ = 2, N0 = 4e8 m⁻³) at 550 nm, water,
//! // "modified Mie" truncated at 5°: `phase` (truncated), `phase_full` (full Mie),
//! // `truncated_fraction` (f), `extinction_per_m` (N0⟨C_ext⟩(1 − ωf)),
//! // `extinction_eq4_per_m` (N0 π r_e²).
//! let o = default_cloud_550nm(5.0)?;
//! let mu = o.phase.sample_cos(0.3); // exact inverse CDF, pdf == eval
//! let p = o.phase_full.eval(mu);
//! // Garcia & Siewert's cloud C.1 (λ = 0.7 µm, m = 1.33), for the DISORT benchmark.
//! let c1 = cloud_c1_phase_0p7um()?;
//! # let _ = (p, c1); Ok(()) }
//! ```
//!
//! - [`mie`]: one sphere (Q_ext, Q_sca, Q_back, g, S1, S2), stable for x ∈ [0.01, 2·10⁴].
//! - [`dsd`]: the paper's modified Gamma (eq. 3) and Deirmendjian's cloud C.1.
//! - [`poly`]: size-averaged phase function, extinction (eq. 4 and exact), truncation.
//! - [`tabulated`]: [`TabulatedPhase`], piecewise linear in cos θ, exact sampler.
//! - [`lut`]: the renderer's f32 RGB lookup, with its GPU texture rule.
//! - [`table_file`]: the versioned file of `cloudref optics dsd -o`.
//! - [`water`]: Hale & Querry (1973) water index; [`figure`]: the figure-2 plot.

pub mod complex;
pub mod dsd;
pub mod figure;
pub mod lut;
pub mod mie;
pub mod phase_fn;
pub mod poly;
pub mod table_file;
pub mod tabulated;
pub mod water;

pub use complex::Complex;
pub use dsd::Dsd;
pub use phase_fn::{HenyeyGreenstein, Isotropic, PhaseFunction};
pub use poly::{
    cloud_c1_phase_0p7um, default_cloud_550nm, polydisperse, water_cloud, PolyOptics, Settings,
};
pub use tabulated::TabulatedPhase;
pub use water::water_index;
