//! Optics: phase functions of cloud droplets and of the validation media.
//!
//! Angle convention (physics): θ is the scattering angle between the incident
//! propagation direction and the scattered propagation direction;
//! **cos θ = 1 is forward scattering**, cos θ = −1 is backscattering.
//! Every phase function here is normalised over the sphere:
//! ∫ p(θ) dΩ = 2π ∫₋₁¹ p(μ) dμ = 1, so p is in sr⁻¹ (isotropic: 1/4π).

pub mod phase_fn;

pub use phase_fn::{HenyeyGreenstein, Isotropic, PhaseFunction};
