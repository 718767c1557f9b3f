//! View mode: ⟨T, c, σ⟩ per order group for a viewpoint inside (or on) a slab,
//! by adjoint walks from the viewpoint with next-event estimation toward the sun.
//!
//! One set of walks from p along −u serves any number of sun configurations
//! (ψ_V, μ_L): the walk does not depend on the sun; only the next-event
//! weights do. Each configuration's estimate is unbiased on its own; estimates
//! of different configurations of one cell share walks and are correlated.

use super::flux::{check_mu, check_tau};
use super::medium::Medium;
use super::stats::{GroupEstimate, Moments, StopReason};
use super::walk::trace_adjoint;
use super::{group_of, N_GROUPS};
use crate::rng::Rng;
use crate::{Error, Result};
use glam::DVec3;
use rayon::prelude::*;

/// Paths per work chunk (unit of parallel work and of the fixed-order reduction).
pub const VIEW_CHUNK: u64 = 256;

/// Sun transmittances e^{−h/μ_L} below this are skipped (deep vertices of
/// thick slabs): a skipped vertex contributes < 10⁻²⁰ · p_max, i.e. a bias
/// below 10⁻¹⁶ in T even for paths of 10⁴ vertices and p_max ≈ 10² sr⁻¹,
/// against table values ≥ 10⁻⁸. It saves the phase evaluations of most
/// vertices of deep viewpoints.
pub const ATT_CUTOFF: f64 = 1e-20;

/// One sun configuration relative to the view direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewConfig {
    /// ψ_V in radians: azimuth of u measured from the azimuth of the direction
    /// toward the sun (0: u heads toward the sun's side).
    pub psi: f64,
    /// μ_L = cos φ_L of the sun, in (0, 1].
    pub mu_l: f64,
}

/// A cell: slab, viewpoint depth and view zenith; the sun configurations to estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewRequest {
    /// Slab optical thickness t (physical optical depths).
    pub tau: f64,
    /// Depth d of p below the lit face, 0 ≤ d ≤ t (physical optical depths).
    pub depth: f64,
    /// μ_V = cos φ_V = u·n, in [−1, 1] (1: u leaves the lit face straight up).
    pub mu_v: f64,
    /// Sun configurations.
    pub configs: Vec<ViewConfig>,
}

/// Options of [`simulate_view`].
#[derive(Clone, Debug)]
pub struct ViewOptions {
    /// The most paths (the budget).
    pub max_paths: u64,
    /// Paths traced before the stopping rule is first checked.
    pub min_paths: u64,
    /// Target relative half-width of the 95 % CI (the paper's 0.05), checked on
    /// each configuration's total T (configurations whose total is below 10⁻³
    /// of the cell's largest are exempt) and on every group holding ≥ 10 % of
    /// its configuration's total.
    pub target_rel_ci: f64,
    /// The random seed.
    pub seed: u64,
    /// The cell's stream index: path i uses `Rng::for_item(seed, &[stream, i])`.
    pub stream: u64,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            max_paths: 1 << 18,
            min_paths: 1 << 12,
            target_rel_ci: 0.05,
            seed: 1,
            stream: 0,
        }
    }
}

/// The estimates of one cell. Lengths (c, σ) are physical optical depths.
#[derive(Clone, Debug, PartialEq)]
pub struct CellResult {
    /// Per configuration (request order), per order group.
    pub groups: Vec<[GroupEstimate; N_GROUPS]>,
    /// Per configuration, all orders together.
    pub total: Vec<GroupEstimate>,
    /// Paths traced.
    pub paths: u64,
    /// Scattering events simulated.
    pub events: u64,
    /// Why the run stopped.
    pub stop: StopReason,
}

const SLOTS: usize = N_GROUPS + 1;

struct Prepared {
    s: Vec<DVec3>,
    rot: Vec<(f64, f64)>,
    inv_mu: Vec<f64>,
    mu_index: Vec<usize>,
}

fn prepare(configs: &[ViewConfig]) -> Prepared {
    let mut mus: Vec<f64> = Vec::new();
    let mut mu_index = Vec::with_capacity(configs.len());
    let mut s = Vec::with_capacity(configs.len());
    let mut rot = Vec::with_capacity(configs.len());
    for c in configs {
        let m = match mus.iter().position(|&m| m == c.mu_l) {
            Some(m) => m,
            None => {
                mus.push(c.mu_l);
                mus.len() - 1
            }
        };
        mu_index.push(m);
        let sin_l = (1.0 - c.mu_l * c.mu_l).max(0.0).sqrt();
        let (sp, cp) = c.psi.sin_cos();
        // path frame: u has azimuth 0, the sun azimuth −ψ
        s.push(DVec3::new(-sin_l * sp, c.mu_l, sin_l * cp));
        rot.push((cp, sp));
    }
    Prepared {
        s,
        rot,
        inv_mu: mus.iter().map(|m| 1.0 / m).collect(),
        mu_index,
    }
}

/// Checks a request; lengths in physical optical depths.
pub fn check_request(req: &ViewRequest) -> Result<()> {
    check_tau(req.tau, "tau")?;
    if !(req.depth.is_finite() && req.depth >= 0.0 && req.depth <= req.tau) {
        return Err(Error::arg(
            "depth",
            format!("must be in [0, t] = [0, {}], got {}", req.tau, req.depth),
            "give d as a fraction D_OVER_T in [0, 1]",
        ));
    }
    if !(req.mu_v.is_finite() && (-1.0..=1.0).contains(&req.mu_v)) {
        return Err(Error::arg(
            "mu_v",
            format!("must be in [−1, 1], got {}", req.mu_v),
            "",
        ));
    }
    if req.configs.is_empty() {
        return Err(Error::arg(
            "configs",
            "no sun configuration given",
            "pass at least one (ψ_V, μ_L)",
        ));
    }
    for c in &req.configs {
        check_mu(c.mu_l, "mu_l")?;
        if !c.psi.is_finite() {
            return Err(Error::arg("psi_v", "must be finite", ""));
        }
    }
    Ok(())
}

/// Estimates ⟨T, c, σ⟩ per group for every configuration of `req`.
pub fn simulate_view(medium: &Medium, req: &ViewRequest, opts: &ViewOptions) -> Result<CellResult> {
    check_request(req)?;
    if opts.max_paths < 2 {
        return Err(Error::arg(
            "samples",
            "need at least 2 paths",
            "e.g. --samples 100000",
        ));
    }
    let scale = medium.scale();
    let tau_i = req.tau / scale;
    let depth_i = (req.depth / scale).min(tau_i);
    let nconf = req.configs.len();
    let prep = prepare(&req.configs);
    let sin_v = (1.0 - req.mu_v * req.mu_v).max(0.0).sqrt();
    let dir = -DVec3::new(0.0, req.mu_v, sin_v);
    let phase = medium.phase();
    // deeper than this, every sun transmittance is below ATT_CUTOFF
    let h_cut = -ATT_CUTOFF.ln() / prep.inv_mu.iter().cloned().fold(f64::INFINITY, f64::min);

    let chunk = |c: u64| -> (Vec<Moments>, u64, u64) {
        let mut moments = vec![Moments::default(); nconf * SLOTS];
        let mut buf = vec![[0.0f64; 4]; nconf * N_GROUPS];
        let mut att = vec![0.0f64; prep.inv_mu.len()];
        let start = c * VIEW_CHUNK;
        let end = (start + VIEW_CHUNK).min(opts.max_paths);
        let mut events = 0u64;
        for i in start..end {
            let mut rng = Rng::for_item(opts.seed, &[opts.stream, i]);
            let n = trace_adjoint(phase, tau_i, depth_i, dir, &mut rng, |k, x, v| {
                let h = -x.y;
                if h > h_cut {
                    return;
                }
                let mut any = false;
                for (a, &im) in att.iter_mut().zip(&prep.inv_mu) {
                    let e = (-h * im).exp();
                    *a = if e < ATT_CUTOFF { 0.0 } else { e };
                    any |= *a > 0.0;
                }
                if !any {
                    return;
                }
                let g = group_of(k);
                for j in 0..nconf {
                    let a = att[prep.mu_index[j]];
                    if a == 0.0 {
                        continue;
                    }
                    let s = prep.s[j];
                    let w = phase.eval(s.dot(v)) * a;
                    let l = h * prep.inv_mu[prep.mu_index[j]];
                    let ex = x.x + s.x * l;
                    let ez = x.z + s.z * l;
                    let (cp, sp) = prep.rot[j];
                    let rx = ex * cp + ez * sp;
                    let rz = ez * cp - ex * sp;
                    let b = &mut buf[j * N_GROUPS + g];
                    b[0] += w;
                    b[1] += w * rx;
                    b[2] += w * rz;
                    b[3] += w * (rx * rx + rz * rz);
                }
            });
            events += n as u64;
            if n == 0 {
                continue;
            }
            for j in 0..nconf {
                let mut tot = [0.0f64; 4];
                for g in 0..N_GROUPS {
                    let b = &mut buf[j * N_GROUPS + g];
                    for (t, x) in tot.iter_mut().zip(b.iter()) {
                        *t += *x;
                    }
                    moments[j * SLOTS + g].add(b);
                    *b = [0.0; 4];
                }
                moments[j * SLOTS + N_GROUPS].add(&tot);
            }
        }
        (moments, end - start, events)
    };

    let n_chunks = opts.max_paths.div_ceil(VIEW_CHUNK);
    let mut total = vec![Moments::default(); nconf * SLOTS];
    let mut paths = 0u64;
    let mut events = 0u64;
    let mut done = 0u64;
    let mut next = opts.min_paths.div_ceil(VIEW_CHUNK).clamp(1, n_chunks);
    let mut stop = StopReason::Budget;
    while done < n_chunks {
        let parts: Vec<_> = (done..next).into_par_iter().map(chunk).collect();
        for (m, n, e) in &parts {
            for (t, x) in total.iter_mut().zip(m) {
                t.merge(x);
            }
            paths += n;
            events += e;
        }
        done = next;
        if converged(&total, nconf, paths, opts.target_rel_ci) {
            stop = StopReason::Converged;
            break;
        }
        next = (done * 2).min(n_chunks);
    }

    let scaled = |m: &Moments| {
        let mut e = m.estimate(paths);
        e.cx *= scale;
        e.cx_se *= scale;
        e.cz *= scale;
        e.cz_se *= scale;
        e.sigma *= scale;
        e.sigma_se *= scale;
        e
    };
    let mut groups = Vec::with_capacity(nconf);
    let mut totals = Vec::with_capacity(nconf);
    for j in 0..nconf {
        let mut g = [GroupEstimate::default(); N_GROUPS];
        for (k, ge) in g.iter_mut().enumerate() {
            *ge = scaled(&total[j * SLOTS + k]);
        }
        groups.push(g);
        totals.push(scaled(&total[j * SLOTS + N_GROUPS]));
    }
    Ok(CellResult {
        groups,
        total: totals,
        paths,
        events,
        stop,
    })
}

fn converged(total: &[Moments], nconf: usize, paths: u64, target: f64) -> bool {
    let tot: Vec<GroupEstimate> = (0..nconf)
        .map(|j| total[j * SLOTS + N_GROUPS].estimate(paths))
        .collect();
    let max_t = tot.iter().map(|e| e.t).fold(0.0, f64::max);
    if max_t <= 0.0 {
        return false;
    }
    let ok = |e: &GroupEstimate| 1.96 * e.t_se <= target * e.t;
    (0..nconf).all(|j| {
        let t = &tot[j];
        if t.t < 1e-3 * max_t {
            return true;
        }
        ok(t)
            && (0..N_GROUPS).all(|g| {
                let e = total[j * SLOTS + g].estimate(paths);
                e.t < 0.1 * t.t || ok(&e)
            })
    })
}
