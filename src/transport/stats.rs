#![allow(clippy::needless_range_loop)] // small fixed-size index arithmetic reads clearer with indices
//! Per-path moment accumulation and the estimators built from it.
//!
//! Each path i contributes a vector y_i = (w, w·e_x, w·e_z, w·|e|²): its total
//! next-event weight and the weight times its entry point e on the lit face.
//! From Σy and Σ y yᵀ over n independent paths:
//! * T = Σw / n, with the sample standard error;
//! * c = Σ(w e) / Σw and σ² = Σ(w|e|²)/Σw − |c|² (ratio estimators), whose
//!   standard errors come from the delta method (first-order linearisation:
//!   se² = Var(αᵀy)/n with α the gradient). Ratio estimators carry an O(1/n)
//!   bias, far below their O(1/√n) standard error at our sample counts.

/// Accumulated moments of the per-path vectors y = (w, w e_x, w e_z, w |e|²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    /// Σ y.
    pub s: [f64; 4],
    /// Σ y yᵀ, upper triangle row by row: (00,01,02,03,11,12,13,22,23,33).
    pub q: [f64; 10],
}

const IDX: [[usize; 4]; 4] = [[0, 1, 2, 3], [1, 4, 5, 6], [2, 5, 7, 8], [3, 6, 8, 9]];

impl Moments {
    /// Adds one path's vector.
    #[inline]
    pub fn add(&mut self, y: &[f64; 4]) {
        if y[0] == 0.0 && y[1] == 0.0 && y[2] == 0.0 && y[3] == 0.0 {
            return;
        }
        for i in 0..4 {
            self.s[i] += y[i];
        }
        let mut k = 0;
        for i in 0..4 {
            for j in i..4 {
                self.q[k] += y[i] * y[j];
                k += 1;
            }
        }
    }

    /// Adds another accumulator (fixed order keeps results bit-identical).
    pub fn merge(&mut self, o: &Moments) {
        for i in 0..4 {
            self.s[i] += o.s[i];
        }
        for i in 0..10 {
            self.q[i] += o.q[i];
        }
    }

    fn quad(&self, a: &[f64; 4]) -> f64 {
        let mut v = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                v += a[i] * a[j] * self.q[IDX[i][j]];
            }
        }
        v
    }

    /// The estimates over `n` paths.
    pub fn estimate(&self, n: u64) -> GroupEstimate {
        let nf = n.max(1) as f64;
        let t = self.s[0] / nf;
        let var_t = (self.q[0] / nf - t * t).max(0.0);
        let denom = (nf * (nf - 1.0)).max(1.0);
        let t_se = (var_t * nf / denom).sqrt();
        if self.s[0] <= 0.0 {
            return GroupEstimate {
                t,
                t_se,
                ..Default::default()
            };
        }
        let w = self.s[0];
        let cx = self.s[1] / w;
        let cz = self.s[2] / w;
        let m2 = self.s[3] / w;
        let s2 = (m2 - cx * cx - cz * cz).max(0.0);
        let sigma = s2.sqrt();
        // Σ z_i² for z = αᵀy with E z = 0; se = sqrt(Σz²/(n(n−1))) / T.
        let se_of = |a: [f64; 4], scale: f64| {
            if scale <= 0.0 {
                return 0.0;
            }
            (self.quad(&a).max(0.0) / denom).sqrt() / (t * scale)
        };
        let cx_se = se_of([-cx, 1.0, 0.0, 0.0], 1.0);
        let cz_se = se_of([-cz, 0.0, 1.0, 0.0], 1.0);
        let sigma_se = se_of(
            [-m2 + 2.0 * (cx * cx + cz * cz), -2.0 * cx, -2.0 * cz, 1.0],
            2.0 * sigma,
        );
        GroupEstimate {
            t,
            t_se,
            cx,
            cx_se,
            cz,
            cz_se,
            sigma,
            sigma_se,
        }
    }
}

/// One group's estimates with standard errors (lengths in the unit the
/// entry points were recorded in).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GroupEstimate {
    /// Transport T (radiance per unit perpendicular sun irradiance, sr⁻¹).
    pub t: f64,
    /// Standard error of T.
    pub t_se: f64,
    /// T-weighted mean entry point, across the sun's azimuth.
    pub cx: f64,
    /// Standard error of c_x.
    pub cx_se: f64,
    /// T-weighted mean entry point, along the sun's azimuth.
    pub cz: f64,
    /// Standard error of c_z.
    pub cz_se: f64,
    /// T-weighted RMS distance of the entry points from c.
    pub sigma: f64,
    /// Standard error of σ.
    pub sigma_se: f64,
}

/// Why a simulation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The 95 % confidence interval reached the target relative half-width.
    Converged,
    /// The sample budget was spent first.
    Budget,
}

impl StopReason {
    /// `"ci"` or `"budget"`, as printed in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::Converged => "ci",
            StopReason::Budget => "budget",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn delta_method_matches_replicate_spread() {
        // Synthetic paths: w ~ Exp(1), e_x ~ N(2, 1) → c_x = 2 (weights independent of e).
        let est = |seed: u64| {
            let mut m = Moments::default();
            let mut r = Rng::new(seed);
            let n = 2000;
            for _ in 0..n {
                let w = -r.f64_open0().ln();
                let ex = 2.0 + (r.f64() - 0.5) * 12f64.sqrt();
                let ez = (r.f64() - 0.5) * 12f64.sqrt() * 0.5;
                m.add(&[w, w * ex, w * ez, w * (ex * ex + ez * ez)]);
            }
            m.estimate(n)
        };
        let reps: Vec<GroupEstimate> = (0..200).map(est).collect();
        let spread = |f: &dyn Fn(&GroupEstimate) -> f64| {
            let m = reps.iter().map(f).sum::<f64>() / reps.len() as f64;
            (reps.iter().map(|e| (f(e) - m).powi(2)).sum::<f64>() / (reps.len() - 1) as f64).sqrt()
        };
        let mean_se =
            |f: &dyn Fn(&GroupEstimate) -> f64| reps.iter().map(f).sum::<f64>() / reps.len() as f64;
        for (name, sp, se) in [
            ("T", spread(&|e| e.t), mean_se(&|e| e.t_se)),
            ("cx", spread(&|e| e.cx), mean_se(&|e| e.cx_se)),
            ("cz", spread(&|e| e.cz), mean_se(&|e| e.cz_se)),
            ("sigma", spread(&|e| e.sigma), mean_se(&|e| e.sigma_se)),
        ] {
            // 200 replicates: the spread itself is known to ±5 %·√2
            assert!(
                (sp / se - 1.0).abs() < 0.2,
                "{name}: spread {sp} vs se {se}"
            );
        }
        let c = reps.iter().map(|e| e.cx).sum::<f64>() / 200.0;
        assert!((c - 2.0).abs() < 0.01, "{c}");
        // σ² = Var(e_x) + Var(e_z) = 1 + 0.25
        let s = reps.iter().map(|e| e.sigma).sum::<f64>() / 200.0;
        assert!((s - 1.25f64.sqrt()).abs() < 0.01, "{s}");
    }
}
