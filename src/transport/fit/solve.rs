//! Fitting the paper's forms to a [`TransportTable`], group by group.
//!
//! T is fitted in ln T (relative residuals) where the entry is ≥
//! `rel_floor` of the group's largest T, with s = √((se/T)² + 0.03²) (the
//! Monte-Carlo error plus a 3 % model floor) and weight (T/T_max)^α
//! (`t_weight`), and in T itself (s = max(se, rel_floor·T_max)) below. c and
//! σ residuals are (model − MC)/s with s = max(se, 10⁻³ + 1 % of σ), weighted
//! by √(T/mean T). Starting values come from the data: per (t, φ_V) node a
//! grid search over (B, C, D) of the mean depth profile (`init_profiles`).
//! The log denominator is kept ≥ ln(1 + DEN_MARGIN) by the parameterisation
//! (not by a clamp), and neighbouring (t, φ_V) nodes are tied by a
//! first-difference smoothness penalty, because the lookup interpolates the
//! parameters, not ln T. c and σ
//! are fitted on the entries that carry light (T ≥ 10⁻³ of the group's
//! largest); the grazing-sun row (μ_L = 0, T = 0 exactly) carries no
//! information and is skipped. Positive quantities are fitted through
//! exponentials (A, X, P, C = e^γ, D = 1 + e^δ, E, R, Tσ), which is what
//! guarantees the guards of the evaluation never bind on fitted tables.
//! Gauge freedoms (A·X·P scale, B1 − B2 offset) are fixed by weak priors
//! pulling ln X, ln P, B2 toward 0 (weight 0.03 per node).

#![allow(clippy::needless_range_loop)] // node index arithmetic reads clearer with indices

use super::lm::{solve, LmReport, System};
use super::{FitAxes, FitModel, Form, GroupFit, Interp, DEFAULT_N_THETA};
use crate::transport::{Group, TransportTable, N_GROUPS};
use crate::{Error, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

/// Fit settings.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Levenberg–Marquardt iterations per sub-fit (T, c, σ) and group.
    pub max_iter: usize,
    /// Samples of P(θ) over [0, π].
    pub n_theta: usize,
    /// Exponent α of the T-weighting of the residuals: an entry weighs
    /// (T/T_max)^α (weights normalised to mean 1). 0 fits the relative error
    /// of every entry equally; 1 fits the T-weighted relative error (the
    /// light a render sums).
    pub t_weight: f64,
    /// Extra weight of the lit-face entries (d = 0) in the T fit, a factor
    /// on their (T/T_max)^α: a flat cloud seen from the lit side reads the
    /// table at d = 0 in every pixel, so the form's compromise between the
    /// faces and the interior should not be paid there. 1 weighs every depth
    /// alike.
    pub lit_face_weight: f64,
    /// Entries with T below this fraction of the group's largest T are
    /// fitted by their absolute error (in units of max(se, this × T_max))
    /// instead of their relative error: there the relative error does not
    /// matter for rendering and the Monte-Carlo noise dominates.
    pub rel_floor: f64,
    /// Weight of the first-difference smoothness penalty between neighbouring
    /// (t, φ_V) nodes of ln A, β1, ln C, δ (per unit difference, against ln T
    /// residuals of unit weight ~ 3 %): the lookup interpolates these
    /// parameters, so neighbours must describe similar depth profiles.
    pub smooth: f64,
    /// The analytic form to fit.
    pub form: Form,
    /// [`Form::Tapered`] only: the order groups (indices into
    /// [`crate::transport::ORDER_GROUPS`]) whose depth profile gets the
    /// far-face taper; the others are fitted as [`Form::Paper`] (the same
    /// solve, bit for bit) and stored with Y = 0, which evaluates as the
    /// paper's form exactly. `None`: every group.
    pub taper_groups: Option<Vec<usize>>,
    /// The between-node rule the fitted tables are read with (the fit at the
    /// nodes does not depend on it; the smoothness penalty matters only for
    /// [`Interp::Params`]).
    pub interp: Interp,
}

impl FitOptions {
    /// Whether group `g`'s depth profile is fitted with the far-face taper.
    pub fn tapers(&self, g: usize) -> bool {
        self.form == Form::Tapered && self.taper_groups.as_ref().is_none_or(|v| v.contains(&g))
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iter: 400,
            n_theta: DEFAULT_N_THETA,
            t_weight: 1.0,
            lit_face_weight: 1.0,
            rel_floor: 1e-3,
            smooth: 1.0,
            form: Form::Paper,
            interp: Interp::Nodes,
            taper_groups: None,
        }
    }
}

/// Convergence of one group's three sub-fits.
#[derive(Clone, Debug, Serialize)]
pub struct GroupFitStats {
    /// Group label.
    pub group: String,
    /// T: data points, iterations, χ² before and after.
    pub t_points: usize,
    /// Accepted LM iterations of the T fit.
    pub t_iterations: usize,
    /// χ² of T after the fit (sum of squared weighted residuals).
    pub t_chi2: f64,
    /// χ² of T at the data-driven starting point.
    pub t_chi2_start: f64,
    /// c: data points (each gives c_x and c_z).
    pub c_points: usize,
    /// χ² of c after the fit.
    pub c_chi2: f64,
    /// χ² of σ after the fit.
    pub sigma_chi2: f64,
}

struct Pt {
    iv: usize,
    id: usize,
    il: usize,
    it: usize,
    psi: f64,
    phi_l: f64,
    mu_l: f64,
    d: f64,
    t: f64,
    theta: f64,
    val: [f64; 4],
    se: [f64; 4],
}

fn points(table: &TransportTable, g: usize) -> Vec<Pt> {
    let gr = table.grid();
    let mut v = Vec::new();
    for it in 0..gr.n_t {
        for id in 0..gr.n_d {
            for il in 0..gr.n_phi_l {
                for ip in 0..gr.n_psi {
                    for iv in 0..gr.n_phi_v {
                        let s = table.sample_point(iv, ip, il, id, it);
                        let mu_l = s[2].cos();
                        if mu_l < 1e-6 {
                            continue; // grazing sun: T = 0 exactly, no information
                        }
                        let e = table.entry(iv, ip, il, id, it) + g * 4;
                        let (sv, cv) = s[0].sin_cos();
                        let cos_t = -(mu_l * cv + s[2].sin() * sv * s[1].cos());
                        v.push(Pt {
                            iv,
                            id,
                            il,
                            it,
                            psi: s[1],
                            phi_l: s[2],
                            mu_l,
                            d: s[3] * s[4],
                            t: s[4],
                            theta: cos_t.clamp(-1.0, 1.0).acos(),
                            val: std::array::from_fn(|k| table.values()[e + k] as f64),
                            se: std::array::from_fn(|k| table.stderr()[e + k] as f64),
                        });
                    }
                }
            }
        }
    }
    v
}

/// Fits the "paper" model to every group of `table` (groups in parallel;
/// each group's fit is serial, so the result is deterministic).
pub fn fit_table(
    table: &TransportTable,
    opt: &FitOptions,
) -> Result<(FitModel, Vec<GroupFitStats>)> {
    if !table.is_complete() {
        return Err(Error::arg(
            "--table",
            "the table is incomplete",
            "finish it with `cloudref precompute --resume` or `cloudref merge`",
        ));
    }
    if let Some(v) = &opt.taper_groups {
        if opt.form != Form::Tapered {
            return Err(Error::arg(
                "--taper-groups",
                format!("the {} form has no taper", opt.form.name()),
                "give --form tapered with --taper-groups",
            ));
        }
        if let Some(g) = v.iter().find(|&&g| g >= N_GROUPS) {
            return Err(Error::arg(
                "--taper-groups",
                format!("there is no order group {g}"),
                format!(
                    "give groups among {}",
                    crate::transport::ORDER_GROUPS.join(", ")
                ),
            ));
        }
    }
    if opt.n_theta < 2 || opt.max_iter == 0 {
        return Err(Error::arg(
            "fit options",
            "need n_theta ≥ 2 and max_iter ≥ 1",
            "",
        ));
    }
    if !(opt.lit_face_weight.is_finite() && opt.lit_face_weight > 0.0) {
        return Err(Error::arg(
            "--lit-face-weight",
            format!("{} is not a positive number", opt.lit_face_weight),
            "give a weight > 0 (1 weighs every depth alike)",
        ));
    }
    let axes = FitAxes::for_table(table, opt.n_theta);
    let res: Vec<(GroupFit, GroupFitStats)> = (0..N_GROUPS)
        .into_par_iter()
        .map(|g| fit_group(table, g, &axes, opt))
        .collect();
    let (groups, stats): (Vec<_>, Vec<_>) = res.into_iter().unzip();
    let gr = table.grid();
    let model = FitModel::new(opt.form, opt.interp, axes, groups, [gr.t_min, gr.t_max])?;
    Ok((model, stats))
}

fn fit_group(
    table: &TransportTable,
    g: usize,
    axes: &FitAxes,
    opt: &FitOptions,
) -> (GroupFit, GroupFitStats) {
    let pts = points(table, g);
    let tmax = pts
        .iter()
        .map(|p| p.val[0])
        .fold(0.0f64, f64::max)
        .max(1e-30);
    let (tf, trep) = fit_t(&pts, g, axes, opt, tmax, table.grid().n_d);
    let lit: Vec<&Pt> = pts.iter().filter(|p| p.val[0] >= 1e-3 * tmax).collect();
    let (cfun, n, crep) = fit_c(&lit, axes, opt);
    let (sigma, srep) = fit_sigma(&lit, opt);
    let (sigma, o_v, s_v, srep) = if opt.form == Form::Extended {
        fit_sigma_ext(&lit, axes.phi_v.n, sigma, opt)
    } else {
        (sigma, Vec::new(), Vec::new(), srep)
    };
    let gf = GroupFit {
        cfun,
        n,
        sigma,
        o_v,
        s_v,
        ..tf
    };
    let stats = GroupFitStats {
        group: crate::transport::ORDER_GROUPS[g].into(),
        t_points: pts.len(),
        t_iterations: trep.iterations,
        t_chi2: trep.cost,
        t_chi2_start: trep.initial_cost,
        c_points: lit.len(),
        c_chi2: crep.cost,
        sigma_chi2: srep.cost,
    };
    (gf, stats)
}

fn theta_weights(axis_n: usize, theta: f64) -> (usize, f64) {
    let nm1 = (axis_n - 1) as f64;
    let f = (theta / PI * nm1).clamp(0.0, nm1);
    let i = (f.floor() as usize).min(axis_n - 2);
    (i, f - i as f64)
}

/// Margin of the log denominator: the parameterisation keeps B + D ≥ 1 + M
/// at every node, hence (the lookup interpolates B1 + D and B2 linearly) at
/// every input, so ln(B + D) ≥ ln(1 + M) and the evaluation guard
/// `max(B + D, 1.001)` never binds.
pub const DEN_MARGIN: f64 = 0.01;

/// Relative model-error floor of the T residuals: s = √((se/T)² + ε²) in ln T.
const T_FLOOR: f64 = 0.03;

/// ln T of the paper's form and its derivatives with respect to the
/// unconstrained parameters (a, β1, γ, δ, ξ, β2, ln P(i), ln P(i+1)).
///
/// Parameterisation: A = e^a, B1 = 1 + M − D + e^{β1}, C = e^γ, D = 1 + e^δ,
/// X = e^ξ, B2 = −e^{β2}, P = (1 − w)e^{π_i} + w e^{π_{i+1}}; so
/// B + D = 1 + M + e^{β1} + e^{β2} > 1 + M by construction.
#[derive(Clone, Copy)]
struct LnT {
    l: f64,
    da: f64,
    db1: f64,
    dc: f64,
    dd: f64,
    db2: f64,
}

#[inline]
#[allow(clippy::too_many_arguments)]
fn ln_t(a: f64, b1: f64, g: f64, de: f64, b2: f64, d: f64, lnrest: f64) -> LnT {
    let e1 = b1.exp();
    let e2 = b2.exp();
    let ed = de.exp();
    let dd = 1.0 + ed;
    let bd = 1.0 + DEN_MARGIN + e1 + e2;
    let b = bd - dd;
    let c2 = (2.0 * g).exp();
    let u = d - b;
    let lnum = (d + dd).ln();
    let lden = bd.ln();
    let l = lnrest + a + lnum.ln() - lden.ln() - u * u / (2.0 * c2);
    let db = u / c2;
    let dbd = -1.0 / (bd * lden);
    LnT {
        l,
        da: 1.0,
        db1: e1 * (db + dbd),
        dc: u * u / c2,
        dd: ed * (1.0 / ((d + dd) * lnum) - db),
        db2: e2 * (db + dbd),
    }
}

/// Per-(t, φ_V) starting values from the data: the mean depth profile of T/μ_L
/// over (ψ_V, φ_L) is matched by a grid search over (B, C, D) (A in closed
/// form, ln residuals), then polished by LM. Returns (a, β1, γ, δ) per node.
fn init_profiles(pts: &[Pt], axes: &FitAxes, n_d: usize) -> Vec<[f64; 4]> {
    let (nv, nt) = (axes.phi_v.n, axes.t.n);
    let mut sum = vec![vec![(0.0f64, 0usize, 0.0f64); n_d]; nv * nt];
    for q in pts {
        let s = &mut sum[q.it * nv + q.iv][q.id];
        s.0 += q.val[0] / q.mu_l;
        s.1 += 1;
        s.2 = q.d;
    }
    let bs = [
        -0.5, -0.2, 0.0, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9, 1.0, 1.3, 2.0,
    ];
    let cs = [
        0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.5, 5.0, 10.0, 30.0,
    ];
    let ds = [
        1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0,
    ];
    (0..nv * nt)
        .map(|k| {
            let t = axes.t.at(k / nv).exp();
            let prof: Vec<(f64, f64)> = sum[k]
                .iter()
                .filter(|s| s.1 > 0)
                .map(|s| (s.2, s.0 / s.1 as f64))
                .collect();
            let tmax = prof.iter().map(|p| p.1).fold(0.0f64, f64::max);
            let pos: Vec<(f64, f64)> = prof
                .iter()
                .filter(|p| p.1 > 1e-12 * tmax && tmax > 0.0)
                .map(|p| (p.0, p.1.ln()))
                .collect();
            let zero: Vec<f64> = prof
                .iter()
                .filter(|p| !(p.1 > 1e-12 * tmax && tmax > 0.0))
                .map(|p| p.0)
                .collect();
            let mut best = (
                f64::INFINITY,
                [(1e-12f64).ln(), (t / 2.0).ln(), t.ln(), 0.0],
            );
            if pos.is_empty() {
                return best.1;
            }
            let ln_max = tmax.ln();
            for &bf in &bs {
                for &cf in &cs {
                    for &dm1 in &ds {
                        let (b, c, dd) = (bf * t, cf * t, 1.0 + dm1);
                        let e1 = b + dd - 1.0 - DEN_MARGIN;
                        if e1 <= 0.0 || e1 > 3.0 * t + 2.0 || c < 0.01 {
                            continue; // outside the fit's boxes (see fit_t)
                        }
                        let (b1, g, de) = (e1.ln(), c.ln(), dm1.ln());
                        let sh = |d: f64| ln_t(0.0, b1, g, de, f64::NEG_INFINITY, d, 0.0).l;
                        let a = pos.iter().map(|p| p.1 - sh(p.0)).sum::<f64>() / pos.len() as f64;
                        // ln residuals where the profile is positive, absolute
                        // (in units of 3 % of its largest) where it is zero
                        let cost: f64 =
                            pos.iter().map(|p| (a + sh(p.0) - p.1).powi(2)).sum::<f64>()
                                + zero
                                    .iter()
                                    .map(|&d| ((a + sh(d) - ln_max).exp() / T_FLOOR).powi(2))
                                    .sum::<f64>()
                                    * T_FLOOR
                                    * T_FLOOR;
                        if cost < best.0 {
                            best = (cost, [a, b1, g, de]);
                        }
                    }
                }
            }
            best.1
        })
        .collect()
}

const PRIOR: f64 = 0.03;

fn fit_t(
    pts: &[Pt],
    g: usize,
    axes: &FitAxes,
    opt: &FitOptions,
    tmax: f64,
    n_d: usize,
) -> (GroupFit, LmReport) {
    let (nv, nl, nt, nth) = (axes.phi_v.n, axes.phi_l.n, axes.t.n, axes.theta.n);
    let nvt = nv * nt;
    let nlt = nl * nt;
    let use_p = Group::new(g) != Group::LAST;
    let (oa, ob1, oc, od, ox, ob2, op) = (
        0,
        nvt,
        2 * nvt,
        3 * nvt,
        4 * nvt,
        4 * nvt + nlt,
        4 * nvt + 2 * nlt,
    );
    let oc2 = op + if use_p { nth } else { 0 };
    // extended form: ln C2 per (t, φ_L) node (C = C(t,φ_V)·C2(t,φ_L))
    let ext = opt.form == Form::Extended;
    // tapered form: Y = y² per (t, φ_V) node (≥ 0; y → 0 gives the paper's);
    // a group left out of `taper_groups` is solved as the paper's form
    let tapered = opt.tapers(g);
    let oy = oc2 + if ext { nlt } else { 0 };
    let np = oy + if tapered { nvt } else { 0 };
    let mut p = vec![0.0; np];
    let tk: Vec<f64> = (0..nt).map(|i| axes.t.at(i).exp()).collect();
    let init = init_profiles(pts, axes, n_d);
    for k in 0..nvt {
        p[oa + k] = init[k][0];
        p[ob1 + k] = init[k][1];
        p[oc + k] = init[k][2];
        p[od + k] = init[k][3];
    }
    // B2 = −e^{β2} starts at −10⁻³ t (no μ_L shift); its prior is weak
    let b2_0: Vec<f64> = tk.iter().map(|t| (1e-3 * t).ln()).collect();
    for k in 0..nlt {
        p[ob2 + k] = b2_0[k / nl];
    }
    // The taper acts only on the nodes that look toward the lit face
    // (φ_V < 90°: radiance travelling out of it, which no light reaches at
    // the far face); elsewhere Y = 0 (d = 0 seen downward is D → 1's). Y
    // starts at ½ (y = 0.7: at y = 0 its derivative vanishes).
    let up: Vec<bool> = (0..nvt)
        .map(|k| tapered && axes.phi_v.at(k % nv).cos() > 1e-6)
        .collect();
    for k in 0..nvt {
        if up[k] {
            p[oy + k] = 0.7;
        }
    }
    // residuals: ln T (relative) where the data are resolved, T itself
    // (absolute, 10⁻⁴ of the group's largest) where they are zero or noise;
    // ln residuals weigh (T/T_max)^α, normalised to mean 1 over them
    let resolved = |q: &Pt| q.val[0] > opt.rel_floor * tmax && q.se[0] < q.val[0];
    let omega = |q: &Pt| {
        let face = if q.id == 0 { opt.lit_face_weight } else { 1.0 };
        face * (q.val[0] / tmax).powf(opt.t_weight)
    };
    let (osum, on) = pts
        .iter()
        .filter(|q| resolved(q))
        .fold((0.0, 0usize), |a, q| (a.0 + omega(q), a.1 + 1));
    let omean = (osum / on.max(1) as f64).max(1e-300);
    let kind: Vec<(bool, f64)> = pts
        .iter()
        .map(|q| {
            let v = q.val[0];
            if resolved(q) {
                let s = ((q.se[0] / v).powi(2) + T_FLOOR * T_FLOOR).sqrt();
                (true, s / (omega(q) / omean).sqrt())
            } else {
                (false, q.se[0].max(opt.rel_floor * tmax))
            }
        })
        .collect();
    let eval = |p: &[f64], s: &mut System| {
        s.clear();
        let mut jac: Vec<(usize, f64)> = Vec::with_capacity(8);
        for (q, &(is_ln, w)) in pts.iter().zip(&kind) {
            let kv = q.it * nv + q.iv;
            let kl = q.it * nl + q.il;
            let (lnp, i0, d0, d1) = if use_p {
                let (i, wt) = theta_weights(nth, q.theta);
                let (e0, e1) = (p[op + i].exp(), p[op + i + 1].exp());
                let pp = (1.0 - wt) * e0 + wt * e1;
                (pp.ln(), i, (1.0 - wt) * e0 / pp, wt * e1 / pp)
            } else {
                (0.0, 0, 0.0, 0.0)
            };
            // the taper's ln(1 − d/t) (the evaluation's floor 10⁻¹²)
            let lt = if tapered {
                (1.0 - q.d / q.t).max(1e-12).ln()
            } else {
                0.0
            };
            let yk = if up[kv] { p[oy + kv] } else { 0.0 };
            let v = ln_t(
                p[oa + kv],
                p[ob1 + kv],
                p[oc + kv] + if ext { p[oc2 + kl] } else { 0.0 },
                p[od + kv],
                p[ob2 + kl],
                q.d,
                lnp + p[ox + kl] + q.mu_l.ln() + yk * yk * lt,
            );
            // residual r(L) and dr/dL
            let (r, f) = if is_ln {
                ((v.l - q.val[0].ln()) / w, 1.0 / w)
            } else {
                let t = v.l.exp();
                ((t - q.val[0]) / w, t / w)
            };
            jac.clear();
            jac.push((oa + kv, f * v.da));
            jac.push((ob1 + kv, f * v.db1));
            jac.push((oc + kv, f * v.dc));
            jac.push((od + kv, f * v.dd));
            jac.push((ox + kl, f));
            jac.push((ob2 + kl, f * v.db2));
            if use_p {
                jac.push((op + i0, f * d0));
                jac.push((op + i0 + 1, f * d1));
            }
            if ext {
                jac.push((oc2 + kl, f * v.dc));
            }
            if up[kv] {
                jac.push((oy + kv, f * 2.0 * yk * lt));
            }
            s.push(r, &jac);
        }
        // smoothness of the per-(t, φ_V) parameters between neighbouring
        // nodes: the lookup interpolates the parameters, not ln T, so
        // neighbours must describe similar profiles (no spikes between nodes)
        for it in 0..nt {
            for iv in 0..nv {
                let k = it * nv + iv;
                for o in [oa, ob1, oc, od] {
                    let wgt = opt.smooth;
                    if iv + 1 < nv {
                        s.push(
                            wgt * (p[o + k] - p[o + k + 1]),
                            &[(o + k, wgt), (o + k + 1, -wgt)],
                        );
                    }
                    if it + 1 < nt {
                        s.push(
                            wgt * (p[o + k] - p[o + k + nv]),
                            &[(o + k, wgt), (o + k + nv, -wgt)],
                        );
                    }
                }
            }
        }
        // the taper: y → 0 where the data do not ask for it (weak)
        if tapered {
            for k in 0..nvt {
                s.push(PRIOR * p[oy + k], &[(oy + k, PRIOR)]);
            }
        }
        // gauges: the A·X·P scale (ln X, ln P → 0) and the B1 − B2 offset
        for k in 0..nlt {
            s.push(PRIOR * p[ox + k], &[(ox + k, PRIOR)]);
            s.push(PRIOR * (p[ob2 + k] - b2_0[k / nl]), &[(ob2 + k, PRIOR)]);
        }
        if use_p {
            for k in 0..nth {
                s.push(PRIOR * p[op + k], &[(op + k, PRIOR)]);
            }
            // neighbouring θ samples of ln P tied too: the table's nodes
            // give only a few distinct θ near backscatter, so a sample
            // between them (e.g. 175°) is otherwise free to spike
            for k in 0..nth - 1 {
                let w = opt.smooth;
                s.push(
                    w * (p[op + k] - p[op + k + 1]),
                    &[(op + k, w), (op + k + 1, -w)],
                );
            }
        }
        // the C·C2 scale gauge: ln C2 → 0; neighbours along φ_L tied (the
        // grazing node φ_L = 90° has no data and follows its neighbour)
        if ext {
            for k in 0..nlt {
                s.push(PRIOR * p[oc2 + k], &[(oc2 + k, PRIOR)]);
                if (k + 1) % nl != 0 {
                    let w = opt.smooth.max(PRIOR);
                    s.push(
                        w * (p[oc2 + k] - p[oc2 + k + 1]),
                        &[(oc2 + k, w), (oc2 + k + 1, -w)],
                    );
                }
            }
        }
    };
    // boxes: A ≤ 10 T_max (A is the peak value: no far-tail fits with a
    // huge amplitude), e^{β1} ≤ 3t + 2 (the peak B stays within ~2t of
    // the slab), D − 1 in [10⁻⁴, 150], C in [10⁻², 50 t]
    let a_max = (10.0 * tmax).ln();
    let clamp = |p: &mut [f64]| {
        for k in 0..nvt {
            let t = tk[k / nv];
            p[oa + k] = p[oa + k].clamp(-80.0, a_max);
            p[ob1 + k] = p[ob1 + k].clamp(-20.0, (3.0 * t + 2.0).ln());
            p[oc + k] = p[oc + k].clamp(-4.6, (50.0 * t).ln());
            p[od + k] = p[od + k].clamp(-9.2, 5.0);
        }
        for k in 0..nlt {
            p[ox + k] = p[ox + k].clamp(-20.0, 20.0);
            p[ob2 + k] = p[ob2 + k].clamp(-20.0, (tk[k / nl] + 1.0).ln());
        }
        for v in p.iter_mut().skip(op).take(oc2 - op) {
            *v = v.clamp(-20.0, 20.0);
        }
        // C2 within [e⁻⁴, e⁴]: a width factor, not a second amplitude; the
        // taper's y within [−4, 4] (Y ≤ 16), 0 where it does not act
        for v in p.iter_mut().skip(oc2) {
            *v = v.clamp(-4.0, 4.0);
        }
        if tapered {
            for k in 0..nvt {
                if !up[k] {
                    p[oy + k] = 0.0;
                }
            }
        }
    };
    clamp(&mut p);
    let rep = solve(&mut p, opt.max_iter, eval, clamp);
    if ext {
        // fix the C·C2 gauge per t row (the smoothness penalty acts on ln C
        // only and pushes C's t dependence into C2): move the mean of ln C2
        // over φ_L into ln C; the products C·C2 are unchanged
        for it in 0..nt {
            let lit: Vec<usize> = (0..nl)
                .filter(|&il| axes.phi_l.at(il).cos() >= 1e-6)
                .collect();
            let m =
                lit.iter().map(|il| p[oc2 + it * nl + il]).sum::<f64>() / lit.len().max(1) as f64;
            for il in 0..nl {
                p[oc2 + it * nl + il] -= m;
            }
            for iv in 0..nv {
                p[oc + it * nv + iv] += m;
            }
        }
    }
    let f = |o: usize, n: usize, tr: &dyn Fn(usize, f64) -> f64| {
        (0..n).map(|k| tr(k, p[o + k]) as f32).collect::<Vec<f32>>()
    };
    let dfun = |k: usize| 1.0 + p[od + k].exp();
    let gf = GroupFit {
        a: f(oa, nvt, &|_, x| x.exp()),
        b1: f(ob1, nvt, &|k, x| 1.0 + DEN_MARGIN - dfun(k) + x.exp()),
        c: f(oc, nvt, &|_, x| x.exp()),
        d: f(od, nvt, &|_, x| 1.0 + x.exp()),
        x: f(ox, nlt, &|_, x| x.exp()),
        b2: f(ob2, nlt, &|_, x| -x.exp()),
        p: if use_p {
            f(op, nth, &|_, x| x.exp())
        } else {
            vec![1.0; nth]
        },
        c2: if ext {
            f(oc2, nlt, &|_, x| x.exp())
        } else {
            Vec::new()
        },
        y: if tapered {
            f(oy, nvt, &|_, x| x * x)
        } else if opt.form == Form::Tapered {
            vec![0.0; nvt]
        } else {
            Vec::new()
        },
        ..GroupFit::default()
    };
    (gf, rep)
}

fn fit_c(pts: &[&Pt], axes: &FitAxes, opt: &FitOptions) -> ([Vec<f32>; 9], Vec<f32>, LmReport) {
    let tmean = mean_t(pts);
    let nv = axes.phi_v.n;
    let nl = axes.phi_l.n;
    let on = 9 * nv;
    let mut p = vec![0.0; on + nv * nl];
    for iv in 0..nv {
        p[iv] = 0.0; // ln E = 0
        p[2 * nv + iv] = 1.0; // G
        p[6 * nv + iv] = 1.0; // K
    }
    let eval = |p: &[f64], s: &mut System| {
        s.clear();
        for q in pts {
            let iv = q.iv;
            let e = p[iv].exp();
            let at = |k: usize| p[k * nv + iv];
            let (ff, gg, h, i, j, kk, l, m) =
                (at(1), at(2), at(3), at(4), at(5), at(6), at(7), at(8));
            let kn = on + q.il * nv + iv;
            let n = p[kn];
            let lg = (e * q.d).ln_1p();
            let dlg = e * q.d / (1.0 + e * q.d);
            let (sp, cp) = q.psi.sin_cos();
            let sl = q.phi_l.sin();
            let ax = ff * sp * (gg * q.phi_l).sin();
            let cx = ax * lg + h * sp * sl;
            let az = i + j * (cp * (kk * q.phi_l).sin() + l * q.phi_l);
            let cz = az * lg + m + n * cp;
            let tw = (q.val[0] / tmean).sqrt().max(1e-3);
            let wx = q.se[1].max(1e-3 + 0.01 * q.val[3]) / tw;
            let wz = q.se[2].max(1e-3 + 0.01 * q.val[3]) / tw;
            s.push(
                (cx - q.val[1]) / wx,
                &[
                    (iv, ax * dlg / wx),
                    (nv + iv, sp * (gg * q.phi_l).sin() * lg / wx),
                    (
                        2 * nv + iv,
                        ff * sp * (gg * q.phi_l).cos() * q.phi_l * lg / wx,
                    ),
                    (3 * nv + iv, sp * sl / wx),
                ],
            );
            s.push(
                (cz - q.val[2]) / wz,
                &[
                    (iv, az * dlg / wz),
                    (4 * nv + iv, lg / wz),
                    (
                        5 * nv + iv,
                        (cp * (kk * q.phi_l).sin() + l * q.phi_l) * lg / wz,
                    ),
                    (
                        6 * nv + iv,
                        j * cp * (kk * q.phi_l).cos() * q.phi_l * lg / wz,
                    ),
                    (7 * nv + iv, j * q.phi_l * lg / wz),
                    (8 * nv + iv, 1.0 / wz),
                    (kn, cp / wz),
                ],
            );
        }
        for k in 0..p.len() {
            let r = if k < nv {
                1e-3 * p[k]
            } else {
                1e-3 * (p[k]
                    - if (2 * nv..3 * nv).contains(&k) || (6 * nv..7 * nv).contains(&k) {
                        1.0
                    } else {
                        0.0
                    })
            };
            s.push(r, &[(k, 1e-3)]);
        }
    };
    let clamp = |p: &mut [f64]| {
        for v in p.iter_mut().take(nv) {
            *v = v.clamp(-12.0, 8.0);
        }
        for v in p.iter_mut().skip(nv) {
            *v = v.clamp(-1e4, 1e4);
        }
    };
    let rep = solve(&mut p, opt.max_iter, eval, clamp);
    let cfun: [Vec<f32>; 9] = std::array::from_fn(|k| {
        (0..nv)
            .map(|iv| {
                if k == 0 {
                    p[iv].exp() as f32
                } else {
                    p[k * nv + iv] as f32
                }
            })
            .collect()
    });
    let n = p[on..].iter().map(|&x| x as f32).collect();
    (cfun, n, rep)
}

/// Mean T of the lit entries: c and σ residuals weigh √(T/mean), so the
/// fit minimises the T-weighted error (the collector of the light that is
/// there matters, not that of entries carrying none).
fn mean_t(pts: &[&Pt]) -> f64 {
    (pts.iter().map(|q| q.val[0]).sum::<f64>() / pts.len().max(1) as f64).max(1e-300)
}

fn fit_sigma(pts: &[&Pt], opt: &FitOptions) -> ([f32; 5], LmReport) {
    let tmean = mean_t(pts);
    let mut p = vec![0.0, 0.1, 0.0, 1.0, 0.0];
    let eval = |p: &[f64], s: &mut System| {
        s.clear();
        let (o, qq, r, ss, tt) = (p[0], p[1], p[2].exp(), p[3], p[4].exp());
        for q in pts {
            let l1 = (r * q.d).ln_1p();
            let l2 = (tt * q.t).ln_1p();
            let v = o + qq * q.t * l1 + ss * l2;
            let w = q.se[3].max(1e-3 + 0.01 * q.val[3]) / (q.val[0] / tmean).sqrt().max(1e-3);
            s.push(
                (v - q.val[3]) / w,
                &[
                    (0, 1.0 / w),
                    (1, q.t * l1 / w),
                    (2, qq * q.t * r * q.d / (1.0 + r * q.d) / w),
                    (3, l2 / w),
                    (4, ss * tt * q.t / (1.0 + tt * q.t) / w),
                ],
            );
        }
    };
    let clamp = |p: &mut [f64]| {
        p[2] = p[2].clamp(-15.0, 8.0);
        p[4] = p[4].clamp(-15.0, 8.0);
    };
    let rep = solve(&mut p, opt.max_iter, eval, clamp);
    (
        [
            p[0] as f32,
            p[1] as f32,
            p[2].exp() as f32,
            p[3] as f32,
            p[4].exp() as f32,
        ],
        rep,
    )
}

/// σ of the extended form: O and S become per-φ_V tables (O_v, S_v; the
/// constants O, S are stored as 0), started from the paper form's constants
/// `start`, so the fit can only improve on it.
fn fit_sigma_ext(
    pts: &[&Pt],
    nv: usize,
    start: [f32; 5],
    opt: &FitOptions,
) -> ([f32; 5], Vec<f32>, Vec<f32>, LmReport) {
    let tmean = mean_t(pts);
    // p: O_v[nv], Q, ln R, S_v[nv], ln Tσ
    let (oq, or, os, ot) = (nv, nv + 1, nv + 2, 2 * nv + 2);
    let mut p = vec![0.0; 2 * nv + 3];
    for iv in 0..nv {
        p[iv] = start[0] as f64;
        p[os + iv] = start[3] as f64;
    }
    p[oq] = start[1] as f64;
    p[or] = (start[2] as f64).max(1e-6).ln();
    p[ot] = (start[4] as f64).max(1e-6).ln();
    let eval = |p: &[f64], s: &mut System| {
        s.clear();
        let (qq, r, tt) = (p[oq], p[or].exp(), p[ot].exp());
        for q in pts {
            let (o, ss) = (p[q.iv], p[os + q.iv]);
            let l1 = (r * q.d).ln_1p();
            let l2 = (tt * q.t).ln_1p();
            let v = o + qq * q.t * l1 + ss * l2;
            let w = q.se[3].max(1e-3 + 0.01 * q.val[3]) / (q.val[0] / tmean).sqrt().max(1e-3);
            s.push(
                (v - q.val[3]) / w,
                &[
                    (q.iv, 1.0 / w),
                    (oq, q.t * l1 / w),
                    (or, qq * q.t * r * q.d / (1.0 + r * q.d) / w),
                    (os + q.iv, l2 / w),
                    (ot, ss * tt * q.t / (1.0 + tt * q.t) / w),
                ],
            );
        }
        // a φ_V node without lit entries keeps its neighbours' values
        for iv in 0..nv.saturating_sub(1) {
            for o in [0, os] {
                s.push(
                    1e-3 * (p[o + iv] - p[o + iv + 1]),
                    &[(o + iv, 1e-3), (o + iv + 1, -1e-3)],
                );
            }
        }
    };
    let clamp = |p: &mut [f64]| {
        p[or] = p[or].clamp(-15.0, 8.0);
        p[ot] = p[ot].clamp(-15.0, 8.0);
    };
    let rep = solve(&mut p, opt.max_iter, eval, clamp);
    let sigma = [
        0.0,
        p[oq] as f32,
        p[or].exp() as f32,
        0.0,
        p[ot].exp() as f32,
    ];
    let o_v = p[..nv].iter().map(|&x| x as f32).collect();
    let s_v = p[os..os + nv].iter().map(|&x| x as f32).collect();
    (sigma, o_v, s_v, rep)
}
