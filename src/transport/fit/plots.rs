//! Figure-8-style plots: T against φ_V at ψ_V = 0, φ_L = 15°, Monte-Carlo
//! table (blue markers, at the table's φ_V nodes) against the fit (red lines).

use crate::plot::{write_png, Axis, Plot, Series, Style};
use crate::transport::model::CanonicalModel;
use crate::transport::{TransportTable, ORDER_GROUPS};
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
    let mu_l = 15f32.to_radians().cos();
    let nv = table.grid().n_phi_v;
    let mut series = Vec::new();
    for &t in &ts {
        for dt in [0.0, 1.0] {
            let d = (dt * t) as f32;
            let mc: Vec<(f64, f64)> = (0..nv)
                .map(|i| {
                    let pv = table.axes()[0].at(i);
                    let c = table.lookup(g, pv.cos() as f32, 0.0, mu_l, d, t as f32);
                    (pv.to_degrees(), c.t as f64)
                })
                .collect();
            let fit: Vec<(f64, f64)> = (0..=180)
                .map(|k| {
                    let pv = (k as f64).to_radians();
                    let c = model.lookup(g, pv.cos() as f32, 0.0, mu_l, d, t as f32);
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
            "group {}: T vs phi_V (psi_V=0, phi_L=15 deg); blue MC table, red {}",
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
