//! Figure-8-style plots: T against φ_V at ψ_V = 0, φ_L = 15°, Monte-Carlo
//! table (blue markers with ±2 se error bars, at the table's φ_V nodes)
//! against the fit (red lines).

use crate::plot::{write_png, Axis, Plot, Series, Style};
use crate::transport::model::CanonicalModel;
use crate::transport::{Group, TransportTable, ORDER_GROUPS};
use crate::Result;
use std::path::Path;

/// Writes the plot of group `g` to `path`: curves for the table's thinnest,
/// middle and thickest slabs seen from the lit face (d = 0) and from the far
/// face (d = t), φ_L = 15°, ψ_V = 0.
pub fn plot_fig8(
    model: &dyn CanonicalModel,
    table: &TransportTable,
    g: usize,
    path: &Path,
) -> Result<()> {
    let ax = &table.axes()[4];
    let ts = [ax.at(0).exp(), ax.at(ax.n / 2).exp(), ax.at(ax.n - 1).exp()];
    let gr = table.grid();
    let nv = gr.n_phi_v;
    // the φ_L node nearest 15° (the MC points are table nodes: their se is known)
    let il = (0..gr.n_phi_l)
        .min_by(|&a, &b| {
            let f = |i: usize| (table.axes()[2].at(i) - 15f64.to_radians()).abs();
            f(a).total_cmp(&f(b))
        })
        .unwrap_or(0);
    let mu_l = table.axes()[2].at(il).cos() as f32;
    let its = [0, ax.n / 2, ax.n - 1];
    let mut series = Vec::new();
    for (&t, &it) in ts.iter().zip(&its) {
        for dt in [0.0, 1.0] {
            let id = if dt == 0.0 { 0 } else { gr.n_d - 1 };
            for iv in 0..nv {
                let e = table.entry(iv, 0, il, id, it) + g * 4;
                let (v, se) = (table.values()[e] as f64, table.stderr()[e] as f64);
                let x = table.axes()[0].at(iv).to_degrees();
                series.push(Series {
                    label: String::new(),
                    points: vec![(x, (v - 2.0 * se).max(0.0)), (x, v + 2.0 * se)],
                    color: (0, 90, 220),
                    style: Style::Line,
                });
            }
            let d = (dt * t) as f32;
            let mc: Vec<(f64, f64)> = (0..nv)
                .map(|i| {
                    let pv = table.axes()[0].at(i);
                    let c = table.lookup(Group::new(g), pv.cos() as f32, 0.0, mu_l, d, t as f32);
                    (pv.to_degrees(), c.t as f64)
                })
                .collect();
            let fit: Vec<(f64, f64)> = (0..=180)
                .map(|k| {
                    let pv = (k as f64).to_radians();
                    let c = model.lookup(Group::new(g), pv.cos() as f32, 0.0, mu_l, d, t as f32);
                    (k as f64, c.t as f64)
                })
                .collect();
            let label = format!("t={t:.1} d={}", if dt == 0.0 { "0" } else { "t" });
            series.push(Series {
                label: format!("MC {label}"),
                points: mc,
                color: (0, 90, 220),
                style: Style::Points,
            });
            series.push(Series {
                label: String::new(),
                points: fit,
                color: (220, 30, 30),
                style: Style::Line,
            });
        }
    }
    let plot = Plot {
        title: format!(
            "group {}: T vs phi_V (psi_V=0, phi_L=15 deg); blue MC table +-2 se, red {}",
            ORDER_GROUPS[g],
            model.name()
        ),
        x: Axis {
            label: "phi_V (deg)".into(),
            log: false,
            range: Some((0.0, 180.0)),
        },
        y: Axis {
            label: "T (1/sr)".into(),
            log: false,
            range: None,
        },
        series,
        size: (900, 600),
    };
    write_png(&plot, path)
}
