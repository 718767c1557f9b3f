//! Droplet size distributions (DSD).
//!
//! Radii are in **µm**, number densities in **m⁻³**, so N(r) is in
//! m⁻³ µm⁻¹ and N(r) dr is a number of droplets per m³.
//!
//! The paper's modified Gamma distribution (Bouthors et al., Appendix A, eq. 3,
//! after Levin 1958):
//!
//! N(r) = ρ N0 / (Γ(γ) r_n) · (r/r_n)^(γ−1) · e^(−r/r_n),
//!
//! with effective radius r_e = ⟨r³⟩/⟨r²⟩ = (γ + 2) r_n. The density
//! modulation ρ is applied by the renderer, not here (ρ = 1). Paper defaults
//! for a cumulus: r_e = 6 µm, γ = 2, N0 = 4·10⁸ m⁻³ (so r_n = 1.5 µm).
//!
//! Deirmendjian's (1969) cloud C.1, n(r) ∝ r⁶ e^(−1.5 r) (r in µm), is the
//! same family with γ = 7 and r_n = 2/3 µm (hence also r_e = 6 µm); it is the
//! distribution of the Garcia & Siewert (1985) benchmark.

use crate::{Error, Result};

/// A droplet size distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dsd {
    /// The paper's modified Gamma (eq. 3).
    ModifiedGamma {
        /// Effective radius r_e = (γ + 2) r_n in µm (> 0).
        re_um: f64,
        /// Width parameter γ (> 0).
        gamma: f64,
        /// Total number density N0 in m⁻³ (> 0).
        n0_per_m3: f64,
    },
    /// Deirmendjian's cloud C.1, n(r) ∝ r⁶ e^(−1.5 r), r in µm.
    CloudC1 {
        /// Total number density N0 in m⁻³ (> 0).
        n0_per_m3: f64,
    },
}

impl Default for Dsd {
    /// The paper's cumulus: r_e = 6 µm, γ = 2, N0 = 4·10⁸ m⁻³.
    fn default() -> Self {
        Dsd::ModifiedGamma {
            re_um: 6.0,
            gamma: 2.0,
            n0_per_m3: 4.0e8,
        }
    }
}

impl Dsd {
    /// Deirmendjian's cloud C.1 with N0 = 10⁸ m⁻³ (100 cm⁻³, Deirmendjian's value).
    pub fn cloud_c1() -> Self {
        Dsd::CloudC1 { n0_per_m3: 1.0e8 }
    }

    /// Checks the parameters; the error names the bad one.
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f64, fix: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::arg(
                    name,
                    format!("must be a finite number > 0, got {v}"),
                    fix,
                ))
            }
        };
        match *self {
            Dsd::ModifiedGamma {
                re_um,
                gamma,
                n0_per_m3,
            } => {
                pos("--re-um (effective radius)", re_um, "e.g. 6 (µm)")?;
                pos("--gamma (distribution width)", gamma, "e.g. 2")?;
                if gamma > 1000.0 {
                    return Err(Error::arg(
                        "--gamma (distribution width)",
                        format!("must be ≤ 1000, got {gamma}"),
                        "use a narrower value, e.g. 2..50",
                    ));
                }
                if re_um > 1000.0 {
                    return Err(Error::arg(
                        "--re-um (effective radius)",
                        format!("must be ≤ 1000 µm, got {re_um}"),
                        "cloud droplets are 1..50 µm",
                    ));
                }
                pos("--n0 (number density)", n0_per_m3, "e.g. 4e8 (m⁻³)")
            }
            Dsd::CloudC1 { n0_per_m3 } => pos("--n0 (number density)", n0_per_m3, "e.g. 1e8 (m⁻³)"),
        }
    }

    /// (γ, r_n in µm) of the Gamma form.
    pub fn shape(&self) -> (f64, f64) {
        match *self {
            Dsd::ModifiedGamma { re_um, gamma, .. } => (gamma, re_um / (gamma + 2.0)),
            Dsd::CloudC1 { .. } => (7.0, 1.0 / 1.5),
        }
    }

    /// Total number density N0 in m⁻³.
    pub fn n0_per_m3(&self) -> f64 {
        match *self {
            Dsd::ModifiedGamma { n0_per_m3, .. } | Dsd::CloudC1 { n0_per_m3 } => n0_per_m3,
        }
    }

    /// Effective radius r_e = (γ + 2) r_n in µm.
    pub fn effective_radius_um(&self) -> f64 {
        let (g, rn) = self.shape();
        (g + 2.0) * rn
    }

    /// N(r) in m⁻³ µm⁻¹ at radius `r_um` (eq. 3 with ρ = 1).
    pub fn density(&self, r_um: f64) -> f64 {
        if r_um <= 0.0 {
            return 0.0;
        }
        let (g, rn) = self.shape();
        let t = r_um / rn;
        let ln = (g - 1.0) * t.ln() - t - ln_gamma(g) - rn.ln();
        self.n0_per_m3() * ln.exp()
    }

    /// Raw moment ⟨r^k⟩ = r_n^k Γ(γ + k)/Γ(γ) in µm^k.
    pub fn moment_um(&self, k: f64) -> f64 {
        let (g, rn) = self.shape();
        (k * rn.ln() + ln_gamma(g + k) - ln_gamma(g)).exp()
    }

    /// The paper's eq. 4 extinction κ = N0 π r_e² in m⁻¹ (ρ = 1).
    pub fn extinction_eq4_per_m(&self) -> f64 {
        let re_m = self.effective_radius_um() * 1e-6;
        self.n0_per_m3() * std::f64::consts::PI * re_m * re_m
    }

    /// Radius range [r_lo, r_hi] in µm outside which the distribution carries
    /// less than `tail` of its area-weighted mass (r², which weights
    /// extinction) at the small end and of its r⁴-weighted mass (which weights
    /// the forward peak, |S(0)|² ∝ x⁴) at the large end.
    pub fn radius_range_um(&self, tail: f64) -> (f64, f64) {
        let (g, rn) = self.shape();
        let lo = gamma_p_quantile(g + 2.0, tail);
        let hi = gamma_q_quantile(g + 4.0, tail);
        (lo * rn, hi * rn)
    }
}

/// ln Γ(z) for z > 0 (Lanczos, g = 7, n = 9; relative error < 1e-14).
pub fn ln_gamma(z: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if z < 0.5 {
        // reflection: Γ(z)Γ(1−z) = π / sin(πz)
        let pi = std::f64::consts::PI;
        return (pi / (pi * z).sin()).ln() - ln_gamma(1.0 - z);
    }
    let z = z - 1.0;
    let mut a = C[0];
    let t = z + 7.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (z + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (z + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma P(a, t) (series for t < a + 1,
/// Lentz continued fraction for Q otherwise; Numerical Recipes §6.2).
pub fn gamma_p(a: f64, t: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    let lnpre = a * t.ln() - t - ln_gamma(a);
    if t < a + 1.0 {
        let (mut ap, mut sum, mut del) = (a, 1.0 / a, 1.0 / a);
        for _ in 0..10_000 {
            ap += 1.0;
            del *= t / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum * lnpre.exp()).min(1.0)
    } else {
        1.0 - gamma_q_cf(a, t, lnpre)
    }
}

fn gamma_q_cf(a: f64, t: f64, lnpre: f64) -> f64 {
    let tiny = 1e-300;
    let mut b = t + 1.0 - a;
    let mut c = 1.0 / tiny;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..10_000 {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < tiny {
            d = tiny;
        }
        c = b + an / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (lnpre.exp() * h).clamp(0.0, 1.0)
}

/// Upper regularised incomplete gamma Q(a, t) = 1 − P(a, t), accurate in the tail.
pub fn gamma_q(a: f64, t: f64) -> f64 {
    if t <= 0.0 {
        return 1.0;
    }
    if t < a + 1.0 {
        1.0 - gamma_p(a, t)
    } else {
        gamma_q_cf(a, t, a * t.ln() - t - ln_gamma(a))
    }
}

/// t with P(a, t) = q (bisection; q in (0, 1)).
fn gamma_p_quantile(a: f64, q: f64) -> f64 {
    bisect(|t| gamma_p(a, t) - q, 0.0, a + 50.0 * a.sqrt() + 100.0)
}

/// t with Q(a, t) = q.
fn gamma_q_quantile(a: f64, q: f64) -> f64 {
    bisect(|t| q - gamma_q(a, t), 0.0, a + 50.0 * a.sqrt() + 100.0)
}

/// Root of an increasing function on [lo, hi].
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_known_values() {
        assert!((ln_gamma(1.0)).abs() < 1e-14);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        assert!((ln_gamma(7.5) - 1_871.254_305_797_788_f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn incomplete_gamma() {
        // P(1, t) = 1 − e^(−t); P(3, t) = 1 − e^(−t)(1 + t + t²/2)
        for t in [0.1, 1.0, 3.0, 10.0, 30.0] {
            assert!((gamma_p(1.0, t) - (1.0 - (-t).exp())).abs() < 1e-14);
            let q3 = (-t).exp() * (1.0 + t + t * t / 2.0);
            assert!((gamma_q(3.0, t) - q3).abs() < 1e-14 * q3.max(1e-300) + 1e-300);
        }
    }

    #[test]
    fn normalised_with_paper_effective_radius() {
        let d = Dsd::default();
        let (g, rn) = d.shape();
        assert_eq!((g, rn), (2.0, 1.5));
        // ∫ N dr = N0 and r_e = ⟨r³⟩/⟨r²⟩ by direct quadrature.
        let (mut n, mut m2, mut m3) = (0.0, 0.0, 0.0);
        let h = 1e-3;
        for i in 0..200_000 {
            let r = (i as f64 + 0.5) * h;
            let v = d.density(r) * h;
            n += v;
            m2 += v * r * r;
            m3 += v * r * r * r;
        }
        assert!((n / 4e8 - 1.0).abs() < 1e-7, "{n}");
        assert!((m3 / m2 - 6.0).abs() < 1e-7);
        assert!((d.moment_um(2.0) - m2 / n).abs() < 1e-7 * m2 / n);
        // eq. 4: κ = N0 π r_e² = 4e8 · π · (6e-6)² m⁻¹
        assert!((d.extinction_eq4_per_m() - 4e8 * std::f64::consts::PI * 36e-12).abs() < 1e-15);
    }

    #[test]
    fn c1_is_r6_exp() {
        let d = Dsd::cloud_c1();
        let r = |r: f64| r.powi(6) * (-1.5 * r).exp();
        let ratio = d.density(2.0) / d.density(5.0);
        assert!((ratio - r(2.0) / r(5.0)).abs() < 1e-12 * ratio);
        assert!((d.effective_radius_um() - 6.0).abs() < 1e-12);
        let (lo, hi) = d.radius_range_um(1e-9);
        assert!(lo > 0.0 && lo < 1.5 && hi > 15.0 && hi < 40.0, "{lo} {hi}");
    }

    #[test]
    fn rejects_bad_parameters() {
        let bad = Dsd::ModifiedGamma {
            re_um: -1.0,
            gamma: 2.0,
            n0_per_m3: 1.0,
        };
        assert!(bad.validate().unwrap_err().to_string().contains("--re-um"));
        let bad = Dsd::ModifiedGamma {
            re_um: 6.0,
            gamma: 0.0,
            n0_per_m3: 1.0,
        };
        assert!(bad.validate().unwrap_err().to_string().contains("--gamma"));
        assert!(Dsd::CloudC1 {
            n0_per_m3: f64::NAN
        }
        .validate()
        .is_err());
    }
}
