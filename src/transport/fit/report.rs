//! Accuracy of a compact model against the Monte-Carlo table it was fitted
//! to, per group, compared with the table's own Monte-Carlo error.
//!
//! Entries: every table node with μ_L > 0 whose T is ≥ 10⁻⁴ of the group's
//! largest ("whole domain"; relative errors of T are meaningless where T is
//! zero). "T-weighted" statistics weight each entry by its T (the part of the
//! domain that carries light). c and σ errors are in units of the entry's
//! Monte-Carlo σ (floored at 0.01: order 1 seen from the lit face has σ → 0), over entries with T ≥ 10⁻³ of the group's largest.

use crate::transport::model::CanonicalModel;
use crate::transport::{Group, TransportTable, N_GROUPS, ORDER_GROUPS};
use serde::Serialize;

/// One compared entry: table values, their standard errors, the model.
type Row = ([f64; 4], [f64; 4], crate::transport::Canonical);

/// Accuracy of one group.
#[derive(Clone, Debug, Serialize)]
pub struct GroupAccuracy {
    /// Group label.
    pub group: String,
    /// Entries compared (T ≥ 10⁻⁴ of the group's largest).
    pub entries: usize,
    /// Relative RMS error of T over the entries.
    pub t_rel_rms: f64,
    /// 99th percentile of |relative error| of T.
    pub t_rel_p99: f64,
    /// T-weighted relative RMS error of T.
    pub t_rel_rms_tw: f64,
    /// Monte-Carlo relative se of T: median over the entries.
    pub mc_rel_se_median: f64,
    /// Monte-Carlo relative se of T: T-weighted RMS.
    pub mc_rel_se_tw: f64,
    /// |c_fit − c_mc|/σ_mc: T-weighted RMS.
    pub c_err_sigma_tw: f64,
    /// Monte-Carlo se of c in units of σ: T-weighted RMS.
    pub mc_c_se_sigma_tw: f64,
    /// (σ_fit − σ_mc)/σ_mc: T-weighted RMS.
    pub sigma_rel_tw: f64,
    /// Monte-Carlo se of σ relative to σ: T-weighted RMS.
    pub mc_sigma_rel_se_tw: f64,
    /// T-weighted 99th percentile of |relative error| of T (99 % of the
    /// light is in entries with a smaller error).
    pub t_rel_p99_tw: f64,
    /// Between the nodes (midpoints of every (φ_V, ln t) cell, at the table's
    /// ψ_V, φ_L, d/t nodes), fit against the table's interpolation: the
    /// T-weighted relative RMS difference.
    pub mid_t_rel_rms_tw: f64,
    /// Between the nodes: the unweighted relative RMS difference (entries
    /// with table T ≥ 10⁻⁴ of the group's largest).
    pub mid_t_rel_rms: f64,
    /// Between the nodes: the largest fit/table ratio (or its inverse) over
    /// entries with table T ≥ 10⁻³ of the group's largest: spikes show here.
    pub mid_t_max_ratio: f64,
    /// At the nodes: the largest fit/table ratio (or its inverse) over
    /// entries with T ≥ 10⁻³ of the group's largest.
    pub t_max_ratio: f64,
    /// Σ T_fit / Σ T_table over the compared node entries (1: no bias in the
    /// light summed over the domain).
    pub t_sum_ratio: f64,
    /// The same between the nodes.
    pub mid_t_sum_ratio: f64,
}

/// Compares `model` with `table` at every table node (f32 lookups, the
/// renderer's path).
pub fn accuracy_report(model: &dyn CanonicalModel, table: &TransportTable) -> Vec<GroupAccuracy> {
    let gr = table.grid();
    let mut out = Vec::with_capacity(N_GROUPS);
    for (g, label) in ORDER_GROUPS.iter().enumerate() {
        let mut rows = Vec::new();
        for it in 0..gr.n_t {
            for id in 0..gr.n_d {
                for il in 0..gr.n_phi_l {
                    for ip in 0..gr.n_psi {
                        for iv in 0..gr.n_phi_v {
                            let s = table.sample_point(iv, ip, il, id, it);
                            if s[2].cos() < 1e-6 {
                                continue;
                            }
                            let e = table.entry(iv, ip, il, id, it) + g * 4;
                            let f = model.lookup(
                                Group::new(g),
                                s[0].cos() as f32,
                                s[1] as f32,
                                s[2].cos() as f32,
                                (s[3] * s[4]) as f32,
                                s[4] as f32,
                            );
                            let v: [f64; 4] = std::array::from_fn(|k| table.values()[e + k] as f64);
                            let se: [f64; 4] =
                                std::array::from_fn(|k| table.stderr()[e + k] as f64);
                            rows.push((v, se, f));
                        }
                    }
                }
            }
        }
        let tmax = rows.iter().map(|r| r.0[0]).fold(0.0f64, f64::max);
        let sel: Vec<_> = rows
            .iter()
            .filter(|r| r.0[0] > 1e-4 * tmax && tmax > 0.0)
            .collect();
        let mut rel: Vec<f64> = sel
            .iter()
            .map(|r| (r.2.t as f64 - r.0[0]) / r.0[0])
            .collect();
        let n = rel.len().max(1) as f64;
        let t_rel_rms = (rel.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        let wsum: f64 = sel.iter().map(|r| r.0[0]).sum::<f64>().max(1e-300);
        let tw = |f: &dyn Fn(&Row) -> f64| {
            (sel.iter().map(|r| r.0[0] * f(r).powi(2)).sum::<f64>() / wsum).sqrt()
        };
        let t_rel_rms_tw = tw(&|r| (r.2.t as f64 - r.0[0]) / r.0[0]);
        let mc_rel_se_tw = tw(&|r| r.1[0] / r.0[0]);
        let mut mcse: Vec<f64> = sel.iter().map(|r| r.1[0] / r.0[0]).collect();
        rel.iter_mut().for_each(|x| *x = x.abs());
        let p99 = quantile(&mut rel, 0.99);
        let mc_med = quantile(&mut mcse, 0.5);
        let cw = |f: &dyn Fn(&Row) -> f64| {
            let l: Vec<_> = sel
                .iter()
                .filter(|r| r.0[0] >= 1e-3 * tmax && r.0[3] > 0.0)
                .collect();
            let w: f64 = l.iter().map(|r| r.0[0]).sum::<f64>().max(1e-300);
            (l.iter().map(|r| r.0[0] * f(r).powi(2)).sum::<f64>() / w).sqrt()
        };
        let mut twerr: Vec<(f64, f64)> = sel
            .iter()
            .map(|r| (((r.2.t as f64 - r.0[0]) / r.0[0]).abs(), r.0[0]))
            .collect();
        let t_rel_p99_tw = weighted_quantile(&mut twerr, 0.99);
        let (mid_t_rel_rms_tw, mid_t_rel_rms, mid_t_max_ratio, mid_t_sum_ratio) =
            midpoints(model, table, g, tmax);
        let t_sum_ratio = sel.iter().map(|r| r.2.t as f64).sum::<f64>() / wsum;
        let t_max_ratio = sel
            .iter()
            .filter(|r| r.0[0] >= 1e-3 * tmax)
            .map(|r| {
                let f = r.2.t as f64;
                (f / r.0[0]).max(r.0[0] / f.max(1e-30 * tmax))
            })
            .fold(1.0f64, f64::max);
        out.push(GroupAccuracy {
            t_sum_ratio,
            t_max_ratio,
            mid_t_sum_ratio,
            mid_t_rel_rms,
            t_rel_p99_tw,
            mid_t_rel_rms_tw,
            mid_t_max_ratio,
            group: label.to_string(),
            entries: sel.len(),
            t_rel_rms,
            t_rel_p99: p99,
            t_rel_rms_tw,
            mc_rel_se_median: mc_med,
            mc_rel_se_tw,
            c_err_sigma_tw: cw(&|r| {
                ((r.2.cx as f64 - r.0[1]).powi(2) + (r.2.cz as f64 - r.0[2]).powi(2)).sqrt()
                    / r.0[3].max(0.01)
            }),
            mc_c_se_sigma_tw: cw(&|r| (r.1[1].powi(2) + r.1[2].powi(2)).sqrt() / r.0[3].max(0.01)),
            sigma_rel_tw: cw(&|r| (r.2.sigma as f64 - r.0[3]) / r.0[3].max(0.01)),
            mc_sigma_rel_se_tw: cw(&|r| r.1[3] / r.0[3].max(0.01)),
        });
    }
    out
}

fn weighted_quantile(v: &mut [(f64, f64)], q: f64) -> f64 {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = v.iter().map(|x| x.1).sum();
    let mut acc = 0.0;
    for x in v.iter() {
        acc += x.1;
        if acc >= q * total {
            return x.0;
        }
    }
    v.last().map_or(0.0, |x| x.0)
}

fn midpoints(
    model: &dyn CanonicalModel,
    table: &TransportTable,
    g: usize,
    tmax: f64,
) -> (f64, f64, f64, f64) {
    let group = Group::new(g);
    let gr = table.grid();
    let ax = table.axes();
    let (mut sw, mut se, mut worst) = (0.0f64, 0.0f64, 1.0f64);
    let (mut n, mut su, mut sf) = (0usize, 0.0f64, 0.0f64);
    for it in 0..gr.n_t.saturating_sub(1) {
        let t = (0.5 * (ax[4].at(it) + ax[4].at(it + 1))).exp();
        for iv in 0..gr.n_phi_v.saturating_sub(1) {
            let pv = 0.5 * (ax[0].at(iv) + ax[0].at(iv + 1));
            for id in 0..gr.n_d {
                let d = (1.0 - (std::f64::consts::PI * ax[3].at(id)).cos()) / 2.0 * t;
                for il in 0..gr.n_phi_l {
                    let ml = ax[2].at(il).cos();
                    if ml < 1e-6 {
                        continue;
                    }
                    for ip in 0..gr.n_psi {
                        let args = (
                            pv.cos() as f32,
                            ax[1].at(ip) as f32,
                            ml as f32,
                            d as f32,
                            t as f32,
                        );
                        let f = model
                            .lookup(group, args.0, args.1, args.2, args.3, args.4)
                            .t as f64;
                        let r = table
                            .lookup(group, args.0, args.1, args.2, args.3, args.4)
                            .t as f64;
                        if r > 1e-4 * tmax {
                            sw += r;
                            se += r * ((f - r) / r).powi(2);
                            su += ((f - r) / r).powi(2);
                            sf += f;
                            n += 1;
                        }
                        if r >= 1e-3 * tmax {
                            let q = (f / r).max(r / f.max(1e-30 * tmax));
                            worst = worst.max(q);
                        }
                    }
                }
            }
        }
    }
    (
        (se / sw.max(1e-300)).sqrt(),
        (su / n.max(1) as f64).sqrt(),
        worst,
        sf / sw.max(1e-300),
    )
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}
