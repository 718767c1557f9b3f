//! Flux mode (figure 3, right): plane albedo R and diffuse transmittance T of a
//! slab per order group, by forward photons from the sun, and the direct
//! transmittance e^{−τ'/μ0} in closed form.

use super::medium::Medium;
use super::stats::StopReason;
use super::walk::{trace_forward, Exit};
use super::{group_of, N_GROUPS};
use crate::rng::Rng;
use crate::{Error, Result};
use glam::DVec3;
use rayon::prelude::*;

/// Photons per work chunk: the unit of parallel work and of the fixed-order
/// reduction (results do not depend on the thread count).
pub const FLUX_CHUNK: u64 = 8192;

/// Options of [`simulate_fluxes`].
#[derive(Clone, Debug)]
pub struct FluxOptions {
    /// The most photons to trace (the budget).
    pub max_photons: u64,
    /// Photons traced before the stopping rule is first checked.
    pub min_photons: u64,
    /// Stop when the 95 % CI half-width of R (and of T_diffuse when ≥ 10⁻³)
    /// is within this fraction of the value (the paper's 0.05).
    pub target_rel_ci: f64,
    /// The random seed.
    pub seed: u64,
}

impl Default for FluxOptions {
    fn default() -> Self {
        FluxOptions {
            max_photons: 1 << 22,
            min_photons: 1 << 16,
            target_rel_ci: 0.05,
            seed: 1,
        }
    }
}

/// Flux-mode results; fractions of the incident flux.
#[derive(Clone, Debug)]
pub struct FluxResult {
    /// Plane albedo per order group.
    pub r: [f64; N_GROUPS],
    /// Standard error of each `r`.
    pub r_se: [f64; N_GROUPS],
    /// Diffuse transmittance per order group.
    pub t: [f64; N_GROUPS],
    /// Standard error of each `t`.
    pub t_se: [f64; N_GROUPS],
    /// Total plane albedo and its standard error.
    pub r_total: (f64, f64),
    /// Total diffuse transmittance and its standard error.
    pub t_total: (f64, f64),
    /// Direct transmittance e^{−τ'/μ0} (exact; τ' the simulated optical depth).
    pub t_direct: f64,
    /// Photons traced.
    pub photons: u64,
    /// Scattering events simulated.
    pub events: u64,
    /// Why the run stopped.
    pub stop: StopReason,
}

#[derive(Clone, Default)]
struct Counts {
    top: [u64; N_GROUPS],
    bottom: [u64; N_GROUPS],
    direct: u64,
    n: u64,
    events: u64,
}

impl Counts {
    fn merge(&mut self, o: &Counts) {
        for g in 0..N_GROUPS {
            self.top[g] += o.top[g];
            self.bottom[g] += o.bottom[g];
        }
        self.direct += o.direct;
        self.n += o.n;
        self.events += o.events;
    }
}

fn frac(c: u64, n: u64) -> (f64, f64) {
    let nf = n.max(1) as f64;
    let p = c as f64 / nf;
    (p, (p * (1.0 - p) / (nf - 1.0).max(1.0)).sqrt())
}

/// Checks a slab optical thickness in physical optical depths.
pub fn check_tau(tau: f64, name: &str) -> Result<()> {
    if !(tau.is_finite() && tau > 0.0 && tau <= 1.0e4) {
        return Err(Error::arg(
            name,
            format!("optical thickness must be in (0, 10000], got {tau}"),
            "slabs thicker than 10⁴ optical depths take too long to simulate and reflect like a semi-infinite one",
        ));
    }
    Ok(())
}

/// Checks the cosine of the sun's zenith angle.
pub fn check_mu(mu: f64, name: &str) -> Result<()> {
    if !(mu.is_finite() && mu > 0.0 && mu <= 1.0) {
        return Err(Error::arg(
            name,
            format!("must be in (0, 1], got {mu}"),
            "μ_L = cos φ_L of a sun above the lit face",
        ));
    }
    Ok(())
}

/// Plane albedo and transmittances of a slab of **physical** optical thickness
/// `tau` lit at μ0 = cos φ_L, by order group.
pub fn simulate_fluxes(
    medium: &Medium,
    tau: f64,
    mu0: f64,
    opts: &FluxOptions,
) -> Result<FluxResult> {
    check_tau(tau, "tau")?;
    check_mu(mu0, "mu_l")?;
    if opts.max_photons < 2 {
        return Err(Error::arg(
            "samples",
            "need at least 2 photons",
            "e.g. --samples 1000000",
        ));
    }
    let tau_i = tau / medium.scale();
    let phase = medium.phase();
    let dir = DVec3::new(0.0, -mu0, -(1.0 - mu0 * mu0).max(0.0).sqrt());
    let chunk = |c: u64| -> Counts {
        let mut k = Counts::default();
        let start = c * FLUX_CHUNK;
        let end = (start + FLUX_CHUNK).min(opts.max_photons);
        for i in start..end {
            let mut rng = Rng::for_item(opts.seed, &[0, i]);
            let (exit, order) = trace_forward(phase, tau_i, dir, &mut rng);
            k.events += order as u64;
            if order == 0 {
                k.direct += 1;
            } else {
                match exit {
                    Exit::Top => k.top[group_of(order)] += 1,
                    Exit::Bottom => k.bottom[group_of(order)] += 1,
                }
            }
        }
        k.n = end - start;
        k
    };
    let n_chunks = opts.max_photons.div_ceil(FLUX_CHUNK);
    let mut total = Counts::default();
    let mut done = 0u64;
    let mut next = opts.min_photons.div_ceil(FLUX_CHUNK).clamp(1, n_chunks);
    let mut stop = StopReason::Budget;
    while done < n_chunks {
        let parts: Vec<Counts> = (done..next).into_par_iter().map(chunk).collect();
        for p in &parts {
            total.merge(p);
        }
        done = next;
        let r = frac(total.top.iter().sum(), total.n);
        let t = frac(total.bottom.iter().sum(), total.n);
        let ok = |(v, se): (f64, f64)| 1.96 * se <= opts.target_rel_ci * v;
        if ok(r) && (t.0 < 1e-3 || ok(t)) {
            stop = StopReason::Converged;
            break;
        }
        next = (done * 2).min(n_chunks);
    }
    let mut res = FluxResult {
        r: [0.0; N_GROUPS],
        r_se: [0.0; N_GROUPS],
        t: [0.0; N_GROUPS],
        t_se: [0.0; N_GROUPS],
        r_total: frac(total.top.iter().sum(), total.n),
        t_total: frac(total.bottom.iter().sum(), total.n),
        t_direct: (-tau_i / mu0).exp(),
        photons: total.n,
        events: total.events,
        stop,
    };
    for g in 0..N_GROUPS {
        (res.r[g], res.r_se[g]) = frac(total.top[g], total.n);
        (res.t[g], res.t_se[g]) = frac(total.bottom[g], total.n);
    }
    Ok(res)
}
