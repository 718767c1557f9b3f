//! Polydisperse (size-distribution-averaged) Mie optics of a cloud.
//!
//! For a DSD N(r) and a wavelength λ (k = 2π/λ):
//!
//! - C_ext = ∫ N(r) π r² Q_ext(kr) dr, C_sca likewise (m⁻¹ after unit conversion);
//! - p(θ) = ∫ N(r) [|S1|² + |S2|²](kr, θ) dr / (2 k² C_sca), so ∫ p dΩ = 1;
//! - g = ∫ N π r² Q_sca g dr / C_sca (exact, from the Mie series).
//!
//! The r-integral is a trapezoid rule on nodes that are uniform in the
//! size parameter (step `dx`) where the area-weighted DSD is large, and
//! coarser in its tails (step growing as the square root of the weight ratio,
//! capped at 8·dx): the Mie ripple has periods of order 1 in x, so dx = 0.1
//! samples each oscillation ~10 times where it matters, while the far tail,
//! which costs the most terms per radius, carries almost no weight. The
//! convergence in dx is tested (`tests/optics_poly.rs`).
//!
//! The angular grid is fine near 0° (0.01° steps to 1°) for the forward
//! diffraction peak, and near 180° (0.02° from 177°) for the glory.
//!
//! Determinism: radii are processed in fixed chunks in parallel (rayon) and
//! the partial sums are combined in chunk order, so the result is the same
//! bits for any thread count.

use super::complex::Complex;
use super::dsd::Dsd;
use super::mie::{mie_coefficients, series_length};
use super::phase_fn::PhaseFunction;
use super::tabulated::{theta_to_mu, TabulatedPhase};
use super::water::water_index;
use crate::{Error, Result};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Numerical settings of the polydisperse integration.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Size-parameter step of the r-quadrature where the DSD weight is large.
    pub dx: f64,
    /// Fraction of the DSD weight left out at each end of the radius range.
    pub tail: f64,
    /// Angular grid as (end angle in degrees, step in degrees) segments from 0°;
    /// the last must end at 180.
    pub grid_deg: Vec<(f64, f64)>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            dx: 0.05,
            tail: 1e-7,
            grid_deg: default_grid_deg(),
        }
    }
}

/// The default angular grid: 0.01° to 1°, 0.02° to 3°, 0.05° to 10°, 0.1° to
/// 30°, 0.25° to 170°, 0.1° to 177°, 0.02° to 180° (1 321 nodes).
pub fn default_grid_deg() -> Vec<(f64, f64)> {
    vec![
        (1.0, 0.01),
        (3.0, 0.02),
        (10.0, 0.05),
        (30.0, 0.1),
        (170.0, 0.25),
        (177.0, 0.1),
        (180.0, 0.02),
    ]
}

impl Settings {
    /// Node angles in degrees, ascending from 0 to 180, with `extra` angles
    /// (e.g. the truncation cone) inserted.
    pub fn angles_deg(&self, extra: &[f64]) -> Result<Vec<f64>> {
        let bad = |m: String| Error::arg("optics angular grid", m, "use Settings::default()");
        let mut out = vec![0.0];
        let mut start = 0.0;
        for &(end, step) in &self.grid_deg {
            if !(end > start && end <= 180.0 && step > 0.0 && step.is_finite()) {
                return Err(bad(format!("bad segment ({end}, {step}) after {start}°")));
            }
            let n = ((end - start) / step).round().max(1.0) as usize;
            if n > 1_000_000 {
                return Err(bad("more than 10⁶ angles in one segment".into()));
            }
            for i in 1..=n {
                out.push(start + (end - start) * i as f64 / n as f64);
            }
            start = end;
        }
        if start != 180.0 {
            return Err(bad(format!("grid ends at {start}°, must end at 180°")));
        }
        out.extend(extra.iter().copied().filter(|a| *a > 0.0 && *a < 180.0));
        out.sort_by(f64::total_cmp);
        out.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        Ok(out)
    }

    fn validate(&self) -> Result<()> {
        if !(self.dx > 0.0 && self.dx <= 10.0) {
            return Err(Error::arg(
                "Settings.dx",
                format!("must be in (0, 10], got {}", self.dx),
                "use 0.1",
            ));
        }
        if !(self.tail > 0.0 && self.tail < 0.01) {
            return Err(Error::arg(
                "Settings.tail",
                format!("must be in (0, 0.01), got {}", self.tail),
                "use 1e-7",
            ));
        }
        Ok(())
    }
}

/// Optical properties of a cloud at one wavelength.
#[derive(Clone, Debug)]
pub struct PolyOptics {
    /// Wavelength in nm.
    pub wavelength_nm: f64,
    /// Refractive index used (m = n − ik).
    pub m: Complex,
    /// The phase function: full Mie, or truncated when `truncate_deg` > 0.
    pub phase: TabulatedPhase,
    /// Full (untruncated) Mie phase function (same as `phase` when not truncated).
    pub phase_full: TabulatedPhase,
    /// Asymmetry of `phase` (exact for its piecewise-linear table).
    pub g: f64,
    /// Asymmetry of the full Mie phase from the Mie series (no angular grid).
    pub g_mie: f64,
    /// Truncation cone half-angle in degrees (0: none).
    pub truncate_deg: f64,
    /// Fraction of scattered energy within the cone (within 5° when `truncate_deg` = 0),
    /// of the full phase function.
    pub forward_fraction: f64,
    /// Fraction f removed by the truncation (0 when not truncated); see
    /// [`TabulatedPhase::truncate`].
    pub truncated_fraction: f64,
    /// Extinction to use with `phase`: N0⟨C_ext⟩ − f·N0⟨C_sca⟩ in m⁻¹
    /// (= N0⟨C_ext⟩(1 − ω f); equals N0⟨C_ext⟩ when not truncated).
    pub extinction_per_m: f64,
    /// Exact Mie extinction N0⟨C_ext⟩ in m⁻¹ (no truncation).
    pub extinction_mie_per_m: f64,
    /// Exact Mie scattering coefficient N0⟨C_sca⟩ in m⁻¹.
    pub scattering_mie_per_m: f64,
    /// The paper's eq. 4, κ = N0 π r_e², in m⁻¹ (wavelength independent).
    pub extinction_eq4_per_m: f64,
    /// Single-scattering albedo of `phase` with `extinction_per_m`:
    /// ω(1 − f)/(1 − ω f).
    pub albedo: f64,
    /// 2π ∫ p dμ of the computed (un-rescaled) table: how well the angular
    /// grid integrates the Mie intensities (1 for a perfect grid).
    pub grid_integral: f64,
    /// Number of radii in the quadrature.
    pub n_radii: usize,
}

/// Radius nodes (µm) and trapezoid weights N(r)·dr (m⁻³) for wavenumber `k` (µm⁻¹).
pub fn radius_nodes(dsd: &Dsd, k_per_um: f64, settings: &Settings) -> Vec<(f64, f64)> {
    let (g, rn) = dsd.shape();
    let (lo, hi) = dsd.radius_range_um(settings.tail);
    // area weight in t = r/r_n: t^(γ+1) e^(−t), maximal at t = γ + 1
    let lw = |t: f64| (g + 1.0) * t.ln() - t;
    let lw_max = lw(g + 1.0);
    let dr0 = settings.dx / k_per_um;
    let mut r = vec![lo];
    let mut cur = lo;
    while cur < hi {
        let ratio = ((lw_max - lw(cur / rn)) * 0.5).exp();
        let step = dr0 * ratio.clamp(1.0, 8.0);
        cur = (cur + step).min(hi);
        r.push(cur);
    }
    let n = r.len();
    (0..n)
        .map(|i| {
            let left = if i > 0 { r[i] - r[i - 1] } else { 0.0 };
            let right = if i + 1 < n { r[i + 1] - r[i] } else { 0.0 };
            (r[i], dsd.density(r[i]) * 0.5 * (left + right))
        })
        .collect()
}

/// Σ over n of |S1|² + |S2|² at one angle, with the coefficients pre-scaled by
/// (2n+1)/(n(n+1)); four independent lanes so the loop vectorises, summed in a
/// fixed order.
#[inline]
fn intensity(ar: &[f64], ai: &[f64], br: &[f64], bi: &[f64], pi: &[f64], tau: &[f64]) -> f64 {
    const L: usize = 4;
    let n = ar.len();
    let (pi, tau, ai, br, bi) = (&pi[..n], &tau[..n], &ai[..n], &br[..n], &bi[..n]);
    let mut s1r = [0.0; L];
    let mut s1i = [0.0; L];
    let mut s2r = [0.0; L];
    let mut s2i = [0.0; L];
    let body = n / L * L;
    for (((((a_r, a_i), b_r), b_i), p), t) in ar[..body]
        .chunks_exact(L)
        .zip(ai[..body].chunks_exact(L))
        .zip(br[..body].chunks_exact(L))
        .zip(bi[..body].chunks_exact(L))
        .zip(pi[..body].chunks_exact(L))
        .zip(tau[..body].chunks_exact(L))
    {
        for l in 0..L {
            s1r[l] += a_r[l] * p[l] + b_r[l] * t[l];
            s1i[l] += a_i[l] * p[l] + b_i[l] * t[l];
            s2r[l] += a_r[l] * t[l] + b_r[l] * p[l];
            s2i[l] += a_i[l] * t[l] + b_i[l] * p[l];
        }
    }
    let (mut r1, mut i1, mut r2, mut i2) = (0.0, 0.0, 0.0, 0.0);
    for l in 0..L {
        r1 += s1r[l];
        i1 += s1i[l];
        r2 += s2r[l];
        i2 += s2i[l];
    }
    for j in body..n {
        r1 += ar[j] * pi[j] + br[j] * tau[j];
        i1 += ai[j] * pi[j] + bi[j] * tau[j];
        r2 += ar[j] * tau[j] + br[j] * pi[j];
        i2 += ai[j] * tau[j] + bi[j] * pi[j];
    }
    r1 * r1 + i1 * i1 + r2 * r2 + i2 * i2
}

/// The raw DSD integrals for one wavelength.
struct Sums {
    intensity: Vec<f64>,
    cext: f64,
    csca: f64,
    gcsca: f64,
}

fn integrate(
    dsd: &Dsd,
    k: f64,
    m: Complex,
    angles_rad: &[f64],
    settings: &Settings,
) -> Result<(Sums, usize)> {
    let nodes = radius_nodes(dsd, k, settings);
    let r_max = nodes.last().map(|n| n.0).unwrap_or(0.0);
    let n_max = series_length(k * r_max);
    let na = angles_rad.len();
    // π_n(μ_j), τ_n(μ_j) for n = 1..=n_max, row j contiguous.
    let mut pi_t = vec![0.0; na * n_max];
    let mut tau_t = vec![0.0; na * n_max];
    pi_t.par_chunks_mut(n_max)
        .zip(tau_t.par_chunks_mut(n_max))
        .zip(angles_rad.par_iter())
        .for_each(|((pr, tr), &th)| {
            let mu = theta_to_mu(th);
            let (mut prev, mut cur) = (0.0f64, 1.0f64);
            for i in 0..n_max {
                let n = (i + 1) as f64;
                pr[i] = cur;
                tr[i] = n * mu * cur - (n + 1.0) * prev;
                let next = ((2.0 * n + 1.0) * mu * cur - (n + 1.0) * prev) / n;
                prev = cur;
                cur = next;
            }
        });
    const CHUNK: usize = 8;
    let partials: Vec<Result<Sums>> = nodes
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut s = Sums {
                intensity: vec![0.0; na],
                cext: 0.0,
                csca: 0.0,
                gcsca: 0.0,
            };
            let (mut ar, mut ai, mut br, mut bi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for &(r, w) in chunk {
                if w <= 0.0 {
                    continue;
                }
                let x = k * r;
                let c = mie_coefficients(x, m)?;
                let e = c.efficiencies();
                let area = PI * r * r;
                s.cext += w * area * e.qext;
                s.csca += w * area * e.qsca;
                s.gcsca += w * area * e.qsca * e.g;
                let nn = c.a.len();
                ar.clear();
                ai.clear();
                br.clear();
                bi.clear();
                for i in 0..nn {
                    let n = (i + 1) as f64;
                    let f = (2.0 * n + 1.0) / (n * (n + 1.0));
                    ar.push(c.a[i].re * f);
                    ai.push(c.a[i].im * f);
                    br.push(c.b[i].re * f);
                    bi.push(c.b[i].im * f);
                }
                let wk = w / (k * k);
                for (j, acc) in s.intensity.iter_mut().enumerate() {
                    let row = j * n_max;
                    *acc += wk
                        * intensity(
                            &ar,
                            &ai,
                            &br,
                            &bi,
                            &pi_t[row..row + nn],
                            &tau_t[row..row + nn],
                        );
                }
            }
            Ok(s)
        })
        .collect();
    let mut total = Sums {
        intensity: vec![0.0; na],
        cext: 0.0,
        csca: 0.0,
        gcsca: 0.0,
    };
    for p in partials {
        let p = p?;
        for (t, v) in total.intensity.iter_mut().zip(&p.intensity) {
            *t += v;
        }
        total.cext += p.cext;
        total.csca += p.csca;
        total.gcsca += p.gcsca;
    }
    Ok((total, nodes.len()))
}

/// Polydisperse optics of `dsd` at `wavelength_nm` with index `m` (m = n − ik).
/// `truncate_deg` = 0 keeps the full Mie phase; > 0 applies the "modified Mie"
/// truncation of that cone (see [`TabulatedPhase::truncate`]).
pub fn polydisperse(
    dsd: &Dsd,
    wavelength_nm: f64,
    m: Complex,
    truncate_deg: f64,
    settings: &Settings,
) -> Result<PolyOptics> {
    dsd.validate()?;
    settings.validate()?;
    if !(wavelength_nm.is_finite() && wavelength_nm > 0.0) {
        return Err(Error::arg(
            "wavelength",
            format!("must be > 0 nm, got {wavelength_nm}"),
            "e.g. 550",
        ));
    }
    if !(truncate_deg.is_finite() && (0.0..=90.0).contains(&truncate_deg)) {
        return Err(Error::arg(
            "--truncate-deg",
            format!("must be in [0, 90], got {truncate_deg}"),
            "use 5 (the paper's value), or 0 for no truncation",
        ));
    }
    let cone_deg = if truncate_deg > 0.0 {
        truncate_deg
    } else {
        5.0
    };
    let angles_deg = settings.angles_deg(&[cone_deg])?;
    let angles: Vec<f64> = angles_deg.iter().map(|d| d.to_radians()).collect();
    let k = 2.0 * PI / (wavelength_nm * 1e-3);
    // reject the index early with the right flag name
    super::mie::validate(k * dsd.radius_range_um(settings.tail).1, m)?;
    let (sums, n_radii) = integrate(dsd, k, m, &angles, settings)?;
    if sums.csca.is_nan() || sums.csca <= 0.0 {
        return Err(Error::arg(
            "droplet size distribution",
            "zero scattering cross-section",
            "check r_e and γ",
        ));
    }
    let p: Vec<f64> = sums
        .intensity
        .iter()
        .map(|v| v / (2.0 * sums.csca))
        .collect();
    let full = TabulatedPhase::from_theta(&angles, &p)?;
    let forward_fraction = full.cone_fraction(cone_deg.to_radians());
    let (phase, f) = if truncate_deg > 0.0 {
        full.truncate(truncate_deg.to_radians())?
    } else {
        (full.clone(), 0.0)
    };
    // weights N(r)·dr are m⁻³, cross-sections µm²: 1 µm² m⁻³ = 1e-12 m⁻¹
    let to_per_m = 1e-12;
    let kext = sums.cext * to_per_m;
    let ksca = sums.csca * to_per_m;
    let omega = ksca / kext;
    Ok(PolyOptics {
        wavelength_nm,
        m,
        g: phase.asymmetry(),
        g_mie: sums.gcsca / sums.csca,
        phase,
        grid_integral: full.raw_integral(),
        phase_full: full,
        truncate_deg,
        forward_fraction,
        truncated_fraction: f,
        extinction_per_m: kext - f * ksca,
        extinction_mie_per_m: kext,
        scattering_mie_per_m: ksca,
        extinction_eq4_per_m: dsd.extinction_eq4_per_m(),
        albedo: omega * (1.0 - f) / (1.0 - omega * f),
        n_radii,
    })
}

/// [`polydisperse`] with the water index of Hale & Querry (1973) at `wavelength_nm`.
pub fn water_cloud(
    dsd: &Dsd,
    wavelength_nm: f64,
    truncate_deg: f64,
    settings: &Settings,
) -> Result<PolyOptics> {
    polydisperse(
        dsd,
        wavelength_nm,
        water_index(wavelength_nm)?,
        truncate_deg,
        settings,
    )
}

/// The paper's default cloud (r_e = 6 µm, γ = 2, N0 = 4·10⁸ m⁻³) at 550 nm,
/// water index, full Mie (`truncate_deg` = 0) or truncated (e.g. 5).
/// This is the phase function of the scalar multiple-scattering tables.
pub fn default_cloud_550nm(truncate_deg: f64) -> Result<PolyOptics> {
    water_cloud(&Dsd::default(), 550.0, truncate_deg, &Settings::default())
}

/// The Garcia & Siewert (1985) cloud C.1 phase function: Deirmendjian's C.1
/// DSD at λ = 0.7 µm with m = 1.33 (no absorption), full Mie. Its Legendre
/// moments reproduce the DISORT test-suite values (see `tests/optics_poly.rs`).
pub fn cloud_c1_phase_0p7um() -> Result<TabulatedPhase> {
    Ok(polydisperse(
        &Dsd::cloud_c1(),
        700.0,
        Complex::new(1.33, 0.0),
        0.0,
        &Settings::default(),
    )?
    .phase)
}
