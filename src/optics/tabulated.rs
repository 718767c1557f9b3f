//! A tabulated phase function: **piecewise linear in μ = cos θ** between
//! nodes, normalised exactly, with an exact inverse-CDF sampler.
//!
//! Why piecewise linear in μ: the integral, the CDF and its inverse of a
//! linear segment are closed-form (the inverse is a quadratic root), so the
//! density that [`PhaseFunction::sample_cos`] draws is *exactly*
//! 2π·[`PhaseFunction::eval`] (pdf == value, no table-vs-sampler mismatch), and
//! normalisation ∫ p dΩ = 1 holds to rounding. The nodes come from an angular
//! grid fine in θ near 0° (0.01°) and near 180° (glory), so linear-in-μ
//! interpolation resolves the forward peak.
//!
//! Convention: μ = cos θ = 1 is forward scattering; p in sr⁻¹.

use super::phase_fn::PhaseFunction;
use crate::{Error, Result};
use std::f64::consts::PI;

const TWO_PI: f64 = 2.0 * PI;

/// A rotationally symmetric phase function tabulated at nodes μ_0 = −1 < … < μ_K = 1,
/// linear in μ between nodes, with ∫ p dΩ = 1.
#[derive(Clone, Debug, PartialEq)]
pub struct TabulatedPhase {
    mu: Vec<f64>,
    p: Vec<f64>,
    /// cdf[i] = 2π ∫_{−1}^{μ_i} p dμ; cdf[0] = 0, cdf[K] = 1.
    cdf: Vec<f64>,
    g: f64,
    raw_integral: f64,
    /// guide_mu[b] = partition_point(μ_i ≤ −1 + 2b/M): narrows the segment search.
    guide_mu: Vec<u32>,
    /// guide_cdf[b] = partition_point(cdf_i ≤ b/M).
    guide_cdf: Vec<u32>,
}

/// Number of guide buckets (a power of two, so u·M and b/M are exact).
const GUIDE: usize = 4096;

/// Exact 2π ∫ over one linear segment.
fn seg_mass(h: f64, p0: f64, p1: f64) -> f64 {
    TWO_PI * 0.5 * h * (p0 + p1)
}

/// The segment-search guides of nodes `mu` and CDF `cdf`:
/// `guide_mu[b] = partition_point(μ_i ≤ −1 + 2b/M)`, `guide_cdf[b] =
/// partition_point(cdf_i ≤ b/M)`, b = 0 … M.
fn guides(mu: &[f64], cdf: &[f64]) -> (Vec<u32>, Vec<u32>) {
    let guide_mu = (0..=GUIDE)
        .map(|b| {
            let m = -1.0 + 2.0 * (b as f64 / GUIDE as f64);
            mu.partition_point(|&x| x <= m) as u32
        })
        .collect();
    let guide_cdf = (0..=GUIDE)
        .map(|b| {
            let u = b as f64 / GUIDE as f64;
            cdf.partition_point(|&c| c <= u) as u32
        })
        .collect();
    (guide_mu, guide_cdf)
}

impl TabulatedPhase {
    /// Builds from values at nodes μ (any order, each in [−1, 1], no
    /// duplicates; −1 and 1 must be present). Values must be finite and ≥ 0
    /// with a positive integral. The table is rescaled so ∫ p dΩ = 1; the
    /// integral before rescaling is kept ([`raw_integral`](Self::raw_integral)).
    pub fn from_mu(mu: &[f64], p: &[f64]) -> Result<Self> {
        if mu.len() != p.len() || mu.len() < 2 {
            return Err(Error::arg(
                "phase table",
                format!(
                    "needs ≥ 2 nodes and as many values ({} nodes, {} values)",
                    mu.len(),
                    p.len()
                ),
                "pass one value per node",
            ));
        }
        let mut idx: Vec<usize> = (0..mu.len()).collect();
        idx.sort_by(|&a, &b| mu[a].total_cmp(&mu[b]));
        let mu_s: Vec<f64> = idx.iter().map(|&i| mu[i]).collect();
        let p_s: Vec<f64> = idx.iter().map(|&i| p[i]).collect();
        if mu_s.iter().any(|m| !m.is_finite()) || mu_s[0] != -1.0 || mu_s[mu_s.len() - 1] != 1.0 {
            return Err(Error::arg(
                "phase table nodes",
                "must be finite cos θ values spanning exactly [−1, 1]",
                "include θ = 0 and θ = 180°",
            ));
        }
        if mu_s.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::arg(
                "phase table nodes",
                "duplicate cos θ node",
                "remove repeated angles",
            ));
        }
        if p_s.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(Error::arg(
                "phase table values",
                "must be finite and ≥ 0",
                "",
            ));
        }
        let total: f64 = mu_s
            .windows(2)
            .zip(p_s.windows(2))
            .map(|(m, v)| seg_mass(m[1] - m[0], v[0], v[1]))
            .sum();
        if !(total > 0.0 && total.is_finite()) {
            return Err(Error::arg(
                "phase table values",
                "integral is zero or not finite",
                "",
            ));
        }
        let p_n: Vec<f64> = p_s.iter().map(|v| v / total).collect();
        let mut cdf = Vec::with_capacity(p_n.len());
        cdf.push(0.0);
        let mut acc = 0.0;
        let mut gm = 0.0;
        for (m, v) in mu_s.windows(2).zip(p_n.windows(2)) {
            let h = m[1] - m[0];
            acc += seg_mass(h, v[0], v[1]);
            cdf.push(acc);
            // ∫ μ p dμ of a linear segment, exact.
            gm += TWO_PI * h * (v[0] * (2.0 * m[0] + m[1]) + v[1] * (m[0] + 2.0 * m[1])) / 6.0;
        }
        // acc is 1 up to rounding; make the last entry exactly 1 so u < 1 always lands.
        let last = cdf.len() - 1;
        cdf[last] = 1.0;
        let (guide_mu, guide_cdf) = guides(&mu_s, &cdf);
        Ok(TabulatedPhase {
            mu: mu_s,
            p: p_n,
            cdf,
            g: gm / acc,
            raw_integral: total,
            guide_mu,
            guide_cdf,
        })
    }

    /// The table's whole state but the guides, which are a function of it:
    /// `(nodes μ, normalised values, CDF at the nodes, g, raw integral)`.
    /// [`TabulatedPhase::from_parts`] rebuilds the same table bit for bit, so
    /// a file holding these is as good as recomputing the phase function.
    pub fn parts(&self) -> (&[f64], &[f64], &[f64], f64, f64) {
        (&self.mu, &self.p, &self.cdf, self.g, self.raw_integral)
    }

    /// The table of [`TabulatedPhase::parts`]: the guides recomputed as
    /// [`TabulatedPhase::from_mu`] computes them. The parts are checked
    /// (as many values and CDF entries as nodes, at least 2; nodes strictly
    /// ascending from −1 to 1; values finite and ≥ 0; the CDF from 0 to 1,
    /// non-decreasing; g and the raw integral finite, the integral > 0);
    /// the error says which check failed.
    pub fn from_parts(
        mu: Vec<f64>,
        p: Vec<f64>,
        cdf: Vec<f64>,
        g: f64,
        raw_integral: f64,
    ) -> std::result::Result<Self, String> {
        let n = mu.len();
        if n < 2 || p.len() != n || cdf.len() != n {
            return Err(format!(
                "{n} nodes, {} values and {} CDF entries (need as many, at least 2)",
                p.len(),
                cdf.len()
            ));
        }
        if mu[0] != -1.0
            || mu[n - 1] != 1.0
            || mu.iter().any(|m| !m.is_finite())
            || mu.windows(2).any(|w| w[1] <= w[0])
        {
            return Err("the nodes are not strictly ascending from -1 to 1".into());
        }
        if p.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err("a value is negative or not finite".into());
        }
        if cdf[0] != 0.0
            || cdf[n - 1] != 1.0
            || cdf.iter().any(|c| !c.is_finite())
            || cdf.windows(2).any(|w| w[1] < w[0])
        {
            return Err("the CDF does not rise from 0 to 1".into());
        }
        if !(g.is_finite() && raw_integral.is_finite() && raw_integral > 0.0) {
            return Err(format!("g = {g}, raw integral = {raw_integral}"));
        }
        let (guide_mu, guide_cdf) = guides(&mu, &cdf);
        Ok(TabulatedPhase {
            mu,
            p,
            cdf,
            g,
            raw_integral,
            guide_mu,
            guide_cdf,
        })
    }

    /// Builds from values at scattering angles `theta_rad` (θ = 0 forward;
    /// 0 and π must be present). See [`from_mu`](Self::from_mu).
    pub fn from_theta(theta_rad: &[f64], p: &[f64]) -> Result<Self> {
        let mu: Vec<f64> = theta_rad.iter().map(|&t| theta_to_mu(t)).collect();
        Self::from_mu(&mu, p)
    }

    /// Node cosines, ascending (−1 first, +1 last).
    pub fn mu(&self) -> &[f64] {
        &self.mu
    }
    /// Normalised values at the nodes, sr⁻¹.
    pub fn values(&self) -> &[f64] {
        &self.p
    }
    /// Node angles θ in radians, descending in μ order reversed: θ ascending from 0 to π.
    pub fn theta_nodes(&self) -> Vec<f64> {
        self.mu
            .iter()
            .rev()
            .map(|m| m.clamp(-1.0, 1.0).acos())
            .collect()
    }
    /// Values at [`theta_nodes`](Self::theta_nodes), θ ascending.
    pub fn values_by_theta(&self) -> Vec<f64> {
        self.p.iter().rev().copied().collect()
    }
    /// 2π ∫ p dμ of the data passed to the constructor, before rescaling to 1
    /// (a check of the angular grid when the data were already normalised).
    pub fn raw_integral(&self) -> f64 {
        self.raw_integral
    }
    /// p at scattering angle θ (radians).
    pub fn eval_theta(&self, theta_rad: f64) -> f64 {
        self.eval(theta_to_mu(theta_rad))
    }

    fn segment(&self, mu: f64) -> usize {
        // index i with mu[i] ≤ μ ≤ mu[i+1]: the global partition point, found
        // in the guide's bucket widened by one on each side (the bucket index
        // of μ can be off by one through the rounding of μ + 1).
        let b = ((mu + 1.0) * (GUIDE as f64 / 2.0)) as usize; // NaN → 0
        let lo = self.guide_mu[b.saturating_sub(1).min(GUIDE)] as usize;
        let hi = self.guide_mu[(b + 2).min(GUIDE)] as usize;
        let i = lo + self.mu[lo..hi].partition_point(|&m| m <= mu);
        i.clamp(1, self.mu.len() - 1) - 1
    }

    fn cdf_segment(&self, u: f64) -> usize {
        // first segment i with cdf[i+1] > u (skips zero-mass segments); u·M
        // is exact (M a power of two), so u's bucket brackets the global
        // partition point exactly.
        let b = ((u * GUIDE as f64) as usize).min(GUIDE - 1);
        let (lo, hi) = (self.guide_cdf[b] as usize, self.guide_cdf[b + 1] as usize);
        let k = lo + self.cdf[lo..hi].partition_point(|&c| c <= u);
        k.clamp(1, self.mu.len() - 1) - 1
    }

    /// Cumulative 2π ∫_{−1}^{μ} p dμ' (0 at μ = −1, 1 at μ = 1).
    pub fn cdf(&self, mu: f64) -> f64 {
        let mu = mu.clamp(-1.0, 1.0);
        let i = self.segment(mu);
        let (m0, m1) = (self.mu[i], self.mu[i + 1]);
        let t = mu - m0;
        let slope = (self.p[i + 1] - self.p[i]) / (m1 - m0);
        (self.cdf[i] + TWO_PI * t * (self.p[i] + 0.5 * slope * t)).min(1.0)
    }

    /// Fraction of scattered energy within a cone of half-angle `theta_rad`
    /// around the forward direction: 2π ∫_{cos θ}^{1} p dμ.
    pub fn cone_fraction(&self, theta_rad: f64) -> f64 {
        1.0 - self.cdf(theta_to_mu(theta_rad))
    }

    /// Legendre moments χ_l = 2π ∫ p(μ) P_l(μ) dμ for l = 0..=l_max (χ_0 = 1,
    /// χ_1 = g). (2l+1)χ_l are the coefficients of the expansion
    /// 4π p(μ) = Σ (2l+1) χ_l P_l(μ). Five-point Gauss–Legendre on every linear segment.
    pub fn legendre_moments(&self, l_max: usize) -> Vec<f64> {
        const GX: [f64; 5] = [
            -0.906_179_845_938_664,
            -0.538_469_310_105_683,
            0.0,
            0.538_469_310_105_683,
            0.906_179_845_938_664,
        ];
        const GW: [f64; 5] = [
            0.236_926_885_056_189,
            0.478_628_670_499_366,
            0.568_888_888_888_889,
            0.478_628_670_499_366,
            0.236_926_885_056_189,
        ];
        let mut out = vec![0.0; l_max + 1];
        let mut pl = vec![0.0; l_max + 1];
        for i in 0..self.mu.len() - 1 {
            let (m0, m1) = (self.mu[i], self.mu[i + 1]);
            let (h, c) = (0.5 * (m1 - m0), 0.5 * (m1 + m0));
            for k in 0..5 {
                let mu = c + h * GX[k];
                let v = self.p[i] + (self.p[i + 1] - self.p[i]) * (mu - m0) / (m1 - m0);
                let w = TWO_PI * h * GW[k] * v;
                pl[0] = 1.0;
                if l_max >= 1 {
                    pl[1] = mu;
                }
                for l in 2..=l_max {
                    pl[l] = ((2 * l - 1) as f64 * mu * pl[l - 1] - (l - 1) as f64 * pl[l - 2])
                        / l as f64;
                }
                for l in 0..=l_max {
                    out[l] += w * pl[l];
                }
            }
        }
        out
    }

    /// Lenoble's "modified Mie" truncation: inside the forward cone θ < θ_c the
    /// phase function is replaced by its value at the cone edge, p(θ_c)
    /// (a flat top, so p stays continuous), the removed fraction
    /// f = 2π ∫_{cos θ_c}^{1} [p(μ) − p(θ_c)] dμ is returned, and the result
    /// is divided by (1 − f) so it is normalised again. Outside the cone the
    /// truncated function is exactly p/(1 − f). The caller scales the
    /// scattering coefficient by (1 − f): the removed energy is treated as
    /// unscattered (it continues forward within θ_c of the beam).
    ///
    /// `theta_c_rad` must be in (0, π/2]. Returns (truncated phase, f).
    pub fn truncate(&self, theta_c_rad: f64) -> Result<(TabulatedPhase, f64)> {
        if !(theta_c_rad > 0.0 && theta_c_rad <= 0.5 * PI) {
            return Err(Error::arg(
                "--truncate-deg",
                format!(
                    "cone half-angle must be in (0, 90]°, got {}°",
                    theta_c_rad.to_degrees()
                ),
                "use 5 (the paper's value), or 0 for no truncation",
            ));
        }
        let mc = theta_to_mu(theta_c_rad);
        let pc = self.eval(mc);
        let f = self.cone_fraction(theta_c_rad) - TWO_PI * (1.0 - mc) * pc;
        let mut mu = self.mu.clone();
        let mut p = self.p.clone();
        if !mu.contains(&mc) {
            let i = mu.partition_point(|&m| m < mc);
            mu.insert(i, mc);
            p.insert(i, pc);
        }
        for (m, v) in mu.iter().zip(p.iter_mut()) {
            if *m > mc {
                *v = pc;
            }
        }
        let t = TabulatedPhase::from_mu(&mu, &p)?;
        Ok((t, f))
    }
}

/// cos θ, exact at θ = 0 and θ = π (so those nodes hit ±1 exactly).
pub fn theta_to_mu(theta: f64) -> f64 {
    if theta <= 0.0 {
        1.0
    } else if theta >= PI {
        -1.0
    } else {
        theta.cos()
    }
}

impl PhaseFunction for TabulatedPhase {
    /// Linear interpolation in μ between nodes (clamped to [−1, 1]).
    fn eval(&self, cos_theta: f64) -> f64 {
        let mu = cos_theta.clamp(-1.0, 1.0);
        let i = self.segment(mu);
        let (m0, m1) = (self.mu[i], self.mu[i + 1]);
        let t = (mu - m0) / (m1 - m0);
        self.p[i] + (self.p[i + 1] - self.p[i]) * t
    }

    /// Exact inverse CDF of the piecewise-linear density 2π p(μ): a binary
    /// search for the segment, then the stable root of the segment's
    /// quadratic CDF.
    fn sample_cos(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let i = self.cdf_segment(u);
        let (m0, m1) = (self.mu[i], self.mu[i + 1]);
        let h = m1 - m0;
        let (p0, p1) = (self.p[i], self.p[i + 1]);
        // Solve 2π h (p0 t + (p1 − p0) t²/2) = r for t in [0, 1].
        let r = ((u - self.cdf[i]) / (TWO_PI * h)).max(0.0);
        let a = 0.5 * (p1 - p0);
        let disc = (p0 * p0 + 4.0 * a * r).max(0.0);
        let den = p0 + disc.sqrt();
        let t = if den > 0.0 { 2.0 * r / den } else { 0.5 };
        (m0 + t.clamp(0.0, 1.0) * h).clamp(-1.0, 1.0)
    }

    /// g = 2π ∫ μ p dμ of the piecewise-linear function, exact.
    fn asymmetry(&self) -> f64 {
        self.g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::HenyeyGreenstein;

    fn hg_table(g: f64, n: usize) -> TabulatedPhase {
        let hg = HenyeyGreenstein::new(g).unwrap();
        let th: Vec<f64> = (0..=n)
            .map(|i| PI * (i as f64 / n as f64).powi(2))
            .collect();
        let p: Vec<f64> = th.iter().map(|&t| hg.eval(theta_to_mu(t))).collect();
        TabulatedPhase::from_theta(&th, &p).unwrap()
    }

    #[test]
    fn normalised_and_matches_hg() {
        let t = hg_table(0.8, 4000);
        let m = t.legendre_moments(3);
        assert!((m[0] - 1.0).abs() < 1e-12, "{}", m[0]);
        assert!((t.asymmetry() - 0.8).abs() < 1e-4, "{}", t.asymmetry());
        assert!((m[1] - t.asymmetry()).abs() < 1e-10);
        // HG moments are g^l
        assert!((m[2] - 0.64).abs() < 1e-3 && (m[3] - 0.512).abs() < 1e-3);
        assert!((t.raw_integral() - 1.0).abs() < 1e-4);
        assert!((t.cdf(1.0) - 1.0).abs() < 1e-15 && t.cdf(-1.0) == 0.0);
    }

    #[test]
    fn guided_search_equals_global_search() {
        let t = hg_table(0.95, 3000);
        let mut r = crate::rng::Rng::new(5);
        for i in 0..200_000 {
            let u = if i < 5000 { i as f64 / 5000.0 } else { r.f64() };
            let k = t.cdf.partition_point(|&c| c <= u).clamp(1, t.mu.len() - 1) - 1;
            assert_eq!(t.cdf_segment(u), k, "u = {u}");
            let m = if i % 2 == 0 {
                2.0 * u - 1.0
            } else {
                1.0 - 1e-7 * u
            };
            let g = t.mu.partition_point(|&x| x <= m).clamp(1, t.mu.len() - 1) - 1;
            assert_eq!(t.segment(m), g, "μ = {m}");
        }
        for m in [-1.0, 1.0, t.mu[17], t.mu[t.mu.len() - 2]] {
            let g = t.mu.partition_point(|&x| x <= m).clamp(1, t.mu.len() - 1) - 1;
            assert_eq!(t.segment(m), g);
        }
        assert!(t.eval(f64::NAN).is_nan() || t.eval(f64::NAN).is_finite());
        assert!(t.sample_cos(f64::NAN).is_finite());
    }

    #[test]
    fn sampler_inverts_the_cdf_exactly() {
        let t = hg_table(0.9, 500);
        for i in 0..=1000 {
            let u = i as f64 / 1000.0;
            let mu = t.sample_cos(u);
            assert!(
                (t.cdf(mu) - u).abs() < 1e-9,
                "u={u} mu={mu} cdf={}",
                t.cdf(mu)
            );
        }
    }

    #[test]
    fn truncation_keeps_shape_outside_and_normalisation() {
        let t = hg_table(0.85, 4000);
        let tc = 5f64.to_radians();
        let (tr, f) = t.truncate(tc).unwrap();
        assert!(f > 0.0 && f < 1.0);
        let m = tr.legendre_moments(0);
        assert!((m[0] - 1.0).abs() < 1e-12);
        for deg in [5.0, 10.0, 45.0, 90.0, 180.0] {
            let th = f64::to_radians(deg);
            let want = t.eval_theta(th) / (1.0 - f);
            assert!((tr.eval_theta(th) - want).abs() < 1e-9 * want, "{deg}°");
        }
        // flat top
        assert!((tr.eval(1.0) - tr.eval_theta(tc)).abs() < 1e-12 * tr.eval(1.0));
        assert!(t.truncate(0.0).is_err() && t.truncate(2.0).is_err());
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(TabulatedPhase::from_mu(&[-1.0, 0.5], &[1.0, 1.0]).is_err());
        assert!(TabulatedPhase::from_mu(&[-1.0, 1.0], &[1.0, -1.0]).is_err());
        assert!(TabulatedPhase::from_mu(&[-1.0, 1.0], &[0.0, 0.0]).is_err());
        assert!(TabulatedPhase::from_mu(&[-1.0, 0.0, 0.0, 1.0], &[1.0; 4]).is_err());
        let iso = TabulatedPhase::from_mu(&[-1.0, 1.0], &[3.0, 3.0]).unwrap();
        assert!((iso.eval(0.3) - 1.0 / (4.0 * PI)).abs() < 1e-15);
        assert!(iso.asymmetry().abs() < 1e-15);
    }
}
