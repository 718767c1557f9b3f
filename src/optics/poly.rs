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
//! diffraction peak and, mirrored, near 180° for the glory; each mirrored
//! pair of angles costs one Mie sum.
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

/// Largest number of (Mie term × angle pair × radius) products one
/// wavelength may cost (about a minute of CPU; the default cloud needs 3–6·10⁸, r_e = 20 µm 6·10⁹).
pub const MAX_WORK: f64 = 2e10;

/// Numerical settings of the polydisperse integration.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Size-parameter step of the r-quadrature where the DSD weight is large.
    pub dx: f64,
    /// Fraction of the DSD weight left out at each end of the radius range.
    pub tail: f64,
    /// Angular grid of the forward half as (end angle in degrees, step in
    /// degrees) segments from 0°; the last must end at 90. The full grid is
    /// this half and its mirror 180° − θ, so the glory is resolved as finely
    /// as the forward peak, and each pair (θ, 180° − θ) costs one Mie sum
    /// (π_n and τ_n are even or odd in cos θ).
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

/// The default half grid: 0.01° steps to 1°, 0.02° to 3°, 0.05° to 10°, 0.1°
/// to 30°, 0.25° to 90°, mirrored about 90° (1 561 nodes in all).
pub fn default_grid_deg() -> Vec<(f64, f64)> {
    vec![
        (1.0, 0.01),
        (3.0, 0.02),
        (10.0, 0.05),
        (30.0, 0.1),
        (90.0, 0.25),
    ]
}

impl Settings {
    /// Node angles in degrees, ascending from 0 to 180: the half grid, its
    /// mirror, and `extra` angles (e.g. the truncation cone) with their mirrors.
    pub fn angles_deg(&self, extra: &[f64]) -> Result<Vec<f64>> {
        let bad = |m: String| Error::arg("optics angular grid", m, "use Settings::default()");
        let mut half = vec![0.0];
        let mut start = 0.0;
        for &(end, step) in &self.grid_deg {
            if !(end > start && end <= 90.0 && step > 0.0 && step.is_finite()) {
                return Err(bad(format!("bad segment ({end}, {step}) after {start}°")));
            }
            let n = ((end - start) / step).round().max(1.0) as usize;
            if n > 1_000_000 {
                return Err(bad("more than 10⁶ angles in one segment".into()));
            }
            for i in 1..=n {
                half.push(start + (end - start) * i as f64 / n as f64);
            }
            start = end;
        }
        if start != 90.0 {
            return Err(bad(format!("half grid ends at {start}°, must end at 90°")));
        }
        half.extend(
            extra
                .iter()
                .map(|a| a.min(180.0 - a))
                .filter(|a| *a > 0.0 && *a <= 90.0),
        );
        half.sort_by(f64::total_cmp);
        half.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        let mut out = half.clone();
        out.extend(half.iter().rev().filter(|a| **a < 90.0).map(|a| 180.0 - a));
        Ok(out)
    }

    fn validate(&self) -> Result<()> {
        if !(self.dx >= 1e-3 && self.dx <= 10.0) {
            return Err(Error::arg(
                "Settings.dx",
                format!("must be in [0.001, 10], got {}", self.dx),
                "use 0.05",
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

/// |S1|² + |S2|² at μ and at −μ from one pass over n. The coefficients are
/// pre-scaled by (2n+1)/(n(n+1)); π_n(−μ) = (−1)^(n−1) π_n(μ) and
/// τ_n(−μ) = (−1)^n τ_n(μ), so the sums split by the parity of n give both
/// angles. Four independent lanes (n = 4c + l + 1, so lane l has the parity of
/// l + 1) let the loop vectorise; lanes are combined in a fixed order.
#[inline]
fn intensity_pair(
    ar: &[f64],
    ai: &[f64],
    br: &[f64],
    bi: &[f64],
    pi: &[f64],
    tau: &[f64],
) -> (f64, f64) {
    const L: usize = 4;
    let n = ar.len();
    let (pi, tau, ai, br, bi) = (&pi[..n], &tau[..n], &ai[..n], &br[..n], &bi[..n]);
    // Σ A π, Σ B τ, Σ A τ, Σ B π (real and imaginary parts), per lane
    let mut apr = [0.0; L];
    let mut api = [0.0; L];
    let mut btr = [0.0; L];
    let mut bti = [0.0; L];
    let mut atr = [0.0; L];
    let mut ati = [0.0; L];
    let mut bpr = [0.0; L];
    let mut bpi = [0.0; L];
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
            apr[l] += a_r[l] * p[l];
            api[l] += a_i[l] * p[l];
            btr[l] += b_r[l] * t[l];
            bti[l] += b_i[l] * t[l];
            atr[l] += a_r[l] * t[l];
            ati[l] += a_i[l] * t[l];
            bpr[l] += b_r[l] * p[l];
            bpi[l] += b_i[l] * p[l];
        }
    }
    // (S1 re, S1 im, S2 re, S2 im) forward (μ) and mirrored (−μ)
    let mut f = [0.0; 4];
    let mut m = [0.0; 4];
    let mut add = |odd: bool, v: [f64; 8]| {
        let [apr, api, btr, bti, atr, ati, bpr, bpi] = v;
        f[0] += apr + btr;
        f[1] += api + bti;
        f[2] += atr + bpr;
        f[3] += ati + bpi;
        let s = if odd { 1.0 } else { -1.0 };
        m[0] += s * (apr - btr);
        m[1] += s * (api - bti);
        m[2] += s * (bpr - atr);
        m[3] += s * (bpi - ati);
    };
    for l in 0..L {
        add(
            l % 2 == 0,
            [
                apr[l], api[l], btr[l], bti[l], atr[l], ati[l], bpr[l], bpi[l],
            ],
        );
    }
    for j in body..n {
        add(
            j % 2 == 0,
            [
                ar[j] * pi[j],
                ai[j] * pi[j],
                br[j] * tau[j],
                bi[j] * tau[j],
                ar[j] * tau[j],
                ai[j] * tau[j],
                br[j] * pi[j],
                bi[j] * pi[j],
            ],
        );
    }
    let norm = |v: [f64; 4]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3];
    (norm(f), norm(m))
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
    // Pairs (θ_j, θ_k = π − θ_j) share one Mie sum; unpaired angles stand alone.
    let mut primaries: Vec<(usize, Option<usize>)> = Vec::new();
    let mut used = vec![false; na];
    for j in 0..na {
        if used[j] {
            continue;
        }
        used[j] = true;
        let k = na - 1 - j;
        if k > j && !used[k] && (angles_rad[j] + angles_rad[k] - PI).abs() < 1e-12 {
            used[k] = true;
            primaries.push((j, Some(k)));
        } else {
            primaries.push((j, None));
        }
    }
    let np = primaries.len();
    // Refuse jobs that would run for many minutes (e.g. r_e of hundreds of µm)
    // instead of appearing to hang: the cost is Σ_radii N(x) per angle pair.
    let work: f64 = nodes
        .iter()
        .map(|n| series_length(k * n.0) as f64)
        .sum::<f64>()
        * np as f64;
    if work > MAX_WORK {
        return Err(Error::arg(
            "droplet size distribution",
            format!(
                "{} radii up to {:.0} µm × {np} angles need {work:.1e} Mie terms (limit {MAX_WORK:.0e})",
                nodes.len(),
                r_max
            ),
            "use cloud-droplet sizes (--re-um ≤ 30), or from Rust a coarser Settings.dx",
        ));
    }
    // π_n(μ_j), τ_n(μ_j) for n = 1..=n_max at each primary angle, row contiguous.
    let mut pi_t = vec![0.0; np * n_max];
    let mut tau_t = vec![0.0; np * n_max];
    pi_t.par_chunks_mut(n_max)
        .zip(tau_t.par_chunks_mut(n_max))
        .zip(primaries.par_iter())
        .for_each(|((pr, tr), &(j, _))| {
            let mu = theta_to_mu(angles_rad[j]);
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
                for (q, &(j, mirror)) in primaries.iter().enumerate() {
                    let row = q * n_max;
                    let (fw, bw) = intensity_pair(
                        &ar,
                        &ai,
                        &br,
                        &bi,
                        &pi_t[row..row + nn],
                        &tau_t[row..row + nn],
                    );
                    s.intensity[j] += wk * fw;
                    if let Some(k) = mirror {
                        s.intensity[k] += wk * bw;
                    }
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

/// The default RGB wavelengths (R, G, B) in nm.
pub const DEFAULT_RGB_NM: [f64; 3] = [650.0, 550.0, 450.0];

/// [`water_cloud`] at several wavelengths (e.g. [`DEFAULT_RGB_NM`]), in order,
/// all on the same angular grid. `progress` is advanced once per wavelength.
pub fn water_cloud_spectrum(
    dsd: &Dsd,
    wavelengths_nm: &[f64],
    truncate_deg: f64,
    settings: &Settings,
    progress: &crate::progress::Progress,
) -> Result<Vec<PolyOptics>> {
    if wavelengths_nm.is_empty() || wavelengths_nm.len() > 64 {
        return Err(Error::arg(
            "--wavelengths-nm",
            format!("needs 1 to 64 wavelengths, got {}", wavelengths_nm.len()),
            "e.g. 650,550,450",
        ));
    }
    wavelengths_nm
        .iter()
        .map(|&wl| {
            let o = water_cloud(dsd, wl, truncate_deg, settings);
            progress.inc(1);
            o
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_sum_matches_direct_amplitudes_at_both_angles() {
        for x in [3.7, 50.0, 123.4] {
            let c = mie_coefficients(x, Complex::new(1.33, -1e-3)).unwrap();
            let nn = c.a.len();
            let f = |i: usize| {
                let n = (i + 1) as f64;
                (2.0 * n + 1.0) / (n * (n + 1.0))
            };
            let ar: Vec<f64> = (0..nn).map(|i| c.a[i].re * f(i)).collect();
            let ai: Vec<f64> = (0..nn).map(|i| c.a[i].im * f(i)).collect();
            let br: Vec<f64> = (0..nn).map(|i| c.b[i].re * f(i)).collect();
            let bi: Vec<f64> = (0..nn).map(|i| c.b[i].im * f(i)).collect();
            for mu in [1.0, 0.93, 0.3, 0.0, -0.2] {
                let (mut pi, mut tau) = (vec![0.0; nn], vec![0.0; nn]);
                let (mut prev, mut cur) = (0.0f64, 1.0f64);
                for i in 0..nn {
                    let n = (i + 1) as f64;
                    pi[i] = cur;
                    tau[i] = n * mu * cur - (n + 1.0) * prev;
                    let next = ((2.0 * n + 1.0) * mu * cur - (n + 1.0) * prev) / n;
                    prev = cur;
                    cur = next;
                }
                let (fw, bw) = intensity_pair(&ar, &ai, &br, &bi, &pi, &tau);
                let direct = |m: f64| {
                    let (s1, s2) = c.amplitudes(m);
                    s1.norm_sqr() + s2.norm_sqr()
                };
                assert!(
                    (fw - direct(mu)).abs() <= 1e-10 * direct(mu),
                    "x={x} μ={mu}"
                );
                assert!(
                    (bw - direct(-mu)).abs() <= 1e-9 * direct(-mu),
                    "x={x} −μ={mu}"
                );
            }
        }
    }

    #[test]
    fn grid_is_mirrored_and_resolves_both_peaks() {
        let a = Settings::default().angles_deg(&[5.0]).unwrap();
        assert_eq!(a.len(), 1561);
        assert_eq!((a[0], a[a.len() - 1]), (0.0, 180.0));
        for (x, y) in a.iter().zip(a.iter().rev()) {
            assert!((x + y - 180.0).abs() < 1e-12);
        }
        assert!(a.windows(2).all(|w| w[1] > w[0]));
        assert!(a[1] <= 0.01 + 1e-12 && 180.0 - a[a.len() - 2] <= 0.01 + 1e-12);
        assert!(a.contains(&5.0) && a.contains(&175.0));
        let b = Settings::default().angles_deg(&[7.31]).unwrap();
        assert_eq!(b.len(), 1563);
    }
}
