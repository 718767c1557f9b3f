//! Optics: phase functions of cloud droplets and of the validation media.
//!
//! Angle convention (physics): θ is the scattering angle between the incident
//! propagation direction and the scattered propagation direction;
//! **cos θ = 1 is forward scattering**, cos θ = −1 is backscattering.
//! Every phase function here is normalised over the sphere:
//! ∫ p(θ) dΩ = 2π ∫₋₁¹ p(μ) dμ = 1, so p is in sr⁻¹ (isotropic: 1/4π).
//! Refractive indices are m = n − ik (absorption negative, MIEV0 convention).

pub mod complex;
pub mod dsd;
pub mod mie;
pub mod phase_fn;
pub mod poly;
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
