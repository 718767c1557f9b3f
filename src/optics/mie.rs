//! Lorenz–Mie scattering by one homogeneous sphere, in f64.
//!
//! Conventions
//! - Size parameter x = 2πr/λ (r radius, λ wavelength in the medium).
//! - Refractive index **m = n − ik** with k ≥ 0 (absorption as a negative
//!   imaginary part, Wiscombe's MIEV0 convention). Bohren & Huffman's BHMIE
//!   uses m = n + ik; its S1, S2 (and a_n, b_n) are the complex conjugates of
//!   ours, its Q and g are identical.
//! - A real part of exactly 0 selects a *perfectly conducting* sphere
//!   (MIEV0's `PERFCT`): a_n = ψ'_n/ξ'_n, b_n = ψ_n/ξ_n, the m → ∞ limit.
//! - Angles: μ = cos θ, **μ = 1 is forward** scattering.
//!
//! Algorithm (Wiscombe 1979/1980, Bohren & Huffman 1983 §4.8):
//! - series length N = x + 4.05·x^(1/3) + 2 (Wiscombe's criterion);
//! - the logarithmic derivative D_n(mx) = ψ'_n(mx)/ψ_n(mx) by **downward
//!   recurrence** D_{n−1} = n/mx − 1/(D_n + n/mx), started at n = N with the
//!   exact value from Lentz's (1976) continued fraction. Downward recurrence
//!   is stable for every m and x (upward recurrence is not when Im(mx) is
//!   large), and the ratio form never overflows, so x up to 2·10⁴ and
//!   |m|x up to ~10⁵ are safe;
//! - the Riccati–Bessel functions ψ_n(x), χ_n(x) of the real argument by
//!   upward recurrence, which is stable for n ≤ N (ψ_n only starts to decay
//!   past n ≈ x, and the series stops a few x^(1/3) later);
//! - angular functions π_n, τ_n by their upward recurrences.
//!
//! Internally the coefficients are computed in the BHMIE convention (with
//! m* = n + ik) and conjugated once, so every formula below is the textbook one.

use super::complex::Complex;
use crate::{Error, Result};

/// Largest size parameter accepted. The solver is tested up to 2·10⁴; it
/// remains finite beyond, but the series length (and time) grows with x.
pub const MAX_SIZE_PARAMETER: f64 = 1.0e5;

/// Mie coefficients a_n, b_n (n = 1..=N) of one sphere, in the MIEV0
/// convention (m = n − ik). Index 0 of the vectors holds n = 1.
#[derive(Clone, Debug)]
pub struct MieCoefficients {
    /// Size parameter x.
    pub x: f64,
    /// a_1 … a_N (electric multipoles).
    pub a: Vec<Complex>,
    /// b_1 … b_N (magnetic multipoles).
    pub b: Vec<Complex>,
}

/// Efficiencies and asymmetry of one sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Efficiencies {
    /// Extinction efficiency Q_ext = C_ext / (π r²).
    pub qext: f64,
    /// Scattering efficiency Q_sca.
    pub qsca: f64,
    /// Backscattering efficiency Q_back = 4 |S1(180°)|² / x² (BHMIE definition).
    pub qback: f64,
    /// Asymmetry parameter g = ⟨cos θ⟩.
    pub g: f64,
}

/// Series length N = x + 4.05 x^(1/3) + 2 (Wiscombe 1980), at least 1.
pub fn series_length(x: f64) -> usize {
    ((x + 4.05 * x.cbrt() + 2.0) as usize).max(1)
}

/// Checks x and m; returns an `Error::arg` naming the bad one.
pub fn validate(x: f64, m: Complex) -> Result<()> {
    if !(x.is_finite() && x > 0.0) {
        return Err(Error::arg(
            "size parameter x",
            format!("must be a finite number > 0, got {x}"),
            "x = 2πr/λ, e.g. 10",
        ));
    }
    if x > MAX_SIZE_PARAMETER {
        return Err(Error::arg(
            "size parameter x",
            format!("must be ≤ {MAX_SIZE_PARAMETER:e}, got {x}"),
            "use geometric optics beyond this size",
        ));
    }
    if !m.is_finite() || m.re < 0.0 {
        return Err(Error::arg(
            "refractive index m",
            format!("must be finite with a real part ≥ 0, got {},{}", m.re, m.im),
            "e.g. 1.33,-1e-8 (m = n − ik); a real part of 0 means a perfect conductor",
        ));
    }
    if m.im > 0.0 {
        return Err(Error::arg(
            "refractive index m",
            format!(
                "imaginary part must be ≤ 0 (convention m = n − ik), got {}",
                m.im
            ),
            format!(
                "write absorption as a negative imaginary part: {},{}",
                m.re, -m.im
            ),
        ));
    }
    if m.re > 0.0 && (m.abs() * x) > 2.0e6 {
        return Err(Error::arg(
            "refractive index m",
            format!("|m|·x = {:e} is too large", m.abs() * x),
            "use |m|·x ≤ 2e6, or a real part of 0 for a perfect conductor",
        ));
    }
    Ok(())
}

/// D_N(z) = ψ'_N(z)/ψ_N(z) by Lentz's continued fraction
/// D_N = −N/z + [a_1, a_2, …], a_k = (−1)^(k+1) (2N + 2k − 1)/z.
fn log_derivative_cf(n: usize, z: Complex) -> Complex {
    let inv_z = z.inv();
    let nf = n as f64;
    let term = |k: usize| -> Complex {
        let s = if k % 2 == 1 { 1.0 } else { -1.0 };
        inv_z.scale(s * (2.0 * nf + 2.0 * k as f64 - 1.0))
    };
    let tiny = Complex::new(1e-300, 0.0);
    let nz = |c: Complex| if c.norm_sqr() == 0.0 { tiny } else { c };
    let mut f = nz(term(1));
    let mut c = f;
    let mut d = Complex::new(0.0, 0.0);
    // Converges in about |z| − N + 30 steps when |z| > N, in a few tens otherwise.
    let max_iter = 100_000 + 4 * (z.abs() as usize);
    for k in 2..max_iter {
        let b = term(k);
        d = nz(b + d).inv();
        c = nz(b + c.inv());
        let delta = c * d;
        f = f * delta;
        if (delta - Complex::new(1.0, 0.0)).abs() < 1e-16 {
            break;
        }
    }
    f - inv_z.scale(nf)
}

/// Computes a_n, b_n for size parameter `x` and index `m` (m = n − ik).
pub fn mie_coefficients(x: f64, m: Complex) -> Result<MieCoefficients> {
    validate(x, m)?;
    let n_max = series_length(x);
    // Riccati–Bessel functions of the real argument, upward: index n+1 holds n,
    // index 0 holds n = −1.
    let mut psi = vec![0.0f64; n_max + 2];
    let mut chi = vec![0.0f64; n_max + 2];
    let (s, c) = x.sin_cos();
    psi[0] = c;
    psi[1] = s;
    chi[0] = -s;
    chi[1] = c;
    for n in 1..=n_max {
        let f = (2 * n - 1) as f64 / x;
        psi[n + 1] = f * psi[n] - psi[n - 1];
        chi[n + 1] = f * chi[n] - chi[n - 1];
    }
    let xi = |n: usize| Complex::new(psi[n + 1], -chi[n + 1]); // BHMIE ξ_n = ψ_n − iχ_n
    let mut a = Vec::with_capacity(n_max);
    let mut b = Vec::with_capacity(n_max);
    if m.re == 0.0 {
        // Perfect conductor: the m → ∞ limit of the general formulas.
        for n in 1..=n_max {
            let nx = n as f64 / x;
            let an = Complex::new(nx * psi[n + 1] - psi[n], 0.0) / (xi(n).scale(nx) - xi(n - 1));
            let bn = Complex::new(psi[n + 1], 0.0) / xi(n);
            a.push(an.conj());
            b.push(bn.conj());
        }
    } else {
        let mb = m.conj(); // BHMIE convention m = n + ik
        let y = mb.scale(x);
        let mut d = vec![Complex::default(); n_max + 1];
        d[n_max] = log_derivative_cf(n_max, y);
        let inv_y = y.inv();
        for n in (1..=n_max).rev() {
            let ny = inv_y.scale(n as f64);
            d[n - 1] = ny - (d[n] + ny).inv();
        }
        for n in 1..=n_max {
            let nx = Complex::new(n as f64 / x, 0.0);
            let da = d[n] / mb + nx;
            let db = mb * d[n] + nx;
            let p = Complex::new(psi[n + 1], 0.0);
            let pm = Complex::new(psi[n], 0.0);
            let an = (da * p - pm) / (da * xi(n) - xi(n - 1));
            let bn = (db * p - pm) / (db * xi(n) - xi(n - 1));
            a.push(an.conj());
            b.push(bn.conj());
        }
    }
    if a.iter().chain(&b).any(|z| !z.is_finite()) {
        return Err(Error::arg(
            "Mie series",
            format!("non-finite coefficient for x = {x}, m = {},{}", m.re, m.im),
            "report this case; use a smaller x",
        ));
    }
    Ok(MieCoefficients { x, a, b })
}

impl MieCoefficients {
    /// Q_ext, Q_sca, Q_back and g from the series (Bohren & Huffman 4.61, 4.62, 4.74).
    pub fn efficiencies(&self) -> Efficiencies {
        let x2 = self.x * self.x;
        let n_max = self.a.len();
        let (mut ext, mut sca, mut gq) = (0.0, 0.0, 0.0);
        let mut back = Complex::default();
        for i in 0..n_max {
            let n = (i + 1) as f64;
            let (an, bn) = (self.a[i], self.b[i]);
            let w = 2.0 * n + 1.0;
            ext += w * (an.re + bn.re);
            sca += w * (an.norm_sqr() + bn.norm_sqr());
            let sign = if i % 2 == 0 { -1.0 } else { 1.0 }; // (−1)^n
            back = back + (an - bn).scale(w * sign);
            gq += w / (n * (n + 1.0)) * (an * bn.conj()).re;
            if i + 1 < n_max {
                let (a1, b1) = (self.a[i + 1], self.b[i + 1]);
                gq += n * (n + 2.0) / (n + 1.0) * ((an * a1.conj()).re + (bn * b1.conj()).re);
            }
        }
        let qsca = 2.0 * sca / x2;
        Efficiencies {
            qext: 2.0 * ext / x2,
            qsca,
            qback: back.norm_sqr() / x2,
            g: if qsca > 0.0 {
                4.0 * gq / x2 / qsca
            } else {
                0.0
            },
        }
    }

    /// Amplitude functions (S1, S2) at μ = cos θ (μ = 1 forward), MIEV0 convention.
    pub fn amplitudes(&self, mu: f64) -> (Complex, Complex) {
        let mu = mu.clamp(-1.0, 1.0);
        let (mut s1, mut s2) = (Complex::default(), Complex::default());
        let (mut pi_prev, mut pi) = (0.0f64, 1.0f64);
        for i in 0..self.a.len() {
            let n = (i + 1) as f64;
            let tau = n * mu * pi - (n + 1.0) * pi_prev;
            let c = (2.0 * n + 1.0) / (n * (n + 1.0));
            let (an, bn) = (self.a[i].scale(c), self.b[i].scale(c));
            s1 = s1 + an.scale(pi) + bn.scale(tau);
            s2 = s2 + an.scale(tau) + bn.scale(pi);
            let next = ((2.0 * n + 1.0) * mu * pi - (n + 1.0) * pi_prev) / n;
            pi_prev = pi;
            pi = next;
        }
        (s1, s2)
    }
}

/// Everything `cloudref optics mie` reports for one sphere.
#[derive(Clone, Debug)]
pub struct SphereScattering {
    /// Q_ext, Q_sca, Q_back, g.
    pub eff: Efficiencies,
    /// S1 at each requested angle (MIEV0 convention).
    pub s1: Vec<Complex>,
    /// S2 at each requested angle.
    pub s2: Vec<Complex>,
    /// Phase function p(θ) = (|S1|² + |S2|²) / (2π x² Q_sca) in sr⁻¹ (∫ p dΩ = 1).
    pub phase: Vec<f64>,
}

/// Solves one sphere and evaluates S1, S2 and p at the scattering angles
/// `angles_rad` (θ = 0 forward).
pub fn sphere(x: f64, m: Complex, angles_rad: &[f64]) -> Result<SphereScattering> {
    let coef = mie_coefficients(x, m)?;
    let eff = coef.efficiencies();
    let mut out = SphereScattering {
        eff,
        s1: Vec::with_capacity(angles_rad.len()),
        s2: Vec::with_capacity(angles_rad.len()),
        phase: Vec::with_capacity(angles_rad.len()),
    };
    let norm = 2.0 * std::f64::consts::PI * x * x * eff.qsca;
    for &t in angles_rad {
        let (s1, s2) = coef.amplitudes(t.cos());
        out.phase.push(if norm > 0.0 {
            (s1.norm_sqr() + s2.norm_sqr()) / norm
        } else {
            0.0
        });
        out.s1.push(s1);
        out.s2.push(s2);
    }
    Ok(out)
}
