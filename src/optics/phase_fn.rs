//! The phase-function interface shared by the Monte-Carlo codes, plus the two
//! analytic validation phase functions (isotropic, Henyey–Greenstein).
//!
//! Convention: cos θ = 1 is forward scattering (physics convention);
//! p is normalised so that ∫ p dΩ = 1 (sr⁻¹).

use std::f64::consts::PI;

/// A rotationally symmetric phase function p(cos θ), normalised to ∫ p dΩ = 1.
pub trait PhaseFunction: Send + Sync {
    /// p(cos θ) in sr⁻¹; `cos_theta` = 1 is forward scattering.
    fn eval(&self, cos_theta: f64) -> f64;
    /// Draws cos θ with density 2π p(cos θ) on [−1, 1] from a uniform `u` in [0, 1).
    /// The azimuth is uniform and drawn by the caller.
    fn sample_cos(&self, u: f64) -> f64;
    /// Asymmetry parameter g = ⟨cos θ⟩.
    fn asymmetry(&self) -> f64;
}

/// Isotropic scattering: p = 1/4π.
#[derive(Clone, Copy, Debug, Default)]
pub struct Isotropic;

impl PhaseFunction for Isotropic {
    fn eval(&self, _cos_theta: f64) -> f64 {
        1.0 / (4.0 * PI)
    }
    fn sample_cos(&self, u: f64) -> f64 {
        (1.0 - 2.0 * u).clamp(-1.0, 1.0)
    }
    fn asymmetry(&self) -> f64 {
        0.0
    }
}

/// Henyey–Greenstein: p = (1 − g²) / (4π (1 + g² − 2g cos θ)^{3/2}), |g| < 1.
#[derive(Clone, Copy, Debug)]
pub struct HenyeyGreenstein {
    g: f64,
}

impl HenyeyGreenstein {
    /// HG with asymmetry `g`. HG is numerically unstable as |g| → 1 (the
    /// sampling formula divides by g and the peak height grows as 1/(1−g)²),
    /// so g is clamped to [−0.9999, 0.9999]; returns `None` for a non-finite g.
    pub fn new(g: f64) -> Option<Self> {
        g.is_finite().then(|| HenyeyGreenstein {
            g: g.clamp(-0.9999, 0.9999),
        })
    }
    /// The asymmetry parameter actually used.
    pub fn g(&self) -> f64 {
        self.g
    }
}

impl PhaseFunction for HenyeyGreenstein {
    fn eval(&self, cos_theta: f64) -> f64 {
        let g = self.g;
        let denom = (1.0 + g * g - 2.0 * g * cos_theta).max(1e-300);
        (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
    }
    fn sample_cos(&self, u: f64) -> f64 {
        let g = self.g;
        if g.abs() < 1e-5 {
            return (1.0 - 2.0 * u).clamp(-1.0, 1.0);
        }
        // Inverse CDF (pbrt-v4 SampleHenyeyGreenstein, physics convention: +1 forward).
        let sq = (1.0 - g * g) / (1.0 + g - 2.0 * g * u);
        ((1.0 + g * g - sq * sq) / (2.0 * g)).clamp(-1.0, 1.0)
    }
    fn asymmetry(&self) -> f64 {
        self.g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn integral(p: &dyn PhaseFunction) -> (f64, f64) {
        // 2π ∫ p dμ and 2π ∫ μ p dμ by composite Simpson on a fine grid
        let n = 200_000;
        let h = 2.0 / n as f64;
        let (mut s0, mut s1) = (0.0, 0.0);
        for i in 0..=n {
            let mu = -1.0 + i as f64 * h;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let v = p.eval(mu);
            s0 += w * v;
            s1 += w * v * mu;
        }
        (2.0 * PI * s0 * h / 3.0, 2.0 * PI * s1 * h / 3.0)
    }

    #[test]
    fn normalised_and_asymmetry_matches() {
        for g in [-0.5, 0.0, 0.3, 0.75, 0.9] {
            let hg = HenyeyGreenstein::new(g).unwrap();
            let (n, m) = integral(&hg);
            assert!((n - 1.0).abs() < 1e-6, "g={g}: ∫p dΩ = {n}");
            assert!((m - g).abs() < 1e-6, "g={g}: <cos> = {m}");
        }
        let (n, m) = integral(&Isotropic);
        assert!((n - 1.0).abs() < 1e-9 && m.abs() < 1e-9);
    }

    #[test]
    fn forward_is_plus_one() {
        let hg = HenyeyGreenstein::new(0.8).unwrap();
        assert!(hg.eval(1.0) > 100.0 * hg.eval(-1.0));
        let mut r = Rng::new(1);
        let mean: f64 = (0..100_000).map(|_| hg.sample_cos(r.f64())).sum::<f64>() / 1e5;
        assert!((mean - 0.8).abs() < 0.01, "{mean}");
    }

    #[test]
    fn hg_sampler_chi2() {
        // 20 equal-width bins in μ; expected counts from the exact CDF.
        let g = 0.75;
        let hg = HenyeyGreenstein::new(g).unwrap();
        let cdf = |mu: f64| {
            // CDF of μ for HG: (1−g²)/(2g) [ (1+g²−2gμ)^{-1/2} − (1+g)^{-1} ]
            (1.0 - g * g) / (2.0 * g) * ((1.0 + g * g - 2.0 * g * mu).powf(-0.5) - 1.0 / (1.0 + g))
        };
        let bins = 20;
        let n = 200_000;
        let mut counts = vec![0f64; bins];
        let mut r = Rng::new(9);
        for _ in 0..n {
            let mu = hg.sample_cos(r.f64());
            let b = (((mu + 1.0) / 2.0 * bins as f64) as usize).min(bins - 1);
            counts[b] += 1.0;
        }
        let mut chi2 = 0.0;
        for (b, &c) in counts.iter().enumerate() {
            let a = -1.0 + 2.0 * b as f64 / bins as f64;
            let e = n as f64 * (cdf(a + 2.0 / bins as f64) - cdf(a));
            chi2 += (c - e).powi(2) / e;
        }
        // 19 dof: P(χ² > 43.8) = 0.001
        assert!(chi2 < 43.8, "χ² = {chi2}");
    }
}
