//! Post-processing after the per-pixel kernel (paper §8.1): aerial
//! perspective (Hoffman & Preetham 2002/2003) and tone mapping (a
//! simplified, non-blurred version of Goodnight et al. 2003, i.e. the
//! global photographic operator of Reinhard et al. 2002 that Goodnight et
//! al. implement on the GPU, without the local dodging-and-burning blur and
//! without time-dependent adaptation).
//!
//! All functions here are f32, per pixel, and map one-to-one onto shader
//! functions of the same name (see `docs/algorithm.md`). The EXR output stays
//! linear; only the PNG goes through [`tonemap_reinhard`].
//!
//! Convention: `view_dir` is the unit propagation direction of the eye ray
//! (eye → scene point); `to_sun` is the unit direction toward the sun. The
//! light scattered toward the eye travels along −`view_dir` and the sunlight
//! along −`to_sun`, so the scattering angle θ of the in-scattered light has
//! cos θ = `view_dir · to_sun` (cos θ = 1: looking into the sun, forward
//! scattering).

use crate::shader::math::{exp_f32, exp_m1_f32};
use glam::Vec3;
use std::f32::consts::PI;

/// Atmosphere coefficients for aerial perspective (per metre, RGB).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AerialParams {
    /// Rayleigh scattering coefficient β_R (m⁻¹, RGB).
    pub beta_rayleigh: Vec3,
    /// Mie (haze) scattering coefficient β_M (m⁻¹, RGB).
    pub beta_mie: Vec3,
    /// Henyey–Greenstein asymmetry of the haze, in (−1, 1).
    pub g_mie: f32,
}

impl Default for AerialParams {
    /// Sea-level clear air: β_R = (5.8, 13.5, 33.1)·10⁻⁶ m⁻¹ at (680, 550, 440) nm
    /// (the values of Bruneton & Neyret 2008), light haze β_M = 2·10⁻⁶ m⁻¹, g = 0.76.
    fn default() -> Self {
        AerialParams {
            beta_rayleigh: Vec3::new(5.8e-6, 13.5e-6, 33.1e-6),
            beta_mie: Vec3::splat(2.0e-6),
            g_mie: 0.76,
        }
    }
}

/// Hoffman–Preetham aerial perspective: the radiance `l0` seen through
/// `distance` metres of homogeneous air lit by a sun of irradiance `e_sun`
/// becomes `l0·F_ex + L_in` with
///
/// ```text
/// F_ex = exp(−(β_R + β_M)·s)
/// L_in = (β_R(θ) + β_M(θ)) / (β_R + β_M) · E_sun · (1 − F_ex)
/// β_R(θ) = 3/(16π) β_R (1 + cos²θ)
/// β_M(θ) = 1/(4π) β_M (1 − g)² / (1 + g² − 2g cos θ)^{3/2}
/// ```
///
/// (The (1 − g)² numerator is Hoffman & Preetham's Henyey–Greenstein form, not
/// the normalised (1 − g²); it is kept as published.) `1 − F_ex` is computed
/// as `−exp_m1_f32(−τ)`, exact for thin air; both exponentials are the
/// kernel's [`exp_f32`] and [`exp_m1_f32`]. Returns finite, non-negative values for
/// finite non-negative inputs; a negative or non-finite distance counts as 0.
pub fn aerial_perspective(
    l0: Vec3,
    distance: f32,
    view_dir: Vec3,
    to_sun: Vec3,
    e_sun: Vec3,
    p: &AerialParams,
) -> Vec3 {
    let s = if distance.is_finite() && distance > 0.0 {
        distance
    } else {
        0.0
    };
    let beta = p.beta_rayleigh + p.beta_mie;
    let tau = beta * s;
    let f_ex = Vec3::new(exp_f32(-tau.x), exp_f32(-tau.y), exp_f32(-tau.z));
    let one_minus = Vec3::new(
        -exp_m1_f32(-tau.x),
        -exp_m1_f32(-tau.y),
        -exp_m1_f32(-tau.z),
    );
    let c = view_dir.dot(to_sun).clamp(-1.0, 1.0);
    let ray = 3.0 / (16.0 * PI) * (1.0 + c * c);
    let g = p.g_mie.clamp(-0.999, 0.999);
    let denom = (1.0 + g * g - 2.0 * g * c).max(1e-12);
    let mie = (1.0 - g) * (1.0 - g) / (4.0 * PI * denom * denom.sqrt());
    let phase_weighted = p.beta_rayleigh * ray + p.beta_mie * mie;
    // β > 0 where there is any air; with β = 0 in a channel the in-scatter is 0.
    let ratio = Vec3::new(
        safe_div(phase_weighted.x, beta.x),
        safe_div(phase_weighted.y, beta.y),
        safe_div(phase_weighted.z, beta.z),
    );
    l0 * f_ex + ratio * e_sun * one_minus
}

#[inline]
fn safe_div(a: f32, b: f32) -> f32 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

/// Rec. 709 / sRGB luminance of a linear RGB value.
#[inline]
pub fn luminance(rgb: Vec3) -> f32 {
    0.2126 * rgb.x + 0.7152 * rgb.y + 0.0722 * rgb.z
}

/// Parameters of the global photographic operator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneMapParams {
    /// Key value a (Reinhard's 0.18 for a normal-key scene).
    pub key: f32,
    /// Luminance mapped to white, in units of the scaled luminance
    /// (`f32::INFINITY`: no burn-out, L_d = L/(1+L)).
    pub white: f32,
    /// Exposure multiplier applied to the linear image before the operator.
    pub exposure: f32,
}

impl Default for ToneMapParams {
    fn default() -> Self {
        ToneMapParams {
            key: 0.18,
            white: f32::INFINITY,
            exposure: 1.0,
        }
    }
}

/// The log-average luminance L̄ = exp(mean(ln(δ + L))) over `pixels`
/// (δ = 10⁻⁶ keeps black pixels finite). Summed sequentially in f64 in pixel
/// order, so the result does not depend on threading. Returns 1 for an empty
/// slice or an all-invalid image.
pub fn log_average_luminance(pixels: &[Vec3], exposure: f32) -> f32 {
    let mut sum = 0.0f64;
    let mut n = 0u64;
    for &p in pixels {
        let l = luminance(p * exposure);
        if l.is_finite() && l >= 0.0 {
            sum += (1e-6 + l as f64).ln();
            n += 1;
        }
    }
    if n == 0 {
        1.0
    } else {
        (sum / n as f64).exp() as f32
    }
}

/// Reinhard et al. 2002 global operator applied to one linear pixel, with
/// the scene's log-average luminance `l_avg`:
///
/// ```text
/// L   = key / L̄ · Y(exposure·rgb)
/// L_d = L (1 + L / white²) / (1 + L)
/// out = exposure·rgb · L_d / Y(exposure·rgb)
/// ```
///
/// The colour ratio is preserved; the result is display-linear in [0, 1] per
/// channel after clamping (the sRGB encoding is applied when the PNG is written).
pub fn tonemap_reinhard(rgb: Vec3, l_avg: f32, p: &ToneMapParams) -> Vec3 {
    let c = rgb * p.exposure;
    let y = luminance(c);
    // NaN fails both `is_finite` and `> 0`: black, never NaN.
    if !y.is_finite() || y <= 0.0 || !l_avg.is_finite() || l_avg <= 0.0 {
        return Vec3::ZERO;
    }
    let l = p.key / l_avg * y;
    let w2 = p.white * p.white;
    let ld = if w2.is_finite() {
        l * (1.0 + l / w2) / (1.0 + l)
    } else {
        l / (1.0 + l)
    };
    (c * (ld / y)).clamp(Vec3::ZERO, Vec3::ONE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aerial_zero_distance_is_identity_and_far_distance_is_inscatter() {
        let p = AerialParams::default();
        let l0 = Vec3::new(1.0, 2.0, 3.0);
        let v = Vec3::new(0.0, 0.0, 1.0);
        let s = Vec3::new(0.0, 1.0, 0.0);
        let e = Vec3::splat(10.0);
        assert_eq!(aerial_perspective(l0, 0.0, v, s, e, &p), l0);
        assert_eq!(aerial_perspective(l0, f32::NAN, v, s, e, &p), l0);
        let far = aerial_perspective(l0, 1e9, v, s, e, &p);
        let far_black = aerial_perspective(Vec3::ZERO, 1e9, v, s, e, &p);
        assert!((far - far_black).abs().max_element() < 1e-6);
        // Rayleigh dominates the blue channel: far haze is bluish at 90° from the sun.
        assert!(far.z > 0.0 && far.x > 0.0);
        // Thin air: in-scatter ≈ phase·β·s·E (first order), checked with a small s.
        let thin = aerial_perspective(Vec3::ZERO, 1.0, v, s, e, &p);
        let expected = (p.beta_rayleigh * (3.0 / (16.0 * PI))
            + p.beta_mie * {
                let g = p.g_mie;
                (1.0 - g) * (1.0 - g) / (4.0 * PI * (1.0 + g * g).powf(1.5))
            })
            * e;
        assert!(
            ((thin - expected) / expected).abs().max_element() < 1e-3,
            "{thin} vs {expected}"
        );
    }

    #[test]
    fn aerial_forward_haze_brighter_toward_sun() {
        let p = AerialParams::default();
        let s = Vec3::new(0.0, 0.0, 1.0);
        let toward = aerial_perspective(Vec3::ZERO, 5e3, s, s, Vec3::ONE, &p);
        let away = aerial_perspective(Vec3::ZERO, 5e3, -s, s, Vec3::ONE, &p);
        assert!(toward.x > away.x);
    }

    #[test]
    fn reinhard_is_monotone_bounded_and_maps_average_to_key_over_one_plus_key() {
        let tp = ToneMapParams::default();
        let mut last = -1.0;
        for i in 0..200 {
            let v = 10f32.powf(-4.0 + i as f32 * 0.05);
            let out = tonemap_reinhard(Vec3::splat(v), 1.0, &tp);
            let y = luminance(out);
            assert!(y >= last && (0.0..=1.0).contains(&y));
            last = y;
        }
        // A pixel at the log-average luminance maps to key/(1+key).
        let out = tonemap_reinhard(Vec3::splat(0.5), 0.5, &tp);
        assert!((luminance(out) - 0.18 / 1.18).abs() < 1e-5);
        // With a finite white, L = white maps to exactly 1.
        let tw = ToneMapParams { white: 2.0, ..tp };
        let l_avg = 0.18 / 2.0; // so that L = key/l_avg·1 = 2 for rgb = 1
        let out = tonemap_reinhard(Vec3::ONE, l_avg, &tw);
        assert!((luminance(out) - 1.0).abs() < 1e-5);
        assert_eq!(
            tonemap_reinhard(Vec3::splat(f32::NAN), 1.0, &tp),
            Vec3::ZERO
        );
        assert_eq!(tonemap_reinhard(Vec3::splat(-1.0), 1.0, &tp), Vec3::ZERO);
    }

    #[test]
    fn log_average_of_constant_image_is_the_constant() {
        let px = vec![Vec3::splat(0.25); 100];
        assert!((log_average_luminance(&px, 1.0) - 0.25).abs() < 1e-5);
        assert_eq!(log_average_luminance(&[], 1.0), 1.0);
    }
}
