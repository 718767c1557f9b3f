//! The paper's figure 2: log p(θ) against θ, with a polar panel at its right
//! (radius = log10 p − log10 p_min, angle = θ, forward to the right; a side
//! panel rather than an inset so it never hides a curve).

use super::poly::PolyOptics;
use crate::plot::{palette, render_rgb, Axis, Plot, Series, Style};
use crate::{Error, Result};
use std::path::Path;

/// Draws the phase functions of `optics` (one curve per wavelength) to a PNG
/// at `path`, written atomically.
pub fn write_phase_plot(path: impl AsRef<Path>, optics: &[PolyOptics], title: &str) -> Result<()> {
    let path = path.as_ref();
    let color = |o: &PolyOptics, i: usize| match o.wavelength_nm {
        w if (600.0..=750.0).contains(&w) => (213, 94, 0),
        w if (500.0..600.0).contains(&w) => (0, 158, 115),
        w if (380.0..500.0).contains(&w) => (0, 114, 178),
        _ => palette(i + 3),
    };
    let curves: Vec<(Vec<f64>, Vec<f64>)> = optics
        .iter()
        .map(|o| {
            let th: Vec<f64> = o
                .phase
                .theta_nodes()
                .iter()
                .map(|t| t.to_degrees())
                .collect();
            (th, o.phase.values_by_theta())
        })
        .collect();
    let main = Plot {
        title: title.to_string(),
        x: Axis {
            label: "scattering angle θ (degrees)".into(),
            log: false,
            range: Some((0.0, 180.0)),
        },
        y: Axis {
            label: "p(θ) (sr⁻¹)".into(),
            log: true,
            range: None,
        },
        series: optics
            .iter()
            .zip(&curves)
            .enumerate()
            .map(|(i, (o, (th, p)))| Series {
                label: format!("{} nm, g = {:.4}", o.wavelength_nm, o.g),
                points: th.iter().copied().zip(p.iter().copied()).collect(),
                color: color(o, i),
                style: Style::Line,
            })
            .collect(),
        size: (1000, 650),
    };
    let main_buf = render_rgb(&main)?;
    let (mw, mh) = (main.size.0 as usize, main.size.1 as usize);
    let (pw, ph) = (360usize, 330usize);
    let bw = mw + pw;
    let mut buf = vec![255u8; bw * mh * 3];
    for y in 0..mh {
        buf[3 * y * bw..3 * y * bw + 3 * mw]
            .copy_from_slice(&main_buf[3 * y * mw..3 * (y + 1) * mw]);
    }
    // Polar inset: log10 p, shifted so the smallest value sits at radius 0.
    let pmin = curves
        .iter()
        .flat_map(|c| c.1.iter().copied())
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    if pmin.is_finite() {
        let lmin = pmin.log10();
        let pmax = curves
            .iter()
            .flat_map(|c| c.1.iter().copied())
            .fold(0.0, f64::max);
        // equal aspect: the chart area of a 360×330 plot is about 288×266 pixels
        let rmax = (pmax.log10() - lmin).max(1e-6) * 1.05;
        let inset = Plot {
            title: "polar, log10 p".into(),
            x: Axis {
                label: String::new(),
                log: false,
                range: Some((-0.4 * rmax, rmax)),
            },
            y: Axis {
                label: String::new(),
                log: false,
                range: Some((-0.645 * rmax, 0.645 * rmax)),
            },
            series: optics
                .iter()
                .zip(&curves)
                .enumerate()
                .map(|(i, (o, (th, p)))| {
                    let mut pts: Vec<(f64, f64)> = Vec::new();
                    for sign in [1.0, -1.0] {
                        let it: Box<dyn Iterator<Item = (&f64, &f64)>> = if sign > 0.0 {
                            Box::new(th.iter().zip(p.iter()))
                        } else {
                            Box::new(th.iter().zip(p.iter()).rev())
                        };
                        for (t, v) in it {
                            if *v > 0.0 {
                                let r = v.log10() - lmin;
                                let a = sign * t.to_radians();
                                pts.push((r * a.cos(), r * a.sin()));
                            }
                        }
                    }
                    Series {
                        label: String::new(),
                        points: pts,
                        color: color(o, i),
                        style: Style::Line,
                    }
                })
                .collect(),
            size: (pw as u32, ph as u32),
        };
        let small = render_rgb(&inset)?;
        let oy = 40usize;
        for y in 0..ph {
            let d = 3 * ((oy + y) * bw + mw);
            buf[d..d + 3 * pw].copy_from_slice(&small[3 * y * pw..3 * (y + 1) * pw]);
        }
    }
    let img = image::RgbImage::from_raw(bw as u32, mh as u32, buf)
        .ok_or_else(|| Error::arg("plot", "buffer size mismatch", ""))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::arg("png encoding", e.to_string(), ""))?;
    crate::atomic::write_bytes_atomic(path, &bytes)
}
