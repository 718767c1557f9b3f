//! The random walks: the adjoint walk from the viewpoint (view mode) and the
//! forward walk from the sun (flux mode), in internal optical depths.
//!
//! Both sample free paths with density e^{−s} (albedo 1, no absorption, so no
//! weights) and new directions from the phase function, cos θ = 1 forward.
//! A walk ends only when it leaves the slab; in a finite slab that happens
//! with probability 1 and the number of events has an exponential tail, so
//! there is no event cap (and no cap bias). Slab frame: `y` up (the lit face
//! is `y = 0`), the slab is `−τ ≤ y ≤ 0`.

use crate::optics::PhaseFunction;
use crate::rng::Rng;
use glam::DVec3;
use std::f64::consts::TAU;

/// A unit vector perpendicular to `n`, and a second completing the basis
/// (Duff et al. 2017, "Building an orthonormal basis, revisited").
#[inline]
pub fn basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// The direction at angle acos(`cos_t`) from `v` at azimuth `phi` about it.
#[inline]
pub fn rotate(v: DVec3, cos_t: f64, phi: f64) -> DVec3 {
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let (sp, cp) = phi.sin_cos();
    let (t1, t2) = basis(v);
    let w = t1 * (sin_t * cp) + t2 * (sin_t * sp) + v * cos_t;
    // renormalise: keeps |v| = 1 to rounding over walks of 10⁵ events
    w * (1.0 / w.length())
}

/// Samples a new direction scattered from `v` by `phase`.
#[inline]
pub fn scatter<P: PhaseFunction + ?Sized>(phase: &P, v: DVec3, rng: &mut Rng) -> DVec3 {
    let c = phase.sample_cos(rng.f64());
    rotate(v, c, TAU * rng.f64())
}

/// Traces an adjoint walk from `p = (0, −depth, 0)` along `dir` (= −u, the
/// reverse of the measured radiance's direction) in a slab of internal
/// optical thickness `tau`. At every scattering vertex `visit(k, x, v)` is
/// called with the order k (1, 2, …), the vertex x and the walk direction v
/// that arrived at x. Returns the number of vertices.
///
/// Why this serves every sun direction: the walk does not depend on the sun;
/// the radiance L(p, u) per unit irradiance is the expectation of
/// Σ_k p(s·v_{k−1}) e^{−h_k/μ_L} over such walks (next-event estimation toward
/// the sun at each vertex x_k of depth h_k; see `docs/transport.md`).
#[inline]
pub fn trace_adjoint<P, F>(
    phase: &P,
    tau: f64,
    depth: f64,
    dir: DVec3,
    rng: &mut Rng,
    mut visit: F,
) -> u32
where
    P: PhaseFunction + ?Sized,
    F: FnMut(u32, DVec3, DVec3),
{
    let mut x = DVec3::new(0.0, -depth, 0.0);
    let mut v = dir;
    let mut k = 0u32;
    loop {
        let s = -rng.f64_open0().ln();
        let y = x.y + s * v.y;
        if y > 0.0 || y < -tau {
            return k;
        }
        x += s * v;
        k += 1;
        visit(k, x, v);
        v = scatter(phase, v, rng);
    }
}

/// Where a forward photon left the slab.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// Through the lit face (reflected).
    Top,
    /// Through the far face (transmitted).
    Bottom,
}

/// Traces a photon entering the lit face at the origin along `dir`
/// (downward, `dir.y < 0`) through a slab of internal optical thickness `tau`.
/// Returns the face it leaves by and its number of scatterings (0: direct).
#[inline]
pub fn trace_forward<P: PhaseFunction + ?Sized>(
    phase: &P,
    tau: f64,
    dir: DVec3,
    rng: &mut Rng,
) -> (Exit, u32) {
    let mut y = 0.0f64;
    let mut v = dir;
    let mut k = 0u32;
    loop {
        let s = -rng.f64_open0().ln();
        y += s * v.y;
        if y > 0.0 {
            return (Exit::Top, k);
        }
        if y < -tau {
            return (Exit::Bottom, k);
        }
        k += 1;
        v = scatter(phase, v, rng);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::HenyeyGreenstein;

    #[test]
    fn basis_is_orthonormal() {
        let mut r = Rng::new(5);
        for _ in 0..1000 {
            let v = DVec3::new(r.f64() - 0.5, r.f64() - 0.5, r.f64() - 0.5).normalize();
            let (a, b) = basis(v);
            assert!((a.length() - 1.0).abs() < 1e-12 && (b.length() - 1.0).abs() < 1e-12);
            assert!(a.dot(v).abs() < 1e-12 && b.dot(v).abs() < 1e-12 && a.dot(b).abs() < 1e-12);
        }
        for v in [DVec3::Z, -DVec3::Z, DVec3::Y, -DVec3::X] {
            let (a, b) = basis(v);
            assert!(a.dot(v).abs() < 1e-12 && b.dot(v).abs() < 1e-12);
        }
    }

    #[test]
    fn scatter_angle_matches_phase_and_forward_is_plus_one() {
        // mean cosine between old and new direction = g (cos θ = 1 forward)
        let hg = HenyeyGreenstein::new(0.7).unwrap();
        let mut r = Rng::new(11);
        let v = DVec3::new(0.3, -0.8, 0.52).normalize();
        let n = 100_000;
        let m: f64 = (0..n).map(|_| scatter(&hg, v, &mut r).dot(v)).sum::<f64>() / n as f64;
        assert!((m - 0.7).abs() < 0.005, "{m}");
    }

    #[test]
    fn direct_transmission_is_beer_lambert() {
        // fraction of unscattered photons through τ = 1 at μ0 = 0.5: e^{-2}
        let hg = HenyeyGreenstein::new(0.5).unwrap();
        let mut r = Rng::new(3);
        let dir = DVec3::new(0.0, -0.5, 0.75f64.sqrt());
        let n = 200_000;
        let direct = (0..n)
            .filter(|_| trace_forward(&hg, 1.0, dir, &mut r) == (Exit::Bottom, 0))
            .count() as f64
            / n as f64;
        let e = (-2.0f64).exp();
        let se = (e * (1.0 - e) / n as f64).sqrt();
        assert!((direct - e).abs() < 4.0 * se, "{direct} vs {e}");
    }
}
