//! Fitting the paper's forms to a [`TransportTable`], group by group.
//!
//! Residuals are (model − Monte-Carlo)/s with s = max(se, 1 % of the value,
//! 10⁻³ of the group's largest value) for T and s = max(se, 10⁻³ + 1 % of σ)
//! for c and σ: the Monte-Carlo standard errors weight the fit, the floors keep
//! entries whose stored se is zero (or tiny in f16) from dominating it. c and σ
//! are fitted on the entries that carry light (T ≥ 10⁻³ of the group's
//! largest); the grazing-sun row (μ_L = 0, T = 0 exactly) carries no
//! information and is skipped. Positive quantities are fitted through
//! exponentials (A, X, P, C = e^γ, D = 1 + e^δ, E, R, Tσ), which is what
//! guarantees the guards of the evaluation never bind on fitted tables.
//! Gauge freedoms (A·X·P scale, B1 − B2 offset) are fixed by weak priors
//! pulling ln X, ln P, B2 toward 0 (weight 0.03 per node).

#![allow(clippy::needless_range_loop)] // node index arithmetic reads clearer with indices

use super::lm::{solve, LmReport, System};
use super::{FitAxes, FitModel, GroupFit, DEFAULT_N_THETA};
use crate::transport::{TransportTable, N_GROUPS};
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
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iter: 300,
            n_theta: DEFAULT_N_THETA,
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
    /// c: data points (each gives c_x and c_z).
    pub c_points: usize,
    /// χ² of c after the fit.
    pub c_chi2: f64,
    /// χ² of σ after the fit.
    pub sigma_chi2: f64,
}

struct Pt {
    iv: usize,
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
                            il,
                            it,
                            psi: s[1],
                            phi_l: s[2],
                            mu_l,
                            d: s[3] * s[4],
                            t: s[4],
                            theta: cos_t.clamp(-1.0, 1.0).acos(),
                            val: std::array::from_fn(|k| table.values[e + k] as f64),
                            se: std::array::from_fn(|k| table.stderr[e + k] as f64),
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
    if opt.n_theta < 2 || opt.max_iter == 0 {
        return Err(Error::arg(
            "fit options",
            "need n_theta ≥ 2 and max_iter ≥ 1",
            "",
        ));
    }
    let axes = FitAxes::for_table(table, opt.n_theta);
    let res: Vec<(GroupFit, GroupFitStats)> = (0..N_GROUPS)
        .into_par_iter()
        .map(|g| fit_group(table, g, &axes, opt))
        .collect();
    let (groups, stats): (Vec<_>, Vec<_>) = res.into_iter().unzip();
    let gr = table.grid();
    let model = FitModel::new("paper", axes, groups, [gr.t_min, gr.t_max])?;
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
    let (tf, trep) = fit_t(&pts, g, axes, opt, tmax);
    let lit: Vec<&Pt> = pts.iter().filter(|p| p.val[0] >= 1e-3 * tmax).collect();
    let (cfun, n, crep) = fit_c(&lit, axes, opt);
    let (sigma, srep) = fit_sigma(&lit, opt);
    let gf = GroupFit {
        cfun,
        n,
        sigma,
        ..tf
    };
    let stats = GroupFitStats {
        group: crate::transport::ORDER_GROUPS[g].into(),
        t_points: pts.len(),
        t_iterations: trep.iterations,
        t_chi2: trep.cost,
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

const PRIOR: f64 = 0.03;

fn fit_t(
    pts: &[Pt],
    g: usize,
    axes: &FitAxes,
    opt: &FitOptions,
    tmax: f64,
) -> (GroupFit, LmReport) {
    let (nv, nl, nt, nth) = (axes.phi_v.n, axes.phi_l.n, axes.t.n, axes.theta.n);
    let nvt = nv * nt;
    let nlt = nl * nt;
    let use_p = g + 1 < N_GROUPS;
    let (oa, ob1, oc, od, ox, ob2, op) = (
        0,
        nvt,
        2 * nvt,
        3 * nvt,
        4 * nvt,
        4 * nvt + nlt,
        4 * nvt + 2 * nlt,
    );
    let np = op + if use_p { nth } else { 0 };
    let mut p = vec![0.0; np];
    // initial guess: a wide Gaussian peaked mid-slab, D = 1.5, then A from the data
    let tk: Vec<f64> = (0..nt).map(|i| axes.t.at(i).exp()).collect();
    for it in 0..nt {
        for iv in 0..nv {
            let k = it * nv + iv;
            p[ob1 + k] = tk[it] / 2.0;
            p[oc + k] = tk[it].ln();
            p[od + k] = 0.5f64.ln();
        }
    }
    let mut acc = vec![(0.0f64, 0usize); nvt];
    for q in pts {
        let k = q.it * nv + q.iv;
        let b = tk[q.it] / 2.0;
        let shape = q.mu_l * (q.d + 1.5).ln() / (b + 1.5).ln()
            * (-(q.d - b).powi(2) / (2.0 * tk[q.it].powi(2))).exp();
        acc[k].0 += q.val[0] / shape.max(1e-30);
        acc[k].1 += 1;
    }
    for k in 0..nvt {
        p[oa + k] = (acc[k].0 / acc[k].1.max(1) as f64).max(1e-12 * tmax).ln();
    }
    let sig: Vec<f64> = pts
        .iter()
        .map(|q| q.se[0].max(0.01 * q.val[0]).max(1e-3 * tmax))
        .collect();
    let eval = |p: &[f64], s: &mut System| {
        s.clear();
        let mut jac: Vec<(usize, f64)> = Vec::with_capacity(8);
        for (q, &w) in pts.iter().zip(&sig) {
            let kv = q.it * nv + q.iv;
            let kl = q.it * nl + q.il;
            let a = p[oa + kv].exp();
            let b = p[ob1 + kv] - p[ob2 + kl];
            let c = p[oc + kv].exp();
            let dd = 1.0 + p[od + kv].exp();
            let xx = p[ox + kl].exp();
            let (pp, i0, w0) = if use_p {
                let (i, wt) = theta_weights(nth, q.theta);
                (
                    (1.0 - wt) * p[op + i].exp() + wt * p[op + i + 1].exp(),
                    i,
                    wt,
                )
            } else {
                (1.0, 0, 0.0)
            };
            let num = (q.d + dd).ln();
            let bd = b + dd;
            let clamped = bd < 1.0 + 1e-3;
            let den = bd.max(1.0 + 1e-3).ln();
            let gauss = (-(q.d - b).powi(2) / (2.0 * c * c)).exp();
            let base = pp * a * xx * q.mu_l * gauss;
            let t = base * num / den;
            let ddb = if clamped {
                0.0
            } else {
                -base * num / (den * den * bd)
            };
            let dt_db = ddb + t * (q.d - b) / (c * c);
            let dt_dd = base / ((q.d + dd) * den) + ddb;
            jac.clear();
            jac.push((oa + kv, t / w));
            jac.push((ob1 + kv, dt_db / w));
            jac.push((ob2 + kl, -dt_db / w));
            jac.push((oc + kv, t * (q.d - b).powi(2) / (c * c) / w));
            jac.push((od + kv, dt_dd * (dd - 1.0) / w));
            jac.push((ox + kl, t / w));
            if use_p && pp > 0.0 {
                jac.push((op + i0, t / pp * (1.0 - w0) * p[op + i0].exp() / w));
                jac.push((op + i0 + 1, t / pp * w0 * p[op + i0 + 1].exp() / w));
            }
            s.push((t - q.val[0]) / w, &jac);
        }
        for k in 0..nlt {
            s.push(PRIOR * p[ox + k], &[(ox + k, PRIOR)]);
            s.push(PRIOR * p[ob2 + k], &[(ob2 + k, PRIOR)]);
        }
        if use_p {
            for k in 0..nth {
                s.push(PRIOR * p[op + k], &[(op + k, PRIOR)]);
            }
        }
    };
    let clamp = |p: &mut [f64]| {
        for k in 0..nvt {
            p[oa + k] = p[oa + k].clamp(-80.0, 20.0);
            p[ob1 + k] = p[ob1 + k].clamp(-1e3, 1e3);
            p[oc + k] = p[oc + k].clamp(-7.0, 9.0);
            p[od + k] = p[od + k].clamp(-12.0, 8.0);
        }
        for k in 0..nlt {
            p[ox + k] = p[ox + k].clamp(-20.0, 20.0);
            p[ob2 + k] = p[ob2 + k].clamp(-1e3, 1e3);
        }
        for v in p.iter_mut().skip(op) {
            *v = v.clamp(-20.0, 20.0);
        }
    };
    let rep = solve(&mut p, opt.max_iter, eval, clamp);
    let f = |o: usize, n: usize, tr: &dyn Fn(f64) -> f64| {
        (0..n).map(|k| tr(p[o + k]) as f32).collect::<Vec<f32>>()
    };
    let gf = GroupFit {
        a: f(oa, nvt, &f64::exp),
        b1: f(ob1, nvt, &|x| x),
        c: f(oc, nvt, &f64::exp),
        d: f(od, nvt, &|x| 1.0 + x.exp()),
        x: f(ox, nlt, &f64::exp),
        b2: f(ob2, nlt, &|x| x),
        p: if use_p {
            f(op, nth, &f64::exp)
        } else {
            vec![1.0; nth]
        },
        ..GroupFit::default()
    };
    (gf, rep)
}

fn fit_c(pts: &[&Pt], axes: &FitAxes, opt: &FitOptions) -> ([Vec<f32>; 9], Vec<f32>, LmReport) {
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
            let wx = q.se[1].max(1e-3 + 0.01 * q.val[3]);
            let wz = q.se[2].max(1e-3 + 0.01 * q.val[3]);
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

fn fit_sigma(pts: &[&Pt], opt: &FitOptions) -> ([f32; 5], LmReport) {
    let mut p = vec![0.0, 0.1, 0.0, 1.0, 0.0];
    let eval = |p: &[f64], s: &mut System| {
        s.clear();
        let (o, qq, r, ss, tt) = (p[0], p[1], p[2].exp(), p[3], p[4].exp());
        for q in pts {
            let l1 = (r * q.d).ln_1p();
            let l2 = (tt * q.t).ln_1p();
            let v = o + qq * q.t * l1 + ss * l2;
            let w = q.se[3].max(1e-3 + 0.01 * q.val[3]);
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
